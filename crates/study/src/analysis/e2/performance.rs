//! E2 performance: prey retrieved per pair, base against control, with a paired
//! permutation test.

use super::E2;
use crate::analysis::common::Curves;
use crate::analysis::common::f;
use crate::stats;
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table};

/// What the performance analysis found.
#[derive(Clone, Debug, PartialEq)]
pub struct Performance {
    /// The paired permutation test on prey retrieved, base minus control.
    pub test: stats::PermutationTest,
    /// Mean prey retrieved per run (logged), base and control.
    pub retrieved: (f64, f64),
    /// Prey retrieved over prey appeared, summed over the pairs, base and control (`None`
    /// when the appearances are not recorded).
    pub retrieved_fraction: (Option<f64>, Option<f64>),
}

/// The performance section and what it found; `seed` seeds the Monte Carlo permutation
/// test beyond 20 pairs.
pub fn performance(e: &E2<'_>, seed: u64) -> (Section, Performance) {
    let (pairs, n) = (e.pairs, e.pairs.len());
    let (base_c, ctrl_c) = (&e.base, &e.control);
    let mut perf = Table::new(
        "e2_performance",
        "Prey per pair: appeared (the same schedule in both runs), retrieved in the base and in the control run (retrieval events logged).",
        &["pair", "appeared", "retrieved_base", "retrieved_control", "difference"],
        true,
    );
    let retrieved =
        |c: &[Curves]| -> Vec<u32> { c.iter().map(|c| c.retrievals.last().copied().unwrap_or(0)).collect() };
    let (ret_b, ret_c) = (retrieved(base_c), retrieved(ctrl_c));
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
    let appeared: Option<u32> = pairs.iter().map(|p| p.base.prey_appeared).sum();
    let fraction = |r: &[u32]| appeared.filter(|&a| a > 0).map(|a| r.iter().sum::<u32>() as f64 / a as f64);
    let found = Performance {
        test: perm,
        retrieved: (stats::mean(&rb), stats::mean(&rc)),
        retrieved_fraction: (fraction(&ret_b), fraction(&ret_c)),
    };
    (performance, found)
}
