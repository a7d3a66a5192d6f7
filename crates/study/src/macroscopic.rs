//! A macroscopic model of the colony (docs/model.md §7.15): rate equations for the expected
//! number of robots in each state and of prey in the arena, in the style of the
//! probabilistic finite-state-machine models of Martinoli and of Lerman and Galstyan.
//!
//! One robot is a probability distribution over (activity, trip clock, P_l, streak): activity
//! resting, searching, homing with a prey (Retrieve and Deposit) or returning without one
//! (GiveUp); the clock's stage for a robot on a trip; its P_l among the values the rule can
//! reach from P_init; and for VDR the length of its current run of successes or failures. The colony's expected counts are N times that distribution
//! (the robots are exchangeable and start alike), coupled through the free prey F:
//!
//! - rest → search at rate P_l / exit_period (the mean rest of once-a-second draws);
//! - search → homing at rate α F: α, the rate at which one searcher finds a given prey, is
//!   E0's (one robot, one prey);
//! - the trip's clock: from the exit, the robot's time since it left runs through an Erlang
//!   chain of [`STAGES`] stages of mean T_L / [`STAGES`] each, through searching and homing
//!   alike (the robot's own timer does not stop while it pulls a prey it may lose); a
//!   search whose clock passes the last stage has reached T_L and returns;
//! - homing ends at rate 1 / τ_h: with probability 1 − λ in the nest, to rest with the rule's
//!   update for a success; with probability λ with the prey lost on the way (slipped from the
//!   gripper), back to searching and the prey back among the free ones;
//! - returning → rest at 1 / τ_g, with the rule's update for a failure;
//! - dF/dt = φ(t) − α F S + (λ / τ_h) H − β F, bursts added when they fall; prey in the arena
//!   F + H (held on the way home).
//!
//! Under VDR the distribution over (level, streak) is the approximation of the P_l dynamics:
//! it keeps the spread between foragers and loafers that a mean P_l would lose (the leaving
//! flux is concave in P_l, so a colony split into P_max and P_min robots leaves far less
//! often than one at their mean). It is integrated by a documented fixed-step RK4.

use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table};
use preyswarm_robot::{RuleKind, State};
use preyswarm_sim::RunResult;
use preyswarm_sim::config::Checked;
use preyswarm_world::params::PreyParams;
use preyswarm_world::prey::rate_at;

/// The RK4 step, in seconds.
pub const DT: f64 = 0.25;

/// The measured quantities the model's rates come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    /// α, per second per prey per searcher: E0's successes over its total search time.
    pub alpha: f64,
    /// τ_h, the mean length of a homing episode (Retrieve and Deposit), in seconds, whether
    /// it ends in the nest or with the prey lost.
    pub homing_s: f64,
    /// λ, the share of homing episodes that end with the prey lost, back in Search.
    pub loss: f64,
    /// τ_g, the mean time from giving up to rest (GiveUp), in seconds.
    pub returning_s: f64,
}

/// How [`Rates`] were measured, with the counts behind them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The rates.
    pub rates: Rates,
    /// E0 trials, and how many found their prey before the trial's end.
    pub e0: (usize, usize),
    /// Homing episodes measured, and those of them that ended back in Search (the prey lost
    /// on the way).
    pub homing: (usize, usize),
    /// Returning episodes measured.
    pub returning: usize,
}

/// α from E0 trials: each trial's time until its gripper first closed on the prey, or
/// `None` if it never did before the trial ended at `limit_s`. The maximum-likelihood rate
/// of an exponential time to find, censored at the limit: found / Σ min(t, limit).
pub fn alpha_from_e0(times: &[Option<f64>], limit_s: f64) -> Option<f64> {
    let found = times.iter().filter(|t| t.is_some()).count();
    let exposure: f64 = times.iter().map(|t| t.unwrap_or(limit_s).min(limit_s)).sum();
    (found > 0 && exposure > 0.0).then(|| found as f64 / exposure)
}

/// The episodes of one robot's states, second by second: (state, whole seconds in it, the
/// state after it), for every run of one state that ends inside the series. Homing is
/// Retrieve followed by Deposit, counted as one episode.
pub fn episodes(states: &[State]) -> Vec<(State, u32, State)> {
    let group = |s: State| if s == State::Deposit { State::Retrieve } else { s };
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..states.len() {
        if group(states[k]) != group(states[k - 1]) {
            out.push((group(states[k - 1]), (k - start) as u32, states[k]));
            start = k;
        }
    }
    out
}

/// τ_h, λ and τ_g from runs' time series (one row per second, every robot's state): the
/// mean length of the homing episodes, the share of them that end back in Search, and the
/// mean length of the GiveUp episodes that end in rest. Episodes cut by a run's end are
/// left out. Returns (τ_h, λ, homing episodes, of them lost, τ_g, returning episodes).
pub fn times_from_runs(runs: &[RunResult]) -> (Option<f64>, Option<f64>, usize, usize, Option<f64>, usize) {
    let (mut home, mut lost, mut back) = (Vec::new(), 0, Vec::new());
    for r in runs {
        let robots = r.timeseries.first().map_or(0, |row| row.robot_states.len());
        for i in 0..robots {
            let states: Vec<State> = r.timeseries.iter().map(|row| row.robot_states[i]).collect();
            for (s, len, next) in episodes(&states) {
                match (s, next) {
                    (State::Retrieve, State::Rest) => home.push(len as f64),
                    (State::Retrieve, _) => {
                        home.push(len as f64);
                        lost += 1;
                    }
                    (State::GiveUp, State::Rest) => back.push(len as f64),
                    _ => {}
                }
            }
        }
    }
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let loss = (!home.is_empty()).then(|| lost as f64 / home.len() as f64);
    (mean(&home), loss, home.len(), lost, mean(&back), back.len())
}

/// Stages of the trip's clock: a search's deadline T_L becomes an Erlang chain of this
/// many stages of mean T_L / STAGES each (the linear chain trick), so the time since exit
/// runs on through a homing episode, as the robot's own timer does.
pub const STAGES: usize = 20;

/// The model for one colony: its constants and the states it integrates.
#[derive(Clone, Debug)]
pub struct Model {
    robots: f64,
    prey: PreyParams,
    t_l: f64,
    exit_period: f64,
    rates: Rates,
    /// P_l of each cell, a (level, streak) pair the rule can reach from its start.
    p: Vec<f64>,
    /// The cell after a success, and after a failure, of each cell.
    after_success: Vec<usize>,
    after_failure: Vec<usize>,
}

/// Expected counts at one second of the run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counts {
    /// Seconds since the start.
    pub time_s: f64,
    /// Robots resting.
    pub resting: f64,
    /// Robots searching.
    pub searching: f64,
    /// Robots homing with a prey.
    pub homing: f64,
    /// Robots returning without one.
    pub returning: f64,
    /// Prey in the arena: free, or held by a robot on its way home.
    pub prey_in_arena: f64,
    /// The colony's mean P_l.
    pub mean_p_leave: f64,
}

impl Model {
    /// The model of `config`'s colony with `rates`; `Err` for a rule it does not cover.
    pub fn new(config: &Checked, rates: Rates) -> Result<Model, String> {
        let l = config.leaving;
        let update = |(p, s): (f64, i64), success: bool| -> (f64, i64) {
            match l.rule {
                RuleKind::Vdr => {
                    let s = if success {
                        if s > 0 { s + 1 } else { 1 }
                    } else if s < 0 {
                        s - 1
                    } else {
                        -1
                    };
                    ((p + s as f64 * l.delta).clamp(l.p_min, l.p_max), s)
                }
                RuleKind::Fdr => ((p + if success { l.delta } else { -l.delta }).clamp(l.p_min, l.p_max), 0),
                _ => (p, 0),
            }
        };
        let start = match l.rule {
            RuleKind::Vdr | RuleKind::Fdr => (l.p_init, 0),
            RuleKind::Constant => (l.constant_p, 0),
            other => {
                return Err(format!(
                    "the macroscopic model covers the rules vdr, fdr and constant, not `{}`",
                    other.name()
                ));
            }
        };
        // The cells the rule reaches from its start: P_l (to 1e-9) and the streak, capped where
        // a longer streak's step already spans [P_min, P_max].
        let cap = if l.delta > 0.0 { ((l.p_max - l.p_min) / l.delta).ceil() as i64 + 1 } else { 1 };
        let key = |(p, s): (f64, i64)| ((p * 1e9).round() as i64, s.clamp(-cap, cap));
        let mut cells: Vec<(f64, i64)> = vec![start];
        let (mut after_success, mut after_failure) = (Vec::new(), Vec::new());
        let mut k = 0;
        while k < cells.len() {
            for success in [true, false] {
                let (p, s) = update(cells[k], success);
                let next = (p, s.clamp(-cap, cap));
                let at = match cells.iter().position(|&c| key(c) == key(next)) {
                    Some(i) => i,
                    None => {
                        cells.push(next);
                        cells.len() - 1
                    }
                };
                if success { after_success.push(at) } else { after_failure.push(at) }
            }
            k += 1;
            if cells.len() > 100_000 {
                return Err("the rule's P_l reaches too many values for the macroscopic model".into());
            }
        }
        Ok(Model {
            robots: config.colony.robots as f64,
            prey: config.prey.clone(),
            t_l: config.controller.t_l,
            exit_period: config.controller.exit_period,
            rates,
            p: cells.iter().map(|c| c.0).collect(),
            after_success,
            after_failure,
        })
    }

    /// The (P_l, streak) cells the rule reaches.
    pub fn cells(&self) -> usize {
        self.p.len()
    }

    /// The length of the state vector: per cell, resting, [`STAGES`] searching stages,
    /// `STAGES + 1` homing stages (the last: past T_L) and returning; then the free prey.
    pub fn len(&self) -> usize {
        self.cells() * (2 * STAGES + 3) + 1
    }

    /// Whether the model has no cells (never: a rule has its start).
    pub fn is_empty(&self) -> bool {
        self.p.is_empty()
    }

    fn rest(&self, c: usize) -> usize {
        c
    }
    fn search(&self, c: usize, i: usize) -> usize {
        self.cells() + c * STAGES + i
    }
    fn homing(&self, c: usize, i: usize) -> usize {
        self.cells() * (1 + STAGES) + c * (STAGES + 1) + i
    }
    fn returning(&self, c: usize) -> usize {
        self.cells() * (2 * STAGES + 2) + c
    }

    /// The state at time 0: every robot resting at its start, the initial prey free.
    pub fn start(&self) -> Vec<f64> {
        let mut y = vec![0.0; self.len()];
        y[self.rest(0)] = 1.0;
        y[self.len() - 1] = self.prey.initial as f64;
        y
    }

    /// The time derivative of `y` at time `t`, into `d`.
    fn derivative(&self, t: f64, y: &[f64], d: &mut [f64]) {
        d.iter_mut().for_each(|v| *v = 0.0);
        let prey = y[self.len() - 1].max(0.0);
        let find = self.rates.alpha * prey;
        let age = STAGES as f64 / self.t_l;
        let end = 1.0 / self.rates.homing_s;
        let (home, drop) = (end * (1.0 - self.rates.loss), end * self.rates.loss);
        let back = 1.0 / self.rates.returning_s;
        let (mut found, mut dropped) = (0.0, 0.0);
        for c in 0..self.cells() {
            let leave = self.p[c] / self.exit_period * y[self.rest(c)];
            d[self.rest(c)] -= leave;
            d[self.search(c, 0)] += leave;
            for i in 0..STAGES {
                let (s, h) = (y[self.search(c, i)], y[self.homing(c, i)]);
                d[self.search(c, i)] -= (find + age) * s;
                d[self.homing(c, i)] += find * s;
                found += find * s;
                // The clock runs on: a search past its last stage has reached T_L.
                if i + 1 < STAGES {
                    d[self.search(c, i + 1)] += age * s;
                } else {
                    d[self.returning(c)] += age * s;
                }
                d[self.homing(c, i)] -= (end + age) * h;
                d[self.homing(c, i + 1)] += age * h;
                d[self.search(c, i)] += drop * h;
            }
            // Past T_L on the way home: a prey lost there ends the search at once.
            let h = y[self.homing(c, STAGES)];
            d[self.homing(c, STAGES)] -= end * h;
            d[self.returning(c)] += drop * h;
            for i in 0..=STAGES {
                let h = y[self.homing(c, i)];
                d[self.rest(self.after_success[c])] += home * h;
                dropped += drop * h;
            }
            let r = y[self.returning(c)];
            d[self.returning(c)] -= back * r;
            d[self.rest(self.after_failure[c])] += back * r;
        }
        let beta = if self.prey.lifetime > 0.0 { 1.0 / self.prey.lifetime } else { 0.0 };
        d[self.len() - 1] = rate_at(&self.prey, t) - (found - dropped) * self.robots - beta * prey;
    }

    /// The expected counts of state `y` at time `t`.
    pub fn counts(&self, t: f64, y: &[f64]) -> Counts {
        let n = self.robots;
        let (mut c_out, mut mean_p) = (Counts { time_s: t, ..Counts::default() }, 0.0);
        for c in 0..self.cells() {
            let rest = y[self.rest(c)];
            let search: f64 = (0..STAGES).map(|i| y[self.search(c, i)]).sum();
            let homing: f64 = (0..=STAGES).map(|i| y[self.homing(c, i)]).sum();
            let returning = y[self.returning(c)];
            c_out.resting += n * rest;
            c_out.searching += n * search;
            c_out.homing += n * homing;
            c_out.returning += n * returning;
            mean_p += self.p[c] * (rest + search + homing + returning);
        }
        c_out.prey_in_arena = y[self.len() - 1] + c_out.homing;
        c_out.mean_p_leave = mean_p;
        c_out
    }

    /// Integrates from 0 to `duration_s` by RK4 steps of [`DT`], bursts of prey added at the
    /// first step at or after their time; the expected counts at every whole second.
    pub fn integrate(&self, duration_s: f64) -> Vec<Counts> {
        let mut y = self.start();
        let mut out = vec![self.counts(0.0, &y)];
        let steps = (duration_s / DT).round() as usize;
        let per_second = (1.0 / DT).round() as usize;
        let mut bursts: Vec<(f64, u32)> = self.prey.bursts.iter().map(|b| (b.at, b.count)).collect();
        bursts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut next_burst = 0;
        let n = self.len();
        let (mut k1, mut k2, mut k3, mut k4, mut tmp) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for step in 0..steps {
            let t = step as f64 * DT;
            while next_burst < bursts.len() && bursts[next_burst].0 <= t {
                y[n - 1] += bursts[next_burst].1 as f64;
                next_burst += 1;
            }
            self.derivative(t, &y, &mut k1);
            axpy(&y, &k1, DT / 2.0, &mut tmp);
            self.derivative(t + DT / 2.0, &tmp, &mut k2);
            axpy(&y, &k2, DT / 2.0, &mut tmp);
            self.derivative(t + DT / 2.0, &tmp, &mut k3);
            axpy(&y, &k3, DT, &mut tmp);
            self.derivative(t + DT, &tmp, &mut k4);
            for i in 0..n {
                y[i] += DT / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            if (step + 1) % per_second == 0 {
                out.push(self.counts((step + 1) as f64 * DT, &y));
            }
        }
        out
    }
}

/// out = y + h d, element by element.
fn axpy(y: &[f64], d: &[f64], h: f64, out: &mut [f64]) {
    for ((o, a), b) in out.iter_mut().zip(y).zip(d) {
        *o = a + h * b;
    }
}

/// A mean with its 95 % band, second by second: (mean, low, high).
pub type Banded = Vec<(f64, f64, f64)>;

/// The simulation's mean and 95 % band, second by second, of robots searching and of prey
/// in the arena over `runs`, and its mean robots out of the nest.
pub fn simulated(runs: &[RunResult]) -> (Banded, Banded, Vec<f64>) {
    let len = runs.iter().map(|r| r.timeseries.len()).min().unwrap_or(0);
    let band = |pick: &dyn Fn(&RunResult, usize) -> f64| -> Banded {
        (0..len)
            .map(|t| {
                let v: Vec<f64> = runs.iter().map(|r| pick(r, t)).collect();
                let n = v.len() as f64;
                let m = v.iter().sum::<f64>() / n;
                let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
                let half = 1.96 * sd / n.sqrt();
                (m, m - half, m + half)
            })
            .collect()
    };
    let searching = band(&|r, t| r.timeseries[t].states[State::Search.index()] as f64);
    let prey = band(&|r, t| r.timeseries[t].prey_in_arena as f64);
    let foragers: Vec<f64> = (0..len)
        .map(|t| {
            runs.iter()
                .map(|r| (r.robots.len() as u32 - r.timeseries[t].states[State::Rest.index()]) as f64)
                .sum::<f64>()
                / runs.len().max(1) as f64
        })
        .collect();
    (searching, prey, foragers)
}

/// The mean of `v` over seconds [from, to].
pub fn window_mean(v: &[f64], from: usize, to: usize) -> Option<f64> {
    let to = to.min(v.len().saturating_sub(1));
    (from <= to).then(|| v[from..=to].iter().sum::<f64>() / (to - from + 1) as f64)
}

/// One colony size compared: the model against the simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Robots.
    pub robots: u32,
    /// The rates the model used, with their counts.
    pub estimate: Estimate,
    /// The model's expected counts, second by second.
    pub model: Vec<Counts>,
    /// The simulation's searching robots: (mean, low, high) per second.
    pub sim_searching: Vec<(f64, f64, f64)>,
    /// The simulation's prey in the arena.
    pub sim_prey: Vec<(f64, f64, f64)>,
    /// The simulation's mean robots out of the nest.
    pub sim_foragers: Vec<f64>,
    /// Comparison runs.
    pub runs: usize,
    /// X̂ of the Section 1.2 model for this colony (α, φ and β from the run, its other
    /// constants the `preyswarm model` defaults).
    pub optimum: f64,
}

/// The window the comparison averages over, in seconds.
pub const WINDOW: (usize, usize) = (1000, 2400);
/// How close the model must come, as a fraction of the simulation's mean.
pub const TOLERANCE: f64 = 0.15;

impl Comparison {
    /// Model and simulation means of (searching, prey in the arena, robots out of the
    /// nest) over [`WINDOW`], and the relative errors of the first two.
    pub fn window(&self) -> [(f64, f64, f64); 3] {
        let (a, b) = WINDOW;
        let model = |f: fn(&Counts) -> f64| {
            window_mean(&self.model.iter().map(f).collect::<Vec<_>>(), a, b).unwrap_or(f64::NAN)
        };
        let sim =
            |v: &[(f64, f64, f64)]| window_mean(&v.iter().map(|x| x.0).collect::<Vec<_>>(), a, b).unwrap_or(f64::NAN);
        let rel = |m: f64, s: f64| (m - s) / s;
        let (ms, ss) = (model(|c| c.searching), sim(&self.sim_searching));
        let (mp, sp) = (model(|c| c.prey_in_arena), sim(&self.sim_prey));
        let mf = model(|c| c.searching + c.homing + c.returning);
        let sf = window_mean(&self.sim_foragers, a, b).unwrap_or(f64::NAN);
        [(ms, ss, rel(ms, ss)), (mp, sp, rel(mp, sp)), (mf, sf, rel(mf, sf))]
    }
}

/// The report section of the comparisons, one size after another.
pub fn section(comparisons: &[Comparison], seed: u64) -> Section {
    let mut t = Table::new(
        "macro_comparison",
        "Each colony size: the rates the model used (α from E0 trials, τ_h, λ and τ_g from estimation runs), and over 1000–2400 s the model's and the simulation's mean robots searching, prey in the arena and robots out of the nest, with the model's relative error; whether it is within 15 %; and X̂ of the Section 1.2 model.",
        &[
            "robots",
            "α, per s",
            "τ_h, s",
            "λ",
            "τ_g, s",
            "runs",
            "searching, model / sim",
            "error",
            "prey in arena, model / sim",
            "error",
            "within 15 %",
            "out of the nest, model / sim",
            "X̂",
        ],
        true,
    );
    let mut paragraphs = vec![format!(
        "The model's rates are measured on runs other than those it is compared with: α from E0 trials (one robot already searching, one prey, the maximum-likelihood rate of a time to find censored at the trial's end), τ_h, λ and τ_g from the robots' states second by second in estimation runs (the mean length of the homing episodes, Retrieve then Deposit; the share of them that end back in Search, the prey lost on the way; the mean length of the GiveUp episodes that end in rest); the comparison runs have seeds of their own (master seed {seed}). The model is integrated by RK4 in steps of {DT} s."
    )];
    for c in comparisons {
        let [s, p, f] = c.window();
        let ok = s.2.abs() <= TOLERANCE && p.2.abs() <= TOLERANCE;
        t.push(vec![
            c.robots.to_string(),
            format!("{:.6}", c.estimate.rates.alpha),
            format!("{:.1}", c.estimate.rates.homing_s),
            format!("{:.3}", c.estimate.rates.loss),
            format!("{:.1}", c.estimate.rates.returning_s),
            c.runs.to_string(),
            format!("{:.3} / {:.3}", s.0, s.1),
            format!("{:+.1} %", 100.0 * s.2),
            format!("{:.3} / {:.3}", p.0, p.1),
            format!("{:+.1} %", 100.0 * p.2),
            if ok { "yes" } else { "no" }.into(),
            format!("{:.2} / {:.2}", f.0, f.1),
            format!("{:.2}", c.optimum),
        ]);
        paragraphs.push(verdict(c, s, p, f));
    }
    Section {
        id: "macro".into(),
        title: "The macroscopic model against the simulation".into(),
        paragraphs,
        tables: vec![t],
        figures: comparisons.iter().map(figure).collect(),
    }
}

/// What one size's comparison says, misses and X̂ included.
fn verdict(c: &Comparison, s: (f64, f64, f64), p: (f64, f64, f64), f: (f64, f64, f64)) -> String {
    let mut out = format!(
        "**{} robots**: over 1000–2400 s the model expects {:.2} robots searching against the simulation's {:.2} ({:+.1} %) and {:.2} prey in the arena against {:.2} ({:+.1} %).",
        c.robots,
        s.0,
        s.1,
        100.0 * s.2,
        p.0,
        p.1,
        100.0 * p.2
    );
    let misses: Vec<&str> = [(s.2, "robots searching"), (p.2, "prey in the arena")]
        .iter()
        .filter(|x| x.0.abs() > TOLERANCE)
        .map(|x| x.1)
        .collect();
    if misses.is_empty() {
        out.push_str(" Both are within 15 %.");
    } else {
        out.push_str(&format!(
            " It misses by more than 15 % on {}. The model's assumptions are where it can miss: a prey is found at the same rate α wherever it lies and however many others search (E0 had one robot alone; nest-mates block one another, and a prey near another robot or near the nest is found differently), homing and returning take exponential times with the measured means (the crowd at the nest makes them longer and more variable as the colony grows), T_L is an Erlang clock spread around its value rather than a fixed time, and a lost prey ({} of {} homing episodes) is free again at once, where the robot that dropped it is still beside it.",
            misses.join(" and "),
            c.estimate.homing.1,
            c.estimate.homing.0
        ));
    }
    out.push_str(&format!(
        " Robots out of the nest: {:.2} in the simulation, {:.2} in the model; the Section 1.2 model's optimum is X̂ = {:.2} (with this colony's α and φ; its β, value of a prey and costs are `preyswarm model`'s defaults, which the thesis does not give): the simulated colony keeps {} foragers than X̂, {:.1} times as many.",
        f.1,
        f.0,
        c.optimum,
        if f.1 > c.optimum { "more" } else { "fewer" },
        f.1 / c.optimum
    ));
    out
}

/// The model against the simulation for one size: searching robots and prey in the
/// arena, then their errors over time.
/// Each second's mean over the 60 s around it (fewer at the ends), as (time, mean) points.
fn moving_mean(v: Vec<f64>) -> Vec<(f64, f64)> {
    (0..v.len())
        .map(|t| {
            let w = &v[t.saturating_sub(30)..(t + 30).min(v.len())];
            (t as f64, w.iter().sum::<f64>() / w.len() as f64)
        })
        .collect()
}

fn figure(c: &Comparison) -> Figure {
    let n = c.model.len().min(c.sim_searching.len());
    let x = (0.0, n.saturating_sub(1) as f64);
    let panel = |title: &str, y: &str, sim: &[(f64, f64, f64)], model: &dyn Fn(&Counts) -> f64| {
        let hi = sim.iter().map(|v| v.2).chain(c.model.iter().map(model)).fold(1e-9, f64::max);
        Plot::new(title, "time, s", y, x, (0.0, hi * 1.1))
            .with(Item::Band {
                label: None,
                points: sim.iter().enumerate().take(n).map(|(t, v)| (t as f64, v.1, v.2)).collect(),
                color: PALETTE[0].into(),
            })
            .with(Item::Line {
                label: Some(format!(
                    "simulation, mean of {}, 95 % band",
                    crate::analysis::common::count(c.runs as u64, "run")
                )),
                points: sim.iter().enumerate().take(n).map(|(t, v)| (t as f64, v.0)).collect(),
                color: PALETTE[0].into(),
                dashed: false,
                step: false,
            })
            .with(Item::Line {
                label: Some("macroscopic model".into()),
                points: c.model.iter().take(n).map(|m| (m.time_s, model(m))).collect(),
                color: PALETTE[1].into(),
                dashed: true,
                step: false,
            })
    };
    // The error over time: the model minus the simulation's mean, over a 60 s moving mean.
    let err_s = moving_mean((0..n).map(|t| c.model[t].searching - c.sim_searching[t].0).collect());
    let err_p = moving_mean((0..n).map(|t| c.model[t].prey_in_arena - c.sim_prey[t].0).collect());
    let lim = err_s.iter().chain(&err_p).map(|p| p.1.abs()).fold(0.1, f64::max) * 1.1;
    let errors = Plot::new("Model − simulation (60 s moving mean)", "time, s", "difference", x, (-lim, lim))
        .with(Item::HLine { label: None, y: 0.0, color: "#888888".into() })
        .with(Item::VLine { label: None, x: WINDOW.0 as f64, color: "#BBBBBB".into() })
        .with(Item::Line {
            label: Some("robots searching".into()),
            points: err_s,
            color: PALETTE[2].into(),
            dashed: false,
            step: false,
        })
        .with(Item::Line {
            label: Some("prey in the arena".into()),
            points: err_p,
            color: PALETTE[3].into(),
            dashed: false,
            step: false,
        });
    Figure {
        name: format!("macro_{}_robots", c.robots),
        caption: format!(
            "{} robots: robots searching (left) and prey in the arena (middle), the simulation's mean with its 95 % band against the macroscopic model, and the model's error over time (right; the comparison window starts at the grey line).",
            c.robots
        ),
        panels: vec![
            panel("Robots searching", "robots", &c.sim_searching, &|m| m.searching),
            panel("Prey in the arena", "prey", &c.sim_prey, &|m| m.prey_in_arena),
            errors,
        ],
        columns: 3,
    }
}

/// Seeds of the model's runs: E0 trials, estimation runs and comparison runs never share one.
fn seed_of(seed: u64, kind: u64, robots: u32, k: usize) -> u64 {
    use preyswarm_world::rng::{Stream, stream_seed};
    stream_seed(seed, Stream::Campaign, (0x4D41 << 48) | (kind << 40) | ((robots as u64) << 24) | k as u64) >> 1
}

/// Runs `count` runs of `config` in parallel from seeds of `kind`, with their time series.
fn runs(
    config: &Checked,
    seed: u64,
    kind: u64,
    count: usize,
    progress: &preyswarm_sim::progress::Progress,
) -> Result<Vec<RunResult>, String> {
    use rayon::prelude::*;
    let robots = config.colony.robots;
    (0..count)
        .into_par_iter()
        .map(|k| {
            let r = preyswarm_sim::run(config, seed_of(seed, kind, robots, k), preyswarm_sim::RunOptions::default());
            progress.tick();
            r.map_err(|e| e.to_string())
        })
        .collect()
}

/// Measures the rates and compares the model with the simulation for `base` at each size
/// of `sizes`: `trials` E0 trials (the `thesis-time-to-find` preset) give α; at each size,
/// `count` estimation runs give τ_h and τ_g, and `count` other runs are compared with the
/// model. X̂ is the Section 1.2 model's for that size, with α, φ and β from the run.
pub fn compare(
    base: &Checked,
    sizes: &[u32],
    count: usize,
    trials: usize,
    seed: u64,
    quiet: bool,
) -> Result<Vec<Comparison>, String> {
    use preyswarm_sim::Loaded;
    let progress = preyswarm_sim::progress::Progress::new("macro", trials + 2 * count * sizes.len(), quiet);
    let e0 = Loaded::preset("thesis-time-to-find", &[]).map_err(|e| e.to_string())?.config;
    let e0_runs = runs(&e0, seed, 0, trials, &progress)?;
    let times: Vec<Option<f64>> = e0_runs.iter().map(|r| r.first_grasp_s).collect();
    let alpha = alpha_from_e0(&times, e0.run.duration).ok_or("no E0 trial found its prey: α cannot be measured")?;
    let found = times.iter().filter(|t| t.is_some()).count();
    let mut out = Vec::new();
    for &n in sizes {
        let mut cfg = base.clone().into_inner();
        cfg.colony.robots = n;
        let cfg = Checked::new(cfg, "the macroscopic model's colony").map_err(|e| e.to_string())?;
        let est = runs(&cfg, seed, 1, count, &progress)?;
        let (home, loss, home_n, lost, back, back_n) = times_from_runs(&est);
        let rates = Rates {
            alpha,
            homing_s: home.ok_or(format!("{n} robots: no homing episode in the estimation runs"))?,
            loss: loss.unwrap_or(0.0),
            returning_s: back.ok_or(format!("{n} robots: no give-up episode in the estimation runs"))?,
        };
        let estimate = Estimate { rates, e0: (trials, found), homing: (home_n, lost), returning: back_n };
        let model = Model::new(&cfg, rates)?.integrate(cfg.run.duration);
        let sim = runs(&cfg, seed, 2, count, &progress)?;
        let (sim_searching, sim_prey, sim_foragers) = simulated(&sim);
        let m = crate::model::ModelParams {
            n: n as f64,
            phi: cfg.prey.rate,
            alpha,
            beta: if cfg.prey.lifetime > 0.0 {
                1.0 / cfg.prey.lifetime
            } else {
                crate::model::ModelParams::default().beta
            },
            ..crate::model::ModelParams::default()
        };
        out.push(Comparison {
            robots: n,
            estimate,
            model,
            sim_searching,
            sim_prey,
            sim_foragers,
            runs: count,
            optimum: m.optimum().0,
        });
    }
    progress.finish();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use preyswarm_sim::Loaded;

    fn config(sets: &[&str]) -> Checked {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Loaded::preset("thesis-efficiency", &sets).unwrap().config
    }

    #[test]
    fn alpha_is_the_censored_exponential_rate_of_the_e0_trials() {
        // Found at 100 s and 300 s, one trial not found by 1000 s: 2 / (100 + 300 + 1000).
        let a = alpha_from_e0(&[Some(100.0), Some(300.0), None], 1000.0).unwrap();
        assert!((a - 2.0 / 1400.0).abs() < 1e-15);
        assert_eq!(alpha_from_e0(&[None, None], 1000.0), None);
    }

    #[test]
    fn episodes_join_retrieve_and_deposit_and_name_what_came_next() {
        use State::*;
        let s = [
            Rest, Rest, Search, Search, Search, Retrieve, Retrieve, Deposit, Rest, Search, Retrieve, Search, GiveUp,
            GiveUp, Rest,
        ];
        assert_eq!(
            episodes(&s),
            [
                (Rest, 2, Search),
                (Search, 3, Retrieve),
                (Retrieve, 3, Rest),
                (Rest, 1, Search),
                (Search, 1, Retrieve),
                (Retrieve, 1, Search),
                (Search, 1, GiveUp),
                (GiveUp, 2, Rest)
            ]
        );
    }

    #[test]
    fn vdr_reaches_a_small_set_of_p_l_values_and_the_constant_rule_one() {
        let rates = Rates { alpha: 0.002, homing_s: 50.0, loss: 0.5, returning_s: 40.0 };
        let vdr = Model::new(&config(&[]), rates).unwrap();
        // From 0.033 by multiples of 0.005, clamped at 0.0015 and 0.05, with streaks 1..=11.
        assert!(vdr.cells() > 20 && vdr.cells() < 400, "{}", vdr.cells());
        assert!(vdr.p.iter().all(|&p| (0.0015..=0.05).contains(&p)));
        // Every cell's successor after a success is at or above it, after a failure at or below.
        for c in 0..vdr.cells() {
            assert!(vdr.p[vdr.after_success[c]] >= vdr.p[c] - 1e-12 && vdr.p[vdr.after_failure[c]] <= vdr.p[c] + 1e-12);
        }
        let constant = Model::new(&config(&["leaving.rule=\"constant\""]), rates).unwrap();
        assert_eq!(constant.cells(), 1);
        let e = Model::new(&config(&["leaving.rule=\"argos\""]), rates).unwrap_err();
        assert!(e.contains("vdr, fdr and constant") && e.contains("argos"), "{e}");
    }

    #[test]
    fn robots_are_conserved_and_without_prey_the_constant_colony_reaches_its_renewal_balance() {
        // No prey at all: every trip is a search to T_L, then the return; with P_l = 1 a
        // robot rests 1 s on average. In balance the shares are the mean times of each
        // phase over their sum: rest 1, search T_L (Erlang, mean T_L), return τ_g.
        let cfg = config(&["leaving.rule=\"constant\"", "prey.rate=0", "run.duration=20000"]);
        let rates = Rates { alpha: 0.002, homing_s: 50.0, loss: 0.5, returning_s: 40.0 };
        let m = Model::new(&cfg, rates).unwrap();
        let out = m.integrate(20000.0);
        for c in &out {
            assert!((c.resting + c.searching + c.homing + c.returning - 4.0).abs() < 1e-9, "{c:?}");
            assert!(c.prey_in_arena.abs() < 1e-12);
        }
        let last = out.last().unwrap();
        let cycle = 1.0 + 228.0 + 40.0;
        assert!((last.searching - 4.0 * 228.0 / cycle).abs() < 1e-3, "{last:?}");
        assert!((last.returning - 4.0 * 40.0 / cycle).abs() < 1e-3, "{last:?}");
        assert!((last.resting - 4.0 / cycle).abs() < 1e-3, "{last:?}");
    }

    #[test]
    fn prey_flow_in_at_their_rate_and_out_as_they_are_found() {
        // Robots never leave (P_l is P_min = P_init = P_max ≈ 0): prey accumulate at φ.
        let cfg = config(&[
            "leaving.rule=\"fdr\"",
            "leaving.p_init=1e-12",
            "leaving.p_min=1e-12",
            "leaving.p_max=1e-12",
            "run.duration=1000",
        ]);
        let rates = Rates { alpha: 0.002, homing_s: 50.0, loss: 0.5, returning_s: 40.0 };
        let out = Model::new(&cfg, rates).unwrap().integrate(1000.0);
        assert!((out[1000].prey_in_arena - 6.0).abs() < 1e-6, "{:?}", out[1000]);
        assert!(out[1000].searching < 1e-6);
    }
}
