//! `analyse`'s readers against arbitrary run directories: the input is cut at NUL bytes
//! into `events.csv`, `manifest.json`, `summary.json`, `timeseries.csv`, an E0 trials file
//! and `robot_summary.csv`. Whatever they hold, reading gives a run or an error, never a
//! panic; a run that reads is analysed (as a pair with itself) and its figures (as SVG) and
//! tables rendered, again without a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use preyswarm_study::analysis::{self, Pair};
use preyswarm_study::logs::{RunLogs, RunTexts, parse_trials};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut parts = text.split('\0').map(str::to_string);
    let events = parts.next().unwrap_or_default();
    let (manifest, summary, timeseries) = (parts.next(), parts.next(), parts.next());
    if let Some(trials) = parts.next()
        && let Ok(t) = parse_trials(&trials, "trials.csv")
    {
        let file = "trials.csv".to_string();
        let _ = analysis::e0::e0_of(&t, &analysis::e0::Trials::Measured { file });
    }
    let texts = RunTexts { events, manifest, summary, timeseries, robot_summary: parts.next() };
    let Ok(run) = RunLogs::from_texts(Path::new("run"), &texts) else { return };
    assert!(run.duration_s > 0.0 && run.duration_s.is_finite());
    for r in &run.robots {
        for (_, p) in run.replay_p_leave(r) {
            assert!((0.0..=1.0).contains(&p), "P_l {p} of {}", r.name);
        }
    }
    let pairs = [Pair { base: &run, control: &run }];
    let (mut sections, findings) = analysis::e2(&pairs, 1);
    sections.push(analysis::hypotheses(&findings));
    // Every figure as SVG (the PNG is a rasterisation of the same SVG, and slow) and every
    // table as CSV: what a report of these logs would hold.
    for section in &sections {
        for figure in &section.figures {
            let svg = preyswarm_report::figures::svg_grid(&figure.panels, figure.columns);
            assert!(
                !svg.chars().any(|c| c.is_control() && !"\n\t\r".contains(c)),
                "control character in {}",
                figure.name
            );
        }
        for table in &section.tables {
            let _ = table.csv();
        }
    }
});
