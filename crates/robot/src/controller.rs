//! The control program: a five-state machine with subsumption behaviours (docs/model.md §7.7–§7.8).
//!
//! Every control cycle, [`Controller::step`] evaluates the [`Predicates`] from the raw
//! readings, takes the state transition that applies, then runs the first behaviour of the
//! state whose activation condition holds. Timed behaviours (AvoidObstacle's 500 ms phases,
//! the 9 s gripper moves, LeavePrey's turn) are *latched*: once started they run to the end
//! of their sequence unless a behaviour of higher priority fires.

use crate::calibration::CalibrationParams;
use crate::leaving::{Cue, LeavingRule, Rule, Trip};
use crate::log::{DefaultLog, Event, EventKind, EventLog, LogBuffer};
use crate::uplink::UploadHeader;
use crate::{CYCLE_S, Command, GripperMotor, Predicates, Readings, Shared, Thresholds, cycles, shared};
#[cfg(feature = "std")]
use crate::{LIGHT_MAX, MAX_DURATION_S};
#[cfg(feature = "std")]
use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// The states of the control program.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum State {
    /// Looking for a prey; gives up after T_L.
    Search,
    /// Pulling a prey to the nest.
    Retrieve,
    /// Leaving the prey in the nest and turning to face outward.
    Deposit,
    /// Going back to the nest without a prey.
    GiveUp,
    /// Resting in the nest until the probabilistic decision to leave.
    Rest,
}

// The names used in output files, in output-column order.
preyswarm_params::names!(State, "state", [
    Rest => "rest",
    Search => "search",
    Retrieve => "retrieve",
    Deposit => "deposit",
    GiveUp => "give_up",
]);

impl State {
    /// Position in [`State::ALL`].
    pub fn index(self) -> usize {
        match self {
            State::Rest => 0,
            State::Search => 1,
            State::Retrieve => 2,
            State::Deposit => 3,
            State::GiveUp => 4,
        }
    }
}

/// The behaviour that produced the last command (for tests, diagnostics and the viewer).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Behaviour {
    /// Rest: waiting for the once-a-second draw.
    ExitFromNest,
    /// Search: closing the gripper on a prey.
    CloseGripper,
    /// Any state: backing off, turning or stopping after a bumper press.
    AvoidObstacle,
    /// Search: opening the gripper after a failed grasp or a lost prey.
    OpenGripper,
    /// Search, randomWalk: turning a random angle.
    RandomWalkTurn,
    /// Search, randomWalk: going straight.
    RandomWalkStraight,
    /// Search: turning on the spot looking for a prey nearby.
    SearchNear,
    /// Search: heading for a prey seen ahead.
    GotoPrey,
    /// Retrieve, GiveUp, Deposit: climbing the nest light backwards.
    SearchNest,
    /// Deposit: turning with the prey, then opening the gripper.
    LeavePrey,
}

/// The control program's parameters, with the thesis's values as defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// T_L: the longest search before giving up, in seconds.
    pub t_l: f64,
    /// Shortest random turn of randomWalk, in seconds.
    pub walk_turn_min: f64,
    /// Longest random turn of randomWalk, in seconds.
    pub walk_turn_max: f64,
    /// Expected distance driven straight before randomWalk switches to searchNear, in
    /// metres (3/4 of the arena diameter).
    pub switch_distance: f64,
    /// The straight-line speed the program assumes when it turns `switch_distance` into a
    /// per-cycle switching probability, in m/s.
    pub nominal_speed: f64,
    /// How long searchNear turns without seeing a prey, in seconds.
    pub search_near_time: f64,
    /// Length of each AvoidObstacle phase, in seconds.
    pub avoid_phase: f64,
    /// How long the gripper motor runs to open or close, in seconds.
    pub gripper_time: f64,
    /// How long LeavePrey turns clockwise before opening, in seconds.
    pub leave_turn_time: f64,
    /// Period of ExitFromNest's draw, in seconds.
    pub exit_period: f64,
    /// Consecutive cycles without the expected reading before a prey counts as lost
    /// (gotoPrey losing sight, or a held prey gone from the gripper). Debounces noise.
    pub lost_cycles: u32,
    /// SearchNest: how far (reading units) the smoothed back reading must fall below its
    /// best before the robot decides it has passed the maximum or is moving away.
    pub nest_hysteresis: f64,
    /// SearchNest: how much the smoothed back reading must rise above the lowest of a scan,
    /// as a fraction of that lowest reading (at least 3 × `nest_hysteresis`), before a fall
    /// counts as having passed the light.
    pub nest_rise: f64,
    /// SearchNest: the longest scan on the spot before driving anyway, in seconds.
    pub nest_scan_timeout: f64,
    /// gotoPrey: the longest it keeps turning to centre a prey before driving, in seconds.
    pub centre_time: f64,
    /// AvoidObstacle: with both bumpers pressed for longer than `avoid_phase`, turn on the
    /// spot for `avoid_phase` (a robot wedged between two obstacles would otherwise stop
    /// for ever); `false` keeps the plain "both → stop".
    pub wedged_turn: bool,
    /// The most records the event log keeps, its overflow record included (docs/model.md
    /// §7.10); on a robot's microcontroller, at most the log buffer's own size.
    pub log_capacity: u32,
    /// How thresholds are calibrated.
    pub calibration: CalibrationParams,
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            t_l: 228.0,
            walk_turn_min: 1.0,
            walk_turn_max: 3.0,
            switch_distance: 1.8,
            nominal_speed: 0.12,
            search_near_time: 10.0,
            avoid_phase: 0.5,
            gripper_time: 9.0,
            leave_turn_time: 8.75,
            exit_period: 1.0,
            lost_cycles: 3,
            nest_hysteresis: 10.0,
            nest_rise: 0.25,
            nest_scan_timeout: 80.0,
            centre_time: 1.5,
            wedged_turn: true,
            log_capacity: 1_000_000,
            calibration: CalibrationParams::default(),
        }
    }
}

/// The longest of the program's own timings (a turn, a phase, a period), in seconds.
#[cfg(feature = "std")]
const HOUR_S: f64 = 3600.0;

#[cfg(feature = "std")]
impl Params for ControllerParams {
    /// Its subsection `[controller.calibration]` is [`CalibrationParams`]'s.
    const PARAMS: &'static [Param] = &[
        Param::new("t_l", "s", "T_L, the longest search before giving up", Provenance::Thesis).above(0.0, MAX_DURATION_S),
        Param::new("walk_turn_min", "s", "randomWalk's shortest random turn", Provenance::Thesis).range(CYCLE_S, HOUR_S),
        Param::new("walk_turn_max", "s", "randomWalk's longest random turn", Provenance::Thesis).range(CYCLE_S, HOUR_S),
        Param::new(
            "switch_distance",
            "m",
            "expected distance driven straight before randomWalk switches to searchNear (3/4 of the arena's diameter)",
            Provenance::Thesis,
        ).above(0.0, 1000.0),
        Param::new(
            "nominal_speed",
            "m/s",
            "the speed the program assumes to turn switch_distance into a per-cycle probability",
            Provenance::Thesis,
        ).above(0.0, 10.0),
        Param::new("search_near_time", "s", "how long searchNear turns without seeing a prey", Provenance::Thesis).range(CYCLE_S, HOUR_S),
        Param::new("avoid_phase", "s", "length of each AvoidObstacle phase", Provenance::Thesis).range(CYCLE_S, HOUR_S),
        Param::new("gripper_time", "s", "how long the gripper motor runs to open or close", Provenance::Thesis).range(CYCLE_S, HOUR_S),
        Param::new("leave_turn_time", "s", "how long LeavePrey turns clockwise before opening", Provenance::Thesis).range(CYCLE_S, HOUR_S),
        Param::new("exit_period", "s", "period of ExitFromNest's draw against P_l", Provenance::Thesis).range(CYCLE_S, HOUR_S),
        Param::new(
            "lost_cycles",
            "cycles",
            "consecutive readings without the prey before it counts as lost",
            Provenance::Choice,
        ).range(1.0, 1000.0),
        Param::new(
            "nest_hysteresis",
            "reading",
            "SearchNest: fall of the smoothed back reading below its best that ends a drive or a scan",
            Provenance::Choice,
        ).range(0.0, LIGHT_MAX as f64),
        Param::new(
            "nest_rise",
            "",
            "SearchNest: rise above a scan's lowest reading, as a fraction of it, before a fall counts as having passed the light",
            Provenance::Choice,
        ).range(0.0, 10.0),
        Param::new(
            "nest_scan_timeout",
            "s",
            "SearchNest: the longest scan on the spot before driving anyway",
            Provenance::Choice,
        ).range(CYCLE_S, HOUR_S),
        Param::new(
            "centre_time",
            "s",
            "gotoPrey: the longest turn to centre a prey before driving",
            Provenance::Choice,
        ).range(CYCLE_S, HOUR_S),
        Param::new(
            "wedged_turn",
            "",
            "AvoidObstacle: with both bumpers pressed, turn on the spot after avoid_phase instead of stopping for ever",
            Provenance::Choice,
        ),
        Param::new(
            "log_capacity",
            "records",
            "the most records the event log keeps; a full log ends with an overflow record",
            Provenance::Choice,
        ).range(2.0, u32::MAX as f64),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        // The switch is drawn once a cycle, with probability nominal_speed × cycle / distance.
        let shortest = self.nominal_speed * CYCLE_S;
        if self.switch_distance < shortest {
            return Err(c.fail(
                "switch_distance",
                self.switch_distance,
                &format!(
                    "must be at least {} × the {CYCLE_S} s cycle = {shortest} m, or the switch's chance per cycle would exceed 1",
                    c.key("nominal_speed")
                ),
            ));
        }
        if self.walk_turn_min > self.walk_turn_max {
            return Err(c.fail(
                "walk_turn_min",
                self.walk_turn_min,
                &format!("must not exceed {} ({})", c.key("walk_turn_max"), self.walk_turn_max),
            ));
        }
        Ok(())
    }
}

impl ControllerParams {
    /// Per-cycle probability that randomWalk's straight phase switches to searchNear, so
    /// that the expected distance driven before the switch is `switch_distance`.
    pub fn switch_probability(&self) -> f64 {
        // At most 1: the configuration's check keeps switch_distance ≥ nominal_speed × cycle.
        (self.nominal_speed * CYCLE_S / self.switch_distance).min(1.0)
    }
}

/// What the control program reads of [`ControllerParams`] as it runs, derived once: the
/// durations in control cycles and the few other values. The parameters themselves are
/// not kept, and the robots of one [`Program`] share these ([`Shared`]): a large colony
/// holds a million controllers.
#[derive(Clone, Copy, Debug)]
struct Timing {
    t_l: u32,
    walk_min: u32,
    walk_max: u32,
    search_near: u32,
    avoid: u32,
    gripper: u32,
    leave_turn: u32,
    exit_period: u32,
    scan_timeout: u32,
    centre: u32,
    lost_cycles: u32,
    wedged_turn: bool,
    p_switch: f64,
    nest_hysteresis: f64,
    nest_rise: f64,
}

impl Timing {
    fn new(p: &ControllerParams) -> Timing {
        let walk_min = cycles(p.walk_turn_min);
        Timing {
            t_l: cycles(p.t_l),
            walk_min,
            walk_max: cycles(p.walk_turn_max).max(walk_min),
            search_near: cycles(p.search_near_time),
            avoid: cycles(p.avoid_phase),
            gripper: cycles(p.gripper_time),
            leave_turn: cycles(p.leave_turn_time),
            exit_period: cycles(p.exit_period),
            scan_timeout: cycles(p.nest_scan_timeout),
            centre: cycles(p.centre_time),
            lost_cycles: p.lost_cycles,
            wedged_turn: p.wedged_turn,
            p_switch: p.switch_probability(),
            nest_hysteresis: p.nest_hysteresis,
            nest_rise: p.nest_rise,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Avoid {
    Idle,
    Forward(u32),
    Back(u32),
    Turn { left: bool, rest: u32 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum GripperMove {
    Idle,
    Running { close: bool, rest: u32 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Leave {
    Idle,
    Turning(u32),
    Opening(u32),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Explore {
    WalkTurn { left: bool, rest: u32 },
    WalkStraight,
    SearchNear { left: bool, rest: u32 },
    Centre { left: bool, best: u16, rest: u32, improved: bool, reversed: bool },
    Approach { misses: u32, best: u16 },
}

/// How many times one approach to a prey may stop to re-centre it.
const MAX_RECENTRES: u32 = 4;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Nest {
    Scan { left: bool, min: f64, peak: f64, rose: bool, cycles: u32 },
    Drive { best: f64 },
}

/// One MindS-bot's control program.
#[derive(Clone, Debug)]
pub struct Controller<R: LeavingRule = Rule, L: LogBuffer = DefaultLog> {
    timing: Shared<Timing>,
    thresholds: Thresholds,
    rule: R,
    rng: Xoshiro256PlusPlus,
    cycle: u32,
    state: State,
    search_start: u32,
    rest_cycles: u32,
    gripper_closed: bool,
    not_in_gripper: u32,
    avoid: Avoid,
    gripper: GripperMove,
    leave: Leave,
    explore: Explore,
    recentres: u32,
    both_pressed: u32,
    nest: Nest,
    back_window: [u16; 3],
    back_count: usize,
    behaviour: Behaviour,
    broadcast: Option<Cue>,
    heard: (u32, u8),
    log: EventLog<L>,
}

/// What every robot of a colony starts from: its controller parameters worked out once
/// into control cycles, its leaving rule as it starts, and its log's capacity. The
/// controllers made from one program share its read-only values ([`Shared`]), so a large
/// colony holds them once, not once per robot.
#[derive(Clone, Debug)]
pub struct Program<R: LeavingRule = Rule> {
    timing: Shared<Timing>,
    rule: R,
    log_capacity: u32,
}

impl<R: LeavingRule + Clone> Program<R> {
    /// The program of robots with `params` and `rule` (each robot starts from a clone of it).
    pub fn new(params: &ControllerParams, rule: R) -> Program<R> {
        Program { timing: shared(Timing::new(params)), rule, log_capacity: params.log_capacity }
    }

    /// A robot of this program, as [`Controller::new`] makes it.
    pub fn robot(&self, thresholds: Thresholds, seed: u64) -> Controller<R> {
        self.robot_with_buffer(thresholds, seed)
    }

    /// A robot of this program logging into a buffer of type `L`, as
    /// [`Controller::with_buffer`] makes it.
    pub fn robot_with_buffer<L: LogBuffer>(&self, thresholds: Thresholds, seed: u64) -> Controller<R, L> {
        Controller::of(self.timing.clone(), self.rule.clone(), self.log_capacity, thresholds, seed)
    }
}

impl<R: LeavingRule> Controller<R> {
    /// A robot resting in the nest with an open gripper, its own random stream seeded
    /// by `seed`, at time 0 of the experiment, logging into the default buffer
    /// ([`crate::log::DefaultLog`]) of `params.log_capacity` records. The robots of a
    /// colony are better made from one [`Program`], which they share.
    pub fn new(params: ControllerParams, thresholds: Thresholds, rule: R, seed: u64) -> Controller<R> {
        Controller::with_buffer(params, thresholds, rule, seed)
    }
}

impl<R: LeavingRule, L: LogBuffer> Controller<R, L> {
    /// As [`Controller::new`], logging into a buffer of type `L`: on a microcontroller an
    /// [`crate::log::ArrayLog`], which keeps at most its own size whatever
    /// `params.log_capacity` says.
    pub fn with_buffer(params: ControllerParams, thresholds: Thresholds, rule: R, seed: u64) -> Controller<R, L> {
        Controller::of(shared(Timing::new(&params)), rule, params.log_capacity, thresholds, seed)
    }

    fn of(timing: Shared<Timing>, rule: R, log_capacity: u32, thresholds: Thresholds, seed: u64) -> Controller<R, L> {
        let mut c = Controller {
            timing,
            thresholds,
            rule,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            cycle: 0,
            state: State::Rest,
            search_start: 0,
            rest_cycles: 0,
            gripper_closed: false,
            not_in_gripper: 0,
            avoid: Avoid::Idle,
            gripper: GripperMove::Idle,
            leave: Leave::Idle,
            explore: Explore::WalkStraight,
            recentres: 0,
            both_pressed: 0,
            nest: Nest::Drive { best: 0.0 },
            back_window: [0; 3],
            back_count: 0,
            behaviour: Behaviour::ExitFromNest,
            broadcast: None,
            heard: (0, 0),
            log: EventLog::new(log_capacity),
        };
        c.enter(State::Rest);
        c
    }

    /// Starts the robot searching at time 0 instead of resting (used when an experiment
    /// begins with the robots already out, such as the time-to-find trials). Logs *exit*
    /// at time 0.
    pub fn start_searching(&mut self) {
        self.record(EventKind::Exit);
        self.search_start = self.cycle;
        self.enter(State::Search);
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The behaviour that produced the last command.
    pub fn behaviour(&self) -> Behaviour {
        self.behaviour
    }

    /// The current leaving probability P_l.
    pub fn leaving_probability(&self) -> f64 {
        self.rule.probability()
    }

    /// The leaving rule.
    pub fn rule(&self) -> &R {
        &self.rule
    }

    /// The calibrated thresholds.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }

    /// T_L, the longest search, in control cycles.
    pub fn t_l_cycles(&self) -> u32 {
        self.timing.t_l
    }

    /// Control cycles run since the start of the experiment.
    pub fn cycle(&self) -> u32 {
        self.cycle
    }

    /// The robot's clock, in seconds since the start of the experiment.
    pub fn time_s(&self) -> f64 {
        crate::seconds(self.cycle as u64)
    }

    /// The event log so far (if it filled up, its last record is an overflow record).
    pub fn log(&self) -> &[Event] {
        self.log.events()
    }

    /// Events that happened after the log filled up and were not kept (0 unless its last
    /// record is an overflow record).
    pub fn log_dropped(&self) -> u32 {
        self.log.dropped()
    }

    /// The header of this robot's log upload, written from its own constants: its rule
    /// and the rule's constants, its T_L, and its clock now as the run's length. `robot`
    /// is the robot's own number (its pool number, Mind`robot`).
    pub fn upload_header(&self, robot: u32) -> UploadHeader {
        UploadHeader::new(robot, &self.rule.params(), self.timing.t_l, self.cycle)
    }

    /// The outcome the robot broadcasts to its nest-mates, taken once: set when it comes
    /// back to rest under a rule that listens to cues ([`LeavingRule::uses_cues`]).
    pub fn take_broadcast(&mut self) -> Option<Cue> {
        self.broadcast.take()
    }

    /// A nest-mate's broadcast reached the robot. Only a resting robot under a rule that
    /// listens to cues takes it in (logs it and tells its rule), and at most one of each
    /// kind per control cycle: two broadcasts in the same 100 ms sound as one. Others
    /// ignore it.
    pub fn hear(&mut self, cue: Cue) {
        let bit = 1u8 << cue.event().code();
        let heard_now = self.heard.0 == self.cycle && self.heard.1 & bit != 0;
        if self.state == State::Rest && cue != Cue::Collision && self.rule.uses_cues() && !heard_now {
            self.heard = if self.heard.0 == self.cycle { (self.cycle, self.heard.1 | bit) } else { (self.cycle, bit) };
            self.cue(cue);
        }
    }

    /// Whether the robot's record says the gripper is closed.
    pub fn gripper_closed(&self) -> bool {
        self.gripper_closed
    }

    /// Runs one control cycle: readings in, motor commands out.
    ///
    /// A robot in the nest under a constant leaving probability of 1 leaves at its first
    /// draw (a second in), logs *exit* and starts searching; a black object touching its
    /// whisker is then a prey hit, and it stops its tracks and closes the gripper:
    ///
    /// ```
    /// use preyswarm_robot::leaving::{LeavingParams, RuleKind};
    /// use preyswarm_robot::{Command, Controller, ControllerParams, EventKind, GripperMotor, Readings, State, Thresholds};
    /// let thresholds = Thresholds { b_t: 120, p_t: 300, n_t: 600, front_sd: 4.0, back_sd: 4.0 };
    /// let rule = LeavingParams { rule: RuleKind::Constant, constant_p: 1.0, ..LeavingParams::default() }.build();
    /// let mut robot = Controller::new(ControllerParams::default(), thresholds, rule, 7);
    /// let in_nest = Readings { front: 450, back: 700, front_bumper: false };
    /// for _ in 0..10 {
    ///     robot.step(&in_nest);
    /// }
    /// assert_eq!(robot.state(), State::Search);
    /// assert_eq!(robot.log()[0].kind, EventKind::Exit);
    /// let prey_on_the_whisker = Readings { front: 60, back: 100, front_bumper: true };
    /// let command = robot.step(&prey_on_the_whisker);
    /// assert_eq!(command, Command::gripper(GripperMotor::Close));
    /// ```
    pub fn step(&mut self, readings: &Readings) -> Command {
        self.cycle = self.cycle.saturating_add(1);
        let timeout = self.state == State::Search && {
            let rng = &mut self.rng;
            self.rule.gives_up(self.cycle - self.search_start, self.timing.t_l, &mut || rng.random())
        };
        let p = Predicates::evaluate(readings, &self.thresholds, self.gripper_closed, timeout);
        if p.prey_in_gripper {
            self.not_in_gripper = 0;
        } else if !p.back_bumper {
            self.not_in_gripper = self.not_in_gripper.saturating_add(1);
        }
        self.back_window[self.back_count % 3] = readings.back;
        self.back_count += 1;
        self.transition(&p);
        self.behave(&p, readings)
    }

    /// have_prey, debounced when it goes false: the gripper is recorded closed and the
    /// prey has not been missing from it for `lost_cycles` readings in a row.
    fn holding(&self) -> bool {
        self.gripper_closed && self.not_in_gripper < self.timing.lost_cycles
    }

    fn coin(&mut self) -> bool {
        self.rng.random_bool(0.5)
    }

    fn smoothed_back(&self) -> f64 {
        let n = self.back_count.clamp(1, 3);
        self.back_window[..n].iter().map(|&v| v as f64).sum::<f64>() / n as f64
    }

    fn new_walk(&mut self) -> Explore {
        let left = self.coin();
        let rest = self.rng.random_range(self.timing.walk_min..=self.timing.walk_max);
        Explore::WalkTurn { left, rest }
    }

    fn new_search_near(&mut self) -> Explore {
        Explore::SearchNear { left: self.coin(), rest: self.timing.search_near }
    }

    fn new_scan(&mut self) -> Nest {
        Nest::Scan { left: self.coin(), min: f64::INFINITY, peak: 0.0, rose: false, cycles: 0 }
    }

    /// Enters a state with its behaviours reset.
    fn enter(&mut self, state: State) {
        self.state = state;
        self.avoid = Avoid::Idle;
        self.gripper = GripperMove::Idle;
        self.leave = Leave::Idle;
        self.rest_cycles = 0;
        self.explore = self.new_walk();
        self.nest = self.new_scan();
        self.back_count = 0;
    }

    fn record(&mut self, kind: EventKind) {
        self.log.record(Event { cycle: self.cycle, kind });
    }

    /// The trip that ends now.
    fn trip(&self) -> Trip {
        Trip { exit: self.search_start, end: self.cycle, t_l: self.timing.t_l }
    }

    /// Back in the nest at the end of a trip: rest, and under a rule that listens to cues,
    /// broadcast the trip's outcome as the cue the nest-mates will hear.
    fn back_to_rest(&mut self, outcome: Cue) {
        if self.rule.uses_cues() {
            self.broadcast = Some(outcome);
        }
        self.enter(State::Rest);
    }

    /// A cue for the rule: logged, then passed on.
    fn cue(&mut self, cue: Cue) {
        self.record(cue.event());
        self.rule.on_cue(cue);
    }

    fn transition(&mut self, p: &Predicates) {
        match self.state {
            State::Rest => {}
            State::Search => {
                if self.gripper != GripperMove::Idle {
                    // A gripper move runs to its end before the robot decides anything.
                } else if p.have_prey {
                    self.enter(State::Retrieve);
                } else if p.timeout {
                    self.rule.on_failure(self.trip());
                    self.record(EventKind::Timeout);
                    self.enter(State::GiveUp);
                }
            }
            State::Retrieve => {
                if p.in_nest {
                    self.enter(State::Deposit);
                } else if !self.holding() {
                    // The prey was lost while pulling: back to searching, the search timer
                    // keeps running.
                    self.enter(State::Search);
                }
            }
            State::Deposit => {
                // in_nest itself says the robot is re-oriented: inside the nest the back
                // light reaches N_T only with the back facing the light.
                if self.leave == Leave::Idle && !self.holding() && p.in_nest {
                    self.rule.on_success(self.trip());
                    self.record(EventKind::Retrieval);
                    self.back_to_rest(Cue::HeardSuccess);
                }
            }
            State::GiveUp => {
                if p.in_nest {
                    self.back_to_rest(Cue::HeardFailure);
                }
            }
        }
    }

    fn behave(&mut self, p: &Predicates, r: &Readings) -> Command {
        match self.state {
            State::Rest => self.exit_from_nest(),
            State::Search => self.search(p, r),
            State::Retrieve | State::GiveUp => {
                if p.back_bumper || self.avoid != Avoid::Idle {
                    self.avoid_obstacle(false, p)
                } else {
                    self.search_nest()
                }
            }
            State::Deposit => {
                if self.leave != Leave::Idle || self.holding() {
                    self.leave_prey()
                } else {
                    self.search_nest()
                }
            }
        }
    }

    fn exit_from_nest(&mut self) -> Command {
        self.behaviour = Behaviour::ExitFromNest;
        self.rest_cycles += 1;
        if self.rest_cycles.is_multiple_of(self.timing.exit_period) {
            let rng = &mut self.rng;
            if self.rule.leaves(self.rest_cycles, &mut || rng.random()) {
                self.record(EventKind::Exit);
                self.search_start = self.cycle;
                self.enter(State::Search);
            }
        }
        Command::STOP
    }

    fn search(&mut self, p: &Predicates, r: &Readings) -> Command {
        let avoid_wanted = (p.front_bumper && !p.have_prey) || p.back_bumper;
        if let GripperMove::Running { close: true, .. } = self.gripper {
            return self.gripper_move();
        }
        if p.hit_prey {
            self.avoid = Avoid::Idle;
            self.gripper = GripperMove::Running { close: true, rest: self.timing.gripper };
            return self.gripper_move();
        }
        if avoid_wanted && self.avoid == Avoid::Idle && self.rule.uses_cues() {
            self.cue(Cue::Collision);
        }
        if avoid_wanted || self.avoid != Avoid::Idle {
            // Avoiding pre-empts an opening under way; it restarts later from the beginning.
            self.gripper = GripperMove::Idle;
            return self.avoid_obstacle(true, p);
        }
        if self.gripper == GripperMove::Idle && p.gripper_closed && !p.prey_in_gripper {
            self.gripper = GripperMove::Running { close: false, rest: self.timing.gripper };
        }
        if self.gripper != GripperMove::Idle {
            return self.gripper_move();
        }
        self.explore(p, r)
    }

    fn gripper_move(&mut self) -> Command {
        let GripperMove::Running { close, rest } = self.gripper else {
            return Command::STOP;
        };
        self.behaviour = if close { Behaviour::CloseGripper } else { Behaviour::OpenGripper };
        if rest <= 1 {
            self.gripper = GripperMove::Idle;
            self.gripper_closed = close;
        } else {
            self.gripper = GripperMove::Running { close, rest: rest - 1 };
        }
        Command::gripper(if close { GripperMotor::Close } else { GripperMotor::Open })
    }

    /// AvoidObstacle. `front_counts` says whether the front bumper alone activates it (in
    /// Search, without a prey); with both bumpers pressed it always stops.
    fn avoid_obstacle(&mut self, front_counts: bool, p: &Predicates) -> Command {
        self.behaviour = Behaviour::AvoidObstacle;
        let front = p.front_bumper && (!front_counts || !p.have_prey);
        let back = p.back_bumper;
        if front && back {
            // Both pressed: stop. A robot wedged between two obstacles would stay so for
            // ever; after `avoid_phase` of it, it turns on the spot to free one bumper.
            if !matches!(self.avoid, Avoid::Turn { .. }) {
                self.both_pressed += 1;
                if !(self.timing.wedged_turn && self.both_pressed > self.timing.avoid) {
                    self.avoid = Avoid::Idle;
                    return Command::STOP;
                }
                self.both_pressed = 0;
                let left = self.coin();
                self.avoid = Avoid::Turn { left, rest: self.timing.avoid };
            }
        } else {
            self.both_pressed = 0;
            if back && !matches!(self.avoid, Avoid::Forward(_)) {
                self.avoid = Avoid::Forward(self.timing.avoid);
            } else if front_counts && front && !matches!(self.avoid, Avoid::Back(_) | Avoid::Turn { .. }) {
                self.avoid = Avoid::Back(self.timing.avoid);
            }
        }
        match self.avoid {
            Avoid::Idle => Command::STOP,
            Avoid::Forward(k) => {
                if k <= 1 {
                    self.avoid = Avoid::Idle;
                    self.after_avoid();
                } else {
                    self.avoid = Avoid::Forward(k - 1);
                }
                Command::FORWARD
            }
            Avoid::Back(k) => {
                self.avoid = if k <= 1 {
                    let left = self.coin();
                    Avoid::Turn { left, rest: self.timing.avoid }
                } else {
                    Avoid::Back(k - 1)
                };
                Command::BACKWARD
            }
            Avoid::Turn { left, rest } => {
                if rest <= 1 {
                    self.avoid = Avoid::Idle;
                    self.after_avoid();
                } else {
                    self.avoid = Avoid::Turn { left, rest: rest - 1 };
                }
                Command::turn(left)
            }
        }
    }

    /// After an obstacle, a random walk starts afresh with a new random turn, so that a
    /// robot that met a wall heads off at a new angle instead of meeting it again at
    /// once; a robot heading for a prey keeps at it.
    fn after_avoid(&mut self) {
        if self.state == State::Search && !matches!(self.explore, Explore::Centre { .. } | Explore::Approach { .. }) {
            self.explore = self.new_walk();
        }
    }

    fn explore(&mut self, p: &Predicates, r: &Readings) -> Command {
        if p.prey_near {
            if !matches!(self.explore, Explore::Centre { .. } | Explore::Approach { .. }) {
                self.recentres = 0;
            }
            self.explore = match self.explore {
                // Already between the jaws: straight on until the bumper touches it.
                _ if p.prey_in_gripper => Explore::Approach { misses: 0, best: r.front },
                Explore::WalkTurn { left, .. } | Explore::SearchNear { left, .. } => {
                    // Seen while turning: keep turning the same way to the darkest bearing.
                    Explore::Centre { left, best: r.front, rest: self.timing.centre, improved: false, reversed: true }
                }
                Explore::WalkStraight => Explore::Approach { misses: 0, best: r.front },
                other => other,
            };
        }
        match self.explore {
            Explore::WalkTurn { left, rest } => {
                self.behaviour = Behaviour::RandomWalkTurn;
                self.explore =
                    if rest <= 1 { Explore::WalkStraight } else { Explore::WalkTurn { left, rest: rest - 1 } };
                Command::turn(left)
            }
            Explore::WalkStraight => {
                if self.rng.random::<f64>() < self.timing.p_switch {
                    self.explore = self.new_search_near();
                    return self.explore(p, r);
                }
                self.behaviour = Behaviour::RandomWalkStraight;
                Command::FORWARD
            }
            Explore::SearchNear { left, rest } => {
                if rest == 0 {
                    self.explore = self.new_walk();
                    return self.explore(p, r);
                }
                self.behaviour = Behaviour::SearchNear;
                self.explore = Explore::SearchNear { left, rest: rest - 1 };
                Command::turn(left)
            }
            Explore::Centre { left, best, rest, improved, reversed } => {
                self.behaviour = Behaviour::GotoPrey;
                let hysteresis = self.front_hysteresis();
                let approach = Explore::Approach { misses: 0, best: r.front };
                if !p.prey_near || rest == 0 {
                    self.explore = approach;
                    return Command::FORWARD;
                }
                if (r.front as f64) > best as f64 + hysteresis {
                    if improved || reversed {
                        // Passed the darkest bearing: head straight for the prey.
                        self.explore = approach;
                        return Command::FORWARD;
                    }
                    // Turning the wrong way: sweep back the other way.
                    self.explore = Explore::Centre {
                        left: !left,
                        best: r.front,
                        rest: self.timing.centre,
                        improved: false,
                        reversed: true,
                    };
                    return Command::turn(!left);
                }
                let improved = improved || (r.front as f64) + hysteresis < best as f64;
                self.explore = Explore::Centre { left, best: best.min(r.front), rest: rest - 1, improved, reversed };
                Command::turn(left)
            }
            Explore::Approach { misses, best } => {
                self.behaviour = Behaviour::GotoPrey;
                let misses = if p.prey_near { 0 } else { misses + 1 };
                if misses >= self.timing.lost_cycles {
                    self.explore = self.new_search_near();
                    return self.explore(p, r);
                }
                if p.prey_near
                    && (r.front as f64) > best as f64 + self.front_hysteresis()
                    && self.recentres < MAX_RECENTRES
                {
                    // The prey is drifting off the axis: sweep to find it again, first one
                    // way, then the other.
                    let left = self.coin();
                    self.explore = Explore::Centre {
                        left,
                        best: r.front,
                        rest: self.timing.centre,
                        improved: false,
                        reversed: false,
                    };
                    self.recentres += 1;
                    return self.explore(p, r);
                }
                self.explore = Explore::Approach { misses, best: best.min(r.front) };
                Command::FORWARD
            }
        }
    }

    /// How much a front reading must change to count as a change and not noise.
    fn front_hysteresis(&self) -> f64 {
        (2.5 * self.thresholds.front_sd).max(5.0)
    }

    fn search_nest(&mut self) -> Command {
        self.behaviour = Behaviour::SearchNest;
        let s = self.smoothed_back();
        let h = self.timing.nest_hysteresis;
        match self.nest {
            Nest::Scan { left, mut min, mut peak, mut rose, cycles } => {
                if !rose {
                    min = min.min(s);
                    // A rise counts only if it is more than noise: the light's own swing
                    // as the back turns towards it is far larger.
                    if s >= min + (self.timing.nest_rise * min).max(3.0 * h) {
                        rose = true;
                        peak = s;
                    }
                } else {
                    peak = peak.max(s);
                    if s + h <= peak {
                        // The maximum has just been passed: the back faces the light.
                        return self.start_drive();
                    }
                }
                if cycles >= self.timing.scan_timeout {
                    return self.start_drive();
                }
                self.nest = Nest::Scan { left, min, peak, rose, cycles: cycles + 1 };
                Command::turn(left)
            }
            Nest::Drive { best } => {
                if s + h < best {
                    // Moving away from the light: start over.
                    self.nest = self.new_scan();
                    return self.search_nest();
                }
                self.nest = Nest::Drive { best: best.max(s) };
                Command::BACKWARD
            }
        }
    }

    /// Ends a scan: drive backwards, judging progress from fresh readings only (the
    /// smoothing window still holds the readings from around the peak).
    fn start_drive(&mut self) -> Command {
        self.nest = Nest::Drive { best: f64::NEG_INFINITY };
        self.back_count = 0;
        Command::BACKWARD
    }

    fn leave_prey(&mut self) -> Command {
        self.behaviour = Behaviour::LeavePrey;
        if self.leave == Leave::Idle {
            self.leave = Leave::Turning(self.timing.leave_turn);
        }
        match self.leave {
            Leave::Idle => Command::STOP,
            Leave::Turning(k) => {
                self.leave = if k <= 1 { Leave::Opening(self.timing.gripper) } else { Leave::Turning(k - 1) };
                Command::TURN_RIGHT
            }
            Leave::Opening(k) => {
                if k <= 1 {
                    self.leave = Leave::Idle;
                    self.gripper_closed = false;
                    self.nest = self.new_scan();
                    self.back_count = 0;
                } else {
                    self.leave = Leave::Opening(k - 1);
                }
                Command::gripper(GripperMotor::Open)
            }
        }
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;

    #[test]
    fn the_robots_of_a_program_hold_its_values_once() {
        let t = Thresholds { b_t: 60, p_t: 500, n_t: 700, front_sd: 2.0, back_sd: 2.0 };
        let program = Program::new(&ControllerParams::default(), crate::LeavingParams::default().build());
        let (a, b): (Controller, Controller) = (program.robot(t, 1), program.robot(t, 2));
        assert!(Shared::ptr_eq(&a.timing, &b.timing));
        // What a controller keeps of its own, with its durations and its rule's constants
        // shared: a large colony holds a million.
        assert!(std::mem::size_of::<Controller>() <= 256, "{} bytes", std::mem::size_of::<Controller>());
    }
}
