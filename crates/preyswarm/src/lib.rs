//! The `preyswarm` program's own library: the parts of the command line that tests, fuzz
//! targets and the Python package reach without starting it: the viewer's HTTP layer
//! ([`http`]: its request reader with hard limits, and the guard that admits only the
//! viewer's own page) and sweep directories ([`sweep_dir`]).

#![warn(missing_docs)]

pub mod http;
pub mod sweep_dir;
