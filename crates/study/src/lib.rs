//! preyswarm's science: from run directories to findings.
//!
//! The analyses read robots' event logs ([`logs::RunLogs`]), whatever produced them: a run
//! simulated in this process, a run directory written by `preyswarm run`, real robots or
//! another simulator. Each analysis of the study is a module of [`analysis`] and returns a
//! [`preyswarm_report::Section`]; [`reproduce`] runs the whole campaign and assembles the
//! report; [`model`] is the macroscopic model of foraging; [`stats`] the tests they use.

#![warn(missing_docs)]

pub mod analysis;
pub mod logs;
pub mod model;
pub mod reproduce;
pub mod stats;

pub use preyswarm_sim::VERSION;
