//! A calibration plan: the measured targets, the parameters to fit with their bounds, and
//! the optimiser's budget (TOML; see the README's calibration workflow).

use crate::logs::{RunLogs, Trial, parse_trials};
use preyswarm_sim::config::{ConfigError, Loaded, parse_toml};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The built-in plans: name, TOML text.
pub const PLANS: &[(&str, &str)] = &[("thesis", include_str!("../plans/calibrate-thesis.toml"))];

/// One measured observable: its value and, when known, its spread between runs (standard
/// deviation); without a spread the simulated one stands in for it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measured {
    /// The measured mean.
    pub value: f64,
    /// The between-run standard deviation, if measured.
    #[serde(default)]
    pub sd: Option<f64>,
}

/// The time-to-find target (E0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct E0Plan {
    /// The preset each simulated trial runs.
    #[serde(default = "e0_preset")]
    pub preset: String,
    /// Simulated trials per candidate.
    #[serde(default = "e0_trials")]
    pub trials: u32,
    /// A CSV of measured trials (`time_s,found[,robot]`, unfound trials right-censored),
    /// relative to the plan's directory.
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// The measured mean time to find, in seconds (with `n`), when there is no file.
    #[serde(default)]
    pub mean_s: Option<f64>,
    /// The number of measured trials behind `mean_s`.
    #[serde(default)]
    pub n: Option<u32>,
    /// Make the mean a constraint: the fit must keep the simulated mean within
    /// `tolerance` (relative) of the measured one, instead of weighing it by its error.
    #[serde(default)]
    pub constraint: bool,
    /// The constraint's relative tolerance.
    #[serde(default = "tolerance")]
    pub tolerance: f64,
}

fn e0_preset() -> String {
    "thesis-time-to-find".into()
}
fn e0_trials() -> u32 {
    300
}
fn tolerance() -> f64 {
    0.03
}

/// The colony targets (runs without adaptation, such as E2's control runs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColonyPlan {
    /// The preset each simulated run runs.
    #[serde(default = "colony_preset")]
    pub preset: String,
    /// Simulated runs per candidate.
    #[serde(default = "colony_runs")]
    pub runs: u32,
    /// The window the activity is averaged over, in seconds.
    #[serde(default = "window")]
    pub window_s: [f64; 2],
    /// Measured run directories (relative to the plan's directory); their observables, with
    /// their spreads, are the targets instead of the values below.
    #[serde(default)]
    pub dirs: Vec<PathBuf>,
    /// How many measured runs the values below summarise.
    #[serde(default = "measured_runs")]
    pub measured_runs: u32,
    /// Mean robots searching over the window.
    #[serde(default)]
    pub searching: Option<Measured>,
    /// Mean prey in the arena over the window.
    #[serde(default)]
    pub prey_in_arena: Option<Measured>,
    /// Prey retrieved over prey appeared, over all runs.
    #[serde(default)]
    pub retrieved_fraction: Option<Measured>,
    /// Final ν, prey per robot-hour of duty.
    #[serde(default)]
    pub nu: Option<Measured>,
}

fn colony_preset() -> String {
    "thesis-control".into()
}
fn colony_runs() -> u32 {
    20
}
fn window() -> [f64; 2] {
    [1000.0, 2400.0]
}
fn measured_runs() -> u32 {
    10
}

/// One parameter to fit: a configuration key, its bounds, and where the search starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// The configuration key, as for `--set`.
    pub key: String,
    /// Its lowest allowed value.
    pub min: f64,
    /// Its highest allowed value.
    pub max: f64,
    /// The starting value (the middle of the bounds if not given).
    #[serde(default)]
    pub start: Option<f64>,
}

impl Parameter {
    /// The starting value.
    pub fn start(&self) -> f64 {
        self.start.unwrap_or(0.5 * (self.min + self.max))
    }
    /// The value at unit coordinate `u` (0 at `min`, 1 at `max`).
    pub fn at(&self, u: f64) -> f64 {
        self.min + u * (self.max - self.min)
    }
    /// The unit coordinate of value `v`.
    pub fn unit(&self, v: f64) -> f64 {
        (v - self.min) / (self.max - self.min)
    }
}

/// The optimiser's budget.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimiserPlan {
    /// Nelder–Mead iterations at most, per fit.
    pub max_iters: u64,
    /// Stop when the standard deviation of the simplex's costs falls below this.
    pub sd_tolerance: f64,
    /// Refits for the uncertainty (each with new random numbers and targets redrawn within
    /// their errors); 0 skips them.
    pub refits: u32,
    /// The first simplex's size, as a fraction of each parameter's range.
    pub step: f64,
    /// Points of a scrambled Sobol' design over the bounds evaluated before the search,
    /// which then starts from the best of them and the plan's start: the distance of a
    /// stochastic model is rugged at small scales, and a coarse map keeps the search from
    /// stalling near a poor start. 0 starts from the plan's start alone.
    pub design: u32,
    /// Where each refit starts: `start` (the default) refits from the plan's start with the
    /// same design, an independent fit each, so that their spread is the whole uncertainty;
    /// `fit` starts each at the main fit, cheaper, but the spread then understates what a
    /// rugged distance leaves open.
    pub refit_from: RefitFrom,
    /// Times the search restarts from its best point with a fresh simplex half the size,
    /// after it stops (a simplex collapsed by noise then gets another chance).
    pub restarts: u32,
    /// The uncertainty from the distance's curvature: probes this far from the fit (a
    /// fraction of each parameter's range) and a quadratic surface through every evaluation
    /// within twice that; 0 skips it.
    pub curvature_step: f64,
}

impl Default for OptimiserPlan {
    fn default() -> Self {
        OptimiserPlan {
            max_iters: 60,
            sd_tolerance: 0.05,
            refits: 3,
            step: 0.2,
            design: 0,
            refit_from: RefitFrom::Start,
            restarts: 1,
            curvature_step: 0.15,
        }
    }
}

/// Where refits start (see [`OptimiserPlan::refit_from`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RefitFrom {
    /// The plan's start, with the design: independent fits.
    Start,
    /// The main fit's values.
    Fit,
}

/// A calibration plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// The master seed of the common random numbers (robots, prey, noise).
    #[serde(default = "seed_one")]
    pub seed: u64,
    /// Overrides applied to every run before the parameters (`key=value`, as `--set`).
    #[serde(default)]
    pub sets: Vec<String>,
    /// The time-to-find target.
    #[serde(default)]
    pub e0: Option<E0Plan>,
    /// The colony targets.
    #[serde(default)]
    pub colony: Option<ColonyPlan>,
    /// The parameters to fit.
    pub parameter: Vec<Parameter>,
    /// The optimiser.
    #[serde(default)]
    pub optimiser: OptimiserPlan,
}

fn seed_one() -> u64 {
    1
}

/// The measured data a plan names, read.
#[derive(Clone, Debug, PartialEq)]
pub struct Data {
    /// Measured trials of E0, if given as a file.
    pub e0_trials: Option<Vec<Trial>>,
    /// Measured colony runs, if given as directories.
    pub colony_runs: Option<Vec<RunLogs>>,
}

impl Plan {
    /// Reads a plan from TOML text; `file` names it in errors.
    pub fn from_text(text: &str, file: &str) -> Result<Plan, ConfigError> {
        let plan: Plan = parse_toml(text, file)?;
        plan.check(file)?;
        Ok(plan)
    }

    /// A built-in plan.
    pub fn builtin(name: &str) -> Option<Plan> {
        let (_, text) = PLANS.iter().find(|(n, _)| *n == name)?;
        Some(Plan::from_text(text, &format!("built-in plan `{name}`")).expect("the built-in plans are valid"))
    }

    fn check(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |key: &str, value: String, allowed: &str| ConfigError::out_of_range(file, key, value, allowed);
        if self.parameter.is_empty() {
            return Err(bad("parameter", "[]".into(), "name at least one [[parameter]] with key, min and max"));
        }
        if self.e0.is_none() && self.colony.is_none() {
            return Err(bad("e0", "(none)".into(), "give an [e0] or a [colony] target, or both"));
        }
        for (i, p) in self.parameter.iter().enumerate() {
            let key = format!("parameter[{i}]");
            if !(p.min.is_finite() && p.max.is_finite() && p.min < p.max) {
                return Err(bad(&format!("{key}.max"), p.max.to_string(), &format!("a number above min ({})", p.min)));
            }
            let s = p.start();
            if !(p.min..=p.max).contains(&s) {
                return Err(bad(&format!("{key}.start"), s.to_string(), &format!("within [{}, {}]", p.min, p.max)));
            }
            // The key must exist and both bounds be allowed values.
            for v in [p.min, p.max] {
                let mut sets = self.sets.clone();
                sets.push(format!("{}={v:?}", p.key));
                let preset =
                    self.e0.as_ref().map_or_else(|| self.colony.as_ref().unwrap().preset.clone(), |e| e.preset.clone());
                Loaded::preset(&preset, &sets)
                    .map_err(|e| bad(&format!("{key}.key"), p.key.clone(), &e.to_string()))?;
            }
        }
        if let Some(e) = &self.e0 {
            if e.trials == 0 {
                return Err(bad("e0.trials", "0".into(), "at least 1 simulated trial"));
            }
            if e.file.is_none() && !(e.mean_s.is_some_and(|m| m > 0.0) && e.n.is_some_and(|n| n > 0)) {
                return Err(bad(
                    "e0.mean_s",
                    format!("{:?}", e.mean_s),
                    "give file = \"trials.csv\", or mean_s > 0 with n ≥ 1",
                ));
            }
            if !(e.tolerance > 0.0 && e.tolerance < 1.0) {
                return Err(bad("e0.tolerance", e.tolerance.to_string(), "in (0, 1)"));
            }
            Loaded::preset(&e.preset, &self.sets).map_err(|x| bad("e0.preset", e.preset.clone(), &x.to_string()))?;
        }
        if let Some(c) = &self.colony {
            if c.runs < 2 {
                return Err(bad("colony.runs", c.runs.to_string(), "at least 2 simulated runs"));
            }
            if !(c.window_s[0] >= 0.0 && c.window_s[0] < c.window_s[1]) {
                return Err(bad("colony.window_s", format!("{:?}", c.window_s), "[start, end] with 0 ≤ start < end"));
            }
            let none =
                c.searching.is_none() && c.prey_in_arena.is_none() && c.retrieved_fraction.is_none() && c.nu.is_none();
            if c.dirs.is_empty() && none {
                return Err(bad(
                    "colony",
                    "(no target)".into(),
                    "give dirs, or at least one of searching, prey_in_arena, retrieved_fraction, nu",
                ));
            }
            if c.dirs.is_empty() && c.measured_runs == 0 {
                return Err(bad("colony.measured_runs", "0".into(), "at least 1"));
            }
            Loaded::preset(&c.preset, &self.sets)
                .map_err(|x| bad("colony.preset", c.preset.clone(), &x.to_string()))?;
        }
        let o = &self.optimiser;
        if o.max_iters == 0
            || !(o.step > 0.0 && o.step <= 1.0)
            || o.sd_tolerance < 0.0
            || o.refits > 20
            || o.design > 4096
            || o.restarts > 10
            || !(0.0..=0.3).contains(&o.curvature_step)
        {
            return Err(bad(
                "optimiser",
                format!("{o:?}"),
                "max_iters ≥ 1, 0 < step ≤ 1, sd_tolerance ≥ 0, refits ≤ 20, design ≤ 4096, restarts ≤ 10, 0 ≤ curvature_step ≤ 0.3",
            ));
        }
        Ok(())
    }

    /// Reads the measured data the plan names, relative to `dir` (the plan's directory).
    pub fn data(&self, dir: &Path) -> Result<Data, crate::logs::LogError> {
        let e0_trials = match self.e0.as_ref().and_then(|e| e.file.as_ref()) {
            Some(f) => {
                let path = dir.join(f);
                let text = std::fs::read_to_string(&path).map_err(|e| crate::logs::LogError {
                    file: path.display().to_string(),
                    line: None,
                    message: e.to_string(),
                })?;
                Some(parse_trials(&text, &path.display().to_string())?)
            }
            None => None,
        };
        let colony_runs = match self.colony.as_ref().filter(|c| !c.dirs.is_empty()) {
            Some(c) => Some(c.dirs.iter().map(|d| RunLogs::read_dir(&dir.join(d))).collect::<Result<Vec<_>, _>>()?),
            None => None,
        };
        Ok(Data { e0_trials, colony_runs })
    }
}
