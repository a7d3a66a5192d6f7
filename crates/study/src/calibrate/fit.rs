//! The fit: Nelder–Mead (from `argmin`) over the parameters scaled to [0, 1], on common
//! random numbers, then refits for the uncertainty.

use super::CalibrateError;
use super::curvature::{self, Spread};
use super::objective::{Targets, Term};
use super::observe::{Simulated, simulate};
use super::plan::Plan;
use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::neldermead::NelderMead;
use preyswarm_world::rng::{Stream, stream, stream_seed};
use rand_distr::{Distribution, StandardNormal};
use std::cell::RefCell;
use std::time::Instant;

/// One evaluation of the distance.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Which fit (0 the main one, then the refits).
    pub fit: u32,
    /// The parameters' values.
    pub values: Vec<f64>,
    /// The distance.
    pub cost: f64,
    /// Its terms.
    pub terms: Vec<Term>,
}

/// One fit's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct FitResult {
    /// The best values found.
    pub values: Vec<f64>,
    /// The distance there.
    pub cost: f64,
    /// Its terms.
    pub terms: Vec<Term>,
    /// Evaluations made.
    pub evaluations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Each candidate's `--set` overrides.
pub fn sets(plan: &Plan, values: &[f64]) -> Vec<String> {
    plan.parameter.iter().zip(values).map(|(p, v)| format!("{}={v:?}", p.key)).collect()
}

struct Problem<'a> {
    plan: &'a Plan,
    targets: &'a Targets,
    seed: u64,
    fit: u32,
    trace: RefCell<Vec<Evaluation>>,
    failed: RefCell<Option<CalibrateError>>,
    progress: &'a dyn Fn(&Evaluation),
}

impl Problem<'_> {
    fn evaluate(&self, unit: &[f64]) -> Result<(f64, Vec<f64>, Vec<Term>, Simulated), CalibrateError> {
        // Outside the bounds: the bound's value, plus a penalty growing with the distance.
        let clamped: Vec<f64> = unit.iter().map(|u| u.clamp(0.0, 1.0)).collect();
        let outside: f64 = unit.iter().zip(&clamped).map(|(u, c)| (u - c).powi(2)).sum();
        let values: Vec<f64> = self.plan.parameter.iter().zip(&clamped).map(|(p, &u)| p.at(u)).collect();
        let sim = simulate(self.plan, &sets(self.plan, &values), self.seed)?;
        let terms = self.targets.terms(&sim);
        let cost = terms.iter().map(|t| t.value).sum::<f64>() + 1e4 * outside;
        Ok((cost, values, terms, sim))
    }
}

/// The problem as the optimiser sees it (it takes its problem by value).
struct Cost<'p, 'a>(&'p Problem<'a>);

impl CostFunction for Cost<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, unit: &Vec<f64>) -> Result<f64, Error> {
        let me = self.0;
        if me.failed.borrow().is_some() {
            return Ok(f64::INFINITY);
        }
        match me.evaluate(unit) {
            Ok((cost, values, terms, _)) => {
                let e = Evaluation { fit: me.fit, values, cost, terms };
                (me.progress)(&e);
                me.trace.borrow_mut().push(e);
                Ok(cost)
            }
            Err(err) => {
                *me.failed.borrow_mut() = Some(err);
                Ok(f64::INFINITY)
            }
        }
    }
}

/// Fits the plan's parameters to `targets` from `start` (values), on the random numbers of
/// `seed`; every evaluation goes to `trace` and to `progress`.
pub fn fit(
    plan: &Plan,
    targets: &Targets,
    start: &[f64],
    seed: u64,
    fit: u32,
    trace: &mut Vec<Evaluation>,
    progress: &dyn Fn(&Evaluation),
) -> Result<FitResult, CalibrateError> {
    let clock = Instant::now();
    let problem =
        Problem { plan, targets, seed, fit, trace: RefCell::new(Vec::new()), failed: RefCell::new(None), progress };
    let cost = Cost(&problem);
    let o = &plan.optimiser;
    let mut best_u: Vec<f64> = plan.parameter.iter().zip(start).map(|(p, &v)| p.unit(v).clamp(0.0, 1.0)).collect();
    let mut best_cost = f64::INFINITY;
    // The coarse map: the start and a Sobol' design over the bounds.
    if o.design > 0 && (fit == 0 || o.refit_from == super::plan::RefitFrom::Start) {
        let mut points = vec![best_u.clone()];
        // The main fit's design comes from the master seed, each refit's from its own, so
        // that independent refits do not all begin at the same point of a flat distance.
        let design_seed = if fit == 0 { plan.seed } else { refit_seed(plan.seed, fit) };
        points.extend(preyswarm_sim::sampling::sobol(
            o.design as usize,
            best_u.len(),
            (design_seed & 0xFFFF_FFFF) as u32,
        ));
        for u in points {
            let c = cost.cost(&u).map_err(|e| CalibrateError::Optimiser(e.to_string()))?;
            if c < best_cost {
                (best_cost, best_u) = (c, u);
            }
        }
    }
    // Nelder–Mead from the best point, then restarts with a simplex half as large.
    let mut step = o.step;
    for _ in 0..=o.restarts {
        let mut simplex = vec![best_u.clone()];
        for k in 0..best_u.len() {
            let mut v = best_u.clone();
            v[k] = if v[k] + step <= 1.0 { v[k] + step } else { v[k] - step };
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(o.sd_tolerance)
            .map_err(|e| CalibrateError::Optimiser(e.to_string()))?;
        let answer = Executor::new(Cost(&problem), solver)
            .configure(|s| s.max_iters(o.max_iters))
            .run()
            .map_err(|e| CalibrateError::Optimiser(e.to_string()))?;
        if problem.failed.borrow().is_some() {
            break;
        }
        let state = answer.state();
        if let Some(u) = state.get_best_param()
            && state.get_best_cost() < best_cost
        {
            (best_cost, best_u) = (state.get_best_cost(), u.clone());
        }
        step *= 0.5;
    }
    if let Some(e) = problem.failed.take() {
        return Err(e);
    }
    let best = best_u;
    let evaluations = problem.trace.take();
    // The best point's evaluation, as recorded (the optimiser's state keeps only the cost).
    let clamped: Vec<f64> = best.iter().map(|u| u.clamp(0.0, 1.0)).collect();
    let values: Vec<f64> = plan.parameter.iter().zip(&clamped).map(|(p, &u)| p.at(u)).collect();
    let found = evaluations.iter().filter(|e| e.values == values).min_by(|a, b| a.cost.total_cmp(&b.cost));
    let (cost, terms) = match found {
        Some(e) => (e.cost, e.terms.clone()),
        None => {
            let (cost, _, terms, _) = problem.evaluate(&best)?;
            (cost, terms)
        }
    };
    let n = evaluations.len();
    trace.extend(evaluations);
    Ok(FitResult { values, cost, terms, evaluations: n, seconds: clock.elapsed().as_secs_f64() })
}

/// The seed of refit `j`'s random numbers under the plan's master seed.
pub fn refit_seed(master: u64, j: u32) -> u64 {
    stream_seed(master, Stream::Statistics, 0xCA11_0000 + j as u64)
}

/// The targets redrawn within their own sampling errors, for refit `j`: a parametric
/// bootstrap of the measurements, the colony's targets drawn together from their measured
/// covariance ([`Targets::colony_covariances`] at the fit, `at_fit`).
pub fn redraw(targets: &Targets, master: u64, j: u32, at_fit: &Simulated) -> Targets {
    let mut rng = stream(master, Stream::Statistics, 0xCA12_0000 + j as u64);
    let mut z = || -> f64 { StandardNormal.sample(&mut rng) };
    let mut t = targets.clone();
    if let Some(e) = t.e0.as_mut() {
        let mean = (e.mean + z() * e.sd / e.n.sqrt()).max(1.0);
        if let super::objective::Reference::Geometric(_) = e.reference {
            e.reference = super::objective::Reference::Geometric(mean);
        }
        e.mean = mean;
    }
    let (measured, _) = targets.colony_covariances(at_fit);
    let p = t.colony.len();
    let draws = nalgebra::DVector::from_fn(p, |_, _| z());
    let shift = match measured.clone().cholesky() {
        Some(ch) => ch.l() * draws,
        None => nalgebra::DVector::from_fn(p, |i, _| measured[(i, i)].max(0.0).sqrt() * draws[i]),
    };
    for (c, dx) in t.colony.iter_mut().zip(shift.iter()) {
        c.value += dx;
    }
    t
}

/// The uncertainty from the distance's curvature at the fit `at` (values), on the main fit's
/// random numbers `seed`: [`curvature::probes`] evaluated (into `trace`, as fit 0), then the
/// quadratic surface through them and the earlier evaluations of fit 0 near the fit. Each
/// parameter's spread is in its own units; `None` when no surface could be fitted.
pub fn curvature(
    plan: &Plan,
    targets: &Targets,
    at: &[f64],
    seed: u64,
    trace: &mut Vec<Evaluation>,
    progress: &dyn Fn(&Evaluation),
) -> Result<Option<Vec<Spread>>, CalibrateError> {
    let h = plan.optimiser.curvature_step;
    let unit: Vec<f64> = plan.parameter.iter().zip(at).map(|(p, &v)| p.unit(v).clamp(0.0, 1.0)).collect();
    for u in curvature::probes(&unit, h) {
        let (cost, values, terms, _) =
            Problem { plan, targets, seed, fit: 0, trace: RefCell::default(), failed: RefCell::default(), progress }
                .evaluate(&u)?;
        let e = Evaluation { fit: 0, values, cost, terms };
        progress(&e);
        trace.push(e);
    }
    let points: Vec<(Vec<f64>, f64)> = trace
        .iter()
        .filter(|e| e.fit == 0)
        .map(|e| (plan.parameter.iter().zip(&e.values).map(|(p, &v)| p.unit(v)).collect(), e.cost))
        .collect();
    Ok(curvature::spread(&points, &unit, 2.0 * h).map(|s| {
        s.into_iter()
            .zip(&plan.parameter)
            // From the unit cube back to the parameter's own scale.
            .map(|(s, p)| match s {
                Spread::Sd(u) => Spread::Sd(u * (p.max - p.min)),
                undetermined => undetermined,
            })
            .collect()
    }))
}
