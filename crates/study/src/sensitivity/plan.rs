//! `preyswarm sensitivity PLAN.toml`: which factors of the model matter, and how much.
//!
//! A plan names the campaign each point runs (E0 trials and E2 pairs of the thesis's
//! presets, with the plan's base overrides), the outputs (campaign metrics, see
//! [`crate::metrics::METRICS`]) and the factors: configuration keys with ranges. Every
//! factor is screened with Morris's elementary effects; then the factors that matter most
//! (or those the plan names) and a dummy factor get Sobol' first-order and total indices
//! from Saltelli's design. Every point runs its campaign from the plan's one master seed
//! (common random numbers), so differences come from the factors, not from new prey or new
//! robots, except along the dummy: it changes nothing in the model but the campaign's
//! seed, so its effects are the noise floor, what a new draw of prey and robots alone does.
//! A factor whose μ* or ST is not above the dummy's cannot be told from noise.

use super::{Morris, SobolIndices, morris_indices, morris_sample, saltelli, sobol_indices};
use crate::campaign::{ReproduceError, ReproduceOptions, run_campaign};
use crate::metrics::{METRICS, Metrics, is_metric};
use preyswarm_report::{Figure, Item, PALETTE, Plot, Report, Section, Table};
use preyswarm_sim::campaign::Progress;
use preyswarm_sim::config::{ConfigError, parse_toml};
pub use preyswarm_sim::sampling::Kind;
use preyswarm_sim::sampling::Range;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;

/// The built-in plans: name, TOML text.
pub const PLANS: &[(&str, &str)] = &[("thesis", include_str!("../plans/sensitivity-thesis.toml"))];

/// One factor: a configuration key and its range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Factor {
    /// The configuration key, as for `--set` (`front_sensor.half_distance`).
    pub key: String,
    /// Its lowest value (for `bool`, 0).
    #[serde(default)]
    pub min: f64,
    /// Its highest value (for `bool`, 1).
    #[serde(default = "one")]
    pub max: f64,
    /// How a value is written.
    #[serde(default, rename = "type")]
    pub kind: Kind,
}

fn one() -> f64 {
    1.0
}

impl Factor {
    /// The `--set` argument for unit coordinate `u`.
    pub fn set(&self, u: f64) -> String {
        format!("{}={}", self.key, self.kind.value(Range { min: self.min, max: self.max }, u))
    }

    /// The factor's value at unit coordinate `u`, as a number for tables.
    pub fn value(&self, u: f64) -> f64 {
        self.kind.number(Range { min: self.min, max: self.max }, u)
    }
}

/// The campaign each point of a plan runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CampaignPlan {
    /// E2 pairs.
    pub pairs: u32,
    /// E0 trials.
    pub e0_trials: u32,
}

impl Default for CampaignPlan {
    fn default() -> Self {
        CampaignPlan { pairs: 10, e0_trials: 15 }
    }
}

/// The Morris screen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MorrisPlan {
    /// Trajectories (each `factors + 2` points, the dummy included).
    pub trajectories: u32,
    /// Grid levels (even).
    pub levels: u32,
}

impl Default for MorrisPlan {
    fn default() -> Self {
        MorrisPlan { trajectories: 10, levels: 4 }
    }
}

/// The Sobol' analysis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SobolPlan {
    /// Base points N (the design has N × (factors + 3) points, the dummy included); 0 skips it.
    pub n: u32,
    /// How many factors the screen passes on, by their largest μ* relative to each
    /// output's largest.
    pub top: u32,
    /// The factors to analyse instead of the screen's choice.
    pub factors: Vec<String>,
    /// Bootstrap resamples for the intervals.
    pub resamples: u32,
}

impl Default for SobolPlan {
    fn default() -> Self {
        SobolPlan { n: 256, top: 5, factors: Vec::new(), resamples: 100 }
    }
}

/// A sensitivity plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// The master seed of every point's campaign and of the designs.
    #[serde(default = "seed_one")]
    pub seed: u64,
    /// Overrides applied to every run before the factors (`key=value`, as `--set`).
    #[serde(default)]
    pub sets: Vec<String>,
    /// The outputs, by metric name.
    pub outputs: Vec<String>,
    /// The campaign of each point.
    #[serde(default)]
    pub campaign: CampaignPlan,
    /// The screen.
    #[serde(default)]
    pub morris: MorrisPlan,
    /// The variance decomposition.
    #[serde(default)]
    pub sobol: SobolPlan,
    /// The factors.
    pub factors: Vec<Factor>,
}

fn seed_one() -> u64 {
    1
}

/// The name of the dummy factor.
pub const DUMMY: &str = "dummy";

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
        let known: Vec<&str> = METRICS.iter().map(|m| m.0).collect();
        if self.outputs.is_empty() {
            return Err(bad("outputs", "[]".into(), &format!("name at least one of {}", known.join(", "))));
        }
        for o in &self.outputs {
            if !is_metric(o) {
                return Err(bad("outputs", o.clone(), &format!("one of {}", known.join(", "))));
            }
        }
        if self.factors.is_empty() || self.factors.len() > 60 {
            return Err(bad("factors", self.factors.len().to_string(), "from 1 to 60 factors"));
        }
        for (i, f) in self.factors.iter().enumerate() {
            let key = format!("factors[{i}]");
            if f.key == DUMMY || self.factors[..i].iter().any(|g| g.key == f.key) {
                return Err(bad(&format!("{key}.key"), f.key.clone(), "each factor once, and not `dummy`"));
            }
            if !(f.min.is_finite() && f.max.is_finite() && f.min < f.max) {
                return Err(bad(
                    &format!("{key}.min"),
                    f.min.to_string(),
                    &format!("finite and below max ({})", f.max),
                ));
            }
            // Both ends must make a configuration the simulator accepts.
            for u in [0.0, 1.0] {
                let mut sets = self.sets.clone();
                sets.push(f.set(u));
                for preset in ["thesis-time-to-find", "thesis-efficiency", "thesis-control"] {
                    preyswarm_sim::Loaded::preset(preset, &sets)?;
                }
            }
        }
        let c = &self.campaign;
        if c.pairs == 0 || c.pairs > 1000 || c.e0_trials == 0 || c.e0_trials > 10_000 {
            return Err(bad(
                "campaign",
                format!("{} pairs, {} trials", c.pairs, c.e0_trials),
                "1 to 1000 pairs and 1 to 10000 E0 trials",
            ));
        }
        let m = &self.morris;
        if m.trajectories == 0 || m.trajectories > 1000 || m.levels < 2 || m.levels % 2 == 1 || m.levels > 100 {
            return Err(bad(
                "morris",
                format!("{} trajectories, {} levels", m.trajectories, m.levels),
                "1 to 1000 trajectories and an even number of levels from 2 to 100",
            ));
        }
        let s = &self.sobol;
        let k = if s.factors.is_empty() { s.top as usize } else { s.factors.len() };
        if s.n > 0
            && (k == 0
                || s.n > 4096
                || 2 * (k + 1) > preyswarm_sim::sampling::SOBOL_MAX_DIMENSIONS
                || s.resamples > 10_000)
        {
            return Err(bad(
                "sobol",
                format!("n = {}, {k} factors", s.n),
                "n up to 4096 over 1 to 127 factors, at most 10000 resamples",
            ));
        }
        for f in &s.factors {
            if !self.factors.iter().any(|g| &g.key == f) {
                return Err(bad("sobol.factors", f.clone(), "a key of the plan's factors"));
            }
        }
        Ok(())
    }
}

/// One point a design evaluated.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// `morris` or `sobol`.
    pub design: &'static str,
    /// Its unit coordinates over every factor (`None` where the design leaves the factor
    /// at its configured value: the Sobol' design varies only the factors it analyses).
    pub unit: Vec<Option<f64>>,
    /// Its campaign's outputs, in the plan's order (`None`: no data).
    pub outputs: Vec<Option<f64>>,
}

/// What a plan found.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensitivity {
    /// The factors screened, the dummy last.
    pub factors: Vec<Factor>,
    /// Morris measures: per output, per factor.
    pub morris: Vec<Vec<Morris>>,
    /// The factors of the Sobol' analysis (indices into `factors`, the dummy last).
    pub sobol_factors: Vec<usize>,
    /// Sobol' indices per output, if the plan asked for them.
    pub sobol: Option<Vec<SobolIndices>>,
    /// Every point evaluated.
    pub points: Vec<Point>,
}

/// Runs the campaigns of `rows` (unit coordinates over `factors`, the dummy last and
/// ignored) in parallel and returns each point's outputs.
fn evaluate(
    plan: &Plan,
    factors: &[Factor],
    rows: &[Vec<f64>],
    progress: &Progress,
) -> Result<Vec<Vec<Option<f64>>>, ReproduceError> {
    rows.par_iter()
        .map(|u| {
            let mut sets = plan.sets.clone();
            let mut seed = plan.seed;
            for (f, &x) in factors.iter().zip(u) {
                if f.key == DUMMY {
                    seed = dummy_seed(plan.seed, x);
                } else {
                    sets.push(f.set(x));
                }
            }
            let o = ReproduceOptions {
                pairs: plan.campaign.pairs,
                e0_trials: plan.campaign.e0_trials,
                seed,
                quiet: true,
                sets,
                ..ReproduceOptions::default()
            };
            let m = Metrics::of(&run_campaign(&o, false)?, seed);
            progress.tick();
            Ok(plan.outputs.iter().map(|name| m.get(name)).collect())
        })
        .collect()
}

/// The campaign's master seed at the dummy's unit coordinate `u`: the dummy changes
/// nothing in the model, only the random numbers (prey, robots, teams) its campaign draws,
/// so its effects are the noise floor, the size of effect a new draw alone makes.
pub fn dummy_seed(seed: u64, u: f64) -> u64 {
    seed.wrapping_add(1 + (u * (1u64 << 32) as f64) as u64)
}

/// The output column `k`, with a missing value (no data in that campaign) replaced by the
/// mean of the others, so that one empty campaign does not void an index (the points
/// table shows which had none).
fn column(outputs: &[Vec<Option<f64>>], k: usize) -> Vec<f64> {
    let have: Vec<f64> = outputs.iter().filter_map(|o| o[k]).collect();
    let fill = if have.is_empty() { 0.0 } else { have.iter().sum::<f64>() / have.len() as f64 };
    outputs.iter().map(|o| o[k].unwrap_or(fill)).collect()
}

impl Plan {
    /// Runs the plan: the Morris screen over every factor, then the Sobol' analysis.
    pub fn run(&self, quiet: bool) -> Result<Sensitivity, ReproduceError> {
        let mut factors = self.factors.clone();
        factors.push(Factor { key: DUMMY.into(), min: 0.0, max: 1.0, kind: Kind::Float });
        let d = factors.len();
        let xm = morris_sample(self.morris.trajectories as usize, d, self.morris.levels, self.seed);
        let k_sobol = if self.sobol.n == 0 {
            0
        } else if self.sobol.factors.is_empty() {
            self.sobol.top as usize
        } else {
            self.sobol.factors.len()
        };
        let n_sobol = if self.sobol.n == 0 { 0 } else { self.sobol.n as usize * (k_sobol.min(d - 1) + 3) };
        let progress = Progress::counted("sensitivity", (xm.len() + n_sobol) as u64, "campaigns", quiet);
        let ym = evaluate(self, &factors, &xm, &progress)?;
        let morris: Vec<Vec<Morris>> =
            (0..self.outputs.len()).map(|k| morris_indices(&xm, &column(&ym, k), d, self.morris.levels)).collect();
        let mut points: Vec<Point> = xm
            .iter()
            .zip(ym)
            .map(|(x, outputs)| Point { design: "morris", unit: x.iter().map(|&v| Some(v)).collect(), outputs })
            .collect();
        let mut sobol_factors: Vec<usize> = if self.sobol.factors.is_empty() {
            let score = |j: usize| {
                morris
                    .iter()
                    .map(|m| {
                        let top = m.iter().map(|x| x.mu_star).fold(0.0, f64::max);
                        if top > 0.0 { m[j].mu_star / top } else { 0.0 }
                    })
                    .fold(0.0, f64::max)
            };
            let mut order: Vec<usize> = (0..d - 1).collect();
            order.sort_by(|&a, &b| score(b).total_cmp(&score(a)).then(a.cmp(&b)));
            order.truncate(k_sobol);
            order.sort_unstable();
            order
        } else {
            self.sobol.factors.iter().filter_map(|k| factors.iter().position(|f| &f.key == k)).collect()
        };
        sobol_factors.push(d - 1);
        let sobol = if self.sobol.n == 0 {
            None
        } else {
            let chosen: Vec<Factor> = sobol_factors.iter().map(|&j| factors[j].clone()).collect();
            let xs = saltelli(self.sobol.n as usize, chosen.len(), self.seed as u32);
            let ys = evaluate(self, &chosen, &xs, &progress)?;
            let s = (0..self.outputs.len())
                .map(|k| sobol_indices(&column(&ys, k), chosen.len(), self.sobol.resamples as usize, self.seed))
                .collect();
            // Points in the coordinates of every factor (`None`: not varied).
            for (x, y) in xs.into_iter().zip(ys) {
                let mut full = vec![None; d];
                for (&j, v) in sobol_factors.iter().zip(x) {
                    full[j] = Some(v);
                }
                points.push(Point { design: "sobol", unit: full, outputs: y });
            }
            Some(s)
        };
        Ok(Sensitivity { factors, morris, sobol_factors, sobol, points })
    }
}

/// Axis labels for factors: the key's last part while few enough fit side by side, their
/// numbers otherwise (the caption says which is which).
fn labels(factors: &[&Factor]) -> Vec<String> {
    if factors.len() <= 8 {
        factors.iter().map(|f| f.key.rsplit('.').next().unwrap_or(&f.key).to_string()).collect()
    } else {
        (1..=factors.len()).map(|k| k.to_string()).collect()
    }
}

impl Sensitivity {
    /// The report: the Morris table and figure, the Sobol' table and figure, every point.
    pub fn report(&self, plan: &Plan, plan_text: &str) -> Report {
        let mut sections = vec![self.morris_section(plan)];
        sections.extend(self.sobol_section(plan));
        sections.push(self.points_section(plan));
        let hash = crate::sensitivity::plan::fnv1a(plan_text.as_bytes());
        Report {
            title: "preyswarm — sensitivity of the model".into(),
            intro: vec![format!(
                "Outputs: {}. preyswarm {}.",
                plan.outputs.join(", "),
                preyswarm_sim::provenance::long_version()
            )],
            sections,
            manifest: json!({
                "provenance": preyswarm_sim::provenance::block(),
                "plan": plan_text,
                "plan_hash": format!("{hash:016x}"),
                "seed": plan.seed,
                "factors": self.factors.iter().map(|f| &f.key).collect::<Vec<_>>(),
                "sobol_factors": self.sobol_factors.iter().map(|&j| &self.factors[j].key).collect::<Vec<_>>(),
            }),
        }
    }

    fn morris_section(&self, plan: &Plan) -> Section {
        let names = labels(&self.factors.iter().collect::<Vec<_>>());
        let mut morris_t = Table::new(
            "morris",
            "Morris elementary effects of each factor on each output: μ, μ* (the mean absolute effect, in the output's unit per unit of the factor's range scaled to [0, 1] and stepped by Δ) and σ (non-linearity and interactions). The dummy changes only the campaign's seed: its μ* is the noise floor, and a factor not above it cannot be told from a new draw of prey and robots.",
            &["output", "factor", "mu", "mu_star", "sigma", "mu_star_relative"],
            false,
        );
        let mut panels = Vec::new();
        for (k, out) in plan.outputs.iter().enumerate() {
            let m = &self.morris[k];
            let top = m.iter().map(|x| x.mu_star).fold(0.0, f64::max);
            for (f, x) in self.factors.iter().zip(m) {
                let rel = if top > 0.0 { x.mu_star / top } else { 0.0 };
                morris_t.push(vec![
                    out.clone(),
                    f.key.clone(),
                    format!("{:.6}", x.mu),
                    format!("{:.6}", x.mu_star),
                    format!("{:.6}", x.sigma),
                    format!("{rel:.4}"),
                ]);
            }
            let bars: Vec<(f64, f64, f64)> = m
                .iter()
                .enumerate()
                .map(|(j, x)| (j as f64 + 0.6, j as f64 + 1.4, if top > 0.0 { x.mu_star / top } else { 0.0 }))
                .collect();
            let sig: Vec<(f64, f64)> = m
                .iter()
                .enumerate()
                .map(|(j, x)| (j as f64 + 1.0, if top > 0.0 { x.sigma / top } else { 0.0 }))
                .collect();
            let ymax = sig.iter().map(|p| p.1).fold(1.0, f64::max) * 1.1;
            panels.push(
                Plot::new(
                    out,
                    "factor",
                    "μ* and σ, relative to the largest μ*",
                    (0.4, m.len() as f64 + 0.6),
                    (0.0, ymax),
                )
                .categories(&names)
                .with(Item::Bars { label: Some("μ*".into()), bars, color: PALETTE[0].into() })
                .with(Item::Points { label: Some("σ".into()), points: sig, color: PALETTE[1].into() }),
            );
        }
        let keys =
            names.iter().zip(&self.factors).map(|(l, f)| format!("{l} = {}", f.key)).collect::<Vec<_>>().join("; ");
        Section {
            id: "morris".into(),
            title: "Morris screening".into(),
            paragraphs: vec![format!(
                "{} trajectories of {} points on a {}-level grid, {} campaigns of {} E0 trials and {} E2 pairs each, all from master seed {} (common random numbers: the points differ only in the factors).",
                plan.morris.trajectories,
                self.factors.len() + 1,
                plan.morris.levels,
                plan.morris.trajectories as usize * (self.factors.len() + 1),
                plan.campaign.e0_trials,
                plan.campaign.pairs,
                plan.seed
            )],
            tables: vec![morris_t],
            figures: vec![Figure {
                name: "morris".into(),
                caption: format!(
                    "μ* (bars) and σ (dots) of each factor on each output, relative to the output's largest μ*. Factors: {keys}."
                ),
                panels,
                columns: 2,
            }],
        }
    }

    fn sobol_section(&self, plan: &Plan) -> Option<Section> {
        let sobol = self.sobol.as_ref()?;
        let chosen: Vec<&Factor> = self.sobol_factors.iter().map(|&j| &self.factors[j]).collect();
        let cnames = labels(&chosen);
        let mut t = Table::new(
            "sobol",
            "Sobol' first-order (S1) and total (ST) indices of the factors the screen passed on, with the half-widths of their 95 % bootstrap intervals; the dummy changes only the campaign's seed, so its indices are the noise floor.",
            &["output", "factor", "s1", "s1_conf", "st", "st_conf"],
            true,
        );
        let mut panels = Vec::new();
        for (k, out) in plan.outputs.iter().enumerate() {
            let s = &sobol[k];
            for (j, f) in chosen.iter().enumerate() {
                t.push(vec![
                    out.clone(),
                    f.key.clone(),
                    format!("{:.4}", s.s1[j]),
                    format!("{:.4}", s.s1_conf[j]),
                    format!("{:.4}", s.st[j]),
                    format!("{:.4}", s.st_conf[j]),
                ]);
            }
            let b1 = (0..chosen.len()).map(|j| (j as f64 + 0.6, j as f64 + 1.0, s.s1[j].max(0.0))).collect();
            let bt = (0..chosen.len()).map(|j| (j as f64 + 1.0, j as f64 + 1.4, s.st[j].max(0.0))).collect();
            let ymax = s.st.iter().chain(&s.s1).fold(1.0f64, |a, &b| a.max(b)) * 1.1;
            panels.push(
                Plot::new(out, "factor", "Sobol' index", (0.4, chosen.len() as f64 + 0.6), (0.0, ymax))
                    .categories(&cnames)
                    .with(Item::Bars { label: Some("S1".into()), bars: b1, color: PALETTE[0].into() })
                    .with(Item::Bars { label: Some("ST".into()), bars: bt, color: PALETTE[2].into() }),
            );
        }
        Some(Section {
            id: "sobol".into(),
            title: "Sobol' indices".into(),
            paragraphs: vec![format!(
                "Saltelli's design with N = {} base points over {} factors (the dummy included): {} campaigns.",
                plan.sobol.n,
                chosen.len(),
                plan.sobol.n as usize * (chosen.len() + 2)
            )],
            tables: vec![t],
            figures: vec![Figure {
                name: "sobol".into(),
                caption: format!(
                    "First-order (S1) and total (ST) Sobol' indices of each factor on each output. Factors: {}.",
                    cnames.iter().zip(&chosen).map(|(l, f)| format!("{l} = {}", f.key)).collect::<Vec<_>>().join("; ")
                ),
                panels,
                columns: 2,
            }],
        })
    }

    fn points_section(&self, plan: &Plan) -> Section {
        let mut header: Vec<String> = vec!["design".into()];
        header.extend(self.factors.iter().map(|f| f.key.clone()));
        header.extend(plan.outputs.iter().cloned());
        let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
        let mut runs = Table::new(
            "points",
            "Every point evaluated: its factors' values and its campaign's outputs (empty: no data).",
            &hdr,
            false,
        );
        for p in &self.points {
            let mut row = vec![p.design.to_string()];
            row.extend(
                self.factors.iter().zip(&p.unit).map(|(f, x)| x.map(|x| format!("{}", f.value(x))).unwrap_or_default()),
            );
            row.extend(p.outputs.iter().map(|v| v.map(|x| format!("{x}")).unwrap_or_default()));
            runs.push(row);
        }
        Section { id: "points".into(), title: "Points".into(), paragraphs: vec![], tables: vec![runs], figures: vec![] }
    }
}

pub use preyswarm_sim::output::fnv1a;
