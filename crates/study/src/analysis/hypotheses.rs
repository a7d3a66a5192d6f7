//! The three hypotheses of the study, judged on a campaign's E2 findings.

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
        format!("final ν {:.3} (base) vs {:.3} (control) prey per robot-hour; base higher in {} of {} pairs; sign test p = {:.4}", e.final_nu.0, e.final_nu.1, e.final_sign.positive, e.final_sign.positive + e.final_sign.negative + e.final_sign.ties, e.final_sign.p),
        "one-sided sign test on final ν, p < 0.05".into(),
        verdict(h1_data, h1, "no run with duty time in one of the setups"),
    ]);
    let h2 = e.pairs > 0 && e.split_pairs as f64 >= 0.8 * e.pairs as f64;
    t.push(vec![
        "Adaptation splits the colony into foragers and loafers".into(),
        format!(
            "{} of {} pairs have both a forager and a loafer; {:.0} % of final P_l at or below {FORAGER_BOUNDARY}",
            e.split_pairs,
            e.pairs,
            100.0 * e.loafer_share
        ),
        "both classes present in at least 80 % of pairs".into(),
        verdict(e.pairs > 0, h2, "no pairs"),
    ]);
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
        paragraphs: vec!["Each hypothesis is judged by the criterion in the table on this campaign alone; the simulation was not tuned towards any outcome. With ten pairs, as in the thesis, the tests have little power: `--pairs` raises it.".into()],
        tables: vec![t],
        figures: vec![],
    }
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
    use crate::stats::{ChiSquare, PermutationTest, SignTest};

    fn findings(pairs: usize, nu: (f64, f64), df: u32, p: f64) -> E2Findings {
        E2Findings {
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
            activity: Activity { searching: (None, None), prey_in_arena: (None, None) },
        }
    }

    fn outcomes(e: &E2Findings) -> Vec<String> {
        let t = &hypotheses(e).tables[0];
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
}
