//! E2 individual capabilities: which robots of the pool end as foragers, and a χ² test of
//! whether the chance is the same for all.

use crate::analysis::common::f;
use crate::stats;
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table};
use std::collections::BTreeMap;

/// Robots of the pool above which the figure shows how the forager shares spread over the
/// robots instead of a bar for each robot (whose labels would overlap, and whose drawing at
/// a large colony's size would take gigabytes), and the table is left to its CSV.
pub const BARS_LIMIT: usize = 100;

/// The width of a bin of the forager shares' distribution (above [`BARS_LIMIT`] robots).
const SHARE_BIN: f64 = 0.05;

/// The individual-capabilities section from the allocation's per-robot counts.
pub fn individuals(per_robot: &BTreeMap<(String, u64), [u64; 3]>) -> (Section, stats::ChiSquare) {
    let mut ind = Table::new(
        "e2_individuals",
        "Per robot of the pool, over the base runs: runs attended, runs ending as forager, as loafer, the forager share and its Wilson 95 % interval. A robot of the pool (numbered below the highest seen) that took part in no base run has no data, not a share of 0.",
        &["robot", "runs", "forager", "loafer", "forager_share", "ci_low", "ci_high"],
        false,
    );
    // The pool as numbered: every number up to the highest seen of each stem, so that a
    // robot that never took part shows as such.
    let mut pool: BTreeMap<(String, u64), [u64; 3]> = per_robot.clone();
    let mut highest: BTreeMap<&str, u64> = BTreeMap::new();
    for (stem, n) in per_robot.keys().filter(|(stem, n)| !stem.is_empty() && *n > 0) {
        let h = highest.entry(stem).or_default();
        *h = (*h).max(*n);
    }
    for (stem, n) in highest {
        for k in 1..n {
            pool.entry((stem.to_string(), k)).or_insert([0; 3]);
        }
    }
    let names: Vec<String> = pool.keys().map(|k| k.0.clone() + &k.1.to_string()).collect();
    // Up to BARS_LIMIT robots a bar and a label each; above, the shares' distribution only.
    let bars_each = pool.len() <= BARS_LIMIT;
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
                if bars_each {
                    intervals.push((x, lo, hi));
                    labels.push(format!("{name} (n {})", c[0]));
                }
            }
            _ if bars_each => labels.push(format!("{name} (no data)")),
            _ => {}
        }
    }
    let chi = stats::chi_square_homogeneity(&rows);
    ind.inline = bars_each;
    let mut chi_t = Table::new(
        "e2_individuals_test",
        "Pearson χ² test that the chance of ending as forager is the same for every robot (no continuity correction).",
        &["chi2", "df", "p"],
        true,
    );
    chi_t.push(vec![f(chi.statistic, 4), chi.df.to_string(), f(chi.p, 5)]);
    let (ind_plot, caption) = if bars_each {
        let plot = Plot::new(
            "Share of runs ending as forager",
            "robot of the pool",
            "forager share",
            (0.4, pool.len() as f64 + 0.6),
            (0.0, 1.05),
        )
        .categories(&labels)
        .with(Item::Bars { label: Some("forager share, base runs".into()), bars, color: PALETTE[2].into() })
        .with(Item::Intervals {
            label: Some("Wilson 95 % interval".into()),
            intervals,
            color: PALETTE[7].into(),
        });
        let caption = "For each robot of the pool, the share of the base runs it took part in that it ended as a forager, with its Wilson 95 % interval; n is the number of those runs, and a robot that took part in none is marked no data.";
        (plot, caption.to_string())
    } else {
        let shares: Vec<f64> = bars.iter().map(|b| b.2).collect();
        let counts = share_histogram(&shares);
        let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
        let bins =
            counts.iter().enumerate().map(|(k, &c)| (k as f64 * SHARE_BIN, (k + 1) as f64 * SHARE_BIN, c as f64));
        let plot =
            Plot::new("Share of runs ending as forager", "forager share", "robots", (0.0, 1.0), (0.0, top * 1.05))
                .with(Item::Bars {
                    label: Some("robots, base runs".into()),
                    bars: bins.collect(),
                    color: PALETTE[2].into(),
                });
        let caption = format!(
            "How the {} robots of the pool that took part in a base run spread over the share of those runs they ended as a forager, in bins of {SHARE_BIN} (a share of 1 in the last); {} robots of the pool took part in none. Each robot's share and interval are in the table's CSV.",
            shares.len(),
            pool.len() - shares.len()
        );
        (plot, caption)
    };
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
        figures: vec![Figure { name: "e2_individuals".into(), caption, panels: vec![ind_plot], columns: 1 }],
    };
    (individuals, chi)
}

/// How many of `shares` (each in [0, 1]) fall in each bin of width [`SHARE_BIN`] from 0,
/// a share of 1 in the last bin.
fn share_histogram(shares: &[f64]) -> Vec<u64> {
    let bins = (1.0 / SHARE_BIN).round() as usize;
    let mut counts = vec![0; bins];
    for &v in shares {
        counts[((v / SHARE_BIN).floor() as usize).min(bins - 1)] += 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Robots `R1..=R{n}` of which robot k took part in `k % 5` runs, ending as forager in
    /// `k % 3` of them at most.
    fn pool(n: u64) -> BTreeMap<(String, u64), [u64; 3]> {
        (1..=n)
            .map(|k| {
                let runs = k % 5;
                let forager = (k % 3).min(runs);
                (("R".to_string(), k), [runs, forager, runs - forager])
            })
            .collect()
    }

    fn bars(p: &Plot) -> &[(f64, f64, f64)] {
        p.items.iter().find_map(|i| if let Item::Bars { bars, .. } = i { Some(&bars[..]) } else { None }).unwrap()
    }

    #[test]
    fn a_small_pool_gets_a_bar_per_robot_and_a_large_one_the_shares_distribution() {
        let (small, _) = individuals(&pool(BARS_LIMIT as u64));
        let plot = &small.figures[0].panels[0];
        assert_eq!(plot.x_categories.len(), BARS_LIMIT);
        // A bar for each robot with runs: robot k's forager share.
        let with_runs: Vec<u64> = (1..=BARS_LIMIT as u64).filter(|k| k % 5 > 0).collect();
        let heights: Vec<f64> = bars(plot).iter().map(|b| b.2).collect();
        let expected: Vec<f64> = with_runs.iter().map(|k| (k % 3).min(k % 5) as f64 / (k % 5) as f64).collect();
        assert_eq!(heights, expected);
        assert!(small.tables[0].inline);

        let n = BARS_LIMIT as u64 + 1;
        let (large, _) = individuals(&pool(n));
        let plot = &large.figures[0].panels[0];
        assert!(plot.x_categories.is_empty());
        let bins = bars(plot);
        assert_eq!(bins.len(), 20);
        // Each robot with runs counted once, in the bin its share falls in (a share of 1 in
        // the last), counted here by comparing with the bins' edges.
        let shares: Vec<f64> =
            (1..=n).filter(|k| k % 5 > 0).map(|k| (k % 3).min(k % 5) as f64 / (k % 5) as f64).collect();
        for (j, &(lo, hi, h)) in bins.iter().enumerate() {
            let last = j == bins.len() - 1;
            let inside = shares.iter().filter(|&&v| v >= lo - 1e-12 && (v < hi - 1e-12 || last)).count();
            assert_eq!(h, inside as f64, "bin {lo}..{hi}");
        }
        assert_eq!(bins.iter().map(|b| b.2).sum::<f64>(), shares.len() as f64);
        assert!(
            large.figures[0]
                .caption
                .contains(&format!("{} robots of the pool took part in none", n as usize - shares.len()))
        );
        // The table still holds every robot, for its CSV, but is not shown in full.
        assert_eq!(large.tables[0].rows.len(), n as usize);
        assert!(!large.tables[0].inline);
    }
}
