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
    let h1 = e.final_sign.p < 0.05 && e.final_nu.0 > e.final_nu.1;
    t.push(vec![
        "Adapting P_l raises efficiency".into(),
        format!("final ν {:.3} (base) vs {:.3} (control) prey per robot-hour; base higher in {} of {} pairs; sign test p = {:.4}", e.final_nu.0, e.final_nu.1, e.final_sign.positive, e.final_sign.positive + e.final_sign.negative + e.final_sign.ties, e.final_sign.p),
        "one-sided sign test on final ν, p < 0.05".into(),
        if h1 { "supported".into() } else { "not supported".into() },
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
        if h2 { "supported".into() } else { "not supported".into() },
    ]);
    let h3 = e.chi2.p < 0.05;
    t.push(vec![
        "The robots better at retrieving are more likely to become foragers".into(),
        format!("χ² = {:.3}, df = {}, p = {:.4}", e.chi2.statistic, e.chi2.df, e.chi2.p),
        "χ² test of homogeneity of the forager probability, p < 0.05 (the probability differs between robots)".into(),
        if h3 { "supported".into() } else { "not supported".into() },
    ]);
    Section {
        id: "hypotheses".into(),
        title: "The three hypotheses".into(),
        paragraphs: vec!["Each hypothesis is judged by the criterion in the table on this campaign alone; the simulation was not tuned towards any outcome. With ten pairs, as in the thesis, the tests have little power: `--pairs` raises it.".into()],
        tables: vec![t],
        figures: vec![],
    }
}
