//! The `preyswarm` program's own library: the parts of the command line that tests and the
//! Python package reach without starting it: sweep directories ([`sweep_dir`]). The
//! viewer's HTTP layer is its own crate, `preyswarm-http`, so the fuzz targets reach it
//! without compiling the rest.

#![warn(missing_docs)]

pub mod sweep_dir;
