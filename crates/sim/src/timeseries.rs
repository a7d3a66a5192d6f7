//! The time series: one row per simulated second, and `timeseries.csv`.
//!
//! Everything about a column is here: its value in [`Row`], how [`Row::of`] reads it from
//! the colony, and its name and format in [`timeseries_csv`]. A new column is added in
//! this file alone (and documented in the README's table of columns).

use crate::step::Sim;
use preyswarm_robot::State;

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
    let mut w = csv_writer();
    let mut header: Vec<String> = vec!["time_s".into()];
    header.extend(state_names().map(String::from));
    let totals = ["prey_in_arena", "prey_appeared", "prey_retrieved", "retrievals", "duty_time_s", "nu"];
    header.extend(totals.map(String::from));
    header.extend(names.into_iter().map(|n| format!("pl_{n}")));
    let _ = w.write_record(&header);
    let mut record: Vec<String> = Vec::with_capacity(header.len());
    for row in rows {
        record.clear();
        record.push(row.time_s.to_string());
        record.extend(row.states.iter().map(|k| k.to_string()));
        record.extend([
            row.prey_in_arena.to_string(),
            row.prey_appeared.to_string(),
            row.prey_retrieved.to_string(),
            row.retrievals.to_string(),
            row.duty_time_s.to_string(),
            opt(row.nu()),
        ]);
        record.extend(row.p_leave.iter().map(|p| p.to_string()));
        let _ = w.write_record(&record);
    }
    csv_text(w)
}

/// A CSV writer into memory, with `\n` line ends (the crate's default for files that
/// must compare byte for byte across machines).
pub(crate) fn csv_writer() -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new())
}

/// The text a [`csv_writer`] holds. Writing to memory cannot fail, and every field is
/// UTF-8.
pub(crate) fn csv_text(w: csv::Writer<Vec<u8>>) -> String {
    let bytes = w.into_inner().expect("writing to memory cannot fail");
    String::from_utf8(bytes).expect("every field is UTF-8")
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}
