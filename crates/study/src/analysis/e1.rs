//! E1: the Fixed against the Variable Delta Rule, each robot's P_l over time with the prey
//! left (docs/model.md §7.11).

use super::common::{curves, f, lost_note, opt};
use crate::logs::RunLogs;
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table, steps};
use preyswarm_robot::leaving::reached_p_min;
use preyswarm_robot::{EventKind, seconds};

/// When the last robot of a run reached P_min (replayed from its log with its own
/// constants), in seconds; `None` if one never did or the run has no robot.
pub fn all_reached_p_min(run: &RunLogs) -> Option<f64> {
    let mut last: Option<f64> = None;
    for r in &run.robots {
        let t = reached_p_min(&run.replay_p_leave(r), r.leaving.p_min).map(|c| seconds(c as u64))?;
        last = Some(last.map_or(t, |l: f64| l.max(t)));
    }
    last
}

/// One rule's run: its last retrieval, and each robot's wait from it to P_min.
struct Waits<'a> {
    rule: &'a str,
    last_retrieval: Option<f64>,
    after: Vec<Option<f64>>,
}

/// The panel of each robot's wait from its run's last retrieval to P_min, VDR beside FDR.
fn wait_panel(run: &RunLogs, waits: &[Waits<'_>]) -> Plot {
    let names: Vec<String> = run.robots.iter().map(|r| r.name.clone()).collect();
    let longest = waits.iter().flat_map(|w| w.after.iter().flatten()).cloned().fold(0.0, f64::max);
    let mut plot = Plot::new(
        "From the last retrieval to P_min",
        "robot",
        "time after the last retrieval (s)",
        (0.4, names.len() as f64 + 0.6),
        (0.0, (longest * 1.2).max(10.0)),
    )
    .categories(&names);
    for (k, Waits { rule, last_retrieval: last, after: wait }) in waits.iter().enumerate() {
        let offset = if k == 0 { -0.36 } else { 0.02 };
        let bars: Vec<(f64, f64, f64)> = wait
            .iter()
            .enumerate()
            .filter_map(|(i, w)| w.map(|w| (i as f64 + 1.0 + offset, i as f64 + 1.34 + offset, w.max(0.0))))
            .collect();
        let label = match last {
            Some(l) => format!("{rule} (last retrieval at {l:.0} s)"),
            None => format!("{rule} (no retrieval)"),
        };
        plot = plot.with(Item::Bars { label: Some(label), bars, color: PALETTE[k].into() });
    }
    plot
}

/// E1: each robot's P_l over time under VDR and FDR, and how long after the last
/// retrieval each reached P_min.
pub fn e1(vdr: &RunLogs, fdr: &RunLogs, initial_prey: u32) -> Section {
    let mut table = Table::new(
        "e1_p_min",
        "When each robot's P_l first reached P_min (replayed from its log with the run's rule), and its outcomes.",
        &["rule", "robot", "reached_p_min_s", "after_last_retrieval_s", "retrievals", "timeouts", "final_p_l"],
        true,
    );
    let mut panels = Vec::new();
    // Per rule: the last retrieval, and each robot's wait from it to P_min.
    let mut waits: Vec<Waits<'_>> = Vec::new();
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
        let last_retrieval = run
            .robots
            .iter()
            .flat_map(|r| r.events.iter().filter(|e| e.kind == EventKind::Retrieval).map(|e| e.time_s()))
            .reduce(f64::max);
        let mut wait = Vec::new();
        for (k, r) in run.robots.iter().enumerate() {
            let replay = run.replay_p_leave(r);
            let mut pts: Vec<(f64, f64)> = replay.iter().map(|&(c, p)| (seconds(c as u64), p)).collect();
            pts.push((end, replay.last().map_or(0.0, |x| x.1)));
            // The robot's own P_min, as its header reported it.
            let t_min = reached_p_min(&replay, r.leaving.p_min).map(|c| seconds(c as u64));
            reached.push(t_min);
            let after = t_min.zip(last_retrieval).map(|(t, l)| t - l);
            wait.push(after);
            let count = |kind| r.events.iter().filter(|e| e.kind == kind).count();
            table.push(vec![
                name.into(),
                r.name.clone(),
                opt(t_min, 1),
                opt(after, 1),
                count(EventKind::Retrieval).to_string(),
                count(EventKind::Timeout).to_string(),
                f(replay.last().map_or(0.0, |x| x.1), 4),
            ]);
            plot = plot.with(steps(&r.name, pts, PALETTE[k % PALETTE.len()]));
        }
        plot = plot.with(Item::HLine { label: Some("P_min".into()), y: p_min, color: PALETTE[7].into() });
        if let Some(l) = last_retrieval {
            plot = plot.with(Item::VLine { label: Some("last retrieval".into()), x: l, color: PALETTE[2].into() });
        }
        panels.push(plot);
        let c = curves(run, &[end as u32]);
        waits.push(Waits { rule: name, last_retrieval, after: wait });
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
    panels.push(wait_panel(vdr, &waits));
    Section {
        id: "e1".into(),
        title: "E1 — Fixed against Variable Delta Rule".into(),
        paragraphs,
        tables: vec![table],
        figures: vec![Figure {
            name: "e1_p_leave".into(),
            caption: "Top: each robot's leaving probability over time under VDR (left) and FDR (right), replayed from its log; the dashed lines mark P_min and the run's last retrieval. Bottom: how long after the last retrieval each robot's P_l reached P_min under each rule (no bar: it never did) — where the rules differ, since both retrieve the same prey before P_l falls.".into(),
            panels,
            columns: 2,
        }],
    }
}
