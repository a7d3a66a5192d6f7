//! The time series: one row per simulated second, `timeseries.csv`, and its long form `robot_timeseries.csv`.
//!
//! Everything about a column is here: its value in [`Row`], how [`Row::of`] reads it from
//! the colony, and its name and format in [`timeseries_csvs`]. A new column is added in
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
    /// The prey rate at this second, prey per second (`prey.rate` and its schedule;
    /// docs/model.md §7.2).
    pub prey_rate: f64,
    /// Retrieval events so far, in the logs that reached the base.
    pub retrievals: u32,
    /// Colony duty time so far, in robot-seconds (docs/model.md §7.12), from the logs that reached the
    /// base.
    pub duty_time_s: f64,
    /// Each robot's leaving probability (empty without the per-robot series).
    pub p_leave: Vec<f64>,
    /// Each robot's state (empty without the per-robot series).
    pub robot_states: Vec<State>,
}

impl Row {
    /// The colony at whole second `second` (retrievals and duty time are filled in from
    /// the logs once they reach the base), with each robot's P_l and state if `per_robot`.
    pub fn of(sim: &Sim, second: u32, per_robot: bool) -> Row {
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
            prey_rate: preyswarm_world::prey::rate_at(&sim.world.params().prey, second as f64),
            retrievals: 0,
            duty_time_s: 0.0,
            p_leave: if per_robot { sim.controllers.iter().map(|c| c.leaving_probability()).collect() } else { vec![] },
            robot_states: if per_robot { sim.controllers.iter().map(|c| c.state()).collect() } else { vec![] },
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

/// `timeseries.csv` and `robot_timeseries.csv` of `rows`: the wide form, with a P_l
/// column for each of the robots `names`, and the long form, one line per robot per
/// second (`time_s,robot,state,p_leave`), which a data frame reads whatever the team.
pub fn timeseries_csvs<'a>(rows: &[Row], names: impl IntoIterator<Item = &'a str>) -> (String, String) {
    let mut w = TimeseriesWriter::new(Vec::new(), Vec::new(), names).expect("writing to memory cannot fail");
    for row in rows {
        w.row(row).expect("writing to memory cannot fail");
    }
    (csv_text(w.wide), csv_text(w.long))
}

/// Writes `timeseries.csv` (into `wide`) and `robot_timeseries.csv` (into `long`) one row
/// of the colony at a time, to memory or to files.
pub struct TimeseriesWriter<W: std::io::Write> {
    wide: csv::Writer<W>,
    long: csv::Writer<W>,
    names: Vec<String>,
    record: Vec<String>,
}

impl<W: std::io::Write> TimeseriesWriter<W> {
    /// A writer for the robots `names`, in the colony's order; writes both headers.
    pub fn new<'a>(wide: W, long: W, names: impl IntoIterator<Item = &'a str>) -> std::io::Result<Self> {
        let names: Vec<String> = names.into_iter().map(String::from).collect();
        let (mut wide, mut long) = (csv_writer(wide), csv_writer(long));
        let mut header: Vec<String> = vec!["time_s".into()];
        header.extend(state_names().map(String::from));
        let totals =
            ["prey_in_arena", "prey_appeared", "prey_retrieved", "retrievals", "duty_time_s", "nu", "prey_rate"];
        header.extend(totals.map(String::from));
        header.extend(names.iter().map(|n| format!("pl_{n}")));
        wide.write_record(&header)?;
        long.write_record(["time_s", "robot", "state", "p_leave"])?;
        Ok(TimeseriesWriter { wide, long, names, record: Vec::with_capacity(header.len()) })
    }

    /// Writes one row of the colony: a line of the wide form, one per robot of the long.
    pub fn row(&mut self, row: &Row) -> std::io::Result<()> {
        let r = &mut self.record;
        r.clear();
        r.push(row.time_s.to_string());
        r.extend(row.states.iter().map(|k| k.to_string()));
        r.extend([
            row.prey_in_arena.to_string(),
            row.prey_appeared.to_string(),
            row.prey_retrieved.to_string(),
            row.retrievals.to_string(),
            row.duty_time_s.to_string(),
            opt(row.nu()),
            row.prey_rate.to_string(),
        ]);
        r.extend(row.p_leave.iter().map(|p| p.to_string()));
        self.wide.write_record(&*r)?;
        for ((name, state), p) in self.names.iter().zip(&row.robot_states).zip(&row.p_leave) {
            self.long.write_record([r[0].as_str(), name, state.name(), p.to_string().as_str()])?;
        }
        Ok(())
    }

    /// Flushes what is buffered and gives the outputs back: (wide, long).
    pub fn finish(self) -> std::io::Result<(W, W)> {
        let wide = self.wide.into_inner().map_err(|e| e.into_error())?;
        let long = self.long.into_inner().map_err(|e| e.into_error())?;
        Ok((wide, long))
    }
}

/// Writes `row` in a fixed binary layout, for a run that streams its rows to a scratch
/// file before their retrievals and duty time are known ([`read_row`] reads it back).
pub fn write_row(row: &Row, w: &mut impl std::io::Write) -> std::io::Result<()> {
    w.write_all(&row.time_s.to_le_bytes())?;
    for k in row.states.iter().chain([&row.prey_in_arena, &row.prey_appeared, &row.prey_retrieved]) {
        w.write_all(&k.to_le_bytes())?;
    }
    w.write_all(&row.prey_rate.to_le_bytes())?;
    for p in &row.p_leave {
        w.write_all(&p.to_le_bytes())?;
    }
    let states: Vec<u8> = row.robot_states.iter().map(|s| s.index() as u8).collect();
    w.write_all(&states)?;
    Ok(())
}

/// Reads the next row [`write_row`] wrote for `robots` robots; `None` at the end.
pub fn read_row(r: &mut impl std::io::Read, robots: usize) -> std::io::Result<Option<Row>> {
    let mut counts = [0u8; 4 * 9];
    match r.read_exact(&mut counts) {
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        other => other?,
    }
    let c = |k: usize| u32::from_le_bytes([counts[4 * k], counts[4 * k + 1], counts[4 * k + 2], counts[4 * k + 3]]);
    let mut b = [0u8; 8];
    r.read_exact(&mut b)?;
    let prey_rate = f64::from_le_bytes(b);
    let mut p_leave = Vec::with_capacity(robots);
    for _ in 0..robots {
        r.read_exact(&mut b)?;
        p_leave.push(f64::from_le_bytes(b));
    }
    let mut states = vec![0u8; robots];
    r.read_exact(&mut states)?;
    let robot_states = states.iter().map(|&k| State::ALL[(k as usize).min(State::ALL.len() - 1)]).collect();
    Ok(Some(Row {
        time_s: c(0),
        states: [c(1), c(2), c(3), c(4), c(5)],
        prey_in_arena: c(6),
        prey_appeared: c(7),
        prey_retrieved: c(8),
        prey_rate,
        retrievals: 0,
        duty_time_s: 0.0,
        p_leave,
        robot_states,
    }))
}

/// A CSV writer into `out`, with `\n` line ends, so the files compare byte for byte
/// across machines.
pub(crate) fn csv_writer<W: std::io::Write>(out: W) -> csv::Writer<W> {
    csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(out)
}

/// The text a [`csv_writer`] into memory holds. Writing to memory cannot fail, and every
/// field is UTF-8.
pub(crate) fn csv_text(w: csv::Writer<Vec<u8>>) -> String {
    let bytes = w.into_inner().expect("writing to memory cannot fail");
    String::from_utf8(bytes).expect("every field is UTF-8")
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}
