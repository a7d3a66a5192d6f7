//! E2, the efficiency experiment: pairs of a base run (VDR) and a control run (constant
//! P_l) that share their robots and prey (docs/model.md §7.11). Each analysis of
//! it is a module: [`efficiency`](mod@efficiency), [`performance`](mod@performance),
//! [`activity`](mod@activity), [`allocation`](mod@allocation) and
//! [`individuals`](mod@individuals); [`e2`] runs them all on the same curves.

pub mod activity;
pub mod allocation;
pub mod efficiency;
pub mod individuals;
pub mod performance;

use crate::analysis::common::{Curves, curves, lost_note};
use crate::logs::RunLogs;
use crate::stats;
use preyswarm_report::Section;

/// A pair of runs of E2.
pub struct Pair<'a> {
    /// The base run (VDR).
    pub base: &'a RunLogs,
    /// The control run (constant P_l).
    pub control: &'a RunLogs,
}

/// Mean and spread of several series at each time where any has a value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bands {
    /// (time, mean).
    pub mean: Vec<(f64, f64)>,
    /// (time, mean − sd, mean + sd).
    pub band: Vec<(f64, f64, f64)>,
    /// (time, sd).
    pub sd: Vec<(f64, f64)>,
}

/// The [`Bands`] of `series` (each with one value or none per time of `grid`).
pub fn band(grid: &[f64], series: &[Vec<Option<f64>>]) -> Bands {
    let mut mean = Vec::new();
    let mut b = Vec::new();
    let mut sds = Vec::new();
    for (k, &t) in grid.iter().enumerate() {
        let v: Vec<f64> = series.iter().filter_map(|s| s[k]).collect();
        if v.is_empty() {
            continue;
        }
        let (m, s) = (stats::mean(&v), stats::sd(&v));
        mean.push((t, m));
        b.push((t, m - s, m + s));
        sds.push((t, s));
    }
    Bands { mean, band: b, sd: sds }
}

/// The value of `series` at time `t`, if it has one.
pub fn at(series: &[(f64, f64)], t: f64) -> Option<f64> {
    series.iter().find(|x| x.0 == t).map(|x| x.1)
}

/// The loafer/forager boundary on P_l at the end of a run.
pub use preyswarm_sim::FORAGER_BOUNDARY;

/// The results of E2 the hypotheses are judged on.
#[derive(Clone, Debug, PartialEq)]
pub struct E2Findings {
    /// One-sided sign test on final ν, base against control.
    pub final_sign: stats::SignTest,
    /// Mean final ν of base and control runs, prey per robot-hour.
    pub final_nu: (f64, f64),
    /// Bootstrap 95 % intervals over pairs of the mean final ν, base and control, and of
    /// their ratio.
    pub final_nu_ci: [Option<(f64, f64)>; 3],
    /// First time from which base ν exceeds control ν significantly at 95 %.
    pub significant_from_s: Option<f64>,
    /// Pairs whose base run has at least one forager and one loafer.
    pub split_pairs: usize,
    /// Pairs.
    pub pairs: usize,
    /// Share of final P_l observations below the boundary.
    pub loafer_share: f64,
    /// Final P_l observations at or below the boundary, and in all.
    pub loafers: (u64, u64),
    /// The test of division within colonies on the base runs' final P_l.
    pub division: Option<stats::DivisionTest>,
    /// χ² test of homogeneity of the forager probability over the pool.
    pub chi2: stats::ChiSquare,
    /// Permutation test on prey retrieved, base minus control.
    pub performance: stats::PermutationTest,
    /// Mean prey retrieved per run, base and control.
    pub retrieved: (f64, f64),
    /// Prey retrieved over prey appeared, base and control.
    pub retrieved_fraction: (Option<f64>, Option<f64>),
    /// Robots searching and prey in the arena averaged over 1000–2400 s.
    pub activity: activity::Activity,
}

/// What every E2 analysis reads: the pairs, their common length, and each run's curves on
/// a 10 s grid.
pub struct E2<'a> {
    /// The pairs.
    pub pairs: &'a [Pair<'a>],
    /// The shortest run's length, in seconds: every analysis stops there.
    pub duration: f64,
    /// The grid, in whole seconds.
    pub grid: Vec<u32>,
    /// The same grid as numbers for plotting.
    pub tgrid: Vec<f64>,
    /// The base runs' curves, pair by pair.
    pub base: Vec<Curves>,
    /// The control runs' curves.
    pub control: Vec<Curves>,
    /// The note naming the logs lost, if any.
    pub lost_note: Option<String>,
}

impl<'a> E2<'a> {
    /// The curves of every run of `pairs`.
    pub fn new(pairs: &'a [Pair<'a>]) -> E2<'a> {
        let duration = pairs.iter().map(|p| p.base.duration_s.min(p.control.duration_s)).fold(f64::INFINITY, f64::min);
        let duration = if duration.is_finite() { duration } else { 0.0 };
        let grid: Vec<u32> = (0..=duration as u32).step_by(10).collect();
        let tgrid: Vec<f64> = grid.iter().map(|&t| t as f64).collect();
        let base = pairs.iter().map(|p| curves(p.base, &grid)).collect();
        let control = pairs.iter().map(|p| curves(p.control, &grid)).collect();
        let mut runs: Vec<(String, &RunLogs)> = Vec::new();
        for (i, p) in pairs.iter().enumerate() {
            runs.push((format!("base run of pair {}", i + 1), p.base));
            runs.push((format!("control run of pair {}", i + 1), p.control));
        }
        let lost_note = lost_note(&runs.iter().map(|(n, r)| (n.as_str(), *r)).collect::<Vec<_>>());
        E2 { pairs, duration, grid, tgrid, base, control, lost_note }
    }
}

/// E2: efficiency, performance, activity, task allocation and individual capabilities, in
/// that order, and the findings the hypotheses are judged on. `seed` seeds the Monte Carlo
/// permutation tests and the bootstrap intervals.
pub fn e2(pairs: &[Pair<'_>], seed: u64) -> (Vec<Section>, E2Findings) {
    let e = E2::new(pairs);
    let (efficiency, eff) = efficiency::efficiency(&e, seed);
    let (performance, perf) = performance::performance(&e, seed);
    let (activity, act) = activity::activity(&e);
    let (allocation, alloc) = allocation::allocation(&e, seed);
    let (individuals, chi) = individuals::individuals(&alloc.per_robot);
    let findings = E2Findings {
        final_sign: eff.final_sign,
        final_nu: eff.final_nu,
        final_nu_ci: eff.final_nu_ci,
        significant_from_s: eff.significant_from_s,
        split_pairs: alloc.split_pairs,
        pairs: pairs.len(),
        loafer_share: alloc.loafer_share,
        loafers: alloc.loafers,
        division: alloc.division,
        chi2: chi,
        performance: perf.test,
        retrieved: perf.retrieved,
        retrieved_fraction: perf.retrieved_fraction,
        activity: act,
    };
    (vec![efficiency, performance, activity, allocation, individuals], findings)
}
