//! Parameter recovery: data simulated at known parameter values (200 E0 trials and 20
//! colony runs, written as a lab would write them) are calibrated from another starting
//! point on other random numbers, and the fit must recover the values within the
//! uncertainty it reports.

use preyswarm_sim::config::Loaded;
use preyswarm_sim::{RunOptions, output, run};
use preyswarm_study::calibrate::{calibrate, plan::Plan};
use std::fmt::Write as _;
use std::path::PathBuf;

const TRUTH: [(&str, f64); 2] = [("calibration.prey_ahead", 0.11), ("traits.grip_loss.max", 2.0)];

fn truth_sets(pool_seed: u64) -> Vec<String> {
    let mut s = vec![GRIP_LOSS.to_string()];
    s.extend(TRUTH.iter().map(|(k, v)| format!("{k}={v}")));
    s.push(format!("colony.pool_seed={pool_seed}"));
    s
}

/// The grip-loss distribution written whole, so that its upper end can be set.
const GRIP_LOSS: &str = "traits.grip_loss={ dist = \"uniform\", min = 0.05, max = 0.6 }";

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("preyswarm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The measured data: seeds 5000… and pools of their own, none shared with the fit.
fn measure(dir: &std::path::Path) -> Vec<String> {
    let mut csv = String::from("trial,time_s,found\n");
    for t in 0..200u64 {
        let c = Loaded::preset("thesis-time-to-find", &truth_sets(9000 + t)).unwrap().config;
        let r = run(&c, 5000 + t, RunOptions { timeseries: false, ..RunOptions::default() }).unwrap();
        let (time, found) = r.first_grasp_s.map_or((r.duration_s, false), |s| (s, true));
        writeln!(csv, "{},{time},{found}", t + 1).unwrap();
    }
    std::fs::write(dir.join("e0.csv"), csv).unwrap();
    let mut dirs = Vec::new();
    for k in 0..20u64 {
        let loaded = Loaded::preset("thesis-control", &truth_sets(9500 + k)).unwrap();
        let r = run(&loaded.config, 6000 + k, RunOptions::default()).unwrap();
        let name = format!("control-{}", k + 1);
        output::write_run(&dir.join(&name), output::Existing::Replace, &loaded, &r).unwrap();
        dirs.push(format!("\"{name}\""));
    }
    dirs
}

// The slowest test of the suite: three whole fits of 20 simulated colony runs and 200 E0
// trials per candidate, about 360 evaluations (5–10 minutes on two cores). `.ci/run` runs
// it; `cargo test --release --workspace --test calibrate -- --ignored` does here.
#[test]
#[ignore = "5-10 minutes on two cores; .ci/run runs it"]
fn a_calibration_recovers_known_parameters_within_its_uncertainty() {
    let dir = scratch("recovery");
    let dirs = measure(&dir);
    let plan_text = format!(
        r#"
seed = 11
sets = ['{GRIP_LOSS}']
[e0]
trials = 200
file = "e0.csv"
[colony]
runs = 20
dirs = [{}]
[[parameter]]
key = "calibration.prey_ahead"
min = 0.07
max = 0.20
start = 0.17
[[parameter]]
key = "traits.grip_loss.max"
min = 0.1
max = 3.0
start = 0.6
[optimiser]
max_iters = 20
sd_tolerance = 0.02
refits = 2
curvature_step = 0.15
step = 0.25
design = 12
restarts = 1
"#,
        dirs.join(", ")
    );
    let plan = Plan::from_text(&plan_text, "recovery.toml").unwrap();
    let data = plan.data(&dir).unwrap();
    assert_eq!(data.e0_trials.as_ref().map(|t| t.len()), Some(200));
    assert_eq!(data.colony_runs.as_ref().map(|r| r.len()), Some(20));
    let c = calibrate(&plan, &data, &|_| {}).unwrap();
    let sd = c.uncertainty();
    let interval = c.half_width_95();
    eprintln!("{} evaluations; curvature {:?}, refits {:?}", c.trace.len(), c.curvature, c.refit_sd());
    let mut failed = Vec::new();
    for (k, (key, truth)) in TRUTH.iter().enumerate() {
        let (fit, sd, half) = (c.fit.values[k], sd[k].expect("refits give an sd"), interval[k].unwrap());
        let range = plan.parameter[k].max - plan.parameter[k].min;
        let refits: Vec<f64> = c.refits.iter().map(|r| r.values[k]).collect();
        eprintln!(
            "{key}: truth {truth}, fitted {fit:.4} ± {sd:.4}, 95 % ± {half:.4} (start {}; refits {refits:?})",
            c.start[k]
        );
        // The uncertainty must say something: below the sd of a uniform draw over the
        // bounds (0.29 of the range, what a flat distance would give); and the reported
        // 95 % interval must hold the truth.
        if sd >= 0.25 * range {
            failed.push(format!("{key}: sd {sd} is no uncertainty over a range of {range}"));
        }
        if (fit - truth).abs() > half {
            failed.push(format!("{key}: fitted {fit}, 95 % interval ± {half}, truth {truth}"));
        }
        // And the fit moved from its start towards the truth.
        if (fit - truth).abs() >= (c.start[k] - truth).abs() {
            failed.push(format!("{key}: the fit did not move towards the truth"));
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
    assert!(c.fit.cost < c.start_terms.iter().map(|t| t.value).sum::<f64>());
    let _ = std::fs::remove_dir_all(&dir);
}

const SMALL: &str = r#"
seed = 3
sets = ["run.duration=600.0"]
[e0]
trials = 24
mean_s = 300.0
n = 15
constraint = true
[colony]
runs = 3
window_s = [200.0, 600.0]
prey_in_arena = { value = 1.5 }
nu = { value = 5.0, sd = 1.0 }
[[parameter]]
key = "calibration.prey_ahead"
min = 0.07
max = 0.2
[[parameter]]
key = "front_sensor.robot_darkness"
min = 0.0
max = 1.0
[optimiser]
max_iters = 4
refits = 1
"#;

#[test]
fn a_calibration_is_the_same_on_one_thread_or_two() {
    let plan = Plan::from_text(SMALL, "small.toml").unwrap();
    let data = plan.data(std::path::Path::new(".")).unwrap();
    let on = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        pool.install(|| calibrate(&plan, &data, &|_| {}).unwrap())
    };
    // Only the wall-clock seconds may differ.
    let timeless = |mut c: preyswarm_study::calibrate::Calibration| {
        c.fit.seconds = 0.0;
        c.curvature_seconds = 0.0;
        c.refits.iter_mut().for_each(|r| r.seconds = 0.0);
        c
    };
    let (one, two) = (timeless(on(1)), timeless(on(2)));
    assert!(one.trace.len() > 3);
    assert_eq!(one, two);
    // The report and the calibrated configurations follow bit for bit.
    let files = |c: &preyswarm_study::calibrate::Calibration| {
        let mut f: Vec<(String, Vec<u8>)> =
            c.report(&plan, SMALL).files().into_iter().map(|f| (f.path, f.bytes)).collect();
        f.extend(c.configurations(&plan).unwrap().into_iter().map(|(n, t)| (n, t.into_bytes())));
        f
    };
    assert_eq!(files(&one), files(&two));
    // The calibrated configuration parses back and carries the fitted values.
    let (_, text) = &one.configurations(&plan).unwrap()[0];
    let back = Loaded::from_text(text, preyswarm_sim::config::Source::File("calibrated.toml".into()), &[]).unwrap();
    assert_eq!(back.config.calibration.prey_ahead, one.fit.values[0]);
    assert_eq!(back.config.front_sensor.robot_darkness, one.fit.values[1]);
}

#[test]
fn plans_with_bad_values_are_refused_with_the_key_and_what_is_allowed() {
    let bad = |from: &str, to: &str| {
        let text = SMALL.replace(from, to);
        Plan::from_text(&text, "plan.toml").unwrap_err().to_string()
    };
    let e = bad("key = \"calibration.prey_ahead\"", "key = \"calibration.nowhere\"");
    assert!(e.contains("plan.toml") && e.contains("parameter[0].key") && e.contains("nowhere"), "{e}");
    let e = bad("min = 0.07", "min = 0.5");
    assert!(e.contains("parameter[0].max"), "{e}");
    let e = bad("trials = 24", "trials = 0");
    assert!(e.contains("e0.trials"), "{e}");
    let e = bad("mean_s = 300.0", "mean_s = -1.0");
    assert!(e.contains("e0.mean_s"), "{e}");
    let e = bad("runs = 3", "runs = 1");
    assert!(e.contains("colony.runs"), "{e}");
    let e = bad("[optimiser]", "[optimiser]\nstep = 0.0");
    assert!(e.contains("optimiser"), "{e}");
    let e = bad("max_iters = 4", "max_iter = 4");
    assert!(e.contains("max_iter"), "{e}");
}

#[test]
fn a_run_read_back_from_its_directory_has_the_observables_it_had_in_memory() {
    use preyswarm_study::calibrate::observe::ColonyObs;
    use preyswarm_study::logs::RunLogs;
    let dir = scratch("read-back");
    for seed in [3u64, 4] {
        let loaded = Loaded::preset("thesis-control", &["colony.pool_seed=77".to_string()]).unwrap();
        let r = run(&loaded.config, seed, RunOptions::default()).unwrap();
        let sub = dir.join(format!("control-{seed}"));
        output::write_run(&sub, output::Existing::Replace, &loaded, &r).unwrap();
        let window = [1000.0, 2400.0];
        let memory = ColonyObs::of(&RunLogs::from_result(&r, "run"), window);
        let disk = ColonyObs::of(&RunLogs::read_dir(&sub).unwrap(), window);
        assert!(memory.retrieved > 0 && memory.prey_in_arena.is_some() && memory.nu.is_some());
        assert_eq!(memory, disk);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
