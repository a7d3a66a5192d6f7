//! E2 activity: robots searching and prey in the arena over time.

use super::{Bands, E2, at, band};
use crate::analysis::common::opt;
use crate::logs::RunLogs;
use crate::stats;
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table, dashed, line};

/// Averages over 1000–2400 s of the mean curves, base and control (`None` without data
/// in the window).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Activity {
    /// Robots searching.
    pub searching: (Option<f64>, Option<f64>),
    /// Prey in the arena.
    pub prey_in_arena: (Option<f64>, Option<f64>),
    /// Standard deviation over runs of each run's average of robots searching, base and
    /// control.
    pub searching_sd: (Option<f64>, Option<f64>),
    /// Standard deviation over runs of each run's average of prey in the arena.
    pub prey_in_arena_sd: (Option<f64>, Option<f64>),
}

/// The 1000–2400 s window of the activity averages.
const WINDOW: (f64, f64) = (1000.0, 2400.0);

/// The standard deviation over runs of each run's average over [`WINDOW`] (`None` with
/// fewer than two runs with values there).
fn sd_over_runs(tgrid: &[f64], series: &[Vec<Option<f64>>]) -> Option<f64> {
    let per_run: Vec<f64> = series
        .iter()
        .filter_map(|s| {
            let w: Vec<f64> = tgrid
                .iter()
                .zip(s)
                .filter(|(t, _)| (WINDOW.0..=WINDOW.1).contains(*t))
                .filter_map(|(_, v)| *v)
                .collect();
            (!w.is_empty()).then(|| stats::mean(&w))
        })
        .collect();
    (per_run.len() >= 2).then(|| stats::sd(&per_run))
}

/// The activity section and its averages.
pub fn activity(e: &E2<'_>) -> (Section, Activity) {
    let (pairs, duration) = (e.pairs, e.duration);
    let (grid, tgrid, base_c, ctrl_c) = (&e.grid, &e.tgrid, &e.base, &e.control);
    let search_b: Vec<Vec<Option<f64>>> =
        base_c.iter().map(|c| c.searching.iter().map(|&v| Some(v as f64)).collect()).collect();
    let search_c: Vec<Vec<Option<f64>>> =
        ctrl_c.iter().map(|c| c.searching.iter().map(|&v| Some(v as f64)).collect()).collect();
    let prey_series = |r: &RunLogs| -> Vec<Option<f64>> {
        grid.iter().map(|&t| r.prey_in_arena.as_ref().and_then(|p| p.get(t as usize)).map(|&v| v as f64)).collect()
    };
    let prey_b: Vec<Vec<Option<f64>>> = pairs.iter().map(|p| prey_series(p.base)).collect();
    let prey_c: Vec<Vec<Option<f64>>> = pairs.iter().map(|p| prey_series(p.control)).collect();
    let Bands { mean: msb, band: bsb, sd: ssb } = band(tgrid, &search_b);
    let Bands { mean: msc, band: bsc, sd: ssc } = band(tgrid, &search_c);
    let Bands { mean: mpb, band: bpb, sd: spb } = band(tgrid, &prey_b);
    let Bands { mean: mpc, band: bpc, sd: spc } = band(tgrid, &prey_c);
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
    for &t in tgrid {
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
        let w: Vec<f64> = v.iter().filter(|x| (WINDOW.0..=WINDOW.1).contains(&x.0)).map(|x| x.1).collect();
        (!w.is_empty()).then(|| stats::mean(&w))
    };
    let mut avg = Table::new(
        "e2_activity_average",
        "Averages over 1000–2400 s of the mean curves, and the standard deviation over runs of each run's own average.",
        &["quantity", "base", "base_sd", "control", "control_sd"],
        true,
    );
    let sds = [
        (sd_over_runs(tgrid, &search_b), sd_over_runs(tgrid, &search_c)),
        (sd_over_runs(tgrid, &prey_b), sd_over_runs(tgrid, &prey_c)),
    ];
    for (name, (b, c), sd) in [("robots searching", (&msb, &msc), sds[0]), ("prey in the arena", (&mpb, &mpc), sds[1])]
    {
        avg.push(vec![name.into(), opt(window(b), 3), opt(sd.0, 3), opt(window(c), 3), opt(sd.1, 3)]);
    }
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
    let found = Activity {
        searching: (window(&msb), window(&msc)),
        prey_in_arena: (window(&mpb), window(&mpc)),
        searching_sd: sds[0],
        prey_in_arena_sd: sds[1],
    };
    let pm = |m: Option<f64>, s: Option<f64>| match (m, s) {
        (Some(m), Some(s)) => format!("{m:.2} (sd {s:.2} over runs)"),
        (m, _) => opt(m, 2),
    };
    let section = Section {
        id: "e2-activity".into(),
        title: "E2 — Activity".into(),
        paragraphs: vec![format!(
            "Over 1000–2400 s, on average {} robots search in the base runs against {} in the control runs, with {} and {} prey lying in the arena.",
            pm(window(&msb), sds[0].0),
            pm(window(&msc), sds[0].1),
            pm(window(&mpb), sds[1].0),
            pm(window(&mpc), sds[1].1)
        )],
        tables: vec![avg, act],
        figures: vec![Figure {
            name: "e2_activity".into(),
            caption: "Mean ± sd over pairs of the number of robots searching (left, from the logs: between an exit and the next retrieval or timeout) and of the prey in the arena (right).".into(),
            panels: vec![s_plot, p_plot],
            columns: 2,
        }],
    };
    (section, found)
}
