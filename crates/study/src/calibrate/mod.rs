//! `preyswarm calibrate PLAN.toml`: fit the model's free parameters to measured data.
//!
//! A plan ([`plan::Plan`]) names the targets (E0's times to find, as trials or a mean; a
//! colony's observables, as run directories or summaries), the parameters with their
//! bounds, and the optimiser's budget. Every candidate runs the same seeds (common random
//! numbers), each trial and run with a fresh robot pool drawn from the master seed, so the
//! fit is to the robot population and the distance ([`objective`]) is smooth enough for
//! Nelder–Mead ([`fit`]). The uncertainty of each fitted value is the spread of refits,
//! each on new random numbers and with the targets redrawn within their sampling errors.
//! What the thesis's plan fits, and why, is docs/model.md §7.14.

pub mod fit;
pub mod objective;
pub mod observe;
pub mod plan;
mod report;

pub use observe::CalibrateError;

use fit::{Evaluation, FitResult, redraw, refit_seed};
use objective::Targets;
use observe::{Simulated, simulate, summarise};
use plan::{Data, Plan};
use std::time::Instant;

/// A calibration's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The targets the main fit used.
    pub targets: Targets,
    /// The starting values.
    pub start: Vec<f64>,
    /// The distance's terms at the start.
    pub start_terms: Vec<objective::Term>,
    /// The main fit.
    pub fit: FitResult,
    /// The refits.
    pub refits: Vec<FitResult>,
    /// Every evaluation, fit by fit.
    pub trace: Vec<Evaluation>,
    /// The simulation at the start and at the fit (for the figures).
    pub simulated: (Simulated, Simulated),
}

impl Calibration {
    /// Each parameter's uncertainty: the standard deviation of its values over the main fit
    /// and the refits (`None` without a refit). The main fit counts: where the distance is
    /// flat or has several minima, refits started from it may settle together elsewhere.
    pub fn uncertainty(&self) -> Vec<Option<f64>> {
        (0..self.fit.values.len())
            .map(|k| {
                let v: Vec<f64> = std::iter::once(&self.fit).chain(&self.refits).map(|r| r.values[k]).collect();
                (v.len() >= 2).then(|| crate::stats::sd(&v))
            })
            .collect()
    }

    /// Seconds spent in the main fit and in the refits.
    pub fn seconds(&self) -> (f64, f64) {
        (self.fit.seconds, self.refits.iter().map(|r| r.seconds).sum())
    }
}

/// Runs a calibration: the start, the main fit, the refits. `progress` sees every
/// evaluation as it is made.
pub fn calibrate(plan: &Plan, data: &Data, progress: &dyn Fn(&Evaluation)) -> Result<Calibration, CalibrateError> {
    let targets = Targets::new(plan, data);
    let start: Vec<f64> = plan.parameter.iter().map(|p| p.start()).collect();
    let at_start = simulate(plan, &fit::sets(plan, &start), plan.seed)?;
    let start_terms = targets.terms(&at_start);
    let mut trace = Vec::new();
    let main = fit::fit(plan, &targets, &start, plan.seed, 0, &mut trace, progress)?;
    let at_fit = simulate(plan, &fit::sets(plan, &main.values), plan.seed)?;
    let sim_sd = |name: &str| summarise(&at_fit.colony, name).map_or(0.0, |s| s.1);
    let mut refits = Vec::new();
    for j in 1..=plan.optimiser.refits {
        let t = redraw(&targets, plan.seed, j, &sim_sd);
        let from = match plan.optimiser.refit_from {
            plan::RefitFrom::Start => &start,
            plan::RefitFrom::Fit => &main.values,
        };
        refits.push(fit::fit(plan, &t, from, refit_seed(plan.seed, j), j, &mut trace, progress)?);
    }
    Ok(Calibration { targets, start, start_terms, fit: main, refits, trace, simulated: (at_start, at_fit) })
}

/// A progress line for a calibration: evaluations made, the best distance so far, elapsed
/// time. Silent when standard error is not a terminal or when asked to be.
pub struct Progress {
    show: bool,
    start: Instant,
    /// Evaluations so far and the main fit's best distance.
    state: std::sync::Mutex<(usize, f64)>,
}

impl Progress {
    /// A progress line; `quiet` silences it.
    pub fn new(quiet: bool) -> Progress {
        use std::io::IsTerminal;
        Progress {
            show: !quiet && std::io::stderr().is_terminal(),
            start: Instant::now(),
            state: std::sync::Mutex::new((0, f64::INFINITY)),
        }
    }

    /// One more evaluation.
    pub fn tick(&self, e: &Evaluation) {
        let mut s = self.state.lock().expect("progress lock");
        s.0 += 1;
        if e.fit == 0 {
            s.1 = s.1.min(e.cost);
        }
        if self.show {
            let what = if e.fit == 0 { "fit".to_string() } else { format!("refit {}", e.fit) };
            eprint!(
                "\r{what}: {} evaluations, best distance {:.3}, {:.0} s ",
                s.0,
                s.1,
                self.start.elapsed().as_secs_f64()
            );
        }
    }

    /// Ends the line.
    pub fn finish(&self) {
        if self.show {
            eprintln!();
        }
    }
}
