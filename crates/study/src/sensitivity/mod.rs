//! Global sensitivity analysis: Morris's elementary effects for screening, and Sobol'
//! first-order and total indices from Saltelli's sampling design.
//!
//! Both work in the unit hypercube: a design gives points in [0, 1]^d, the caller maps them
//! onto its factors' ranges and evaluates the model, and the estimator turns the outputs
//! into indices. The estimators follow the papers and SALib, whose values on the Ishigami
//! and Sobol' g functions are the tests' reference:
//!
//! - Morris (1991), *Technometrics* 33: `r` trajectories of `d + 1` points on a grid of `p`
//!   levels, each moving one factor at a time by Δ = p / (2(p − 1)); the elementary effect
//!   of a factor is the change of the output over Δ, signed by the direction of the move.
//!   μ is their mean, μ* the mean of their absolute values (Campolongo et al. 2007), σ their
//!   standard deviation.
//! - Saltelli et al. (2010), *Computer Physics Communications* 181: matrices A and B of `N`
//!   Sobol' points each, and for each factor j the matrix A with column j from B; the outputs
//!   are standardised, and S1_j = mean(f(B)(f(A_B^j) − f(A))) / V and
//!   ST_j = mean((f(A) − f(A_B^j))²) / 2V (Jansen's total-effect estimator), V the variance
//!   of f over A and B. Confidence intervals are bootstrapped.
//!
//! ```
//! use preyswarm_study::sensitivity::{saltelli, sobol_indices};
//! // y = x1 + 2 x2 on the unit square: S1 = ST = (1/5, 4/5).
//! let x = saltelli(1024, 2, 1);
//! let y: Vec<f64> = x.iter().map(|p| p[0] + 2.0 * p[1]).collect();
//! let s = sobol_indices(&y, 2, 0, 1);
//! assert!((s.s1[0] - 0.2).abs() < 0.02 && (s.st[1] - 0.8).abs() < 0.02);
//! ```

pub mod plan;

use preyswarm_sim::sampling::sobol;
use preyswarm_world::rng::{Stream, stream};
use rand::RngExt;

/// The z of a two-sided 95 % normal interval.
const Z95: f64 = 1.959_963_984_540_054;

/// The points of Saltelli's design for `n` base points in `d` dimensions, in SALib's order:
/// for each base point i, the row A_i, then A_i with coordinate j from B_i for each j, then
/// B_i; `n (d + 2)` rows in all. A and B are the two halves of a 2d-dimensional Sobol'
/// sequence scrambled by `seed`.
pub fn saltelli(n: usize, d: usize, seed: u32) -> Vec<Vec<f64>> {
    let base = sobol(n, 2 * d, seed);
    let mut rows = Vec::with_capacity(n * (d + 2));
    for p in &base {
        let (a, b) = p.split_at(d);
        rows.push(a.to_vec());
        for j in 0..d {
            let mut ab = a.to_vec();
            ab[j] = b[j];
            rows.push(ab);
        }
        rows.push(b.to_vec());
    }
    rows
}

/// First-order and total Sobol' indices, with the half-widths of their 95 % bootstrap
/// intervals.
#[derive(Clone, Debug, PartialEq)]
pub struct SobolIndices {
    /// S1 of each factor: the share of the output's variance it explains alone.
    pub s1: Vec<f64>,
    /// ST of each factor: its share with all its interactions.
    pub st: Vec<f64>,
    /// Half-width of the 95 % interval of each S1 (0 without resampling).
    pub s1_conf: Vec<f64>,
    /// Half-width of the 95 % interval of each ST.
    pub st_conf: Vec<f64>,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x;
        n += 1;
    }
    if n == 0 { 0.0 } else { s / n as f64 }
}

fn sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v.iter().copied());
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// S1 and ST of factor `j` over the base points `idx`, from standardised outputs.
fn estimate(y: &[f64], d: usize, j: usize, idx: &[usize]) -> (f64, f64) {
    let step = d + 2;
    let a = |i: usize| y[i * step];
    let b = |i: usize| y[i * step + step - 1];
    let ab = |i: usize| y[i * step + 1 + j];
    let all: Vec<f64> = idx.iter().flat_map(|&i| [a(i), b(i)]).collect();
    let (lo, hi) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    // Population variance of A and B together, as SALib (numpy's default).
    let m = mean(all.iter().copied());
    let var = mean(all.iter().map(|v| (v - m).powi(2)));
    if hi - lo <= f64::EPSILON || var <= f64::EPSILON {
        return (0.0, 0.0);
    }
    let s1 = mean(idx.iter().map(|&i| b(i) * (ab(i) - a(i)))) / var;
    let st = 0.5 * mean(idx.iter().map(|&i| (a(i) - ab(i)).powi(2))) / var;
    (s1, st)
}

/// The Sobol' indices of `d` factors from the outputs `y` of a [`saltelli`] design (in its
/// order), with `resamples` bootstrap resamples of the base points for the intervals,
/// drawn from `seed`.
pub fn sobol_indices(y: &[f64], d: usize, resamples: usize, seed: u64) -> SobolIndices {
    let n = y.len() / (d + 2);
    // Standardised outputs, as SALib: the estimators are biased for uncentred ones.
    let m = mean(y.iter().copied());
    let s = mean(y.iter().map(|v| (v - m).powi(2))).sqrt();
    let z: Vec<f64> = y.iter().map(|v| if s > 0.0 { (v - m) / s } else { 0.0 }).collect();
    let all: Vec<usize> = (0..n).collect();
    let mut rng = stream(seed, Stream::Statistics, 2);
    let draws: Vec<Vec<usize>> =
        (0..resamples).map(|_| (0..n).map(|_| rng.random_range(0..n.max(1))).collect()).collect();
    let mut out = SobolIndices { s1: vec![], st: vec![], s1_conf: vec![], st_conf: vec![] };
    for j in 0..d {
        let (s1, st) = estimate(&z, d, j, &all);
        let boot: Vec<(f64, f64)> = draws.iter().map(|idx| estimate(&z, d, j, idx)).collect();
        let b1: Vec<f64> = boot.iter().map(|x| x.0).collect();
        let bt: Vec<f64> = boot.iter().map(|x| x.1).collect();
        out.s1.push(s1);
        out.st.push(st);
        out.s1_conf.push(Z95 * sd(&b1));
        out.st_conf.push(Z95 * sd(&bt));
    }
    out
}

/// Morris's step for `levels` grid levels: p / (2(p − 1)).
pub fn morris_delta(levels: u32) -> f64 {
    levels as f64 / (2.0 * (levels as f64 - 1.0))
}

/// `trajectories` Morris trajectories of `d + 1` points each on a grid of `levels` levels
/// (even, at least 2), one after another: each starts from a random grid point and moves
/// one factor at a time, in a random order, by ±Δ.
pub fn morris_sample(trajectories: usize, d: usize, levels: u32, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = stream(seed, Stream::Statistics, 3);
    let delta = morris_delta(levels);
    // Base values from which a step of Δ stays inside [0, 1].
    let starts: Vec<f64> =
        (0..levels).map(|k| k as f64 / (levels - 1) as f64).filter(|&v| v + delta <= 1.0 + 1e-12).collect();
    let mut rows = Vec::with_capacity(trajectories * (d + 1));
    for _ in 0..trajectories {
        let mut order: Vec<usize> = (0..d).collect();
        for i in (1..d).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let mut x = Vec::with_capacity(d);
        let mut up = Vec::with_capacity(d);
        for _ in 0..d {
            let lo = starts[rng.random_range(0..starts.len())];
            let increase = rng.random_bool(0.5);
            x.push(if increase { lo } else { lo + delta });
            up.push(increase);
        }
        rows.push(x.clone());
        for &j in &order {
            x[j] += if up[j] { delta } else { -delta };
            rows.push(x.clone());
        }
    }
    rows
}

/// A factor's elementary effects, summarised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Morris {
    /// μ, their mean.
    pub mu: f64,
    /// μ*, the mean of their absolute values: the factor's importance.
    pub mu_star: f64,
    /// σ, their standard deviation: non-linearity and interactions.
    pub sigma: f64,
}

/// The Morris measures of `d` factors from the points `x` of trajectories (as
/// [`morris_sample`] lays them out, in any units) and their outputs `y`, on a grid of
/// `levels` levels. Each step's factor is the one coordinate that changed between two
/// points; its effect is the change of the output over Δ, signed by the direction.
pub fn morris_indices(x: &[Vec<f64>], y: &[f64], d: usize, levels: u32) -> Vec<Morris> {
    let delta = morris_delta(levels);
    let mut effects: Vec<Vec<f64>> = vec![Vec::new(); d];
    for t in 0..x.len() / (d + 1) {
        for k in 0..d {
            let (i, i2) = (t * (d + 1) + k, t * (d + 1) + k + 1);
            let Some(j) = (0..d).find(|&j| x[i2][j] != x[i][j]) else { continue };
            let sign = if x[i2][j] > x[i][j] { 1.0 } else { -1.0 };
            effects[j].push(sign * (y[i2] - y[i]) / delta);
        }
    }
    effects
        .iter()
        .map(|e| Morris { mu: mean(e.iter().copied()), mu_star: mean(e.iter().map(|v| v.abs())), sigma: sd(e) })
        .collect()
}
