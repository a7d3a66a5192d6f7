//! A campaign of the study: E0 trials, E1's two rules and E2's pairs, run in parallel from
//! one master seed, with the logs the base received. The reproduce module analyses one
//! into the report, the ranges module repeats it under many seeds, and the sensitivity
//! plans run one per point.

use crate::analysis::{self, Pair};
use crate::logs::{LogError, RunLogs};
use preyswarm_sim::campaign::{Experiment, Progress, draw_team, run_all, run_seed};
use preyswarm_sim::config::{Checked, ConfigError, Loaded};
use preyswarm_sim::{RunError, RunOptions};
use std::fmt;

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

/// The keys a campaign sets itself, with why: a `--set` of one of them (or of a table
/// holding one) is refused rather than recorded and ignored.
pub const CONTROLLED: [(&str, &str); 7] = [
    ("colony.robots", "each run has the campaign's team (4 robots, 1 in E0)"),
    ("colony.members", "the campaign draws each pair's team from the pool"),
    ("colony.pool_seed", "the campaign's pool comes from its master seed (--seed)"),
    ("colony.start", "E0 starts searching, the other experiments resting"),
    ("leaving.rule", "each experiment has its own rule (VDR, FDR, constant)"),
    ("run.stop", "E0 stops when the prey is found, the others at run.duration"),
    ("run.seed", "every run's seed comes from the master seed (--seed)"),
];

/// Refuses a `--set` the campaign would override: the key, why, and what to do instead.
pub fn check_sets(o: &ReproduceOptions) -> Result<(), ReproduceError> {
    for s in &o.sets {
        let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim();
        let hit = |c: &str| c == key || c.strip_prefix(key).is_some_and(|rest| rest.starts_with('.'));
        let t_l = o.t_l_from_e0.then_some(("controller.t_l", "--t-l-from-e0 sets T_L from E0"));
        if let Some((c, why)) = CONTROLLED.iter().copied().chain(t_l).find(|(c, _)| hit(c)) {
            return Err(ReproduceError::Invalid(format!(
                "--set {}: the campaign sets {c} itself ({why}); run single experiments with `preyswarm run` to change it",
                preyswarm_sim::config::shorten(s)
            )));
        }
    }
    Ok(())
}

/// Runs a campaign's E0, E1 (when `with_e1`) and E2 in parallel.
pub fn run_campaign(o: &ReproduceOptions, with_e1: bool) -> Result<Campaign, ReproduceError> {
    check_sets(o)?;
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
        let progress = Progress::new("E0", n0, o.quiet);
        let e0 = run_all(&e0_jobs, RunOptions::default(), o.threads, &progress, keep)?;
        let times: Vec<f64> = analysis::e0::found(&e0, e0_cap_s);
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
    let progress = Progress::new("campaign", jobs.len(), o.quiet);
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
