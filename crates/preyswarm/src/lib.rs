//! The `preyswarm` program's own library: the parts of the command line that tests and
//! fuzz targets reach without starting it. Today that is the viewer's HTTP layer
//! ([`http`]): its request reader with hard limits, and the guard that admits only the
//! viewer's own page.

#![warn(missing_docs)]

pub mod http;
