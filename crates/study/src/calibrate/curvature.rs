//! A fit's uncertainty from the curvature of its distance.
//!
//! The distance is a sum of z² terms, so near its minimum it behaves as −2 log-likelihood
//! up to a constant: a rise of 1 is one standard deviation, and with H the Hessian the
//! covariance of the fitted values is 2·H⁻¹. H is not computed by finite differences,
//! which the simulation's noise would swamp, but read off a quadratic surface fitted by
//! least squares to every evaluation within a box around the fit: probes placed for it
//! ([`probes`]) and the optimiser's own evaluations there.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Probe points around `at` (unit coordinates, each in [0, 1]): ±h along each axis and the
/// four corners (±h, ±h) of every pair of axes. A step that would leave [0, 1] goes 2h the
/// other way instead, so that every axis still has three levels and the surface is
/// determined.
pub fn probes(at: &[f64], h: f64) -> Vec<Vec<f64>> {
    let step = |u: f64, s: f64| if (0.0..=1.0).contains(&(u + s)) { u + s } else { u - 2.0 * s };
    let mut out = Vec::new();
    for i in 0..at.len() {
        for s in [h, -h] {
            let mut p = at.to_vec();
            p[i] = step(at[i], s);
            out.push(p);
        }
        for j in i + 1..at.len() {
            for (si, sj) in [(h, h), (h, -h), (-h, h), (-h, -h)] {
                let mut p = at.to_vec();
                p[i] = step(at[i], si);
                p[j] = step(at[j], sj);
                out.push(p);
            }
        }
    }
    out
}

/// The spread, in unit coordinates, beyond which a direction's curvature is taken to be
/// lost in the simulation's noise: that of a uniform draw over the bounds.
pub const FLAT_SD: f64 = 0.288_675_134_594_812_9;

/// What the curvature says of one parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Spread {
    /// Its standard deviation, in unit coordinates.
    Sd(f64),
    /// The fitted surface is flat or falls along a direction this parameter takes part in
    /// (spread beyond [`FLAT_SD`]): near the fit the distance is too flat, or too noisy,
    /// for its curvature to say anything, and the refits must.
    Undetermined,
}

/// Each parameter's spread from the quadratic surface through `points` (unit coordinates
/// and distance) that lie within `half_width` of `at` on every axis; `None` if those points
/// are too few or too alike to determine a surface.
pub fn spread(points: &[(Vec<f64>, f64)], at: &[f64], half_width: f64) -> Option<Vec<Spread>> {
    let p = at.len();
    let near: Vec<(Vec<f64>, f64)> = points
        .iter()
        .filter(|(u, c)| c.is_finite() && u.iter().zip(at).all(|(a, b)| (a - b).abs() <= half_width + 1e-12))
        .map(|(u, c)| (u.iter().zip(at).map(|(a, b)| a - b).collect(), *c))
        .collect();
    // Columns: 1, x_i, then x_i·x_j for i ≤ j.
    let pairs: Vec<(usize, usize)> = (0..p).flat_map(|i| (i..p).map(move |j| (i, j))).collect();
    let m = 1 + p + pairs.len();
    if near.len() < m + 1 {
        return None;
    }
    let x = DMatrix::from_fn(near.len(), m, |r, c| {
        let u = &near[r].0;
        match c {
            0 => 1.0,
            c if c <= p => u[c - 1],
            c => {
                let (i, j) = pairs[c - 1 - p];
                u[i] * u[j]
            }
        }
    });
    let y = DVector::from_iterator(near.len(), near.iter().map(|n| n.1));
    let svd = x.svd(true, true);
    let largest = svd.singular_values.max();
    if svd.singular_values.min() <= 1e-9 * largest.max(1e-300) {
        return None;
    }
    let coef = svd.solve(&y, 0.0).ok()?;
    // The Hessian: ∂²/∂x_i² of a·x_i² is 2a; ∂²/∂x_i∂x_j of a·x_i·x_j is a.
    let mut h = DMatrix::zeros(p, p);
    for (k, &(i, j)) in pairs.iter().enumerate() {
        let a = coef[1 + p + k];
        if i == j {
            h[(i, i)] = 2.0 * a;
        } else {
            h[(i, j)] = a;
            h[(j, i)] = a;
        }
    }
    let eigen = SymmetricEigen::new(h);
    // A direction is undetermined where the surface falls, or rises so little that its sd
    // would exceed that of a uniform draw over the bounds (1/√12 of the range).
    let bad: Vec<usize> = (0..p).filter(|&k| eigen.eigenvalues[k] * FLAT_SD * FLAT_SD < 2.0).collect();
    // Covariance 2·H⁻¹ on the directions where the surface rises.
    let spread = (0..p)
        .map(|i| {
            if bad.iter().any(|&k| eigen.eigenvectors[(i, k)].abs() > 0.1) {
                return Spread::Undetermined;
            }
            let var: f64 = (0..p)
                .filter(|k| !bad.contains(k))
                .map(|k| 2.0 * eigen.eigenvectors[(i, k)].powi(2) / eigen.eigenvalues[k])
                .sum();
            Spread::Sd(var.sqrt())
        })
        .collect();
    Some(spread)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A χ²-like distance: (u − μ)ᵀ C⁻¹ (u − μ), whose 2·H⁻¹ is C exactly.
    fn chi2(u: &[f64], mu: &[f64], c_inv: &[[f64; 2]; 2]) -> f64 {
        let d = [u[0] - mu[0], u[1] - mu[1]];
        d[0] * (c_inv[0][0] * d[0] + c_inv[0][1] * d[1]) + d[1] * (c_inv[1][0] * d[0] + c_inv[1][1] * d[1])
    }

    #[test]
    fn a_quadratic_distance_gives_back_its_covariance() {
        // C = [[0.01, 0.004], [0.004, 0.0025]]: sds 0.1 and 0.05, correlation 0.8.
        let c = [[0.01, 0.004], [0.004, 0.0025]];
        let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
        let c_inv = [[c[1][1] / det, -c[0][1] / det], [-c[1][0] / det, c[0][0] / det]];
        let mu = [0.4, 0.7];
        let at = [0.41, 0.69];
        let points: Vec<(Vec<f64>, f64)> = probes(&at, 0.1)
            .into_iter()
            .chain([at.to_vec()])
            .map(|u| (u.clone(), 3.0 + chi2(&u, &mu, &c_inv)))
            .collect();
        assert_eq!(points.len(), 2 * 2 + 4 + 1);
        let s = spread(&points, &at, 0.2).unwrap();
        assert!(matches!(s[0], Spread::Sd(v) if (v - 0.1).abs() < 1e-9), "{s:?}");
        assert!(matches!(s[1], Spread::Sd(v) if (v - 0.05).abs() < 1e-9), "{s:?}");
    }

    #[test]
    fn a_flat_direction_is_undetermined_and_the_other_keeps_its_sd() {
        // The distance depends on the first parameter only: z = (u0 − 0.5)/0.2.
        let at = [0.55, 0.3];
        let points: Vec<(Vec<f64>, f64)> = probes(&at, 0.1)
            .into_iter()
            .chain([at.to_vec()])
            .map(|u| (u.clone(), ((u[0] - 0.5) / 0.2).powi(2)))
            .collect();
        let s = spread(&points, &at, 0.2).unwrap();
        assert!(matches!(s[0], Spread::Sd(v) if (v - 0.2).abs() < 1e-9), "{s:?}");
        assert_eq!(s[1], Spread::Undetermined);
        // Falling away from the fit is undetermined too.
        let down: Vec<(Vec<f64>, f64)> = points.iter().map(|(u, _)| (u.clone(), -(u[1] - 0.3).powi(2))).collect();
        assert_eq!(spread(&down, &at, 0.2).unwrap()[1], Spread::Undetermined);
    }

    #[test]
    fn probes_stay_inside_the_bounds_with_three_levels_per_axis_and_far_points_are_left_out() {
        let at = [0.0, 0.97, 0.5];
        let ps = probes(&at, 0.1);
        assert_eq!(ps.len(), 3 * 2 + 3 * 4);
        assert!(ps.iter().flatten().all(|u| (0.0..=1.0).contains(u)));
        for k in 0..3 {
            let mut levels: Vec<f64> = ps.iter().map(|p| p[k]).chain([at[k]]).collect();
            levels.sort_by(f64::total_cmp);
            levels.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
            assert_eq!(levels.len(), 3, "axis {k}: {levels:?}");
        }
        // Too few points near the fit: no surface.
        let far: Vec<(Vec<f64>, f64)> = ps.iter().map(|u| (u.iter().map(|x| x + 0.5).collect(), 1.0)).collect();
        assert_eq!(spread(&far, &at, 0.2), None);
    }
}
