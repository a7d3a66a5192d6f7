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
