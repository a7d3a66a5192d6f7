//! The study's whole campaign, and the analysis of logs from anywhere.
//!
//! [`reproduce`] runs E0 (time to find a prey), E1 (FDR against VDR) and E2 (ten pairs of
//! base and control runs by default) from one master seed, in parallel, and analyses them
//! from the robots' uploaded logs into a [`Report`]. [`analyse_dirs`] makes the E2 part of
//! the same report from run directories that anything may have produced.

use crate::analysis::{self, Pair};
use crate::logs::{LogError, RunLogs};
use crate::metrics::{METRICS, Metrics, THESIS};
use preyswarm_report::{Figure, Item, PALETTE, Plot, Report, Section, Table};
use preyswarm_sim::campaign::{Experiment, Progress, draw_team, run_all, run_seed};
use preyswarm_sim::config::{Checked, ConfigError, Loaded};
use preyswarm_sim::{RunError, RunOptions};
use serde_json::json;
use std::fmt;
use std::path::PathBuf;

/// What a campaign is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct ReproduceOptions {
    /// Pairs of E2 (ten in the thesis).
    pub pairs: u32,
    /// The master seed.
    pub seed: u64,
    /// Threads (all cores when `None`); results do not depend on it.
    pub threads: Option<usize>,
    /// Silence the progress line.
    pub quiet: bool,
    /// Trials of E0.
    pub e0_trials: u32,
    /// Robots in the pool.
    pub pool: u32,
    /// Robots drawn from the pool for each pair.
    pub team: u32,
    /// Overrides applied to every preset of the campaign.
    pub sets: Vec<String>,
    /// Run E0 first and give E1 and E2 the T_L it implies (the geometric median of its
    /// times to find), as the thesis's protocol did; otherwise T_L is the configuration's
    /// (228 s).
    pub t_l_from_e0: bool,
}

impl Default for ReproduceOptions {
    fn default() -> Self {
        ReproduceOptions {
            pairs: 10,
            seed: 1,
            threads: None,
            quiet: false,
            e0_trials: 15,
            pool: 6,
            team: 4,
            sets: Vec::new(),
            t_l_from_e0: false,
        }
    }
}

/// Why a campaign or an analysis could not be made.
#[derive(Debug)]
pub enum ReproduceError {
    /// A configuration was refused.
    Config(ConfigError),
    /// A run could not start.
    Run(RunError),
    /// A log could not be read.
    Log(LogError),
    /// The request does not make sense (what is wrong).
    Invalid(String),
}

impl fmt::Display for ReproduceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReproduceError::Config(e) => e.fmt(f),
            ReproduceError::Run(e) => e.fmt(f),
            ReproduceError::Log(e) => e.fmt(f),
            ReproduceError::Invalid(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for ReproduceError {}

impl From<ConfigError> for ReproduceError {
    fn from(e: ConfigError) -> Self {
        ReproduceError::Config(e)
    }
}
impl From<RunError> for ReproduceError {
    fn from(e: RunError) -> Self {
        ReproduceError::Run(e)
    }
}
impl From<LogError> for ReproduceError {
    fn from(e: LogError) -> Self {
        ReproduceError::Log(e)
    }
}

fn preset(name: &str, o: &ReproduceOptions, extra: &[String]) -> Result<Checked, ConfigError> {
    let mut sets = o.sets.clone();
    sets.extend_from_slice(extra);
    // The campaign's pool: MindK is the same robot in every run.
    sets.push(format!("colony.pool_seed={}", o.seed));
    Ok(Loaded::preset(name, &sets)?.config)
}

fn members(ids: &[u32]) -> String {
    format!("colony.members=[{}]", ids.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(","))
}

/// A campaign's runs, as the base received their logs, in the order of the study.
pub struct Campaign {
    /// The E0 trials.
    pub e0: Vec<RunLogs>,
    /// The E0 trials' longest search (the time-to-find preset's duration), in seconds.
    pub e0_cap_s: f64,
    /// E1's VDR and FDR runs, if the campaign ran E1.
    pub e1: Option<(RunLogs, RunLogs)>,
    /// The prey E1 placed at the start.
    pub e1_initial_prey: u32,
    /// E2's pairs: (base, control).
    pub e2: Vec<(RunLogs, RunLogs)>,
    /// The pool numbers of each pair's team.
    pub teams: Vec<Vec<u32>>,
    /// The configuration of the first run of each kind, by preset name.
    pub configurations: Vec<(&'static str, Checked)>,
    /// The T_L E1 and E2 ran with, in seconds, if E0 set it (`t_l_from_e0`).
    pub t_l_from_e0: Option<f64>,
}

impl Campaign {
    /// The pairs of E2 as the analyses take them.
    pub fn pairs(&self) -> Vec<Pair<'_>> {
        self.e2.iter().map(|(base, control)| Pair { base, control }).collect()
    }
}

/// Runs a campaign's E0, E1 (when `with_e1`) and E2 in parallel.
pub fn run_campaign(o: &ReproduceOptions, with_e1: bool) -> Result<Campaign, ReproduceError> {
    if o.pairs == 0 || o.e0_trials == 0 {
        return Err(ReproduceError::Invalid("--pairs and the number of E0 trials must be at least 1".into()));
    }
    if o.team == 0 || o.team > o.pool {
        return Err(ReproduceError::Invalid(format!("a team of {} cannot be drawn from a pool of {}", o.team, o.pool)));
    }
    let team_size = format!("colony.robots={}", o.team);
    let mut e0_jobs: Vec<(Checked, u64)> = Vec::new();
    for t in 0..o.e0_trials {
        let id = t % o.pool + 1;
        e0_jobs.push((
            preset("thesis-time-to-find", o, &["colony.robots=1".into(), members(&[id])])?,
            run_seed(o.seed, Experiment::TimeToFind, t as u64),
        ));
    }
    let n0 = o.e0_trials as usize;
    let e0_cap_s = e0_jobs[0].0.run.duration;
    let keep = |i: usize, _: &Checked, r: preyswarm_sim::RunResult| RunLogs::from_result(&r, &format!("run {}", i + 1));
    // With T_L from E0, E0 runs first and the rest waits for its answer.
    let (mut early, t_l) = if o.t_l_from_e0 {
        let progress = Progress::new(n0, o.quiet);
        let e0 = run_all(&e0_jobs, RunOptions::default(), o.threads, &progress, keep)?;
        let times: Vec<f64> = analysis::e0::found(&e0, e0_cap_s).into_iter().map(|x| x.1).collect();
        if times.is_empty() {
            return Err(ReproduceError::Invalid(
                "--t-l-from-e0: no E0 trial found its prey, so E0 implies no T_L".into(),
            ));
        }
        (Some(e0), Some(crate::stats::Geometric::with_mean(crate::stats::mean(&times)).median()))
    } else {
        (None, None)
    };
    let mut extra = vec![team_size];
    if let Some(t) = t_l {
        extra.push(format!("controller.t_l={t:?}"));
    }
    let with = |more: &[String]| -> Vec<String> { extra.iter().cloned().chain(more.iter().cloned()).collect() };
    let mut jobs: Vec<(Checked, u64)> = if early.is_some() { Vec::new() } else { e0_jobs.clone() };
    let e1_team: Vec<u32> = (1..=o.team).collect();
    let rules: &[&'static str] = if with_e1 { &["thesis-vdr", "thesis-fdr"] } else { &[] };
    for rule in rules {
        jobs.push((preset(rule, o, &with(&[members(&e1_team)]))?, run_seed(o.seed, Experiment::Rules, 0)));
    }
    let mut teams = Vec::new();
    for p in 0..o.pairs {
        let team = draw_team(o.seed, p as u64, o.pool, o.team);
        let seed = run_seed(o.seed, Experiment::Efficiency, p as u64);
        jobs.push((preset("thesis-efficiency", o, &with(&[members(&team)]))?, seed));
        jobs.push((preset("thesis-control", o, &with(&[members(&team)]))?, seed));
        teams.push(team);
    }
    let progress = Progress::new(jobs.len(), o.quiet);
    let mut logs = run_all(&jobs, RunOptions::default(), o.threads, &progress, keep)?.into_iter();
    let e0: Vec<RunLogs> = match early.take() {
        Some(e0) => e0,
        None => logs.by_ref().take(n0).collect(),
    };
    let e1 = if with_e1 { logs.next().zip(logs.next()) } else { None };
    let mut e2 = Vec::new();
    while let (Some(b), Some(c)) = (logs.next(), logs.next()) {
        e2.push((b, c));
    }
    let first = if t_l.is_some() { 0 } else { n0 };
    let e2_at = first + rules.len();
    let mut configurations = vec![("thesis-time-to-find", e0_jobs[0].0.clone())];
    for (k, rule) in rules.iter().enumerate() {
        configurations.push((rule, jobs[first + k].0.clone()));
    }
    configurations.push(("thesis-efficiency", jobs[e2_at].0.clone()));
    configurations.push(("thesis-control", jobs[e2_at + 1].0.clone()));
    Ok(Campaign {
        e0,
        e0_cap_s,
        e1,
        e1_initial_prey: if with_e1 { jobs[first].0.prey.initial } else { 0 },
        e2,
        teams,
        configurations,
        t_l_from_e0: t_l,
    })
}

/// Runs the campaign and analyses it.
pub fn reproduce(o: &ReproduceOptions) -> Result<Report, ReproduceError> {
    let c = run_campaign(o, true)?;
    let (e0, t_l) = analysis::e0(&c.e0, c.e0_cap_s);
    let (vdr, fdr) = c.e1.as_ref().expect("the campaign ran E1");
    let e1 = analysis::e1(vdr, fdr, c.e1_initial_prey);
    let pairs = c.pairs();
    let (e2, findings) = analysis::e2(&pairs, o.seed);
    let mut sections = vec![e0, e1];
    sections.extend(e2);
    sections.push(analysis::hypotheses(&findings));
    sections.push(crate::model::ModelParams::default().section());
    let intro = vec![
        format!(
            "A simulated campaign of the experiments of *Prey Retrieval by a Swarm of Robots*: E0 ({} trials), E1 (one VDR and one FDR run), E2 ({} pairs of base and control runs, teams of {} drawn from a pool of {} robots). Master seed {}; preyswarm {}. Every analysis is computed from the event logs the robots uploaded to the base{}.",
            o.e0_trials,
            o.pairs,
            o.team,
            o.pool,
            o.seed,
            crate::VERSION,
            if c.configurations[0].1.uplink.enabled {
                " over the simulated infrared link"
            } else {
                " (taken directly: the link is switched off)"
            }
        ),
        format!(
            "The thesis's sections map as follows: E0 is its measurement of the time to find a prey and the choice of T_L (here T_L = {}); E1 its comparison of the Fixed and Variable Delta Rules; E2 its efficiency experiment and the analyses of efficiency, performance, activity, task allocation and individual capabilities; the last section states the three hypotheses with this campaign's evidence.",
            t_l.map(|t| format!("{t:.0} s")).unwrap_or_else(|| "undetermined".into())
        ),
        match c.t_l_from_e0 {
            Some(t) => format!(
                "E1 and E2 ran with the T_L this campaign's E0 implies, **{t:.0} s** (`--t-l-from-e0`), where the thesis used 228 s."
            ),
            None => format!(
                "E1 and E2 ran with T_L = {:.0} s, the thesis's; `--t-l-from-e0` gives them the T_L of E0 instead, as the thesis's protocol prescribes.",
                c.configurations.last().map_or(228.0, |x| x.1.controller.t_l)
            ),
        },
    ];
    let configs: serde_json::Map<String, serde_json::Value> = c
        .configurations
        .iter()
        .map(|(k, c)| (k.to_string(), serde_json::to_value(c).expect("configurations serialise")))
        .collect();
    let manifest = json!({
        "preyswarm_version": crate::VERSION,
        "seed": o.seed,
        "pairs": o.pairs,
        "e0_trials": o.e0_trials,
        "pool": o.pool,
        "teams": c.teams,
        "t_l_from_e0": c.t_l_from_e0,
        "overrides": o.sets,
        "configurations": configs,
        "note": "configurations are those of the first run of each kind; teams list the pool numbers of each pair",
    });
    Ok(Report { title: "preyswarm — reproduction of the prey-retrieval study".into(), intro, sections, manifest })
}

/// E0 from a file of measured trials (see [`crate::logs::parse_trials`]): the geometric
/// fit, the KS test and the T_L they imply, as for simulated trials.
pub fn analyse_e0(path: &std::path::Path) -> Result<Section, ReproduceError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        ReproduceError::Log(LogError { file: file.clone(), line: None, message: format!("cannot read: {e}") })
    })?;
    let trials = crate::logs::parse_trials(&text, &file)?;
    Ok(analysis::e0::e0_of(&trials, &analysis::e0::Trials::Measured { file }).0)
}

/// The E2 analyses of run directories: the i-th base with the i-th control.
pub fn analyse_dirs(base: &[PathBuf], control: &[PathBuf], seed: u64) -> Result<Report, ReproduceError> {
    if base.is_empty() || base.len() != control.len() {
        return Err(ReproduceError::Invalid(format!(
            "give as many --control directories as --base directories (got {} and {}); the i-th of each make a pair",
            base.len(),
            control.len()
        )));
    }
    let read = |d: &PathBuf| RunLogs::read_dir(d);
    let b: Vec<RunLogs> = base.iter().map(read).collect::<Result<_, _>>()?;
    let c: Vec<RunLogs> = control.iter().map(read).collect::<Result<_, _>>()?;
    let pairs: Vec<Pair<'_>> = b.iter().zip(&c).map(|(base, control)| Pair { base, control }).collect();
    let (e2, findings) = analysis::e2(&pairs, seed);
    let mut sections: Vec<Section> = e2;
    sections.push(analysis::hypotheses(&findings));
    let intro = vec![format!(
        "The E2 analyses of {} pairs of run directories (base: {}; control: {}), computed from their `events.csv` logs.",
        pairs.len(),
        base.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
        control.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )];
    let manifest = json!({
        "preyswarm_version": crate::VERSION,
        "seed": seed,
        "base": base.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "control": control.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    Ok(Report { title: "preyswarm — analysis of paired runs".into(), intro, sections, manifest })
}

/// The `q`-quantile of sorted values, interpolating linearly between order statistics (as
/// numpy's and R's default, type 7).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// The headline figures of `campaigns` campaigns like `o`'s, under the master seeds
/// `o.seed`, `o.seed + 1`, …: each metric's 2.5, 50 and 97.5 % quantiles across them, beside
/// the thesis's measurement where it is calibration data. This is how much a study of
/// `o.pairs` pairs can vary from one campaign to the next.
pub fn ranges(o: &ReproduceOptions, campaigns: u32) -> Result<(Section, Vec<Metrics>), ReproduceError> {
    use rayon::prelude::*;
    if campaigns == 0 || campaigns > 100_000 {
        return Err(ReproduceError::Invalid(format!("--campaigns {campaigns}: from 1 to 100000")));
    }
    let progress = Progress::new(campaigns as usize, o.quiet);
    let all: Vec<Metrics> = (0..campaigns as u64)
        .into_par_iter()
        .map(|k| {
            let ok = ReproduceOptions { seed: o.seed.wrapping_add(k), quiet: true, ..o.clone() };
            let m = Metrics::of(&run_campaign(&ok, true)?, ok.seed);
            progress.tick();
            Ok(m)
        })
        .collect::<Result<_, ReproduceError>>()?;
    let mut panels = Vec::new();
    let mut t = Table::new(
        "validation_ranges",
        &format!(
            "Each headline figure over {campaigns} campaigns of {} E0 trials, E1 and {} E2 pairs (master seeds {} to {}): its 2.5, 50 and 97.5 % quantiles across the campaigns that have it, and the thesis's measurement where it is calibration data, with whether it lies inside the 95 % range.",
            o.e0_trials,
            o.pairs,
            o.seed,
            o.seed.wrapping_add(campaigns as u64 - 1)
        ),
        &["metric", "meaning", "campaigns", "p2_5", "median", "p97_5", "thesis", "thesis_inside"],
        true,
    );
    for (k, (name, meaning)) in METRICS.iter().enumerate() {
        let mut v: Vec<f64> = all.iter().filter_map(|m| m.values[k]).collect();
        v.sort_by(f64::total_cmp);
        let thesis = THESIS.iter().find(|x| x.0 == *name).map(|x| x.1);
        let q = |p: f64| if v.is_empty() { String::new() } else { format!("{:.4}", quantile(&v, p)) };
        let inside = match thesis {
            Some(x) if !v.is_empty() => (quantile(&v, 0.025) <= x && x <= quantile(&v, 0.975)).to_string(),
            _ => String::new(),
        };
        t.push(vec![
            name.to_string(),
            meaning.to_string(),
            v.len().to_string(),
            q(0.025),
            q(0.5),
            q(0.975),
            thesis.map(|x| format!("{x:.4}")).unwrap_or_default(),
            inside,
        ]);
        if !v.is_empty() {
            panels.push(range_panel(name, &v, thesis));
        }
    }
    let section = Section {
        id: "validation".into(),
        title: "How much a campaign varies".into(),
        paragraphs: vec![format!(
            "The same campaign under {campaigns} master seeds: new prey, new teams and a new pool of robots each time. A study of {} pairs, as the thesis's, can give any value in these ranges. The thesis's measurements are shown for the calibration data only (E0 and the control colony); whatever the adaptive runs give is reported as it comes out.",
            o.pairs
        )],
        tables: vec![t],
        figures: vec![Figure {
            name: "validation_ranges".into(),
            caption: format!(
                "Each headline figure across {campaigns} campaigns: histogram, its 2.5 and 97.5 % quantiles (dashed grey), and the thesis's measurement where it is calibration data (black)."
            ),
            panels,
            columns: 3,
        }],
    };
    Ok((section, all))
}

/// A histogram of one metric across campaigns, with its 95 % range and the thesis's value.
fn range_panel(name: &str, sorted: &[f64], thesis: Option<f64>) -> Plot {
    let (lo, hi) = (quantile(sorted, 0.0), quantile(sorted, 1.0));
    let (lo, hi) = match thesis {
        Some(x) => (lo.min(x), hi.max(x)),
        None => (lo, hi),
    };
    // A figure the same in every campaign still gets an axis a reader can see.
    let pad = if hi > lo { (hi - lo) * 0.05 } else { (lo.abs() * 0.1).max(1.0) };
    let (x0, x1) = (lo - pad, hi + pad);
    let bins = 20usize;
    let width = (x1 - x0) / bins as f64;
    let mut counts = vec![0u32; bins];
    for &v in sorted {
        counts[(((v - x0) / width) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1) as f64;
    let bars = counts
        .iter()
        .enumerate()
        .map(|(k, &c)| (x0 + k as f64 * width, x0 + (k + 1) as f64 * width, c as f64))
        .collect();
    let mut plot = Plot::new(name, name, "campaigns", (x0, x1), (0.0, top * 1.25 + 0.5))
        .with(Item::Bars { label: None, bars, color: PALETTE[0].into() })
        .with(Item::VLine { label: None, x: quantile(sorted, 0.025), color: "#999999".into() })
        .with(Item::VLine { label: None, x: quantile(sorted, 0.975), color: "#999999".into() });
    if let Some(x) = thesis {
        plot = plot.with(Item::VLine { label: Some(format!("thesis {x:.3}")), x, color: PALETTE[7].into() });
    }
    plot
}
