//! E2 efficiency: ν(t), prey retrieved per robot-hour of search, base against control,
//! with a sign test at each time.

use super::{Bands, E2, at, band};
use crate::analysis::common::{count, f, opt};
use crate::stats;
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table, dashed, line};

/// What the efficiency analysis found.
#[derive(Clone, Debug, PartialEq)]
pub struct Efficiency {
    /// One-sided sign test on final ν, base against control.
    pub final_sign: stats::SignTest,
    /// Mean final ν of base and control runs, prey per robot-hour.
    pub final_nu: (f64, f64),
    /// Bootstrap 95 % intervals over pairs of the mean final ν, base and control, and of
    /// their ratio.
    pub final_nu_ci: [Option<(f64, f64)>; 3],
    /// First time from which base ν exceeds control ν significantly at 95 %.
    pub significant_from_s: Option<f64>,
}

/// Bootstrap resamples of the final ν's intervals.
const RESAMPLES: u32 = 2000;

/// The efficiency section; `seed` seeds the bootstrap of the final ν's intervals.
pub fn efficiency(e: &E2<'_>, seed: u64) -> (Section, Efficiency) {
    let (pairs, duration, n) = (e.pairs, e.duration, e.pairs.len());
    let (grid, tgrid, base_c, ctrl_c) = (&e.grid, &e.tgrid, &e.base, &e.control);
    let nu_b: Vec<Vec<Option<f64>>> = base_c.iter().map(|c| c.nu_per_hour()).collect();
    let nu_c: Vec<Vec<Option<f64>>> = ctrl_c.iter().map(|c| c.nu_per_hour()).collect();
    let Bands { mean: mb, band: bb, sd: sb } = band(tgrid, &nu_b);
    let Bands { mean: mc, band: bc, sd: sc } = band(tgrid, &nu_c);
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
    let interval = |c: Option<(f64, f64)>, digits: usize| match c {
        Some((a, b)) => format!(" (95 % CI {a:.digits$}–{b:.digits$})"),
        None => String::new(),
    };
    let mut final_table = Table::new(
        "e2_nu_final",
        &format!("ν at {duration:.0} s in each pair, prey per robot-hour, and the ratio base/control."),
        &["pair", "base_team", "base_nu", "control_nu", "ratio"],
        true,
    );
    for (i, p) in pairs.iter().enumerate() {
        let team = team_label(p.base.robots.iter().map(|r| r.name.as_str()));
        let ratio = match (final_b[i], final_c[i]) {
            (Some(a), Some(b)) if b > 0.0 => f(a / b, 3),
            _ => String::new(),
        };
        final_table.push(vec![(i + 1).to_string(), team, opt(final_b[i], 3), opt(final_c[i], 3), ratio]);
    }
    final_table.push(vec!["mean".into(), String::new(), f(mfb, 3), f(mfc, 3), f(mfb / mfc, 3)]);
    let (ci, ci_table) = final_intervals(&final_b, &final_c, (mfb, mfc), duration, seed);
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
        "{} of runs of {duration:.0} s. In each pair the base run uses VDR and the control run a constant P_l = 1; both have the same robots of the pool and replay exactly the same prey (common random numbers). ν is computed from the logs: prey retrieved by t over the colony duty time by t (the sum over robots of the time from each exit to the next retrieval or timeout, a trip under way counted up to t).",
        count(n as u64, "pair")
    )];
    eff_par.push(format!(
        "At {duration:.0} s: mean ν {mfb:.3}{} (base) against {mfc:.3}{} (control) prey per robot-hour, a ratio of {:.3}{}; base higher in {}, control in {}, {}; one-sided sign test p = {:.4}. {}",
        interval(ci[0], 3),
        interval(ci[1], 3),
        mfb / mfc,
        interval(ci[2], 3),
        count(final_sign.positive as u64, "pair"),
        final_sign.negative,
        count(final_sign.ties as u64, "tie"),
        final_sign.p,
        match from {
            Some(t) => format!("The difference is significant at 95 % at every time from {t:.0} s on."),
            None => "There is no time from which the difference stays significant at 95 %.".into(),
        }
    ));
    if let Some(nt) = &e.lost_note {
        eff_par.push(nt.clone());
    }
    let efficiency = Section {
        id: "e2-efficiency".into(),
        title: "E2 — Efficiency".into(),
        paragraphs: eff_par,
        tables: vec![ci_table, final_table, nu_table],
        figures: vec![Figure {
            name: "e2_nu".into(),
            caption: "Left: ν(t), mean over pairs (lines) ± one standard deviation (bands), base (VDR) against control (P_l = 1). Right: p-value of the one-sided exact sign test at each time; the dashed line marks 0.05.".into(),
            panels: vec![nu_plot, p_plot],
            columns: 2,
        }],
    };
    (efficiency, Efficiency { final_sign, final_nu: (mfb, mfc), final_nu_ci: ci, significant_from_s: from })
}

/// The mean final ν of each setup and their ratio with percentile bootstrap 95 % intervals
/// over pairs (resampling pairs keeps each pair's base and control together), and their
/// table; `means` are the setups' mean final ν over every pair.
fn final_intervals(
    final_b: &[Option<f64>],
    final_c: &[Option<f64>],
    (mb, mc): (f64, f64),
    duration: f64,
    seed: u64,
) -> ([Option<(f64, f64)>; 3], Table) {
    let n = final_b.len();
    let mean_of = |v: &[Option<f64>], draw: &[usize]| {
        let x: Vec<f64> = draw.iter().filter_map(|&i| v[i]).collect();
        (!x.is_empty()).then(|| stats::mean(&x))
    };
    let ci = [
        stats::bootstrap95(n, RESAMPLES, seed, 1, |d| mean_of(final_b, d)),
        stats::bootstrap95(n, RESAMPLES, seed, 2, |d| mean_of(final_c, d)),
        stats::bootstrap95(n, RESAMPLES, seed, 3, |d| Some(mean_of(final_b, d)? / mean_of(final_c, d)?)),
    ];
    let mut table = Table::new(
        "e2_nu_final_ci",
        &format!(
            "Mean ν at {duration:.0} s of each setup and their ratio, with percentile bootstrap 95 % intervals over pairs ({RESAMPLES} resamples of the pairs, seeded by the master seed)."
        ),
        &["quantity", "value", "ci_low", "ci_high"],
        true,
    );
    for (name, v, c) in [("base_nu", mb, ci[0]), ("control_nu", mc, ci[1]), ("ratio", mb / mc, ci[2])] {
        table.push(vec![
            name.into(),
            f(v, 4),
            c.map_or(String::new(), |c| f(c.0, 4)),
            c.map_or(String::new(), |c| f(c.1, 4)),
        ]);
    }
    (ci, table)
}

/// Names of a team above which its cell in `e2_nu_final` gives its size and its first and
/// last names instead of every name.
const TEAM_NAMES_LIMIT: usize = 10;

/// A base run's team as `e2_nu_final` shows it: its robots' names, or, above
/// [`TEAM_NAMES_LIMIT`] robots, how many they are and the first and last of them.
fn team_label<'a>(names: impl ExactSizeIterator<Item = &'a str> + Clone) -> String {
    let n = names.len();
    if n <= TEAM_NAMES_LIMIT {
        return names.collect::<Vec<_>>().join(" ");
    }
    let (first, last) = (names.clone().next().unwrap_or_default(), names.last().unwrap_or_default());
    format!("{n} robots ({first} … {last})")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_team_is_named_by_its_size_and_its_ends() {
        let names: Vec<String> = (1..=TEAM_NAMES_LIMIT + 1).map(|k| format!("Mind{k}")).collect();
        let label = |k: usize| team_label(names[..k].iter().map(String::as_str));
        assert_eq!(label(3), "Mind1 Mind2 Mind3");
        assert_eq!(label(TEAM_NAMES_LIMIT).split(' ').count(), TEAM_NAMES_LIMIT);
        assert_eq!(
            label(TEAM_NAMES_LIMIT + 1),
            format!("{} robots (Mind1 … Mind{})", TEAM_NAMES_LIMIT + 1, TEAM_NAMES_LIMIT + 1)
        );
    }
}
