//! Progress on a terminal, the same look for every long command (`run`, `reproduce`,
//! `analyse`, `sweep`, `calibrate`, `sensitivity`): a label, a bar, done and total, the
//! rate and the time left; or, where the total is not known, a spinner with a message.
//!
//! Nothing is drawn when standard error is not a terminal (a pipe, a file, a batch job's
//! log) or when the command was given `-q`. Progress never reaches standard output, so a
//! command's printed results read the same with or without it.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A progress bar or spinner on standard error (see the module's description). It may be
/// shared between threads: [`Progress::tick`] takes `&self`.
pub struct Progress {
    bar: ProgressBar,
}

/// Whether progress is drawn: not with `-q`, and only on a terminal.
fn shown(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

impl Progress {
    /// A bar labelled `label` for `total` runs; `quiet` silences it.
    pub fn new(label: &str, total: usize, quiet: bool) -> Progress {
        Progress::counted(label, total as u64, "runs", quiet)
    }

    /// A bar labelled `label` for `total` items named `unit` ("runs", "simulated s").
    pub fn counted(label: &str, total: u64, unit: &str, quiet: bool) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(total), target(quiet));
        let template = format!(
            "{{prefix:>12}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit}, {{per_sec}}, about {{eta}} left {{msg}}"
        );
        bar.set_style(ProgressStyle::with_template(&template).expect("a valid template").progress_chars("#>-"));
        bar.set_prefix(label.to_string());
        Progress { bar }
    }

    /// A spinner labelled `label`, for work whose total is not known in advance; its
    /// message ([`Progress::message`]) says how far it is.
    pub fn open(label: &str, quiet: bool) -> Progress {
        let bar = ProgressBar::with_draw_target(None, target(quiet));
        bar.set_style(
            ProgressStyle::with_template("{prefix:>12} {spinner} {msg} ({elapsed})").expect("a valid template"),
        );
        bar.set_prefix(label.to_string());
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        Progress { bar }
    }

    /// A progress that draws nothing.
    pub fn hidden() -> Progress {
        Progress { bar: ProgressBar::hidden() }
    }

    /// One more item done.
    pub fn tick(&self) {
        self.bar.inc(1);
    }

    /// `done` items are done in all.
    pub fn set(&self, done: u64) {
        self.bar.set_position(done);
    }

    /// The message after the bar.
    pub fn message(&self, msg: String) {
        self.bar.set_message(msg);
    }

    /// Items done so far.
    pub fn done(&self) -> u64 {
        self.bar.position()
    }

    /// Ends the bar, leaving its last state on the terminal.
    pub fn finish(&self) {
        self.bar.finish();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if !self.bar.is_finished() {
            self.bar.abandon();
        }
    }
}

fn target(quiet: bool) -> ProgressDrawTarget {
    if shown(quiet) { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bar_counts_what_it_is_told_even_when_hidden() {
        let p = Progress::counted("test", 10, "runs", true);
        assert!(p.bar.is_hidden());
        for _ in 0..3 {
            p.tick();
        }
        assert_eq!(p.done(), 3);
        p.set(9);
        assert_eq!(p.done(), 9);
    }
}
