//! Rules that adapt a robot's probability of leaving the nest, P_l (docs/model.md §7.9).
//!
//! A rule sees only the robot's own outcomes: a success (a prey retrieved) or a failure
//! (a search given up after T_L). [`Rule`] gathers the rules of the thesis behind the
//! [`LeavingRule`] trait; a study of another rule implements the trait and drives a
//! [`crate::Controller`] with it.

use crate::log::{Event, EventKind};
use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use serde::{Deserialize, Serialize};

/// A rule for the probability of leaving the nest.
pub trait LeavingRule {
    /// The current probability, drawn against once a second while resting.
    fn probability(&self) -> f64;
    /// Called when the robot deposits a prey in the nest.
    fn on_success(&mut self);
    /// Called when the robot gives up a search after T_L.
    fn on_failure(&mut self);
    /// The rule and constants the robot reports in its log upload's header
    /// (the upload header of the uplink module), from which the analysis replays P_l.
    fn params(&self) -> LeavingParams;
}

/// Which rule a robot uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RuleKind {
    /// Variable Delta Rule: the step grows with the length of a run of successes or failures.
    Vdr,
    /// Fixed Delta Rule: P_l ± Δ on each success or failure.
    Fdr,
    /// P_l fixed at `constant_p`.
    Constant,
    /// P_l follows the robot's own estimate of its success rate from its totals of
    /// successes and failures (see [`HistoryTotals`]).
    HistoryTotals,
}

preyswarm_params::names!(RuleKind, "leaving rule", [
    Vdr => "vdr",
    Fdr => "fdr",
    Constant => "constant",
    HistoryTotals => "history-totals",
]);

impl RuleKind {
    /// The rule's code in the log upload's header (constant 2). Codes are fixed once
    /// given: a new rule takes a new code, and no code is ever reused.
    pub fn code(self) -> u32 {
        match self {
            RuleKind::Vdr => 0,
            RuleKind::Fdr => 1,
            RuleKind::Constant => 2,
            RuleKind::HistoryTotals => 3,
        }
    }

    /// The rule of a header code, if it names one.
    pub fn from_code(code: u32) -> Option<RuleKind> {
        RuleKind::ALL.into_iter().find(|k| k.code() == code)
    }
}

/// The parameters of the leaving rules, with the thesis's values as defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeavingParams {
    /// The rule.
    pub rule: RuleKind,
    /// P_init: the probability at the start (0.033: a mean rest of 30 s).
    pub p_init: f64,
    /// P_min: the lower bound (0.0015: a mean rest of about 667 s; never 0).
    pub p_min: f64,
    /// P_max: the upper bound (0.05: a mean rest of 20 s).
    pub p_max: f64,
    /// Δ: the step.
    pub delta: f64,
    /// The probability of the constant rule (1 in the thesis's control colony).
    pub constant_p: f64,
}

impl Default for LeavingParams {
    fn default() -> Self {
        LeavingParams { rule: RuleKind::Vdr, p_init: 0.033, p_min: 0.0015, p_max: 0.05, delta: 0.005, constant_p: 1.0 }
    }
}

impl Params for LeavingParams {
    const PARAMS: &'static [Param] = &[
        Param::new("rule", "", "the leaving rule: vdr, fdr, constant or history-totals", Provenance::Thesis),
        Param::new(
            "p_init",
            "per s",
            "P_init, the leaving probability at the start (a mean rest of 30 s)",
            Provenance::Thesis,
        )
        .range(0.0, 1.0),
        Param::new(
            "p_min",
            "per s",
            "P_min, its lower bound (a mean rest of about 667 s; never 0)",
            Provenance::Thesis,
        )
        .above(0.0, 1.0),
        Param::new("p_max", "per s", "P_max, its upper bound (a mean rest of 20 s)", Provenance::Thesis)
            .range(0.0, 1.0),
        Param::new("delta", "per s", "Δ, the step of VDR and FDR", Provenance::Thesis).range(0.0, 1.0),
        Param::new("constant_p", "per s", "P_l of the constant rule (1 in the control colony)", Provenance::Thesis)
            .range(0.0, 1.0),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        if self.p_min > self.p_max {
            return Err(c.fail("p_min", self.p_min, &format!("must not exceed {} ({})", c.key("p_max"), self.p_max)));
        }
        c.within(
            "p_init",
            self.p_init,
            self.p_min,
            self.p_max,
            &format!("must be within [{}, {}] = [{}, {}]", c.key("p_min"), c.key("p_max"), self.p_min, self.p_max),
        )?;
        if self.rule == RuleKind::Constant || self.constant_p != 1.0 {
            c.within("constant_p", self.constant_p, f64::MIN_POSITIVE, 1.0, "must be in (0, 1]")?;
        }
        Ok(())
    }
}

impl LeavingParams {
    /// A fresh rule in its initial state.
    pub fn build(&self) -> Rule {
        match self.rule {
            RuleKind::Vdr => Rule::Vdr(Vdr::new(self)),
            RuleKind::Fdr => Rule::Fdr(Fdr::new(self)),
            RuleKind::Constant => Rule::Constant(Constant { p: self.constant_p, params: *self }),
            RuleKind::HistoryTotals => Rule::HistoryTotals(HistoryTotals::new(self)),
        }
    }
}

/// A robot's P_l replayed from its log with `rule` in its initial state: (cycle from which
/// it holds, P_l) after each retrieval and timeout, starting with (0, P_init). This is how
/// the analyses see P_l, and how a run reports when a robot reached P_min.
pub fn replay<R: LeavingRule>(mut rule: R, log: &[Event]) -> Vec<(u32, f64)> {
    let mut out = vec![(0, rule.probability())];
    for e in log {
        match e.kind {
            EventKind::Retrieval => rule.on_success(),
            EventKind::Timeout => rule.on_failure(),
            EventKind::Exit => continue,
        }
        out.push((e.cycle, rule.probability()));
    }
    out
}

/// The first cycle from which a [`replay`] is at or below `p_min`, if it gets there: when
/// the robot "reached P_min" (docs/model.md §7.12).
pub fn reached_p_min(replay: &[(u32, f64)], p_min: f64) -> Option<u32> {
    replay.iter().find(|x| x.1 <= p_min).map(|x| x.0)
}

/// The Variable Delta Rule of the thesis.
#[derive(Clone, Debug, PartialEq)]
pub struct Vdr {
    p: f64,
    params: LeavingParams,
    successes: u32,
    failures: u32,
}

impl Vdr {
    /// Starts at P_init with no successes or failures.
    pub fn new(params: &LeavingParams) -> Vdr {
        Vdr { p: params.p_init, params: *params, successes: 0, failures: 0 }
    }
    /// The current run of consecutive successes.
    pub fn successes(&self) -> u32 {
        self.successes
    }
    /// The current run of consecutive failures.
    pub fn failures(&self) -> u32 {
        self.failures
    }
}

impl LeavingRule for Vdr {
    fn probability(&self) -> f64 {
        self.p
    }
    fn on_success(&mut self) {
        self.successes += 1;
        self.failures = 0;
        self.p = (self.p + self.successes as f64 * self.params.delta).min(self.params.p_max);
    }
    fn on_failure(&mut self) {
        self.failures += 1;
        self.successes = 0;
        self.p = (self.p - self.failures as f64 * self.params.delta).max(self.params.p_min);
    }
    fn params(&self) -> LeavingParams {
        self.params
    }
}

/// The Fixed Delta Rule.
#[derive(Clone, Debug, PartialEq)]
pub struct Fdr {
    p: f64,
    params: LeavingParams,
}

impl Fdr {
    /// Starts at P_init.
    pub fn new(params: &LeavingParams) -> Fdr {
        Fdr { p: params.p_init, params: *params }
    }
}

impl LeavingRule for Fdr {
    fn probability(&self) -> f64 {
        self.p
    }
    fn on_success(&mut self) {
        self.p = (self.p + self.params.delta).min(self.params.p_max);
    }
    fn on_failure(&mut self) {
        self.p = (self.p - self.params.delta).max(self.params.p_min);
    }
    fn params(&self) -> LeavingParams {
        self.params
    }
}

/// A fixed probability that no outcome changes.
#[derive(Clone, Debug, PartialEq)]
pub struct Constant {
    /// The probability.
    pub p: f64,
    /// The constants it reports (`constant_p` is `p`; the others are carried unused).
    pub params: LeavingParams,
}

impl LeavingRule for Constant {
    fn probability(&self) -> f64 {
        self.p
    }
    fn on_success(&mut self) {}
    fn on_failure(&mut self) {}
    fn params(&self) -> LeavingParams {
        LeavingParams { constant_p: self.p, ..self.params }
    }
}

/// The history-totals rule (the thesis's §5.1 idea of rules that use more of the robot's
/// history; docs/model.md §7.9): P_l is the robot's estimate of its own success rate,
/// mapped linearly onto [P_min, P_max]. After S successes and F failures,
///
/// P_l = P_min + (P_max − P_min) · (S + a) / (S + F + 2),
///
/// Laplace's rule of succession with a prior of weight 2 centred where P_init lies:
/// a = 2 (P_init − P_min) / (P_max − P_min), so that P_l starts at P_init. Unlike VDR and
/// FDR its steps shrink as its history grows (as 1 / (S + F + 2)): it settles, and
/// re-adapts ever more slowly when the environment changes.
#[derive(Clone, Debug, PartialEq)]
pub struct HistoryTotals {
    params: LeavingParams,
    successes: u32,
    failures: u32,
}

impl HistoryTotals {
    /// Starts at P_init with no history.
    pub fn new(params: &LeavingParams) -> HistoryTotals {
        HistoryTotals { params: *params, successes: 0, failures: 0 }
    }
}

impl LeavingRule for HistoryTotals {
    fn probability(&self) -> f64 {
        let p = &self.params;
        let span = p.p_max - p.p_min;
        if span <= 0.0 {
            return p.p_min;
        }
        let a = 2.0 * (p.p_init - p.p_min) / span;
        let (s, f) = (self.successes as f64, self.failures as f64);
        p.p_min + span * (s + a) / (s + f + 2.0)
    }
    fn on_success(&mut self) {
        self.successes += 1;
    }
    fn on_failure(&mut self) {
        self.failures += 1;
    }
    fn params(&self) -> LeavingParams {
        self.params
    }
}

/// The rules of the thesis, statically dispatched.
#[derive(Clone, Debug, PartialEq)]
pub enum Rule {
    /// See [`Vdr`].
    Vdr(Vdr),
    /// See [`Fdr`].
    Fdr(Fdr),
    /// See [`Constant`].
    Constant(Constant),
    /// See [`HistoryTotals`].
    HistoryTotals(HistoryTotals),
}

impl LeavingRule for Rule {
    fn probability(&self) -> f64 {
        match self {
            Rule::Vdr(r) => r.probability(),
            Rule::Fdr(r) => r.probability(),
            Rule::Constant(r) => r.probability(),
            Rule::HistoryTotals(r) => r.probability(),
        }
    }
    fn on_success(&mut self) {
        match self {
            Rule::Vdr(r) => r.on_success(),
            Rule::Fdr(r) => r.on_success(),
            Rule::Constant(r) => r.on_success(),
            Rule::HistoryTotals(r) => r.on_success(),
        }
    }
    fn on_failure(&mut self) {
        match self {
            Rule::Vdr(r) => r.on_failure(),
            Rule::Fdr(r) => r.on_failure(),
            Rule::Constant(r) => r.on_failure(),
            Rule::HistoryTotals(r) => r.on_failure(),
        }
    }
    fn params(&self) -> LeavingParams {
        match self {
            Rule::Vdr(r) => r.params(),
            Rule::Fdr(r) => r.params(),
            Rule::Constant(r) => r.params(),
            Rule::HistoryTotals(r) => r.params(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    fn params(rule: RuleKind) -> LeavingParams {
        LeavingParams { rule, ..LeavingParams::default() }
    }

    #[test]
    fn vdr_steps_grow_with_the_run_of_successes_and_clamp_at_p_max() {
        let mut r = params(RuleKind::Vdr).build();
        // 0.033 + 1·0.005 = 0.038; + 2·0.005 = 0.048; + 3·0.005 = 0.063 → clamped to 0.05.
        r.on_success();
        assert!(close(r.probability(), 0.038));
        r.on_success();
        assert!(close(r.probability(), 0.048));
        r.on_success();
        assert!(close(r.probability(), 0.05));
    }

    #[test]
    fn vdr_failure_resets_the_success_run_and_steps_grow_with_failures_down_to_p_min() {
        let mut r = params(RuleKind::Vdr).build();
        r.on_success(); // 0.038, successes = 1
        r.on_success(); // 0.048, successes = 2
        r.on_failure(); // failures = 1: 0.048 − 0.005 = 0.043
        assert!(close(r.probability(), 0.043));
        r.on_failure(); // 0.043 − 0.010 = 0.033
        assert!(close(r.probability(), 0.033));
        r.on_failure(); // 0.033 − 0.015 = 0.018
        assert!(close(r.probability(), 0.018));
        r.on_failure(); // 0.018 − 0.020 < 0.0015 → 0.0015
        assert!(close(r.probability(), 0.0015));
        r.on_success(); // the failure run is reset: 0.0015 + 0.005 = 0.0065
        assert!(close(r.probability(), 0.0065));
        if let Rule::Vdr(v) = &r {
            assert_eq!((v.successes(), v.failures()), (1, 0));
        } else {
            unreachable!()
        }
    }

    #[test]
    fn fdr_moves_by_delta_each_time_within_bounds() {
        let mut r = params(RuleKind::Fdr).build();
        for expected in [0.038, 0.043, 0.048, 0.05, 0.05] {
            r.on_success();
            assert!(close(r.probability(), expected), "{} != {expected}", r.probability());
        }
        for expected in [0.045, 0.040, 0.035, 0.030, 0.025, 0.020, 0.015, 0.010, 0.005, 0.0015, 0.0015] {
            r.on_failure();
            assert!(close(r.probability(), expected), "{} != {expected}", r.probability());
        }
    }

    #[test]
    fn constant_never_moves() {
        let mut r = params(RuleKind::Constant).build();
        r.on_success();
        r.on_failure();
        assert_eq!(r.probability(), 1.0);
    }

    #[test]
    fn rule_names_round_trip_and_unknown_names_are_none() {
        for k in RuleKind::ALL {
            assert_eq!(RuleKind::from_name(k.name()), Some(k));
        }
        assert_eq!(RuleKind::from_name("VDR"), None);
        assert_eq!(RuleKind::from_name("fly"), None);
    }

    #[test]
    fn history_totals_follows_the_laplace_estimate_from_p_init() {
        // a = 2 (0.033 − 0.0015) / 0.0485, so (P_max − P_min) (S + a) = 0.0485 S + 0.063.
        let mut r = params(RuleKind::HistoryTotals).build();
        let mut seen = vec![r.probability()];
        r.on_success();
        seen.push(r.probability());
        r.on_failure();
        seen.push(r.probability());
        r.on_failure();
        seen.push(r.probability());
        let expected = [0.033, 0.0015 + 0.1115 / 3.0, 0.0015 + 0.1115 / 4.0, 0.0015 + 0.1115 / 5.0];
        for (k, (a, b)) in seen.iter().zip(expected).enumerate() {
            assert!(close(*a, b), "step {k}: {a} not {b}");
        }
        // Its steps shrink with its history, and it never leaves [P_min, P_max].
        let mut long = params(RuleKind::HistoryTotals).build();
        for _ in 0..1000 {
            long.on_success();
        }
        let before = long.probability();
        long.on_failure();
        assert!((before - long.probability()).abs() < 0.0001 && before < 0.05 && before > 0.0499, "{before}");
        for _ in 0..100_000 {
            long.on_failure();
        }
        assert!(long.probability() >= 0.0015 && long.probability() < 0.0021);
        assert_eq!(RuleKind::from_code(3), Some(RuleKind::HistoryTotals));
        assert_eq!(RuleKind::from_name("history-totals"), Some(RuleKind::HistoryTotals));
    }
}
