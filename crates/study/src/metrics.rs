//! A campaign's headline figures by name: what sensitivity analyses, calibrations and the
//! ranges over many campaigns are computed on.

use crate::analysis::{self, E2Findings};
use crate::campaign::Campaign;
use crate::stats;

/// Every metric: name, and what it is.
pub const METRICS: &[(&str, &str)] = &[
    ("e0_mean_s", "E0: mean time to find a prey over the trials that found it, s"),
    ("e0_found", "E0: share of the trials that found their prey before the cap"),
    ("nu_base", "E2: mean final ν of the base runs, prey per robot-hour"),
    ("nu_control", "E2: mean final ν of the control runs, prey per robot-hour"),
    ("nu_ratio", "E2: nu_base / nu_control"),
    ("retrieved_base", "E2: mean prey retrieved per base run"),
    ("retrieved_control", "E2: mean prey retrieved per control run"),
    ("retrieved_fraction_base", "E2: prey retrieved over prey appeared, base runs"),
    ("retrieved_fraction_control", "E2: prey retrieved over prey appeared, control runs"),
    ("searching_base", "E2: mean robots searching over 1000–2400 s, base runs"),
    ("searching_control", "E2: mean robots searching over 1000–2400 s, control runs"),
    ("prey_in_arena_base", "E2: mean prey in the arena over 1000–2400 s, base runs"),
    ("prey_in_arena_control", "E2: mean prey in the arena over 1000–2400 s, control runs"),
    ("loafer_share", "E2: share of final P_l at or below 0.025 in the base runs"),
    ("sign_test_from_s", "E2: first time from which the sign test on ν is significant to the end, s"),
    ("chi2_p", "E2: p-value of the χ² test of homogeneity of the forager probability"),
    ("e1_all_p_min_vdr_s", "E1: when the last robot reached P_min under VDR, s (none if one never did)"),
    ("e1_all_p_min_fdr_s", "E1: when the last robot reached P_min under FDR, s"),
];

/// The thesis's measurements of the calibration data (E0 and the control colony), by
/// metric: what a campaign's ranges are compared with. The adaptive runs' measurements are
/// kept aside to judge the calibrated model and are not here.
pub const THESIS: &[(&str, f64)] = &[
    ("e0_mean_s", analysis::e0::THESIS_E0_MEAN_S),
    ("retrieved_control", 12.8),
    ("retrieved_fraction_control", 128.0 / 169.0),
    ("searching_control", 3.63),
    ("prey_in_arena_control", 3.49),
    ("nu_control", 4.39),
];

/// A campaign's metrics, in the order of [`METRICS`]; `None` where a metric has no data
/// (no trial found its prey, no duty time, no significant time).
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// The values.
    pub values: Vec<Option<f64>>,
}

impl Metrics {
    /// The metrics of a campaign (E1's are `None` if it did not run E1); `seed` seeds the
    /// Monte Carlo tests.
    pub fn of(c: &Campaign, seed: u64) -> Metrics {
        let (_, e) = analysis::e2(&c.pairs(), seed);
        Metrics::with_findings(c, &e)
    }

    /// The metrics of a campaign whose E2 has been analysed already (into `e`, with the
    /// seed [`Metrics::of`] would be given).
    pub(crate) fn with_findings(c: &Campaign, e: &E2Findings) -> Metrics {
        let times: Vec<f64> = analysis::e0::found(&c.e0, c.e0_cap_s);
        let e1 = c.e1.as_ref().map(|(v, f)| (analysis::e1::all_reached_p_min(v), analysis::e1::all_reached_p_min(f)));
        Metrics::from_parts(&times, c.e0.len(), e, e1.unwrap_or((None, None)))
    }

    fn from_parts(times: &[f64], trials: usize, e: &E2Findings, e1: (Option<f64>, Option<f64>)) -> Metrics {
        let some = |v: f64| v.is_finite().then_some(v);
        let values = METRICS
            .iter()
            .map(|(name, _)| match *name {
                "e0_mean_s" => (!times.is_empty()).then(|| stats::mean(times)),
                "e0_found" => (trials > 0).then(|| times.len() as f64 / trials as f64),
                "nu_base" => some(e.final_nu.0),
                "nu_control" => some(e.final_nu.1),
                "nu_ratio" => some(e.final_nu.0 / e.final_nu.1),
                "retrieved_base" => some(e.retrieved.0),
                "retrieved_control" => some(e.retrieved.1),
                "retrieved_fraction_base" => e.retrieved_fraction.0,
                "retrieved_fraction_control" => e.retrieved_fraction.1,
                "searching_base" => e.activity.searching.0,
                "searching_control" => e.activity.searching.1,
                "prey_in_arena_base" => e.activity.prey_in_arena.0,
                "prey_in_arena_control" => e.activity.prey_in_arena.1,
                "loafer_share" => some(e.loafer_share),
                "sign_test_from_s" => e.significant_from_s,
                "chi2_p" => (e.chi2.df > 0).then_some(e.chi2.p).and_then(some),
                "e1_all_p_min_vdr_s" => e1.0,
                "e1_all_p_min_fdr_s" => e1.1,
                other => unreachable!("metric {other} has no definition"),
            })
            .collect();
        Metrics { values }
    }

    /// The value of metric `name`, if it is one and has data.
    pub fn get(&self, name: &str) -> Option<f64> {
        METRICS.iter().position(|(n, _)| *n == name).and_then(|k| self.values[k])
    }
}

/// Whether `name` is a metric.
pub fn is_metric(name: &str) -> bool {
    METRICS.iter().any(|(n, _)| *n == name)
}
