//! Configuration: one TOML file states a whole experiment.
//!
//! Every key has a name and a default (the thesis's value where it gives one). A
//! configuration is read from a preset or a file, `--set key.path=value` overrides are
//! applied on top, unknown keys and wrong types are rejected with the key's full path, and
//! every value is checked against its allowed range.

use preyswarm_robot::{ControllerParams, LeavingParams, RuleKind};
use preyswarm_world::params::{ArenaParams, BodyParams, CalibrationPoses, FrontSensorParams, LightParams, PreyParams};
use preyswarm_world::{Dist, TraitDists, WorldParams};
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
    /// The leaving rule (SPEC §5).
    pub leaving: LeavingParams,
    /// The control program's timings and thresholds (SPEC §3–§4).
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
    pub uplink: crate::uplink::UplinkParams,
}

/// When a run stops.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stop {
    /// After `run.duration` seconds.
    Duration,
    /// When a gripper first closes on a prey (or after `run.duration`).
    PreyFound,
    /// When every scheduled prey has been retrieved (or after `run.duration`).
    AllRetrieved,
}

impl Stop {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Stop::Duration => "duration",
            Stop::PreyFound => "prey-found",
            Stop::AllRetrieved => "all-retrieved",
        }
    }
}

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

/// How robots start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Start {
    /// Resting in the nest (the thesis's experiments).
    Rest,
    /// Already searching at time 0 (logged as an exit at 0).
    Search,
}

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
    /// Seed of the pool's traits, when it is not the run's seed: a campaign sets it to its
    /// master seed so that MindK is the same robot in every run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pool_seed: Option<u64>,
}

impl Default for ColonyParams {
    fn default() -> Self {
        ColonyParams {
            robots: 4,
            members: Vec::new(),
            start: Start::Rest,
            start_inner: 0.2,
            start_outer: 0.3,
            pool_seed: None,
        }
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

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Io { file, message } => write!(f, "{file}: cannot read: {message}"),
            ConfigError::Syntax { file, message } => write!(f, "{file}: not valid TOML: {}", message.trim_end()),
            ConfigError::BadSet { arg, message } => write!(f, "--set {arg}: {message}"),
            ConfigError::Key { file, key, message } => write!(f, "{file}: key `{key}`: {message}"),
            ConfigError::Range { file, key, value, allowed } => {
                write!(f, "{file}: key `{key}` = {value} is out of range: {allowed}")
            }
            ConfigError::UnknownPreset(n) => {
                write!(f, "no preset named `{n}`; the presets are: {}", crate::presets::names().join(", "))
            }
        }
    }
}

impl std::error::Error for ConfigError {}

/// A configuration with where it came from and the overrides applied to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    /// The resolved configuration.
    pub config: Config,
    /// Its source.
    pub source: Source,
    /// The `--set` overrides, as given.
    pub overrides: Vec<String>,
}

/// Parses a `--set` value: a TOML value if it is one (number, boolean, string in quotes,
/// array, inline table), otherwise the bare word as a string.
fn parse_value(text: &str) -> toml::Value {
    let doc = format!("v = {text}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(text.to_string())),
        Err(_) => toml::Value::String(text.to_string()),
    }
}

/// Applies one `key.path=value` override to a TOML table.
pub fn apply_set(table: &mut toml::Table, arg: &str) -> Result<(), ConfigError> {
    let bad = |message: &str| ConfigError::BadSet { arg: arg.to_string(), message: message.to_string() };
    let (key, value) = arg.split_once('=').ok_or_else(|| bad("expected key.path=value"))?;
    let key = key.trim();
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
    t.insert(parts[parts.len() - 1].to_string(), parse_value(value.trim()));
    Ok(())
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
        let config: Config = from_table(table, &file)?;
        config.validate(&file)?;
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

/// Range checks that name the source and the key, for the configuration and for any
/// other parameters set the same way (the model's).
pub struct Check<'a> {
    /// The source named in errors.
    pub file: &'a str,
}

impl Check<'_> {
    /// The error for `key` = `value`, which is not `allowed`.
    pub fn fail(&self, key: &str, value: impl fmt::Display, allowed: &str) -> ConfigError {
        ConfigError::Range {
            file: self.file.to_string(),
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
    fn finite(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() { Ok(()) } else { Err(self.fail(key, v, "must be a finite number")) }
    }
    fn positive(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        if v > 0.0 { Ok(()) } else { Err(self.fail(key, v, "must be greater than 0")) }
    }
    /// `v` is finite and at least 0.
    pub fn non_negative(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        if v >= 0.0 { Ok(()) } else { Err(self.fail(key, v, "must be 0 or more")) }
    }
    fn within(&self, key: &str, v: f64, lo: f64, hi: f64, allowed: &str) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        if v >= lo && v <= hi { Ok(()) } else { Err(self.fail(key, v, allowed)) }
    }
    fn probability(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        self.within(key, v, 0.0, 1.0, "a probability must be in [0, 1]")
    }
    fn dist(&self, key: &str, d: &Dist, lo: f64, what: &str) -> Result<(), ConfigError> {
        match *d {
            Dist::Constant { value } => {
                self.finite(&format!("{key}.value"), value)?;
                if value < lo {
                    return Err(self.fail(&format!("{key}.value"), value, what));
                }
            }
            Dist::Uniform { min, max } => {
                self.finite(&format!("{key}.min"), min)?;
                self.finite(&format!("{key}.max"), max)?;
                if min > max {
                    return Err(self.fail(&format!("{key}.min"), min, &format!("must not exceed {key}.max ({max})")));
                }
                if min < lo {
                    return Err(self.fail(&format!("{key}.min"), min, what));
                }
            }
            Dist::Normal { mean, sd } => {
                self.finite(&format!("{key}.mean"), mean)?;
                self.non_negative(&format!("{key}.sd"), sd)?;
                if mean - 3.0 * sd < lo {
                    return Err(self.fail(
                        &format!("{key}.mean"),
                        mean,
                        &format!("{what} (the normal is truncated at mean − 3 sd)"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The longest run the configuration allows, in seconds (robot clocks count 100 ms
/// cycles in 32 bits; this keeps every time well inside that range).
pub const MAX_DURATION_S: f64 = 100_000_000.0;

/// The most robots in one run.
pub const MAX_ROBOTS: u32 = 1_000_000;

impl Config {
    /// The physical parameters, as the world takes them.
    pub fn world_params(&self) -> WorldParams {
        WorldParams {
            arena: self.arena,
            light: self.light,
            prey: self.prey,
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
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let c = Check { file };
        c.positive("run.duration", self.run.duration)?;
        if self.run.duration > MAX_DURATION_S {
            return Err(c.fail("run.duration", self.run.duration, &format!("at most {MAX_DURATION_S} s")));
        }
        let col = &self.colony;
        if col.robots == 0 || col.robots > MAX_ROBOTS {
            return Err(c.fail("colony.robots", col.robots, &format!("from 1 to {MAX_ROBOTS}")));
        }
        if !col.members.is_empty() {
            if col.members.len() != col.robots as usize {
                return Err(c.fail(
                    "colony.members",
                    format!("{:?}", col.members),
                    &format!("must list exactly colony.robots ({}) pool numbers, or be empty", col.robots),
                ));
            }
            let mut seen = std::collections::BTreeSet::new();
            for &m in &col.members {
                if m == 0 || !seen.insert(m) {
                    return Err(c.fail(
                        "colony.members",
                        format!("{:?}", col.members),
                        "pool numbers are distinct and start at 1",
                    ));
                }
            }
        }
        c.non_negative("colony.start_inner", col.start_inner)?;
        c.non_negative("colony.start_outer", col.start_outer)?;
        if col.start_inner > col.start_outer {
            return Err(c.fail(
                "colony.start_inner",
                col.start_inner,
                &format!("must not exceed colony.start_outer ({})", col.start_outer),
            ));
        }

        let l = &self.leaving;
        c.within(
            "leaving.p_min",
            l.p_min,
            f64::MIN_POSITIVE,
            1.0,
            "must be in (0, 1]: at 0 a colony could stop for good",
        )?;
        c.probability("leaving.p_max", l.p_max)?;
        if l.p_min > l.p_max {
            return Err(c.fail("leaving.p_min", l.p_min, &format!("must not exceed leaving.p_max ({})", l.p_max)));
        }
        c.within(
            "leaving.p_init",
            l.p_init,
            l.p_min,
            l.p_max,
            &format!("must be within [leaving.p_min, leaving.p_max] = [{}, {}]", l.p_min, l.p_max),
        )?;
        c.within("leaving.delta", l.delta, 0.0, 1.0, "must be in [0, 1]")?;
        if l.rule == RuleKind::Constant || l.constant_p != 1.0 {
            c.within("leaving.constant_p", l.constant_p, f64::MIN_POSITIVE, 1.0, "must be in (0, 1]")?;
        }

        let k = &self.controller;
        for (key, v) in [
            ("controller.t_l", k.t_l),
            ("controller.walk_turn_min", k.walk_turn_min),
            ("controller.walk_turn_max", k.walk_turn_max),
            ("controller.switch_distance", k.switch_distance),
            ("controller.nominal_speed", k.nominal_speed),
            ("controller.search_near_time", k.search_near_time),
            ("controller.avoid_phase", k.avoid_phase),
            ("controller.gripper_time", k.gripper_time),
            ("controller.leave_turn_time", k.leave_turn_time),
            ("controller.exit_period", k.exit_period),
            ("controller.nest_scan_timeout", k.nest_scan_timeout),
            ("controller.centre_time", k.centre_time),
        ] {
            c.positive(key, v)?;
            if v > MAX_DURATION_S * 10.0 {
                return Err(c.fail(key, v, "is too large"));
            }
        }
        if k.walk_turn_min > k.walk_turn_max {
            return Err(c.fail(
                "controller.walk_turn_min",
                k.walk_turn_min,
                &format!("must not exceed controller.walk_turn_max ({})", k.walk_turn_max),
            ));
        }
        if k.lost_cycles == 0 {
            return Err(c.fail("controller.lost_cycles", 0, "must be at least 1"));
        }
        c.non_negative("controller.nest_hysteresis", k.nest_hysteresis)?;
        c.within("controller.nest_rise", k.nest_rise, 0.0, 10.0, "must be in [0, 10]")?;
        c.non_negative("controller.calibration.margin_sd", k.calibration.margin_sd)?;
        c.non_negative("controller.calibration.min_margin", k.calibration.min_margin)?;

        let a = &self.arena;
        c.positive("arena.radius", a.radius)?;
        if a.radius > 1_000.0 {
            return Err(c.fail("arena.radius", a.radius, "at most 1000 m"));
        }
        c.within(
            "arena.nest_radius",
            a.nest_radius,
            f64::MIN_POSITIVE,
            a.radius,
            &format!("must be in (0, arena.radius = {}]", a.radius),
        )?;

        let b = &self.body;
        c.positive("body.radius", b.radius)?;
        if 2.0 * b.radius >= a.radius {
            return Err(c.fail("body.radius", b.radius, "a robot must fit in the arena"));
        }
        c.positive("body.top_speed", b.top_speed)?;
        c.positive("body.turn_rate", b.turn_rate)?;
        c.within("body.drag_turn_factor", b.drag_turn_factor, f64::MIN_POSITIVE, 1.0, "must be in (0, 1]")?;
        c.positive("body.gripper_time", b.gripper_time)?;
        c.non_negative("body.grip_depth", b.grip_depth)?;
        c.positive("body.grip_half_width", b.grip_half_width)?;
        c.within("body.motion_noise", b.motion_noise, 0.0, 0.5, "must be in [0, 0.5]")?;

        let p = &self.prey;
        c.within("prey.rate", p.rate, 0.0, 10_000.0, "must be in [0, 10000] prey per second")?;
        c.positive("prey.radius", p.radius)?;
        c.non_negative("prey.inner_radius", p.inner_radius)?;
        c.positive("prey.outer_radius", p.outer_radius)?;
        if p.inner_radius >= p.outer_radius {
            return Err(c.fail(
                "prey.inner_radius",
                p.inner_radius,
                &format!("must be less than prey.outer_radius ({})", p.outer_radius),
            ));
        }
        let limit = a.radius - p.radius;
        if p.outer_radius > limit {
            return Err(c.fail(
                "prey.outer_radius",
                p.outer_radius,
                &format!("the prey annulus must lie inside the arena: at most arena.radius − prey.radius = {limit}"),
            ));
        }
        if p.initial > 100_000 {
            return Err(c.fail("prey.initial", p.initial, "at most 100000"));
        }
        c.non_negative("prey.contest_slip_rate", p.contest_slip_rate)?;
        if p.rate * self.run.duration > 10_000_000.0 {
            return Err(c.fail("prey.rate", p.rate, "prey.rate × run.duration must stay below 10 million prey"));
        }

        let li = &self.light;
        c.non_negative("light.back_ambient", li.back_ambient)?;
        c.non_negative("light.back_intensity", li.back_intensity)?;
        c.positive("light.back_falloff", li.back_falloff)?;
        c.probability("light.back_omni", li.back_omni)?;
        c.non_negative("light.front_intensity", li.front_intensity)?;
        c.positive("light.front_falloff", li.front_falloff)?;
        c.positive("light.front_exponent", li.front_exponent)?;

        let f = &self.front_sensor;
        c.non_negative("front_sensor.black", f.black)?;
        c.finite("front_sensor.white", f.white)?;
        if f.white <= f.black {
            return Err(c.fail(
                "front_sensor.white",
                f.white,
                &format!("must exceed front_sensor.black ({})", f.black),
            ));
        }
        c.positive("front_sensor.half_distance", f.half_distance)?;
        c.within("front_sensor.half_angle", f.half_angle, f64::MIN_POSITIVE, 90.0, "must be in (0, 90] degrees")?;
        c.positive("front_sensor.range", f.range)?;
        c.probability("front_sensor.robot_darkness", f.robot_darkness)?;

        let cal = &self.calibration;
        c.within(
            "calibration.front_distance",
            cal.front_distance,
            0.0,
            a.radius - b.radius,
            &format!("must be in [0, arena.radius − body.radius = {}]", a.radius - b.radius),
        )?;
        c.positive("calibration.prey_ahead", cal.prey_ahead)?;
        c.within(
            "calibration.nest_distance",
            cal.nest_distance,
            0.0,
            a.nest_radius,
            &format!("the nest pose must be in the nest: [0, arena.nest_radius = {}]", a.nest_radius),
        )?;
        if cal.samples == 0 || cal.samples > 10_000 {
            return Err(c.fail("calibration.samples", cal.samples, "from 1 to 10000"));
        }

        let t = &self.traits;
        c.dist("traits.front_gain", &t.front_gain, f64::MIN_POSITIVE, "gains must stay above 0")?;
        c.dist("traits.back_gain", &t.back_gain, f64::MIN_POSITIVE, "gains must stay above 0")?;
        c.dist("traits.speed", &t.speed, f64::MIN_POSITIVE, "speed factors must stay above 0")?;
        c.dist("traits.front_offset", &t.front_offset, f64::NEG_INFINITY, "")?;
        c.dist("traits.front_noise", &t.front_noise, 0.0, "noise must stay at 0 or more")?;
        c.dist("traits.back_noise", &t.back_noise, 0.0, "noise must stay at 0 or more")?;
        c.dist("traits.grip_loss", &t.grip_loss, 0.0, "a hazard rate must stay at 0 or more")?;

        let u = &self.uplink;
        c.probability("uplink.loss", u.loss)?;
        c.probability("uplink.corruption", u.corruption)?;
        c.probability("uplink.ack_loss", u.ack_loss)?;
        c.probability("uplink.ack_corruption", u.ack_corruption)?;
        c.within("uplink.timeout", u.timeout, 0.001, 3600.0, "must be in [0.001, 3600] s")?;
        c.within(
            "uplink.airtime",
            u.airtime,
            0.0,
            u.timeout / 2.0,
            &format!(
                "must be in [0, uplink.timeout / 2 = {}] s, or no acknowledgement arrives in time",
                u.timeout / 2.0
            ),
        )?;
        if u.tries == 0 || u.tries > 1000 {
            return Err(c.fail("uplink.tries", u.tries, "from 1 to 1000"));
        }
        Ok(())
    }

    /// The fully resolved configuration as TOML, ready to edit and load again.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a configuration always serialises")
    }
}
