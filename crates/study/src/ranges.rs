//! How much a campaign varies: the same campaign under many master seeds, and each
//! headline figure's range across them beside the thesis's calibration data.

use crate::campaign::{ReproduceError, ReproduceOptions, run_campaign};
use crate::metrics::{METRICS, Metrics, THESIS};
use crate::stats::quantile;
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table};
use preyswarm_sim::campaign::Progress;

/// The headline figures of `campaigns` campaigns like `o`'s, under the master seeds
/// `o.seed`, `o.seed + 1`, …: each metric's 2.5, 50 and 97.5 % quantiles across them, beside
/// the thesis's measurement where it is calibration data. This is how much a study of
/// `o.pairs` pairs can vary from one campaign to the next.
pub fn ranges(o: &ReproduceOptions, campaigns: u32) -> Result<(Section, Vec<Metrics>), ReproduceError> {
    ranges_with_first(o, campaigns, None)
}

/// [`ranges`], given the metrics of the campaign under `o.seed` itself if they are known
/// already (from [`crate::reproduce::reproduce_and_measure`]), so that it runs one campaign
/// fewer: the same section and metrics.
pub fn ranges_with_first(
    o: &ReproduceOptions,
    campaigns: u32,
    first: Option<Metrics>,
) -> Result<(Section, Vec<Metrics>), ReproduceError> {
    use rayon::prelude::*;
    if campaigns == 0 || campaigns > 100_000 {
        return Err(ReproduceError::Invalid(format!("--campaigns {campaigns}: from 1 to 100000")));
    }
    let known = u64::from(first.is_some());
    let progress = Progress::counted("campaigns", campaigns as u64 - known, "campaigns", o.quiet);
    let rest: Vec<Metrics> = (known..campaigns as u64)
        .into_par_iter()
        .map(|k| {
            let ok = ReproduceOptions { seed: o.seed.wrapping_add(k), quiet: true, ..o.clone() };
            let m = Metrics::of(&run_campaign(&ok, true)?, ok.seed);
            progress.tick();
            Ok(m)
        })
        .collect::<Result<_, ReproduceError>>()?;
    let all: Vec<Metrics> = first.into_iter().chain(rest).collect();
    let mut panels = Vec::new();
    let mut t = Table::new(
        "validation_ranges",
        &format!(
            "Each headline figure over {campaigns} campaigns of {} E0 trials, E1 and {} E2 pairs (master seeds {} to {}): its 2.5, 50 and 97.5 % quantiles across the campaigns that have it, and the thesis's measurement where it is calibration data, with whether it lies inside the 95 % range.",
            o.e0_trials,
            o.pairs,
            o.seed,
            o.seed.wrapping_add(campaigns as u64 - 1)
        ),
        &["metric", "meaning", "campaigns", "p2_5", "median", "p97_5", "thesis", "thesis_inside"],
        true,
    );
    for (k, (name, meaning)) in METRICS.iter().enumerate() {
        let mut v: Vec<f64> = all.iter().filter_map(|m| m.values[k]).collect();
        v.sort_by(f64::total_cmp);
        let thesis = THESIS.iter().find(|x| x.0 == *name).map(|x| x.1);
        let q = |p: f64| if v.is_empty() { String::new() } else { format!("{:.4}", quantile(&v, p)) };
        let inside = match thesis {
            Some(x) if !v.is_empty() => (quantile(&v, 0.025) <= x && x <= quantile(&v, 0.975)).to_string(),
            _ => String::new(),
        };
        t.push(vec![
            name.to_string(),
            meaning.to_string(),
            v.len().to_string(),
            q(0.025),
            q(0.5),
            q(0.975),
            thesis.map(|x| format!("{x:.4}")).unwrap_or_default(),
            inside,
        ]);
        if !v.is_empty() {
            panels.push(range_panel(name, &v, thesis));
        }
    }
    let section = Section {
        id: "validation".into(),
        title: "How much a campaign varies".into(),
        paragraphs: vec![format!(
            "The same campaign under {campaigns} master seeds: new prey, new teams and a new pool of robots each time. A study of {}, as the thesis's, can give any value in these ranges. The thesis's measurements are shown for the calibration data only (E0 and the control colony); whatever the adaptive runs give is reported as it comes out.",
            crate::analysis::common::count(o.pairs as u64, "pair")
        )],
        tables: vec![t],
        figures: vec![Figure {
            name: "validation_ranges".into(),
            caption: format!(
                "Each headline figure across {campaigns} campaigns: histogram, its 2.5 and 97.5 % quantiles (dashed grey), and the thesis's measurement where it is calibration data (black)."
            ),
            panels,
            columns: 3,
        }],
    };
    Ok((section, all))
}

/// A histogram of one metric across campaigns, with its 95 % range and the thesis's value.
fn range_panel(name: &str, sorted: &[f64], thesis: Option<f64>) -> Plot {
    let (lo, hi) = (quantile(sorted, 0.0), quantile(sorted, 1.0));
    let (lo, hi) = match thesis {
        Some(x) => (lo.min(x), hi.max(x)),
        None => (lo, hi),
    };
    // A figure the same in every campaign still gets an axis a reader can see.
    let pad = if hi > lo { (hi - lo) * 0.05 } else { (lo.abs() * 0.1).max(1.0) };
    let (x0, x1) = (lo - pad, hi + pad);
    let bins = 20usize;
    let width = (x1 - x0) / bins as f64;
    let mut counts = vec![0u32; bins];
    for &v in sorted {
        counts[(((v - x0) / width) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1) as f64;
    let bars = counts
        .iter()
        .enumerate()
        .map(|(k, &c)| (x0 + k as f64 * width, x0 + (k + 1) as f64 * width, c as f64))
        .collect();
    let mut plot = Plot::new(name, name, "campaigns", (x0, x1), (0.0, top * 1.25 + 0.5))
        .with(Item::Bars { label: None, bars, color: PALETTE[0].into() })
        .with(Item::VLine { label: None, x: quantile(sorted, 0.025), color: "#999999".into() })
        .with(Item::VLine { label: None, x: quantile(sorted, 0.975), color: "#999999".into() });
    if let Some(x) = thesis {
        plot = plot.with(Item::VLine { label: Some(format!("thesis {x:.3}")), x, color: PALETTE[7].into() });
    }
    plot
}
