//! The state of the arena and its step (docs/model.md §3, §7.5).
//!
//! One step of [`DT`] seconds follows ARGoS's tick order: the caller's motor commands are
//! applied (actuate), bodies move and collide (physics), then [`World::sense`] produces the
//! readings the controllers will see. Robots move one after another in index order; each
//! move is swept against the wall and every nearby body and stops at first contact, so
//! bodies never interpenetrate.
//!
//! A large colony's bodies are stored in space order (docs/model.md §7.19): every few
//! seconds they are re-sorted by the cell of the robot grid they stand in, so that robots
//! sensed or touched together lie together in memory. A robot's index (its identity, in
//! every input and output) and its *slot* (where its body is stored) then differ. Nothing
//! observable depends on the slots: robots still move in index order, and a grid cell's
//! robots are met in index order by every query.

use crate::geometry::{sweep_circle, sweep_inside};
use crate::grid::{Grid, Runs};
use crate::params::WorldParams;
use crate::prey::PreySchedule;
use crate::rng::{Stream, StreamRng, stream};
use crate::sensors::{FrontModel, back_raw, coverage, front_raw, to_reading};
use crate::threads::Threads;
use crate::traits::Traits;
use crate::{DT, Vec2};
use preyswarm_robot::{BUMPER_READING, Command, GripperMotor, Readings};
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

/// Tolerance within which two bodies count as touching, in metres.
const CONTACT: f64 = 1e-3;
/// Gap left between bodies when a move stops at contact, in metres.
const SKIN: f64 = 1e-6;
/// Gripper position (0 open, 1 closed) below which an opening gripper lets go.
const RELEASE_AT: f64 = 0.8;

#[derive(Clone, Debug)]
struct Body {
    heading: f64,
    traits: Traits,
    noise: StreamRng,
    gripper: f64,
    distance: f64,
    /// The prey the gripper holds ([`NOT_HOLDING`] if none): see [`Body::held`].
    holding: u32,
    front_bumper: bool,
    back_bumper: bool,
    /// Whether the prey this body shoved in the step lay ahead (within 90° of its heading)
    /// or behind, until its bumpers are found after the moves: pushing presses a bumper
    /// although the prey has slid out of touch. The heading does not change in between.
    shoved: Option<bool>,
}

/// [`Body::holding`] when the gripper holds no prey: a prey's index fits in 32 bits, and so
/// a body fits in fewer cache lines than with an `Option<usize>`.
const NOT_HOLDING: u32 = u32::MAX;

impl Body {
    /// The index of the prey the gripper holds.
    #[inline]
    fn held(&self) -> Option<usize> {
        (self.holding != NOT_HOLDING).then_some(self.holding as usize)
    }

    /// Notes that the gripper holds prey `k`, or none.
    #[inline]
    fn set_held(&mut self, k: Option<usize>) {
        self.holding = k.map_or(NOT_HOLDING, |k| u32::try_from(k).expect("fewer than 2^32 - 1 prey"));
    }
}

#[derive(Clone, Copy, Debug)]
struct Prey {
    pos: Vec2,
    /// When it vanishes if it lies free then, in seconds (infinite: never).
    expires_s: f64,
    holders: [usize; 2],
    offsets: [Vec2; 2],
    n_holders: u8,
    alive: bool,
}

impl Prey {
    fn held_by(&self, i: usize) -> bool {
        self.holders[..self.n_holders as usize].contains(&i)
    }
}

/// What can be observed of one robot from outside (for outputs and the viewer; never for
/// a controller).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotView {
    /// Centre of the body, in metres.
    pub pos: Vec2,
    /// Heading, radians counter-clockwise from east.
    pub heading: f64,
    /// Whether the gripper holds a prey.
    pub holding: bool,
    /// Gripper position, 0 open to 1 closed.
    pub gripper: f64,
    /// The front bumper is pressed.
    pub front_bumper: bool,
    /// The back bumper is pressed.
    pub back_bumper: bool,
    /// Distance driven so far, in metres.
    pub distance: f64,
}

/// What can be observed of one prey.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreyView {
    /// Centre, in metres.
    pub pos: Vec2,
    /// How many grippers hold it (0, 1 or 2).
    pub holders: u8,
}

/// The arena, its prey and the robots' bodies.
#[derive(Clone, Debug)]
pub struct World {
    p: WorldParams,
    steps: u64,
    robots: Vec<Body>,
    /// Robot positions, apart from the bodies so that neighbour queries touch little memory.
    pos: Vec<Vec2>,
    /// Unit heading vectors.
    dir: Vec<Vec2>,
    prey: Vec<Prey>,
    schedule: PreySchedule,
    next_arrival: usize,
    /// Prey due but not yet put down: where, and their index in the schedule.
    pending: Vec<(Vec2, usize)>,
    /// The seed of the prey's lifetimes.
    seed: u64,
    vanished: u32,
    /// Whether a prey came since the prey grid was last rebuilt.
    prey_arrived: bool,
    /// Whether a prey was taken away (retrieved or vanished) and is still to be removed.
    prey_died: bool,
    robot_grid: Grid,
    prey_grid: Grid,
    rng: StreamRng,
    front_model: FrontModel,
    appeared: u32,
    retrieved: u32,
    first_grasp_s: Option<f64>,
    threads: Threads,
    /// The fastest a track command can drive a body (m/s) and turn it (rad/s): see
    /// [`step_bounds`].
    speed_caps: (f64, f64),
    /// Steps between re-sorts of the bodies into space order (0: never).
    resort_every: u64,
    /// Steps between rebuilds of the robot grid, whose cells are large enough for the
    /// bodies to move that many steps in between ([`World::set_grid_every`]).
    grid_every: u64,
    /// What the robot grid is made from, for any period.
    grid_spec: RobotGridSpec,
    /// Whether the robot grid's cells are sized for the moves' runs ([`RobotGridSpec::grid`]).
    cells_for_moves: bool,
    /// Whether the moves read grid runs looked up in space order ([`World::look_up_runs`]).
    runs: bool,
    /// Where the bodies are stored, once they have been re-sorted (until then each robot's
    /// slot is its index).
    order: Option<Order>,
    /// The time spent in each part of the steps, once counted.
    phase_times: Option<PhaseTimes>,
}

/// Wall time a world's steps have spent in each of their parts since it began to count them
/// ([`World::count_phase_times`]): what `preyswarm bench --phases` reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Prey arrivals and placements, the grids' rebuilds and the bodies' re-sorts, in
    /// seconds.
    pub grids_s: f64,
    /// The grippers and the moves, and the removal of retrieved prey, in seconds.
    pub moves_s: f64,
    /// Contacts and bumpers, the sensors, and the readings put back in the robots' order,
    /// in seconds.
    pub sensing_s: f64,
}

impl std::ops::AddAssign for PhaseTimes {
    fn add_assign(&mut self, o: PhaseTimes) {
        self.grids_s += o.grids_s;
        self.moves_s += o.moves_s;
        self.sensing_s += o.sensing_s;
    }
}

/// Robots stored apart from index order: the robot in each slot, the slot of each robot,
/// and each slot's readings before they go back into index order.
#[derive(Clone, Debug)]
struct Order {
    index_of: Vec<u32>,
    slot_of: Vec<u32>,
    sensed: Vec<Readings>,
    /// Each slot's runs of the robot grid and the prey grid that its move's sweep reads,
    /// looked up in slot order after the grids' rebuild ([`World::look_up_runs`]), when
    /// `runs_valid`.
    runs: Vec<MoveRuns>,
    /// Whether this step's `runs` were looked up: not when a grid is sparse, the moves
    /// could reach beyond the 3×3 cells, or the runs are not used.
    runs_valid: bool,
    /// Whether every slot's runs are to be looked up again before the next moves: the robot
    /// grid was rebuilt or the bodies re-sorted.
    runs_due: bool,
    /// Whether the prey's runs are, as the prey's grid was rebuilt.
    prey_runs_due: bool,
}

/// What a slot's move reads of the grids, looked up in slot order before the moves
/// ([`World::look_up_runs`]): the runs of the robot grid and the prey grid around it, and its
/// own place in the robot grid, which the move updates. One cache line each, so that a move
/// in index order waits for one line of them, not for two or three.
#[derive(Clone, Copy, Debug, Default)]
#[repr(align(64))]
struct MoveRuns {
    grids: [Runs; 2],
    place: u32,
}

/// The fewest robots whose bodies are re-sorted into space order: below, they all fit in
/// the processor's caches anyway.
pub const RESORT_FROM: usize = 4096;
/// Steps between re-sorts (5 s): robots move a few grid cells at most in that time, so
/// their storage stays mostly in space order in between (re-sorting every second measured
/// no faster).
pub const RESORT_EVERY: u64 = 50;
/// Steps between rebuilds of the robot grid from [`RESORT_FROM`] robots (docs/model.md
/// §7.19): its cells are then larger by three steps' moves, and the grid runs each move
/// reads are looked up at each rebuild only (and again for the prey when their grid is
/// rebuilt).
pub const GRID_EVERY: u64 = 4;

/// What a world's robot grid is made from: the half side of the square it covers, how far
/// a query must reach around a point, how far a body's step may move it, the drift a grid
/// rebuilt every step allows for ([`step_bounds`]), and two bodies' radii (how near two
/// robots' centres come in a move's contact).
#[derive(Clone, Copy, Debug)]
struct RobotGridSpec {
    extent: f64,
    reach: f64,
    step: f64,
    drift: f64,
    bodies: f64,
}

impl RobotGridSpec {
    /// The robot grid of a world that rebuilds it every `every` steps: its cells grow by
    /// the moves made between two rebuilds, beyond the first. With `for_moves` (from
    /// [`RESORT_FROM`] robots), they are as small as the moves' grid runs allow, the 3×3
    /// cells around a body holding every robot its moves until the next rebuild can meet,
    /// rather than as large as the front sensor's reach: the sensor's box and every other
    /// robot query read the cells their box covers, whatever their size, and smaller cells
    /// hold fewer robots outside it (docs/model.md §7.19).
    fn grid(&self, every: u64, for_moves: bool) -> Grid {
        // A millimetre spares the moves' test (`World::look_up_runs`) any rounding.
        let reach = if for_moves { self.bodies + every as f64 * self.step * (1.0 + 1e-6) + 1e-3 } else { self.reach };
        Grid::new(self.extent, reach, self.drift + (every - 1) as f64 * self.step)
    }
}

/// What sensing and contact detection read of the world, borrowed apart from the bodies so
/// that each robot's phase can change its own body on any thread.
struct Env<'a> {
    p: &'a WorldParams,
    pos: &'a [Vec2],
    dir: &'a [Vec2],
    prey: &'a [Prey],
    robot_grid: &'a Grid,
    prey_grid: &'a Grid,
    front_model: FrontModel,
}

/// Whether a contact in direction `dir` from a body heading along `h` presses its front
/// whisker (within 90° of the heading) rather than its back lever; `dir` need not be
/// normalised.
#[inline]
fn presses_front(h: Vec2, dir: Vec2) -> bool {
    h.dot(dir) >= 0.0
}

/// How far the fastest body (speed trait `fastest`) may go in one step, and so how far an
/// item may be from where a grid's rebuild binned it (docs/model.md §7.5): the cap on a
/// body's speed and turning rate, as a multiple of `top_speed` and `turn_rate`, and the
/// grids' drift in metres.
///
/// The cap is 2.4, or the fastest trait times 1 + 8 `motion_noise` if that is more: a
/// track's noise would have to exceed 8 standard deviations for the cap to bind (21 in the
/// default colony, whose speed traits reach 1.15). The drift is a capped step, plus how far
/// a held prey can swing about its holder in a step (at least a centimetre, to spare for
/// rounding).
fn step_bounds(p: &WorldParams, fastest: f64) -> (f64, f64) {
    let b = &p.body;
    let half = (fastest * (1.0 + 8.0 * b.motion_noise) / 2.0).max(1.2);
    // A held prey lies between the jaws; it swings about the holder by at most its distance
    // times the turn (and never farther than across the circle).
    let jaws = Vec2::new(b.radius + p.prey.radius + b.grip_depth, b.grip_half_width).norm();
    let turn = 2.0 * half * b.turn_rate.to_radians() * b.drag_turn_factor * DT;
    let swing = jaws * turn.min(2.0);
    (2.0 * half, 2.0 * b.top_speed * half * DT + swing.max(0.01))
}

/// Whether a prey at `rel` (in the robot's frame: x forward, y left) lies between the
/// gripper's jaws.
fn in_jaws(p: &WorldParams, rel: Vec2) -> bool {
    let gap = rel.x - p.body.radius - p.prey.radius;
    (-0.01..=p.body.grip_depth).contains(&gap) && rel.y.abs() <= p.body.grip_half_width
}

impl World {
    /// A world with robots of the given traits at the given poses (position, heading), the
    /// prey of `schedule`, and noise streams from `seed`.
    pub fn new(p: WorldParams, robots: &[(Traits, Vec2, f64)], schedule: PreySchedule, seed: u64) -> World {
        World::on_threads(p, robots, schedule, seed, Threads::default())
    }

    /// As [`World::new`], building the bodies and their first contacts on `threads`, on
    /// which its steps will run too ([`World::set_threads`]): the same world on any number.
    pub fn on_threads(
        p: WorldParams,
        robots: &[(Traits, Vec2, f64)],
        schedule: PreySchedule,
        seed: u64,
        threads: Threads,
    ) -> World {
        World::from_fn(p, robots.len(), |i| robots[i], schedule, seed, threads, None)
    }

    /// [`World::on_threads`] followed by [`World::sense`] into `out`, with the same world
    /// and readings: each robot's first contacts are found in the pass that reads its
    /// sensors, in one query of its neighbours for both, as a step does (a million robots'
    /// set-up saves a pass over them).
    pub fn sensed_on_threads(
        p: WorldParams,
        robots: &[(Traits, Vec2, f64)],
        schedule: PreySchedule,
        seed: u64,
        threads: Threads,
        out: &mut [Readings],
    ) -> World {
        World::from_fn(p, robots.len(), |i| robots[i], schedule, seed, threads, Some(out))
    }

    /// A world of `n` robots, robot i's traits, position and heading being `robot(i)`, on
    /// `threads`: a colony drawn into separate arrays of traits and poses is built without
    /// first copying them into one (a million robots' set-up writes 88 MB less). With
    /// `sense_into`, [`World::sensed_on_threads`]: the first contacts found in the pass that
    /// reads the sensors into it; without, [`World::on_threads`].
    pub fn from_fn(
        p: WorldParams,
        n: usize,
        robot: impl Fn(usize) -> (Traits, Vec2, f64) + Sync + Send,
        schedule: PreySchedule,
        seed: u64,
        threads: Threads,
        sense_into: Option<&mut [Readings]>,
    ) -> World {
        // A query must find everything within the farthest interaction of a point (what
        // the front sensor sees, queried around the sensor; contacts and grasps, queried
        // around the body; a prey touching the body, queried around the sensor) while
        // bodies move up to a step's drift from where the step's rebuild binned them (with a
        // centimetre to spare for rounding).
        let (r, pr) = (p.body.radius, p.prey.radius);
        let reach = (p.front_sensor.range + r.max(pr)).max(2.0 * r + pr + p.body.grip_depth.max(CONTACT));
        let fastest = (0..n).map(|i| robot(i).0.speed).fold(0.0, f64::max);
        let (cap, drift) = step_bounds(&p, fastest);
        let speed_caps = (cap * p.body.top_speed, cap * p.body.turn_rate.to_radians());
        let extent = p.arena.radius + 0.01;
        // A colony this large is kept in space order, its robot grid rebuilt every few steps
        // in cells sized for the moves.
        let large = n >= RESORT_FROM;
        let grid_every = if large { GRID_EVERY } else { 1 };
        let grid_spec = RobotGridSpec { extent, reach, step: speed_caps.0 * DT, drift, bodies: 2.0 * r };
        let bodies = threads.map(n, |i| {
            let (traits, _, heading) = robot(i);
            Body {
                heading,
                traits,
                noise: stream(seed, Stream::Noise, i as u64),
                gripper: 0.0,
                distance: 0.0,
                holding: NOT_HOLDING,
                front_bumper: false,
                back_bumper: false,
                shoved: None,
            }
        });
        let front_model = FrontModel::new(&p.front_sensor);
        let mut w = World {
            p,
            steps: 0,
            robots: bodies,
            pos: (0..n).map(|i| robot(i).1).collect(),
            // A colony's headings run to millions of radians (a spiral's turns), whose sines
            // and cosines are slow: made on the run's threads, as the bodies are.
            dir: threads.map(n, |i| Vec2::from_angle(robot(i).2)),
            prey: Vec::with_capacity(64),
            schedule,
            next_arrival: 0,
            pending: Vec::with_capacity(16),
            seed,
            vanished: 0,
            prey_arrived: true,
            prey_died: false,
            robot_grid: grid_spec.grid(grid_every, large),
            cells_for_moves: large,
            // Every robot queries the prey's grid each step, however few the prey.
            prey_grid: Grid::new(extent, reach, drift).tracking_moves().queried_by(n),
            rng: stream(seed, Stream::World, 0),
            front_model,
            appeared: 0,
            retrieved: 0,
            first_grasp_s: None,
            threads,
            speed_caps,
            resort_every: if large { RESORT_EVERY } else { 0 },
            grid_every,
            grid_spec,
            runs: true,
            order: None,
            phase_times: None,
        };
        w.rebuild_grids();
        w.arrive(0);
        w.place_pending();
        // The robots have not moved: only the prey's grid may have changed.
        if w.prey_arrived {
            w.rebuild_prey_grid();
        }
        match sense_into {
            Some(out) => w.sense_with(out, true),
            None => w.update_contacts(),
        }
        w
    }

    /// Runs the per-robot phases of each step (sensing, contacts) on `threads`: the
    /// results are the same bits on any number of threads.
    pub fn set_threads(&mut self, threads: Threads) {
        self.threads = threads;
    }

    /// Re-sorts the bodies into space order every `steps` steps (0: never); by default
    /// every [`RESORT_EVERY`] steps from [`RESORT_FROM`] robots. No output depends on it.
    pub fn set_resort_every(&mut self, steps: u64) {
        self.resort_every = steps;
    }

    /// Rebuilds the robot grid every `steps` steps (at least 1), its cells made larger by
    /// the moves the bodies can make in between, and the grid runs the moves read looked up
    /// at each rebuild; by default every [`GRID_EVERY`] steps from [`RESORT_FROM`] robots,
    /// every step below. Every query meets every body within its reach whatever the period;
    /// only the order in which one query meets the robots can differ, which can move a front
    /// sensor's coverage (a product over the bodies it sees) in its last bits where it sees
    /// three or more robots (docs/model.md §7.19).
    pub fn set_grid_every(&mut self, steps: u64) {
        self.grid_every = steps.max(1);
        self.remake_robot_grid();
    }

    /// Sizes the robot grid's cells for the moves' grid runs (`true`, the default from
    /// [`RESORT_FROM`] robots: the 3×3 cells around a body hold what its moves until the
    /// next rebuild can meet) or for the front sensor's reach (`false`, the default below).
    /// As with [`World::set_grid_every`], only the order in which one query meets the
    /// robots can differ (docs/model.md §7.19).
    pub fn set_grid_cells_for_moves(&mut self, on: bool) {
        self.cells_for_moves = on;
        self.remake_robot_grid();
    }

    /// The robot grid made again for its period and cells, and rebuilt.
    fn remake_robot_grid(&mut self) {
        self.robot_grid = self.grid_spec.grid(self.grid_every, self.cells_for_moves);
        self.rebuild_robot_grid();
    }

    /// Whether, once the bodies are stored in space order, each step looks up in that order
    /// the grid runs its moves read (the default) or the moves query the grids themselves:
    /// the same moves either way, as the tests check by stepping a world each way.
    pub fn set_runs_looked_up(&mut self, on: bool) {
        self.runs = on;
    }

    /// Whether the last step's moves read grid runs looked up in space order
    /// ([`World::set_runs_looked_up`], docs/model.md §7.19): from the first re-sort, unless
    /// turned off, a grid was sparse, or a move could reach beyond the 3×3 cells around
    /// its body. The moves are the same either way; this says which way they went.
    pub fn moves_read_looked_up_runs(&self) -> bool {
        self.looked_up_runs().is_some()
    }

    /// Every slot's runs looked up for this step's moves, if they were.
    #[inline]
    fn looked_up_runs(&self) -> Option<&[MoveRuns]> {
        self.order.as_ref().filter(|o| o.runs_valid).map(|o| &o.runs[..])
    }

    /// From now on, adds up the wall time each part of a step takes ([`PhaseTimes`]): a
    /// clock read or two per part and step, and no value changes.
    pub fn count_phase_times(&mut self) {
        self.phase_times.get_or_insert_with(PhaseTimes::default);
    }

    /// The time each part of the steps has taken since [`World::count_phase_times`], if
    /// called.
    pub fn phase_times(&self) -> Option<PhaseTimes> {
        self.phase_times
    }

    /// Adds the time since `since` (if counting) to the part `part` picks, and returns now.
    fn lap(&mut self, since: Option<Instant>, part: fn(&mut PhaseTimes) -> &mut f64) -> Option<Instant> {
        let (Some(t0), Some(times)) = (since, self.phase_times.as_mut()) else { return None };
        let now = Instant::now();
        *part(times) += now.duration_since(t0).as_secs_f64();
        Some(now)
    }

    /// A clock reading to count from, if counting.
    fn clock(&self) -> Option<Instant> {
        self.phase_times.is_some().then(Instant::now)
    }

    /// Where robot `i`'s body is stored.
    #[inline]
    fn slot(&self, i: usize) -> usize {
        match &self.order {
            Some(o) => o.slot_of[i] as usize,
            None => i,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &WorldParams {
        &self.p
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time, in seconds.
    pub fn time_s(&self) -> f64 {
        preyswarm_robot::seconds(self.steps)
    }

    /// Number of robots.
    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    /// How crowded the colony is now: the mean number of other robots within the front
    /// sensor's reach (its range plus a body's radius) of a robot's centre. A step's
    /// sensing and contacts meet about this many neighbours per robot, so it is the part of
    /// a step's cost that grows with the robots' density.
    pub fn crowding(&self) -> f64 {
        if self.pos.is_empty() {
            return 0.0;
        }
        let reach = self.p.front_sensor.range + self.p.body.radius;
        let reach2 = reach * reach;
        let mut near = 0u64;
        for (i, &p) in self.pos.iter().enumerate() {
            self.robot_grid.for_each_within(p, reach, |j, o| near += u64::from(j != i && (o - p).norm2() <= reach2));
        }
        near as f64 / self.pos.len() as f64
    }

    /// The observable state of robot `i`.
    pub fn robot(&self, i: usize) -> RobotView {
        let i = self.slot(i);
        let b = &self.robots[i];
        RobotView {
            pos: self.pos[i],
            heading: b.heading,
            holding: b.held().is_some(),
            gripper: b.gripper,
            front_bumper: b.front_bumper,
            back_bumper: b.back_bumper,
            distance: b.distance,
        }
    }

    /// The traits of robot `i`.
    pub fn traits(&self, i: usize) -> &Traits {
        &self.robots[self.slot(i)].traits
    }

    /// Every prey in the arena.
    pub fn prey(&self) -> impl Iterator<Item = PreyView> + '_ {
        self.prey.iter().filter(|q| q.alive).map(|q| PreyView { pos: q.pos, holders: q.n_holders })
    }

    /// Prey in the arena now.
    pub fn prey_in_arena(&self) -> usize {
        self.prey.iter().filter(|q| q.alive).count()
    }

    /// The prey schedule this world follows.
    pub fn schedule(&self) -> &PreySchedule {
        &self.schedule
    }

    /// Prey put down so far.
    pub fn prey_appeared(&self) -> u32 {
        self.appeared
    }

    /// Prey released inside the nest so far.
    pub fn prey_retrieved(&self) -> u32 {
        self.retrieved
    }

    /// Prey that vanished so far, left lying free past their lifetime (`prey.lifetime`).
    pub fn prey_vanished(&self) -> u32 {
        self.vanished
    }

    /// Prey whose time has come but whose spot is still occupied.
    pub fn prey_pending(&self) -> usize {
        self.pending.len()
    }

    /// When a gripper first closed on a prey, in seconds.
    pub fn first_grasp_s(&self) -> Option<f64> {
        self.first_grasp_s
    }

    /// Advances the world by one step under the given motor commands, one per robot.
    pub fn step(&mut self, commands: &[Command]) {
        self.advance(commands);
        let clock = self.clock();
        self.update_contacts();
        self.lap(clock, |t| &mut t.sensing_s);
    }

    /// [`World::step`] then [`World::sense`], with the same results, in one pass over the
    /// bodies after the moves: each robot's bumpers are found and its sensors read while its
    /// body and neighbourhood are in the cache, in one query of its neighbours for both
    /// (docs/model.md §7.19).
    pub fn step_and_sense(&mut self, commands: &[Command], out: &mut [Readings]) {
        self.advance(commands);
        self.sense_with(out, true);
    }

    /// The step's prey arrivals, grid rebuild and moves: all of it but the new contacts.
    fn advance(&mut self, commands: &[Command]) {
        debug_assert_eq!(commands.len(), self.robots.len());
        let clock = self.clock();
        self.steps += 1;
        // Prey arrive on whole seconds.
        let per_s = preyswarm_robot::CYCLES_PER_S as u64;
        if self.steps.is_multiple_of(per_s) {
            let second = (self.steps / per_s) as u32;
            self.arrive(second);
            if self.p.prey.lifetime > 0.0 {
                self.expire(second as f64);
            }
        }
        if !self.pending.is_empty() {
            self.place_pending();
        }
        self.rebuild_grids();
        if self.resort_every > 0 && (self.steps - 1).is_multiple_of(self.resort_every) {
            self.resort();
        }
        let clock = self.lap(clock, |t| &mut t.grids_s);
        self.look_up_runs();
        // A robot told to stop (tracks and gripper off) does nothing in the step (its bumpers
        // are found after the moves), so its body is not read at all.
        let idle = |c: &Command| *c == Command::STOP;
        // How many moves ahead a body, and then its grid items, are asked for: far enough
        // for memory to answer, near enough that the requests in flight do not wait on one
        // another (6 and 3 measured a little faster than 8 and 4, and 16 slower).
        const BODY_AHEAD: usize = 6;
        const ITEMS_AHEAD: usize = 3;
        for (id, c) in commands.iter().enumerate() {
            // The robots move in index order; once re-sorted, their bodies lie scattered in
            // memory: ask for the bodies a few moves ahead while this one moves.
            if let Some(o) = &self.order
                && let Some(ahead) = commands.get(id + BODY_AHEAD)
                && !idle(ahead)
            {
                self.prefetch(o.slot_of[id + BODY_AHEAD] as usize);
            }
            // And, nearer, the grid items its runs (asked for then) will read.
            if let Some(o) = &self.order
                && let Some(ahead) = commands.get(id + ITEMS_AHEAD)
                && !idle(ahead)
                && let Some(runs) = self.looked_up_runs()
            {
                let [robots, prey] = &runs[o.slot_of[id + ITEMS_AHEAD] as usize].grids;
                self.robot_grid.prefetch_runs(robots);
                self.prey_grid.prefetch_runs(prey);
            }
            if idle(c) {
                continue;
            }
            let i = self.slot(id);
            self.actuate_gripper(i, c.gripper);
            self.move_robot(i, *c);
        }
        self.remove_retrieved();
        self.lap(clock, |t| &mut t.moves_s);
    }

    /// The readings every robot's sensors give now, one per robot.
    pub fn sense(&mut self, out: &mut [Readings]) {
        self.sense_with(out, false);
    }

    /// The readings, each robot's contacts found first if `contacts`.
    fn sense_with(&mut self, out: &mut [Readings], contacts: bool) {
        debug_assert_eq!(out.len(), self.robots.len());
        let clock = self.clock();
        let mut order = self.order.take();
        {
            let (env, robots, threads) = self.split();
            // A robot's bumpers and readings read no other robot's bumpers: each robot's
            // can be found in turn.
            let one = |i: usize, b: &mut Body| if contacts { env.touch_and_sense(i, b) } else { env.sense_one(i, b) };
            match &mut order {
                None => threads.for_each2(robots, out, |i, b, out| *out = one(i, b)),
                Some(o) => {
                    threads.for_each2(robots, &mut o.sensed, |i, b, out| *out = one(i, b));
                    let (sensed, slot_of) = (&o.sensed, &o.slot_of);
                    threads.for_each(out, |id, out| *out = sensed[slot_of[id] as usize]);
                }
            }
        }
        self.order = order;
        self.lap(clock, |t| &mut t.sensing_s);
    }

    /// Asks the processor to fetch the body, position and heading in `slot` into its cache
    /// (a hint only: it changes no value).
    #[inline]
    fn prefetch(&self, slot: usize) {
        crate::threads::prefetch(&self.robots[slot]);
        crate::threads::prefetch(&self.pos[slot]);
        crate::threads::prefetch(&self.dir[slot]);
        match self.looked_up_runs() {
            // The slot's place in the robot grid is with its runs.
            Some(runs) => crate::threads::prefetch(&runs[slot]),
            None => self.robot_grid.prefetch_place(slot),
        }
    }

    /// Looks up, slot after slot, the runs of the two grids that each robot's move will
    /// sweep its body through (docs/model.md §7.19), once the bodies are stored in space
    /// order: in that order the grids' bounds are read a row after the last, where the
    /// moves, in index order, would read each robot's rows scattered over the grids. The
    /// runs are those of the 3×3 cells around the robot, which hold everything the longest
    /// move a body can make can meet: a move's sweep reads the items its own query would
    /// and some more, out of its reach, which stop nothing.
    fn look_up_runs(&mut self) {
        let Some(o) = self.order.as_mut() else { return };
        let (r, pr) = (self.p.body.radius, self.p.prey.radius);
        let longest = self.speed_caps.0 * DT * (1.0 + 1e-9) + 1e-9;
        let (robot_grid, prey_grid, pos) = (&self.robot_grid, &self.prey_grid, &self.pos);
        let prey_due = std::mem::take(&mut o.prey_runs_due);
        if !std::mem::take(&mut o.runs_due) {
            // The robot grid is the one the runs were looked up in, and each robot has moved
            // fewer steps since than the grid's period; the prey's runs are looked up again
            // where the prey's grid was rebuilt.
            if prey_due && o.runs_valid {
                o.runs_valid = prey_grid.is_dense();
            }
            if prey_due && o.runs_valid {
                self.threads.for_each(&mut o.runs, |slot, MoveRuns { grids: [_, prey], .. }| {
                    prey_grid.dense_runs_near_into(pos[slot], prey);
                });
            }
            return;
        }
        // The 3×3 cells around a robot hold what its longest move can meet, with the grids'
        // cells as large as the front sensor's reach, for as many steps as the robot grid's
        // period from where the runs were looked up; were a move to reach farther (bodies
        // many times as fast as the robots), it queries the grids itself.
        let moves = self.grid_every as f64 * longest;
        let near = r + r + moves <= robot_grid.near_reach() && pr + r + moves <= prey_grid.near_reach();
        // Runs are looked up in dense grids only (a sparse grid's query reads each cell's
        // bounds, not each row's).
        o.runs_valid = self.runs && near && robot_grid.is_dense() && prey_grid.is_dense();
        if !o.runs_valid {
            return;
        }
        // Every slot's, a robot told to stop included: skipping those reads the commands
        // scattered over memory, which measured slower than looking their runs up. Each is
        // written where it is kept (a copy of them in between cost more than the look-up).
        self.threads.for_each(&mut o.runs, |slot, MoveRuns { grids: [robots, prey], place }| {
            let p = pos[slot];
            robot_grid.dense_runs_near_into(p, robots);
            prey_grid.dense_runs_near_into(p, prey);
            *place = robot_grid.place_of(slot);
        });
    }

    /// Stores the bodies in the robot grid's order, cell after cell and by index within a
    /// cell, just after the grid is rebuilt: a robot's slot becomes its place in the grid.
    fn resort(&mut self) {
        let n = self.robots.len();
        let grid = &self.robot_grid;
        for q in self.prey.iter_mut() {
            for h in &mut q.holders[..q.n_holders as usize] {
                *h = grid.place(*h).expect("every robot is in the grid");
            }
        }
        let order = self.order.get_or_insert_with(|| Order {
            index_of: (0..n as u32).collect(),
            slot_of: vec![0; n],
            sensed: vec![Readings::default(); n],
            runs: vec![Default::default(); n],
            runs_valid: false,
            runs_due: true,
            prey_runs_due: true,
        });
        let (robots, pos, dir, index_of) = (&mut self.robots, &mut self.pos, &mut self.dir, &mut order.index_of);
        self.robot_grid.renumber_in_order(|a, b| {
            robots.swap(a, b);
            pos.swap(a, b);
            dir.swap(a, b);
            index_of.swap(a, b);
        });
        for (slot, &id) in order.index_of.iter().enumerate() {
            order.slot_of[id as usize] = slot as u32;
        }
        // Each slot holds another robot now.
        order.runs_due = true;
    }

    /// The world apart from its bodies, the bodies, and the threads to step them on.
    fn split(&mut self) -> (Env<'_>, &mut [Body], &Threads) {
        let env = Env {
            p: &self.p,
            pos: &self.pos,
            dir: &self.dir,
            prey: &self.prey,
            robot_grid: &self.robot_grid,
            prey_grid: &self.prey_grid,
            front_model: self.front_model,
        };
        (env, &mut self.robots, &self.threads)
    }

    fn arrive(&mut self, second: u32) {
        while let Some(a) = self.schedule.arrivals.get(self.next_arrival) {
            if a.second > second {
                break;
            }
            self.pending.push((a.pos, self.next_arrival));
            self.next_arrival += 1;
        }
    }

    /// Prey `k` of the schedule's lifetime, in seconds: exponential with mean
    /// `prey.lifetime`, drawn from its own stream, so that a paired run's prey k lives as
    /// long wherever and whenever it is put down; infinite without a lifetime.
    fn lifetime(&self, k: usize) -> f64 {
        let mean = self.p.prey.lifetime;
        if mean <= 0.0 {
            return f64::INFINITY;
        }
        let u: f64 = rand::RngExt::random(&mut stream(self.seed, Stream::Prey, 1 + k as u64));
        -mean * libm::log(1.0 - u)
    }

    /// Takes away every prey lying free past its lifetime at second `now`.
    fn expire(&mut self, now: f64) {
        for q in self.prey.iter_mut() {
            if q.alive && q.n_holders == 0 && q.expires_s <= now {
                q.alive = false;
                self.vanished += 1;
                self.prey_died = true;
            }
        }
    }

    /// Puts down every pending prey whose spot is free, in schedule order.
    fn place_pending(&mut self) {
        let r = self.p.body.radius;
        let pr = self.p.prey.radius;
        let placed_from = self.prey.len();
        let mut k = 0;
        while k < self.pending.len() {
            let (pos, index) = self.pending[k];
            let mut blocked = false;
            let (robot_gap, prey_gap) = (r + pr + CONTACT, 2.0 * pr + CONTACT);
            self.robot_grid.for_each_within(pos, robot_gap, |_, o| blocked |= (o - pos).norm2() < robot_gap.powi(2));
            self.prey_grid.for_each_within(pos, prey_gap, |k, o| {
                blocked |= self.prey[k].alive && (o - pos).norm2() < prey_gap.powi(2)
            });
            // Prey put down in this same call are not in the grid yet.
            let fresh = &self.prey[placed_from..];
            blocked |= fresh.iter().any(|q| (q.pos - pos).norm2() < prey_gap.powi(2));
            if blocked {
                k += 1;
            } else {
                self.pending.remove(k);
                let expires_s = self.steps as f64 * DT + self.lifetime(index);
                self.prey.push(Prey {
                    pos,
                    expires_s,
                    holders: [0; 2],
                    offsets: [Vec2::default(); 2],
                    n_holders: 0,
                    alive: true,
                });
                self.appeared += 1;
                self.prey_arrived = true;
            }
        }
    }

    fn rebuild_grids(&mut self) {
        // The robot grid's cells allow for `grid_every` steps' moves (docs/model.md §7.19).
        if self.steps.saturating_sub(1).is_multiple_of(self.grid_every) {
            self.rebuild_robot_grid();
        }
        // Prey seldom move: their grid is rebuilt only when one came, went (vanished, not yet
        // removed) or left its cell.
        if self.prey_arrived || self.prey_died || self.prey_grid.moved_out() {
            self.rebuild_prey_grid();
        } else {
            #[cfg(test)]
            tests::kept_grid_is_rebuilt_grid(&self.prey_grid, &self.prey);
        }
    }

    fn rebuild_robot_grid(&mut self) {
        let pos = &self.pos;
        match &mut self.order {
            None => self.robot_grid.rebuild(pos.len(), |i| pos[i], |_| true),
            // A cell's robots in index order, as queries would meet them unsorted.
            Some(o) => {
                self.robot_grid.rebuild_keyed(pos.len(), |i| pos[i], |_| true, |i| o.index_of[i]);
                // The robots' places in the grid have changed, and where their runs start.
                o.runs_due = true;
            }
        }
    }

    fn rebuild_prey_grid(&mut self) {
        let prey = &self.prey;
        self.prey_grid.rebuild(prey.len(), |i| prey[i].pos, |i| prey[i].alive);
        self.prey_arrived = false;
        if let Some(o) = &mut self.order {
            o.prey_runs_due = true;
        }
    }

    fn actuate_gripper(&mut self, i: usize, motor: GripperMotor) {
        let rate = DT / self.p.body.gripper_time;
        let before = self.robots[i].gripper;
        match motor {
            GripperMotor::Off => {}
            GripperMotor::Close => {
                let g = (before + rate).min(1.0);
                self.robots[i].gripper = g;
                if g >= 1.0 - 1e-9 && before < 1.0 - 1e-9 {
                    self.try_grasp(i);
                }
            }
            GripperMotor::Open => {
                let g = (before - rate).max(0.0);
                self.robots[i].gripper = g;
                if g < RELEASE_AT && self.robots[i].held().is_some() {
                    self.release(i);
                }
            }
        }
    }

    /// The gripper has just closed: it takes the nearest prey inside its jaws, if any
    /// (a prey can be held by two grippers at once, which is a contest).
    fn try_grasp(&mut self, i: usize) {
        if self.robots[i].held().is_some() {
            return;
        }
        let (p, u) = (self.pos[i], self.dir[i]);
        let mut best: Option<(usize, f64, Vec2)> = None;
        let reach = self.p.prey.grip_radius;
        self.prey_grid.for_each_near(p, |k, _| {
            let q = &self.prey[k];
            // Against the wall the jaws meet the wall first (§7.5).
            if !q.alive || q.n_holders >= 2 || q.pos.norm2() > reach * reach {
                return;
            }
            let rel = (q.pos - p).unrotate_by(u);
            if self.in_jaws(rel) {
                let d = rel.norm();
                if best.is_none_or(|(_, bd, _)| d < bd) {
                    best = Some((k, d, rel));
                }
            }
        });
        if let Some((k, _, rel)) = best {
            let q = &mut self.prey[k];
            let slot = q.n_holders as usize;
            q.holders[slot] = i;
            q.offsets[slot] = rel;
            q.n_holders += 1;
            self.robots[i].set_held(Some(k));
            if self.first_grasp_s.is_none() {
                self.first_grasp_s = Some(self.time_s());
            }
        }
    }

    fn in_jaws(&self, rel: Vec2) -> bool {
        in_jaws(&self.p, rel)
    }

    /// Robot `i` lets go of its prey where it is; a prey left inside the nest is retrieved.
    fn release(&mut self, i: usize) {
        let Some(k) = self.robots[i].held() else { return };
        self.robots[i].set_held(None);
        let q = &mut self.prey[k];
        let n = q.n_holders as usize;
        if let Some(slot) = q.holders[..n].iter().position(|&h| h == i) {
            q.holders[slot] = q.holders[n - 1];
            q.offsets[slot] = q.offsets[n - 1];
            q.n_holders -= 1;
        }
        if q.n_holders == 0 && q.pos.norm() <= self.p.arena.nest_radius {
            q.alive = false;
            self.retrieved += 1;
            self.prey_died = true;
        }
    }

    fn remove_retrieved(&mut self) {
        if !self.prey_died {
            return;
        }
        self.prey_died = false;
        let mut k = 0;
        while k < self.prey.len() {
            if self.prey[k].alive {
                k += 1;
                continue;
            }
            self.prey.swap_remove(k);
            if k < self.prey.len() {
                let q = self.prey[k];
                for &h in &q.holders[..q.n_holders as usize] {
                    self.robots[h].set_held(Some(k));
                }
            }
        }
        self.rebuild_prey_grid();
    }

    /// Whether a circle of radius `rad` at `c` would overlap the wall, a robot other than
    /// `me`, or a prey other than `own`.
    fn circle_blocked(&self, c: Vec2, rad: f64, me: usize, own: usize) -> bool {
        let lim = self.p.arena.radius - rad;
        if c.norm2() > lim * lim {
            return true;
        }
        let mut hit = false;
        let r = self.p.body.radius;
        self.robot_grid.for_each_within(c, r + rad, |j, o| hit |= j != me && (o - c).norm2() < (r + rad) * (r + rad));
        if hit {
            return true;
        }
        let pr = self.p.prey.radius;
        self.prey_grid.for_each_within(c, pr + rad, |k, o| {
            hit |= k != own && (o - c).norm2() < (pr + rad) * (pr + rad) && self.prey[k].alive
        });
        hit
    }

    /// The largest fraction of `d` a circle of radius `rad` at `c` can travel.
    fn sweep(&self, c: Vec2, d: Vec2, rad: f64, me: usize, own: usize) -> f64 {
        self.sweep_through(c, d, rad, me, own, None)
    }

    /// [`World::sweep`], reading the grids' `runs` if given (looked up for a body at `c`,
    /// by [`World::look_up_runs`]): the same fraction, as the runs hold every item the
    /// grids' queries would meet, and others too far to stop the move, and the fraction
    /// is the least over the items that can, in any order.
    fn sweep_through(&self, c: Vec2, d: Vec2, rad: f64, me: usize, own: usize, runs: Option<&[Runs; 2]>) -> f64 {
        let mut t = sweep_inside(c, d, self.p.arena.radius - rad);
        let r = self.p.body.radius;
        let len = d.norm();
        // Only bodies within reach of the whole move can stop it.
        let near = |o: Vec2, reach: f64| (o - c).norm2() <= (reach + len) * (reach + len);
        let robot = |j, o| {
            if j != me && t > 0.0 && near(o, r + rad) {
                t = t.min(sweep_circle(c, d, o, r + rad));
            }
        };
        match runs {
            Some([robots, _]) => self.robot_grid.visit_runs(robots, robot),
            None => self.robot_grid.for_each_within(c, r + rad + len, robot),
        }
        let pr = self.p.prey.radius;
        let prey = |k: usize, o| {
            if k != own && t > 0.0 && near(o, pr + rad) && self.prey[k].alive && !self.prey[k].held_by(me) {
                t = t.min(sweep_circle(c, d, o, pr + rad));
            }
        };
        match runs {
            Some([_, prey_runs]) => self.prey_grid.visit_runs(prey_runs, prey),
            None => self.prey_grid.for_each_within(c, pr + rad + len, prey),
        }
        t
    }

    fn move_robot(&mut self, i: usize, cmd: Command) {
        let bp = self.p.body;
        let held = self.robots[i].held();
        let moving = cmd.left != 0.0 || cmd.right != 0.0;
        if !moving {
            return;
        }
        if let Some(k) = held
            && self.prey[k].n_holders >= 2
        {
            // Two grippers on one prey: neither robot can move it; a grip may slip.
            let hazard = 1.0 - libm::exp(-self.p.prey.contest_slip_rate * DT);
            if self.rng.random::<f64>() < hazard {
                let q = self.prey[k];
                let (a, b) = (q.holders[0], q.holders[1]);
                let (la, lb) = (self.robots[a].traits.grip_loss + 1e-9, self.robots[b].traits.grip_loss + 1e-9);
                let loser = if self.rng.random::<f64>() * (la + lb) < la { a } else { b };
                self.release(loser);
            }
            return;
        }
        let (z1, z2): (f64, f64) = {
            let n = &mut self.robots[i].noise;
            (StandardNormal.sample(n), StandardNormal.sample(n))
        };
        let b = &self.robots[i];
        let speed = b.traits.speed;
        let v = 0.5 * (cmd.left + cmd.right) as f64 * bp.top_speed * speed * (1.0 + bp.motion_noise * z1);
        let mut w =
            0.5 * (cmd.right - cmd.left) as f64 * bp.turn_rate.to_radians() * speed * (1.0 + bp.motion_noise * z2);
        // Bounded so that no body outruns the grids' drift (see `step_bounds`).
        let (v_cap, w_cap) = self.speed_caps;
        let v = v.clamp(-v_cap, v_cap);
        w = w.clamp(-w_cap, w_cap);
        if held.is_some() {
            w *= bp.drag_turn_factor;
        }
        let (r, pr) = (bp.radius, self.p.prey.radius);
        let own = held.unwrap_or(usize::MAX);
        let p = self.pos[i];
        // Turn on the spot; a held prey swinging into something blocks the turn.
        if w != 0.0 {
            let heading = b.heading + w * DT;
            let dir = Vec2::from_angle(heading);
            let blocked = match held {
                Some(k) => self.circle_blocked(p + self.prey[k].offsets[0].rotate_by(dir), pr, i, k),
                None => false,
            };
            if !blocked {
                self.robots[i].heading = heading;
                self.dir[i] = dir;
            }
        }
        // Then drive, stopping at the first contact of the body or of the held prey.
        let d = self.dir[i] * (v * DT);
        let len = d.norm();
        if len > 0.0 {
            let runs = self.looked_up_runs().map(|runs| &runs[i].grids);
            let mut t = self.sweep_through(p, d, r, i, own, runs);
            if let Some(k) = held {
                t = t.min(self.sweep(self.prey[k].pos, d, pr, i, k));
            }
            // Only a prey the body reaches before anything else stops the move is shoved.
            if t < 1.0 && self.p.prey.shove > 0.0 {
                self.shove(i, p, d, t);
            }
            let s = (t * len - SKIN).max(0.0);
            let mut end = p + d * (s / len);
            let mut travelled = s;
            // Stopped by the wall at a glancing angle, a track-driven body skids along it
            // rather than jamming: what is left of the move, less its part into the wall.
            // The slide follows the wall's curve (its tangent would leave the arena at once),
            // and other bodies still stop it.
            let limit = self.p.arena.radius - r;
            if t < 1.0 && held.is_none() && sweep_inside(p, d, limit) <= t + 1e-12 {
                let n = end * (1.0 / end.norm().max(1e-12));
                let rest = d * (1.0 - t);
                let mut target = end + (rest - n * rest.dot(n).max(0.0));
                let tn = target.norm();
                if tn > limit - SKIN {
                    target = target * ((limit - SKIN) / tn);
                }
                let slide = target - end;
                let sl = slide.norm();
                if sl > 1e-9 {
                    let t2 = self.sweep(end, slide, r, i, own);
                    let s2 = (t2 * sl - SKIN).max(0.0);
                    end = end + slide * (s2 / sl);
                    travelled += s2;
                }
            }
            self.pos[i] = end;
            // Its place in the robot grid, looked up with its runs where they were.
            let place = self.looked_up_runs().map_or_else(|| self.robot_grid.place_of(i), |runs| runs[i].place);
            self.robot_grid.set_pos_at(place, end);
            let b = &mut self.robots[i];
            b.distance += travelled;
            if let Some(k) = held {
                let lambda = b.traits.grip_loss;
                if lambda > 0.0 && s > 0.0 && b.noise.random::<f64>() < 1.0 - libm::exp(-lambda * s) {
                    self.update_held(i, k);
                    self.release(i);
                    return;
                }
            }
        }
        if let Some(k) = held {
            self.update_held(i, k);
        }
    }

    /// Shoved prey (§7.5): the body of robot `i`, moving by `d` from `p`, was stopped after
    /// the fraction `t` of it; if a free prey stopped it, that prey slides along the line of
    /// contact by `shove` times the rest of the move, itself stopped by the wall and by any
    /// other body. The robot stays at the contact for this step, its bumper pressed.
    fn shove(&mut self, i: usize, p: Vec2, d: Vec2, t: f64) {
        let (r, pr) = (self.p.body.radius, self.p.prey.radius);
        let mut hit = None;
        self.prey_grid.for_each_near(p, |k, o| {
            let q = &self.prey[k];
            if hit.is_none() && q.alive && q.n_holders == 0 && sweep_circle(p, d, o, r + pr) <= t + 1e-12 {
                hit = Some(k);
            }
        });
        let Some(k) = hit else { return };
        let q = self.prey[k].pos;
        let touch = p + d * t;
        let n = (q - touch) * (1.0 / (q - touch).norm().max(1e-12));
        let along = d.dot(n) * (1.0 - t) * self.p.prey.shove;
        if along <= 0.0 {
            return;
        }
        let push = n * along;
        let f = self.sweep(q, push, pr, i, k);
        let moved = (f * along - SKIN).max(0.0);
        if moved > 0.0 {
            let q = q + n * moved;
            self.prey[k].pos = q;
            self.prey_grid.set_pos(k, q);
        }
        self.robots[i].shoved = Some(presses_front(self.dir[i], n));
    }

    fn update_held(&mut self, i: usize, k: usize) {
        let q = &mut self.prey[k];
        if q.n_holders == 1 {
            q.pos = self.pos[i] + q.offsets[0].rotate_by(self.dir[i]);
            self.prey_grid.set_pos(k, q.pos);
        }
    }

    fn update_contacts(&mut self) {
        let (env, robots, threads) = self.split();
        threads.for_each(robots, |i, b| (b.front_bumper, b.back_bumper) = env.bumpers(i, b.shoved.take()));
    }
}

impl Env<'_> {
    /// Robot `i`'s front and back bumpers: pressed by the wall, a nest-mate or a prey it
    /// does not hold within touching distance, or by the prey it `shoved` in the step.
    fn bumpers(&self, i: usize, shoved: Option<bool>) -> (bool, bool) {
        let mut touch = self.touch(i, shoved);
        let p = self.pos[i];
        let (robot_reach, prey_reach) = self.touching_reach();
        self.robot_grid.for_each_within(p, robot_reach, |j, o| touch.robot(j, o));
        self.prey_grid.for_each_within(p, prey_reach, |k, o| touch.prey(k, o));
        (touch.front, touch.back)
    }

    /// How far from a body's centre the centre of a robot, and of a prey, touches it.
    #[inline]
    fn touching_reach(&self) -> (f64, f64) {
        let (r, pr) = (self.p.body.radius, self.p.prey.radius);
        (2.0 * r + CONTACT, r + pr + CONTACT)
    }

    /// Robot `i`'s contacts so far: those of the prey it `shoved` in the step and of the
    /// wall, to which each nearby body's is added ([`Touch::robot`], [`Touch::prey`]).
    fn touch(&self, i: usize, shoved: Option<bool>) -> Touch<'_> {
        let (r, big) = (self.p.body.radius, self.p.arena.radius);
        let (robot_reach, prey_reach) = self.touching_reach();
        let mut touch = Touch {
            i,
            p: self.pos[i],
            h: self.dir[i],
            robot_touch: robot_reach * robot_reach,
            prey_touch: prey_reach * prey_reach,
            prey: self.prey,
            // A prey shoved in the step presses the bumper on its side.
            front: shoved == Some(true),
            back: shoved == Some(false),
        };
        let wall = (big - r - CONTACT).max(0.0);
        if touch.p.norm2() >= wall * wall {
            touch.press(touch.p);
        }
        touch
    }

    /// What robot `i`'s sensors read now; draws the sensor noise from its body's stream.
    fn sense_one(&self, i: usize, b: &mut Body) -> Readings {
        let covered = self.covered(i, None);
        self.read(i, b, covered)
    }

    /// Robot `i`'s bumpers (pressed as [`Env::bumpers`] finds them, by the prey it shoved in
    /// the step or what it touches now), then what its sensors read ([`Env::sense_one`]), in
    /// one look around it: the same bumpers and readings, with each nearby body read once.
    fn touch_and_sense(&self, i: usize, b: &mut Body) -> Readings {
        let mut touch = self.touch(i, b.shoved.take());
        let covered = self.covered(i, Some(&mut touch));
        (b.front_bumper, b.back_bumper) = (touch.front, touch.back);
        self.read(i, b, covered)
    }

    /// How much of robot `i`'s front sensor's view the bodies ahead of it cover; given a
    /// `touch`, each body met also goes to it: the robots within touching distance are looked
    /// for in the same cells as those the sensor sees.
    #[inline]
    fn covered(&self, i: usize, mut touch: Option<&mut Touch<'_>>) -> f64 {
        let fs = self.p.front_sensor;
        let (r, pr) = (self.p.body.radius, self.p.prey.radius);
        let (p, h) = (self.pos[i], self.dir[i]);
        let s = p + h * r;
        let reach = fs.range + r.max(pr);
        let mut view = View::new(self.front_model, s, h, reach);
        // The sensor sees robots only ahead of it, in the half disc of radius `reach`. A
        // query of a larger box meets the robots in that half disc in the same order.
        let (mut lo, mut hi) = half_disc_box(s, h, reach);
        if touch.is_some() {
            let touching = self.touching_reach().0;
            let near = Vec2::new(touching, touching);
            let (a, b) = (p - near, p + near);
            (lo, hi) = (Vec2::new(lo.x.min(a.x), lo.y.min(a.y)), Vec2::new(hi.x.max(b.x), hi.y.max(b.y)));
        }
        let robot_body = (r, fs.robot_darkness);
        self.robot_grid.for_each_in(lo, hi, |j, o| {
            if let Some(t) = touch.as_deref_mut() {
                t.robot(j, o);
            }
            view.offer(o, j != i, robot_body);
        });
        view.flush(robot_body);
        // After a step's removals every prey in the grid is alive. The 3×3 cells around the
        // sensor hold every prey the body touches.
        let mut in_jaws_now = false;
        let prey_body = (pr, 1.0);
        self.prey_grid.for_each_near(s, |k, o| {
            if let Some(t) = touch.as_deref_mut() {
                t.prey(k, o);
            }
            // Between the jaws a prey fills the sensor's whole view.
            let jaws = in_jaws(self.p, (o - p).unrotate_by(h));
            in_jaws_now |= jaws;
            view.offer(o, !jaws, prey_body);
        });
        if in_jaws_now { 1.0 } else { 1.0 - view.flush(prey_body) }
    }

    /// Robot `i`'s readings, its front sensor's view `covered` as [`Env::covered`] found;
    /// draws the sensor noise from its body's stream.
    #[inline]
    fn read(&self, i: usize, b: &mut Body, covered: f64) -> Readings {
        let fs = self.p.front_sensor;
        let r = self.p.body.radius;
        let (p, h) = (self.pos[i], self.dir[i]);
        let s = p + h * r;
        let back_pos = p - h * r;
        let d_back = back_pos.norm();
        let cos_facing = if d_back > 1e-9 { h.dot(back_pos) / d_back } else { 1.0 };
        let t = b.traits;
        let raw_front = front_raw(&fs, &self.p.light, s.norm(), covered);
        let raw_back = back_raw(&self.p.light, d_back, cos_facing);
        let zf: f64 = StandardNormal.sample(&mut b.noise);
        let zb: f64 = StandardNormal.sample(&mut b.noise);
        let front = if b.back_bumper {
            BUMPER_READING
        } else {
            to_reading(raw_front, t.front_gain, t.front_offset, t.front_noise, zf)
        };
        let back = to_reading(raw_back, t.back_gain, 0.0, t.back_noise, zb);
        Readings { front, back, front_bumper: b.front_bumper }
    }
}

/// How many bodies in view [`View`] keeps before it works out what they cover.
const VIEW_BATCH: usize = 16;
const _: () = assert!(VIEW_BATCH.is_power_of_two());

/// What a front sensor sees, body by body, in the order the grids meet them: the share of
/// its view left uncovered so far. Whether a body met is in view is not a branch but a
/// count, and the coverage of those in view is worked out a batch at a time, in the same
/// order (so the same product, to the last bit): in a crowd, half the bodies a query meets
/// lie behind the sensor and others beyond its reach, in no order a processor can foresee.
struct View {
    model: FrontModel,
    /// The sensor's position and the unit vector it looks along.
    s: Vec2,
    h: Vec2,
    reach2: f64,
    /// Each body in view not yet multiplied in: how far it lies along the sensor's axis,
    /// and its squared distance from the sensor.
    seen: [[f64; 2]; VIEW_BATCH],
    n: usize,
    uncovered: f64,
}

impl View {
    /// The view of a sensor at `s` looking along `h`, seeing as far as `reach`.
    fn new(model: FrontModel, s: Vec2, h: Vec2, reach: f64) -> View {
        View { model, s, h, reach2: reach * reach, seen: [[0.0; 2]; VIEW_BATCH], n: 0, uncovered: 1.0 }
    }

    /// A body centred at `c`, of `(radius, darkness)`, met by the sensor: counted if it is
    /// `eligible` and neither beside nor behind the sensor nor out of its reach.
    #[inline(always)]
    fn offer(&mut self, c: Vec2, eligible: bool, body: (f64, f64)) {
        let v = c - self.s;
        let (along, d2) = (self.h.dot(v), v.norm2());
        // Written as "not behind and not out of range", so that a NaN goes through as those
        // two tests would let it.
        let hidden = (along <= 0.0) | (d2 > self.reach2);
        let in_view = eligible & !hidden;
        // `n` stays below the batch (a power of two): the mask only spares a bounds check.
        self.seen[self.n & (VIEW_BATCH - 1)] = [along, d2];
        self.n += usize::from(in_view);
        if self.n == VIEW_BATCH {
            self.flush(body);
        }
    }

    /// Multiplies in the coverage of the bodies in view not yet counted, all of `(radius,
    /// darkness)`, and returns the share left uncovered.
    #[inline(always)]
    fn flush(&mut self, (rad, dark): (f64, f64)) -> f64 {
        for &[along, d2] in &self.seen[..self.n] {
            let dist = d2.sqrt();
            self.uncovered *= 1.0 - self.model.coverage((dist - rad).max(0.0), along / dist, dark);
        }
        self.n = 0;
        self.uncovered
    }
}

/// One robot's bumpers as the bodies around it press them: the front whisker and the back
/// lever between them cover the whole body.
struct Touch<'a> {
    i: usize,
    p: Vec2,
    h: Vec2,
    robot_touch: f64,
    prey_touch: f64,
    prey: &'a [Prey],
    front: bool,
    back: bool,
}

impl Touch<'_> {
    /// A contact in direction `dir` from the body's centre.
    #[inline]
    fn press(&mut self, dir: Vec2) {
        if presses_front(self.h, dir) {
            self.front = true;
        } else {
            self.back = true;
        }
    }

    /// Robot `j`, at `o`: a contact if it is another robot within touching distance.
    #[inline]
    fn robot(&mut self, j: usize, o: Vec2) {
        let o = o - self.p;
        if j != self.i && o.norm2() <= self.robot_touch {
            self.press(o);
        }
    }

    /// Prey `k`, at `o`: a contact if it is within touching distance, alive, and not held by
    /// this robot.
    #[inline]
    fn prey(&mut self, k: usize, o: Vec2) {
        let o = o - self.p;
        if o.norm2() <= self.prey_touch && self.prey[k].alive && !self.prey[k].held_by(self.i) {
            self.press(o);
        }
    }
}

/// The box (its lowest and highest corners) around the half disc of radius `reach` ahead
/// of `s` along the unit vector `h`: all a front sensor at `s` looking along `h` can see.
fn half_disc_box(s: Vec2, h: Vec2, reach: f64) -> (Vec2, Vec2) {
    // Along an axis the heading points along (h.x ≥ 0 for x), the half disc reaches `reach`
    // forward and `reach·|h.y|` back (the ends of its diameter); the other way round when
    // the heading points against the axis.
    let extent = |along: f64, across: f64| {
        let (short, long) = (reach * across.abs(), reach);
        if along >= 0.0 { (short, long) } else { (long, short) }
    };
    let ((back_x, ahead_x), (back_y, ahead_y)) = (extent(h.x, h.y), extent(h.y, h.x));
    (Vec2::new(s.x - back_x, s.y - back_y), Vec2::new(s.x + ahead_x, s.y + ahead_y))
}

/// Calibration readings of a robot with `traits`, sampled in the three poses of
/// [`crate::params::CalibrationPoses`] on an empty floor: a prey in the gripper, a prey
/// 20 cm ahead, and the robot in the nest with its back to the light.
pub fn calibration_samples(p: &WorldParams, traits: &Traits, seed: u64, index: u64) -> [Vec<u16>; 3] {
    let mut out = Default::default();
    calibration_samples_into(p, traits, seed, index, &mut out);
    out
}

/// [`calibration_samples`] written into `out`, whose vectors are emptied first: a colony's
/// set-up calibrates every robot in the same three vectors on each thread, not in three
/// new ones for each robot.
pub fn calibration_samples_into(p: &WorldParams, traits: &Traits, seed: u64, index: u64, out: &mut [Vec<u16>; 3]) {
    let mut rng = stream(seed, Stream::Calibration, index);
    let n = p.calibration.samples.max(1) as usize;
    let fs = p.front_sensor;
    let r = p.body.radius;
    // The robot stands at front_distance facing along the tangent: its sensor is at
    // (front_distance, r).
    let d_front = (p.calibration.front_distance.powi(2) + r * r).sqrt();
    let in_gripper = front_raw(&fs, &p.light, d_front, 1.0);
    let ahead = front_raw(&fs, &p.light, d_front, coverage(&fs, p.calibration.prey_ahead, 1.0, 1.0));
    let nest = back_raw(&p.light, (p.calibration.nest_distance - r).max(0.0), 1.0);
    let poses = [
        (in_gripper, traits.front_gain, traits.front_offset, traits.front_noise),
        (ahead, traits.front_gain, traits.front_offset, traits.front_noise),
        (nest, traits.back_gain, 0.0, traits.back_noise),
    ];
    for (v, (raw, gain, offset, sd)) in out.iter_mut().zip(poses) {
        v.clear();
        v.extend((0..n).map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            to_reading(raw, gain, offset, sd, z)
        }));
    }
}

/// Start poses for `n` robots, spread evenly over the annulus between `inner` and `outer`
/// around the nest centre (a Vogel spiral: equal area per robot, whatever `n`), each robot
/// facing outward with its back to the light, its heading the spiral's angle (from
/// [`START_HEADING_LIMIT`] on, that direction's angle in (−π, π]). If the robots would
/// touch, the annulus grows outward until they do not. Returns `None` if they do not fit in
/// the arena.
pub fn nest_poses(p: &WorldParams, n: usize, inner: f64, outer: f64) -> Option<Vec<(Vec2, f64)>> {
    nest_poses_on(p, n, inner, outer, &Threads::default())
}

/// The farthest from the arena's centre a robot of `body_radius` may start in an arena of
/// `arena_radius` (metres): a centimetre from the wall.
pub fn start_limit(arena_radius: f64, body_radius: f64) -> f64 {
    arena_radius - body_radius - 0.01
}

/// [`nest_poses`], computed and checked on `threads`: the same poses on any number.
pub fn nest_poses_on(p: &WorldParams, n: usize, inner: f64, outer: f64, threads: &Threads) -> Option<Vec<(Vec2, f64)>> {
    let r = p.body.radius;
    let limit = start_limit(p.arena.radius, r);
    let inner = inner.clamp(0.0, limit);
    let mut outer = outer.clamp(inner, limit);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    loop {
        let poses: Vec<(Vec2, f64)> = threads.map(n, |k| {
            let f = (k as f64 + 0.5) / n as f64;
            let rho = (inner * inner + f * (outer * outer - inner * inner)).sqrt();
            let a = golden * k as f64;
            let out = Vec2::from_angle(a);
            (out * rho, start_heading(a, out))
        });
        if spaced(&poses, 2.0 * r + 0.01, limit + r + 0.01, threads) {
            return Some(poses);
        }
        if outer >= limit {
            return None;
        }
        outer = (outer * 1.05 + 0.01).min(limit);
    }
}

/// Start headings from this many radians on are reduced to (−π, π] (docs/model.md §5): a
/// million-robot spiral's angles run to 2.4 million radians, where each turn of a step
/// would round to 5·10⁻¹⁰ rad, and past about 1.6 million every sine and cosine of a
/// heading, which each turn takes, goes the slow way.
pub const START_HEADING_LIMIT: f64 = 1_048_576.0;

/// The start heading of a robot facing `out`, the direction of the angle `a`: `a` itself
/// below [`START_HEADING_LIMIT`] (every robot of a colony of up to 436,914, the thesis's
/// included), beyond it the angle in (−π, π] of the same direction.
fn start_heading(a: f64, out: Vec2) -> f64 {
    if a.abs() < START_HEADING_LIMIT { a } else { libm::atan2(out.y, out.x) }
}

/// Whether no two poses are closer than `gap`, checked through a grid, pose after pose in
/// the grid's order: a colony's poses in index order lie all over the arena (a spiral's
/// turns), and each one's neighbours would be far in memory from the last one's.
fn spaced(poses: &[(Vec2, f64)], gap: f64, extent: f64, threads: &Threads) -> bool {
    let mut g = Grid::new(extent, gap, 1e-6);
    g.rebuild(poses.len(), |i| poses[i].0, |_| true);
    let apart = threads.map(g.len(), |s| {
        let (i, a) = g.at_place(s);
        let mut ok = true;
        g.for_each_within(a, gap, |j, b| ok &= j == i || (b - a).norm2() >= gap * gap);
        ok
    });
    apart.iter().all(|&ok| ok)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::FrontSensorParams;
    use std::cell::Cell;

    thread_local! {
        /// Steps that kept the prey grid without a rebuild, on this thread.
        static KEPT: Cell<usize> = const { Cell::new(0) };
    }

    /// Fails unless `kept` is the grid a rebuild of `prey` would make.
    pub(super) fn kept_grid_is_rebuilt_grid(kept: &Grid, prey: &[Prey]) {
        let mut rebuilt = kept.clone();
        rebuilt.rebuild(prey.len(), |i| prey[i].pos, |i| prey[i].alive);
        assert!(*kept == rebuilt, "the prey grid kept is not the one a rebuild makes");
        KEPT.set(KEPT.get() + 1);
    }

    #[test]
    fn the_prey_grid_is_kept_only_while_a_rebuild_would_make_it_again() {
        // Prey arriving, vanishing, carried off, shoved and retrieved among 30 robots.
        let mut p = WorldParams::default();
        (p.prey.lifetime, p.prey.shove, p.prey.rate, p.prey.initial) = (40.0, 0.8, 0.2, 10);
        let poses = nest_poses(&p, 30, 0.2, 0.9).expect("room");
        let bodies: Vec<_> = poses.iter().map(|&(q, h)| (Traits::NOMINAL, q, h)).collect();
        let mut w = World::new(p.clone(), &bodies, PreySchedule::generate(&p.prey, 400, 2), 2);
        let mut rng = stream(3, Stream::World, 9);
        let mut cmds = vec![Command::STOP; 30];
        for step in 0..4000 {
            if step % 11 == 0 {
                for c in &mut cmds {
                    *c = [
                        Command::FORWARD,
                        Command::TURN_LEFT,
                        Command::gripper(GripperMotor::Close),
                        Command::BACKWARD,
                    ][rng.random_range(0..4)];
                }
            }
            w.step(&cmds);
        }
        // Each step that kept the grid checked it (above); most steps kept it, and prey did
        // all a prey does.
        assert!(KEPT.get() > 2000, "{} steps kept the grid", KEPT.get());
        assert!(
            w.prey_vanished() > 5 && w.prey_appeared() > 50,
            "{} vanished of {}",
            w.prey_vanished(),
            w.prey_appeared()
        );
    }

    #[test]
    fn a_start_heading_is_the_spiral_angle_itself_below_the_limit_and_the_same_direction_within_a_turn_beyond() {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        // The spiral's angle of the k-th robot, as the poses make it.
        let heading = |k: u64| start_heading(golden * k as f64, Vec2::from_angle(golden * k as f64));
        let last_kept = (START_HEADING_LIMIT / golden) as u64;
        for k in [0, 1, 3, 11, 1000, 436_000, last_kept] {
            let a = golden * k as f64;
            assert!(a < START_HEADING_LIMIT, "{k}");
            assert_eq!(heading(k).to_bits(), a.to_bits(), "robot {k}: its heading is the spiral's angle");
        }
        for k in [last_kept + 1, 700_000, 999_999, 5_000_000] {
            let (a, h) = (golden * k as f64, heading(k));
            assert!(a >= START_HEADING_LIMIT && h.abs() <= std::f64::consts::PI, "robot {k}: {h}");
            let (out, now) = (Vec2::from_angle(a), Vec2::from_angle(h));
            assert!((out - now).norm() < 4e-16, "robot {k}: {out:?} against {now:?}");
        }
        // The poses carry those headings: a small colony's are its spiral's angles.
        let poses = nest_poses(&WorldParams::default(), 4, 0.0, 0.3).expect("room");
        for (k, &(_, h)) in poses.iter().enumerate() {
            assert_eq!(h.to_bits(), (golden * k as f64).to_bits());
        }
    }

    #[test]
    fn poses_are_spaced_exactly_when_no_pair_of_them_is_closer_than_the_gap() {
        // Clusters of poses at spacings around the gap, so that the closest pair is now just
        // under it and now just over, in one cell or across cells; checked against every pair.
        let threads = [Threads::default(), Threads::new(2).unwrap()];
        let mut rng = stream(4, Stream::World, 1);
        let (gap, extent) = (0.07, 3.0);
        let (mut apart, mut close) = (0, 0);
        for trial in 0..200 {
            let n = 2 + trial % 40;
            let spacing = gap * (0.9 + 0.2 * rng.random::<f64>());
            let origin = Vec2::new(rng.random::<f64>() * 4.0 - 2.0, rng.random::<f64>() * 4.0 - 2.0);
            let poses: Vec<(Vec2, f64)> = (0..n)
                .map(|k| {
                    let jitter = Vec2::new(rng.random::<f64>(), rng.random::<f64>()) * (0.05 * gap);
                    (origin + Vec2::new((k % 7) as f64, (k / 7) as f64) * spacing + jitter, 0.0)
                })
                .collect();
            let brute = (0..n).all(|i| (0..i).all(|j| (poses[i].0 - poses[j].0).norm2() >= gap * gap));
            for t in &threads {
                assert_eq!(spaced(&poses, gap, extent, t), brute, "trial {trial}");
            }
            if brute { apart += 1 } else { close += 1 }
        }
        assert!(apart > 30 && close > 30, "{apart} spaced and {close} not");
    }

    #[test]
    fn a_view_multiplies_up_the_coverage_of_the_bodies_in_view_in_the_order_met_to_the_last_bit() {
        // The product as a branch on each body met forms it, body after body.
        let fs = FrontSensorParams::default();
        let model = FrontModel::new(&fs);
        let reach = fs.range + 0.09;
        let reference = |s: Vec2, h: Vec2, bodies: &[(Vec2, bool, (f64, f64))]| {
            let mut uncovered = 1.0;
            for &(c, eligible, (rad, dark)) in bodies {
                let v = c - s;
                let (along, d2) = (h.dot(v), v.norm2());
                if !eligible || along <= 0.0 || d2 > reach * reach {
                    continue;
                }
                let dist = d2.sqrt();
                uncovered *= 1.0 - model.coverage((dist - rad).max(0.0), along / dist, dark);
            }
            uncovered
        };
        let mut rng = stream(8, Stream::World, 2);
        let (mut batches, mut seen) = (0, 0);
        for trial in 0..3000 {
            let s = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let h = Vec2::from_angle(rng.random_range(0.0..std::f64::consts::TAU));
            // Up to three batches of bodies in view, robots then prey, as a sensor meets them.
            let n = trial % (3 * VIEW_BATCH * 2 + 3);
            let mut bodies: Vec<_> = (0..n)
                .map(|k| {
                    let c =
                        s + Vec2::from_angle(rng.random_range(0.0..std::f64::consts::TAU)) * rng.random_range(0.0..0.6);
                    let body = if k < n / 2 { (0.09, 0.7) } else { (0.04, 1.0) };
                    (c, rng.random_range(0..9) != 0, body)
                })
                .collect();
            if trial % 50 == 0 && n > 0 {
                // A body at the sensor itself, and one nowhere, count as the branches did.
                bodies[0].0 = s;
                bodies[n - 1].0 = Vec2::new(f64::NAN, 0.0);
            }
            let mut view = View::new(model, s, h, reach);
            let (robots, prey) = bodies.split_at(n / 2);
            for &(c, eligible, body) in robots {
                view.offer(c, eligible, body);
            }
            view.flush((0.09, 0.7));
            for &(c, eligible, body) in prey {
                view.offer(c, eligible, body);
            }
            let got = view.flush((0.04, 1.0));
            let want = reference(s, h, &bodies);
            assert_eq!(got.to_bits(), want.to_bits(), "trial {trial}: {got} against {want}");
            let in_view =
                bodies.iter().filter(|&&(c, e, _)| e && h.dot(c - s) > 0.0 && (c - s).norm2() <= reach * reach).count();
            batches += usize::from(in_view > VIEW_BATCH);
            seen += in_view;
        }
        // Some views held more bodies than one batch.
        assert!(batches > 100 && seen > 10_000, "{batches} views over a batch, {seen} bodies in view");
    }

    #[test]
    fn a_step_is_capped_where_the_grids_drift_covers_it() {
        let p = WorldParams::default();
        let top = p.body.top_speed;
        // The default colony (speed traits up to 1.15) keeps the grids it always had: the
        // same cells, and so every query's items in the same order.
        assert_eq!(step_bounds(&p, 1.15), (2.4, 2.0 * top * 1.2 * DT + 0.01));
        // A fast colony's cap is 8 noise deviations above its fastest trait, and the
        // drift covers a capped step and the swing of a held prey.
        let (cap, drift) = step_bounds(&p, 7.5);
        assert!((cap - 7.5 * (1.0 + 8.0 * p.body.motion_noise)).abs() < 1e-12, "{cap}");
        assert!(drift >= cap * top * DT + 0.01, "{drift}");
        // A robot told to drive at forty times its top speed goes at the cap.
        let robot = [(Traits::NOMINAL, Vec2::new(0.0, 0.0), 0.0)];
        let mut w = World::new(p, &robot, PreySchedule::default(), 1);
        w.step(&[Command { left: 40.0, right: 40.0, gripper: GripperMotor::Off }]);
        let moved = w.robot(0).pos.norm();
        assert!((moved - (2.4 * top * DT - SKIN)).abs() < 1e-12, "{moved}");
    }

    #[test]
    fn a_body_holds_its_prey_in_32_bits_and_fits_in_120_bytes() {
        // What docs/model.md §7.19 says a body takes (with its prey as an `Option<usize>`
        // and its shove as an `Option<Vec2>`, it took 160).
        assert!(std::mem::size_of::<Body>() <= 120, "{} bytes", std::mem::size_of::<Body>());
        let robot = [(Traits::NOMINAL, Vec2::new(0.0, 0.0), 0.0)];
        let mut b = World::new(WorldParams::default(), &robot, PreySchedule::default(), 1).robots[0].clone();
        assert_eq!(b.held(), None);
        for k in [0, 7, u32::MAX as usize - 1] {
            b.set_held(Some(k));
            assert_eq!(b.held(), Some(k));
        }
        b.set_held(None);
        assert_eq!(b.held(), None);
    }

    #[test]
    fn the_box_of_the_half_disc_ahead_holds_it_and_no_more() {
        let (s, reach) = (Vec2::new(0.3, -0.2), 0.44);
        for k in 0..720 {
            let h = Vec2::from_angle(k as f64 * std::f64::consts::TAU / 720.0 + 0.001);
            let (lo, hi) = half_disc_box(s, h, reach);
            // The half disc's outline: its arc and its diameter.
            let (mut min, mut max) =
                (Vec2::new(f64::INFINITY, f64::INFINITY), Vec2::new(-f64::INFINITY, -f64::INFINITY));
            let side = Vec2::new(-h.y, h.x);
            let arc = (0..=400).map(|j| {
                let a = (j as f64 / 400.0 - 0.5) * std::f64::consts::PI;
                h * (reach * a.cos()) + side * (reach * a.sin())
            });
            let diameter = (0..=40).map(|j| side * (reach * (j as f64 / 20.0 - 1.0)));
            for v in arc.chain(diameter) {
                let q = s + v;
                assert!(q.x >= lo.x - 1e-12 && q.x <= hi.x + 1e-12, "heading {k}: {q:?} outside {lo:?}..{hi:?}");
                assert!(q.y >= lo.y - 1e-12 && q.y <= hi.y + 1e-12, "heading {k}: {q:?} outside {lo:?}..{hi:?}");
                (min.x, min.y, max.x, max.y) = (min.x.min(q.x), min.y.min(q.y), max.x.max(q.x), max.y.max(q.y));
            }
            // Each side of the box is touched by the outline (to the arc's sampling).
            for (a, b) in [(min.x, lo.x), (min.y, lo.y), (max.x, hi.x), (max.y, hi.y)] {
                assert!((a - b).abs() < 1e-4, "heading {k}: the box {lo:?}..{hi:?} is loose");
            }
        }
    }
}
