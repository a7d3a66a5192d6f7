//! What the analyses share: each run's curves on a time grid, number formatting for
//! tables, and the note naming lost logs.

use crate::logs::RunLogs;
use preyswarm_robot::{CYCLES_PER_S, EventKind};
use preyswarm_sim::tally::Trips;

pub(crate) fn f(v: f64, digits: usize) -> String {
    if v.is_finite() { format!("{v:.digits$}") } else { String::new() }
}

/// `n` and a noun, plural unless `n` is 1: "1 pair", "3 pairs".
pub(crate) fn count(n: u64, noun: &str) -> String {
    if n == 1 { format!("1 {noun}") } else { format!("{n} {noun}s") }
}

pub(crate) fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| f(x, digits)).unwrap_or_default()
}

/// Per-run curves on a time grid, from the logs: retrievals so far, duty time so far
/// (robot-seconds) and robots searching (in a trip from an exit to the next retrieval or
/// timeout).
#[derive(Clone, Debug, PartialEq)]
pub struct Curves {
    /// Retrievals by each time.
    pub retrievals: Vec<u32>,
    /// Duty time by each time, in robot-seconds.
    pub duty_s: Vec<f64>,
    /// Robots searching at each time.
    pub searching: Vec<u32>,
}

impl Curves {
    /// ν at each time in prey per robot-hour of duty; `None` before any duty.
    pub fn nu_per_hour(&self) -> Vec<Option<f64>> {
        self.retrievals.iter().zip(&self.duty_s).map(|(&r, &d)| (d > 0.0).then(|| 3600.0 * r as f64 / d)).collect()
    }
}

/// Computes the curves of a run at the times `grid` (seconds, increasing).
pub fn curves(run: &RunLogs, grid: &[u32]) -> Curves {
    let mut events: Vec<(u32, usize, EventKind)> =
        run.robots.iter().enumerate().flat_map(|(i, r)| r.events.iter().map(move |e| (e.cycle, i, e.kind))).collect();
    events.sort();
    let mut trips = Trips::new(run.robots.len());
    let mut next = 0;
    let mut c = Curves {
        retrievals: Vec::with_capacity(grid.len()),
        duty_s: Vec::with_capacity(grid.len()),
        searching: Vec::with_capacity(grid.len()),
    };
    for &t in grid {
        let now = t * CYCLES_PER_S;
        while let Some(&(cycle, i, kind)) = events.get(next).filter(|e| e.0 <= now) {
            trips.on(i, kind, cycle);
            next += 1;
        }
        c.retrievals.push(trips.retrievals());
        c.duty_s.push(trips.colony_duty_s(now));
        c.searching.push(trips.under_way());
    }
    c
}

pub(crate) fn lost_note(runs: &[(&str, &RunLogs)]) -> Option<String> {
    let lost: Vec<String> = runs
        .iter()
        .filter(|(_, r)| !r.lost.is_empty())
        .map(|(name, r)| format!("{name} ({})", r.lost.join(", ")))
        .collect();
    (!lost.is_empty()).then(|| {
        format!("Logs lost on the way to the base, so left out of every analysis below: {}. Those robots' data are missing from the runs named.", lost.join("; "))
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_count_of_one_is_singular_and_any_other_plural() {
        assert_eq!(super::count(1, "pair"), "1 pair");
        assert_eq!(super::count(0, "pair"), "0 pairs");
        assert_eq!(super::count(12, "tie"), "12 ties");
    }
}
