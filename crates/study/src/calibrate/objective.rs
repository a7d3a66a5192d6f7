//! The distance between measured and simulated data that a calibration minimises.
//!
//! The colony's observables contribute together, as the squared Mahalanobis distance
//! dᵀ C⁻¹ d between the simulated and the measured means, with C the covariance of that
//! difference: the measured runs' covariance over their number plus the simulated runs'
//! over theirs. The observables are correlated (prey retrieved, prey left lying and ν all
//! follow the same retrievals), and counting each as an independent z² would count the
//! same evidence several times and make the fit overconfident. Where the measured runs are
//! only summaries, their covariance is the simulated runs' correlation scaled by the
//! measured sds (the simulated sd stands in for a measured one that was not recorded).
//! E0 contributes its mean as a z² (a geometric distribution's sd equals its mean), or,
//! declared a constraint, nothing inside its tolerance and a steep penalty outside; and the
//! Kolmogorov–Smirnov distance between the simulated and the measured distribution of times
//! (the geometric with the measured mean when only a summary was measured), in units of its
//! 5 % critical value for the measured trials.

use super::observe::{ColonyObs, OBSERVABLES, Simulated, summarise};
use super::plan::{Data, Plan};
use crate::logs::Trial;
use crate::stats::{self, Geometric};
use nalgebra::{DMatrix, DVector};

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
    /// The measured runs' covariance between the colony targets (in their order, one run's
    /// values against another's, not divided by the runs), when runs were measured.
    pub colony_cov: Option<DMatrix<f64>>,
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
        let mut colony_cov = None;
        if let Some(c) = &plan.colony {
            match &data.colony_runs {
                Some(runs) => {
                    let obs: Vec<_> = runs.iter().map(|r| ColonyObs::of(r, c.window_s)).collect();
                    for name in OBSERVABLES {
                        if let Some((value, sd)) = summarise(&obs, name) {
                            colony.push(ColonyTarget { name, value, sd: Some(sd), n: obs.len() as f64 });
                        }
                    }
                    let names: Vec<&str> = colony.iter().map(|t| t.name).collect();
                    colony_cov = covariance(&obs, &names);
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
        Targets { e0, colony, colony_cov }
    }

    /// The covariance of the measured colony means (the measured runs' covariance over
    /// their number; without measured runs, the simulated runs' correlation scaled by the
    /// measured sds, the simulated ones standing in where none was given), and of the
    /// simulated means, both in the order of [`Targets::colony`].
    pub fn colony_covariances(&self, sim: &Simulated) -> (DMatrix<f64>, DMatrix<f64>) {
        let names: Vec<&str> = self.colony.iter().map(|t| t.name).collect();
        let p = names.len();
        let n_sim = sim.colony.len().max(1) as f64;
        let sim_sd: Vec<f64> = names.iter().map(|n| summarise(&sim.colony, n).map_or(0.0, |s| s.1)).collect();
        let sim_cov = covariance(&sim.colony, &names)
            .unwrap_or_else(|| DMatrix::from_fn(p, p, |i, j| if i == j { sim_sd[i] * sim_sd[i] } else { 0.0 }));
        let n = |i: usize| self.colony[i].n.max(1.0);
        let measured = match &self.colony_cov {
            Some(c) => DMatrix::from_fn(p, p, |i, j| c[(i, j)] / (n(i) * n(j)).sqrt()),
            None => {
                let sd: Vec<f64> = (0..p).map(|i| self.colony[i].sd.unwrap_or(sim_sd[i])).collect();
                let corr = |i: usize, j: usize| {
                    let v = sim_cov[(i, i)] * sim_cov[(j, j)];
                    if i == j {
                        1.0
                    } else if v > 0.0 {
                        sim_cov[(i, j)] / v.sqrt()
                    } else {
                        0.0
                    }
                };
                DMatrix::from_fn(p, p, |i, j| corr(i, j) * sd[i] * sd[j] / (n(i) * n(j)).sqrt())
            }
        };
        (measured, sim_cov / n_sim)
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
        terms.extend(self.colony_terms(sim));
        terms
    }

    /// The colony's terms: each target's share dᵢ·(C⁻¹d)ᵢ of the Mahalanobis distance
    /// (a share may be negative where correlated targets pull opposite ways; the shares sum
    /// to the distance). A target the simulation gives no value for costs 10⁶.
    fn colony_terms(&self, sim: &Simulated) -> Vec<Term> {
        let means: Vec<Option<f64>> = self.colony.iter().map(|t| summarise(&sim.colony, t.name).map(|s| s.0)).collect();
        let (measured, simulated) = self.colony_covariances(sim);
        let have: Vec<usize> = (0..self.colony.len()).filter(|&i| means[i].is_some()).collect();
        let k = have.len();
        let d = DVector::from_fn(k, |a, _| means[have[a]].unwrap_or(0.0) - self.colony[have[a]].value);
        let mut c = DMatrix::from_fn(k, k, |a, b| measured[(have[a], have[b])] + simulated[(have[a], have[b])]);
        for a in 0..k {
            // A floor on each variance, so that a target no run varies in stays finite.
            let floor = (1e-6 * self.colony[have[a]].value.abs().max(1e-9)).powi(2);
            c[(a, a)] = c[(a, a)].max(floor);
        }
        let w = match c.clone().cholesky() {
            Some(ch) => ch.solve(&d),
            // Not positive definite (fewer runs than targets, say): the targets independent.
            None => DVector::from_fn(k, |a, _| d[a] / c[(a, a)]),
        };
        self.colony
            .iter()
            .enumerate()
            .map(|(i, t)| match have.iter().position(|&h| h == i) {
                Some(a) => {
                    Term { name: t.name.into(), measured: t.value, simulated: d[a] + t.value, value: d[a] * w[a] }
                }
                None => Term { name: t.name.into(), measured: t.value, simulated: f64::NAN, value: 1e6 },
            })
            .collect()
    }
}

/// One run's value of observable `name` (retrieved fraction: that run's own).
fn per_run(o: &ColonyObs, name: &str) -> Option<f64> {
    match name {
        "searching" => o.searching,
        "prey_in_arena" => o.prey_in_arena,
        "nu" => o.nu,
        "retrieved_fraction" => o.appeared.filter(|&a| a > 0).map(|a| o.retrieved as f64 / a as f64),
        _ => None,
    }
}

/// The covariance between observables `names` over the runs that have them all (`None`
/// with fewer than two such runs).
pub fn covariance(obs: &[ColonyObs], names: &[&str]) -> Option<DMatrix<f64>> {
    let rows: Vec<Vec<f64>> =
        obs.iter().filter_map(|o| names.iter().map(|n| per_run(o, n)).collect::<Option<Vec<f64>>>()).collect();
    if rows.len() < 2 {
        return None;
    }
    let p = names.len();
    let n = rows.len() as f64;
    let mean: Vec<f64> = (0..p).map(|i| rows.iter().map(|r| r[i]).sum::<f64>() / n).collect();
    Some(DMatrix::from_fn(p, p, |i, j| {
        rows.iter().map(|r| (r[i] - mean[i]) * (r[j] - mean[j])).sum::<f64>() / (n - 1.0)
    }))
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

    fn obs(searching: f64, prey: f64) -> ColonyObs {
        ColonyObs { searching: Some(searching), prey_in_arena: Some(prey), retrieved: 0, appeared: None, nu: None }
    }

    #[test]
    fn correlated_colony_targets_count_once_as_a_mahalanobis_distance() {
        // Simulated runs in which prey in the arena follows robots searching closely.
        let runs = [(3.5, 2.0), (3.7, 2.5), (3.6, 2.1), (3.9, 3.1), (3.4, 1.6), (3.8, 2.9)];
        let sim = Simulated { e0: vec![], e0_cap_s: 0.0, colony: runs.iter().map(|&(a, b)| obs(a, b)).collect() };
        let target = |name, value, sd| ColonyTarget { name, value, sd: Some(sd), n: 10.0 };
        let targets = Targets {
            e0: None,
            colony: vec![target("searching", 3.5, 0.2), target("prey_in_arena", 1.9, 0.6)],
            colony_cov: None,
        };
        // By hand: means, covariances of the simulated runs, the measured one from the
        // simulated correlation and the measured sds, then d C⁻¹ d for two targets.
        let n = runs.len() as f64;
        let (ma, mb) = (runs.iter().map(|r| r.0).sum::<f64>() / n, runs.iter().map(|r| r.1).sum::<f64>() / n);
        let cov = |f: &dyn Fn(&(f64, f64)) -> f64, g: &dyn Fn(&(f64, f64)) -> f64, mf: f64, mg: f64| {
            runs.iter().map(|r| (f(r) - mf) * (g(r) - mg)).sum::<f64>() / (n - 1.0)
        };
        let (saa, sbb, sab) =
            (cov(&|r| r.0, &|r| r.0, ma, ma), cov(&|r| r.1, &|r| r.1, mb, mb), cov(&|r| r.0, &|r| r.1, ma, mb));
        let rho = sab / (saa * sbb).sqrt();
        let c11 = 0.04 / 10.0 + saa / n;
        let c22 = 0.36 / 10.0 + sbb / n;
        let c12 = rho * 0.2 * 0.6 / 10.0 + sab / n;
        let (d1, d2) = (ma - 3.5, mb - 1.9);
        let expected = (d1 * d1 * c22 - 2.0 * d1 * d2 * c12 + d2 * d2 * c11) / (c11 * c22 - c12 * c12);
        let terms = targets.terms(&sim);
        let total: f64 = terms.iter().map(|t| t.value).sum();
        assert!((total - expected).abs() < 1e-9 * expected, "{total} vs {expected}");
        assert!(rho > 0.9);
        // Both simulated above their targets, as their correlation makes likely: counted as
        // independent z², the same evidence would weigh more.
        let independent = d1 * d1 / c11 + d2 * d2 / c22;
        assert!(independent > 1.5 * total, "{independent} vs {total}");
        // With a measured covariance that is diagonal and no simulated correlation, each
        // target is its own z² again.
        let flat = Simulated { colony: vec![obs(3.6, 2.0), obs(3.6, 3.0), obs(3.8, 2.5), obs(3.4, 2.5)], ..sim };
        let diag =
            Targets { colony_cov: Some(DMatrix::from_diagonal(&DVector::from_vec(vec![0.04, 0.36]))), ..targets };
        let t = diag.terms(&flat);
        let z1 = (3.6f64 - 3.5).powi(2) / (0.004 + (0.08 / 3.0) / 4.0);
        assert!((t[0].value - z1).abs() < 1e-9, "{} vs {z1}", t[0].value);
        let z2 = (2.5f64 - 1.9).powi(2) / (0.036 + (0.5 / 3.0) / 4.0);
        assert!((t[1].value - z2).abs() < 1e-9, "{} vs {z2}", t[1].value);
    }
}
