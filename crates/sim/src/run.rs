//! One run to its stop condition: step the colony, upload every robot's log, and gather
//! what arrived into a [`RunResult`], the in-memory form of a run directory.
//!
//! At each whole second the run records a row of the time series (docs/model.md
//! §7.12). A run is a pure function of its configuration and seed.

use crate::config::{Checked, Config, Stop};
use crate::record::Recorder;
use crate::step::{RunError, Sim, robot_name};
use crate::tally::Trips;
use crate::timeseries::Row;
use crate::uplink::{Channel, upload};
use preyswarm_robot::Controller;
use preyswarm_robot::leaving::{LeavingRule, reached_p_min, replay};
use preyswarm_robot::uplink::{Outcome, UploadHeader};
use preyswarm_robot::{CYCLES_PER_S, Event, EventKind, Thresholds, seconds};
use preyswarm_world::Traits;
use preyswarm_world::rng::{Stream, stream};
use serde::Serialize;

/// What to record besides the event logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// Record a time-series row every simulated second.
    pub timeseries: bool,
    /// Record a trajectory frame every this many control cycles (0: none).
    pub trajectory_every: u32,
    /// The most events the robots' logs may hold in all ([`MAX_LOGGED_EVENTS`] by
    /// default): a run whose logs grow beyond it stops with an error rather than exhaust
    /// memory.
    pub max_logged_events: usize,
    /// Threads one run's step uses (docs/model.md §7.19): an execution choice, not part of
    /// the configuration, since the outputs are the same bits on any number.
    pub threads: usize,
    /// Record each robot's P_l and state in the time series (the `pl_` columns and
    /// `robot_timeseries.csv`); without, the rows hold the colony's columns only.
    pub robot_series: bool,
}

pub use crate::step::MAX_LOGGED_EVENTS;

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            timeseries: true,
            trajectory_every: 0,
            max_logged_events: MAX_LOGGED_EVENTS,
            threads: 1,
            robot_series: true,
        }
    }
}

/// One logged event of one robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedEvent {
    /// Control cycles since the start of the experiment (the robot's clock).
    pub cycle: u32,
    /// Index of the robot in the run.
    pub robot: usize,
    /// The event.
    pub kind: EventKind,
}

impl LoggedEvent {
    /// Seconds since the start of the experiment.
    pub fn time_s(&self) -> f64 {
        seconds(self.cycle as u64)
    }
}

/// How a robot's log upload went, for the summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UploadSummary {
    /// The base rebuilt the log exactly.
    pub whole: bool,
    /// Why not, if not.
    pub lost_reason: Option<String>,
    /// Packets in the upload.
    pub packets: u32,
    /// Packets the robot put on the air, repeats included.
    pub packets_sent: u32,
    /// Simulated time the upload took, in seconds.
    pub time_s: f64,
    /// The robot saw every packet acknowledged (it may not, though the base has the log,
    /// when the last acknowledgements were all lost).
    pub robot_delivered: bool,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

/// What is known about one robot at the end of a run: its entry of `summary.json`, and
/// its log as the base received it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobotRecord {
    /// Its name (Mind1 for pool robot 1).
    pub name: String,
    /// Its pool number.
    pub pool_id: u32,
    /// P_l at the end.
    pub final_p_leave: f64,
    /// When P_l first reached P_min, in seconds, if it did.
    pub reached_p_min_s: Option<f64>,
    /// Exits in its uploaded log (`None` if the log was lost).
    pub exits: Option<u32>,
    /// Retrievals in its uploaded log.
    pub retrievals: Option<u32>,
    /// Timeouts in its uploaded log.
    pub timeouts: Option<u32>,
    /// Its duty time from its uploaded log, in seconds.
    pub duty_time_s: Option<f64>,
    /// How its upload went (`None` with the link switched off).
    pub upload: Option<UploadSummary>,
    /// Events that happened after its event log filled up (`controller.log_capacity`) and
    /// were not kept: the log then ends with an `overflow` record, and everything counted
    /// from it stops there. Absent from `summary.json` when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub log_dropped: u32,
    /// Distance its tracks drove, in metres.
    pub distance_m: f64,
    /// State at the end.
    pub final_state: &'static str,
    /// Its individual traits.
    pub traits: Traits,
    /// Its calibrated thresholds.
    pub thresholds: Thresholds,
    /// Its event log as the base rebuilt it (`None` if lost), in time order: its rows of
    /// `events.csv`.
    #[serde(skip)]
    pub log: Option<Vec<Event>>,
    /// The constants its upload's header carried (`None` if the log was lost): the
    /// analyses replay its P_l with these.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub header: Option<UploadHeader>,
}

/// The outcome of a run: the same content as its run directory (the configuration and
/// seed of `manifest.json`, the robots' logs of `events.csv`, `timeseries.csv`,
/// `summary.json`), so that an analysis takes it from memory or from disk alike.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The resolved configuration.
    pub config: Config,
    /// The seed.
    pub seed: u64,
    /// Simulated time, in seconds.
    pub duration_s: f64,
    /// Why the run stopped.
    pub stopped_because: Stop,
    /// One row per simulated second (empty if not recorded).
    pub timeseries: Vec<Row>,
    /// Per robot, with its log.
    pub robots: Vec<RobotRecord>,
    /// Prey put down.
    pub prey_appeared: u32,
    /// Prey retrieved (ground truth).
    pub prey_retrieved: u32,
    /// Prey that vanished, left lying free past their lifetime (`prey.lifetime`).
    pub prey_vanished: u32,
    /// Colony duty time at the end, from the logs that reached the base.
    pub duty_time_s: f64,
    /// When a gripper first closed on a prey.
    pub first_grasp_s: Option<f64>,
    /// Robot control cycles simulated (robots × cycles).
    pub robot_cycles: u64,
    /// How the colony spent its cycles: active, blocked, circling.
    pub activity: crate::step::Activity,
    /// The trajectory recording, if asked for (see [`crate::record`]).
    pub trajectory: Option<Vec<u8>>,
}

impl RunResult {
    /// Retrieval events in the logs that reached the base.
    pub fn retrievals(&self) -> u32 {
        self.count(EventKind::Retrieval)
    }
    /// Events of `kind` in the logs that reached the base.
    pub fn count(&self, kind: EventKind) -> u32 {
        self.robots.iter().flat_map(|r| r.log.iter().flatten()).filter(|e| e.kind == kind).count() as u32
    }
    /// ν at the end.
    pub fn nu(&self) -> Option<f64> {
        (self.duty_time_s > 0.0).then(|| self.retrievals() as f64 / self.duty_time_s)
    }
    /// The robots whose logs did not reach the base whole.
    pub fn logs_lost(&self) -> Vec<&str> {
        self.robots.iter().filter(|r| r.log.is_none()).map(|r| r.name.as_str()).collect()
    }
    /// Every event of the logs that reached the base, in time order (ties by robot): the
    /// rows of `events.csv`.
    pub fn events(&self) -> Vec<LoggedEvent> {
        let mut events: Vec<LoggedEvent> = self
            .robots
            .iter()
            .enumerate()
            .filter_map(|(i, r)| r.log.as_ref().map(|l| (i, l)))
            .flat_map(|(i, l)| l.iter().map(move |e| LoggedEvent { cycle: e.cycle, robot: i, kind: e.kind }))
            .collect();
        events.sort_by(|a, b| a.cycle.cmp(&b.cycle).then(a.robot.cmp(&b.robot)));
        events
    }
}

/// The most memory a run kept in memory ([`run`]) may give its time series, in bytes;
/// [`run_streaming`] (what `preyswarm run` uses) keeps none.
pub const MAX_TIMESERIES_BYTES: f64 = 1e9;

/// Runs an experiment to its stop condition, then uploads every robot's log (or takes it
/// directly, with the link switched off) and computes the outputs from what arrived. The
/// whole time series is kept in [`RunResult::timeseries`]: a run too long for that
/// ([`MAX_TIMESERIES_BYTES`]) is refused, and [`run_streaming`] takes it instead.
pub fn run(config: &Checked, seed: u64, options: RunOptions) -> Result<RunResult, RunError> {
    if options.timeseries {
        // One row per second: its counts, and a P_l per robot.
        let row_bytes = 112.0 + if options.robot_series { 9.0 * config.colony.robots as f64 } else { 0.0 };
        let longest = (MAX_TIMESERIES_BYTES / row_bytes).floor();
        if config.run.duration > longest {
            return Err(RunError::TooLongToHold { duration_s: config.run.duration, longest_s: longest });
        }
    }
    // Reserve for ordinary runs; a very long one grows as it goes.
    let mut rows =
        Vec::with_capacity(if options.timeseries { (config.run.duration as usize + 1).min(100_000) } else { 0 });
    let mut result = run_streaming(config, seed, options, &mut |row| rows.push(row))?;
    let mut fill = RowFiller::new(&result);
    for row in &mut rows {
        fill.fill(row);
    }
    result.timeseries = rows;
    Ok(result)
}

/// Runs an experiment as [`run`] does, but hands each time-series row to `sink` as it is
/// made, and keeps none: memory does not grow with the run's length. The rows' retrievals
/// and duty time come from the logs that reach the base after the run: fill them in with
/// a [`RowFiller`] of the result, in order.
pub fn run_streaming(
    config: &Checked,
    seed: u64,
    options: RunOptions,
    sink: &mut dyn FnMut(Row),
) -> Result<RunResult, RunError> {
    let threads = preyswarm_world::Threads::new(options.threads).map_err(RunError::Threads)?;
    let mut sim = Sim::on_threads(config, seed, threads)?;
    let total_cycles = config.cycles();
    let mut stopped = Stop::Duration;
    let scheduled = preyswarm_world::prey::scheduled_prey(&config.prey, config.run.duration);
    if options.timeseries {
        sink(Row::of(&sim, 0, options.robot_series));
    }
    let mut recorder = (options.trajectory_every > 0).then(|| Recorder::new(&sim, options.trajectory_every));
    if let Some(r) = recorder.as_mut() {
        r.frame(&sim, 0);
    }
    let mut cycle = 0u64;
    while cycle < total_cycles {
        sim.step();
        cycle += 1;
        if let Some(r) = recorder.as_mut()
            && cycle.is_multiple_of(r.cycles_per_frame() as u64)
        {
            r.frame(&sim, cycle as u32);
        }
        if cycle.is_multiple_of(CYCLES_PER_S as u64) {
            if options.timeseries {
                sink(Row::of(&sim, (cycle / CYCLES_PER_S as u64) as u32, options.robot_series));
            }
            let logged: usize = sim.controllers.iter().map(|c| c.log().len()).sum();
            if logged > options.max_logged_events {
                return Err(RunError::LogsTooLarge { events: logged, at_s: seconds(cycle) });
            }
        }
        let done = match config.run.stop {
            Stop::Duration => false,
            Stop::PreyFound => sim.world.first_grasp_s().is_some(),
            // A prey that vanished will never be retrieved: the run is over without it.
            Stop::AllRetrieved => {
                scheduled.is_some_and(|k| sim.world.prey_retrieved() + sim.world.prey_vanished() >= k)
            }
        };
        if done {
            stopped = config.run.stop;
            break;
        }
    }
    Ok(gather(sim, config, seed, cycle, stopped, recorder.map(|r| r.finish())))
}

/// The end of a run after `cycle` control cycles: every robot's log reaches the base, and
/// what arrived becomes the run's result. Takes the colony apart as it goes, a chunk of
/// robots at a time.
pub(crate) fn gather(
    sim: Sim,
    config: &Checked,
    seed: u64,
    cycle: u64,
    stopped: Stop,
    trajectory: Option<Vec<u8>>,
) -> RunResult {
    let end = cycle as u32;
    let threads = sim.threads().clone();
    let (world, controllers, members, activity) = sim.into_parts();
    // What the records need of the world is taken out of it, and the world (bodies, grids,
    // prey) freed before the records are made.
    let bodies: Vec<(f64, Traits)> =
        (0..controllers.len()).map(|i| (world.robot(i).distance, *world.traits(i))).collect();
    let prey = (world.prey_appeared(), world.prey_retrieved(), world.prey_vanished(), world.first_grasp_s());
    drop(world);
    // The logs reach the base, a chunk of robots at a time from the last, on the run's
    // threads (each upload has its own channel stream): each chunk's controllers are freed
    // once its records are made, so that a large colony's memory does not double at its end.
    let robots =
        map_freeing(controllers, 1 << 16, &threads, |i, c| robot_record(c, members[i], i, bodies[i], config, seed));
    let robot_cycles = cycle * robots.len() as u64;
    let mut result = RunResult {
        config: Config::clone(config),
        seed,
        duration_s: seconds(cycle),
        stopped_because: stopped,
        timeseries: Vec::new(),
        duty_time_s: 0.0,
        robots,
        prey_appeared: prey.0,
        prey_retrieved: prey.1,
        prey_vanished: prey.2,
        first_grasp_s: prey.3,
        robot_cycles,
        activity,
        trajectory,
    };
    tally_logs(&mut result, end);
    result
}

/// `[f(0, &items[0]), f(1, &items[1]), …]` on `threads`, a `chunk` of items at a time from
/// the last: each chunk's items are freed, and their storage shrunk, once its results are
/// made, and each result is written where it belongs in the results' storage, which fills
/// as the items' empties, and is not copied again.
fn map_freeing<C: Sync, T: Send>(
    mut items: Vec<C>,
    chunk: usize,
    threads: &preyswarm_world::Threads,
    f: impl Fn(usize, &C) -> T + Sync + Send,
) -> Vec<T> {
    let n = items.len();
    let mut out: Vec<T> = Vec::with_capacity(n);
    while !items.is_empty() {
        let from = items.len().saturating_sub(chunk.max(1));
        let these = &items[from..];
        let slots = &mut out.spare_capacity_mut()[from..from + these.len()];
        threads.for_each(slots, |k, slot| {
            slot.write(f(from + k, &these[k]));
        });
        items.truncate(from);
        items.shrink_to_fit();
    }
    // SAFETY: the chunks, each from `from` to where the one before began, cover 0..n, and
    // every slot of each was written above. (Had a call panicked, the results written would
    // only have leaked: the length was still 0.)
    unsafe { out.set_len(n) };
    out
}

/// Robot `i`'s record at the end of a run: its log uploaded (or taken directly, with the
/// link switched off), what arrived counted. Its duty time is filled in later.
/// `body` is the distance its tracks drove, in metres, and its traits.
fn robot_record(
    c: &Controller,
    member: u32,
    i: usize,
    body: (f64, Traits),
    config: &Checked,
    seed: u64,
) -> RobotRecord {
    let (log, header, upload_summary) = if config.uplink.enabled {
        let header = c.upload_header(member);
        let mut channel = Channel::new(config.uplink, stream(seed, Stream::Uplink, i as u64));
        let report = upload(&header, c.log(), &config.uplink, &mut channel);
        let (arrived, reason) = match report.outcome {
            Outcome::Whole { header, records } => (Some((records, header)), None),
            Outcome::Lost(r) => (None, Some(r.to_string())),
        };
        let summary = UploadSummary {
            whole: arrived.is_some(),
            lost_reason: reason,
            packets: report.packets,
            packets_sent: report.packets_sent,
            time_s: report.time_s,
            robot_delivered: report.robot_delivered,
        };
        let (log, header) = arrived.unzip();
        (log, header, Some(summary))
    } else {
        (Some(c.log().to_vec()), Some(c.upload_header(member)), None)
    };
    let count = |k: EventKind| log.as_ref().map(|l| l.iter().filter(|e| e.kind == k).count() as u32);
    let rule = c.rule().params();
    RobotRecord {
        name: robot_name(member),
        pool_id: member,
        final_p_leave: c.leaving_probability(),
        reached_p_min_s: reached_p_min(&replay(rule.build(), c.log(), c.t_l_cycles()), rule.p_min)
            .map(|c| seconds(c as u64)),
        exits: count(EventKind::Exit),
        retrievals: count(EventKind::Retrieval),
        timeouts: count(EventKind::Timeout),
        duty_time_s: None,
        upload: upload_summary,
        log_dropped: c.log_dropped(),
        distance_m: body.0,
        final_state: c.state().name(),
        traits: body.1,
        thresholds: *c.thresholds(),
        log,
        header,
    }
}

/// Fills each robot's duty time and the colony's from the logs that reached the base.
fn tally_logs(result: &mut RunResult, end: u32) {
    let events: Vec<(u32, usize, EventKind)> = result.events().iter().map(|e| (e.cycle, e.robot, e.kind)).collect();
    let mut trips = Trips::new(result.robots.len());
    let mut next = 0;
    trips.feed_until(&events, &mut next, u32::MAX);
    for (i, r) in result.robots.iter_mut().enumerate() {
        r.duty_time_s = r.log.as_ref().map(|_| seconds(trips.duty(i, end)));
    }
    result.duty_time_s = trips.colony_duty_s(end);
}

/// Fills in the time series' retrievals and duty time from the logs that reached the
/// base, one row after another in time order, in one pass of one tally.
pub struct RowFiller {
    events: Vec<(u32, usize, EventKind)>,
    trips: Trips,
    next: usize,
}

impl RowFiller {
    /// A filler for the rows of `result`'s run.
    pub fn new(result: &RunResult) -> RowFiller {
        let events = result.events().iter().map(|e| (e.cycle, e.robot, e.kind)).collect();
        RowFiller { events, trips: Trips::new(result.robots.len()), next: 0 }
    }

    /// Fills `row`, the next in time order.
    pub fn fill(&mut self, row: &mut Row) {
        let now = row.time_s * CYCLES_PER_S;
        self.trips.feed_until(&self.events, &mut self.next, now);
        row.retrievals = self.trips.retrievals();
        row.duty_time_s = self.trips.colony_duty_s(now);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use preyswarm_world::Threads;

    #[test]
    fn results_made_a_chunk_at_a_time_from_the_last_are_the_plain_map_in_order() {
        for threads in [1, 2] {
            let threads = Threads::new(threads).unwrap();
            // Empty, one item, chunks that divide the items and chunks that do not, a chunk
            // of one, and one larger than all of them; and enough items for a pool to share.
            for (n, chunk) in [(0, 3), (1, 3), (9, 3), (10, 3), (10, 1), (10, 100), (20_000, 4_097)] {
                let items: Vec<String> = (0..n).map(|i| format!("robot {i}")).collect();
                let want: Vec<(usize, String)> = items.iter().enumerate().map(|(i, s)| (i, s.to_uppercase())).collect();
                let got = map_freeing(items, chunk, &threads, |i, s| (i, s.to_uppercase()));
                assert_eq!(got, want, "{n} items in chunks of {chunk}");
            }
        }
    }
}
