//! Configuration: one TOML file states a whole experiment.
//!
//! Every key has a name and a default (the thesis's value where it gives one). A
//! configuration is read from a preset or a file, `--set key.path=value` overrides are
//! applied on top, unknown keys and wrong types are rejected with the key's full path, and
//! every value is checked against its allowed range.

use crate::broadcast::BroadcastParams;
use crate::uplink::UplinkParams;
use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use preyswarm_robot::calibration::CalibrationParams;
use preyswarm_robot::{ControllerParams, LeavingParams};
use preyswarm_world::params::{ArenaParams, BodyParams, CalibrationPoses, FrontSensorParams, LightParams, PreyParams};
use preyswarm_world::{TraitDists, WorldParams};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// The whole experiment.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// How long the run lasts and when it stops.
    pub run: RunParams,
    /// Which robots take part and how they start.
    pub colony: ColonyParams,
    /// The leaving rule (docs/model.md §7.9).
    pub leaving: LeavingParams,
    /// The control program's timings and thresholds (docs/model.md §7.6–§7.8).
    pub controller: ControllerParams,
    /// The arena and nest.
    pub arena: ArenaParams,
    /// The nest light.
    pub light: LightParams,
    /// The prey process.
    pub prey: PreyParams,
    /// The robots' bodies.
    pub body: BodyParams,
    /// The front light sensor model.
    pub front_sensor: FrontSensorParams,
    /// The calibration poses.
    pub calibration: CalibrationPoses,
    /// Distributions of the robots' individual traits.
    pub traits: TraitDists,
    /// The infrared link the logs are uploaded over.
    pub uplink: UplinkParams,
    /// The robots' short-range broadcast in the nest (rules that listen to cues only).
    pub broadcast: BroadcastParams,
}

/// When a run stops.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// After `run.duration` seconds.
    Duration,
    /// When a gripper first closes on a prey (or after `run.duration`).
    PreyFound,
    /// When every scheduled prey has been retrieved (or after `run.duration`).
    AllRetrieved,
}

preyswarm_params::names!(Stop, "stop condition", [
    Duration => "duration",
    PreyFound => "prey-found",
    AllRetrieved => "all-retrieved",
]);

/// The `[run]` section.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunParams {
    /// Length of the run, in seconds (the longest, with another stop condition).
    pub duration: f64,
    /// The stop condition.
    pub stop: Stop,
    /// The seed, when none is given on the command line.
    pub seed: u64,
}

impl Default for RunParams {
    fn default() -> Self {
        RunParams { duration: 2400.0, stop: Stop::Duration, seed: 1 }
    }
}

impl Params for RunParams {
    const PARAMS: &'static [Param] = &[
        Param::new("duration", "s", "length of the run (the longest, with another stop condition)", Provenance::Thesis)
            .above(0.0, MAX_DURATION_S),
        Param::new("stop", "", "when the run stops: duration, prey-found (E0) or all-retrieved", Provenance::Choice),
        Param::new("seed", "", "the seed when none is given on the command line", Provenance::Choice),
    ];

    fn check(&self, _: &Check) -> Result<(), RangeError> {
        Ok(())
    }
}

/// How robots start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// Resting in the nest (the thesis's experiments).
    Rest,
    /// Already searching at time 0 (logged as an exit at 0).
    Search,
}

preyswarm_params::names!(Start, "start", [Rest => "rest", Search => "search"]);

/// The `[colony]` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ColonyParams {
    /// Number of robots.
    pub robots: u32,
    /// Pool numbers of the robots taking part (1 is Mind1); empty means 1..=robots. A
    /// pool robot has the same traits in every run with the same seed.
    pub members: Vec<u32>,
    /// How the robots start.
    pub start: Start,
    /// Robots start spread evenly over the annulus between `start_inner` and
    /// `start_outer` (metres from the nest centre), facing outward.
    pub start_inner: f64,
    /// See `start_inner`; the annulus grows if the robots do not fit.
    pub start_outer: f64,
    /// Seed of the pool's traits: MindK is the same robot in every run, whatever the run's
    /// seed, until this changes. A campaign sets it from its master seed; a calibration
    /// draws a fresh pool per trial and run.
    pub pool_seed: u64,
}

impl Default for ColonyParams {
    fn default() -> Self {
        ColonyParams {
            robots: 4,
            members: Vec::new(),
            start: Start::Rest,
            start_inner: 0.2,
            start_outer: 0.3,
            pool_seed: 1,
        }
    }
}

impl Params for ColonyParams {
    const PARAMS: &'static [Param] = &[
        Param::new("robots", "", "number of robots", Provenance::Thesis).range(1.0, MAX_ROBOTS as f64),
        Param::new("members", "", "pool numbers of the robots taking part (empty: 1 to robots)", Provenance::Choice)
            .range(1.0, u32::MAX as f64),
        Param::new("start", "", "how robots start: rest (in the nest) or search (E0)", Provenance::Thesis),
        Param::new("start_inner", "m", "inner radius of the annulus the robots start spread over", Provenance::Choice)
            .range(0.0, 1000.0),
        Param::new(
            "start_outer",
            "m",
            "outer radius of that annulus (it grows if the robots do not fit)",
            Provenance::Choice,
        )
        .range(0.0, 1000.0),
        Param::new(
            "pool_seed",
            "",
            "seed of the pool's traits: the same robots in every run, whatever its seed, until it changes",
            Provenance::Choice,
        ),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        if !self.members.is_empty() {
            let members = format!("{:?}", self.members);
            if self.members.len() != self.robots as usize {
                return Err(c.fail(
                    "members",
                    members,
                    &format!("must list exactly {} ({}) pool numbers, or be empty", c.key("robots"), self.robots),
                ));
            }
            let mut seen = std::collections::BTreeSet::new();
            if self.members.iter().any(|&m| m == 0 || !seen.insert(m)) {
                return Err(c.fail("members", members, "pool numbers are distinct and start at 1"));
            }
        }
        if self.start_inner > self.start_outer {
            return Err(c.fail(
                "start_inner",
                self.start_inner,
                &format!("must not exceed {} ({})", c.key("start_outer"), self.start_outer),
            ));
        }
        Ok(())
    }
}

/// Where a configuration came from, for messages and the manifest.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The built-in defaults.
    Defaults,
    /// A named preset.
    Preset(String),
    /// A file.
    File(String),
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Defaults => write!(f, "built-in defaults"),
            Source::Preset(n) => write!(f, "preset `{n}`"),
            Source::File(p) => write!(f, "{p}"),
        }
    }
}

/// A configuration that cannot be used, with where and why.
#[derive(Clone, Debug, PartialEq)]
pub enum ConfigError {
    /// The file could not be read.
    Io {
        /// The file.
        file: String,
        /// What the system said.
        message: String,
    },
    /// The text is not valid TOML.
    Syntax {
        /// The file.
        file: String,
        /// What the parser said, with the line and column.
        message: String,
    },
    /// A `--set` argument is not of the form `key.path=value`.
    BadSet {
        /// The argument.
        arg: String,
        /// What is wrong with it.
        message: String,
    },
    /// An unknown key, a wrong type, or an unknown name.
    Key {
        /// The file.
        file: String,
        /// The key's dotted path.
        key: String,
        /// What is wrong, and what is expected.
        message: String,
    },
    /// A value outside its allowed range.
    Range {
        /// The file.
        file: String,
        /// The key's dotted path.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// No preset of that name.
    UnknownPreset(String),
}

/// `text` as an error echoes it: whole if short, else its start and its length, so that a
/// huge key or value never floods the terminal.
pub fn shorten(text: &str) -> std::borrow::Cow<'_, str> {
    const KEEP: usize = 120;
    if text.len() <= 2 * KEEP {
        return text.into();
    }
    let mut end = KEEP;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… ({} bytes in all)", &text[..end], text.len()).into()
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = shorten;
        match self {
            ConfigError::Io { file, message } => write!(f, "{}: cannot read: {}", s(file), s(message)),
            ConfigError::Syntax { file, message } => {
                write!(f, "{}: not valid TOML: {}", s(file), s(message.trim_end()))
            }
            ConfigError::BadSet { arg, message } => write!(f, "--set {}: {}", s(arg), s(message)),
            ConfigError::Key { file, key, message } => write!(f, "{}: key `{}`: {}", s(file), s(key), s(message)),
            ConfigError::Range { file, key, value, allowed } => {
                write!(f, "{}: key `{}` = {} is out of range: {allowed}", s(file), s(key), s(value))
            }
            ConfigError::UnknownPreset(n) => {
                write!(f, "no preset named `{}`; the presets are: {}", s(n), crate::presets::names().join(", "))
            }
        }
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    /// A range error of `file`.
    pub fn range(file: &str, e: RangeError) -> ConfigError {
        ConfigError::Range { file: file.to_string(), key: e.key, value: e.value, allowed: e.allowed }
    }

    /// Key `key` of `file` has `value`, outside what is `allowed`.
    pub fn out_of_range(file: &str, key: &str, value: String, allowed: &str) -> ConfigError {
        ConfigError::Range { file: file.into(), key: key.into(), value, allowed: allowed.into() }
    }
}

/// How [`Config::validate`] checks one section.
type SectionCheck = fn(&Config, &Check) -> Result<(), RangeError>;

/// Every section of the file, in file order: its name, its registry, and its check
/// ([`check_section`]).
const SECTIONS: [(&str, &[Param], SectionCheck); 14] = [
    ("run", RunParams::PARAMS, |c, k| check_section(&c.run, k)),
    ("colony", ColonyParams::PARAMS, |c, k| check_section(&c.colony, k)),
    ("leaving", LeavingParams::PARAMS, |c, k| check_section(&c.leaving, k)),
    ("controller", ControllerParams::PARAMS, |c, k| check_section(&c.controller, k)),
    ("controller.calibration", CalibrationParams::PARAMS, |c, k| check_section(&c.controller.calibration, k)),
    ("arena", ArenaParams::PARAMS, |c, k| check_section(&c.arena, k)),
    ("light", LightParams::PARAMS, |c, k| check_section(&c.light, k)),
    ("prey", PreyParams::PARAMS, |c, k| check_section(&c.prey, k)),
    ("body", BodyParams::PARAMS, |c, k| check_section(&c.body, k)),
    ("front_sensor", FrontSensorParams::PARAMS, |c, k| check_section(&c.front_sensor, k)),
    ("calibration", CalibrationPoses::PARAMS, |c, k| check_section(&c.calibration, k)),
    ("traits", TraitDists::PARAMS, |c, k| check_section(&c.traits, k)),
    ("uplink", UplinkParams::PARAMS, |c, k| check_section(&c.uplink, k)),
    ("broadcast", BroadcastParams::PARAMS, |c, k| check_section(&c.broadcast, k)),
];

/// A configuration whose every value has been checked ([`Config::validate`]): the only
/// kind a run accepts, so a configuration is validated once, where it is made, and never
/// again. It reads as a [`Config`]; to change it, take the [`Config`] out and check the
/// result again.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Checked(Config);

impl Checked {
    /// Checks `config`; `file` names its source in errors.
    pub fn new(config: Config, file: &str) -> Result<Checked, ConfigError> {
        config.validate(file)?;
        Ok(Checked(config))
    }

    /// The configuration, to change and check again.
    pub fn into_inner(self) -> Config {
        self.0
    }
}

impl std::ops::Deref for Checked {
    type Target = Config;
    fn deref(&self) -> &Config {
        &self.0
    }
}

/// A configuration with where it came from and the overrides applied to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    /// The resolved configuration, checked.
    pub config: Checked,
    /// Its source.
    pub source: Source,
    /// The `--set` overrides, as given.
    pub overrides: Vec<String>,
}

/// Parses a `--set` value: one TOML value if it is one (number, boolean, string in quotes,
/// array, inline table), otherwise a bare word as a string. Anything else (a second key
/// after a newline, a table header) is refused, never spliced into the configuration.
fn parse_value(text: &str) -> Result<toml::Value, &'static str> {
    let doc = format!("v = {text}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) if t.len() == 1 => t.remove("v").ok_or("the value must be one TOML value"),
        Ok(_) => Err("the value must be one TOML value, not several lines of keys"),
        Err(_) if text.chars().any(|c| c.is_control()) => {
            Err("the value has a control character (a newline, say): give one TOML value")
        }
        Err(_) if text.starts_with(['[', '{', '"', '\'']) => {
            Err("the value is not valid TOML (a string in quotes, an array or an inline table)")
        }
        Err(_) => Ok(toml::Value::String(text.to_string())),
    }
}

/// The most parts a `--set` key path may have (the deepest key has four).
pub const MAX_KEY_PARTS: usize = 8;

/// Applies one `key.path=value` override to a TOML table.
pub fn apply_set(table: &mut toml::Table, arg: &str) -> Result<(), ConfigError> {
    let bad = |message: &str| ConfigError::BadSet { arg: arg.to_string(), message: message.to_string() };
    let (key, value) = arg.split_once('=').ok_or_else(|| bad("expected key.path=value"))?;
    let key = key.trim();
    if key.split('.').nth(MAX_KEY_PARTS).is_some() {
        return Err(bad(&format!("a key path has at most {MAX_KEY_PARTS} parts")));
    }
    let parts: Vec<&str> = key.split('.').collect();
    if key.is_empty() || parts.iter().any(|p| p.is_empty()) {
        return Err(bad("the key must be a dotted path such as colony.robots"));
    }
    let mut t = table;
    for part in &parts[..parts.len() - 1] {
        let entry = t.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => return Err(bad(&format!("`{part}` is a value, not a section"))),
        };
    }
    let value = parse_value(value.trim()).map_err(bad)?;
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Parses TOML text into `T`, naming `file` in errors (plans and other TOML inputs).
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigError> {
    let table: toml::Table =
        text.parse().map_err(|e: toml::de::Error| ConfigError::Syntax { file: file.into(), message: e.to_string() })?;
    from_table(table, file)
}

/// Deserialises a TOML table into `T`, naming the full key of any unknown key or wrong
/// type in the error.
pub fn from_table<T: serde::de::DeserializeOwned>(table: toml::Table, file: &str) -> Result<T, ConfigError> {
    let value = toml::Value::Table(table);
    serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
        let key = e.path().to_string();
        let message = e.into_inner().to_string();
        // The deserialiser may repeat the path on a line of its own: the key is named already.
        let message = message.lines().next().unwrap_or_default().trim_end().to_string();
        ConfigError::Key { file: file.to_string(), key, message }
    })
}

impl Loaded {
    /// Reads a configuration from TOML text, applies the overrides, and validates it.
    pub fn from_text(text: &str, source: Source, overrides: &[String]) -> Result<Loaded, ConfigError> {
        let file = source.to_string();
        let mut table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Syntax { file: file.clone(), message: e.to_string() })?;
        for s in overrides {
            apply_set(&mut table, s)?;
        }
        let config = Checked::new(from_table(table, &file)?, &file)?;
        Ok(Loaded { config, source, overrides: overrides.to_vec() })
    }

    /// A named preset with overrides.
    pub fn preset(name: &str, overrides: &[String]) -> Result<Loaded, ConfigError> {
        let text = crate::presets::text(name).ok_or_else(|| ConfigError::UnknownPreset(name.to_string()))?;
        Loaded::from_text(text, Source::Preset(name.to_string()), overrides)
    }

    /// A configuration file with overrides.
    pub fn file(path: &Path, overrides: &[String]) -> Result<Loaded, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::Io { file: file.clone(), message: e.to_string() })?;
        Loaded::from_text(&text, Source::File(file), overrides)
    }

    /// A short name for output directories: the preset name or the file's stem.
    pub fn name(&self) -> String {
        match &self.source {
            Source::Defaults => "defaults".to_string(),
            Source::Preset(n) => n.clone(),
            Source::File(p) => {
                Path::new(p).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into())
            }
        }
    }
}

/// Checks a section: every number against its key's bounds in the registry
/// ([`Param::bounds`]), then the section's own checks ([`Params::check`]). A number, each
/// number of a list, and each value a trait's distribution can give (its `value`, `min`,
/// `max`, or `mean` ± 3 `sd`) are checked; `c` names the section.
pub fn check_section<T: Params + Serialize>(section: &T, c: &Check) -> Result<(), RangeError> {
    let table = toml::Table::try_from(section).expect("a section always serialises");
    for p in T::PARAMS {
        let Some(b) = p.bounds else { continue };
        match table.get(p.key) {
            Some(toml::Value::Integer(v)) => p.check(c, *v as f64)?,
            Some(toml::Value::Float(v)) => p.check(c, *v)?,
            Some(toml::Value::Array(vs)) => {
                for v in vs.iter().filter_map(number) {
                    p.check(c, v)?;
                }
            }
            Some(toml::Value::Table(t)) => {
                let c = c.sub(p.key);
                let field = |k: &str| t.get(k).and_then(number);
                for key in ["value", "min", "max", "mean"] {
                    if let Some(v) = field(key) {
                        Param { key, ..*p }.check(&c, v)?;
                    }
                }
                if let (Some(mean), Some(sd)) = (field("mean"), field("sd")) {
                    c.finite("sd", sd)?;
                    if sd < 0.0 || !b.contains(mean - 3.0 * sd) || !b.contains(mean + 3.0 * sd) {
                        let unit = if p.unit.is_empty() { String::new() } else { format!(" {}", p.unit) };
                        let allowed = format!(
                            "must be 0 or more, with mean ± 3 sd (where the normal is cut) within {}{unit}",
                            b.interval()
                        );
                        return Err(c.fail("sd", sd, &allowed));
                    }
                }
            }
            _ => {}
        }
    }
    section.check(c)
}

/// The name of a `[table]` header line.
fn section_name(header: &str) -> String {
    header.trim_start_matches('[').trim_end_matches(']').to_string()
}

/// A TOML number as an `f64`.
fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or(v.as_integer().map(|i| i as f64))
}

/// The value at a dotted `key` of a TOML table, if it is there.
fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = table.get(parts.next()?)?;
    for part in parts {
        v = v.as_table()?.get(part)?;
    }
    Some(v)
}

pub use preyswarm_robot::MAX_DURATION_S;

/// The most robots in one run.
pub const MAX_ROBOTS: u32 = 1_000_000;

impl Config {
    /// The control cycles (world steps) of a whole run: `run.duration` in cycles.
    pub fn cycles(&self) -> u64 {
        (self.run.duration * preyswarm_robot::CYCLES_PER_S as f64).round() as u64
    }

    /// The physical parameters, as the world takes them.
    pub fn world_params(&self) -> WorldParams {
        WorldParams {
            arena: self.arena,
            light: self.light,
            prey: self.prey.clone(),
            body: self.body,
            front_sensor: self.front_sensor,
            calibration: self.calibration,
        }
    }

    /// Pool numbers of the robots taking part.
    pub fn members(&self) -> Vec<u32> {
        if self.colony.members.is_empty() { (1..=self.colony.robots).collect() } else { self.colony.members.clone() }
    }

    /// Checks every value against its allowed range; `file` names the source in errors.
    /// Each section checks its own keys ([`Params::check`]); what relates two sections is
    /// checked here.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let in_file = |e: RangeError| ConfigError::range(file, e);
        let top = Check::new("");
        for (name, _, check) in SECTIONS {
            check(self, &top.sub(name)).map_err(in_file)?;
        }
        self.check_across(&top).map_err(in_file)
    }

    /// The configuration as a TOML table.
    fn as_table(&self) -> toml::Table {
        toml::Table::try_from(self).expect("a configuration always serialises")
    }

    /// The checks that relate two sections.
    fn check_across(&self, top: &Check) -> Result<(), RangeError> {
        let (a, b, p, cal) = (&self.arena, &self.body, &self.prey, &self.calibration);
        if 2.0 * b.radius >= a.radius {
            return Err(top.fail("body.radius", b.radius, "a robot must fit in the arena"));
        }
        let limit = a.radius - p.radius;
        if p.outer_radius > limit {
            return Err(top.fail(
                "prey.outer_radius",
                p.outer_radius,
                &format!("the prey annulus must lie inside the arena: at most arena.radius − prey.radius = {limit}"),
            ));
        }
        let highest = p.schedule.iter().map(|s| s.rate).fold(p.rate, f64::max);
        if highest * self.run.duration > 10_000_000.0 {
            let key = if highest > p.rate { "prey.schedule" } else { "prey.rate" };
            return Err(top.fail(key, highest, "the highest prey rate × run.duration must stay below 10 million prey"));
        }
        let burst: u64 = p.bursts.iter().map(|b| b.count as u64).sum();
        if burst > 1_000_000 {
            return Err(top.fail("prey.bursts", burst, "the bursts may put down at most 1000000 prey in all"));
        }
        // Robots start at least 1 cm from the wall (world::nest_poses); the annulus may only
        // grow, as documented, when they do not fit in it.
        let start_limit = preyswarm_world::world::start_limit(a.radius, b.radius);
        for (key, v) in
            [("colony.start_inner", self.colony.start_inner), ("colony.start_outer", self.colony.start_outer)]
        {
            if v > start_limit {
                return Err(top.fail(
                    key,
                    v,
                    &format!(
                        "robots start inside the arena: at most arena.radius − body.radius − 0.01 m = {start_limit} m"
                    ),
                ));
            }
        }
        // Moves are swept, so no body passes through another; but the bumpers, sensors and
        // gripper are read once a cycle, and a robot moving farther than its own radius in
        // one could pass a prey or a nest-mate between two readings.
        let fastest = b.top_speed * self.traits.speed.support().1;
        if fastest * preyswarm_robot::CYCLE_S > b.radius {
            return Err(top.fail(
                "body.top_speed",
                b.top_speed,
                &format!(
                    "body.top_speed × the largest traits.speed factor ({}) × the {} s cycle must not exceed body.radius = {} m: at most {} m/s",
                    self.traits.speed.support().1,
                    preyswarm_robot::CYCLE_S,
                    b.radius,
                    b.radius / preyswarm_robot::CYCLE_S / self.traits.speed.support().1
                ),
            ));
        }
        let reach = a.radius - b.radius;
        if cal.front_distance > reach {
            return Err(top.fail(
                "calibration.front_distance",
                cal.front_distance,
                &format!("must be in [0, arena.radius − body.radius = {reach}]"),
            ));
        }
        if cal.nest_distance > a.nest_radius {
            return Err(top.fail(
                "calibration.nest_distance",
                cal.nest_distance,
                &format!("the nest pose must be in the nest: [0, arena.nest_radius = {}]", a.nest_radius),
            ));
        }
        Ok(())
    }

    /// Every key of the configuration with its unit, meaning and provenance, in file
    /// order: (full dotted key, registry entry).
    pub fn registry() -> Vec<(String, &'static Param)> {
        SECTIONS.iter().flat_map(|(s, ps, _)| ps.iter().map(move |p| (format!("{s}.{}", p.key), p))).collect()
    }

    /// Each key's value as written in TOML (`2400.0`, `"vdr"`, `{ dist = "normal", ... }`),
    /// by full dotted key; a key left out of the file is absent.
    pub fn values(&self) -> std::collections::BTreeMap<String, String> {
        let table = self.as_table();
        let mut out = std::collections::BTreeMap::new();
        for (key, _) in Config::registry() {
            if let Some(v) = lookup(&table, &key) {
                out.insert(key, v.to_string());
            }
        }
        out
    }

    /// Every key with its value, unit, allowed values, provenance and meaning, one per line (for `preyswarm
    /// config --explain`); `markdown` gives a Markdown table instead of aligned columns.
    pub fn explain(&self, markdown: bool) -> String {
        let values = self.values();
        let rows: Vec<[String; 6]> = Config::registry()
            .into_iter()
            .map(|(key, p)| {
                let value = values.get(&key).cloned().unwrap_or_else(|| "(unset)".into());
                let allowed = p.bounds.map(|b| b.interval()).unwrap_or_default();
                [key, value, p.unit.to_string(), allowed, p.provenance.to_string(), p.meaning.to_string()]
            })
            .collect();
        let header = ["key", "value", "unit", "allowed", "provenance", "meaning"].map(String::from);
        let mut s = String::new();
        if markdown {
            let line = |r: &[String; 6]| format!("| {} |\n", r.each_ref().map(|c| c.replace('|', "\\|")).join(" | "));
            s.push_str(&line(&header));
            s.push_str("|---|---|---|---|---|---|\n");
            for r in &rows {
                s.push_str(&line(r));
            }
        } else {
            let width = |k: usize| rows.iter().chain([&header]).map(|r| r[k].chars().count()).max().unwrap_or(0);
            let w: Vec<usize> = (0..5).map(width).collect();
            for r in std::iter::once(&header).chain(&rows) {
                let pad = |k: usize| format!("{}{}", r[k], " ".repeat(w[k] - r[k].chars().count()));
                s.push_str(&format!("{}  {}  {}  {}  {}  {}\n", pad(0), pad(1), pad(2), pad(3), pad(4), r[5]));
            }
        }
        s
    }

    /// The fully resolved configuration as TOML, ready to edit and load again.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a configuration always serialises")
    }

    /// [`Config::to_toml`] with a comment above each key (or above the table of a
    /// distribution) giving its meaning, unit, allowed values and provenance, from the
    /// parameter registry: what `preyswarm config` prints. It loads back to the same
    /// configuration.
    pub fn to_commented_toml(&self) -> String {
        let registry: std::collections::BTreeMap<String, &Param> = Config::registry().into_iter().collect();
        let comment = |p: &Param| {
            let unit = if p.unit.is_empty() { String::new() } else { format!(" [{}]", p.unit) };
            let allowed = p.bounds.map(|b| format!("; allowed {}", b.interval())).unwrap_or_default();
            format!("# {}{unit}{allowed}; {}\n", p.meaning, p.provenance)
        };
        let mut out = String::from(
            "# preyswarm configuration: each key with its meaning, [unit], allowed values and provenance.\n\n",
        );
        let mut section = String::new();
        for line in self.to_toml().lines() {
            let trimmed = line.trim();
            if let Some(name) = trimmed.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                // `[[a.b]]` starts one element of a list of tables: comment the first only.
                let name = name.strip_prefix('[').and_then(|l| l.strip_suffix(']'));
                let repeat = name.is_some_and(|n| n == section);
                section = name.unwrap_or(&section_name(trimmed)).to_string();
                if let Some(p) = registry.get(&section).filter(|_| !repeat) {
                    out.push_str(&comment(p));
                }
            } else if let Some((key, _)) = trimmed.split_once(" = ")
                && let Some(p) = registry.get(&format!("{section}.{key}"))
            {
                out.push_str(&comment(p));
            }
            out.push_str(line);
            out.push('\n');
        }
        out
    }
}
