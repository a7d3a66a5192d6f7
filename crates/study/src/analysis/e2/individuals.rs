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
    (individuals, chi)
}
