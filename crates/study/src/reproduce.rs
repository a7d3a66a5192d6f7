//! The study's whole campaign, and the analysis of logs from anywhere.
//!
//! [`reproduce`] runs E0 (time to find a prey), E1 (FDR against VDR) and E2 (ten pairs of
//! base and control runs by default) from one master seed, in parallel, and analyses them
//! from the robots' uploaded logs into a [`Report`]. [`analyse_dirs`] makes the E2 part of
//! the same report from run directories that anything may have produced.

use crate::analysis::common::count;
use crate::analysis::{self, Pair};
use crate::campaign::{ReproduceError, ReproduceOptions, run_campaign};
use crate::logs::{LogError, RunLogs};
use crate::metrics::Metrics;
use preyswarm_report::{Report, Section};
use serde_json::json;
use std::path::PathBuf;

/// Runs the campaign and analyses it.
pub fn reproduce(o: &ReproduceOptions) -> Result<Report, ReproduceError> {
    reproduce_and_measure(o).map(|(report, _)| report)
}

/// [`reproduce`], and the campaign's headline figures ([`Metrics::of`] the campaign), so
/// that `reproduce --campaigns` counts it as the first of its campaigns instead of running
/// it again.
pub fn reproduce_and_measure(o: &ReproduceOptions) -> Result<(Report, Metrics), ReproduceError> {
    let c = run_campaign(o, true)?;
    let (e0, t_l) = analysis::e0(&c.e0, c.e0_cap_s);
    let (vdr, fdr) = c.e1.as_ref().expect("the campaign ran E1");
    let e1 = analysis::e1(vdr, fdr, c.e1_initial_prey);
    let pairs = c.pairs();
    let (e2, findings) = analysis::e2(&pairs, o.seed);
    let metrics = Metrics::with_findings(&c, &findings);
    let mut sections = vec![e0, e1];
    sections.extend(e2);
    sections.push(analysis::hypotheses(&findings));
    sections.push(crate::model::ModelParams::default().section());
    let intro = vec![
        format!(
            "A simulated campaign of the experiments of *Prey Retrieval by a Swarm of Robots*: E0 ({}), E1 (one VDR and one FDR run), E2 ({} of base and control runs, teams of {} drawn from a pool of {} robots). Master seed {}; preyswarm {}. Every analysis is computed from the event logs the robots uploaded to the base{}.",
            count(o.e0_trials as u64, "trial"),
            count(o.pairs as u64, "pair"),
            o.team,
            o.pool,
            o.seed,
            preyswarm_sim::provenance::long_version(),
            if c.configurations[0].1.uplink.enabled {
                " over the simulated infrared link"
            } else {
                " (taken directly: the link is switched off)"
            }
        ),
        format!(
            "The thesis's sections map as follows: E0 is its measurement of the time to find a prey and the choice of T_L (here T_L = {}); E1 its comparison of the Fixed and Variable Delta Rules; E2 its efficiency experiment and the analyses of efficiency, performance, activity, task allocation and individual capabilities; the last section states the three hypotheses with this campaign's evidence.",
            t_l.map(|t| format!("{t:.0} s")).unwrap_or_else(|| "undetermined".into())
        ),
        match c.t_l_from_e0 {
            Some(t) => format!(
                "E1 and E2 ran with the T_L this campaign's E0 implies, **{t:.0} s** (`--t-l-from-e0`), where the thesis used 228 s."
            ),
            None => format!(
                "E1 and E2 ran with T_L = {:.0} s, the thesis's; `--t-l-from-e0` gives them the T_L of E0 instead, as the thesis's protocol prescribes.",
                c.configurations.last().map_or(228.0, |x| x.1.controller.t_l)
            ),
        },
    ];
    let configs: serde_json::Map<String, serde_json::Value> = c
        .configurations
        .iter()
        .map(|(k, c)| (k.to_string(), serde_json::to_value(c).expect("configurations serialise")))
        .collect();
    let manifest = json!({
        "provenance": preyswarm_sim::provenance::block(),
        "seed": o.seed,
        "pairs": o.pairs,
        "e0_trials": o.e0_trials,
        "pool": o.pool,
        "teams": c.teams,
        "t_l_from_e0": c.t_l_from_e0,
        "overrides": o.sets,
        "configurations": configs,
        "note": "configurations are those of the first run of each kind; teams list the pool numbers of each pair",
    });
    let report =
        Report { title: "preyswarm — reproduction of the prey-retrieval study".into(), intro, sections, manifest };
    Ok((report, metrics))
}

/// E0 from a file of measured trials (see [`crate::logs::parse_trials`]): the geometric
/// fit, the KS test and the T_L they imply, as for simulated trials.
pub fn analyse_e0(path: &std::path::Path) -> Result<Section, ReproduceError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ReproduceError::Log(LogError::unreadable(&file, &e)))?;
    let trials = crate::logs::parse_trials(&text, &file)?;
    Ok(analysis::e0::e0_of(&trials, &analysis::e0::Trials::Measured { file }).0)
}

/// The E2 analyses of run directories: the i-th base with the i-th control.
pub fn analyse_dirs(base: &[PathBuf], control: &[PathBuf], seed: u64, quiet: bool) -> Result<Report, ReproduceError> {
    if base.is_empty() || base.len() != control.len() {
        return Err(ReproduceError::Invalid(format!(
            "give as many --control directories as --base directories (got {} and {}); the i-th of each make a pair",
            base.len(),
            control.len()
        )));
    }
    // One directory in two places would pair a run with itself or count it twice.
    let mut seen: std::collections::HashMap<PathBuf, &PathBuf> = std::collections::HashMap::new();
    for d in base.iter().chain(control) {
        let key = d.canonicalize().unwrap_or_else(|_| d.clone());
        if let Some(first) = seen.insert(key, d) {
            return Err(ReproduceError::Invalid(format!(
                "{} and {} are the same run directory; every base and control run must be a run of its own",
                first.display(),
                d.display()
            )));
        }
    }
    let progress = preyswarm_sim::progress::Progress::counted("read", 2 * base.len() as u64, "run directories", quiet);
    let read = |d: &PathBuf| {
        let logs = RunLogs::read_dir(d);
        progress.tick();
        logs
    };
    let b: Vec<RunLogs> = base.iter().map(read).collect::<Result<_, _>>()?;
    let c: Vec<RunLogs> = control.iter().map(read).collect::<Result<_, _>>()?;
    progress.finish();
    let pairs: Vec<Pair<'_>> = b.iter().zip(&c).map(|(base, control)| Pair { base, control }).collect();
    let (e2, findings) = analysis::e2(&pairs, seed);
    let mut sections: Vec<Section> = e2;
    sections.push(analysis::hypotheses(&findings));
    let intro = vec![format!(
        "The E2 analyses of {} of run directories (base: {}; control: {}), computed from their `events.csv` logs.",
        count(pairs.len() as u64, "pair"),
        base.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
        control.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )];
    let manifest = json!({
        "provenance": preyswarm_sim::provenance::block(),
        "seed": seed,
        "base": base.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "control": control.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    Ok(Report { title: "preyswarm — analysis of paired runs".into(), intro, sections, manifest })
}
