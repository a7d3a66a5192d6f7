//! The files of a run directory, each written completely or not at all.
//!
//! Every file is written to a temporary name in the same directory and renamed into
//! place, so an interrupted run leaves whole files or none; `manifest.json` is written
//! last and marks a complete run directory.

use crate::config::Loaded;
use crate::run::RunResult;
use crate::timeseries::timeseries_csv;
use preyswarm_robot::CYCLES_PER_S;
use serde_json::json;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The files of a run directory, in the order they are written.
pub const RUN_FILES: [&str; 4] = ["events.csv", "timeseries.csv", "summary.json", "manifest.json"];

/// Writes `bytes` to `dir/name` through a temporary file and a rename.
pub fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> std::io::Result<PathBuf> {
    let target = dir.join(name);
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, &target)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map(|_| target)
}

/// `events.csv`: one row per logged event.
pub fn events_csv(result: &RunResult) -> String {
    let mut s = String::from("time_s,robot,event\n");
    for e in result.events() {
        // Times are whole control cycles, tenths of a second: written exactly.
        let (whole, tenth) = (e.cycle / CYCLES_PER_S, e.cycle % CYCLES_PER_S);
        let _ = writeln!(s, "{whole}.{tenth},{},{}", result.robots[e.robot].name, e.kind.name());
    }
    s
}

/// `summary.json`: totals and per-robot results.
pub fn summary_json(result: &RunResult) -> serde_json::Value {
    json!({
        "seed": result.seed,
        "duration_s": result.duration_s,
        "stopped_because": result.stopped_because.name(),
        "prey_appeared": result.prey_appeared,
        "prey_retrieved": result.prey_retrieved,
        "retrievals_logged": result.retrievals(),
        "logs_lost": result.logs_lost(),
        "duty_time_s": result.duty_time_s,
        "nu": result.nu(),
        "first_grasp_s": result.first_grasp_s,
        "robots": result.robots,
    })
}

/// `manifest.json`: what produced the directory.
pub fn manifest_json(loaded: &Loaded, seed: u64) -> serde_json::Value {
    json!({
        "preyswarm_version": crate::VERSION,
        "seed": seed,
        "source": loaded.source,
        "overrides": loaded.overrides,
        "config": loaded.config,
        "files": RUN_FILES,
    })
}

fn pretty(v: &serde_json::Value) -> Vec<u8> {
    let mut s = serde_json::to_string_pretty(v).expect("JSON values always serialise");
    s.push('\n');
    s.into_bytes()
}

/// Writes files given by their paths relative to `dir` (with `/` separators), each
/// atomically and in the order given, creating the directories they need.
pub fn write_files<'a>(dir: &Path, files: impl IntoIterator<Item = (&'a str, &'a [u8])>) -> std::io::Result<()> {
    for (path, bytes) in files {
        let full = dir.join(path);
        let parent = full.parent().unwrap_or(dir);
        std::fs::create_dir_all(parent)?;
        let name = full.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        write_atomic(parent, &name, bytes)?;
    }
    Ok(())
}

/// Writes a whole run directory, creating it if needed (with `trajectory.bin` when the
/// run was recorded).
pub fn write_run(dir: &Path, loaded: &Loaded, result: &RunResult) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    if let Some(t) = &result.trajectory {
        write_atomic(dir, "trajectory.bin", t)?;
    }
    write_atomic(dir, RUN_FILES[0], events_csv(result).as_bytes())?;
    write_atomic(
        dir,
        RUN_FILES[1],
        timeseries_csv(&result.timeseries, result.robots.iter().map(|r| r.name.as_str())).as_bytes(),
    )?;
    write_atomic(dir, RUN_FILES[2], &pretty(&summary_json(result)))?;
    write_atomic(dir, RUN_FILES[3], &pretty(&manifest_json(loaded, result.seed)))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("preyswarm-out-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn listing(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn an_atomic_write_replaces_the_file_whole() {
        let d = dir("replace");
        write_atomic(&d, "a.csv", b"old").unwrap();
        write_atomic(&d, "a.csv", b"new contents").unwrap();
        assert_eq!(std::fs::read(d.join("a.csv")).unwrap(), b"new contents");
        assert_eq!(listing(&d), vec!["a.csv"]);
    }

    #[test]
    fn a_failed_write_leaves_neither_a_partial_file_nor_a_temporary_one() {
        let d = dir("fail");
        // The target name is taken by a directory: the rename fails.
        std::fs::create_dir(d.join("events.csv")).unwrap();
        std::fs::write(d.join("events.csv").join("keep"), b"x").unwrap();
        assert!(write_atomic(&d, "events.csv", b"data").is_err());
        assert_eq!(listing(&d), vec!["events.csv"]);
        assert!(d.join("events.csv").is_dir());
    }
}
