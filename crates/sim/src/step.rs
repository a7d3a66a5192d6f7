//! A run set up and ready to step: the world, the robots' controllers, and the one
//! control cycle that moves them all (docs/model.md §3).
//!
//! Each 100 ms cycle follows ARGoS's tick order: every controller turns the readings of
//! the last sense into commands (control), the nest-mates' broadcasts of this cycle are
//! delivered (only under rules that listen to cues, [`crate::broadcast`]), the world
//! applies the commands and moves (actuate, physics), then senses again.

use crate::broadcast::{BroadcastParams, deliver};
use crate::config::{Checked, Start};
use preyswarm_robot::leaving::LeavingRule;
use preyswarm_robot::{CalibrationError, Controller, Program, Readings, Thresholds};
use preyswarm_world::rng::{Stream, StreamRng, stream, stream_seed};
use preyswarm_world::world::{calibration_samples_into, nest_poses_on};
use preyswarm_world::{PreySchedule, Threads, Traits, World};
use std::fmt;

/// Why a run could not start.
#[derive(Clone, Debug, PartialEq)]
pub enum RunError {
    /// The robots do not fit in the arena at the start.
    NoRoom {
        /// How many robots were asked for.
        robots: usize,
    },
    /// A run kept in memory would hold a time series larger than the limit.
    TooLongToHold {
        /// The run's duration, in seconds.
        duration_s: f64,
        /// The longest that fits, in seconds.
        longest_s: f64,
    },
    /// The robots' logs grew beyond what a run may hold.
    LogsTooLarge {
        /// Events in the logs.
        events: usize,
        /// When, in seconds.
        at_s: f64,
    },
    /// The threads asked for could not be started.
    Threads(String),
    /// A robot's thresholds could not be calibrated.
    Calibration {
        /// The robot's name.
        robot: String,
        /// Why.
        cause: CalibrationError,
    },
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::NoRoom { robots } => {
                write!(f, "{robots} robots do not fit in the arena (raise arena.radius or lower colony.robots)")
            }
            RunError::Calibration { robot, cause } => write!(f, "{robot}: {cause}"),
            RunError::Threads(why) => f.write_str(why),
            RunError::LogsTooLarge { events, at_s } => write!(
                f,
                "the robots' logs hold {events} events at {at_s} s, more than a run may keep ({}): shorten run.duration, or use fewer robots or longer trips (controller.t_l, controller.exit_period)",
                MAX_LOGGED_EVENTS
            ),
            RunError::TooLongToHold { duration_s, longest_s } => write!(
                f,
                "run.duration = {duration_s} s is too long to keep this run's time series in memory (at most {longest_s} s for its robots); `preyswarm run` streams it to disk and takes any duration"
            ),
        }
    }
}

/// The most events the robots' logs may hold in all in one run, about 2 GB with the
/// copies the end of a run makes.
pub const MAX_LOGGED_EVENTS: usize = 40_000_000;

/// The message names the cause already, so no error has a separate source (a chain
/// printed whole would repeat it).
impl std::error::Error for RunError {}

/// The robot's name for a pool number: `Mind` and the number in decimal.
pub fn robot_name(pool_id: u32) -> String {
    // Digit by digit rather than through the formatting machinery, which cost a twentieth
    // of the end of a large run, where every robot's record takes its name.
    let mut digits = [0u8; 10];
    let (mut n, mut k) = (pool_id, digits.len());
    loop {
        k -= 1;
        digits[k] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    let mut name = String::with_capacity(4 + digits.len() - k);
    name.push_str("Mind");
    name.extend(digits[k..].iter().map(|&d| char::from(d)));
    name
}

/// A run set up and ready to step: the world and the robots. Used by the run module's `run`, and by
/// anyone who wants to watch a run step by step.
pub struct Sim {
    /// The world.
    pub world: World,
    /// One controller per robot.
    pub controllers: Vec<Controller>,
    /// The robots' pool numbers.
    pub members: Vec<u32>,
    readings: Vec<Readings>,
    commands: Vec<preyswarm_robot::Command>,
    /// Colony totals of control cycles so far, as the simulation sees them (not the logs).
    pub activity: Activity,
    broadcast: BroadcastParams,
    /// Whether any robot's rule listens to cues: only then are broadcasts delivered.
    listening: bool,
    broadcast_rng: StreamRng,
    threads: Threads,
    /// The controllers' time so far, in seconds, once counted ([`Sim::count_phase_times`]).
    control_s: Option<f64>,
}

/// Wall time a run's steps have spent in each of their parts since
/// [`Sim::count_phase_times`]: the control cycles, and the world's parts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepPhases {
    /// Every robot's control cycle, and the cues delivered between them, in seconds.
    pub control_s: f64,
    /// The world's parts of the steps.
    pub world: preyswarm_world::PhaseTimes,
}

impl std::ops::AddAssign for StepPhases {
    fn add_assign(&mut self, o: StepPhases) {
        self.control_s += o.control_s;
        self.world += o.world;
    }
}

/// One robot's board in the simulator: the readings the world sensed for it, the command
/// the world will carry out, and the robot's own clock. Every simulated control cycle runs
/// through [`preyswarm_robot::board::cycle`] on it, as a robot's firmware does on its board.
struct SimBoard<'a> {
    readings: &'a Readings,
    command: &'a mut preyswarm_robot::Command,
    cycle: u32,
}

impl preyswarm_robot::board::Clock for SimBoard<'_> {
    fn now_ms(&mut self) -> u64 {
        self.cycle as u64 * 100
    }
}

impl preyswarm_robot::board::Board for SimBoard<'_> {
    fn read(&mut self) -> Readings {
        *self.readings
    }
    fn command(&mut self, command: &preyswarm_robot::Command) {
        *self.command = *command;
    }
    /// The world steps between cycles: there is nothing to wait for.
    fn wait_until(&mut self, _ms: u64) {}
}

/// How the colony spent its control cycles, counted by the simulation: robots out of
/// Rest, and of those, avoiding an obstacle or scanning on the spot for the nest light
/// (docs/model.md §7.12).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Activity {
    /// Robot-cycles in any state but Rest.
    pub active: u64,
    /// Robot-cycles in AvoidObstacle (bumped into a nest-mate, the wall or a prey).
    pub blocked: u64,
    /// Robot-cycles in SearchNest turning on the spot (circling to find the light).
    pub circling: u64,
}

impl std::ops::Add for Activity {
    type Output = Activity;
    fn add(self, o: Activity) -> Activity {
        Activity {
            active: self.active + o.active,
            blocked: self.blocked + o.blocked,
            circling: self.circling + o.circling,
        }
    }
}

impl Sim {
    /// Builds the world and calibrates every robot.
    pub fn new(config: &Checked, seed: u64) -> Result<Sim, RunError> {
        Sim::on_threads(config, seed, Threads::default())
    }

    /// As [`Sim::new`], calibrating the robots on `threads`, on which the run's steps will
    /// run too ([`Sim::set_threads`]).
    pub fn on_threads(config: &Checked, seed: u64, threads: Threads) -> Result<Sim, RunError> {
        let wp = config.world_params();
        let members = config.members();
        let n = members.len();
        let poses = nest_poses_on(&wp, n, config.colony.start_inner, config.colony.start_outer, &threads)
            .ok_or(RunError::NoRoom { robots: n })?;
        // Each pool robot's traits come from its own stream, so they are drawn on the run's
        // threads; the bodies are built from the traits and the poses where they lie.
        let traits = threads.map(n, |k| config.traits.draw(config.colony.pool_seed, members[k]));
        let seconds = config.run.duration.ceil() as u32;
        let schedule = PreySchedule::generate(&wp.prey, seconds, seed);
        let body = |i: usize| (traits[i], poses[i].0, poses[i].1);
        Sim::setup(config, seed, n, body, schedule, &members, threads)
    }

    /// Builds a run with explicit bodies (traits, position, heading), prey schedule and pool
    /// numbers instead of those the configuration would draw: for staged situations in
    /// tests, and for designs that share a schedule between runs.
    pub fn with_setup(
        config: &Checked,
        seed: u64,
        bodies: &[(Traits, preyswarm_world::Vec2, f64)],
        schedule: PreySchedule,
        members: &[u32],
    ) -> Result<Sim, RunError> {
        Sim::setup(config, seed, bodies.len(), |i| bodies[i], schedule, members, Threads::default())
    }

    /// The run of `n` robots, robot i's traits, position and heading being `body(i)`.
    fn setup(
        config: &Checked,
        seed: u64,
        n: usize,
        body: impl Fn(usize) -> (Traits, preyswarm_world::Vec2, f64) + Sync + Send,
        schedule: PreySchedule,
        members: &[u32],
        threads: Threads,
    ) -> Result<Sim, RunError> {
        let wp = config.world_params();
        // Each robot calibrates from its own stream: on any thread, the same thresholds.
        // Each thread draws its robots' samples into the same three vectors.
        thread_local! {
            static SAMPLES: std::cell::RefCell<[Vec<u16>; 3]> = Default::default();
        }
        let thresholds = threads.try_map(n, |i| {
            SAMPLES
                .with_borrow_mut(|out| {
                    calibration_samples_into(&wp, &body(i).0, seed, i as u64, out);
                    let [grip, ahead, nest] = &*out;
                    let samples =
                        preyswarm_robot::CalibrationSamples { prey_in_gripper: grip, prey_ahead: ahead, in_nest: nest };
                    Thresholds::calibrate(&samples, &config.controller.calibration)
                })
                .map_err(|cause| RunError::Calibration { robot: robot_name(members[i]), cause })
        })?;
        // Every robot runs one program: its durations and its rule's constants are held once.
        let program = Program::new(&config.controller, config.leaving.build());
        let controllers = threads.map(n, |i| {
            let mut c = program.robot(thresholds[i], stream_seed(seed, Stream::Controller, i as u64));
            if config.colony.start == Start::Search {
                c.start_searching();
            }
            c
        });
        drop(thresholds);
        let controllers_listen = controllers.iter().any(|c| c.rule().uses_cues());
        let mut readings = vec![Readings::default(); n];
        let world = World::from_fn(wp, n, body, schedule, seed, threads.clone(), Some(&mut readings));
        let mut sim = Sim {
            world,
            controllers,
            members: members.to_vec(),
            readings,
            commands: vec![preyswarm_robot::Command::STOP; n],
            activity: Activity::default(),
            broadcast: config.broadcast,
            listening: controllers_listen,
            broadcast_rng: stream(seed, Stream::Broadcast, 0),
            threads: Threads::default(),
            control_s: None,
        };
        sim.set_threads(threads);
        Ok(sim)
    }

    /// The threads the run's per-robot phases use.
    pub fn threads(&self) -> &Threads {
        &self.threads
    }

    /// The run taken apart at its end: the world, the controllers, the pool numbers and the
    /// colony's activity.
    pub fn into_parts(self) -> (World, Vec<Controller>, Vec<u32>, Activity) {
        (self.world, self.controllers, self.members, self.activity)
    }

    /// The readings each robot will act on in its next control cycle.
    pub fn readings(&self) -> &[Readings] {
        &self.readings
    }

    /// The commands each robot gave in the last control cycle.
    pub fn commands(&self) -> &[preyswarm_robot::Command] {
        &self.commands
    }

    /// Runs the per-robot phases of every step (control, sensing, contacts) on `threads`:
    /// a run gives the same bits on any number of threads (docs/model.md §7.19).
    pub fn set_threads(&mut self, threads: Threads) {
        self.world.set_threads(threads.clone());
        self.threads = threads;
    }

    /// From now on, adds up the wall time each part of a step takes ([`StepPhases`]); no
    /// value changes.
    pub fn count_phase_times(&mut self) {
        self.world.count_phase_times();
        self.control_s.get_or_insert(0.0);
    }

    /// The time each part of the steps has taken since [`Sim::count_phase_times`], if
    /// called.
    pub fn phase_times(&self) -> Option<StepPhases> {
        Some(StepPhases { control_s: self.control_s?, world: self.world.phase_times()? })
    }

    /// One control cycle of every robot, then one world step and a new sense.
    pub fn step(&mut self) {
        use preyswarm_robot::{Behaviour, State};
        let clock = self.control_s.is_some().then(std::time::Instant::now);
        let readings = &self.readings;
        self.activity = self.activity
            + self.threads.sum2(&mut self.controllers, &mut self.commands, |i, c, m| {
                *m = preyswarm_robot::board::cycle(
                    &mut SimBoard { readings: &readings[i], command: m, cycle: c.cycle() },
                    c,
                );
                let mut a = Activity::default();
                if c.state() != State::Rest {
                    a.active = 1;
                    match c.behaviour() {
                        Behaviour::AvoidObstacle => a.blocked = 1,
                        Behaviour::SearchNest if m.left != 0.0 && m.left == -m.right => a.circling = 1,
                        _ => {}
                    }
                }
                a
            });
        if self.listening {
            deliver(&self.broadcast, &self.world, &mut self.controllers, &mut self.broadcast_rng);
        }
        if let (Some(t0), Some(c)) = (clock, self.control_s.as_mut()) {
            *c += t0.elapsed().as_secs_f64();
        }
        self.world.step_and_sense(&self.commands, &mut self.readings);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_robot_is_named_mind_and_its_number_in_decimal() {
        for id in [0, 1, 9, 10, 99, 100, 4242, 999_999, 1_000_000, u32::MAX - 1, u32::MAX] {
            assert_eq!(super::robot_name(id), format!("Mind{id}"));
        }
    }
}
