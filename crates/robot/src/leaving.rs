//! Rules that adapt a robot's probability of leaving the nest, P_l (docs/model.md §7.9).
//!
//! A rule sees only what the robot itself senses: its own outcomes (a success, a prey
//! retrieved, or a failure, a search given up), how long it has rested or searched, and,
//! for the rules that listen ([`LeavingRule::uses_cues`]), its collisions and what
//! nest-mates broadcast ([`Cue`]). [`Rule`] gathers the rules preyswarm ships behind the
//! [`LeavingRule`] trait; a study of another rule implements the trait and drives a
//! [`crate::Controller`] with it.
//!
//! Every rule reports a P_l ([`LeavingRule::probability`]): for the probabilistic rules the
//! chance of leaving at each once-a-second draw; for the rules that decide otherwise, the
//! leaving rate that gives the same mean rest (1 / mean rest in seconds), so that the time
//! series, the analyses and the viewer compare every rule on one scale.

use crate::CYCLES_PER_S;
#[cfg(feature = "std")]
use crate::MAX_DURATION_S;
#[cfg(feature = "std")]
use crate::log::Event;
use crate::log::EventKind;
use crate::{Shared, shared};
#[cfg(feature = "std")]
use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use serde::{Deserialize, Serialize};

/// One trip, as a rule is told of it when it ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Trip {
    /// The control cycle of the exit that began it.
    pub exit: u32,
    /// The control cycle of the retrieval or give-up that ended it.
    pub end: u32,
    /// T_L, the longest search, in control cycles.
    pub t_l: u32,
}

impl Trip {
    /// The trip's length as a fraction of T_L, capped at 1: a search never lasts longer
    /// than T_L, so a longer trip holds a retrieval that is not search time.
    pub fn search_fraction(&self) -> f64 {
        let t_l = self.t_l.max(1);
        self.end.saturating_sub(self.exit).min(t_l) as f64 / t_l as f64
    }
}

/// Something besides its own outcomes that a listening rule reacts to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cue {
    /// The robot bumped into something while searching (a new press of a bumper).
    Collision,
    /// Resting, it heard a nest-mate broadcast that its trip ended with a retrieval.
    HeardSuccess,
    /// Resting, it heard a nest-mate broadcast that its trip ended with a give-up.
    HeardFailure,
}

impl Cue {
    /// The event the robot logs for the cue, so that the analyses can replay its P_l.
    pub fn event(self) -> EventKind {
        match self {
            Cue::Collision => EventKind::Collision,
            Cue::HeardSuccess => EventKind::HeardSuccess,
            Cue::HeardFailure => EventKind::HeardFailure,
        }
    }
}

/// A rule for leaving the nest and for giving up a search.
pub trait LeavingRule {
    /// P_l now: the chance of leaving at the next draw, or the equivalent rate of a rule
    /// that decides otherwise (module documentation).
    fn probability(&self) -> f64;
    /// Whether the robot leaves at this once-a-second draw, after resting `rested` control
    /// cycles. `draw` gives a uniform number in [0, 1) from the robot's own stream; a rule
    /// that does not need one must not call it. By default: one draw against P_l.
    fn leaves(&mut self, rested: u32, draw: &mut dyn FnMut() -> f64) -> bool {
        let _ = rested;
        draw() < self.probability()
    }
    /// Whether the robot gives up its search now, having searched `searched` control
    /// cycles, with T_L `t_l` cycles. Asked every cycle of a search; once it says yes it
    /// keeps saying so until the trip's outcome. By default: after T_L.
    fn gives_up(&mut self, searched: u32, t_l: u32, draw: &mut dyn FnMut() -> f64) -> bool {
        let _ = draw;
        searched > t_l
    }
    /// The robot deposited a prey in the nest, ending `trip`.
    fn on_success(&mut self, trip: Trip);
    /// The robot gave up a search, ending `trip`.
    fn on_failure(&mut self, trip: Trip);
    /// A cue arrived; only rules that [`uses_cues`](LeavingRule::uses_cues) are told.
    fn on_cue(&mut self, cue: Cue) {
        let _ = cue;
    }
    /// Whether the rule reacts to cues: then the robot logs its collisions and what it
    /// hears, and broadcasts each trip's outcome to the nest-mates around it.
    fn uses_cues(&self) -> bool {
        false
    }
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
    /// P_l follows the robot's own estimate of its mean time to find a prey, failures
    /// counted as censored at T_L (see [`HistoryMeanTime`]).
    HistoryMeanTime,
    /// A fixed rest-time threshold: the robot leaves after resting T_r (see [`TimeThreshold`]).
    TimeThreshold,
    /// A rest-time threshold that each trip's outcome moves (see [`TimeThreshold`]).
    TimeThresholdAdaptive,
    /// A response threshold on the time rested, with a learned threshold (see
    /// [`ResponseThreshold`]).
    ResponseThreshold,
    /// The ARGoS foraging example's style: two probabilities moved by successes, failures,
    /// collisions and nest-mates' broadcasts (see [`Argos`]).
    Argos,
}

preyswarm_params::names!(RuleKind, "leaving rule", [
    Vdr => "vdr",
    Fdr => "fdr",
    Constant => "constant",
    HistoryTotals => "history-totals",
    HistoryMeanTime => "history-mean-time",
    TimeThreshold => "time-threshold",
    TimeThresholdAdaptive => "time-threshold-adaptive",
    ResponseThreshold => "response-threshold",
    Argos => "argos",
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
            RuleKind::HistoryMeanTime => 4,
            RuleKind::TimeThreshold => 5,
            RuleKind::TimeThresholdAdaptive => 6,
            RuleKind::ResponseThreshold => 7,
            RuleKind::Argos => 8,
        }
    }

    /// The rule of a header code, if it names one.
    pub fn from_code(code: u32) -> Option<RuleKind> {
        RuleKind::ALL.into_iter().find(|k| k.code() == code)
    }

    /// The keys of the rule's own constants beyond P_init, P_min, P_max, Δ and the constant
    /// rule's P_l, in the order the upload header carries them (constants 10 onwards).
    pub fn own_keys(self) -> &'static [&'static str] {
        match self {
            RuleKind::Vdr
            | RuleKind::Fdr
            | RuleKind::Constant
            | RuleKind::HistoryTotals
            | RuleKind::HistoryMeanTime => &[],
            RuleKind::TimeThreshold => &["rest_threshold"],
            RuleKind::TimeThresholdAdaptive => {
                &["rest_threshold", "rest_threshold_min", "rest_threshold_max", "rest_step_down", "rest_step_up"]
            }
            RuleKind::ResponseThreshold => {
                &["theta_init", "theta_min", "theta_max", "theta_step_down", "theta_step_up"]
            }
            RuleKind::Argos => &["give_up_p", "give_up_after", "food_delta", "collision_delta", "social_delta"],
        }
    }
}

/// The most constants of its own a rule carries ([`RuleKind::own_keys`]).
pub const MAX_OWN: usize = 5;

/// The parameters of the leaving rules, with the thesis's values as defaults where it
/// gives them. Each rule reads its own: the keys of one rule are ignored by the others.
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
    /// T_r: the rest-time threshold of the time-threshold rules (the adaptive one's start),
    /// in seconds.
    pub rest_threshold: f64,
    /// T_r,min: the adaptive threshold's lower bound, in seconds.
    pub rest_threshold_min: f64,
    /// T_r,max: the adaptive threshold's upper bound, in seconds.
    pub rest_threshold_max: f64,
    /// α: how far a retrieval lowers the adaptive threshold, in seconds.
    pub rest_step_down: f64,
    /// β: how far a give-up raises the adaptive threshold, in seconds.
    pub rest_step_up: f64,
    /// θ at the start of the response-threshold rule, in seconds of rest.
    pub theta_init: f64,
    /// θ_min: its lower bound, in seconds.
    pub theta_min: f64,
    /// θ_max: its upper bound, in seconds.
    pub theta_max: f64,
    /// ξ: how far a success lowers θ, in seconds.
    pub theta_step_down: f64,
    /// φ: how far a failure raises θ, in seconds.
    pub theta_step_up: f64,
    /// The ARGoS-style rule's chance of giving up at each once-a-second draw of a search,
    /// at the start.
    pub give_up_p: f64,
    /// How long an ARGoS-style search lasts before its give-up draws begin, in seconds.
    pub give_up_after: f64,
    /// The ARGoS-style rule's step on a retrieval or a give-up (the food rule).
    pub food_delta: f64,
    /// The ARGoS-style rule's step on a collision while searching.
    pub collision_delta: f64,
    /// The ARGoS-style rule's step on hearing a nest-mate's outcome (the social rule).
    pub social_delta: f64,
}

impl Default for LeavingParams {
    fn default() -> Self {
        LeavingParams {
            rule: RuleKind::Vdr,
            p_init: 0.033,
            p_min: 0.0015,
            p_max: 0.05,
            delta: 0.005,
            constant_p: 1.0,
            rest_threshold: 30.0,
            rest_threshold_min: 20.0,
            rest_threshold_max: 667.0,
            rest_step_down: 65.0,
            rest_step_up: 65.0,
            theta_init: 110.0,
            theta_min: 60.0,
            theta_max: 11_800.0,
            theta_step_down: 1_200.0,
            theta_step_up: 1_200.0,
            give_up_p: 0.006,
            give_up_after: 60.0,
            food_delta: 0.005,
            collision_delta: 0.0005,
            social_delta: 0.0025,
        }
    }
}

/// The longest threshold or step, in seconds.
#[cfg(feature = "std")]
const LONGEST_S: f64 = MAX_DURATION_S;

#[cfg(feature = "std")]
impl Params for LeavingParams {
    const PARAMS: &'static [Param] = &[
        Param::new(
            "rule",
            "",
            "the leaving rule: vdr, fdr, constant, history-totals, history-mean-time, time-threshold, time-threshold-adaptive, response-threshold or argos",
            Provenance::Thesis,
        ),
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
        Param::new(
            "rest_threshold",
            "s",
            "T_r of time-threshold (the start of time-threshold-adaptive): the robot leaves after resting this long (1 / P_init)",
            Provenance::Choice,
        )
        .range(0.1, LONGEST_S),
        Param::new("rest_threshold_min", "s", "T_r,min of time-threshold-adaptive (1 / P_max)", Provenance::Choice)
            .range(0.1, LONGEST_S),
        Param::new("rest_threshold_max", "s", "T_r,max of time-threshold-adaptive (about 1 / P_min)", Provenance::Choice)
            .range(0.1, LONGEST_S),
        Param::new(
            "rest_step_down",
            "s",
            "α of time-threshold-adaptive: T_r falls by this after a retrieval (ten steps span [T_r,min, T_r,max])",
            Provenance::Choice,
        )
        .range(0.0, LONGEST_S),
        Param::new(
            "rest_step_up",
            "s",
            "β of time-threshold-adaptive: T_r rises by this after a give-up",
            Provenance::Choice,
        )
        .range(0.0, LONGEST_S),
        Param::new(
            "theta_init",
            "s",
            "θ of response-threshold at the start (a mean rest of about 30 s)",
            Provenance::Choice,
        )
        .above(0.0, LONGEST_S),
        Param::new("theta_min", "s", "θ_min of response-threshold (a mean rest of about 20 s)", Provenance::Choice)
            .above(0.0, LONGEST_S),
        Param::new("theta_max", "s", "θ_max of response-threshold (a mean rest of about 667 s)", Provenance::Choice)
            .above(0.0, LONGEST_S),
        Param::new("theta_step_down", "s", "ξ of response-threshold: θ falls by this after a retrieval", Provenance::Choice)
            .range(0.0, LONGEST_S),
        Param::new("theta_step_up", "s", "φ of response-threshold: θ rises by this after a give-up", Provenance::Choice)
            .range(0.0, LONGEST_S),
        Param::new(
            "give_up_p",
            "per s",
            "argos: the chance of giving up at each second's draw of a search, at the start",
            Provenance::Choice,
        )
        .range(0.0, 1.0),
        Param::new(
            "give_up_after",
            "s",
            "argos: how long a search lasts before its give-up draws begin",
            Provenance::Choice,
        )
        .range(0.0, LONGEST_S),
        Param::new(
            "food_delta",
            "per s",
            "argos: P_l rises and the give-up chance falls by this on a retrieval; the reverse on a give-up",
            Provenance::Choice,
        )
        .range(0.0, 1.0),
        Param::new(
            "collision_delta",
            "per s",
            "argos: P_l falls and the give-up chance rises by this on each collision while searching",
            Provenance::Choice,
        )
        .range(0.0, 1.0),
        Param::new(
            "social_delta",
            "per s",
            "argos: a resting robot's P_l rises (falls) and its give-up chance falls (rises) by this on hearing a nest-mate's retrieval (give-up)",
            Provenance::Choice,
        )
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
        bounded(
            c,
            ["rest_threshold", "rest_threshold_min", "rest_threshold_max"],
            [self.rest_threshold, self.rest_threshold_min, self.rest_threshold_max],
        )?;
        bounded(c, ["theta_init", "theta_min", "theta_max"], [self.theta_init, self.theta_min, self.theta_max])
    }
}

/// Checks that a start lies within its bounds and the bounds are in order.
#[cfg(feature = "std")]
fn bounded(c: &Check, keys: [&str; 3], [start, min, max]: [f64; 3]) -> Result<(), RangeError> {
    if min > max {
        return Err(c.fail(keys[1], min, &format!("must not exceed {} ({max})", c.key(keys[2]))));
    }
    let allowed = format!("must be within [{}, {}] = [{min}, {max}]", c.key(keys[1]), c.key(keys[2]));
    c.within(keys[0], start, min, max, &allowed)
}

impl LeavingParams {
    /// A fresh rule in its initial state.
    pub fn build(&self) -> Rule {
        match self.rule {
            RuleKind::Vdr => Rule::Vdr(Vdr::new(self)),
            RuleKind::Fdr => Rule::Fdr(Fdr::new(self)),
            RuleKind::Constant => Rule::Constant(Constant::new(self)),
            RuleKind::HistoryTotals => Rule::HistoryTotals(HistoryTotals::new(self)),
            RuleKind::HistoryMeanTime => Rule::HistoryMeanTime(HistoryMeanTime::new(self)),
            RuleKind::TimeThreshold | RuleKind::TimeThresholdAdaptive => Rule::TimeThreshold(TimeThreshold::new(self)),
            RuleKind::ResponseThreshold => Rule::ResponseThreshold(ResponseThreshold::new(self)),
            RuleKind::Argos => Rule::Argos(Argos::new(self)),
        }
    }

    /// The rule's own constants ([`RuleKind::own_keys`]), in order.
    pub fn own(&self) -> ([f64; MAX_OWN], usize) {
        let mut out = [0.0; MAX_OWN];
        let keys = self.rule.own_keys();
        for (o, k) in out.iter_mut().zip(keys) {
            *o = self.get(k).unwrap_or(0.0);
        }
        (out, keys.len())
    }

    /// These parameters with the rule's own constants set from `values`, in the order of
    /// [`RuleKind::own_keys`] (the others keep their values).
    pub fn with_own(mut self, values: &[f64]) -> LeavingParams {
        for (k, &v) in self.rule.own_keys().iter().zip(values) {
            self.set(k, v);
        }
        self
    }

    fn get(&self, key: &str) -> Option<f64> {
        Some(match key {
            "rest_threshold" => self.rest_threshold,
            "rest_threshold_min" => self.rest_threshold_min,
            "rest_threshold_max" => self.rest_threshold_max,
            "rest_step_down" => self.rest_step_down,
            "rest_step_up" => self.rest_step_up,
            "theta_init" => self.theta_init,
            "theta_min" => self.theta_min,
            "theta_max" => self.theta_max,
            "theta_step_down" => self.theta_step_down,
            "theta_step_up" => self.theta_step_up,
            "give_up_p" => self.give_up_p,
            "give_up_after" => self.give_up_after,
            "food_delta" => self.food_delta,
            "collision_delta" => self.collision_delta,
            "social_delta" => self.social_delta,
            _ => return None,
        })
    }

    fn set(&mut self, key: &str, v: f64) {
        let slot = match key {
            "rest_threshold" => &mut self.rest_threshold,
            "rest_threshold_min" => &mut self.rest_threshold_min,
            "rest_threshold_max" => &mut self.rest_threshold_max,
            "rest_step_down" => &mut self.rest_step_down,
            "rest_step_up" => &mut self.rest_step_up,
            "theta_init" => &mut self.theta_init,
            "theta_min" => &mut self.theta_min,
            "theta_max" => &mut self.theta_max,
            "theta_step_down" => &mut self.theta_step_down,
            "theta_step_up" => &mut self.theta_step_up,
            "give_up_p" => &mut self.give_up_p,
            "give_up_after" => &mut self.give_up_after,
            "food_delta" => &mut self.food_delta,
            "collision_delta" => &mut self.collision_delta,
            "social_delta" => &mut self.social_delta,
            _ => return,
        };
        *slot = v;
    }
}

/// A robot's P_l replayed from its log with `rule` in its initial state and T_L `t_l`
/// control cycles: (cycle from which it holds, P_l) after each event that moves it (a
/// retrieval, a give-up, and for the rules that listen a collision or a cue heard),
/// starting with (0, P_init). This is how the analyses see P_l, and how a run reports when
/// a robot reached P_min. For the rules whose P_l is an equivalent rate (module
/// documentation) the replay gives that rate.
#[cfg(feature = "std")]
pub fn replay<R: LeavingRule>(mut rule: R, log: &[Event], t_l: u32) -> Vec<(u32, f64)> {
    let mut out = vec![(0, rule.probability())];
    let mut exit = 0;
    for e in log {
        let trip = Trip { exit, end: e.cycle, t_l };
        match e.kind {
            EventKind::Exit => {
                exit = e.cycle;
                continue;
            }
            EventKind::Retrieval => rule.on_success(trip),
            EventKind::Timeout => rule.on_failure(trip),
            EventKind::Collision => rule.on_cue(Cue::Collision),
            EventKind::HeardSuccess => rule.on_cue(Cue::HeardSuccess),
            EventKind::HeardFailure => rule.on_cue(Cue::HeardFailure),
            // The log stops here: nothing after it is known.
            EventKind::Overflow => break,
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

/// The constants a rule keeps: which rule, the five every upload header carries (P_init,
/// P_min, P_max, Δ and the constant rule's P_l), and the rule's own
/// ([`RuleKind::own_keys`], in order): 88 bytes where all of [`LeavingParams`] is 168.
/// A rule holds them [`Shared`], so the clones of one rule (a colony's controllers made
/// from one [`crate::Program`]) hold them once.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Constants {
    rule: RuleKind,
    p_init: f64,
    p_min: f64,
    p_max: f64,
    delta: f64,
    constant_p: f64,
    own: [f64; MAX_OWN],
}

// Where each rule finds its own constants in `Constants::own` (a test checks them against
// `RuleKind::own_keys`).
const REST_MIN: usize = 1;
const REST_MAX: usize = 2;
const REST_DOWN: usize = 3;
const REST_UP: usize = 4;
const THETA_MIN: usize = 1;
const THETA_MAX: usize = 2;
const THETA_DOWN: usize = 3;
const THETA_UP: usize = 4;
const GIVE_UP_AFTER: usize = 1;
const FOOD: usize = 2;
const COLLISION: usize = 3;
const SOCIAL: usize = 4;

impl Constants {
    fn of(p: &LeavingParams) -> Constants {
        let (own, _) = p.own();
        Constants {
            rule: p.rule,
            p_init: p.p_init,
            p_min: p.p_min,
            p_max: p.p_max,
            delta: p.delta,
            constant_p: p.constant_p,
            own,
        }
    }

    /// The parameters as the rule reports them: its constants, and the defaults for the
    /// constants of other rules, which no upload header carries.
    fn params(&self) -> LeavingParams {
        LeavingParams {
            rule: self.rule,
            p_init: self.p_init,
            p_min: self.p_min,
            p_max: self.p_max,
            delta: self.delta,
            constant_p: self.constant_p,
            ..LeavingParams::default()
        }
        .with_own(&self.own[..self.rule.own_keys().len()])
    }
}

/// The Variable Delta Rule of the thesis.
#[derive(Clone, Debug, PartialEq)]
pub struct Vdr {
    p: f64,
    k: Shared<Constants>,
    successes: u32,
    failures: u32,
}

impl Vdr {
    /// Starts at P_init with no successes or failures.
    pub fn new(params: &LeavingParams) -> Vdr {
        Vdr { p: params.p_init, k: shared(Constants::of(params)), successes: 0, failures: 0 }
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
    fn on_success(&mut self, _: Trip) {
        self.successes += 1;
        self.failures = 0;
        self.p = (self.p + self.successes as f64 * self.k.delta).min(self.k.p_max);
    }
    fn on_failure(&mut self, _: Trip) {
        self.failures += 1;
        self.successes = 0;
        self.p = (self.p - self.failures as f64 * self.k.delta).max(self.k.p_min);
    }
    fn params(&self) -> LeavingParams {
        self.k.params()
    }
}

/// The Fixed Delta Rule.
#[derive(Clone, Debug, PartialEq)]
pub struct Fdr {
    p: f64,
    k: Shared<Constants>,
}

impl Fdr {
    /// Starts at P_init.
    pub fn new(params: &LeavingParams) -> Fdr {
        Fdr { p: params.p_init, k: shared(Constants::of(params)) }
    }
}

impl LeavingRule for Fdr {
    fn probability(&self) -> f64 {
        self.p
    }
    fn on_success(&mut self, _: Trip) {
        self.p = (self.p + self.k.delta).min(self.k.p_max);
    }
    fn on_failure(&mut self, _: Trip) {
        self.p = (self.p - self.k.delta).max(self.k.p_min);
    }
    fn params(&self) -> LeavingParams {
        self.k.params()
    }
}

/// A fixed probability that no outcome changes.
#[derive(Clone, Debug, PartialEq)]
pub struct Constant {
    /// The probability.
    pub p: f64,
    /// The constants it reports (`constant_p` is `p`; the others are carried unused).
    k: Shared<Constants>,
}

impl Constant {
    /// P_l fixed at `constant_p`.
    pub fn new(params: &LeavingParams) -> Constant {
        Constant { p: params.constant_p, k: shared(Constants::of(params)) }
    }
}

impl LeavingRule for Constant {
    fn probability(&self) -> f64 {
        self.p
    }
    fn on_success(&mut self, _: Trip) {}
    fn on_failure(&mut self, _: Trip) {}
    fn params(&self) -> LeavingParams {
        LeavingParams { constant_p: self.p, ..self.k.params() }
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
    k: Shared<Constants>,
    successes: u32,
    failures: u32,
}

impl HistoryTotals {
    /// Starts at P_init with no history.
    pub fn new(params: &LeavingParams) -> HistoryTotals {
        HistoryTotals { k: shared(Constants::of(params)), successes: 0, failures: 0 }
    }
}

impl LeavingRule for HistoryTotals {
    fn probability(&self) -> f64 {
        let p = &self.k;
        let span = p.p_max - p.p_min;
        if span <= 0.0 {
            return p.p_min;
        }
        let a = 2.0 * (p.p_init - p.p_min) / span;
        let (s, f) = (self.successes as f64, self.failures as f64);
        p.p_min + span * (s + a) / (s + f + 2.0)
    }
    fn on_success(&mut self, _: Trip) {
        self.successes += 1;
    }
    fn on_failure(&mut self, _: Trip) {
        self.failures += 1;
    }
    fn params(&self) -> LeavingParams {
        self.k.params()
    }
}

/// The history-mean-time rule (docs/model.md §7.9): P_l follows the robot's own estimate of
/// how likely a search is to find a prey within T_L, from its running mean time to find.
///
/// Taking the time to find as exponential with rate λ, each trip is an observation of it:
/// a retrieval after searching t (the trip's length, capped at T_L), a give-up censored at
/// T_L. With S retrievals and a total search time X (in units of T_L), the estimate with a
/// prior worth one success is λ̂ T_L = (S + 1) / (X + x₀), its mean time to find is
/// T_L / (λ̂ T_L), and its chance of finding within T_L is q = 1 − exp(−λ̂ T_L). Then
///
/// P_l = P_min + (P_max − P_min) · q,
///
/// with x₀ = −1 / ln(1 − q₀) chosen so that P_l starts at P_init
/// (q₀ = (P_init − P_min) / (P_max − P_min)). Unlike [`HistoryTotals`] it weighs how fast
/// the robot finds prey, not only whether it does; like it, it settles as its history grows.
#[derive(Clone, Debug, PartialEq)]
pub struct HistoryMeanTime {
    k: Shared<Constants>,
    successes: u32,
    /// Total search time, in units of T_L.
    searched: f64,
    /// The prior's search time x₀, in units of T_L.
    prior: f64,
}

/// How close to 0 or 1 the starting chance q₀ may come (P_init at P_min or P_max).
const Q_EDGE: f64 = 1e-9;

impl HistoryMeanTime {
    /// Starts at P_init with no history.
    pub fn new(params: &LeavingParams) -> HistoryMeanTime {
        let span = params.p_max - params.p_min;
        let q0 = if span > 0.0 { (params.p_init - params.p_min) / span } else { 0.5 };
        let q0 = q0.clamp(Q_EDGE, 1.0 - Q_EDGE);
        HistoryMeanTime {
            k: shared(Constants::of(params)),
            successes: 0,
            searched: 0.0,
            prior: -1.0 / libm::log(1.0 - q0),
        }
    }

    /// The robot's estimate of its mean time to find a prey, in units of T_L.
    pub fn mean_time_to_find(&self) -> f64 {
        (self.searched + self.prior) / (self.successes as f64 + 1.0)
    }
}

impl LeavingRule for HistoryMeanTime {
    fn probability(&self) -> f64 {
        let p = &self.k;
        let q = 1.0 - libm::exp(-1.0 / self.mean_time_to_find());
        p.p_min + (p.p_max - p.p_min).max(0.0) * q
    }
    fn on_success(&mut self, trip: Trip) {
        self.successes += 1;
        self.searched += trip.search_fraction();
    }
    fn on_failure(&mut self, trip: Trip) {
        self.searched += trip.search_fraction();
    }
    fn params(&self) -> LeavingParams {
        self.k.params()
    }
}

/// The time-threshold rules, in the style of Agassounon & Martinoli's threshold-based
/// allocation and Liu & Winfield's internal cues (docs/model.md §7.9). The robot gives up a
/// search after the search-time threshold T_s, which is T_L (`controller.t_l`), and leaves
/// the nest after resting the rest-time threshold T_r, deterministically (at the first
/// once-a-second draw at or after T_r). `time-threshold` keeps T_r fixed;
/// `time-threshold-adaptive` moves it after each trip:
///
/// on a retrieval T_r ← max(T_r,min, T_r − α); on a give-up T_r ← min(T_r,max, T_r + β).
///
/// Its P_l is the equivalent rate 1 / T_r.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeThreshold {
    k: Shared<Constants>,
    rest: f64,
}

impl TimeThreshold {
    /// Starts at T_r = `rest_threshold`.
    pub fn new(params: &LeavingParams) -> TimeThreshold {
        TimeThreshold { k: shared(Constants::of(params)), rest: params.rest_threshold }
    }

    /// The rest-time threshold T_r now, in seconds.
    pub fn rest_threshold(&self) -> f64 {
        self.rest
    }

    fn adaptive(&self) -> bool {
        self.k.rule == RuleKind::TimeThresholdAdaptive
    }
}

impl LeavingRule for TimeThreshold {
    fn probability(&self) -> f64 {
        (1.0 / self.rest).min(1.0)
    }
    fn leaves(&mut self, rested: u32, _: &mut dyn FnMut() -> f64) -> bool {
        rested as f64 >= self.rest * CYCLES_PER_S as f64 - 1e-9
    }
    fn on_success(&mut self, _: Trip) {
        if self.adaptive() {
            self.rest = (self.rest - self.k.own[REST_DOWN]).max(self.k.own[REST_MIN]);
        }
    }
    fn on_failure(&mut self, _: Trip) {
        if self.adaptive() {
            self.rest = (self.rest + self.k.own[REST_UP]).min(self.k.own[REST_MAX]);
        }
    }
    fn params(&self) -> LeavingParams {
        self.k.params()
    }
}

/// The response-threshold rule of Theraulaz, Bonabeau & Deneubourg (docs/model.md §7.9).
/// At each once-a-second draw while resting the robot engages with probability
///
/// T(s) = s² / (s² + θ²),
///
/// where the stimulus s is the time it has rested, in seconds: the longer it has been
/// idle, the more it is drawn to work. θ is learned: θ ← max(θ_min, θ − ξ) after a
/// retrieval and θ ← min(θ_max, θ + φ) after a give-up, so a successful robot answers
/// sooner. (The time since its last success, the other stimulus it could sense, would make
/// a robot that keeps failing leave at once on every return.) Its P_l is the equivalent
/// rate 1 / E(rest), with E(rest) the mean rest under draws a second apart.
#[derive(Clone, Debug, PartialEq)]
pub struct ResponseThreshold {
    k: Shared<Constants>,
    theta: f64,
    equivalent: f64,
}

impl ResponseThreshold {
    /// Starts at θ = `theta_init`.
    pub fn new(params: &LeavingParams) -> ResponseThreshold {
        let mut r = ResponseThreshold { k: shared(Constants::of(params)), theta: params.theta_init, equivalent: 0.0 };
        r.set(params.theta_init);
        r
    }

    /// The threshold θ now, in seconds.
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// The chance of engaging at a draw after resting `s` seconds under threshold `theta`.
    pub fn engage(s: f64, theta: f64) -> f64 {
        let s2 = s * s;
        if s2 == 0.0 { 0.0 } else { s2 / (s2 + theta * theta) }
    }

    /// The mean rest, in seconds, under threshold `theta` with draws at 1, 2, 3, … s.
    pub fn mean_rest(theta: f64) -> f64 {
        let (mut survive, mut mean) = (1.0, 0.0);
        let mut k = 0u32;
        while survive > 1e-12 && k < 100_000_000 {
            k += 1;
            let h = ResponseThreshold::engage(k as f64, theta);
            mean += k as f64 * survive * h;
            survive *= 1.0 - h;
        }
        mean
    }

    fn set(&mut self, theta: f64) {
        self.theta = theta;
        self.equivalent = 1.0 / ResponseThreshold::mean_rest(theta);
    }
}

impl LeavingRule for ResponseThreshold {
    fn probability(&self) -> f64 {
        self.equivalent
    }
    fn leaves(&mut self, rested: u32, draw: &mut dyn FnMut() -> f64) -> bool {
        draw() < ResponseThreshold::engage(rested as f64 / CYCLES_PER_S as f64, self.theta)
    }
    fn on_success(&mut self, _: Trip) {
        self.set((self.theta - self.k.own[THETA_DOWN]).max(self.k.own[THETA_MIN]));
    }
    fn on_failure(&mut self, _: Trip) {
        self.set((self.theta + self.k.own[THETA_UP]).min(self.k.own[THETA_MAX]));
    }
    fn params(&self) -> LeavingParams {
        self.k.params()
    }
}

/// The ARGoS foraging example's style of rule (docs/model.md §7.9). Two probabilities: P_l,
/// the chance of leaving at each once-a-second draw while resting, within [P_min, P_max];
/// and G, the chance of giving up at each once-a-second draw of a search once it has lasted
/// `give_up_after`, within [0, 1] (T_L still ends any search). They move by fixed steps:
///
/// - a retrieval (the food rule): P_l + δ_food, G − δ_food; a give-up: the reverse;
/// - each collision while searching: P_l − δ_collision, G + δ_collision;
/// - resting, hearing a nest-mate's retrieval (the social rule): P_l + δ_social,
///   G − δ_social; hearing a nest-mate's give-up: the reverse.
///
/// Every robot broadcasts its trip's outcome over the short-range broadcast when it comes
/// back to rest. The robot logs its collisions and what it hears, so its P_l replays from
/// its log.
#[derive(Clone, Debug, PartialEq)]
pub struct Argos {
    k: Shared<Constants>,
    p: f64,
    give_up: f64,
    giving_up: bool,
}

impl Argos {
    /// Starts at P_init and G = `give_up_p`.
    pub fn new(params: &LeavingParams) -> Argos {
        Argos { k: shared(Constants::of(params)), p: params.p_init, give_up: params.give_up_p, giving_up: false }
    }

    /// G, the chance of giving up at each draw of a search, now.
    pub fn give_up_probability(&self) -> f64 {
        self.give_up
    }

    /// Moves P_l by `dp` and G by `dg`, each within its bounds.
    fn step(&mut self, dp: f64, dg: f64) {
        self.p = (self.p + dp).clamp(self.k.p_min, self.k.p_max);
        self.give_up = (self.give_up + dg).clamp(0.0, 1.0);
    }
}

impl LeavingRule for Argos {
    fn probability(&self) -> f64 {
        self.p
    }
    fn gives_up(&mut self, searched: u32, t_l: u32, draw: &mut dyn FnMut() -> f64) -> bool {
        if !self.giving_up && searched > t_l {
            self.giving_up = true;
        }
        let after = libm::round(self.k.own[GIVE_UP_AFTER] * CYCLES_PER_S as f64) as u32;
        if !self.giving_up && searched > after && searched.is_multiple_of(CYCLES_PER_S) {
            self.giving_up = draw() < self.give_up;
        }
        self.giving_up
    }
    fn on_success(&mut self, _: Trip) {
        self.giving_up = false;
        let d = self.k.own[FOOD];
        self.step(d, -d);
    }
    fn on_failure(&mut self, _: Trip) {
        self.giving_up = false;
        let d = self.k.own[FOOD];
        self.step(-d, d);
    }
    fn on_cue(&mut self, cue: Cue) {
        let (c, s) = (self.k.own[COLLISION], self.k.own[SOCIAL]);
        match cue {
            Cue::Collision => self.step(-c, c),
            Cue::HeardSuccess => self.step(s, -s),
            Cue::HeardFailure => self.step(-s, s),
        }
    }
    fn uses_cues(&self) -> bool {
        true
    }
    fn params(&self) -> LeavingParams {
        self.k.params()
    }
}

/// The rules preyswarm ships, statically dispatched.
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
    /// See [`HistoryMeanTime`].
    HistoryMeanTime(HistoryMeanTime),
    /// See [`TimeThreshold`]: `time-threshold` and `time-threshold-adaptive`.
    TimeThreshold(TimeThreshold),
    /// See [`ResponseThreshold`].
    ResponseThreshold(ResponseThreshold),
    /// See [`Argos`].
    Argos(Argos),
}

/// Calls `$body` with `$r` bound to the rule inside whichever variant `$self` is.
macro_rules! each_rule {
    ($self:expr, $r:ident => $body:expr) => {
        match $self {
            Rule::Vdr($r) => $body,
            Rule::Fdr($r) => $body,
            Rule::Constant($r) => $body,
            Rule::HistoryTotals($r) => $body,
            Rule::HistoryMeanTime($r) => $body,
            Rule::TimeThreshold($r) => $body,
            Rule::ResponseThreshold($r) => $body,
            Rule::Argos($r) => $body,
        }
    };
}

impl LeavingRule for Rule {
    fn probability(&self) -> f64 {
        each_rule!(self, r => r.probability())
    }
    fn leaves(&mut self, rested: u32, draw: &mut dyn FnMut() -> f64) -> bool {
        each_rule!(self, r => r.leaves(rested, draw))
    }
    fn gives_up(&mut self, searched: u32, t_l: u32, draw: &mut dyn FnMut() -> f64) -> bool {
        each_rule!(self, r => r.gives_up(searched, t_l, draw))
    }
    fn on_success(&mut self, trip: Trip) {
        each_rule!(self, r => r.on_success(trip))
    }
    fn on_failure(&mut self, trip: Trip) {
        each_rule!(self, r => r.on_failure(trip))
    }
    fn on_cue(&mut self, cue: Cue) {
        each_rule!(self, r => r.on_cue(cue))
    }
    fn uses_cues(&self) -> bool {
        each_rule!(self, r => r.uses_cues())
    }
    fn params(&self) -> LeavingParams {
        each_rule!(self, r => r.params())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trip of half T_L (rules that ignore trips ignore it).
    const TRIP: Trip = Trip { exit: 0, end: 1140, t_l: 2280 };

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
        r.on_success(TRIP);
        assert!(close(r.probability(), 0.038));
        r.on_success(TRIP);
        assert!(close(r.probability(), 0.048));
        r.on_success(TRIP);
        assert!(close(r.probability(), 0.05));
    }

    #[test]
    fn vdr_failure_resets_the_success_run_and_steps_grow_with_failures_down_to_p_min() {
        let mut r = params(RuleKind::Vdr).build();
        r.on_success(TRIP); // 0.038, successes = 1
        r.on_success(TRIP); // 0.048, successes = 2
        r.on_failure(TRIP); // failures = 1: 0.048 − 0.005 = 0.043
        assert!(close(r.probability(), 0.043));
        r.on_failure(TRIP); // 0.043 − 0.010 = 0.033
        assert!(close(r.probability(), 0.033));
        r.on_failure(TRIP); // 0.033 − 0.015 = 0.018
        assert!(close(r.probability(), 0.018));
        r.on_failure(TRIP); // 0.018 − 0.020 < 0.0015 → 0.0015
        assert!(close(r.probability(), 0.0015));
        r.on_success(TRIP); // the failure run is reset: 0.0015 + 0.005 = 0.0065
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
            r.on_success(TRIP);
            assert!(close(r.probability(), expected), "{} != {expected}", r.probability());
        }
        for expected in [0.045, 0.040, 0.035, 0.030, 0.025, 0.020, 0.015, 0.010, 0.005, 0.0015, 0.0015] {
            r.on_failure(TRIP);
            assert!(close(r.probability(), expected), "{} != {expected}", r.probability());
        }
    }

    #[test]
    fn constant_never_moves() {
        let mut r = params(RuleKind::Constant).build();
        r.on_success(TRIP);
        r.on_failure(TRIP);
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
        r.on_success(TRIP);
        seen.push(r.probability());
        r.on_failure(TRIP);
        seen.push(r.probability());
        r.on_failure(TRIP);
        seen.push(r.probability());
        let expected = [0.033, 0.0015 + 0.1115 / 3.0, 0.0015 + 0.1115 / 4.0, 0.0015 + 0.1115 / 5.0];
        for (k, (a, b)) in seen.iter().zip(expected).enumerate() {
            assert!(close(*a, b), "step {k}: {a} not {b}");
        }
        // Its steps shrink with its history, and it never leaves [P_min, P_max].
        let mut long = params(RuleKind::HistoryTotals).build();
        for _ in 0..1000 {
            long.on_success(TRIP);
        }
        let before = long.probability();
        long.on_failure(TRIP);
        assert!((before - long.probability()).abs() < 0.0001 && before < 0.05 && before > 0.0499, "{before}");
        for _ in 0..100_000 {
            long.on_failure(TRIP);
        }
        assert!(long.probability() >= 0.0015 && long.probability() < 0.0021);
        assert_eq!(RuleKind::from_code(3), Some(RuleKind::HistoryTotals));
        assert_eq!(RuleKind::from_name("history-totals"), Some(RuleKind::HistoryTotals));
    }

    /// A draw that must not be made: the rule under test decides without one.
    fn no_draw() -> f64 {
        panic!("this rule must not draw")
    }

    #[test]
    fn history_mean_time_follows_the_censored_exponential_estimate() {
        // q₀ = 0.0315 / 0.0485, x₀ = −1 / ln(1 − q₀) = 0.95387949…; after S successes and a
        // search time X (in T_L), P_l = 0.0015 + 0.0485 (1 − exp(−(S + 1) / (X + x₀))).
        let mut r = params(RuleKind::HistoryMeanTime).build();
        let mut seen = vec![r.probability()];
        r.on_success(TRIP); // S = 1, X = 0.5
        seen.push(r.probability());
        r.on_failure(Trip { exit: 100, end: 2381, t_l: 2280 }); // censored at T_L: X = 1.5
        seen.push(r.probability());
        r.on_success(Trip { exit: 3000, end: 6000, t_l: 2280 }); // longer than T_L: X = 2.5
        seen.push(r.probability());
        let expected = [0.033, 0.03774500059647185, 0.028532764347242424, 0.02965214908039734];
        for (k, (a, b)) in seen.iter().zip(expected).enumerate() {
            assert!(close(*a, b), "step {k}: {a} not {b}");
        }
        if let Rule::HistoryMeanTime(h) = &r {
            assert!(close(h.mean_time_to_find(), (2.5 + 0.9538794935339219) / 3.0));
        } else {
            unreachable!()
        }
        assert!(!r.uses_cues());
    }

    #[test]
    fn time_threshold_leaves_exactly_after_resting_t_r_and_never_draws() {
        let mut r = params(RuleKind::TimeThreshold).build();
        assert!(close(r.probability(), 1.0 / 30.0));
        assert!(!r.leaves(290, &mut no_draw));
        assert!(r.leaves(300, &mut no_draw));
        r.on_success(TRIP);
        r.on_failure(TRIP);
        assert!(close(r.probability(), 1.0 / 30.0), "the fixed threshold never moves");
        // It gives up at T_L, as the thesis's robots did.
        assert!(!r.gives_up(2280, 2280, &mut no_draw));
        assert!(r.gives_up(2281, 2280, &mut no_draw));
    }

    #[test]
    fn time_threshold_adaptive_steps_t_r_within_its_bounds() {
        // T_r = 30; a retrieval: max(20, 30 − 65) = 20; give-ups: +65 each up to 667.
        let mut r = params(RuleKind::TimeThresholdAdaptive).build();
        let t_r = |r: &Rule| if let Rule::TimeThreshold(t) = r { t.rest_threshold() } else { unreachable!() };
        r.on_success(TRIP);
        assert_eq!(t_r(&r), 20.0);
        let mut seen = vec![];
        for _ in 0..11 {
            r.on_failure(TRIP);
            seen.push(t_r(&r));
        }
        assert_eq!(seen, [85.0, 150.0, 215.0, 280.0, 345.0, 410.0, 475.0, 540.0, 605.0, 667.0, 667.0]);
        r.on_success(TRIP);
        assert_eq!(t_r(&r), 602.0);
        assert!(close(r.probability(), 1.0 / 602.0));
        assert!(!r.leaves(6010, &mut no_draw) && r.leaves(6020, &mut no_draw));
    }

    #[test]
    fn response_threshold_engages_with_s_squared_over_s_squared_plus_theta_squared() {
        let mut r = params(RuleKind::ResponseThreshold).build();
        // Rested 10 s under θ = 110: T = 100 / (100 + 12100) = 0.00819672…
        let t = 100.0 / 12200.0;
        assert!(close(ResponseThreshold::engage(10.0, 110.0), t));
        assert!(r.leaves(100, &mut || t - 1e-6));
        assert!(!r.leaves(100, &mut || t + 1e-6));
        assert_eq!(ResponseThreshold::engage(0.0, 110.0), 0.0);
        // θ: a retrieval, max(60, 110 − 1200) = 60; give-ups +1200 each up to 11 800.
        let theta = |r: &Rule| if let Rule::ResponseThreshold(t) = r { t.theta() } else { unreachable!() };
        r.on_success(TRIP);
        assert_eq!(theta(&r), 60.0);
        let mut seen = vec![];
        for _ in 0..11 {
            r.on_failure(TRIP);
            seen.push(theta(&r));
        }
        assert_eq!(seen[..3], [1260.0, 2460.0, 3660.0]);
        assert_eq!(seen[9..], [11_800.0, 11_800.0]);
        r.on_success(TRIP);
        assert_eq!(theta(&r), 10_600.0);
    }

    #[test]
    fn response_threshold_reports_the_rate_of_its_mean_rest() {
        // E[K] computed another way: the sum of the survival P(K > k) over k ≥ 0.
        let by_survival = |theta: f64| {
            let (mut total, mut survive, mut k) = (0.0, 1.0, 0.0);
            while survive > 1e-14 {
                total += survive;
                k += 1.0;
                survive *= 1.0 - ResponseThreshold::engage(k, theta);
            }
            total
        };
        for theta in [1e-3, 60.0, 110.0, 11_800.0] {
            let (a, b) = (ResponseThreshold::mean_rest(theta), by_survival(theta));
            assert!((a - b).abs() < 1e-6 * b, "θ = {theta}: {a} vs {b}");
        }
        // θ → 0: it leaves at the first draw.
        assert!((ResponseThreshold::mean_rest(1e-3) - 1.0).abs() < 1e-5);
        // The defaults put the mean rests near 1/P_init, 1/P_max and 1/P_min.
        let r = params(RuleKind::ResponseThreshold).build();
        assert!((1.0 / r.probability() - 30.0).abs() < 0.5, "{}", 1.0 / r.probability());
        assert!((ResponseThreshold::mean_rest(60.0) - 20.0).abs() < 0.5);
        assert!((ResponseThreshold::mean_rest(11_800.0) - 667.0).abs() < 2.0);
    }

    #[test]
    fn argos_moves_both_probabilities_on_outcomes_collisions_and_cues() {
        let mut r = params(RuleKind::Argos).build();
        let g = |r: &Rule| if let Rule::Argos(a) = r { a.give_up_probability() } else { unreachable!() };
        assert!(r.uses_cues());
        let mut seen = vec![];
        r.on_success(TRIP); // P 0.038, G 0.001
        seen.push((r.probability(), g(&r)));
        r.on_cue(Cue::Collision); // P 0.0375, G 0.0015
        seen.push((r.probability(), g(&r)));
        r.on_cue(Cue::HeardSuccess); // P 0.04, G max(0, −0.001) = 0
        seen.push((r.probability(), g(&r)));
        r.on_cue(Cue::HeardFailure); // P 0.0375, G 0.0025
        seen.push((r.probability(), g(&r)));
        r.on_failure(TRIP); // P 0.0325, G 0.0075
        seen.push((r.probability(), g(&r)));
        let expected = [(0.038, 0.001), (0.0375, 0.0015), (0.04, 0.0), (0.0375, 0.0025), (0.0325, 0.0075)];
        for (k, (a, b)) in seen.iter().zip(expected).enumerate() {
            assert!(close(a.0, b.0) && close(a.1, b.1), "step {k}: {a:?} not {b:?}");
        }
        // P_l stays within [P_min, P_max].
        for _ in 0..100 {
            r.on_failure(TRIP);
        }
        assert!(close(r.probability(), 0.0015) && close(g(&r), 0.5075), "{} {}", r.probability(), g(&r));
    }

    #[test]
    fn argos_draws_to_give_up_once_a_second_after_its_wait_and_holds_the_decision() {
        let mut r = params(RuleKind::Argos).build(); // G = 0.006, draws after 60 s
        assert!(!r.gives_up(600, 2280, &mut no_draw), "no draw before give_up_after");
        assert!(!r.gives_up(605, 2280, &mut no_draw), "nor between the seconds");
        let mut draws = 0;
        assert!(!r.gives_up(610, 2280, &mut || {
            draws += 1;
            0.0061
        }));
        assert!(r.gives_up(620, 2280, &mut || {
            draws += 1;
            0.0059
        }));
        assert_eq!(draws, 2);
        assert!(r.gives_up(621, 2280, &mut no_draw), "the decision holds until the outcome");
        r.on_failure(TRIP);
        assert!(!r.gives_up(10, 2280, &mut no_draw));
        assert!(r.gives_up(2281, 2280, &mut no_draw), "T_L still ends any search");
    }

    #[test]
    fn replay_feeds_trips_and_cues_to_the_rule() {
        let log = [
            Event { cycle: 10, kind: EventKind::Exit },
            Event { cycle: 50, kind: EventKind::Collision },
            Event { cycle: 1150, kind: EventKind::Retrieval },
            Event { cycle: 1300, kind: EventKind::HeardFailure },
            Event { cycle: 1400, kind: EventKind::Exit },
            Event { cycle: 3681, kind: EventKind::Timeout },
        ];
        let argos = replay(params(RuleKind::Argos).build(), &log, 2280);
        let expected = [(0, 0.033), (50, 0.0325), (1150, 0.0375), (1300, 0.035), (3681, 0.03)];
        assert_eq!(argos.len(), expected.len());
        for (a, b) in argos.iter().zip(expected) {
            assert!(a.0 == b.0 && close(a.1, b.1), "{a:?} not {b:?}");
        }
        // history-mean-time sees the trips' lengths: 1140 cycles (0.5 T_L), then T_L.
        let h = replay(params(RuleKind::HistoryMeanTime).build(), &log, 2280);
        assert!(close(h[2].1, 0.03774500059647185) && close(h[4].1, 0.028532764347242424), "{h:?}");
    }

    #[test]
    fn a_rule_keeps_the_constants_it_reads_and_reports_what_a_header_carries() {
        // Where the rules look for their own constants is where own_keys puts them.
        let own = |k: RuleKind, i: usize| k.own_keys()[i];
        use RuleKind::{Argos as A, ResponseThreshold as R, TimeThresholdAdaptive as T};
        assert_eq!(
            [own(T, REST_MIN), own(T, REST_MAX), own(T, REST_DOWN), own(T, REST_UP)],
            ["rest_threshold_min", "rest_threshold_max", "rest_step_down", "rest_step_up"]
        );
        assert_eq!(
            [own(R, THETA_MIN), own(R, THETA_MAX), own(R, THETA_DOWN), own(R, THETA_UP)],
            ["theta_min", "theta_max", "theta_step_down", "theta_step_up"]
        );
        assert_eq!(
            [own(A, GIVE_UP_AFTER), own(A, FOOD), own(A, COLLISION), own(A, SOCIAL)],
            ["give_up_after", "food_delta", "collision_delta", "social_delta"]
        );
        // Every constant away from its default: a rule reports its rule, the five common
        // constants and its own, and the defaults for the rest.
        let mut all = LeavingParams::default();
        for (i, key) in LeavingParams::PARAMS.iter().map(|q| q.key).filter(|&k| k != "rule").enumerate() {
            let v = all.get(key).map(|v| v * 0.75 + 0.001 * i as f64);
            match key {
                "p_init" => all.p_init = 0.02,
                "p_min" => all.p_min = 0.002,
                "p_max" => all.p_max = 0.07,
                "delta" => all.delta = 0.004,
                "constant_p" => all.constant_p = 0.6,
                _ => all.set(key, v.expect("a rule's own key")),
            }
        }
        for k in RuleKind::ALL {
            let given = LeavingParams { rule: k, ..all };
            let (values, n) = given.own();
            let expected = LeavingParams {
                rule: k,
                p_init: 0.02,
                p_min: 0.002,
                p_max: 0.07,
                delta: 0.004,
                constant_p: 0.6,
                ..LeavingParams::default()
            }
            .with_own(&values[..n]);
            assert_eq!(given.build().params(), expected, "{k:?}");
            assert_ne!(expected, LeavingParams { rule: k, ..LeavingParams::default() });
        }
    }

    #[test]
    fn every_rule_has_a_code_and_its_own_constants_round_trip() {
        for k in RuleKind::ALL {
            assert_eq!(RuleKind::from_code(k.code()), Some(k));
            let p = LeavingParams {
                rule: k,
                rest_threshold: 40.0,
                give_up_p: 0.2,
                theta_step_up: 7.0,
                ..LeavingParams::default()
            };
            let (own, n) = p.own();
            assert_eq!(n, k.own_keys().len());
            assert!(n <= MAX_OWN);
            let back = LeavingParams { rule: k, ..LeavingParams::default() }.with_own(&own[..n]);
            assert_eq!(back.own(), (own, n), "{k:?}");
            for key in k.own_keys() {
                assert!(LeavingParams::PARAMS.iter().any(|q| q.key == *key), "{key} is a registered key");
            }
        }
    }
}
