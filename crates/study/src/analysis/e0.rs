//! E0: the time a lone robot takes to find a prey, against a geometric distribution
//! (docs/model.md §7.11).

use super::common::f;
use crate::logs::RunLogs;
pub use crate::logs::Trial;
use crate::stats::{self, Geometric};
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table, line, steps};

/// The thesis's E0: the mean time to find a prey over its 15 trials, in seconds.
pub const THESIS_E0_MEAN_S: f64 = 416.18;

/// The times to find of the trials that found their prey before the cap, in trial order;
/// the others are censored at the cap.
pub fn found(trials: &[RunLogs], cap_s: f64) -> Vec<f64> {
    trials.iter().filter_map(|t| t.first_grasp_s.filter(|&g| g < cap_s)).collect()
}

/// Where E0's trials come from, for the section's first paragraph.
#[derive(Clone, Debug, PartialEq)]
pub enum Trials {
    /// Simulated trials of `thesis-time-to-find`, stopped at a cap of this many seconds.
    Simulated {
        /// The cap.
        cap_s: f64,
    },
    /// Measured trials read from a file.
    Measured {
        /// The file.
        file: String,
    },
}

/// E0: the time a lone robot takes to find a prey, against a geometric distribution.
pub fn e0(trials: &[RunLogs], cap_s: f64) -> (Section, Option<f64>) {
    let trials: Vec<Trial> = trials
        .iter()
        .map(|t| {
            let robot = t.robots.first().map(|r| r.name.clone()).unwrap_or_default();
            match t.first_grasp_s.filter(|&g| g < cap_s) {
                Some(time_s) => Trial { robot, time_s, found: true },
                None => Trial { robot, time_s: cap_s, found: false },
            }
        })
        .collect();
    e0_of(&trials, &Trials::Simulated { cap_s })
}

/// E0 from trials however obtained: simulated, or measured on real robots (a censored
/// trial, one that ended unfound, is left out of the fit, which makes the mean a lower
/// bound when trials are censored; the section says how many).
pub fn e0_of(trials: &[Trial], source: &Trials) -> (Section, Option<f64>) {
    let times: Vec<f64> = trials.iter().filter(|t| t.found).map(|t| t.time_s).collect();
    let mut table = Table::new(
        "e0_time_to_find",
        "Time from the start of the search to the gripper closing on the prey, per trial (the experimenter's stopwatch; trials that hit the cap are censored and left out).",
        &["trial", "robot", "time_to_find_s"],
        true,
    );
    for (i, t) in trials.iter().enumerate() {
        let v = if t.found { f(t.time_s, 1) } else { "censored".into() };
        table.push(vec![(i + 1).to_string(), t.robot.clone(), v]);
    }
    let first = match source {
        Trials::Simulated { cap_s } => format!(
            "{} trials, one robot and one prey placed uniformly over the annulus each, no search timeout (preset `thesis-time-to-find`); {} found the prey before the {} s cap.",
            trials.len(),
            times.len(),
            cap_s
        ),
        Trials::Measured { file } => format!(
            "{} trials measured, read from `{file}`; {} found the prey, {} ended without it (censored, left out of the fit).",
            trials.len(),
            times.len(),
            trials.len() - times.len()
        ),
    };
    let mut paragraphs = vec![first];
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
        "Mean time to find {:.1} s (sd {:.1} s). Geometric distribution on whole seconds with the same mean: p = {:.5} per second. Kolmogorov–Smirnov D = {:.3}, p = {:.3} (exact distribution of D for n = {}; the parameter was estimated from the same data, which makes the test conservative). The geometric median, the T_L this arena implies (a lone robot finds a prey before giving up with probability 1/2), is **{:.0} s** (the thesis used 228 s; its own E0, a mean of {THESIS_E0_MEAN_S} s, implies a geometric median of {:.0} s).",
        m,
        stats::sd(&times),
        g.p,
        ks.statistic,
        ks.p,
        times.len(),
        t_l,
        Geometric::with_mean(THESIS_E0_MEAN_S).median()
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
