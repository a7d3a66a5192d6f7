//! Samplers of the unit hypercube, for sensitivity analyses, calibration and sweeps.
//!
//! Each returns `n` points of `d` coordinates in [0, 1), the same for the same seed on every
//! machine: [`sobol`] is an Owen-scrambled Sobol' sequence (low discrepancy, for Saltelli's
//! estimators and quasi-Monte Carlo sweeps), [`latin_hypercube`] puts one point in each of
//! `n` equal strata of every coordinate, [`random`] draws independent uniforms. A caller
//! maps the unit coordinates onto its ranges with [`Range::at`].

use preyswarm_world::rng::{Stream, stream};
use rand::RngExt;

/// The most points and coordinates [`sobol`] gives (the limits of its scrambled sequence).
pub const SOBOL_MAX_POINTS: usize = 1 << 16;
/// See [`SOBOL_MAX_POINTS`].
pub const SOBOL_MAX_DIMENSIONS: usize = 256;

/// `n` points of an Owen-scrambled Sobol' sequence in `d` dimensions (Burley's hash-based
/// scrambling), the scramble chosen by `seed`. Panics beyond [`SOBOL_MAX_POINTS`] points or
/// [`SOBOL_MAX_DIMENSIONS`] dimensions; callers check their plans first.
pub fn sobol(n: usize, d: usize, seed: u32) -> Vec<Vec<f64>> {
    assert!(
        n <= SOBOL_MAX_POINTS && d <= SOBOL_MAX_DIMENSIONS,
        "a Sobol' sample of at most 2^16 points in 256 dimensions"
    );
    (0..n).map(|i| (0..d).map(|k| sobol_burley::sample(i as u32, k as u32, seed) as f64).collect()).collect()
}

/// `n` points of a Latin hypercube in `d` dimensions: in every coordinate each of the `n`
/// strata [k/n, (k+1)/n) holds exactly one point, placed uniformly within it.
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = stream(seed, Stream::Campaign, 0x4c48_5300);
    let mut points = vec![vec![0.0; d]; n];
    for k in 0..d {
        let mut strata: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            strata.swap(i, rng.random_range(0..=i));
        }
        for (p, s) in points.iter_mut().zip(strata) {
            p[k] = (s as f64 + rng.random::<f64>()) / n as f64;
        }
    }
    points
}

/// `n` points of `d` independent uniform coordinates.
pub fn random(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = stream(seed, Stream::Campaign, 0x524e_4400);
    (0..n).map(|_| (0..d).map(|_| rng.random::<f64>()).collect()).collect()
}

/// How a factor's value at a unit coordinate is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A number anywhere in [min, max].
    #[default]
    Float,
    /// A whole number in [min, max], rounded.
    Integer,
    /// `false` in the lower half of the unit coordinate, `true` in the upper.
    Bool,
}

impl Kind {
    /// The value at unit coordinate `u` of `range`, as a number (a flag as 0 or 1).
    pub fn number(self, range: Range, u: f64) -> f64 {
        match self {
            Kind::Float => range.at(u),
            Kind::Integer => range.at(u).round(),
            Kind::Bool => (u >= 0.5) as u8 as f64,
        }
    }

    /// The value at unit coordinate `u` of `range`, as a configuration value.
    pub fn value(self, range: Range, u: f64) -> toml::Value {
        match self {
            Kind::Float => toml::Value::Float(range.at(u)),
            Kind::Integer => toml::Value::Integer(range.at(u).round() as i64),
            Kind::Bool => toml::Value::Boolean(u >= 0.5),
        }
    }
}

/// A factor's range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Its lowest value.
    pub min: f64,
    /// Its highest value.
    pub max: f64,
}

impl Range {
    /// The value at unit coordinate `u` in [0, 1].
    pub fn at(&self, u: f64) -> f64 {
        self.min + u * (self.max - self.min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sobol_points_fill_the_cube_evenly_and_repeat_by_seed() {
        let p = sobol(256, 3, 5);
        assert_eq!(p, sobol(256, 3, 5));
        assert_ne!(p, sobol(256, 3, 6));
        // Every coordinate has exactly 16 points in each of 16 equal strata: the stratification
        // of a (0, m, s)-net that independent uniforms would show only by chance.
        for k in 0..3 {
            let mut counts = [0; 16];
            for q in &p {
                assert!((0.0..1.0).contains(&q[k]));
                counts[(q[k] * 16.0) as usize] += 1;
            }
            assert_eq!(counts, [16; 16], "coordinate {k}");
        }
    }

    #[test]
    fn a_latin_hypercube_has_one_point_per_stratum_in_every_coordinate() {
        let p = latin_hypercube(50, 4, 9);
        for k in 0..4 {
            let mut seen = [false; 50];
            for q in &p {
                let s = (q[k] * 50.0) as usize;
                assert!(!seen[s], "stratum {s} of coordinate {k} twice");
                seen[s] = true;
            }
        }
        assert_eq!(p, latin_hypercube(50, 4, 9));
        let r = random(1000, 2, 3);
        let mean: f64 = r.iter().map(|q| q[0]).sum::<f64>() / 1000.0;
        assert!((mean - 0.5).abs() < 0.05);
    }
}
