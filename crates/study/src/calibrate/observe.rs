//! What a calibration compares: the observables of a colony run, the times to find of E0,
//! and the simulation of both at a candidate's parameter values (common random numbers:
//! every candidate runs the same seeds, hence the same prey, robots and noise streams).

use super::plan::Plan;
use crate::analysis::common::curves;
use crate::logs::{RunLogs, Trial};
use crate::stats;
use preyswarm_sim::campaign::{Experiment, Progress, run_all, run_seed};
use preyswarm_sim::config::{Checked, Loaded};
use preyswarm_sim::{RunError, RunOptions};

/// The observables of one colony run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColonyObs {
    /// Mean robots searching over the window (every 10 s).
    pub searching: Option<f64>,
    /// Mean prey in the arena over the window.
    pub prey_in_arena: Option<f64>,
    /// Retrievals logged.
    pub retrieved: u32,
    /// Prey that appeared.
    pub appeared: Option<u32>,
    /// Final ν, prey per robot-hour of duty.
    pub nu: Option<f64>,
}

impl ColonyObs {
    /// The observables of `run` over `window` (seconds).
    pub fn of(run: &RunLogs, window: [f64; 2]) -> ColonyObs {
        let end = run.duration_s as u32;
        let grid: Vec<u32> =
            (0..=end).step_by(10).filter(|&t| t as f64 >= window[0] && t as f64 <= window[1]).collect();
        let c = curves(run, &grid);
        let searching =
            (!grid.is_empty()).then(|| stats::mean(&c.searching.iter().map(|&s| s as f64).collect::<Vec<_>>()));
        let prey: Vec<f64> = grid
            .iter()
            .filter_map(|&t| run.prey_in_arena.as_ref().and_then(|p| p.get(t as usize)).map(|&v| v as f64))
            .collect();
        let last = curves(run, &[end]);
        ColonyObs {
            searching,
            prey_in_arena: (!prey.is_empty()).then(|| stats::mean(&prey)),
            retrieved: last.retrievals[0],
            appeared: run.prey_appeared,
            nu: last.nu_per_hour()[0],
        }
    }
}

/// The colony observables that can be targets, by name.
pub const OBSERVABLES: [&str; 4] = ["searching", "prey_in_arena", "retrieved_fraction", "nu"];

/// An observable's mean over runs and its between-run standard deviation (retrieved
/// fraction: over all runs' prey together, its sd from the per-run fractions).
pub fn summarise(obs: &[ColonyObs], name: &str) -> Option<(f64, f64)> {
    let values: Vec<f64> = match name {
        "searching" => obs.iter().filter_map(|o| o.searching).collect(),
        "prey_in_arena" => obs.iter().filter_map(|o| o.prey_in_arena).collect(),
        "nu" => obs.iter().filter_map(|o| o.nu).collect(),
        "retrieved_fraction" => {
            let per: Vec<(f64, f64)> = obs
                .iter()
                .filter_map(|o| o.appeared.filter(|&a| a > 0).map(|a| (o.retrieved as f64, a as f64)))
                .collect();
            let (r, a) = per.iter().fold((0.0, 0.0), |s, x| (s.0 + x.0, s.1 + x.1));
            if a == 0.0 {
                return None;
            }
            let fractions: Vec<f64> = per.iter().map(|x| x.0 / x.1).collect();
            return Some((r / a, sd(&fractions)));
        }
        _ => return None,
    };
    (!values.is_empty()).then(|| (stats::mean(&values), sd(&values)))
}

fn sd(v: &[f64]) -> f64 {
    if v.len() < 2 { 0.0 } else { stats::sd(v) }
}

/// A candidate simulated: E0's trials (time to find, or `None` if the trial reached its
/// cap unfound) and the colony's runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulated {
    /// Times to find, one per trial.
    pub e0: Vec<Option<f64>>,
    /// The longest trial, in seconds.
    pub e0_cap_s: f64,
    /// Observables of each colony run.
    pub colony: Vec<ColonyObs>,
}

impl Simulated {
    /// The trials as the time-to-find format has them (unfound ones censored at the cap).
    pub fn trials(&self) -> Vec<Trial> {
        self.e0
            .iter()
            .map(|t| Trial { robot: String::new(), time_s: t.unwrap_or(self.e0_cap_s), found: t.is_some() })
            .collect()
    }
}

/// The seed of replicate `i` of `experiment`'s fresh robot pool under `master`.
fn pool_seed(master: u64, experiment: Experiment, i: u64) -> u64 {
    // A configuration's integers are TOML's, 63 bits.
    run_seed(master, experiment, (1 << 39) | i) >> 1
}

/// The jobs of a candidate: E0 trials, then colony runs, each with a fresh robot pool.
pub fn jobs(
    plan: &Plan,
    sets: &[String],
    seed: u64,
) -> Result<(Vec<(Checked, u64)>, usize), preyswarm_sim::config::ConfigError> {
    let mut jobs = Vec::new();
    let mut all = plan.sets.clone();
    all.extend_from_slice(sets);
    if let Some(e) = &plan.e0 {
        for t in 0..e.trials as u64 {
            let mut s = all.clone();
            s.push(format!("colony.pool_seed={}", pool_seed(seed, Experiment::TimeToFind, t)));
            jobs.push((Loaded::preset(&e.preset, &s)?.config, run_seed(seed, Experiment::TimeToFind, t)));
        }
    }
    let n0 = jobs.len();
    if let Some(c) = &plan.colony {
        for r in 0..c.runs as u64 {
            let mut s = all.clone();
            s.push(format!("colony.pool_seed={}", pool_seed(seed, Experiment::Efficiency, r)));
            jobs.push((Loaded::preset(&c.preset, &s)?.config, run_seed(seed, Experiment::Efficiency, r)));
        }
    }
    Ok((jobs, n0))
}

/// Runs a candidate (`sets` are its parameter values as `--set` overrides), in parallel.
pub fn simulate(plan: &Plan, sets: &[String], seed: u64) -> Result<Simulated, CalibrateError> {
    let (jobs, n0) = jobs(plan, sets, seed)?;
    let e0_cap_s = jobs.first().filter(|_| n0 > 0).map_or(0.0, |j| j.0.run.duration);
    let window = plan.colony.as_ref().map_or([0.0, 0.0], |c| c.window_s);
    enum Out {
        E0(Option<f64>),
        Colony(ColonyObs),
    }
    let progress = Progress::hidden();
    let options = RunOptions::default();
    let outs = run_all(&jobs, options, None, &progress, |i, _, r| {
        if i < n0 {
            Out::E0(r.first_grasp_s)
        } else {
            Out::Colony(ColonyObs::of(&RunLogs::from_result(&r, "run"), window))
        }
    })?;
    let mut s = Simulated { e0: Vec::new(), e0_cap_s, colony: Vec::new() };
    for o in outs {
        match o {
            Out::E0(t) => s.e0.push(t),
            Out::Colony(c) => s.colony.push(c),
        }
    }
    Ok(s)
}

/// Why a calibration could not be made.
#[derive(Debug)]
pub enum CalibrateError {
    /// A configuration was refused.
    Config(preyswarm_sim::config::ConfigError),
    /// A run could not start.
    Run(RunError),
    /// Measured data could not be read.
    Log(crate::logs::LogError),
    /// The optimiser failed.
    Optimiser(String),
}

impl std::fmt::Display for CalibrateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CalibrateError::Config(e) => e.fmt(f),
            CalibrateError::Run(e) => e.fmt(f),
            CalibrateError::Log(e) => e.fmt(f),
            CalibrateError::Optimiser(m) => write!(f, "the optimiser failed: {m}"),
        }
    }
}

impl std::error::Error for CalibrateError {}

impl From<preyswarm_sim::config::ConfigError> for CalibrateError {
    fn from(e: preyswarm_sim::config::ConfigError) -> Self {
        CalibrateError::Config(e)
    }
}
impl From<RunError> for CalibrateError {
    fn from(e: RunError) -> Self {
        CalibrateError::Run(e)
    }
}
impl From<crate::logs::LogError> for CalibrateError {
    fn from(e: crate::logs::LogError) -> Self {
        CalibrateError::Log(e)
    }
}
