//! Recording one robot of a simulated run as a trace to replay on its firmware
//! ([`preyswarm_robot::trace`], docs/model.md §7.17).

use crate::config::{Checked, Start};
use crate::step::{RunError, Sim};
use preyswarm_robot::leaving::Cue;
use preyswarm_robot::log::HeapLog;
use preyswarm_robot::trace::{Cycle, Output, Trace, TraceHeader, after_step};
use preyswarm_robot::uplink::{UploadHeader, data_packet, payloads};
use preyswarm_robot::{Command, Event, EventKind};
use preyswarm_world::rng::{Stream, stream_seed};

/// A robot's recorded run: the trace, and the log and upload header its controller ended
/// with (what its firmware must upload).
#[derive(Clone, Debug, PartialEq)]
pub struct Recorded {
    /// Readings, cues and commands of every control cycle.
    pub trace: Trace,
    /// The robot's event log at the end.
    pub log: Vec<Event>,
    /// Its upload's header at the end.
    pub upload_header: UploadHeader,
}

/// Why a robot could not be recorded.
#[derive(Debug)]
pub enum TraceError {
    /// The run could not be set up.
    Run(RunError),
    /// The colony has no robot of that index.
    NoRobot {
        /// The index asked for (from 1).
        robot: usize,
        /// Robots in the colony.
        robots: usize,
    },
    /// The robot's log filled up, so its cues could not all be recorded.
    LogFull,
}

impl std::fmt::Display for TraceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TraceError::Run(e) => e.fmt(f),
            TraceError::NoRobot { robot, robots } => {
                write!(f, "the colony has robots 1 to {robots}; there is no robot {robot} to record")
            }
            TraceError::LogFull => {
                write!(f, "the robot's event log filled up during the run; raise controller.log_capacity to record it")
            }
        }
    }
}

impl std::error::Error for TraceError {}

/// Runs `config` with `seed` for its whole duration and records robot `robot` (from 1, in
/// the colony's order): each cycle's readings, the cues it took in after the step, and its
/// command.
pub fn record(config: &Checked, seed: u64, robot: usize) -> Result<Recorded, TraceError> {
    let mut sim = Sim::new(config, seed).map_err(TraceError::Run)?;
    let robots = sim.controllers.len();
    if robot == 0 || robot > robots {
        return Err(TraceError::NoRobot { robot, robots });
    }
    let i = robot - 1;
    let cycles = config.cycles() as u32;
    let c = &sim.controllers[i];
    let header = TraceHeader {
        robot: sim.members[i],
        controller_seed: stream_seed(seed, Stream::Controller, i as u64),
        start_searching: config.colony.start == Start::Search,
        cycles,
        controller: config.controller,
        leaving: config.leaving,
        thresholds: *c.thresholds(),
    };
    let mut out = Vec::with_capacity(cycles as usize);
    for _ in 0..cycles {
        let readings = sim.readings()[i];
        let logged = sim.controllers[i].log().len();
        sim.step();
        let c = &sim.controllers[i];
        if c.log_dropped() > 0 {
            return Err(TraceError::LogFull);
        }
        let mut heard = [None; 2];
        let cues = c.log()[logged..].iter().filter_map(|e| match e.kind {
            EventKind::HeardSuccess => Some(Cue::HeardSuccess),
            EventKind::HeardFailure => Some(Cue::HeardFailure),
            _ => None,
        });
        for (slot, cue) in heard.iter_mut().zip(cues) {
            *slot = Some(cue);
        }
        out.push(Cycle { readings, heard, command: sim.commands()[i] });
    }
    let c = &sim.controllers[i];
    Ok(Recorded {
        trace: Trace { header, cycles: out },
        log: c.log().to_vec(),
        upload_header: c.upload_header(sim.members[i]),
    })
}

/// How a firmware's replay of a trace compares with the simulator.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Control cycles compared.
    pub cycles: usize,
    /// The first cycle (from 1) whose command differs, with the simulator's and the
    /// firmware's commands.
    pub first_difference: Option<(usize, Command, Command)>,
    /// Packets of the host's upload of the same log.
    pub packets: usize,
    /// Whether the firmware's upload was those packets, in order.
    pub packets_equal: bool,
    /// The most instructions of one control step, and its cycle.
    pub worst_instructions: (u64, u64),
    /// The mean instructions of a control step.
    pub mean_instructions: f64,
    /// The most stack the firmware used, in bytes.
    pub stack_bytes: u64,
}

impl Comparison {
    /// Whether the firmware did exactly what the simulator did.
    pub fn identical(&self) -> bool {
        self.first_difference.is_none() && self.packets_equal
    }
}

/// Compares a firmware's `output` with `trace`: its commands with the simulator's, cycle
/// for cycle, and its upload with the packets the host sends of the same controller's log
/// (the trace replayed on the host), packet for packet.
pub fn compare(trace: &Trace, output: &Output) -> Comparison {
    let first_difference = trace
        .cycles
        .iter()
        .zip(&output.commands)
        .enumerate()
        .find(|(_, (t, f))| t.command != **f)
        .map(|(k, (t, f))| (k + 1, t.command, *f))
        .or_else(|| {
            (output.commands.len() != trace.cycles.len())
                .then(|| (output.commands.len().min(trace.cycles.len()) + 1, Command::STOP, Command::STOP))
        });
    let mut c = trace.header.controller::<HeapLog>();
    for cycle in &trace.cycles {
        c.step(&cycle.readings);
        after_step(&mut c, &cycle.heard);
    }
    let header = c.upload_header(trace.header.robot);
    let expected: Vec<Vec<u8>> = payloads(&header, c.log())
        .iter()
        .enumerate()
        .map(|(i, p)| data_packet(i as u8, p).as_bytes().to_vec())
        .collect();
    Comparison {
        cycles: trace.cycles.len(),
        first_difference,
        packets: expected.len(),
        packets_equal: expected == output.packets,
        worst_instructions: (output.worst_instructions, output.worst_cycle),
        mean_instructions: output.total_instructions as f64 / trace.cycles.len().max(1) as f64,
        stack_bytes: output.stack_bytes,
    }
}
