//! `preyswarm calibrate PLAN.toml`: fit the model's free parameters to measured data.
//!
//! A plan ([`plan::Plan`]) names the targets (E0's times to find, as trials or a mean; a
//! colony's observables, as run directories or summaries), the parameters with their
//! bounds, and the optimiser's budget. Every candidate runs the same seeds (common random
//! numbers), each trial and run with a fresh robot pool drawn from the master seed, so the
//! fit is to the robot population and the distance ([`objective`]) is smooth enough for
//! Nelder–Mead ([`fit`]). The uncertainty of each fitted value comes from the distance's
//! curvature at the fit ([`curvature`]) and from the spread of refits, each on new random
//! numbers and with the targets redrawn within their sampling errors; the larger counts.
//! What the thesis's plan fits, and why, is docs/model.md §7.14.

pub mod curvature;
pub mod fit;
pub mod objective;
pub mod observe;
pub mod plan;
mod report;

pub use observe::CalibrateError;

use curvature::Spread;
use fit::{Evaluation, FitResult, redraw, refit_seed};
use objective::Targets;
use observe::{Simulated, simulate};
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
    /// What the distance's curvature at the fit says of each parameter (`None` if skipped or
    /// if the evaluations near the fit could not determine a surface).
    pub curvature: Option<Vec<Spread>>,
    /// Wall-clock seconds spent on the curvature's probes.
    pub curvature_seconds: f64,
    /// The refits.
    pub refits: Vec<FitResult>,
    /// Every evaluation, fit by fit.
    pub trace: Vec<Evaluation>,
    /// The simulation at the start and at the fit (for the figures).
    pub simulated: (Simulated, Simulated),
}

impl Calibration {
    /// Each parameter's standard deviation over the main fit and the refits (`None` without
    /// a refit). The main fit counts: where the distance is flat or has several minima,
    /// refits started from it may settle together elsewhere.
    pub fn refit_sd(&self) -> Vec<Option<f64>> {
        (0..self.fit.values.len())
            .map(|k| {
                let v: Vec<f64> = std::iter::once(&self.fit).chain(&self.refits).map(|r| r.values[k]).collect();
                (v.len() >= 2).then(|| crate::stats::sd(&v))
            })
            .collect()
    }

    /// Each parameter's standard deviation from the curvature, where it was determined.
    pub fn curvature_sd(&self) -> Vec<Option<f64>> {
        (0..self.fit.values.len())
            .map(|k| match self.curvature.as_ref().map(|c| c[k]) {
                Some(Spread::Sd(s)) => Some(s),
                _ => None,
            })
            .collect()
    }

    /// Each parameter's uncertainty: the larger of the curvature's and the refits'
    /// standard deviations. The curvature measures how sharply the measured data pin the
    /// value down; the refits add what the simulation's noise and the optimiser leave open.
    pub fn uncertainty(&self) -> Vec<Option<f64>> {
        self.curvature_sd()
            .into_iter()
            .zip(self.refit_sd())
            .map(|(c, r)| match (c, r) {
                (Some(c), Some(r)) => Some(c.max(r)),
                (c, r) => c.or(r),
            })
            .collect()
    }

    /// Each parameter's 95 % interval, as a half-width about the fitted value: the larger of
    /// 1.96 curvature sds and Student's t (fits − 1 degrees of freedom) times the refits'
    /// sd, since an sd from a handful of fits is itself uncertain.
    pub fn half_width_95(&self) -> Vec<Option<f64>> {
        use statrs::distribution::{ContinuousCDF, StudentsT};
        let df = self.refits.len() as f64;
        let t = StudentsT::new(0.0, 1.0, df.max(1.0)).map_or(f64::NAN, |d| d.inverse_cdf(0.975));
        self.curvature_sd()
            .into_iter()
            .zip(self.refit_sd())
            .map(|(c, r)| match (c.map(|c| 1.96 * c), r.map(|r| t * r)) {
                (Some(c), Some(r)) => Some(c.max(r)),
                (c, r) => c.or(r),
            })
            .collect()
    }

    /// Seconds spent in the main fit, on the curvature's probes and in the refits.
    pub fn seconds(&self) -> (f64, f64, f64) {
        (self.fit.seconds, self.curvature_seconds, self.refits.iter().map(|r| r.seconds).fold(0.0, |a, b| a + b))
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
    let clock = Instant::now();
    let curvature = match plan.optimiser.curvature_step > 0.0 {
        true => fit::curvature(plan, &targets, &main.values, plan.seed, &mut trace, progress)?,
        false => None,
    };
    let curvature_seconds = clock.elapsed().as_secs_f64();
    let at_fit = simulate(plan, &fit::sets(plan, &main.values), plan.seed)?;
    let mut refits = Vec::new();
    for j in 1..=plan.optimiser.refits {
        let t = redraw(&targets, plan.seed, j, &at_fit);
        let from = match plan.optimiser.refit_from {
            plan::RefitFrom::Start => &start,
            plan::RefitFrom::Fit => &main.values,
        };
        refits.push(fit::fit(plan, &t, from, refit_seed(plan.seed, j), j, &mut trace, progress)?);
    }
    Ok(Calibration {
        targets,
        start,
        start_terms,
        fit: main,
        curvature,
        curvature_seconds,
        refits,
        trace,
        simulated: (at_start, at_fit),
    })
}

/// The progress of a calibration on a terminal: evaluations made, the best distance so
/// far, elapsed time ([`preyswarm_sim::progress`]). Silent when standard error is not a
/// terminal or when asked to be.
pub struct Progress {
    bar: preyswarm_sim::progress::Progress,
    /// Evaluations so far and the main fit's best distance.
    state: std::sync::Mutex<(usize, f64)>,
}

impl Progress {
    /// A progress spinner; `quiet` silences it.
    pub fn new(quiet: bool) -> Progress {
        Progress {
            bar: preyswarm_sim::progress::Progress::open("calibrate", quiet),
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
        let what = if e.fit == 0 { "fit".to_string() } else { format!("refit {}", e.fit) };
        self.bar.message(format!("{what}: {} evaluations, best distance {:.3}", s.0, s.1));
    }

    /// Ends the spinner.
    pub fn finish(&self) {
        self.bar.finish();
    }
}
