//! preyswarm's experiments: configurations and presets, one run, campaigns of many.
//!
//! This crate is the only place with a view of the whole experiment (as ARGoS's loop
//! functions are): it builds the world and the robots from a [`Config`], steps them in
//! the documented tick order ([`Sim`]), uploads the robots' event logs over the simulated
//! link, and writes the run directory a researcher analyses ([`output`]). It knows
//! nothing of analyses or figures: those read what it writes (`preyswarm-study`).
//!
//! A run from code:
//!
//! ```
//! use preyswarm_sim::{Loaded, RunOptions, run};
//! let loaded = Loaded::preset("thesis-efficiency", &["run.duration=600".to_string()]).unwrap();
//! let result = run(&loaded.config, 7, RunOptions::default()).unwrap();
//! assert_eq!(result.duration_s, 600.0);
//! assert_eq!(result.robots.len(), 4);
//! // Every robot's log arrived whole or is named as lost.
//! for r in &result.robots {
//!     assert_eq!(r.log.is_none(), result.logs_lost().contains(&r.name.as_str()));
//! }
//! ```

#![warn(missing_docs)]

pub mod base;
pub mod bench;
pub mod broadcast;
pub mod campaign;
pub mod config;
pub mod outdir;
pub mod output;
pub mod presets;
pub mod progress;
pub mod provenance;
pub mod record;
pub mod run;
pub mod sampling;
pub mod step;
pub mod sweep;
pub mod tally;
pub mod timeseries;
pub mod trace;
pub mod uplink;

pub use config::{Config, ConfigError, Loaded};
pub use run::{RunOptions, RunResult, run};
pub use step::{RunError, Sim, robot_name};
pub use sweep::FORAGER_BOUNDARY;

/// The preyswarm version written into every manifest.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
