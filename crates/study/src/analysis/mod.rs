//! The analyses of the study (docs/model.md §7.11), computed from event logs
//! alone, one module each: [`e0`](mod@e0), [`e1`](mod@e1), the five of [`e2`](mod@e2),
//! and the [`hypotheses`](mod@hypotheses) judged on them.
//!
//! Each analysis returns a [`preyswarm_report::Section`]: paragraphs that state what was found, tables
//! (written as CSV) and figures (written as SVG and PNG), each with a caption saying what
//! it shows and how it was computed. The inputs are [`crate::logs::RunLogs`], so the same analyses serve
//! runs simulated here and logs from real robots or another simulator.

pub mod common;
pub mod e0;
pub mod e1;
pub mod e2;
pub mod hypotheses;

pub use common::{Curves, curves};
pub use e0::e0;
pub use e1::e1;
pub use e2::{E2Findings, FORAGER_BOUNDARY, Pair, e2};
pub use hypotheses::hypotheses;
