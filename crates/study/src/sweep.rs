//! A sweep's summary: per point, each metric's mean, sd and 95 % confidence interval, and
//! a figure of each metric against the first factor.

use crate::stats::mean_ci95;
use preyswarm_report::{Figure, Item, OutFile, PALETTE, Plot, Table};
use preyswarm_sim::sweep::{Record, Sweep};

/// The summary table: one row per point, in point order: the factors, the number of runs,
/// and for each metric its mean, sd and 95 % CI (`METRIC_mean`, `METRIC_sd`,
/// `METRIC_ci_low`, `METRIC_ci_high`; empty where no run has a value, the CI empty with
/// one run).
pub fn summary(sweep: &Sweep, records: &[Record]) -> Table {
    let metrics = sweep.metrics();
    let mut header: Vec<String> = sweep.plan.factors.iter().map(|f| f.key.clone()).collect();
    header.extend(["point".to_string(), "runs".to_string()]);
    for m in &metrics {
        header.extend(["mean", "sd", "ci_low", "ci_high"].map(|s| format!("{m}_{s}")));
    }
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    let caption = "Each point of the sweep: its factors, its runs, and each metric's mean, standard deviation and 95 % confidence interval of the mean (Student's t).";
    let mut t = Table::new("summary", caption, &h, false);
    for (point, group) in by_point(records) {
        let mut row: Vec<String> = group[0].factors.iter().map(|(_, v)| v.trim_matches('"').to_string()).collect();
        row.extend([point.to_string(), group.len().to_string()]);
        for m in 0..metrics.len() {
            let values: Vec<f64> = group.iter().filter_map(|r| r.metrics[m]).collect();
            let cell = |v: f64| if v.is_finite() { format!("{v}") } else { String::new() };
            match mean_ci95(&values) {
                Some((mean, sd, lo, hi)) => row.extend([cell(mean), cell(sd), cell(lo), cell(hi)]),
                None => row.extend(std::iter::repeat_n(String::new(), 4)),
            }
        }
        t.push(row);
    }
    t
}

/// The records grouped by point, in point order (records come in run order).
fn by_point(records: &[Record]) -> Vec<(u64, Vec<&Record>)> {
    let mut out: Vec<(u64, Vec<&Record>)> = Vec::new();
    for r in records {
        match out.last_mut() {
            Some((p, g)) if *p == r.point => g.push(r),
            _ => out.push((r.point, vec![r])),
        }
    }
    out
}

/// A figure per metric against the first factor (when it is a number): each point's mean
/// with its 95 % CI as a band; points that share the first factor's value but differ in
/// the others are drawn as separate series. `None` when the first factor is not numeric.
pub fn figures(sweep: &Sweep, records: &[Record]) -> Vec<Figure> {
    let Some(first) = sweep.plan.factors.first() else { return Vec::new() };
    let groups = by_point(records);
    let x_of = |g: &[&Record]| g[0].factors[0].1.parse::<f64>().ok();
    if groups.iter().any(|(_, g)| x_of(g).is_none()) {
        return Vec::new();
    }
    // Series: the other factors' values.
    let series_of = |g: &[&Record]| -> String {
        g[0].factors[1..].iter().map(|(k, v)| format!("{k} = {}", v.trim_matches('"'))).collect::<Vec<_>>().join(", ")
    };
    let mut names: Vec<String> = Vec::new();
    for (_, g) in &groups {
        let s = series_of(g);
        if !names.contains(&s) {
            names.push(s);
        }
    }
    let mut out = Vec::new();
    for (m, metric) in sweep.metrics().iter().enumerate() {
        let mut plot_items = Vec::new();
        let (mut lo_y, mut hi_y) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut lo_x, mut hi_x) = (f64::INFINITY, f64::NEG_INFINITY);
        for (k, name) in names.iter().take(PALETTE.len()).enumerate() {
            let mut line = Vec::new();
            let mut band = Vec::new();
            for (_, g) in groups.iter().filter(|(_, g)| &series_of(g) == name) {
                let values: Vec<f64> = g.iter().filter_map(|r| r.metrics[m]).collect();
                let (Some(x), Some((mean, _, lo, hi))) = (x_of(g), mean_ci95(&values)) else { continue };
                line.push((x, mean));
                let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (mean, mean) };
                band.push((x, lo, hi));
                (lo_y, hi_y, lo_x, hi_x) = (lo_y.min(lo), hi_y.max(hi), lo_x.min(x), hi_x.max(x));
            }
            let color = PALETTE[k].to_string();
            let label = if name.is_empty() { "mean".to_string() } else { name.clone() };
            plot_items.push(Item::Band { label: None, points: band, color: color.clone() });
            plot_items.push(Item::Line { label: Some(label), points: line, color, dashed: false, step: false });
        }
        if !lo_y.is_finite() {
            continue;
        }
        let pad = ((hi_y - lo_y) * 0.08).max(1e-9);
        let xpad = if hi_x > lo_x { 0.0 } else { 0.5 };
        let mut plot = Plot::new(metric, &first.key, metric, (lo_x - xpad, hi_x + xpad), (lo_y - pad, hi_y + pad));
        for item in plot_items {
            plot = plot.with(item);
        }
        out.push(Figure {
            name: format!("sweep_{metric}"),
            caption: format!(
                "{metric} against {}: each point's mean over its runs, with its 95 % confidence interval shaded.",
                first.key
            ),
            panels: vec![plot],
            columns: 1,
        });
    }
    out
}

/// The sweep's tables and figures as files of its directory: `results.csv`,
/// `summary.csv` and `figures/sweep_METRIC.{svg,png}`.
pub fn files(sweep: &Sweep, records: &[Record]) -> Vec<OutFile> {
    let table = preyswarm_sim::sweep::table(sweep, records);
    let mut out = vec![
        OutFile::new("results.csv".into(), preyswarm_sim::sweep::table_csv(&table).into_bytes()),
        OutFile::new("summary.csv".into(), summary(sweep, records).csv().into_bytes()),
    ];
    for f in figures(sweep, records) {
        for file in f.files() {
            out.push(OutFile::new(format!("figures/{}", file.path), file.bytes));
        }
    }
    out
}
