//! E2 individual capabilities: which robots of the pool end as foragers, and a χ² test of
//! whether the chance is the same for all.

use crate::analysis::common::f;
use crate::stats;
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table};
use std::collections::BTreeMap;

/// The individual-capabilities section from the allocation's per-robot counts.
pub fn individuals(per_robot: &BTreeMap<(String, u64), [u64; 3]>) -> (Section, stats::ChiSquare) {
    let mut ind = Table::new(
        "e2_individuals",
        "Per robot of the pool, over the base runs: runs attended, runs ending as forager, as loafer, the forager share and its Wilson 95 % interval. A robot of the pool (numbered below the highest seen) that took part in no base run has no data, not a share of 0.",
        &["robot", "runs", "forager", "loafer", "forager_share", "ci_low", "ci_high"],
        true,
    );
    // The pool as numbered: every number up to the highest seen of each stem, so that a
    // robot that never took part shows as such.
    let mut pool: BTreeMap<(String, u64), [u64; 3]> = per_robot.clone();
    for (stem, n) in per_robot.keys() {
        if !stem.is_empty() && *n > 0 {
            for k in 1..*n {
                pool.entry((stem.clone(), k)).or_insert([0; 3]);
            }
        }
    }
    let names: Vec<String> = pool.keys().map(|k| k.0.clone() + &k.1.to_string()).collect();
    let mut labels = Vec::new();
    let mut rows = Vec::new();
    let (mut bars, mut intervals) = (Vec::new(), Vec::new());
    for (k, (name, c)) in names.iter().zip(pool.values()).enumerate() {
        let ci = stats::wilson95(c[1], c[0]);
        let share = (c[0] > 0).then(|| c[1] as f64 / c[0] as f64);
        ind.push(vec![
            name.clone(),
            c[0].to_string(),
            c[1].to_string(),
            c[2].to_string(),
            share.map_or(String::new(), |v| f(v, 3)),
            ci.map_or(String::new(), |c| f(c.0, 3)),
            ci.map_or(String::new(), |c| f(c.1, 3)),
        ]);
        let x = k as f64 + 1.0;
        match (share, ci) {
            (Some(v), Some((lo, hi))) => {
                rows.push([c[1], c[2]]);
                bars.push((x - 0.4, x + 0.4, v));
                intervals.push((x, lo, hi));
                labels.push(format!("{name} (n {})", c[0]));
            }
            _ => labels.push(format!("{name} (no data)")),
        }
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
        (0.4, pool.len() as f64 + 0.6),
        (0.0, 1.05),
    )
    .categories(&labels)
    .with(Item::Bars { label: Some("forager share, base runs".into()), bars, color: PALETTE[2].into() })
    .with(Item::Intervals { label: Some("Wilson 95 % interval".into()), intervals, color: PALETTE[7].into() });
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
                "For each robot of the pool, the share of the base runs it took part in that it ended as a forager, with its Wilson 95 % interval; n is the number of those runs, and a robot that took part in none is marked no data."
                    .into(),
            panels: vec![ind_plot],
            columns: 1,
        }],
    };
    (individuals, chi)
}
