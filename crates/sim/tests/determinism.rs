//! Same configuration and seed, same bytes.

use preyswarm_sim::config::Loaded;
use preyswarm_sim::{RunOptions, output, run};

fn files(preset: &str, seed: u64, dir: &std::path::Path) -> Vec<Vec<u8>> {
    let loaded = Loaded::preset(preset, &[]).unwrap();
    let r = run(&loaded.config, seed, RunOptions::default()).unwrap();
    output::write_run(dir, output::Existing::Replace, &loaded, &r).unwrap();
    output::RUN_FILES.iter().map(|f| std::fs::read(dir.join(f)).unwrap()).collect()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("preyswarm-det-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn same_configuration_and_seed_give_byte_identical_files() {
    for preset in ["thesis-efficiency", "thesis-vdr"] {
        let a = files(preset, 11, &tmp(&format!("{preset}-a")));
        let b = files(preset, 11, &tmp(&format!("{preset}-b")));
        assert_eq!(a, b, "{preset}");
        assert!(a[0].len() > 100, "events were logged");
    }
}

#[test]
fn runs_in_parallel_threads_give_the_same_bytes_as_alone() {
    let alone = files("thesis-efficiency", 12, &tmp("alone"));
    let handles: Vec<_> = (0..3)
        .map(|k| std::thread::spawn(move || files("thesis-efficiency", 12, &tmp(&format!("thread{k}")))))
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), alone);
    }
}

#[test]
fn another_seed_gives_another_run() {
    let a = files("thesis-efficiency", 1, &tmp("s1"));
    let b = files("thesis-efficiency", 2, &tmp("s2"));
    assert_ne!(a[0], b[0]);
}

#[test]
fn a_run_streamed_to_its_directory_writes_the_same_bytes_as_one_kept_in_memory() {
    for (preset, sets) in [("thesis-efficiency", vec![]), ("thesis-control", vec!["uplink.loss=0.4".to_string()])] {
        let loaded = Loaded::preset(preset, &sets).unwrap();
        let options = RunOptions { trajectory_every: 5, ..RunOptions::default() };
        let held = run(&loaded.config, 3, options).unwrap();
        let (a, b) = (tmp(&format!("{preset}-held")), tmp(&format!("{preset}-streamed")));
        output::write_run(&a, output::Existing::Refuse, &loaded, &held).unwrap();
        let streamed = output::run_into(&b, output::Existing::Refuse, &loaded, 3, options, false).unwrap();
        assert!(streamed.timeseries.is_empty(), "nothing is held");
        for f in output::RUN_FILES.iter().chain(&["trajectory.bin"]) {
            assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{preset}: {f}");
        }
        let listing = |d: &std::path::Path| {
            let mut v: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
            v.sort();
            v
        };
        assert_eq!(listing(&a), listing(&b), "no scratch file is left");
        // The retrievals the logs carry are in the rows (a lost log's are not).
        assert!(held.timeseries.last().unwrap().retrievals > 0);
    }
}

#[test]
fn a_run_too_long_to_hold_its_time_series_in_memory_is_refused_by_run() {
    let loaded = Loaded::preset("thesis-efficiency", &["run.duration=100000000".into()]).unwrap();
    let e = run(&loaded.config, 1, RunOptions::default()).unwrap_err();
    assert!(e.to_string().contains("streams it to disk"), "{e}");
}
