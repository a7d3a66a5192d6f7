//! Output directories: complete and from one run, or absent; occupied ones refused; a
//! failed standard output never exits 0.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn preyswarm_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_preyswarm")).current_dir(cwd).args(args).output().expect("the binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("preyswarm-outputs-{}-{name}", std::process::id()));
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

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

#[test]
fn default_run_directories_are_named_by_configuration_and_replaced_only_by_the_same_run() {
    let d = tmp("default");
    let ok = |args: &[&str]| {
        let o = preyswarm_in(&d, args);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    let plain = ["run", "--preset", "thesis-efficiency", "-q", "--set", "run.duration=300"];
    ok(&plain);
    ok(&plain);
    let runs = listing(&d.join("runs"));
    assert_eq!(runs.len(), 1, "{runs:?}");
    assert!(runs[0].starts_with("thesis-efficiency-s1-"), "{runs:?}");
    // Another configuration gets another name.
    ok(&[&plain[..], &["--set", "colony.robots=5"]].concat());
    assert_eq!(listing(&d.join("runs")).len(), 2);
    let manifest = json(&d.join("runs").join(&runs[0]).join("manifest.json"));
    assert!(runs[0].ends_with(manifest["config_hash"].as_str().unwrap()), "{runs:?} {manifest}");
    // A named directory that holds another run is refused, untouched…
    let out = d.join("mine");
    ok(&[&plain[..], &["--record", "--out", out.to_str().unwrap()]].concat());
    let before = listing(&out);
    assert!(before.contains(&"trajectory.bin".to_string()));
    let o = preyswarm_in(&d, &[&plain[..], &["--seed", "2", "--out", out.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("mine") && e.contains("--force"), "{e}");
    assert_eq!(json(&out.join("manifest.json"))["seed"], 1);
    // …and replaced whole with --force: no stale recording survives.
    ok(&[&plain[..], &["--seed", "2", "--force", "--out", out.to_str().unwrap()]].concat());
    assert_eq!(json(&out.join("manifest.json"))["seed"], 2);
    assert_eq!(json(&out.join("summary.json"))["seed"], 2);
    assert!(!out.join("trajectory.bin").exists(), "{:?}", listing(&out));
    assert_eq!(listing(&d), ["mine", "runs"]);
}

/// The files `manifest.json` names in `dir`, sorted.
fn manifest_files(dir: &Path) -> Vec<String> {
    let manifest = json(&dir.join("manifest.json"));
    let mut f: Vec<String> = manifest["files"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().into()).collect();
    f.sort();
    f
}

#[test]
fn a_run_s_manifest_and_terminal_name_every_file_its_directory_holds() {
    let out = tmp("named").join("rec");
    let args = |record: bool| {
        let mut a = vec!["run", "--preset", "thesis-efficiency", "--set", "run.duration=30", "--force"];
        a.extend(record.then_some("--record"));
        a.extend(["--out", out.to_str().unwrap()]);
        a
    };
    // Recorded: the recording among them, before the manifest, which is written last.
    let o = preyswarm_in(&std::env::temp_dir(), &args(true));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let held = listing(&out);
    assert!(held.contains(&"trajectory.bin".to_string()), "{held:?}");
    assert_eq!(manifest_files(&out), held);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout.lines().find(|l| l.starts_with("outputs in")).unwrap_or_else(|| panic!("{stdout}"));
    let written = json(&out.join("manifest.json"))["files"].clone();
    let written: Vec<&str> = written.as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(written.last(), Some(&"manifest.json"));
    assert!(line.ends_with(&format!("({})", written.join(", "))), "{line} against {written:?}");
    // Not recorded, into the same directory: no recording, and none named.
    let o = preyswarm_in(&std::env::temp_dir(), &args(false));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!listing(&out).contains(&"trajectory.bin".to_string()));
    assert_eq!(manifest_files(&out), listing(&out));
}

#[test]
fn a_full_standard_output_fails_the_command_but_its_files_land() {
    let d = tmp("full");
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else { return };
    let o = Command::new(env!("CARGO_BIN_EXE_preyswarm"))
        .current_dir(&d)
        .args(["run", "--preset", "thesis-control", "--set", "run.duration=120", "--out", "r"])
        .stdout(Stdio::from(full))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("standard output"));
    assert_eq!(json(&d.join("r/manifest.json"))["seed"], 1);
    for args in [&["presets"][..], &["config", "--preset", "thesis-vdr"]] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_preyswarm")).args(args).stdout(Stdio::from(full)).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}");
    }
}

#[test]
fn analyse_refuses_an_incomplete_run_directory() {
    let d = tmp("incomplete");
    for (preset, out) in [("thesis-efficiency", "b"), ("thesis-control", "c")] {
        let o = preyswarm_in(&d, &["run", "--preset", preset, "--set", "run.duration=300", "--out", out]);
        assert!(o.status.success());
    }
    assert!(preyswarm_in(&d, &["analyse", "--base", "b", "--control", "c", "--out", "a"]).status.success());
    std::fs::remove_file(d.join("c/manifest.json")).unwrap();
    let o = preyswarm_in(&d, &["analyse", "--base", "b", "--control", "c", "--out", "a2"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("manifest.json") && e.contains("incomplete"), "{e}");
    assert!(!d.join("a2").exists());
}

/// A run killed at random moments while it replaces a directory leaves the old run or the
/// new one, whole, never a mixture, and no temporary once a run completes.
#[test]
fn a_killed_run_leaves_the_previous_directory_or_the_new_one_never_a_mixture() {
    let d = tmp("killed");
    let base = ["run", "--preset", "thesis-efficiency", "-q", "--record", "--set", "colony.robots=20"];
    let o = preyswarm_in(&d, &[&base[..], &["--set", "run.duration=600", "--out", "r"]].concat());
    assert!(o.status.success());
    let check = |what: &str| {
        let (m, s) = (json(&d.join("r/manifest.json")), json(&d.join("r/summary.json")));
        assert_eq!(m["seed"], s["seed"], "{what}: manifest and summary of different runs");
        let duration = m["config"]["run"]["duration"].as_f64().unwrap();
        let rows = std::fs::read_to_string(d.join("r/timeseries.csv")).unwrap().lines().count();
        assert_eq!(rows as f64, duration + 2.0, "{what}: the time series of another run");
        assert!(d.join("r/trajectory.bin").exists(), "{what}");
        m["seed"].as_u64().unwrap()
    };
    let mut last = check("first");
    assert_eq!(last, 1);
    for k in 0..8u64 {
        // A longer run with another seed, killed after 0.2 … 3 s.
        let seed = (2 + k).to_string();
        let mut child = Command::new(env!("CARGO_BIN_EXE_preyswarm"))
            .current_dir(&d)
            .args(base)
            .args(["--set", "run.duration=4000", "--seed", &seed, "--force", "--out", "r"])
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(200 + (k * 373) % 2800));
        let _ = child.kill();
        child.wait().unwrap();
        // The run before, or this one if it finished before the kill.
        let now = check(&format!("kill {k}"));
        assert!(now == last || now == 2 + k, "kill {k}: seed {now}, expected {last} or {}", 2 + k);
        last = now;
    }
    // A complete run afterwards clears what the killed ones left.
    let o = preyswarm_in(
        &d,
        &[&base[..], &["--set", "run.duration=300", "--seed", "99", "--force", "--out", "r"]].concat(),
    );
    assert!(o.status.success());
    assert_eq!(check("last"), 99);
    assert_eq!(listing(&d), ["r"]);
}

/// Every file of a report directory, by path, with its bytes.
fn tree(d: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for sub in ["", "tables", "figures"] {
        for name in listing(&d.join(sub)) {
            let p = d.join(sub).join(&name);
            if p.is_file() {
                let mut bytes = std::fs::read(p).unwrap();
                if name == "manifest.json" {
                    // The provenance block records the command line, whose --out differs.
                    let m: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                    assert!(m["provenance"]["command_line"].is_array(), "{m}");
                    bytes = serde_json::to_vec(&preyswarm_sim::provenance::without(&m)).unwrap();
                }
                out.push((format!("{sub}/{name}"), bytes));
            }
        }
    }
    out
}

/// A `reproduce` killed at random moments while it replaces a report leaves the previous
/// report or the new one, each byte for byte what an uninterrupted run of its seed writes.
#[test]
fn a_killed_reproduce_leaves_the_previous_report_or_the_new_one_never_a_mixture() {
    let d = tmp("killed-reproduce");
    let args = |seed: u64, out: &str| -> Vec<String> {
        ["reproduce", "-q", "--pairs", "30", "--seed", &seed.to_string(), "--force", "--out", out]
            .map(String::from)
            .to_vec()
    };
    let mut references = std::collections::BTreeMap::new();
    let mut reference = |seed: u64| -> Vec<(String, Vec<u8>)> {
        references
            .entry(seed)
            .or_insert_with(|| {
                let name = format!("ref{seed}");
                let a = args(seed, &name);
                assert!(preyswarm_in(&d, &a.iter().map(String::as_str).collect::<Vec<_>>()).status.success());
                tree(&d.join(&name))
            })
            .clone()
    };
    let first = args(1, "r");
    assert!(preyswarm_in(&d, &first.iter().map(String::as_str).collect::<Vec<_>>()).status.success());
    let seed_of = |d: &Path| json(&d.join("r/manifest.json"))["seed"].as_u64().unwrap();
    let mut last = 1;
    let mut interrupted = 0;
    for k in 0..6u64 {
        let seed = 2 + k;
        let mut child = Command::new(env!("CARGO_BIN_EXE_preyswarm"))
            .current_dir(&d)
            .args(args(seed, "r"))
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(100 + (k * 331) % 1500));
        let _ = child.kill();
        child.wait().unwrap();
        let now = seed_of(&d);
        assert!(now == last || now == seed, "kill {k}: seed {now}, expected {last} or {seed}");
        assert_eq!(tree(&d.join("r")), reference(now), "kill {k}: the report of seed {now}, whole");
        interrupted += (now == last) as usize;
        last = now;
    }
    assert!(interrupted > 0, "at least one kill landed before its report was complete");
}
