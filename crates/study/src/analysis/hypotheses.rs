//! The three hypotheses of the study, judged on a campaign's E2 findings.

use super::common::count;
use super::e2::{E2Findings, FORAGER_BOUNDARY};
use preyswarm_report::{Section, Table};

/// The three hypotheses of the study, each with its evidence and this campaign's outcome.
pub fn hypotheses(e: &E2Findings) -> Section {
    let mut t = Table::new(
        "hypotheses",
        "The three hypotheses of the study, the evidence of this campaign, and the outcome by the criterion stated.",
        &["hypothesis", "evidence", "criterion", "outcome"],
        true,
    );
    // ν needs duty time in both setups; a sign test needs a pair that differs.
    let h1_data = e.pairs > 0 && e.final_nu.0.is_finite() && e.final_nu.1.is_finite();
    let h1 = e.final_sign.p < 0.05 && e.final_nu.0 > e.final_nu.1;
    t.push(vec![
        "Adapting P_l raises efficiency".into(),
        format!(
            "final ν {:.3} (base) vs {:.3} (control) prey per robot-hour; base higher in {} of {}; sign test p = {:.4}",
            e.final_nu.0,
            e.final_nu.1,
            e.final_sign.positive,
            count((e.final_sign.positive + e.final_sign.negative + e.final_sign.ties) as u64, "pair"),
            e.final_sign.p
        ),
        "one-sided sign test on final ν, p < 0.05".into(),
        verdict(h1_data, h1, "no run with duty time in one of the setups"),
    ]);
    t.push(h2_row(e));
    // The test compares robots: with one robot, or none that ever left, there is nothing to compare.
    let h3_data = e.chi2.df > 0 && e.chi2.p.is_finite();
    let h3 = e.chi2.p < 0.05;
    t.push(vec![
        "The robots better at retrieving are more likely to become foragers".into(),
        format!("χ² = {:.3}, df = {}, p = {:.4}", e.chi2.statistic, e.chi2.df, e.chi2.p),
        "χ² test of homogeneity of the forager probability, p < 0.05 (the probability differs between robots)".into(),
        verdict(h3_data, h3, "fewer than two robots with final P_l values to compare"),
    ]);
    Section {
        id: "hypotheses".into(),
        title: "The three hypotheses".into(),
        paragraphs: vec![
            "Each hypothesis is judged by the criterion in the table on this campaign alone; the simulation was not tuned towards any outcome. With ten pairs, as in the thesis, the tests have little power: `--pairs` raises it.".into(),
            format!("H2 is judged by a test of division within colonies, not by how many pairs hold both classes: that share moves with the seed around any fixed threshold, and pooling every robot's P_l would find two classes even where whole colonies end alike. The test (in the task-allocation section) measures ρ, the correlation between teammates' final P_l beyond what each robot brings: a division of labour, one robot foraging because another loafs, makes it negative. H2 is supported when ρ's 95 % interval lies below {DIVISION_BOUNDARY}, Cohen's small effect for a correlation, not supported when it lies above, and borderline when it holds {DIVISION_BOUNDARY}; the pair share stays as description."),
        ],
        tables: vec![headline(e), t],
        figures: vec![],
    }
}

/// The smallest division H2 calls one: teammates' correlation ρ of −0.1, Cohen's small
/// effect for a correlation. Against ρ = 0 itself, a verdict on a colony with no division
/// at all would flip in one campaign in twenty however many pairs it has.
pub const DIVISION_BOUNDARY: f64 = -0.1;

/// The fewest colonies whose bootstrap interval of ρ H2 trusts: a percentile bootstrap
/// of a variance ratio over a handful of colonies is far too narrow.
pub const DIVISION_MIN_COLONIES: usize = 30;

/// H2: a division of the colony into foragers and loafers, by the division test.
fn h2_row(e: &E2Findings) -> Vec<String> {
    let share = format!(
        "{} of {} have both a forager and a loafer; {:.0} % of final P_l at or below {FORAGER_BOUNDARY}",
        e.split_pairs,
        count(e.pairs as u64, "pair"),
        100.0 * e.loafer_share
    );
    let criterion = format!(
        "teammates' correlation ρ of final P_l beyond each robot's own (the division test): supported if its 95 % interval lies below {DIVISION_BOUNDARY} (a division at least small by Cohen's scale), not supported if above, borderline if it holds {DIVISION_BOUNDARY}; undetermined with fewer than {DIVISION_MIN_COLONIES} colonies"
    );
    let Some(d) = e.division else {
        return vec![
            "Adaptation splits the colony into foragers and loafers".into(),
            share,
            criterion,
            "no data: fewer than two colonies of two robots, or no robot whose P_l differs between its runs".into(),
        ];
    };
    let interval = d.ci.map_or("no interval".into(), |(a, b)| format!("95 % interval {a:.3} to {b:.3}"));
    let outcome = match d.ci {
        _ if d.colonies < DIVISION_MIN_COLONIES => format!(
            "undetermined: {} colonies are too few for ρ's interval (at least {DIVISION_MIN_COLONIES}); ρ = {:.3}",
            d.colonies, d.rho
        ),
        Some((_, hi)) if hi < DIVISION_BOUNDARY => "supported".to_string(),
        Some((lo, _)) if lo > DIVISION_BOUNDARY => "not supported".to_string(),
        _ => format!("borderline (ρ = {:.3}, {interval})", d.rho),
    };
    vec![
        "Adaptation splits the colony into foragers and loafers".into(),
        format!(
            "teammates' correlation ρ = {:.3} ({interval}) over {} colonies, p = {:.4} for ρ below 0 ({} deals); {share}",
            d.rho, d.colonies, d.p, d.permutations
        ),
        criterion,
        outcome,
    ]
}

/// The headline results of E2, each with its interval: what `reproduce` and `analyse`
/// print.
fn headline(e: &E2Findings) -> Table {
    let mut t =
        Table::new("e2_headline", "The headline results of E2, each with its interval.", &["result", "value"], true);
    let ci = |c: Option<(f64, f64)>| c.map_or(String::new(), |(a, b)| format!(" (95 % CI {a:.3}–{b:.3})"));
    let per_hour =
        |v: f64, c| if v.is_finite() { format!("{v:.3} prey per robot-hour{}", ci(c)) } else { "no data".into() };
    t.push(vec!["final ν, base (VDR)".into(), per_hour(e.final_nu.0, e.final_nu_ci[0])]);
    t.push(vec!["final ν, control".into(), per_hour(e.final_nu.1, e.final_nu_ci[1])]);
    let ratio = e.final_nu.0 / e.final_nu.1;
    t.push(vec![
        "ratio of final ν, base/control".into(),
        if ratio.is_finite() { format!("{ratio:.3}{}", ci(e.final_nu_ci[2])) } else { "no data".into() },
    ]);
    let s = e.final_sign;
    t.push(vec![
        "sign test, final ν base > control".into(),
        format!(
            "base higher in {} of {} ({}), p = {:.4}",
            s.positive,
            count((s.positive + s.negative + s.ties) as u64, "pair"),
            count(s.ties as u64, "tie"),
            s.p
        ),
    ]);
    let p = e.performance;
    t.push(vec![
        "permutation test, prey retrieved base − control".into(),
        format!(
            "mean difference {:+.2} per pair; p = {:.4} (two-sided), {:.4} (base more); {}",
            p.mean_diff,
            p.p_two_sided,
            p.p_greater,
            if p.exact { "exact".to_string() } else { format!("{} random sign flips", p.resamples) }
        ),
    ]);
    let (below, all) = e.loafers;
    t.push(vec![
        "loafers' share of final P_l".into(),
        match crate::stats::wilson95(below, all) {
            Some((a, b)) => format!(
                "{:.1} % of {all} (Wilson 95 % CI {:.1}–{:.1} %)",
                100.0 * below as f64 / all as f64,
                100.0 * a,
                100.0 * b
            ),
            None => "no data".into(),
        },
    ]);
    t.push(vec![
        "division within colonies".into(),
        match e.division {
            Some(d) => format!(
                "teammates' correlation ρ = {:.3}{}, p = {:.4} for ρ below 0",
                d.rho,
                d.ci.map_or(String::new(), |(a, b)| format!(" (95 % CI {a:.3} to {b:.3})")),
                d.p
            ),
            None => "no data".into(),
        },
    ]);
    t.push(vec![
        "χ², forager probability across robots".into(),
        format!("χ² = {:.3}, df = {}, p = {:.4}", e.chi2.statistic, e.chi2.df, e.chi2.p),
    ]);
    let a = e.activity;
    let pm = |m: Option<f64>, s: Option<f64>| match (m, s) {
        (Some(m), Some(s)) => format!("{m:.2} ± {s:.2} sd"),
        (Some(m), None) => format!("{m:.2}"),
        _ => "no data".into(),
    };
    t.push(vec![
        "robots searching, 1000–2400 s".into(),
        format!("base {}, control {}", pm(a.searching.0, a.searching_sd.0), pm(a.searching.1, a.searching_sd.1)),
    ]);
    t.push(vec![
        "prey in the arena, 1000–2400 s".into(),
        format!(
            "base {}, control {}",
            pm(a.prey_in_arena.0, a.prey_in_arena_sd.0),
            pm(a.prey_in_arena.1, a.prey_in_arena_sd.1)
        ),
    ]);
    t
}

/// The outcome of a hypothesis: "no data" (and why) when its test could not be computed,
/// never a verdict on nothing.
fn verdict(data: bool, holds: bool, why_none: &str) -> String {
    match (data, holds) {
        (false, _) => format!("no data: {why_none}"),
        (true, true) => "supported".into(),
        (true, false) => "not supported".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::e2::activity::Activity;
    use crate::stats::{ChiSquare, DivisionTest, PermutationTest, SignTest};

    fn findings(pairs: usize, nu: (f64, f64), df: u32, p: f64) -> E2Findings {
        let division = (pairs > 1).then_some(DivisionTest {
            colonies: 1000,
            within: 1.3,
            expected: 1.0,
            rho: -0.3,
            ci: Some((-0.35, -0.25)),
            p: 0.001,
            permutations: 1000,
        });
        E2Findings {
            final_nu_ci: [None; 3],
            loafers: (pairs as u64, 2 * pairs as u64),
            division,
            final_sign: SignTest { positive: pairs as u32, negative: 0, ties: 0, p: 0.001 },
            final_nu: nu,
            pairs,
            split_pairs: pairs,
            chi2: ChiSquare { statistic: 20.0, df, p },
            significant_from_s: None,
            loafer_share: 0.5,
            performance: PermutationTest {
                mean_diff: 0.0,
                p_greater: 1.0,
                p_two_sided: 1.0,
                exact: true,
                resamples: 1,
            },
            retrieved: (0.0, 0.0),
            retrieved_fraction: (None, None),
            activity: Activity {
                searching: (None, None),
                prey_in_arena: (None, None),
                searching_sd: (None, None),
                prey_in_arena_sd: (None, None),
            },
        }
    }

    fn outcomes(e: &E2Findings) -> Vec<String> {
        let t = &hypotheses(e).tables[1];
        (0..3).map(|r| t.cell(r, "outcome").unwrap().to_string()).collect()
    }

    #[test]
    fn a_hypothesis_without_data_is_no_data_never_a_verdict() {
        assert_eq!(outcomes(&findings(10, (5.0, 4.0), 3, 0.001)), ["supported"; 3]);
        let none = outcomes(&findings(0, (f64::NAN, f64::NAN), 0, 1.0));
        assert!(none.iter().all(|o| o.starts_with("no data: ")), "{none:?}");
        let no_duty = outcomes(&findings(10, (f64::NAN, 4.0), 3, 0.001));
        assert!(no_duty[0].starts_with("no data") && no_duty[1] == "supported", "{no_duty:?}");
        let one_robot = outcomes(&findings(10, (5.0, 4.0), 0, 1.0));
        assert!(one_robot[2].starts_with("no data") && one_robot[0] == "supported", "{one_robot:?}");
        assert_eq!(outcomes(&findings(10, (5.0, 4.0), 3, 0.5))[2], "not supported");
    }

    #[test]
    fn h2_follows_the_division_tests_interval_and_is_borderline_only_when_it_holds_the_boundary() {
        let with = |rho: f64, ci: (f64, f64), p: f64| {
            let mut e = findings(1000, (5.0, 4.0), 3, 0.001);
            let (within, expected) = (1.0 - rho, 1.0);
            e.division =
                Some(DivisionTest { colonies: 1000, within, expected, rho, ci: Some(ci), p, permutations: 10000 });
            outcomes(&e)[1].clone()
        };
        assert_eq!(with(-0.2, (-0.25, -0.15), 0.0001), "supported");
        assert_eq!(with(0.01, (-0.02, 0.04), 0.3), "not supported");
        // Significantly below 0, but less than a small effect: not supported either.
        assert_eq!(with(-0.04, (-0.06, -0.02), 0.001), "not supported");
        let b = with(-0.1, (-0.13, -0.07), 0.0001);
        assert!(b.starts_with("borderline") && b.contains("-0.130 to -0.070"), "{b}");
        // Ten colonies are too few to judge, whatever the interval says.
        let mut few = findings(10, (5.0, 4.0), 3, 0.001);
        few.division = Some(DivisionTest {
            colonies: 10,
            within: 0.7,
            expected: 1.0,
            rho: 0.3,
            ci: Some((0.04, 0.4)),
            p: 0.9,
            permutations: 10000,
        });
        assert!(outcomes(&few)[1].starts_with("undetermined: 10 colonies"), "{:?}", outcomes(&few));
        // The pair share no longer decides: few split pairs, a clear division.
        let mut e = findings(1000, (5.0, 4.0), 3, 0.001);
        e.split_pairs = 100;
        assert_eq!(outcomes(&e)[1], "supported");
    }
}
