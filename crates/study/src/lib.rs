//! preyswarm's science: from run directories to findings.
//!
//! The analyses read robots' event logs ([`logs::RunLogs`]), whatever produced them: a run
//! simulated in this process, a run directory written by `preyswarm run`, real robots or
//! another simulator. Each analysis of the study is a module of [`analysis`] and returns a
//! [`preyswarm_report::Section`]; [`reproduce`] runs the whole campaign and assembles the
//! report; [`model`] is the macroscopic model of foraging; [`stats`] the tests they use.

//! An analysis from logs, as a lab with real robots would write them:
//!
//! ```
//! use preyswarm_study::analysis::{Pair, e2};
//! use preyswarm_study::logs::{RunLogs, parse_events};
//! let base = "time_s,robot,event\n0.0,Mind1,exit\n100.0,Mind1,retrieval\n130.0,Mind1,exit\n358.0,Mind1,timeout\n";
//! let control = "time_s,robot,event\n0.0,Mind1,exit\n228.0,Mind1,timeout\n229.0,Mind1,exit\n400.0,Mind1,retrieval\n";
//! let logs = |text: &str| RunLogs::from_events(parse_events(text, "events.csv").unwrap(), 400.0);
//! let (b, c) = (logs(base), logs(control));
//! let (sections, findings) = e2(&[Pair { base: &b, control: &c }], 1);
//! // ν at 400 s: 1 retrieval in 100 + 228 s of search against 1 in 228 + 171 s.
//! assert!((findings.final_nu.0 - 3600.0 / 328.0).abs() < 1e-9);
//! assert!((findings.final_nu.1 - 3600.0 / 399.0).abs() < 1e-9);
//! assert_eq!(sections[0].title, "E2 — Efficiency");
//! ```

#![warn(missing_docs)]

pub mod adaptation;
pub mod analysis;
pub mod calibrate;
pub mod campaign;
pub mod density;
pub mod logs;
pub mod macroscopic;
pub mod metrics;
pub mod model;
pub mod ranges;
pub mod records;
pub mod reproduce;
pub mod sensitivity;
pub mod sheets;
pub mod stats;
pub mod sweep;

pub use preyswarm_sim::VERSION;
