//! The distance between measured and simulated data that a calibration minimises.
//!
//! Every colony observable contributes z², with z its simulated mean's distance from the
//! measured one in units of their combined sampling error (the measured between-run sd over
//! the measured runs, the simulated one over the simulated runs; the simulated sd stands in
//! for a measured one that was not recorded). E0 contributes its mean the same way (a
//! geometric distribution's sd equals its mean), or, declared a constraint, nothing inside
//! its tolerance and a steep penalty outside; and the Kolmogorov–Smirnov distance between
//! the simulated and the measured distribution of times (the geometric with the measured
//! mean when only a summary was measured), in units of its 5 % critical value for the
//! measured trials.

use super::observe::{OBSERVABLES, Simulated, summarise};
use super::plan::{Data, Plan};
use crate::logs::Trial;
use crate::stats::{self, Geometric};

/// The measured distribution of E0's times.
#[derive(Clone, Debug, PartialEq)]
pub enum Reference {
    /// Only a mean was measured: the geometric distribution with that mean (the thesis's
    /// finding).
    Geometric(f64),
    /// Measured trials: their Kaplan–Meier distribution (unfound trials right-censored).
    Trials(Vec<Trial>),
}

impl Reference {
    /// The distribution function at `t`.
    pub fn cdf(&self, t: f64) -> f64 {
        match self {
            Reference::Geometric(m) => Geometric::with_mean(*m).cdf(t),
            Reference::Trials(trials) => kaplan_meier(trials, t),
        }
    }
}

/// The Kaplan–Meier estimate of P(T ≤ t) from trials some of which were censored.
pub fn kaplan_meier(trials: &[Trial], t: f64) -> f64 {
    let mut times: Vec<(f64, bool)> = trials.iter().map(|x| (x.time_s, x.found)).collect();
    // Events before censorings at equal times, as usual.
    times.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
    let mut at_risk = times.len() as f64;
    let mut survive = 1.0;
    for (time, found) in times {
        if time > t {
            break;
        }
        if found {
            survive *= 1.0 - 1.0 / at_risk;
        }
        at_risk -= 1.0;
    }
    1.0 - survive
}

/// The E0 targets.
#[derive(Clone, Debug, PartialEq)]
pub struct E0Target {
    /// Measured mean time to find, s.
    pub mean: f64,
    /// Its between-trial sd, s.
    pub sd: f64,
    /// Measured trials.
    pub n: f64,
    /// The mean is a constraint with this relative tolerance.
    pub constraint: Option<f64>,
    /// The measured distribution.
    pub reference: Reference,
}

/// One colony target.
#[derive(Clone, Debug, PartialEq)]
pub struct ColonyTarget {
    /// Which observable ([`OBSERVABLES`]).
    pub name: &'static str,
    /// The measured mean.
    pub value: f64,
    /// The measured between-run sd, if known.
    pub sd: Option<f64>,
    /// Measured runs.
    pub n: f64,
}

/// Everything a candidate is compared with.
#[derive(Clone, Debug, PartialEq)]
pub struct Targets {
    /// E0's, if the plan has them.
    pub e0: Option<E0Target>,
    /// The colony's.
    pub colony: Vec<ColonyTarget>,
}

/// One term of the distance.
#[derive(Clone, Debug, PartialEq)]
pub struct Term {
    /// What it compares (`e0_mean`, `e0_ks`, or a colony observable).
    pub name: String,
    /// The measured value.
    pub measured: f64,
    /// The simulated value.
    pub simulated: f64,
    /// Its contribution to the distance.
    pub value: f64,
}

impl Targets {
    /// The targets of a plan from its summaries or the data it names.
    pub fn new(plan: &Plan, data: &Data) -> Targets {
        let e0 = plan.e0.as_ref().map(|e| {
            let constraint = e.constraint.then_some(e.tolerance);
            match &data.e0_trials {
                Some(trials) => {
                    let found: Vec<f64> = trials.iter().filter(|t| t.found).map(|t| t.time_s).collect();
                    let mean = if found.is_empty() { 0.0 } else { stats::mean(&found) };
                    let sd = if found.len() > 1 { stats::sd(&found) } else { mean };
                    E0Target {
                        mean,
                        sd,
                        n: found.len().max(1) as f64,
                        constraint,
                        reference: Reference::Trials(trials.clone()),
                    }
                }
                None => {
                    let mean = e.mean_s.unwrap_or(1.0);
                    E0Target {
                        mean,
                        sd: mean,
                        n: e.n.unwrap_or(1) as f64,
                        constraint,
                        reference: Reference::Geometric(mean),
                    }
                }
            }
        });
        let mut colony = Vec::new();
        if let Some(c) = &plan.colony {
            match &data.colony_runs {
                Some(runs) => {
                    let obs: Vec<_> = runs.iter().map(|r| super::observe::ColonyObs::of(r, c.window_s)).collect();
                    for name in OBSERVABLES {
                        if let Some((value, sd)) = summarise(&obs, name) {
                            colony.push(ColonyTarget { name, value, sd: Some(sd), n: obs.len() as f64 });
                        }
                    }
                }
                None => {
                    let given = [&c.searching, &c.prey_in_arena, &c.retrieved_fraction, &c.nu];
                    for (name, m) in OBSERVABLES.iter().zip(given) {
                        if let Some(m) = m {
                            colony.push(ColonyTarget { name, value: m.value, sd: m.sd, n: c.measured_runs as f64 });
                        }
                    }
                }
            }
        }
        Targets { e0, colony }
    }

    /// The terms of the distance of `sim` from the targets.
    pub fn terms(&self, sim: &Simulated) -> Vec<Term> {
        let mut terms = Vec::new();
        if let Some(e) = &self.e0 {
            // Unfound trials count at the cap: the mean is then a lower bound, never flattering.
            let times: Vec<f64> = sim.e0.iter().map(|t| t.unwrap_or(sim.e0_cap_s)).collect();
            let m = stats::mean(&times);
            let value = match e.constraint {
                Some(tol) => {
                    let excess = ((m / e.mean - 1.0).abs() - tol).max(0.0);
                    100.0 * (excess / tol).powi(2)
                }
                None => {
                    let se = (e.sd * e.sd / e.n + stats::sd(&times).powi(2) / times.len() as f64).sqrt();
                    ((m - e.mean) / se.max(1e-9)).powi(2)
                }
            };
            terms.push(Term { name: "e0_mean".into(), measured: e.mean, simulated: m, value });
            let d = ks_distance(&sim.e0, &e.reference);
            let critical = 1.358 * (1.0 / e.n + 1.0 / times.len() as f64).sqrt();
            terms.push(Term { name: "e0_ks".into(), measured: 0.0, simulated: d, value: (d / critical).powi(2) });
        }
        for t in &self.colony {
            let Some((m, sd_sim)) = summarise(&sim.colony, t.name) else {
                terms.push(Term { name: t.name.into(), measured: t.value, simulated: f64::NAN, value: 1e6 });
                continue;
            };
            let sd_meas = t.sd.unwrap_or(sd_sim);
            let se = (sd_meas * sd_meas / t.n + sd_sim * sd_sim / sim.colony.len() as f64).sqrt();
            let se = se.max(1e-6 * t.value.abs().max(1e-9));
            terms.push(Term {
                name: t.name.into(),
                measured: t.value,
                simulated: m,
                value: ((m - t.value) / se).powi(2),
            });
        }
        terms
    }
}

/// sup |F_sim − F_ref| over every jump of the simulated distribution (unfound trials never
/// jump, so F_sim stays below 1 when some are unfound).
pub fn ks_distance(sim: &[Option<f64>], reference: &Reference) -> f64 {
    let mut x: Vec<f64> = sim.iter().flatten().copied().collect();
    x.sort_by(f64::total_cmp);
    let n = sim.len().max(1) as f64;
    let mut d: f64 = 0.0;
    for (i, &v) in x.iter().enumerate() {
        let f = reference.cdf(v);
        let before = reference.cdf(v - 1e-9);
        d = d.max(((i + 1) as f64 / n - f).abs()).max((before - i as f64 / n).abs());
    }
    if let Reference::Trials(trials) = reference {
        // The reference's own jumps, where the simulated function is flat.
        for t in trials.iter().filter(|t| t.found) {
            let fs = x.partition_point(|&v| v <= t.time_s) as f64 / n;
            d = d.max((fs - reference.cdf(t.time_s)).abs());
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(time_s: f64, found: bool) -> Trial {
        Trial { robot: String::new(), time_s, found }
    }

    #[test]
    fn kaplan_meier_counts_censored_trials_as_at_risk_until_censored() {
        // Times 1, 2 (censored), 3, 4: S drops to 3/4 at 1, stays at 2, then ×(1 − 1/2) at 3
        // (two at risk), then to 0 at 4.
        let t = [trial(1.0, true), trial(2.0, false), trial(3.0, true), trial(4.0, true)];
        assert!((kaplan_meier(&t, 0.5) - 0.0).abs() < 1e-12);
        assert!((kaplan_meier(&t, 1.0) - 0.25).abs() < 1e-12);
        assert!((kaplan_meier(&t, 2.5) - 0.25).abs() < 1e-12);
        assert!((kaplan_meier(&t, 3.0) - (1.0 - 0.75 * 0.5)).abs() < 1e-12);
        assert!((kaplan_meier(&t, 4.0) - 1.0).abs() < 1e-12);
        // Without censoring it is the empirical distribution function.
        let u = [trial(2.0, true), trial(1.0, true)];
        assert!((kaplan_meier(&u, 1.5) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn ks_distance_matches_the_one_sample_test_and_sees_unfound_trials() {
        let g = Geometric::with_mean(100.0);
        let times = [12.0, 55.5, 80.0, 140.0, 230.0, 31.0, 99.0];
        let sim: Vec<Option<f64>> = times.iter().map(|&t| Some(t)).collect();
        let d = ks_distance(&sim, &Reference::Geometric(100.0));
        let reference = stats::ks_one_sample(&times, |v| g.cdf(v)).statistic;
        assert!((d - reference).abs() < 1e-9, "{d} vs {reference}");
        // Half the trials unfound: the simulated function never passes 1/2.
        let half: Vec<Option<f64>> = vec![Some(1.0), None];
        let d = ks_distance(&half, &Reference::Trials(vec![trial(1.0, true), trial(2.0, true)]));
        assert!((d - 0.5).abs() < 1e-12, "{d}");
    }
}
