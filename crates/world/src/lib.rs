//! The simulated arena of preyswarm.
//!
//! Everything a MindS-bot meets that is not its own program lives here: the circular arena
//! and its wall, the nest light, the prey and the process that brings them, the robots'
//! bodies, tracks and grippers, their contacts, and the models of the light sensors and
//! bumpers that turn the world into the raw [`preyswarm_robot::Readings`] a controller sees.
//! This crate holds no controller logic; it is driven one step at a time by motor
//! [`preyswarm_robot::Command`]s.
//!
//! - [`params`]: every physical constant, named, with a documented default;
//! - [`traits`]: individual robot differences, drawn from named distributions;
//! - [`sensors`]: the light-sensor models as pure functions, also used for calibration;
//! - [`prey`]: the prey schedule (appearance times and positions, shareable by paired runs);
//! - [`grid`]: the uniform-grid spatial index that keeps a step O(N);
//! - [`world`]: the state of the arena and its step (actuate, move, contacts, sense);
//! - [`rng`]: seeding of independent random streams;
//! - [`threads`]: a step's per-robot phases over several threads, deterministically.

#![warn(missing_docs)]

pub mod geometry;
pub mod grid;
pub mod params;
pub mod prey;
pub mod rng;
pub mod sensors;
pub mod threads;
pub mod traits;
pub mod world;

pub use geometry::Vec2;
pub use params::WorldParams;
pub use prey::{PreyArrival, PreySchedule};
pub use threads::Threads;
pub use traits::{Dist, TraitDists, Traits};
pub use world::{PhaseTimes, RobotView, World};

/// Length of one simulation step, in seconds: one control cycle.
pub const DT: f64 = preyswarm_robot::CYCLE_S;
