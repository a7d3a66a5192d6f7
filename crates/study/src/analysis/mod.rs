//! The analyses of the study (SPEC §7), computed from event logs alone.
//!
//! Each analysis returns a [`Section`]: paragraphs that state what was found, tables
//! (written as CSV) and figures (written as SVG and PNG), each with a caption saying what
//! it shows and how it was computed. The inputs are [`RunLogs`], so the same analyses serve
//! runs simulated here and logs from real robots or another simulator.

use crate::logs::{RunLogs, natural, p_at};
use crate::stats::{self, Geometric};
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table, dashed, line, steps};
use preyswarm_robot::{CYCLES_PER_S, EventKind};
use preyswarm_sim::tally::Trips;
use std::collections::BTreeMap;

fn f(v: f64, digits: usize) -> String {
    if v.is_finite() { format!("{v:.digits$}") } else { String::new() }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| f(x, digits)).unwrap_or_default()
}

/// Per-run curves on a time grid, from the logs: retrievals so far, duty time so far
/// (robot-seconds) and robots searching (in a trip from an exit to the next retrieval or
/// timeout).
#[derive(Clone, Debug, PartialEq)]
pub struct Curves {
    /// Retrievals by each time.
    pub retrievals: Vec<u32>,
    /// Duty time by each time, in robot-seconds.
    pub duty_s: Vec<f64>,
    /// Robots searching at each time.
    pub searching: Vec<u32>,
}

impl Curves {
    /// ν at each time in prey per robot-hour of duty; `None` before any duty.
    pub fn nu_per_hour(&self) -> Vec<Option<f64>> {
        self.retrievals.iter().zip(&self.duty_s).map(|(&r, &d)| (d > 0.0).then(|| 3600.0 * r as f64 / d)).collect()
    }
}

/// Computes the curves of a run at the times `grid` (seconds, increasing).
pub fn curves(run: &RunLogs, grid: &[u32]) -> Curves {
    let mut events: Vec<(u32, usize, EventKind)> =
        run.robots.iter().enumerate().flat_map(|(i, r)| r.events.iter().map(move |e| (e.cycle, i, e.kind))).collect();
    events.sort();
    let mut trips = Trips::new(run.robots.len());
    let mut next = 0;
    let mut c = Curves {
        retrievals: Vec::with_capacity(grid.len()),
        duty_s: Vec::with_capacity(grid.len()),
        searching: Vec::with_capacity(grid.len()),
    };
    for &t in grid {
        let now = t * CYCLES_PER_S;
        while let Some(&(cycle, i, kind)) = events.get(next).filter(|e| e.0 <= now) {
            trips.on(i, kind, cycle);
            next += 1;
        }
        c.retrievals.push(trips.retrievals());
        c.duty_s.push(trips.colony_duty(now) as f64 / CYCLES_PER_S as f64);
        c.searching.push(trips.under_way());
    }
    c
}

fn lost_note(runs: &[(&str, &RunLogs)]) -> Option<String> {
    let lost: Vec<String> = runs
        .iter()
        .filter(|(_, r)| !r.lost.is_empty())
        .map(|(name, r)| format!("{name} ({})", r.lost.join(", ")))
        .collect();
    (!lost.is_empty()).then(|| {
        format!("Logs lost on the way to the base, so left out of every analysis below: {}. Those robots' data are missing from the runs named.", lost.join("; "))
    })
}

/// E0: the time a lone robot takes to find a prey, against a geometric distribution.
pub fn e0(trials: &[RunLogs], cap_s: f64) -> (Section, Option<f64>) {
    let mut found: Vec<(usize, f64)> = Vec::new();
    for (i, t) in trials.iter().enumerate() {
        if let Some(g) = t.first_grasp_s
            && g < cap_s
        {
            found.push((i, g));
        }
    }
    let times: Vec<f64> = found.iter().map(|x| x.1).collect();
    let mut table = Table::new(
        "e0_time_to_find",
        "Time from the start of the search to the gripper closing on the prey, per trial (the experimenter's stopwatch; trials that hit the cap are censored and left out).",
        &["trial", "robot", "time_to_find_s"],
        true,
    );
    for (i, t) in trials.iter().enumerate() {
        let robot = t.robots.first().map(|r| r.name.clone()).unwrap_or_default();
        let v = found.iter().find(|x| x.0 == i).map(|x| f(x.1, 1)).unwrap_or_else(|| "censored".into());
        table.push(vec![(i + 1).to_string(), robot, v]);
    }
    let mut paragraphs = vec![format!(
        "{} trials, one robot and one prey placed uniformly over the annulus each, no search timeout (preset `thesis-time-to-find`); {} found the prey before the {} s cap.",
        trials.len(),
        times.len(),
        cap_s
    )];
    if times.is_empty() {
        paragraphs.push("No trial found its prey: nothing to fit.".into());
        return (
            Section {
                id: "e0".into(),
                title: "E0 — Time to find a prey".into(),
                paragraphs,
                tables: vec![table],
                figures: vec![],
            },
            None,
        );
    }
    let m = stats::mean(&times);
    let g = Geometric::with_mean(m);
    let ks = stats::ks_one_sample(&times, |v| g.cdf(v));
    let t_l = g.median();
    paragraphs.push(format!(
        "Mean time to find {:.1} s (sd {:.1} s). Geometric distribution on whole seconds with the same mean: p = {:.5} per second. Kolmogorov–Smirnov D = {:.3}, p = {:.3} (exact distribution of D for n = {}; the parameter was estimated from the same data, which makes the test conservative). The geometric median, the T_L this arena implies (a lone robot finds a prey before giving up with probability 1/2), is **{:.0} s** (the thesis used 228 s).",
        m,
        stats::sd(&times),
        g.p,
        ks.statistic,
        ks.p,
        times.len(),
        t_l
    ));
    let mut fit = Table::new(
        "e0_fit",
        "The geometric fit and the T_L it implies.",
        &["n", "mean_s", "sd_s", "geometric_p_per_s", "ks_d", "ks_p", "t_l_s"],
        true,
    );
    fit.push(vec![
        times.len().to_string(),
        f(m, 1),
        f(stats::sd(&times), 1),
        f(g.p, 6),
        f(ks.statistic, 4),
        f(ks.p, 4),
        f(t_l, 0),
    ]);
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len() as f64;
    let mut ecdf = vec![(0.0, 0.0)];
    for (i, &v) in sorted.iter().enumerate() {
        ecdf.push((v, (i + 1) as f64 / n));
    }
    let xmax = (sorted.last().copied().unwrap_or(1.0) * 1.15).max(t_l * 1.2);
    ecdf.push((xmax, 1.0));
    let geo: Vec<(f64, f64)> = (0..=200).map(|k| k as f64 * xmax / 200.0).map(|x| (x, g.cdf(x))).collect();
    let plot = Plot::new("Time to find a prey", "time to find (s)", "cumulative probability", (0.0, xmax), (0.0, 1.0))
        .with(steps("empirical CDF", ecdf, PALETTE[0]))
        .with(line(&format!("geometric, mean {m:.0} s"), geo, PALETTE[1]))
        .with(Item::VLine { label: Some(format!("T_L = median = {t_l:.0} s")), x: t_l, color: PALETTE[7].into() });
    let figure = Figure {
        name: "e0_time_to_find".into(),
        caption: format!(
            "Empirical CDF of the time to find a prey over {} trials (steps) against the geometric distribution with the same mean; the dashed line is its median, the implied T_L.",
            times.len()
        ),
        panels: vec![plot],
        columns: 1,
    };
    (
        Section {
            id: "e0".into(),
            title: "E0 — Time to find a prey".into(),
            paragraphs,
            tables: vec![fit, table],
            figures: vec![figure],
        },
        Some(t_l),
    )
}

/// E1: each robot's P_l over time under VDR and FDR, with the prey left.
pub fn e1(vdr: &RunLogs, fdr: &RunLogs, initial_prey: u32) -> Section {
    let mut table = Table::new(
        "e1_p_min",
        "When each robot's P_l first reached P_min (replayed from its log with the run's rule), and its outcomes.",
        &["rule", "robot", "reached_p_min_s", "retrievals", "timeouts", "final_p_l"],
        true,
    );
    let mut panels = Vec::new();
    let mut prey_panels = Vec::new();
    let mut paragraphs = vec![format!(
        "Four robots, {initial_prey} prey placed at the start and none added (presets `thesis-vdr` and `thesis-fdr`, same seed, so the same robots and the same prey). P_l is replayed from each robot's log with the rule and constants the robot reported."
    )];
    for (name, run) in [("VDR", vdr), ("FDR", fdr)] {
        let end = run.duration_s;
        let p_min = run.leaving.p_min;
        let mut plot = Plot::new(
            &format!("{name}: P_l of each robot"),
            "time (s)",
            "leaving probability P_l",
            (0.0, end),
            (0.0, run.leaving.p_max * 1.1),
        );
        let mut reached = Vec::new();
        for (k, r) in run.robots.iter().enumerate() {
            let replay = run.replay_p_leave(r);
            let mut pts: Vec<(f64, f64)> = replay.iter().map(|&(c, p)| (c as f64 / CYCLES_PER_S as f64, p)).collect();
            pts.push((end, replay.last().map_or(0.0, |x| x.1)));
            let t_min = replay.iter().find(|x| x.1 <= p_min).map(|x| x.0 as f64 / CYCLES_PER_S as f64);
            reached.push(t_min);
            let count = |kind| r.events.iter().filter(|e| e.kind == kind).count();
            table.push(vec![
                name.into(),
                r.name.clone(),
                opt(t_min, 1),
                count(EventKind::Retrieval).to_string(),
                count(EventKind::Timeout).to_string(),
                f(replay.last().map_or(0.0, |x| x.1), 4),
            ]);
            plot = plot.with(steps(&r.name, pts, PALETTE[k % PALETTE.len()]));
        }
        plot = plot.with(Item::HLine { label: Some("P_min".into()), y: p_min, color: PALETTE[7].into() });
        panels.push(plot);
        let grid: Vec<u32> = (0..=end as u32).step_by(5).collect();
        let c = curves(run, &grid);
        let left: Vec<(f64, f64)> =
            grid.iter().zip(&c.retrievals).map(|(&t, &r)| (t as f64, initial_prey.saturating_sub(r) as f64)).collect();
        prey_panels.push(
            Plot::new(
                &format!("{name}: prey left"),
                "time (s)",
                "prey left in the arena",
                (0.0, end),
                (0.0, initial_prey as f64 + 0.5),
            )
            .with(steps("prey left", left, PALETTE[2])),
        );
        let all = reached.iter().all(|r| r.is_some());
        let last = reached.iter().flatten().cloned().fold(0.0, f64::max);
        paragraphs.push(format!(
            "{name}: {} of {} robots reached P_min{}; {} of {initial_prey} prey retrieved by {:.0} s.",
            reached.iter().flatten().count(),
            reached.len(),
            if all { format!(", the last at {last:.0} s") } else { String::new() },
            c.retrievals.last().copied().unwrap_or(0),
            end
        ));
    }
    if let Some(n) = lost_note(&[("VDR", vdr), ("FDR", fdr)]) {
        paragraphs.push(n);
    }
    panels.extend(prey_panels);
    Section {
        id: "e1".into(),
        title: "E1 — Fixed against Variable Delta Rule".into(),
        paragraphs,
        tables: vec![table],
        figures: vec![Figure {
            name: "e1_p_leave".into(),
            caption: "Top: each robot's leaving probability over time under VDR (left) and FDR (right), replayed from its log; the dashed line is P_min. Bottom: prey left in the arena (initial prey minus retrievals logged).".into(),
            panels,
            columns: 2,
        }],
    }
}

/// A pair of runs of E2.
pub struct Pair<'a> {
    /// The base run (VDR).
    pub base: &'a RunLogs,
    /// The control run (constant P_l).
    pub control: &'a RunLogs,
}

/// Mean, mean ± sd band, and sd of several series at each time.
type Bands = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>, Vec<(f64, f64)>);

fn band(grid: &[f64], series: &[Vec<Option<f64>>]) -> Bands {
    let mut mean = Vec::new();
    let mut b = Vec::new();
    let mut sds = Vec::new();
    for (k, &t) in grid.iter().enumerate() {
        let v: Vec<f64> = series.iter().filter_map(|s| s[k]).collect();
        if v.is_empty() {
            continue;
        }
        let (m, s) = (stats::mean(&v), stats::sd(&v));
        mean.push((t, m));
        b.push((t, m - s, m + s));
        sds.push((t, s));
    }
    (mean, b, sds)
}

fn at(series: &[(f64, f64)], t: f64) -> Option<f64> {
    series.iter().find(|x| x.0 == t).map(|x| x.1)
}

/// The loafer/forager boundary on P_l at the end of a run.
pub const FORAGER_BOUNDARY: f64 = 0.025;

/// The results of E2 the hypotheses are judged on.
#[derive(Clone, Debug, PartialEq)]
pub struct E2Findings {
    /// One-sided sign test on final ν, base against control.
    pub final_sign: stats::SignTest,
    /// Mean final ν of base and control runs, prey per robot-hour.
    pub final_nu: (f64, f64),
    /// First time from which base ν exceeds control ν significantly at 95 %.
    pub significant_from_s: Option<f64>,
    /// Pairs whose base run has at least one forager and one loafer.
    pub split_pairs: usize,
    /// Pairs.
    pub pairs: usize,
    /// Share of final P_l observations below the boundary.
    pub loafer_share: f64,
    /// χ² test of homogeneity of the forager probability over the pool.
    pub chi2: stats::ChiSquare,
    /// Permutation test on prey retrieved, base minus control.
    pub performance: stats::PermutationTest,
}

/// E2: efficiency, performance, activity, task allocation and individual capabilities.
pub fn e2(pairs: &[Pair<'_>], seed: u64) -> (Vec<Section>, E2Findings) {
    let duration = pairs.iter().map(|p| p.base.duration_s.min(p.control.duration_s)).fold(f64::INFINITY, f64::min);
    let duration = if duration.is_finite() { duration } else { 0.0 };
    let grid: Vec<u32> = (0..=duration as u32).step_by(10).collect();
    let tgrid: Vec<f64> = grid.iter().map(|&t| t as f64).collect();
    let base_c: Vec<Curves> = pairs.iter().map(|p| curves(p.base, &grid)).collect();
    let ctrl_c: Vec<Curves> = pairs.iter().map(|p| curves(p.control, &grid)).collect();
    let mut runs: Vec<(String, &RunLogs)> = Vec::new();
    for (i, p) in pairs.iter().enumerate() {
        runs.push((format!("base run of pair {}", i + 1), p.base));
        runs.push((format!("control run of pair {}", i + 1), p.control));
    }
    let note = lost_note(&runs.iter().map(|(n, r)| (n.as_str(), *r)).collect::<Vec<_>>());
    let n = pairs.len();

    // Efficiency.
    let nu_b: Vec<Vec<Option<f64>>> = base_c.iter().map(|c| c.nu_per_hour()).collect();
    let nu_c: Vec<Vec<Option<f64>>> = ctrl_c.iter().map(|c| c.nu_per_hour()).collect();
    let (mb, bb, sb) = band(&tgrid, &nu_b);
    let (mc, bc, sc) = band(&tgrid, &nu_c);
    let mut nu_table = Table::new(
        "e2_nu",
        "ν(t) = prey retrieved by t / colony duty time by t, in prey per robot-hour, every 10 s: mean and sd over pairs for each setup, and the one-sided exact sign test that base exceeds control (pairs where ν is undefined in either run are left out).",
        &[
            "time_s",
            "base_mean",
            "base_sd",
            "control_mean",
            "control_sd",
            "pairs_base_higher",
            "pairs_control_higher",
            "ties",
            "sign_test_p",
        ],
        false,
    );
    let mut pvals = Vec::new();
    for (k, &t) in tgrid.iter().enumerate() {
        let diffs: Vec<f64> = (0..n).filter_map(|i| Some(nu_b[i][k]? - nu_c[i][k]?)).collect();
        let s = stats::sign_test(&diffs);
        pvals.push((t, s.p, diffs.len()));
        nu_table.push(vec![
            format!("{t:.0}"),
            opt(at(&mb, t), 4),
            opt(at(&sb, t), 4),
            opt(at(&mc, t), 4),
            opt(at(&sc, t), 4),
            s.positive.to_string(),
            s.negative.to_string(),
            s.ties.to_string(),
            f(s.p, 5),
        ]);
    }
    let mut from = None;
    for &(t, p, m) in pvals.iter().rev() {
        if p < 0.05 && m > 0 {
            from = Some(t);
        } else {
            break;
        }
    }
    let last = grid.len().saturating_sub(1);
    let final_b: Vec<Option<f64>> = nu_b.iter().map(|v| v.get(last).copied().flatten()).collect();
    let final_c: Vec<Option<f64>> = nu_c.iter().map(|v| v.get(last).copied().flatten()).collect();
    let final_diffs: Vec<f64> = (0..n).filter_map(|i| Some(final_b[i]? - final_c[i]?)).collect();
    let final_sign = stats::sign_test(&final_diffs);
    let fb: Vec<f64> = final_b.iter().flatten().copied().collect();
    let fc: Vec<f64> = final_c.iter().flatten().copied().collect();
    let (mfb, mfc) = (stats::mean(&fb), stats::mean(&fc));
    let mut final_table = Table::new(
        "e2_nu_final",
        &format!("ν at {duration:.0} s in each pair, prey per robot-hour, and the ratio base/control."),
        &["pair", "base_team", "base_nu", "control_nu", "ratio"],
        true,
    );
    for (i, p) in pairs.iter().enumerate() {
        let team: Vec<&str> = p.base.robots.iter().map(|r| r.name.as_str()).collect();
        let ratio = match (final_b[i], final_c[i]) {
            (Some(a), Some(b)) if b > 0.0 => f(a / b, 3),
            _ => String::new(),
        };
        final_table.push(vec![(i + 1).to_string(), team.join(" "), opt(final_b[i], 3), opt(final_c[i], 3), ratio]);
    }
    final_table.push(vec!["mean".into(), String::new(), f(mfb, 3), f(mfc, 3), f(mfb / mfc, 3)]);
    let ymax = bb.iter().chain(&bc).map(|x| x.2).fold(0.0, f64::max).max(0.1) * 1.1;
    let mut nu_plot = Plot::new(
        "Efficiency ν over time",
        "time (s)",
        "ν (prey per robot-hour of search)",
        (0.0, duration),
        (0.0, ymax),
    )
    .with(Item::Band { label: None, points: bb, color: PALETTE[0].into() })
    .with(Item::Band { label: None, points: bc, color: PALETTE[1].into() })
    .with(line("base (VDR), mean ± sd", mb, PALETTE[0]))
    .with(dashed("control (P_l = 1), mean ± sd", mc, PALETTE[1]));
    if let Some(t) = from {
        nu_plot = nu_plot.with(Item::VLine {
            label: Some(format!("sign test p < 0.05 from {t:.0} s")),
            x: t,
            color: PALETTE[7].into(),
        });
    }
    let mut p_plot =
        Plot::new("Sign test, base > control", "time (s)", "p-value (one-sided)", (0.0, duration), (0.0, 1.0));
    p_plot = p_plot
        .with(line("p-value", pvals.iter().filter(|x| x.2 > 0).map(|x| (x.0, x.1)).collect(), PALETTE[2]))
        .with(Item::HLine { label: Some("0.05".into()), y: 0.05, color: PALETTE[7].into() });
    let mut eff_par = vec![format!(
        "{n} pairs of runs of {duration:.0} s. In each pair the base run uses VDR and the control run a constant P_l = 1; both have the same four robots of the pool and replay exactly the same prey (common random numbers). ν is computed from the logs: prey retrieved by t over the colony duty time by t (the sum over robots of the time from each exit to the next retrieval or timeout, a trip under way counted up to t)."
    )];
    eff_par.push(format!(
        "At {duration:.0} s: mean ν {mfb:.3} (base) against {mfc:.3} (control) prey per robot-hour, a ratio of {:.2}; base higher in {} pairs, control in {}, {} ties; one-sided sign test p = {:.4}. {}",
        mfb / mfc,
        final_sign.positive,
        final_sign.negative,
        final_sign.ties,
        final_sign.p,
        match from {
            Some(t) => format!("The difference is significant at 95 % at every time from {t:.0} s on."),
            None => "There is no time from which the difference stays significant at 95 %.".into(),
        }
    ));
    if let Some(nt) = &note {
        eff_par.push(nt.clone());
    }
    let efficiency = Section {
        id: "e2-efficiency".into(),
        title: "E2 — Efficiency".into(),
        paragraphs: eff_par,
        tables: vec![final_table, nu_table],
        figures: vec![Figure {
            name: "e2_nu".into(),
            caption: "Left: ν(t), mean over pairs (lines) ± one standard deviation (bands), base (VDR) against control (P_l = 1). Right: p-value of the one-sided exact sign test at each time; the dashed line marks 0.05.".into(),
            panels: vec![nu_plot, p_plot],
            columns: 2,
        }],
    };

    // Performance.
    let mut perf = Table::new(
        "e2_performance",
        "Prey per pair: appeared (the same schedule in both runs), retrieved in the base and in the control run (retrieval events logged).",
        &["pair", "appeared", "retrieved_base", "retrieved_control", "difference"],
        true,
    );
    let retrieved =
        |c: &[Curves]| -> Vec<u32> { c.iter().map(|c| c.retrievals.last().copied().unwrap_or(0)).collect() };
    let (ret_b, ret_c) = (retrieved(&base_c), retrieved(&ctrl_c));
    let diffs: Vec<f64> = ret_b.iter().zip(&ret_c).map(|(&b, &c)| b as f64 - c as f64).collect();
    let mut bars_b = Vec::new();
    let mut bars_c = Vec::new();
    let mut appeared_pts = Vec::new();
    for (i, (&rb, &rc)) in ret_b.iter().zip(&ret_c).enumerate() {
        let appeared = pairs[i].base.prey_appeared;
        perf.push(vec![
            (i + 1).to_string(),
            appeared.map(|a| a.to_string()).unwrap_or_default(),
            rb.to_string(),
            rc.to_string(),
            (rb as i64 - rc as i64).to_string(),
        ]);
        let x = (i + 1) as f64;
        bars_b.push((x - 0.38, x, rb as f64));
        bars_c.push((x, x + 0.38, rc as f64));
        if let Some(a) = appeared {
            appeared_pts.push((x, a as f64));
        }
    }
    let perm = stats::paired_permutation(&diffs, 20, 100_000, seed);
    let less = stats::paired_permutation(&diffs.iter().map(|d| -d).collect::<Vec<_>>(), 20, 100_000, seed);
    let mut perm_t = Table::new(
        "e2_performance_test",
        &format!(
            "Paired permutation test on prey retrieved (base minus control): {}.",
            if perm.exact {
                format!("exact, all {} sign assignments", perm.resamples)
            } else {
                format!("Monte Carlo, {} seeded sign assignments", perm.resamples)
            }
        ),
        &["mean_difference", "p_base_greater", "p_control_greater", "p_two_sided", "exact"],
        true,
    );
    perm_t.push(vec![
        f(perm.mean_diff, 3),
        f(perm.p_greater, 5),
        f(less.p_greater, 5),
        f(perm.p_two_sided, 5),
        perm.exact.to_string(),
    ]);
    let ymax =
        bars_b.iter().chain(&bars_c).map(|x| x.2).chain(appeared_pts.iter().map(|x| x.1)).fold(1.0, f64::max) * 1.15;
    let mut perf_plot = Plot::new("Prey retrieved per pair", "pair", "prey", (0.4, n as f64 + 0.6), (0.0, ymax));
    if n <= 20 {
        let names: Vec<String> = (1..=n).map(|k| k.to_string()).collect();
        perf_plot = perf_plot.categories(&names);
    }
    let perf_plot = perf_plot
        .with(Item::Bars { label: Some("base (VDR)".into()), bars: bars_b, color: PALETTE[0].into() })
        .with(Item::Bars { label: Some("control (P_l = 1)".into()), bars: bars_c, color: PALETTE[1].into() })
        .with(Item::Points { label: Some("appeared".into()), points: appeared_pts, color: PALETTE[7].into() });
    let rb: Vec<f64> = ret_b.iter().map(|&r| r as f64).collect();
    let rc: Vec<f64> = ret_c.iter().map(|&r| r as f64).collect();
    let performance = Section {
        id: "e2-performance".into(),
        title: "E2 — Performance".into(),
        paragraphs: vec![format!(
            "Prey retrieved per run: {:.1} ± {:.1} (base) against {:.1} ± {:.1} (control), mean difference {:.2}. Paired permutation test: p = {:.4} that base retrieves more, p = {:.4} that control does, two-sided p = {:.4}.",
            stats::mean(&rb),
            stats::sd(&rb),
            stats::mean(&rc),
            stats::sd(&rc),
            perm.mean_diff,
            perm.p_greater,
            less.p_greater,
            perm.p_two_sided
        )],
        tables: vec![perf, perm_t],
        figures: vec![Figure {
            name: "e2_performance".into(),
            caption: "Prey retrieved in each pair's base and control run (bars) and prey that appeared (dots; the same in both runs of a pair).".into(),
            panels: vec![perf_plot],
            columns: 1,
        }],
    };

    // Activity.
    let search_b: Vec<Vec<Option<f64>>> =
        base_c.iter().map(|c| c.searching.iter().map(|&v| Some(v as f64)).collect()).collect();
    let search_c: Vec<Vec<Option<f64>>> =
        ctrl_c.iter().map(|c| c.searching.iter().map(|&v| Some(v as f64)).collect()).collect();
    let prey_series = |r: &RunLogs| -> Vec<Option<f64>> {
        grid.iter().map(|&t| r.prey_in_arena.as_ref().and_then(|p| p.get(t as usize)).map(|&v| v as f64)).collect()
    };
    let prey_b: Vec<Vec<Option<f64>>> = pairs.iter().map(|p| prey_series(p.base)).collect();
    let prey_c: Vec<Vec<Option<f64>>> = pairs.iter().map(|p| prey_series(p.control)).collect();
    let (msb, bsb, ssb) = band(&tgrid, &search_b);
    let (msc, bsc, ssc) = band(&tgrid, &search_c);
    let (mpb, bpb, spb) = band(&tgrid, &prey_b);
    let (mpc, bpc, spc) = band(&tgrid, &prey_c);
    let mut act = Table::new(
        "e2_activity",
        "Robots searching (from the logs) and prey in the arena (the experimenter's record), mean and sd over pairs, every 10 s.",
        &[
            "time_s",
            "base_searching_mean",
            "base_searching_sd",
            "control_searching_mean",
            "control_searching_sd",
            "base_prey_mean",
            "base_prey_sd",
            "control_prey_mean",
            "control_prey_sd",
        ],
        false,
    );
    for &t in &tgrid {
        act.push(vec![
            format!("{t:.0}"),
            opt(at(&msb, t), 3),
            opt(at(&ssb, t), 3),
            opt(at(&msc, t), 3),
            opt(at(&ssc, t), 3),
            opt(at(&mpb, t), 3),
            opt(at(&spb, t), 3),
            opt(at(&mpc, t), 3),
            opt(at(&spc, t), 3),
        ]);
    }
    let window = |v: &[(f64, f64)]| {
        let w: Vec<f64> = v.iter().filter(|x| x.0 >= 1000.0 && x.0 <= 2400.0).map(|x| x.1).collect();
        (!w.is_empty()).then(|| stats::mean(&w))
    };
    let mut avg = Table::new(
        "e2_activity_average",
        "Averages over 1000–2400 s of the mean curves.",
        &["quantity", "base", "control"],
        true,
    );
    avg.push(vec!["robots searching".into(), opt(window(&msb), 3), opt(window(&msc), 3)]);
    avg.push(vec!["prey in the arena".into(), opt(window(&mpb), 3), opt(window(&mpc), 3)]);
    let team = pairs.first().map_or(4, |p| p.base.robots.len()) as f64;
    let s_plot = Plot::new("Robots searching", "time (s)", "robots searching", (0.0, duration), (0.0, team + 0.5))
        .with(Item::Band { label: None, points: bsb, color: PALETTE[0].into() })
        .with(Item::Band { label: None, points: bsc, color: PALETTE[1].into() })
        .with(line("base (VDR)", msb.clone(), PALETTE[0]))
        .with(dashed("control (P_l = 1)", msc.clone(), PALETTE[1]));
    let pmax = bpb.iter().chain(&bpc).map(|x| x.2).fold(1.0, f64::max) * 1.1;
    let p_plot = Plot::new("Prey in the arena", "time (s)", "prey", (0.0, duration), (0.0, pmax))
        .with(Item::Band { label: None, points: bpb, color: PALETTE[0].into() })
        .with(Item::Band { label: None, points: bpc, color: PALETTE[1].into() })
        .with(line("base (VDR)", mpb.clone(), PALETTE[0]))
        .with(dashed("control (P_l = 1)", mpc.clone(), PALETTE[1]));
    let activity = Section {
        id: "e2-activity".into(),
        title: "E2 — Activity".into(),
        paragraphs: vec![format!(
            "Over 1000–2400 s, on average {} robots search in the base runs against {} in the control runs, with {} and {} prey lying in the arena.",
            opt(window(&msb), 2),
            opt(window(&msc), 2),
            opt(window(&mpb), 2),
            opt(window(&mpc), 2)
        )],
        tables: vec![avg, act],
        figures: vec![Figure {
            name: "e2_activity".into(),
            caption: "Mean ± sd over pairs of the number of robots searching (left, from the logs: between an exit and the next retrieval or timeout) and of the prey in the arena (right).".into(),
            panels: vec![s_plot, p_plot],
            columns: 2,
        }],
    };

    // Task allocation (base runs).
    let mut pl_final = Table::new(
        "e2_pl_final",
        &format!(
            "Each robot's P_l at {duration:.0} s in the base runs, replayed from its log, and its class (forager above {FORAGER_BOUNDARY}, loafer below)."
        ),
        &["pair", "robot", "p_l", "class"],
        false,
    );
    let mut alloc = Table::new(
        "e2_allocation",
        "Foragers and loafers in each pair's base run.",
        &["pair", "foragers", "loafers"],
        true,
    );
    let mut all_final = Vec::new();
    let mut per_robot: BTreeMap<(String, u64), [u64; 3]> = BTreeMap::new();
    let end_cycle = (duration * CYCLES_PER_S as f64) as u32;
    let mut split = 0;
    // Each base-run robot's P_l, replayed once from its log.
    let replays: Vec<Vec<Vec<(u32, f64)>>> =
        pairs.iter().map(|p| p.base.robots.iter().map(|r| p.base.replay_p_leave(r)).collect()).collect();
    for (i, p) in pairs.iter().enumerate() {
        let (mut fo, mut lo) = (0, 0);
        for (r, replay) in p.base.robots.iter().zip(&replays[i]) {
            let v = p_at(replay, end_cycle);
            all_final.push(v);
            let forager = v > FORAGER_BOUNDARY;
            if forager {
                fo += 1
            } else {
                lo += 1
            }
            pl_final.push(vec![
                (i + 1).to_string(),
                r.name.clone(),
                f(v, 4),
                if forager { "forager" } else { "loafer" }.into(),
            ]);
            let key = natural(&r.name);
            let e = per_robot.entry(key).or_insert([0; 3]);
            e[0] += 1;
            e[if forager { 1 } else { 2 }] += 1;
        }
        if fo > 0 && lo > 0 {
            split += 1;
        }
        alloc.push(vec![(i + 1).to_string(), fo.to_string(), lo.to_string()]);
    }
    let below = all_final.iter().filter(|&&v| v <= FORAGER_BOUNDARY).count();
    let share = if all_final.is_empty() { 0.0 } else { below as f64 / all_final.len() as f64 };
    let p_max = pairs.first().map_or(0.05, |p| p.base.leaving.p_max);
    let bins = 20usize;
    let width = p_max / bins as f64;
    let mut counts = vec![0u32; bins];
    for &v in &all_final {
        counts[((v / width) as usize).min(bins - 1)] += 1;
    }
    let hist = Plot::new(
        &format!("P_l at {duration:.0} s, base runs"),
        "leaving probability P_l",
        "robots",
        (0.0, p_max),
        (0.0, counts.iter().copied().max().unwrap_or(1) as f64 * 1.15 + 0.5),
    )
    .with(Item::Bars {
        label: Some(format!("{} observations", all_final.len())),
        bars: counts.iter().enumerate().map(|(k, &c)| (k as f64 * width, (k + 1) as f64 * width, c as f64)).collect(),
        color: PALETTE[0].into(),
    })
    .with(Item::VLine {
        label: Some(format!("forager boundary {FORAGER_BOUNDARY}")),
        x: FORAGER_BOUNDARY,
        color: PALETTE[1].into(),
    });
    // The distribution of P_l over time, 0 to 1800 s.
    let mut over = Table::new(
        "e2_pl_over_time",
        "Distribution of P_l over all robots of all base runs, every 100 s from 0 to 1800 s: quantiles.",
        &["time_s", "min", "q10", "q25", "median", "q75", "q90", "max"],
        true,
    );
    let quant = |v: &[f64], q: f64| {
        let pos = q * (v.len() - 1) as f64;
        let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
        v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
    };
    let (mut med, mut iqr, mut dec) = (Vec::new(), Vec::new(), Vec::new());
    let horizon = duration.min(1800.0) as u32;
    for t in (0..=horizon).step_by(100) {
        let mut v: Vec<f64> = replays.iter().flatten().map(|replay| p_at(replay, t * CYCLES_PER_S)).collect();
        if v.is_empty() {
            continue;
        }
        v.sort_by(f64::total_cmp);
        let q: Vec<f64> = [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0].iter().map(|&q| quant(&v, q)).collect();
        over.push(std::iter::once(t.to_string()).chain(q.iter().map(|x| f(*x, 4))).collect());
        let tf = t as f64;
        med.push((tf, q[3]));
        iqr.push((tf, q[2], q[4]));
        dec.push((tf, q[1], q[5]));
    }
    let dist = Plot::new(
        "Distribution of P_l over time, base runs",
        "time (s)",
        "leaving probability P_l",
        (0.0, horizon as f64),
        (0.0, p_max * 1.1),
    )
    .with(Item::Band { label: Some("10–90 % of robots".into()), points: dec, color: PALETTE[5].into() })
    .with(Item::Band { label: Some("25–75 %".into()), points: iqr, color: PALETTE[0].into() })
    .with(line("median", med, PALETTE[0]))
    .with(Item::HLine { label: Some("forager boundary".into()), y: FORAGER_BOUNDARY, color: PALETTE[1].into() });
    let allocation = Section {
        id: "e2-allocation".into(),
        title: "E2 — Task allocation".into(),
        paragraphs: vec![format!(
            "At {duration:.0} s, {below} of {} robot observations in the base runs ({:.0} %) have P_l at or below {FORAGER_BOUNDARY} (loafers); {split} of {n} pairs contain both a forager and a loafer.",
            all_final.len(),
            100.0 * share
        )],
        tables: vec![alloc, over, pl_final],
        figures: vec![Figure {
            name: "e2_allocation".into(),
            caption: format!(
                "Left: histogram of every robot's P_l at {duration:.0} s in the base runs, with the forager/loafer boundary. Right: how the distribution of P_l spreads from the common start (P_init) to 1800 s — median, interquartile and 10–90 % bands."
            ),
            panels: vec![hist, dist],
            columns: 2,
        }],
    };

    // Individual capabilities.
    let mut ind = Table::new(
        "e2_individuals",
        "Per robot of the pool, over the base runs: runs attended, runs ending as forager, as loafer.",
        &["robot", "runs", "forager", "loafer", "forager_share"],
        true,
    );
    let names: Vec<String> = per_robot.keys().map(|k| k.0.clone() + &k.1.to_string()).collect();
    let mut rows = Vec::new();
    let mut bars = Vec::new();
    for (k, (name, c)) in names.iter().zip(per_robot.values()).enumerate() {
        ind.push(vec![
            name.clone(),
            c[0].to_string(),
            c[1].to_string(),
            c[2].to_string(),
            f(c[1] as f64 / c[0] as f64, 3),
        ]);
        rows.push([c[1], c[2]]);
        bars.push((k as f64 + 0.6, k as f64 + 1.4, c[1] as f64 / c[0] as f64));
    }
    let chi = stats::chi_square_homogeneity(&rows);
    let mut chi_t = Table::new(
        "e2_individuals_test",
        "Pearson χ² test that the chance of ending as forager is the same for every robot (no continuity correction).",
        &["chi2", "df", "p"],
        true,
    );
    chi_t.push(vec![f(chi.statistic, 4), chi.df.to_string(), f(chi.p, 5)]);
    let ind_plot = Plot::new(
        "Share of runs ending as forager",
        "robot of the pool",
        "forager share",
        (0.4, per_robot.len() as f64 + 0.6),
        (0.0, 1.05),
    )
    .categories(&names)
    .with(Item::Bars { label: Some("base runs".into()), bars, color: PALETTE[2].into() });
    let individuals = Section {
        id: "e2-individuals".into(),
        title: "E2 — Individual capabilities".into(),
        paragraphs: vec![format!(
            "χ² test of homogeneity of the forager probability across the {} robots of the pool: χ² = {:.3}, df = {}, p = {:.4}.",
            per_robot.len(),
            chi.statistic,
            chi.df,
            chi.p
        )],
        tables: vec![ind, chi_t],
        figures: vec![Figure {
            name: "e2_individuals".into(),
            caption:
                "For each robot of the pool, the share of the base runs it took part in that it ended as a forager."
                    .into(),
            panels: vec![ind_plot],
            columns: 1,
        }],
    };
    let findings = E2Findings {
        final_sign,
        final_nu: (mfb, mfc),
        significant_from_s: from,
        split_pairs: split,
        pairs: n,
        loafer_share: share,
        chi2: chi,
        performance: perm,
    };
    (vec![efficiency, performance, activity, allocation, individuals], findings)
}

/// The three hypotheses of the study, each with its evidence and this campaign's outcome.
pub fn hypotheses(e: &E2Findings) -> Section {
    let mut t = Table::new(
        "hypotheses",
        "The three hypotheses of the study, the evidence of this campaign, and the outcome by the criterion stated.",
        &["hypothesis", "evidence", "criterion", "outcome"],
        true,
    );
    let h1 = e.final_sign.p < 0.05 && e.final_nu.0 > e.final_nu.1;
    t.push(vec![
        "Adapting P_l raises efficiency".into(),
        format!("final ν {:.3} (base) vs {:.3} (control) prey per robot-hour; base higher in {} of {} pairs; sign test p = {:.4}", e.final_nu.0, e.final_nu.1, e.final_sign.positive, e.final_sign.positive + e.final_sign.negative + e.final_sign.ties, e.final_sign.p),
        "one-sided sign test on final ν, p < 0.05".into(),
        if h1 { "supported".into() } else { "not supported".into() },
    ]);
    let h2 = e.pairs > 0 && e.split_pairs as f64 >= 0.8 * e.pairs as f64;
    t.push(vec![
        "Adaptation splits the colony into foragers and loafers".into(),
        format!(
            "{} of {} pairs have both a forager and a loafer; {:.0} % of final P_l at or below {FORAGER_BOUNDARY}",
            e.split_pairs,
            e.pairs,
            100.0 * e.loafer_share
        ),
        "both classes present in at least 80 % of pairs".into(),
        if h2 { "supported".into() } else { "not supported".into() },
    ]);
    let h3 = e.chi2.p < 0.05;
    t.push(vec![
        "The robots better at retrieving are more likely to become foragers".into(),
        format!("χ² = {:.3}, df = {}, p = {:.4}", e.chi2.statistic, e.chi2.df, e.chi2.p),
        "χ² test of homogeneity of the forager probability, p < 0.05 (the probability differs between robots)".into(),
        if h3 { "supported".into() } else { "not supported".into() },
    ]);
    Section {
        id: "hypotheses".into(),
        title: "The three hypotheses".into(),
        paragraphs: vec!["Each hypothesis is judged by the criterion in the table on this campaign alone; the simulation was not tuned towards any outcome. With ten pairs, as in the thesis, the tests have little power: `--pairs` raises it.".into()],
        tables: vec![t],
        figures: vec![],
    }
}
