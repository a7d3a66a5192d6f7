//! Event logs as the analyses take them, whatever produced them.
//!
//! A run is a directory with `events.csv` (`time_s,robot,event`, one row per logged event;
//! see the README) and, optionally, the `manifest.json`, `summary.json` and
//! `timeseries.csv` preyswarm writes beside it: the manifest gives the run's length and
//! leaving rule, the summary the robots that took part and those whose logs were lost,
//! the time series the prey in the arena. Runs simulated in this process are turned into
//! the same form with [`RunLogs::from_result`].

use preyswarm_robot::leaving::{LeavingParams, replay};
use preyswarm_robot::uplink::UploadHeader;
use preyswarm_robot::{CYCLES_PER_S, ControllerParams, Event, EventKind, cycles};
use preyswarm_sim::RunResult;
use preyswarm_sim::config::MAX_DURATION_S;
use preyswarm_world::Traits;
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::Path;

/// One robot's log.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotLog {
    /// The robot's name (`Mind3`).
    pub name: String,
    /// Its events in time order.
    pub events: Vec<Event>,
    /// The leaving rule and constants its P_l is replayed with: those its upload's header
    /// carried (as f32) when the header is known, else the run's.
    pub leaving: LeavingParams,
    /// The robot's T_L in control cycles, which some rules weigh trips by: its header's,
    /// else the run's.
    pub t_l_cycles: u32,
}

/// The thesis's T_L in control cycles, for logs that do not say theirs.
fn default_t_l() -> u32 {
    cycles(ControllerParams::default().t_l)
}

impl RobotLog {
    /// A log under the thesis's rule and T_L, until the run's or the robot's own is known.
    pub fn new(name: &str, events: Vec<Event>) -> RobotLog {
        RobotLog { name: name.to_string(), events, leaving: LeavingParams::default(), t_l_cycles: default_t_l() }
    }
}

/// One run's logs and what the experimenter recorded beside them.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLogs {
    /// Where the run came from.
    pub label: String,
    /// Length of the run, in seconds.
    pub duration_s: f64,
    /// The robots whose logs are here.
    pub robots: Vec<RobotLog>,
    /// Robots that took part but whose logs were lost.
    pub lost: Vec<String>,
    /// The run's leaving rule as its manifest states it (the thesis's VDR if it does not):
    /// the rule of a robot whose header is not known, and the scale of the figures.
    pub leaving: LeavingParams,
    /// Prey lying in the arena at each whole second, if recorded.
    pub prey_in_arena: Option<Vec<u32>>,
    /// Prey that appeared during the run, if recorded.
    pub prey_appeared: Option<u32>,
    /// When a gripper first closed on a prey, if recorded.
    pub first_grasp_s: Option<f64>,
}

/// A log that cannot be read, with where and why.
#[derive(Clone, Debug, PartialEq)]
pub struct LogError {
    /// The file.
    pub file: String,
    /// The line (1-based), if the problem is on one.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{l}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for LogError {}

impl LogError {
    /// `file` could not be read, for the reason `e`.
    pub(crate) fn unreadable(file: &str, e: &std::io::Error) -> LogError {
        LogError { file: file.to_string(), line: None, message: format!("cannot read: {e}") }
    }
}

/// The texts of a run directory's files, as [`RunLogs::from_texts`] reads them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunTexts {
    /// `events.csv`, the robots' logs.
    pub events: String,
    /// `manifest.json`, if there is one.
    pub manifest: Option<String>,
    /// `summary.json`, if there is one.
    pub summary: Option<String>,
    /// `timeseries.csv`, if there is one.
    pub timeseries: Option<String>,
    /// `robot_summary.csv`, if there is one: the robots that took part, where `summary.json`
    /// does not list them (above 10,000 robots).
    pub robot_summary: Option<String>,
}

/// A run directory's files besides `events.csv` and `robot_summary.csv`, as text where
/// there are.
struct Others<'a> {
    manifest: Option<&'a str>,
    summary: Option<&'a str>,
    timeseries: Option<&'a str>,
}

impl RunLogs {
    /// The logs of a run simulated here (those that reached the base), as
    /// [`RunLogs::read_dir`] reads them from its run directory.
    pub fn from_result(result: &RunResult, label: &str) -> RunLogs {
        let robots = result
            .robots
            .iter()
            .filter_map(|r| {
                let leaving = r.header.map_or(result.config.leaving, |h| h.leaving());
                let t_l_cycles = r.header.map_or(cycles(result.config.controller.t_l), |h| h.t_l_cycles);
                r.log.as_ref().map(|log| RobotLog { name: r.name.clone(), events: log.clone(), leaving, t_l_cycles })
            })
            .collect();
        RunLogs {
            label: label.to_string(),
            duration_s: result.duration_s,
            robots,
            lost: result.logs_lost().iter().map(|s| s.to_string()).collect(),
            leaving: result.config.leaving,
            prey_in_arena: (!result.timeseries.is_empty())
                .then(|| result.timeseries.iter().map(|r| r.prey_in_arena).collect()),
            prey_appeared: Some(result.prey_appeared),
            first_grasp_s: result.first_grasp_s,
        }
    }

    /// The logs of a run of `duration_s` seconds and nothing else recorded beside them:
    /// no robot lost, the thesis's VDR, no prey counts.
    pub fn from_events(robots: Vec<RobotLog>, duration_s: f64) -> RunLogs {
        RunLogs {
            label: "events".into(),
            duration_s,
            robots,
            lost: Vec::new(),
            leaving: LeavingParams::default(),
            prey_in_arena: None,
            prey_appeared: None,
            first_grasp_s: None,
        }
    }

    /// Reads a run directory: preyswarm's (complete: its `manifest.json`, written last, is
    /// there) or one with only an `events.csv` from elsewhere.
    pub fn read_dir(dir: &Path) -> Result<RunLogs, LogError> {
        let ours = ["summary.json", "timeseries.csv", "trajectory.bin"].iter().any(|f| dir.join(f).exists());
        if ours && !dir.join("manifest.json").exists() {
            return Err(LogError {
                file: dir.display().to_string(),
                line: None,
                message: "an incomplete run directory (no manifest.json, which preyswarm writes last): run it again"
                    .into(),
            });
        }
        // events.csv and robot_summary.csv, which a large colony's long run makes hundreds
        // of megabytes, are read a row at a time.
        let file = dir.join("events.csv").display().to_string();
        let cannot_read = |e: std::io::Error| LogError::unreadable(&file, &e);
        let events = std::fs::File::open(dir.join("events.csv")).map_err(cannot_read)?;
        if events.metadata().map_err(cannot_read)?.is_dir() {
            return Err(cannot_read(std::io::ErrorKind::IsADirectory.into()));
        }
        let robots = parse_events_from(events, &file)?;
        let optional = |name: &str| std::fs::read_to_string(dir.join(name)).ok();
        let (manifest, summary, timeseries) =
            (optional("manifest.json"), optional("summary.json"), optional("timeseries.csv"));
        let others =
            Others { manifest: manifest.as_deref(), summary: summary.as_deref(), timeseries: timeseries.as_deref() };
        let robot_summary = || {
            let f = std::fs::File::open(dir.join("robot_summary.csv")).ok()?;
            f.metadata().is_ok_and(|m| m.is_file()).then_some(f)
        };
        RunLogs::from_parsed(dir, robots, others, robot_summary)
    }

    /// A run from the texts of its files, as [`RunLogs::read_dir`] reads them from `dir`
    /// (which names the files in errors). Every file is checked: the events' times and
    /// names, the manifest's leaving constants, the summary's counts and lost logs
    /// against the events, and the duration against the last event.
    pub fn from_texts(dir: &Path, texts: &RunTexts) -> Result<RunLogs, LogError> {
        let robots = parse_events(&texts.events, &dir.join("events.csv").display().to_string())?;
        let others = Others {
            manifest: texts.manifest.as_deref(),
            summary: texts.summary.as_deref(),
            timeseries: texts.timeseries.as_deref(),
        };
        RunLogs::from_parsed(dir, robots, others, || texts.robot_summary.as_deref().map(str::as_bytes))
    }

    /// [`RunLogs::from_texts`] with `events.csv` parsed already (its `robots`), and
    /// `robot_summary.csv` opened only where `summary.json` does not list the robots.
    fn from_parsed<R: std::io::Read>(
        dir: &Path,
        mut robots: Vec<RobotLog>,
        texts: Others<'_>,
        robot_summary: impl FnOnce() -> Option<R>,
    ) -> Result<RunLogs, LogError> {
        let mut duration_s = None;
        let mut leaving = LeavingParams::default();
        let mut t_l_cycles = default_t_l();
        if let Some(m) = texts.manifest {
            let file = dir.join("manifest.json").display().to_string();
            let v: serde_json::Value = serde_json::from_str(m).map_err(|e| LogError {
                file: file.clone(),
                line: Some(e.line()),
                message: e.to_string(),
            })?;
            if let Some(d) = v.pointer("/config/run/duration").and_then(|d| d.as_f64()) {
                duration_s = Some(d);
            }
            if let Some(l) = v.pointer("/config/leaving") {
                leaving = serde_json::from_value(l.clone()).map_err(|e| LogError {
                    file: file.clone(),
                    line: None,
                    message: format!("config.leaving: {e}"),
                })?;
                checked_leaving(&leaving, "config.leaving", &file)?;
            }
            if let Some(t) = v.pointer("/config/controller/t_l").and_then(|d| d.as_f64()) {
                if !(t > 0.0 && t <= MAX_DURATION_S) {
                    return Err(LogError {
                        file,
                        line: None,
                        message: format!("config.controller.t_l = {t} must be above 0 and at most {MAX_DURATION_S} s"),
                    });
                }
                t_l_cycles = cycles(t);
            }
        }
        for r in &mut robots {
            r.leaving = leaving;
            r.t_l_cycles = t_l_cycles;
        }
        let mut lost = Vec::new();
        // A robot that took part, before its name and own constants are known.
        let template = RobotLog { leaving, t_l_cycles, ..RobotLog::new("", Vec::new()) };
        // Whether summary.json lists the robots that took part.
        let mut listed = false;
        let mut prey_appeared = None;
        let mut first_grasp_s = None;
        if let Some(s) = texts.summary {
            let file = dir.join("summary.json").display().to_string();
            let v: serde_json::Value = serde_json::from_str(s).map_err(|e| LogError {
                file: file.clone(),
                line: Some(e.line()),
                message: e.to_string(),
            })?;
            if let Some(d) = v["duration_s"].as_f64() {
                duration_s = Some(d);
            }
            lost = v["logs_lost"]
                .as_array()
                .map(|a| a.iter().filter_map(|x| x.as_str().map(String::from)).collect())
                .unwrap_or_default();
            prey_appeared = match &v["prey_appeared"] {
                serde_json::Value::Null => None,
                x => Some(x.as_u64().and_then(|n| u32::try_from(n).ok()).ok_or_else(|| LogError {
                    file: file.clone(),
                    line: None,
                    message: format!("prey_appeared = {x} is not a count (a whole number up to {})", u32::MAX),
                })?),
            };
            first_grasp_s = v["first_grasp_s"].as_f64();
            listed = lists_robots(&v);
            let listed_robots = v["robots"].as_array().map(Vec::as_slice).unwrap_or_default();
            let name = |r: &serde_json::Value| r["name"].as_str().map(str::to_string);
            // Robots that took part but logged nothing still count as attending.
            attend(&mut robots, listed_robots.iter().filter_map(name).collect(), &lost, &template);
            let place: HashMap<&str, usize> = robots.iter().enumerate().map(|(k, r)| (r.name.as_str(), k)).collect();
            let mut headers = Vec::new();
            for r in listed_robots {
                // Each robot's own constants, where its upload's header is recorded.
                let (Some(name), Some(h)) = (r["name"].as_str(), r.get("header")) else { continue };
                let header: UploadHeader = serde_json::from_value(h.clone()).map_err(|e| LogError {
                    file: file.clone(),
                    line: None,
                    message: format!("robots[].header of {name}: {e}"),
                })?;
                checked_leaving(&header.leaving(), &format!("robots[].header of {name}"), &file)?;
                headers.extend(place.get(name).map(|&k| (k, header)));
            }
            for (k, header) in headers {
                robots[k].leaving = header.leaving();
                robots[k].t_l_cycles = header.t_l_cycles;
            }
        }
        // Where summary.json does not list them (a colony above 10,000 robots), the robots
        // that took part are robot_summary.csv's rows: those that logged nothing attend too.
        if !listed && let Some(table) = robot_summary() {
            let file = dir.join("robot_summary.csv").display().to_string();
            attend(&mut robots, table_robots(table, &file)?, &lost, &template);
        }
        // A robot named lost whose log is here contradicts itself.
        let logged: HashSet<&str> = robots.iter().filter(|r| !r.events.is_empty()).map(|r| r.name.as_str()).collect();
        if let Some(name) = lost.iter().find(|l| logged.contains(l.as_str())) {
            return Err(LogError {
                file: dir.join("summary.json").display().to_string(),
                line: None,
                message: format!("logs_lost names {name}, but events.csv has its events"),
            });
        }
        let prey_in_arena = match texts.timeseries {
            Some(t) => prey_column(t, &dir.join("timeseries.csv").display().to_string())?,
            None => None,
        };
        let last_event = robots.iter().flat_map(|r| r.events.last()).map(|e| e.time_s()).fold(0.0, f64::max);
        robots.sort_by_key(|r| natural(&r.name));
        let duration_s = duration_s.unwrap_or(last_event.ceil());
        if !(duration_s > 0.0 && duration_s <= MAX_DURATION_S && duration_s >= last_event) {
            return Err(LogError {
                file: dir.display().to_string(),
                line: None,
                message: format!(
                    "the run's duration {duration_s} s must be above 0, at most {MAX_DURATION_S} s and not before its last event ({last_event} s)"
                ),
            });
        }
        Ok(RunLogs {
            label: dir.display().to_string(),
            duration_s,
            robots,
            lost,
            leaving,
            prey_in_arena,
            prey_appeared,
            first_grasp_s,
        })
    }

    /// The robot's P_l at each event, replayed from its log with its own rule and
    /// constants ([`RobotLog::leaving`]): (cycle from which it holds, P_l), starting with
    /// (0, P_init).
    pub fn replay_p_leave(&self, log: &RobotLog) -> Vec<(u32, f64)> {
        replay(log.leaving.build(), &log.events, log.t_l_cycles)
    }

    /// The run's length in control cycles.
    pub fn duration_cycles(&self) -> u32 {
        (self.duration_s * CYCLES_PER_S as f64).round() as u32
    }
}

/// P_l at `cycle` from a replay.
pub fn p_at(replay: &[(u32, f64)], cycle: u32) -> f64 {
    replay.iter().take_while(|(c, _)| *c <= cycle).last().map_or(replay[0].1, |x| x.1)
}

/// Sort key that puts Mind2 before Mind10: the name's stem and its trailing number.
pub fn natural(name: &str) -> (String, u64) {
    let digits: String =
        name.chars().rev().take_while(|c| c.is_ascii_digit()).collect::<Vec<_>>().into_iter().rev().collect();
    let stem = name[..name.len() - digits.len()].to_string();
    (stem, digits.parse().unwrap_or(0))
}

/// One E0 trial as the experimenter recorded it.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// The robot that searched (empty if not recorded).
    pub robot: String,
    /// The time to find the prey, or, if it was not found, when the trial ended, in seconds.
    pub time_s: f64,
    /// Whether the robot found the prey (otherwise the trial is censored at `time_s`).
    pub found: bool,
}

/// Parses a file of E0 trials: a CSV with a header naming at least the columns `time_s`
/// (the time to find, or when the trial ended unfound) and `found` (`true`/`false`, `1`/`0`,
/// `yes`/`no`), and optionally `robot`; other columns (a trial number, notes) are ignored.
pub fn parse_trials(text: &str, file: &str) -> Result<Vec<Trial>, LogError> {
    let err = |line: usize, message: String| LogError { file: file.to_string(), line: Some(line), message };
    let (cols, rows) = csv_rows(text, file)?;
    if cols.is_empty() {
        return Err(err(1, "empty file: expected a header with time_s and found".into()));
    }
    let col = |name: &str| cols.iter().position(|c| c == name);
    let (Some(t_col), Some(f_col)) = (col("time_s"), col("found")) else {
        return Err(err(1, format!("the header `{}` must name the columns time_s and found", cols.join(","))));
    };
    let r_col = col("robot");
    let mut out = Vec::new();
    for (n, cells) in rows {
        if cells.len() != cols.len() {
            return Err(err(n, format!("expected {} fields, found {}", cols.len(), cells.len())));
        }
        let time_s: f64 =
            cells[t_col].parse().map_err(|_| err(n, format!("time `{}` is not a number", cells[t_col])))?;
        if !time_s.is_finite() || !(0.0..=MAX_DURATION_S).contains(&time_s) {
            return Err(err(n, format!("time {time_s} is outside [0, {MAX_DURATION_S}] s")));
        }
        let found = match cells[f_col].to_ascii_lowercase().as_str() {
            "true" | "1" | "yes" => true,
            "false" | "0" | "no" => false,
            other => return Err(err(n, format!("found `{other}`: expected true or false"))),
        };
        let robot = r_col.map(|k| cells[k].clone()).unwrap_or_default();
        out.push(Trial { robot, time_s, found });
    }
    Ok(out)
}

/// One row of a CSV file: its line number and its cells.
pub type CsvRow = (usize, Vec<String>);

/// A CSV text as the `csv` crate reads it, the way a spreadsheet may have saved it
/// (quoted fields, CRLF line ends, a byte-order mark): the header's cells and each
/// non-blank row's cells, trimmed, with the row's line number.
pub fn csv_rows(text: &str, file: &str) -> Result<(Vec<String>, Vec<CsvRow>), LogError> {
    let (mut header, mut rows) = (Vec::new(), Vec::new());
    let cells = |rec: &csv::StringRecord| rec.iter().map(str::to_string).collect();
    csv_each(
        text.as_bytes(),
        file,
        |h| {
            header = cells(h);
            Ok(())
        },
        |line, rec| {
            rows.push((line, cells(rec)));
            Ok(())
        },
    )?;
    Ok((header, rows))
}

/// Reads a CSV as [`csv_rows`] does, one row at a time, without holding its rows: gives
/// its header (the first row whose cells are not all empty, or none if there is no such
/// row) to `header`, then each later row with cells that are not all empty, and its line,
/// to `row`. The first error either returns, or a malformed row's, ends the reading.
fn csv_each(
    mut reader: impl std::io::Read,
    file: &str,
    header: impl FnOnce(&csv::StringRecord) -> Result<(), LogError>,
    mut row: impl FnMut(usize, &csv::StringRecord) -> Result<(), LogError>,
) -> Result<(), LogError> {
    use std::io::Read as _;
    // A spreadsheet's byte-order mark is not part of the first column's name: the first
    // three bytes are looked at (however few each read gives), and put back if not one.
    let mut first = Vec::with_capacity(3);
    (&mut reader).take(3).read_to_end(&mut first).map_err(|e| LogError::unreadable(file, &e))?;
    let kept = if first == "\u{feff}".as_bytes() { &[][..] } else { &first[..] };
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(kept.chain(reader));
    let mut header = Some(header);
    let mut rec = csv::StringRecord::new();
    loop {
        let more = r.read_record(&mut rec).map_err(|e| LogError {
            file: file.to_string(),
            line: e.position().map(|p| p.line() as usize),
            message: format!("not CSV: {e}"),
        })?;
        if !more {
            break;
        }
        if rec.iter().all(str::is_empty) {
            continue;
        }
        match header.take() {
            Some(h) => h(&rec)?,
            None => row(rec.position().map_or(0, |p| p.line() as usize), &rec)?,
        }
    }
    match header {
        Some(h) => h(&csv::StringRecord::new()),
        None => Ok(()),
    }
}

/// Checks leaving constants read from a manifest or a robot's header as a configuration's
/// are checked.
fn checked_leaving(l: &LeavingParams, what: &str, file: &str) -> Result<(), LogError> {
    preyswarm_sim::config::check_section(l, &preyswarm_params::Check::new(what)).map_err(|e| LogError {
        file: file.into(),
        line: None,
        message: e.to_string(),
    })
}

/// Why `name` cannot be a robot's name, if it cannot.
fn bad_name(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("empty robot name")
    } else if name.chars().any(|c| c.is_control()) || name.len() > 64 {
        Some("a robot name must be at most 64 characters, none of them a control character")
    } else {
        None
    }
}

/// Whether a parsed `summary.json` lists the robots that took part (up to 10,000 robots).
fn lists_robots(summary: &serde_json::Value) -> bool {
    summary["robots"].is_array()
}

/// Whether the text of a `summary.json` lists the robots that took part, as it does up to
/// 10,000 robots (its `robots` array; not if it does not parse, which
/// [`RunLogs::from_texts`] then reports).
pub fn summary_lists_robots(text: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(text).is_ok_and(|v| lists_robots(&v))
}

/// Adds to `robots`, as `template` with its name, each of `names` that is neither among
/// them nor `lost`: robots that took part, whether or not they logged anything.
fn attend(robots: &mut Vec<RobotLog>, names: Vec<String>, lost: &[String], template: &RobotLog) {
    let is_lost: HashSet<&str> = lost.iter().map(String::as_str).collect();
    let mut known: HashSet<String> = robots.iter().map(|r| r.name.clone()).collect();
    for name in names {
        if !is_lost.contains(name.as_str()) && known.insert(name.clone()) {
            robots.push(RobotLog { name, ..template.clone() });
        }
    }
}

/// Reads `robot_summary.csv` (`file` in errors) row by row from `table` (its text, or the
/// file itself), never holding it as cells (a million robots' is 246 MB): the positions of
/// the `columns` in its header, then `row(line, robot, record, positions)` for each row, the
/// robot's name checked first.
fn robot_rows(
    table: impl std::io::Read,
    file: &str,
    columns: &[&str],
    mut row: impl FnMut(Option<usize>, &str, &csv::StringRecord, &[usize]) -> Result<(), LogError>,
) -> Result<(), LogError> {
    let err = |line: Option<usize>, message: String| LogError { file: file.to_string(), line, message };
    let not_csv = |e: csv::Error| err(e.position().map(|p| p.line() as usize), format!("not CSV: {e}"));
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(table);
    let header = reader.headers().map_err(not_csv)?.clone();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| err(Some(1), format!("no `{name}` column: expected robot_summary.csv's header")))
    };
    let robot = col("robot")?;
    let cols: Vec<usize> = columns.iter().map(|c| col(c)).collect::<Result<_, _>>()?;
    let mut rec = csv::StringRecord::new();
    while reader.read_record(&mut rec).map_err(not_csv)? {
        let line = rec.position().map(|p| p.line() as usize);
        let name = rec.get(robot).unwrap_or_default();
        if let Some(why) = bad_name(name) {
            return Err(err(line, why.into()));
        }
        row(line, name, &rec, &cols)?;
    }
    Ok(())
}

/// Each robot's traits in `robot_summary.csv` (`table`: its text as bytes, or the file,
/// read as a stream; `file` names it in errors), by name: what `preyswarm view --replay`
/// shows of a robot where `summary.json` does not list the robots (above 10,000).
pub fn robot_traits(table: impl std::io::Read, file: &str) -> Result<HashMap<String, Traits>, LogError> {
    let err = |line: Option<usize>, message: String| LogError { file: file.to_string(), line, message };
    let names = ["front_gain", "front_offset", "front_noise", "back_gain", "back_noise", "speed", "grip_loss"];
    let mut out = HashMap::new();
    robot_rows(table, file, &names, |line, name, rec, cols| {
        let mut v = [0.0; 7];
        for (x, (&c, trait_name)) in v.iter_mut().zip(cols.iter().zip(names)) {
            *x = rec
                .get(c)
                .and_then(|t| t.parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(line, format!("{name}'s {trait_name} is not a number")))?;
        }
        let [front_gain, front_offset, front_noise, back_gain, back_noise, speed, grip_loss] = v;
        let traits = Traits { front_gain, front_offset, front_noise, back_gain, back_noise, speed, grip_loss };
        match out.insert(name.to_string(), traits) {
            Some(_) => Err(err(line, format!("{name} has a second row"))),
            None => Ok(()),
        }
    })?;
    Ok(out)
}

/// The robots of `robot_summary.csv` (its `robot` column), in its order.
fn table_robots(table: impl std::io::Read, file: &str) -> Result<Vec<String>, LogError> {
    let mut out = Vec::new();
    robot_rows(table, file, &[], |_, name, _, _| {
        out.push(name.to_string());
        Ok(())
    })?;
    Ok(out)
}

/// Parses `events.csv`.
pub fn parse_events(text: &str, file: &str) -> Result<Vec<RobotLog>, LogError> {
    parse_events_from(text.as_bytes(), file)
}

/// Parses `events.csv` as [`parse_events`] does, read from `reader` a row at a time: a
/// large colony's long run makes the file hundreds of megabytes, and its rows held as
/// text several times that.
pub fn parse_events_from(reader: impl std::io::Read, file: &str) -> Result<Vec<RobotLog>, LogError> {
    let err = |line: usize, message: String| LogError { file: file.to_string(), line: Some(line), message };
    let header = |h: &csv::StringRecord| match h.iter().collect::<Vec<_>>().join(",").as_str() {
        "time_s,robot,event" => Ok(()),
        "" => Err(err(1, "empty file: expected the header `time_s,robot,event`".into())),
        h => Err(err(1, format!("expected the header `time_s,robot,event`, found `{h}`"))),
    };
    let mut robots: Vec<RobotLog> = Vec::new();
    // Where each robot's log is in `robots`, in the order the robots first appear.
    let mut place: HashMap<String, usize> = HashMap::new();
    csv_each(reader, file, header, |n, f| {
        if f.len() != 3 {
            return Err(err(n, format!("expected 3 fields (time_s,robot,event), found {}", f.len())));
        }
        let t: f64 = f[0].parse().map_err(|_| err(n, format!("time `{}` is not a number", &f[0])))?;
        if !t.is_finite() || !(0.0..=MAX_DURATION_S).contains(&t) {
            return Err(err(n, format!("time {t} is outside [0, {}] s", MAX_DURATION_S)));
        }
        let name = &f[1];
        if let Some(why) = bad_name(name) {
            return Err(err(n, why.into()));
        }
        let kind = EventKind::from_name(&f[2]).ok_or_else(|| {
            err(
                n,
                format!("unknown event `{}`: expected one of {}", &f[2], EventKind::ALL.map(|k| k.name()).join(", ")),
            )
        })?;
        let cycle = (t * CYCLES_PER_S as f64).round() as u32;
        let k = match place.get(name) {
            Some(&k) => k,
            None => {
                robots.push(RobotLog::new(name, Vec::new()));
                place.insert(name.to_string(), robots.len() - 1);
                robots.len() - 1
            }
        };
        let robot = &mut robots[k];
        if robot.events.last().is_some_and(|e| e.cycle > cycle) {
            return Err(err(n, format!("{name}'s events go back in time (to {t} s)")));
        }
        if robot.events.iter().rev().take_while(|e| e.cycle == cycle).any(|e| e.kind == kind) {
            return Err(err(n, format!("a repeated row: {name} logged {} at {t} s already", &f[2])));
        }
        robot.events.push(Event { cycle, kind });
        Ok(())
    })?;
    Ok(robots)
}

/// The `prey_in_arena` column of a time series, if it has one.
fn prey_column(text: &str, file: &str) -> Result<Option<Vec<u32>>, LogError> {
    let (header, rows) = csv_rows(text, file)?;
    let Some(col) = header.iter().position(|h| h == "prey_in_arena") else { return Ok(None) };
    let mut out = Vec::new();
    for (line, cells) in rows {
        let v = cells.get(col).and_then(|x| x.parse().ok()).ok_or_else(|| LogError {
            file: file.to_string(),
            line: Some(line),
            message: "prey_in_arena is not a whole number".into(),
        })?;
        out.push(v);
    }
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_parse_per_robot_and_errors_name_the_line() {
        let t = "time_s,robot,event\n1.0,Mind1,exit\n2.5,Mind2,exit\n230.0,Mind1,timeout\n";
        let r = parse_events(t, "e.csv").unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(
            r[0].events,
            vec![Event { cycle: 10, kind: EventKind::Exit }, Event { cycle: 2300, kind: EventKind::Timeout }]
        );
        let e = parse_events("time_s,robot,event\n1.0,Mind1,left\n", "e.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "e.csv:2: unknown event `left`: expected one of exit, retrieval, timeout, collision, heard_success, heard_failure, overflow"
        );
        let e = parse_events("time_s,robot,event\n1.0,Mind1,exit\nabc,Mind1,exit\n", "e.csv").unwrap_err();
        assert_eq!(e.line, Some(3));
        let e = parse_events("time_s,robot,event\n5.0,Mind1,exit\n4.0,Mind1,timeout\n", "e.csv").unwrap_err();
        assert!(e.to_string().contains("back in time"));
        let e = parse_events("t,r\n", "e.csv").unwrap_err();
        assert!(e.to_string().starts_with("e.csv:1: expected the header"));
        let e = parse_events("time_s,robot,event\n1.0,Mind1\n", "e.csv").unwrap_err();
        assert!(e.to_string().contains("expected 3 fields"));
        let e = parse_events("time_s,robot,event\n-1,Mind1,exit\n", "e.csv").unwrap_err();
        assert!(e.to_string().contains("outside"));
    }

    /// `text` given one byte a read for its first three bytes (a byte-order mark's), then
    /// the rest at once, as a slow pipe may.
    fn trickled(text: &str) -> impl std::io::Read + '_ {
        use std::io::Read as _;
        let b = text.as_bytes();
        let at = |k: usize| k.min(b.len());
        b[..at(1)].chain(&b[at(1)..at(2)]).chain(&b[at(2)..at(3)]).chain(&b[at(3)..])
    }

    #[test]
    fn events_read_a_row_at_a_time_from_any_reader_are_the_events_of_their_text() {
        // A spreadsheet's save: a byte-order mark, CRLF line ends, quotes, spaces, a blank row.
        let text = "\u{feff}time_s,robot,event\r\n0.5,\"Mind1\",exit\r\n\r\n1.0,Mind2,exit\r\n 3.2 ,Mind1,retrieval\r\n4.0,Mind2,timeout\r\n";
        let plain = "time_s,robot,event\n0.5,Mind1,exit\n1.0,Mind2,exit\n3.2,Mind1,retrieval\n4.0,Mind2,timeout\n";
        let whole = parse_events(plain, "e.csv").unwrap();
        assert_eq!(
            whole.iter().map(|r| (r.name.as_str(), r.events.len())).collect::<Vec<_>>(),
            [("Mind1", 2), ("Mind2", 2)]
        );
        assert_eq!(parse_events(text, "e.csv").unwrap(), whole);
        assert_eq!(parse_events_from(trickled(text), "e.csv").unwrap(), whole);
        // The same errors, on the same lines, however the bytes come; a text shorter than
        // a byte-order mark, or only one, is an empty file.
        for bad in [
            "\u{feff}time_s,robot,event\n0.5,Mind1,exit\n0.7,Mind1,fly\n",
            "time,robot\n",
            "",
            "t",
            "\u{feff}",
            "\u{feff}\n\n",
        ] {
            let e = parse_events(bad, "e.csv").unwrap_err();
            assert_eq!(parse_events_from(trickled(bad), "e.csv").unwrap_err(), e, "{bad:?}");
            assert_eq!(parse_events_from(bad.as_bytes(), "e.csv").unwrap_err(), e, "{bad:?}");
        }
        assert_eq!(
            parse_events("time_s,robot,event\n0.5,Mind1,exit\n0.7,Mind1,fly\n", "e.csv").unwrap_err().line,
            Some(3)
        );
        assert!(parse_events("", "e.csv").unwrap_err().message.starts_with("empty file"));
    }

    #[test]
    fn a_run_directory_read_a_row_at_a_time_is_the_run_its_files_texts_give() {
        let d = std::env::temp_dir().join(format!("preyswarm-logs-streamed-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let events = "\u{feff}time_s,robot,event\r\n1.0,R1,exit\r\n2.0,R2,exit\r\n5.0,R1,retrieval\r\n";
        let table = "robot,pool_id,final_state\nR1,1,rest\nR2,2,rest\nR3,3,rest\nR4,4,rest\n";
        let totals = r#"{"duration_s": 10.0, "logs_lost": ["R3"], "prey_appeared": 0}"#;
        let listed = r#"{"duration_s": 10.0, "logs_lost": [], "robots": [{"name": "R1"}, {"name": "R5"}]}"#;
        let bad_table = "name\nR1\n";
        for (summary, table, names) in [
            (totals, table, Some(vec!["R1", "R2", "R4"])),
            (listed, table, Some(vec!["R1", "R2", "R5"])),
            // Where summary.json lists the robots, robot_summary.csv is not read.
            (listed, bad_table, Some(vec!["R1", "R2", "R5"])),
            (totals, bad_table, None),
        ] {
            std::fs::write(d.join("events.csv"), events).unwrap();
            std::fs::write(d.join("summary.json"), summary).unwrap();
            std::fs::write(d.join("robot_summary.csv"), table).unwrap();
            std::fs::write(d.join("manifest.json"), "{}").unwrap();
            let texts = RunTexts {
                events: events.into(),
                manifest: Some("{}".into()),
                summary: Some(summary.into()),
                robot_summary: Some(table.into()),
                ..Default::default()
            };
            let (streamed, whole) = (RunLogs::read_dir(&d), RunLogs::from_texts(&d, &texts));
            assert_eq!(streamed, whole, "{summary} {table}");
            let got = streamed.as_ref().ok().map(|r| r.robots.iter().map(|r| r.name.as_str()).collect::<Vec<_>>());
            assert_eq!(got, names, "{summary} {table}");
        }
        // A directory in place of events.csv cannot be read.
        std::fs::remove_file(d.join("events.csv")).unwrap();
        std::fs::create_dir(d.join("events.csv")).unwrap();
        let e = RunLogs::read_dir(&d).unwrap_err();
        assert!(e.file.ends_with("events.csv") && e.message.starts_with("cannot read"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn robots_that_took_part_are_robot_summary_csv_s_where_summary_json_lists_none() {
        let events = "time_s,robot,event\n1.0,R1,exit\n2.0,R2,exit\n".to_string();
        let table = "robot,pool_id,final_state\nR1,1,rest\nR2,2,rest\nR3,3,rest\nR4,4,rest\n".to_string();
        let totals = r#"{"duration_s": 10.0, "logs_lost": ["R3"], "prey_appeared": 0}"#.to_string();
        let texts =
            RunTexts { events, summary: Some(totals), robot_summary: Some(table.clone()), ..Default::default() };
        let read = |t: &RunTexts| RunLogs::from_texts(Path::new("run"), t);
        let run = read(&texts).unwrap();
        let names: Vec<&str> = run.robots.iter().map(|r| r.name.as_str()).collect();
        // R4 logged nothing but took part; R3's log was lost.
        assert_eq!(names, ["R1", "R2", "R4"]);
        assert!(run.robots[2].events.is_empty());
        assert_eq!(run.lost, ["R3"]);
        // Where summary.json lists the robots, it alone says who took part.
        let listed = r#"{"duration_s": 10.0, "logs_lost": [], "robots": [{"name": "R1"}, {"name": "R5"}]}"#;
        let run = read(&RunTexts { summary: Some(listed.into()), ..texts.clone() }).unwrap();
        let names: Vec<&str> = run.robots.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["R1", "R2", "R5"]);
        // A table without its robot column, or with an empty name, is refused by line.
        let e = read(&RunTexts { robot_summary: Some("name\nR1\n".into()), ..texts.clone() }).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}:1: no `robot` column: expected robot_summary.csv's header",
                Path::new("run").join("robot_summary.csv").display()
            )
        );
        let e = read(&RunTexts { robot_summary: Some("robot,pool_id\nR1,1\n,2\n".into()), ..texts }).unwrap_err();
        assert!(e.to_string().ends_with("robot_summary.csv:3: empty robot name"), "{e}");
    }

    #[test]
    fn each_robot_s_traits_read_back_from_robot_summary_csv_are_the_run_s() {
        let sets = ["colony.robots=12".to_string(), "colony.members=[]".into(), "run.duration=20".into()];
        let config = preyswarm_sim::Loaded::preset("thesis-efficiency", &sets).unwrap().config;
        let result = preyswarm_sim::run::run(&config, 5, Default::default()).unwrap();
        let table = preyswarm_sim::output::robot_summary_csv(&result);
        let traits = robot_traits(table.as_bytes(), "robot_summary.csv").unwrap();
        assert_eq!(traits.len(), 12);
        for r in &result.robots {
            assert_eq!(traits[&r.name], r.traits, "{}", r.name);
        }
        // A table without a trait's column, or with a trait that is not a number, or a robot
        // twice, is refused, naming the line.
        let header = table.lines().next().unwrap();
        let first = table.lines().nth(1).unwrap();
        let without = table.replacen("grip_loss", "grip", 1);
        assert_eq!(
            robot_traits(without.as_bytes(), "t.csv").unwrap_err().to_string(),
            "t.csv:1: no `grip_loss` column: expected robot_summary.csv's header"
        );
        let bad = format!("{header}\n{}x\n", first);
        let e = robot_traits(bad.as_bytes(), "t.csv").unwrap_err().to_string();
        assert_eq!(e, format!("t.csv:2: {}'s grip_loss is not a number", result.robots[0].name));
        let twice = format!("{header}\n{first}\n{first}\n");
        assert!(robot_traits(twice.as_bytes(), "t.csv").unwrap_err().to_string().starts_with("t.csv:3: "));
    }

    #[test]
    fn p_l_replays_from_the_log_with_the_rule() {
        let logs = RunLogs {
            label: "x".into(),
            duration_s: 100.0,
            robots: vec![],
            lost: vec![],
            leaving: LeavingParams::default(),
            prey_in_arena: None,
            prey_appeared: None,
            first_grasp_s: None,
        };
        let mut log = RobotLog::new(
            "Mind1",
            vec![
                Event { cycle: 10, kind: EventKind::Exit },
                Event { cycle: 500, kind: EventKind::Retrieval },
                Event { cycle: 600, kind: EventKind::Exit },
                Event { cycle: 3000, kind: EventKind::Timeout },
            ],
        );
        let r = logs.replay_p_leave(&log);
        assert_eq!(r.len(), 3);
        assert!((p_at(&r, 499) - 0.033).abs() < 1e-12);
        assert!((p_at(&r, 500) - 0.038).abs() < 1e-12);
        assert!((p_at(&r, 3000) - 0.033).abs() < 1e-12);
        // The robot's own constants, not the run's, drive its replay.
        log.leaving = LeavingParams { delta: 0.01, ..LeavingParams::default() };
        let r = logs.replay_p_leave(&log);
        assert!((p_at(&r, 500) - 0.043).abs() < 1e-12);
        assert!(natural("Mind10") > natural("Mind2"));
    }
}
