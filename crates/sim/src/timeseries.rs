//! The time series: one row per simulated second, and `timeseries.csv`.
//!
//! Everything about a column is here: its value in [`Row`], how [`Row::of`] reads it from
//! the colony, and its name and format in [`timeseries_csv`]. A new column is added in
//! this file alone (and documented in the README's table of columns).

use crate::step::Sim;
use preyswarm_robot::State;
use std::fmt::Write as _;

/// One row of the time series, at a whole second.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Seconds since the start.
    pub time_s: u32,
    /// Robots in each state, in the order of [`State::ALL`].
    pub states: [u32; 5],
    /// Prey lying in the arena (free or held).
    pub prey_in_arena: u32,
    /// Prey put down so far.
    pub prey_appeared: u32,
    /// Prey released inside the nest so far (ground truth).
    pub prey_retrieved: u32,
    /// Retrieval events so far, in the logs that reached the base.
    pub retrievals: u32,
    /// Colony duty time so far, in robot-seconds (docs/model.md §7.12), from the logs that reached the
    /// base.
    pub duty_time_s: f64,
    /// Each robot's leaving probability.
    pub p_leave: Vec<f64>,
}

impl Row {
    /// The colony at whole second `second` (retrievals and duty time are filled in from
    /// the logs once they reach the base).
    pub fn of(sim: &Sim, second: u32) -> Row {
        let mut states = [0u32; 5];
        for c in &sim.controllers {
            states[c.state().index()] += 1;
        }
        Row {
            time_s: second,
            states,
            prey_in_arena: sim.world.prey_in_arena() as u32,
            prey_appeared: sim.world.prey_appeared(),
            prey_retrieved: sim.world.prey_retrieved(),
            retrievals: 0,
            duty_time_s: 0.0,
            p_leave: sim.controllers.iter().map(|c| c.leaving_probability()).collect(),
        }
    }

    /// ν: retrievals logged per second of colony duty time; `None` before any duty time.
    pub fn nu(&self) -> Option<f64> {
        (self.duty_time_s > 0.0).then(|| self.retrievals as f64 / self.duty_time_s)
    }
}

/// The names of the states in time-series column order.
pub fn state_names() -> [&'static str; 5] {
    State::ALL.map(|s| s.name())
}

/// `timeseries.csv` of `rows`, with a P_l column for each of the robots `names`.
pub fn timeseries_csv<'a>(rows: &[Row], names: impl IntoIterator<Item = &'a str>) -> String {
    let mut s = String::from("time_s");
    for name in state_names() {
        let _ = write!(s, ",{name}");
    }
    s.push_str(",prey_in_arena,prey_appeared,prey_retrieved,retrievals,duty_time_s,nu");
    for name in names {
        let _ = write!(s, ",pl_{name}");
    }
    s.push('\n');
    for row in rows {
        let _ = write!(s, "{}", row.time_s);
        for k in row.states {
            let _ = write!(s, ",{k}");
        }
        let _ = write!(
            s,
            ",{},{},{},{},{},{}",
            row.prey_in_arena,
            row.prey_appeared,
            row.prey_retrieved,
            row.retrievals,
            row.duty_time_s,
            opt(row.nu())
        );
        for p in &row.p_leave {
            let _ = write!(s, ",{p}");
        }
        s.push('\n');
    }
    s
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}
