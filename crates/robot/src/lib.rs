//! The MindS-bot control program.
//!
//! This crate is the robot's side of preyswarm, and only that: it is driven, once every
//! control cycle of [`CYCLE_S`] seconds, by the raw [`Readings`] a real MindS-bot has (two
//! 10-bit light readings, the back bumper sharing the front light sensor's input, and the
//! front bumper) and answers with the [`Command`]s it can give (two track motors and the
//! gripper motor). It never sees positions, prey lists or anything else a real robot could
//! not sense, and it does not depend on the simulator: the same code could run on a robot.
//!
//! The parts, each named as in the thesis *Prey Retrieval by a Swarm of Robots*:
//! - [`calibration`]: the thresholds B_T, P_T and N_T computed from the robot's own readings
//!   in calibration poses;
//! - [`predicates`]: `in_nest`, `prey_near`, `have_prey`, … evaluated once per cycle;
//! - [`controller`]: the five-state machine (Search, Retrieve, Deposit, GiveUp, Rest) and its
//!   subsumption behaviours;
//! - [`leaving`]: the rules that adapt the probability of leaving the nest (VDR, FDR,
//!   constant) behind the [`LeavingRule`] trait;
//! - [`log`]: the event log (*exit*, *retrieval*, *timeout*) the robot keeps;
//! - [`uplink`]: the packet format of the log upload and both its ends;
//! - [`board`]: the hardware abstraction a robot's board implements, and the loops that
//!   run the program on it.
//!
//! # Without `std`
//!
//! With `default-features = false` the crate is `#![no_std]` and allocates nothing, so it
//! builds for a microcontroller (CI builds it for `thumbv7em-none-eabihf`): the
//! controller, every leaving rule, the bounded event log ([`log::ArrayLog`]), the upload's
//! sender (which builds each packet when it is due) and [`board`]. What needs the heap
//! or formatted messages is the host's and comes with the `std` feature: the parameter
//! checks, the growable [`log::HeapLog`], the base's receiver and the analysis helpers.
//! The float functions are `libm`'s on both, so the two builds compute the same bits.

#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod board;
pub mod calibration;
pub mod controller;
pub mod io;
pub mod leaving;
pub mod log;
pub mod predicates;
pub mod trace;
pub mod uplink;

pub use calibration::{CalibrationError, CalibrationSamples, Thresholds};
pub use controller::{Behaviour, Controller, ControllerParams, Program, State};
pub use io::{BUMPER_READING, Command, GripperMotor, LIGHT_MAX, Readings};
pub use leaving::{LeavingParams, LeavingRule, Rule, RuleKind};
pub use log::{Event, EventKind, EventLog};
pub use predicates::Predicates;

/// Control cycles per second: the robot's clock, and every time of a log, counts them.
pub const CYCLES_PER_S: u32 = 10;

/// Length of one control cycle, in seconds (100 ms, as on the MindS-bots).
pub const CYCLE_S: f64 = 1.0 / CYCLES_PER_S as f64;

/// The longest run, in seconds, any configuration allows: the robot's clock counts 100 ms
/// cycles in 32 bits, and this keeps every time of a run well inside that range.
pub const MAX_DURATION_S: f64 = 100_000_000.0;

/// Read-only values every robot of a colony holds alike (the durations a controller runs
/// by, a leaving rule's constants). With `std` they are one copy behind a reference count,
/// so that each of a large colony's controllers holds a pointer instead of its own copy;
/// without it (a microcontroller runs one robot) each holds the values themselves. Either
/// way they are read through the same field names.
#[cfg(feature = "std")]
pub type Shared<T> = std::sync::Arc<T>;
/// [`Shared`] without `std`: the value itself, as a microcontroller runs one robot.
#[cfg(not(feature = "std"))]
pub type Shared<T> = T;

/// `value` made [`Shared`]: clones of the result share it.
#[cfg(feature = "std")]
pub fn shared<T>(value: T) -> Shared<T> {
    std::sync::Arc::new(value)
}
/// `value` made [`Shared`]: clones of the result share it.
#[cfg(not(feature = "std"))]
pub fn shared<T>(value: T) -> Shared<T> {
    value
}

/// A number of control cycles in seconds: the one conversion from the robot's clock.
pub fn seconds(cycles: u64) -> f64 {
    cycles as f64 / CYCLES_PER_S as f64
}

/// Converts a duration in seconds to a whole number of control cycles (at least one),
/// rounding to the nearest cycle: a behaviour "for 8.75 s" lasts 88 cycles.
pub fn cycles(seconds: f64) -> u32 {
    let c = libm::round(seconds / CYCLE_S);
    if c < 1.0 {
        1
    } else if c > u32::MAX as f64 {
        u32::MAX
    } else {
        c as u32
    }
}
