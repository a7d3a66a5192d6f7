//! The files of a run directory, and directories written whole ([`crate::outdir`]).
//!
//! A run directory is built under a temporary sibling and swapped into place, so an
//! interrupted run leaves the previous directory or the new one, never a mixture;
//! `manifest.json` is written last and marks a complete run directory.

use crate::config::Loaded;
pub use crate::outdir::{Existing, OutDirError};
use crate::run::RunResult;
use crate::timeseries::timeseries_csvs;
use preyswarm_robot::CYCLES_PER_S;
use serde_json::json;
use std::io::Write;
use std::path::Path;

/// The files of every run directory, in the order they are written ([`TRAJECTORY_FILE`]
/// comes before `manifest.json` in a recorded run's: [`run_files`]).
pub const RUN_FILES: [&str; 6] =
    ["events.csv", "timeseries.csv", "robot_timeseries.csv", "robot_summary.csv", "summary.json", "manifest.json"];

/// The recording a run made with `--record` adds to its directory, for `preyswarm view
/// --replay` (its layout: [`crate::record`]).
pub const TRAJECTORY_FILE: &str = "trajectory.bin";

/// The files of a run directory, in the order they are written: [`RUN_FILES`], with
/// [`TRAJECTORY_FILE`] before `manifest.json` if the run was `recorded`.
pub fn run_files(recorded: bool) -> Vec<&'static str> {
    let (manifest, data) = RUN_FILES.split_last().expect("RUN_FILES ends with manifest.json");
    data.iter().copied().chain(recorded.then_some(TRAJECTORY_FILE)).chain([*manifest]).collect()
}

/// Robots above which `summary.json` holds no `robots` array: each robot's figures are
/// then in `robot_summary.csv` alone (a million robots' records in JSON are over a
/// gigabyte, and take longer to write than the run to simulate).
pub const SUMMARY_ROBOTS_LIMIT: usize = 10_000;

/// Whether `summary.json` holds each robot's record: up to [`SUMMARY_ROBOTS_LIMIT`] robots.
pub fn summary_holds_robots(result: &RunResult) -> bool {
    result.robots.len() <= SUMMARY_ROBOTS_LIMIT
}

/// The columns of `robot_summary.csv`, one row per robot.
pub const ROBOT_SUMMARY_COLUMNS: [&str; 29] = [
    "robot",
    "pool_id",
    "final_state",
    "final_p_leave",
    "reached_p_min_s",
    "exits",
    "retrievals",
    "timeouts",
    "duty_time_s",
    "log_dropped",
    "distance_m",
    "upload_whole",
    "upload_lost_reason",
    "upload_packets",
    "upload_packets_sent",
    "upload_time_s",
    "upload_robot_delivered",
    "b_t",
    "p_t",
    "n_t",
    "front_sd",
    "back_sd",
    "front_gain",
    "front_offset",
    "front_noise",
    "back_gain",
    "back_noise",
    "speed",
    "grip_loss",
];

/// `robot_summary.csv` ([`write_robot_summary_csv`]) as text.
pub fn robot_summary_csv(result: &RunResult) -> String {
    text_of(|w| write_robot_summary_csv(result, w))
}

/// What `write` writes, as text: writing to memory cannot fail, and every field is UTF-8.
fn text_of(write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> String {
    let mut bytes = Vec::new();
    write(&mut bytes).expect("writing to memory cannot fail");
    String::from_utf8(bytes).expect("every field is UTF-8")
}

/// Writes `robot_summary.csv` to `out` a row at a time: each robot's figures of
/// `summary.json`'s `robots` (all but its upload's header, whose constants are the
/// configuration's), flat, in [`ROBOT_SUMMARY_COLUMNS`]. Each value is the text
/// `summary.json` gives it, and a missing one (JSON's null: a lost log's counts, an upload
/// with the link off) is an empty field, which pandas reads as NaN and R as NA.
pub fn write_robot_summary_csv(result: &RunResult, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = crate::timeseries::csv_writer(out);
    w.write_record(ROBOT_SUMMARY_COLUMNS)?;
    for r in &result.robots {
        let u = r.upload.as_ref();
        let (t, k) = (&r.traits, &r.thresholds);
        let count = |v: Option<u32>| v.map_or(Field::Empty, Field::Int);
        let fields: [Field; ROBOT_SUMMARY_COLUMNS.len()] = [
            Field::Text(&r.name),
            Field::Int(r.pool_id),
            Field::Text(r.final_state),
            Field::Float(r.final_p_leave),
            r.reached_p_min_s.map_or(Field::Empty, Field::Float),
            count(r.exits),
            count(r.retrievals),
            count(r.timeouts),
            r.duty_time_s.map_or(Field::Empty, Field::Float),
            Field::Int(r.log_dropped),
            Field::Float(r.distance_m),
            u.map_or(Field::Empty, |u| Field::Bool(u.whole)),
            u.and_then(|u| u.lost_reason.as_deref()).map_or(Field::Empty, Field::Text),
            count(u.map(|u| u.packets)),
            count(u.map(|u| u.packets_sent)),
            u.map_or(Field::Empty, |u| Field::Float(u.time_s)),
            u.map_or(Field::Empty, |u| Field::Bool(u.robot_delivered)),
            Field::Int(k.b_t.into()),
            Field::Int(k.p_t.into()),
            Field::Int(k.n_t.into()),
            Field::Float(k.front_sd),
            Field::Float(k.back_sd),
            Field::Float(t.front_gain),
            Field::Float(t.front_offset),
            Field::Float(t.front_noise),
            Field::Float(t.back_gain),
            Field::Float(t.back_noise),
            Field::Float(t.speed),
            Field::Float(t.grip_loss),
        ];
        for f in fields {
            f.write(&mut w)?;
        }
        w.write_record(None::<&[u8]>)?;
    }
    w.flush()
}

/// One field of a CSV table that repeats `summary.json`'s figures, written as serde_json
/// writes the value: integers and booleans plainly, a float as the shortest text that
/// reads back as it (JSON's null for one not finite, as for a missing value: empty).
enum Field<'a> {
    Text(&'a str),
    Int(u32),
    Float(f64),
    Bool(bool),
    Empty,
}

impl Field<'_> {
    fn write<W: Write>(self, w: &mut csv::Writer<W>) -> csv::Result<()> {
        match self {
            Field::Text(s) => w.write_field(s),
            Field::Int(v) => w.write_field(itoa::Buffer::new().format(v)),
            Field::Float(v) if v.is_finite() => w.write_field(zmij::Buffer::new().format_finite(v)),
            Field::Bool(b) => w.write_field(if b { "true" } else { "false" }),
            Field::Float(_) | Field::Empty => w.write_field(""),
        }
    }
}

/// `events.csv`: one row per logged event.
pub fn events_csv(result: &RunResult) -> String {
    text_of(|w| write_events_csv(result, w))
}

/// Writes `events.csv` ([`events_csv`]) to `out` row by row, so that a large colony's
/// events need not be held as text.
pub fn write_events_csv(result: &RunResult, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = crate::timeseries::csv_writer(out);
    w.write_record(["time_s", "robot", "event"])?;
    for e in result.events() {
        w.write_record([event_time(e.cycle).as_str(), &result.robots[e.robot].name, e.kind.name()])?;
    }
    w.flush()
}

/// An event's `time_s` in `events.csv`: whole control cycles are tenths of a second, so the
/// time is written exactly.
pub(crate) fn event_time(cycle: u32) -> String {
    format!("{}.{}", cycle / CYCLES_PER_S, cycle % CYCLES_PER_S)
}

/// `summary.json`: totals and per-robot results (those up to [`SUMMARY_ROBOTS_LIMIT`]
/// robots; a larger colony's are in `robot_summary.csv` alone).
pub fn summary_json(result: &RunResult) -> serde_json::Value {
    let mut summary = totals_json(result);
    if summary_holds_robots(result) {
        summary["robots"] = json!(result.robots);
    }
    summary
}

/// `summary.json` without its `robots`.
fn totals_json(result: &RunResult) -> serde_json::Value {
    json!({
        "seed": result.seed,
        "duration_s": result.duration_s,
        "stopped_because": result.stopped_because.name(),
        "prey_appeared": result.prey_appeared,
        "prey_retrieved": result.prey_retrieved,
        "prey_vanished": result.prey_vanished,
        "retrievals_logged": result.retrievals(),
        "logs_lost": result.logs_lost(),
        "duty_time_s": result.duty_time_s,
        "nu": result.nu(),
        "first_grasp_s": result.first_grasp_s,
        "active_s": preyswarm_robot::seconds(result.activity.active),
        "blocked_s": preyswarm_robot::seconds(result.activity.blocked),
        "circling_s": preyswarm_robot::seconds(result.activity.circling),
    })
}

/// Writes `summary.json` (the bytes [`summary_json`] pretty-printed gives) to `out`, one
/// robot's record at a time: a million robots' records are never one JSON tree in memory.
pub fn write_summary_json(result: &RunResult, out: &mut dyn Write) -> std::io::Result<()> {
    /// The totals with `robots` among them if given, in the key order of a JSON object
    /// (sorted).
    struct Summary<'a>(serde_json::Map<String, serde_json::Value>, Option<&'a [crate::run::RobotRecord]>);
    /// A robot's record, made a JSON value as it is written (so that its keys sort as they
    /// do in [`summary_json`]).
    struct Robot<'a>(&'a crate::run::RobotRecord);
    impl serde::Serialize for Robot<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::Error as _;
            serde::Serialize::serialize(&serde_json::to_value(self.0).map_err(S::Error::custom)?, s)
        }
    }
    struct Robots<'a>(&'a [crate::run::RobotRecord]);
    impl serde::Serialize for Robots<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(self.0.iter().map(Robot))
        }
    }
    impl serde::Serialize for Summary<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::SerializeMap as _;
            let mut map = s.serialize_map(Some(self.0.len() + usize::from(self.1.is_some())))?;
            let mut robots = self.1.map(Robots);
            for (k, v) in &self.0 {
                if k.as_str() > "robots"
                    && let Some(r) = robots.take()
                {
                    map.serialize_entry("robots", &r)?;
                }
                map.serialize_entry(k, v)?;
            }
            if let Some(r) = robots {
                map.serialize_entry("robots", &r)?;
            }
            map.end()
        }
    }
    let serde_json::Value::Object(totals) = totals_json(result) else { unreachable!("json! made an object") };
    let robots = summary_holds_robots(result).then_some(&result.robots[..]);
    serde_json::to_writer_pretty(&mut *out, &Summary(totals, robots))?;
    out.write_all(b"\n")
}

/// The FNV-1a hash of `bytes` (64 bits): a short, stable name for a configuration or a
/// plan.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The hash of a resolved configuration, as `manifest.json` records it and default run
/// directories are named: the first 8 hexadecimal digits of [`fnv1a`] of its TOML.
pub fn config_hash(loaded: &Loaded) -> String {
    format!("{:016x}", fnv1a(loaded.config.to_toml().as_bytes()))[..8].to_string()
}

/// `manifest.json`: what produced the directory, and its files ([`run_files`], with the
/// recording if the run was `recorded`).
pub fn manifest_json(loaded: &Loaded, seed: u64, recorded: bool) -> serde_json::Value {
    json!({
        "provenance": crate::provenance::block(),
        "seed": seed,
        "config_hash": config_hash(loaded),
        "source": loaded.source,
        "overrides": loaded.overrides,
        "config": loaded.config,
        "files": run_files(recorded),
    })
}

fn pretty(v: &serde_json::Value) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(v).expect("JSON values always serialise");
    s.push('\n');
    s.into_bytes()
}

/// Writes the directory `dir` whole from files given by their paths relative to it (with
/// `/` separators), `manifest.json` last ([`crate::outdir::write_dir`]).
pub fn write_files<'a>(
    dir: &Path,
    existing: Existing<'_>,
    files: impl IntoIterator<Item = (&'a str, &'a [u8])>,
) -> Result<(), OutDirError> {
    crate::outdir::write_dir(dir, existing, files)
}

/// Writes a whole run directory (with `trajectory.bin` when the run was recorded).
pub fn write_run(dir: &Path, existing: Existing<'_>, loaded: &Loaded, result: &RunResult) -> Result<(), OutDirError> {
    // Rows made without the per-robot series carry no P_l: no robot gets a column.
    let per_robot = result.timeseries.first().is_none_or(|r| r.p_leave.len() == result.robots.len());
    let names = result.robots.iter().take_while(|_| per_robot).map(|r| r.name.as_str());
    let (wide, long) = timeseries_csvs(&result.timeseries, names);
    let staging = crate::outdir::Staging::begin(dir, existing)?;
    staging.write([(RUN_FILES[1], wide.as_bytes()), (RUN_FILES[2], long.as_bytes())])?;
    finish_run(staging, loaded, result)
}

/// Writes the rest of a run directory whose time series are in place: `events.csv`,
/// `robot_summary.csv` and `summary.json` streamed from the result, `trajectory.bin` when
/// the run was recorded, `manifest.json` last; then swaps it into place.
fn finish_run(staging: crate::outdir::Staging, loaded: &Loaded, result: &RunResult) -> Result<(), OutDirError> {
    staging.stream(RUN_FILES[0], &mut |w| write_events_csv(result, w))?;
    staging.stream(RUN_FILES[3], &mut |w| write_robot_summary_csv(result, w))?;
    staging.stream(RUN_FILES[4], &mut |w| write_summary_json(result, w))?;
    if let Some(t) = &result.trajectory {
        staging.write([(TRAJECTORY_FILE, t.as_slice())])?;
    }
    let manifest = manifest_json(loaded, result.seed, result.trajectory.is_some());
    staging.write([(RUN_FILES[5], pretty(&manifest).as_slice())])?;
    staging.commit()
}

/// Why [`run_into`] failed: the run itself, or its directory.
#[derive(Debug)]
pub enum RunIntoError {
    /// The run could not start.
    Run(crate::step::RunError),
    /// The directory could not be written.
    Out(OutDirError),
}

impl std::fmt::Display for RunIntoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunIntoError::Run(e) => e.fmt(f),
            RunIntoError::Out(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for RunIntoError {}

/// Runs `loaded` with `seed` straight into the run directory `dir`, built whole as
/// [`write_run`] builds it, but with the time series streamed to disk as the run makes
/// it: memory does not grow with the run's length. The rows go to a scratch file in the
/// unfinished directory, and once the logs have reached the base, into `timeseries.csv`
/// with their retrievals and duty time. The result's [`RunResult::timeseries`] is empty.
/// With `progress`, a terminal shows the simulated time, then the rows written
/// ([`crate::progress`]).
pub fn run_into(
    dir: &Path,
    existing: Existing<'_>,
    loaded: &Loaded,
    seed: u64,
    options: crate::RunOptions,
    progress: bool,
) -> Result<RunResult, RunIntoError> {
    use crate::progress::Progress;
    use crate::timeseries::{TimeseriesWriter, read_row, write_row};
    use std::io::{BufReader, BufWriter, Write as _};
    let staging = crate::outdir::Staging::begin(dir, existing).map_err(RunIntoError::Out)?;
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e| RunIntoError::Out(OutDirError::Io(p, e))
    };
    let scratch = staging.path().join(".timeseries.rows");
    let mut rows = BufWriter::new(std::fs::File::create(&scratch).map_err(io(&scratch))?);
    let mut failed: Option<std::io::Error> = None;
    let duration = loaded.config.run.duration.ceil() as u64;
    let bar = Progress::counted("run", duration, "simulated s", !progress);
    let result = crate::run::run_streaming(&loaded.config, seed, options, &mut |row| {
        if row.time_s % 64 == 0 {
            bar.set(row.time_s as u64);
        }
        if failed.is_none()
            && let Err(e) = write_row(&row, &mut rows)
        {
            failed = Some(e);
        }
    })
    .map_err(RunIntoError::Run)?;
    bar.set(result.duration_s.round() as u64);
    bar.finish();
    if let Some(e) = failed {
        return Err(io(&scratch)(e));
    }
    rows.flush().map_err(io(&scratch))?;
    drop(rows);
    let path = staging.path().join(RUN_FILES[1]);
    let wide = std::fs::File::create(&path).map_err(io(&path))?;
    let long_path = staging.path().join(RUN_FILES[2]);
    let long = std::fs::File::create(&long_path).map_err(io(&long_path))?;
    // A write error names the directory: the row goes to both files at once.
    let dir = staging.path().to_path_buf();
    let names = result.robots.iter().take_while(|_| options.robot_series).map(|r| r.name.as_str());
    let mut out = TimeseriesWriter::new(BufWriter::new(wide), BufWriter::new(long), names).map_err(io(&dir))?;
    let mut input = BufReader::new(std::fs::File::open(&scratch).map_err(io(&scratch))?);
    let mut fill = crate::run::RowFiller::new(&result);
    let rows_bar = Progress::counted("write", result.duration_s.floor() as u64 + 1, "rows", !progress);
    let per_robot = if options.robot_series { result.robots.len() } else { 0 };
    while let Some(mut row) = read_row(&mut input, per_robot).map_err(io(&scratch))? {
        fill.fill(&mut row);
        out.row(&row).map_err(io(&dir))?;
        if row.time_s % 1024 == 0 {
            rows_bar.set(row.time_s as u64 + 1);
        }
    }
    rows_bar.finish();
    let (wide, long) = out.finish().map_err(io(&dir))?;
    for (w, p) in [(wide, &path), (long, &long_path)] {
        w.into_inner().map_err(|e| e.into_error()).and_then(|f| f.sync_all()).map_err(io(p))?;
    }
    std::fs::remove_file(&scratch).map_err(io(&scratch))?;
    finish_run(staging, loaded, &result).map_err(RunIntoError::Out)?;
    Ok(result)
}

/// The test a default-named run directory passes to be replaced: its manifest records the
/// same configuration (by hash) and seed.
pub fn same_run(loaded: &Loaded, seed: u64) -> impl Fn(&serde_json::Value) -> bool {
    let hash = config_hash(loaded);
    move |m| m["config_hash"].as_str() == Some(hash.as_str()) && m["seed"].as_u64() == Some(seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_field_is_the_text_serde_json_gives_the_value() {
        let json = |v: serde_json::Value| serde_json::to_string(&v).unwrap();
        // The field's text in a row, as it is written among others.
        let text = |f: Field| {
            let mut w = crate::timeseries::csv_writer(Vec::new());
            f.write(&mut w).unwrap();
            w.write_record(["next"]).unwrap();
            let row = String::from_utf8(w.into_inner().unwrap()).unwrap();
            row.strip_suffix(",next\n").unwrap().to_string()
        };
        // Floats whose shortest text is not what `{}` prints, and others.
        for v in [8.0, 0.0, -0.0, 1e-7, 1.5e300, 0.1 + 0.2, -0.8344573079463373, 3.48, f64::MIN_POSITIVE] {
            assert_eq!(text(Field::Float(v)), json(v.into()), "{v:?}");
            assert_eq!(text(Field::Float(v)).parse::<f64>().unwrap().to_bits(), v.to_bits(), "{v:?}");
        }
        // JSON has no NaN or infinity: null, an empty field.
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!((json(v.into()).as_str(), text(Field::Float(v)).as_str()), ("null", ""));
        }
        for v in [0u32, 7, u32::MAX] {
            assert_eq!(text(Field::Int(v)), json(v.into()));
        }
        assert_eq!((text(Field::Bool(true)), text(Field::Bool(false))), (json(true.into()), json(false.into())));
        // Text a CSV reader gets back whole, commas and quotes included.
        let reason = "upload incomplete after 3 packets (before the record count), \"lost\"";
        let row = text(Field::Text(reason));
        let mut r = csv::ReaderBuilder::new().has_headers(false).from_reader(row.as_bytes());
        assert_eq!(&r.records().next().unwrap().unwrap()[0], reason);
        assert_eq!(text(Field::Empty), "");
    }
}
