//! The command line as a user meets it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn preyswarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_preyswarm")).args(args).output().expect("the binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("preyswarm-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The commit of this checkout, as git tells it, or "unknown" outside one.
fn built_from() -> String {
    Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

#[test]
fn version_names_the_commit_target_and_profile() {
    let o = preyswarm(&["--version"]);
    assert!(o.status.success());
    let v = String::from_utf8_lossy(&o.stdout);
    let profile = if cfg!(debug_assertions) { "debug" } else { "release" };
    assert_eq!(
        v.trim(),
        format!("preyswarm {} (commit {}, {}, {profile})", env!("CARGO_PKG_VERSION"), built_from(), target()),
    );
}

/// The target triple of the test binary, which is the binary's.
fn target() -> String {
    let o = Command::new("rustc").arg("-vV").output().expect("rustc runs");
    let host = String::from_utf8_lossy(&o.stdout).lines().find_map(|l| l.strip_prefix("host: ").map(String::from));
    host.expect("rustc names its host")
}

#[test]
fn run_writes_a_complete_run_directory() {
    let dir = tmp("run").join("out");
    let o = preyswarm(&["run", "--preset", "thesis-efficiency", "--seed", "3", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("Mind1") && stdout.contains("outputs in"), "{stdout}");
    let events = text(&dir.join("events.csv"));
    let mut lines = events.lines();
    assert_eq!(lines.next(), Some("time_s,robot,event"));
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), 3, "{l}");
        assert!(f[0].parse::<f64>().is_ok() && f[1].starts_with("Mind"), "{l}");
        assert!(["exit", "retrieval", "timeout"].contains(&f[2]), "{l}");
    }
    let ts = text(&dir.join("timeseries.csv"));
    let header = ts.lines().next().unwrap();
    assert_eq!(
        header,
        "time_s,rest,search,retrieve,deposit,give_up,prey_in_arena,prey_appeared,prey_retrieved,retrievals,duty_time_s,nu,prey_rate,pl_Mind1,pl_Mind2,pl_Mind3,pl_Mind4"
    );
    assert_eq!(ts.lines().count(), 2402);
    assert!(ts.lines().skip(1).all(|l| l.split(',').count() == 17));
    // The long form holds the same colony: each second's states counted, and each robot's
    // P_l, are the wide table's.
    let long = text(&dir.join("robot_timeseries.csv"));
    let mut long_lines = long.lines();
    assert_eq!(long_lines.next(), Some("time_s,robot,state,p_leave"));
    let long_rows: Vec<Vec<&str>> = long_lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(long_rows.len(), 4 * 2401);
    let states = ["rest", "search", "retrieve", "deposit", "give_up"];
    for (k, wide) in ts.lines().skip(1).enumerate() {
        let w: Vec<&str> = wide.split(',').collect();
        let these = &long_rows[4 * k..4 * k + 4];
        for (j, r) in these.iter().enumerate() {
            assert_eq!((r[0], r[1]), (w[0], format!("Mind{}", j + 1).as_str()), "second {k}");
            assert_eq!(r[3], w[13 + j], "second {k}: P_l of {}", r[1]);
        }
        for (i, s) in states.iter().enumerate() {
            let n = these.iter().filter(|r| r[2] == *s).count();
            assert_eq!(n.to_string(), w[1 + i], "second {k}: robots in {s}");
        }
    }
    let summary: serde_json::Value = serde_json::from_str(&text(&dir.join("summary.json"))).unwrap();
    assert_eq!(summary["seed"], 3);
    assert_eq!(summary["robots"].as_array().unwrap().len(), 4);
    let manifest: serde_json::Value = serde_json::from_str(&text(&dir.join("manifest.json"))).unwrap();
    assert_eq!(manifest["seed"], 3);
    assert_eq!(manifest["source"]["preset"], "thesis-efficiency");
    assert_eq!(manifest["config"]["colony"]["robots"], 4);
    let p = &manifest["provenance"];
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["commit"], built_from(), "{p}");
    assert_eq!(p["profile"], if cfg!(debug_assertions) { "debug" } else { "release" });
    assert!(p["target"].as_str().unwrap().contains(std::env::consts::ARCH), "{p}");
    let command: Vec<&str> = p["command_line"].as_array().unwrap().iter().map(|a| a.as_str().unwrap()).collect();
    assert_eq!(&command[1..], ["run", "--preset", "thesis-efficiency", "--seed", "3", "--out", dir.to_str().unwrap()]);
    // Nothing half-written is left behind.
    let names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 6, "{names:?}");
    // Each robot's row in the table, in pool order.
    let table = text(&dir.join("robot_summary.csv"));
    let robots: Vec<&str> = table.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(robots, ["Mind1", "Mind2", "Mind3", "Mind4"]);
}

#[test]
fn the_printed_configuration_runs_exactly_like_its_preset() {
    let d = tmp("roundtrip");
    let o = preyswarm(&["config", "--preset", "thesis-vdr", "--set", "run.duration=600"]);
    assert!(o.status.success());
    let file = d.join("vdr.toml");
    std::fs::write(&file, &o.stdout).unwrap();
    let a = d.join("a");
    let b = d.join("b");
    assert!(
        preyswarm(&[
            "run",
            "--preset",
            "thesis-vdr",
            "--set",
            "run.duration=600",
            "--seed",
            "9",
            "-q",
            "--out",
            a.to_str().unwrap()
        ])
        .status
        .success()
    );
    let o = preyswarm(&["run", file.to_str().unwrap(), "--seed", "9", "-q", "--out", b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stdout.is_empty(), "--quiet prints nothing");
    for f in ["events.csv", "timeseries.csv", "robot_summary.csv", "summary.json"] {
        assert_eq!(text(&a.join(f)), text(&b.join(f)), "{f}");
    }
}

#[test]
fn bad_input_exits_non_zero_with_the_file_and_key_and_no_panic() {
    let d = tmp("bad");
    let file = d.join("bad.toml");
    std::fs::write(&file, "[leaving]\np_min = 0.3\np_max = 0.1\n").unwrap();
    let o = preyswarm(&["run", file.to_str().unwrap(), "--out", d.join("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("`leaving.p_min` = 0.3") && err.contains("leaving.p_max"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
    assert!(!d.join("out").exists(), "no outputs for a configuration that was refused");

    for (args, expect) in [
        (vec!["run", "--preset", "thesis-efficiency", "--set", "prey.outer_radius=2"], "prey.outer_radius"),
        (vec!["run", "--preset", "thesis-efficiency", "--set", "colony.robots=0"], "colony.robots"),
        (vec!["run", "--preset", "no-such-preset"], "no preset named"),
        (vec!["run"], "name a preset"),
        (vec!["config", "/no/such.toml"], "cannot read"),
        (
            vec!["run", "--preset", "thesis-efficiency", "--set", "colony.robots=200000", "--set", "run.duration=1"],
            "do not fit",
        ),
    ] {
        let o = preyswarm(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect) && !err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn presets_lists_every_preset() {
    let o = preyswarm(&["presets"]);
    let s = String::from_utf8_lossy(&o.stdout);
    for name in ["thesis-efficiency", "thesis-control", "thesis-vdr", "thesis-fdr", "thesis-time-to-find"] {
        assert!(s.contains(name), "{s}");
    }
}

#[test]
fn reproduce_writes_the_report_and_analyse_reads_run_directories() {
    let d = tmp("reproduce");
    let out = d.join("report");
    let o = preyswarm(&["reproduce", "--pairs", "2", "--seed", "4", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("Adapting P_l raises efficiency:") && stdout.contains("final ν, control"), "{stdout}");
    for f in [
        "index.html",
        "report.md",
        "manifest.json",
        "figures/e2_nu.svg",
        "figures/e2_nu.png",
        "figures/e0_time_to_find.png",
        "tables/e2_performance.csv",
        "tables/hypotheses.csv",
    ] {
        assert!(out.join(f).exists(), "no {f}");
    }
    let manifest: serde_json::Value = serde_json::from_str(&text(&out.join("manifest.json"))).unwrap();
    assert_eq!(manifest["pairs"], 2);
    assert_eq!(manifest["seed"], 4);
    // Two runs written by `run`, analysed as one pair.
    let (b, c) = (d.join("b"), d.join("c"));
    assert!(preyswarm(&["run", "--preset", "thesis-efficiency", "-q", "--out", b.to_str().unwrap()]).status.success());
    assert!(preyswarm(&["run", "--preset", "thesis-control", "-q", "--out", c.to_str().unwrap()]).status.success());
    let a = d.join("analysis");
    let o = preyswarm(&[
        "analyse",
        "--base",
        b.to_str().unwrap(),
        "--control",
        c.to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text(&a.join("tables/e2_performance.csv")).lines().count() == 2);
    // The model prints its optimum and draws its figure.
    let m = d.join("model");
    let o = preyswarm(&["model", "--set", "model.n=10", "--out", m.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("of N = 10"));
    assert!(m.join("model.svg").exists() && m.join("model.png").exists());
    let o = preyswarm(&["model", "--set", "model.gamma=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("model.gamma"));
}

#[test]
#[cfg(target_os = "linux")]
fn memory_per_robot_is_measured_in_a_process_of_its_own() {
    // As bench measures it: a process that runs nothing else, so no memory another run
    // freed hides part of this one's. The set-up alone (traits, calibration, bodies, minds
    // and their logs, the grids) takes about 600 bytes a robot, and the run's events and
    // results hundreds more; the process's own start-up is not counted.
    for threads in ["1", "2"] {
        let args = ["bench-footprint", "--robots", "10000", "--seconds", "5", "--threads", threads];
        let o = preyswarm(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let f: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
        let b = f["bytes_per_robot"].as_f64().expect("Linux reports the resident set");
        assert!(b > 500.0 && b < 1e5, "{threads} threads: {b} bytes per robot");
        let (setup, end) = (f["setup_s"].as_f64().unwrap(), f["teardown_s"].as_f64().unwrap());
        assert!(setup > 0.0 && end > 0.0, "{f}");
    }
}

#[test]
fn bench_takes_robot_counts_either_way_and_refuses_nonsense_without_a_panic() {
    for args in [["--robots", "0", "--seconds", "1"], ["--robots", "8", "--seconds", "NaN"]] {
        let o = preyswarm(&[&["bench", "--min-wall", "0.001"], &args[..]].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && !err.contains("panicked"), "{err}");
        assert!(err.contains("--robots") || err.contains("--seconds"), "{err}");
    }
    // A count out of range fails before anything is measured.
    let o = preyswarm(&["bench", "--min-wall", "0.001", "--seconds", "1", "--robots", "8,2000000"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("colony.robots") && err.contains("1000000"), "{err}");
    assert!(o.stdout.is_empty(), "{}", String::from_utf8_lossy(&o.stdout));
    for counts in [&["8", "16"][..], &["8,16"][..]] {
        let o = preyswarm(&[&["bench", "--min-wall", "0.001", "--seconds", "1", "--robots"], counts].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = String::from_utf8_lossy(&o.stdout);
        let rows: Vec<&str> = s.lines().filter(|l| l.starts_with("density-matched")).collect();
        assert_eq!(rows.len(), 2, "{s}");
        assert!(rows[0].split_whitespace().nth(3) == Some("8") && rows[1].split_whitespace().nth(3) == Some("16"));
        assert!(s.contains("cost per robot-second"), "{s}");
    }
    // Spread over the arena, the same robots are less crowded: in the measured run and in
    // the footprint's own process (whose run gives the crowding column).
    let crowding = |spread: bool| {
        let args = ["bench", "--min-wall", "0.001", "--seconds", "1", "--robots", "300"];
        let o = preyswarm(&[&args[..], if spread { &["--spread"][..] } else { &[][..] }].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = String::from_utf8_lossy(&o.stdout).to_string();
        let label = if spread { "spread over arena" } else { "density-matched" };
        let row = s.lines().find(|l| l.starts_with(label)).unwrap_or_else(|| panic!("{s}")).to_string();
        assert!(s.lines().any(|l| l.starts_with("thesis-efficiency")), "the preset's row stays: {s}");
        row.split_whitespace().last().unwrap().parse::<f64>().unwrap()
    };
    let (nest, spread) = (crowding(false), crowding(true));
    assert!(spread < 0.5 * nest, "{spread} against {nest}");
    // With --phases, a row of the steps' parts for each configuration, each part taking time
    // (the rest, what the parts leave, at least none); without, no such table.
    let args = ["bench", "--min-wall", "0.001", "--seconds", "2", "--robots", "50,300"];
    for with in [false, true] {
        let o = preyswarm(&[&args[..], if with { &["--phases"][..] } else { &[][..] }].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = String::from_utf8_lossy(&o.stdout).to_string();
        let Some(at) = s.lines().position(|l| l.starts_with("phases, ns/robot-s")) else {
            assert!(!with, "{s}");
            continue;
        };
        assert!(with, "{s}");
        let rows: Vec<&str> = s.lines().skip(at + 1).take(3).collect();
        for (row, label) in rows.iter().zip(["thesis-efficiency", "density-matched", "density-matched"]) {
            assert!(row.starts_with(label), "{s}");
            let v: Vec<f64> = row.split_whitespace().rev().take(5).map(|x| x.parse().unwrap()).collect();
            assert!(v[1..].iter().all(|&x| x > 0.0) && v[0] >= 0.0, "{row}");
        }
    }
    // --interleave steps the fewest and the most robots in turn, whatever order they were
    // given in, and needs two counts; with --phases, the parts of those steps too.
    let args = ["bench", "--min-wall", "0.001", "--seconds", "2", "--robots", "300,50", "--interleave"];
    let o = preyswarm(&[&args[..], &["--phases"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout).to_string();
    let line = s.lines().find(|l| l.starts_with("in turn on 1 thread(s)")).unwrap_or_else(|| panic!("{s}"));
    let numbers: Vec<f64> = line.split([' ', ',', ':']).filter_map(|w| w.parse().ok()).collect();
    let [_, small, s_ns, big, b_ns, ratio] = numbers[..] else { panic!("{line}") };
    assert_eq!((small, big), (50.0, 300.0), "{line}");
    assert!(s_ns > 0.0 && (ratio - b_ns / s_ns).abs() < 0.01 + 1.0 / s_ns, "{line}");
    let in_turn: Vec<Vec<f64>> = s
        .lines()
        .filter(|l| l.starts_with("in turn ") && !l.starts_with("in turn on"))
        .map(|l| l["in turn".len()..].split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(in_turn.iter().map(|r| r[0]).collect::<Vec<_>>(), [50.0, 300.0], "{s}");
    for r in &in_turn {
        // robots, threads, then control, grids, moves, sensing (each took time) and the rest.
        assert!(r.len() == 7 && r[2..6].iter().all(|&x| x > 0.0) && r[6] >= 0.0, "{s}");
    }
    let o = preyswarm(&args);
    let s = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success() && !s.contains("phases, ns/robot-s"), "{s}");
    let o = preyswarm(&["bench", "--min-wall", "0.001", "--seconds", "2", "--robots", "50", "--interleave"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--interleave") && o.stdout.is_empty(), "{err}");
}

#[test]
fn flags_that_would_take_unbounded_resources_are_refused_with_their_bound() {
    let refused = |args: &[&str], says: &str| {
        let o = preyswarm(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    };
    refused(&["reproduce", "--threads", "5000"], "1 to 1024");
    refused(&["calibrate", "--preset", "thesis", "--threads", "0"], "1 to 1024");
    refused(&["uplink", "--records", "1000000000"], "1 to 100000");
    refused(&["uplink", "--trials", "0"], "1 to 1000000");
    refused(&["bench", "--seconds", "NaN"], "(0, 100000]");
    refused(&["bench", "--min-wall", "inf"], "(0, 3600]");
    // The longest run and the largest colony, with their units (a run streams its time
    // series to disk, so its length is not bounded by memory).
    refused(&["run", "--preset", "thesis-efficiency", "--set", "run.duration=1e9"], "at most 100000000 s");
    refused(&["run", "--preset", "thesis-efficiency", "--set", "colony.robots=2000000"], "from 1 to 1000000");
}

#[test]
fn completions_for_bash_zsh_and_fish_name_every_subcommand_and_bash_parses_its_own() {
    let d = tmp("completions");
    for shell in ["bash", "zsh", "fish"] {
        let o = preyswarm(&["completions", shell]);
        assert!(o.status.success(), "{shell}: {}", String::from_utf8_lossy(&o.stderr));
        let script = String::from_utf8_lossy(&o.stdout).into_owned();
        for sub in ["run", "reproduce", "analyse", "sweep", "merge", "calibrate", "completions"] {
            assert!(script.contains(sub), "{shell}: {sub} missing");
        }
        if shell == "bash" {
            let path = d.join("preyswarm.bash");
            std::fs::write(&path, &script).unwrap();
            let check = Command::new("bash").arg("-n").arg(&path).output().expect("bash runs");
            assert!(check.status.success(), "bash -n: {}", String::from_utf8_lossy(&check.stderr));
            // Sourced, it completes the subcommands after `preyswarm `.
            let probe = format!(
                "source {}; COMP_WORDS=(preyswarm sw); COMP_CWORD=1; COMP_LINE='preyswarm sw'; COMP_POINT=12; _preyswarm preyswarm sw preyswarm; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
                path.display()
            );
            let o = Command::new("bash").arg("-c").arg(&probe).output().expect("bash runs");
            assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "sweep", "{}", String::from_utf8_lossy(&o.stderr));
        }
    }
    let o = preyswarm(&["completions", "tcsh"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("bash"), "a shell it does not know");
}

#[test]
fn man_pages_are_roff_for_preyswarm_and_each_subcommand() {
    let o = preyswarm(&["man"]);
    assert!(o.status.success());
    let page = String::from_utf8_lossy(&o.stdout);
    assert!(page.contains(".TH preyswarm 1") && page.contains("reproduce"), "{page}");
    let o = preyswarm(&["man", "sweep"]);
    let page = String::from_utf8_lossy(&o.stdout);
    assert!(page.contains(".TH preyswarm-sweep 1") && page.contains("\\-\\-resume"), "{page}");
    assert!(page.contains("replicates"), "the plan is in the page:\n{page}");
    let o = preyswarm(&["man", "nope"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("the subcommands are"));
}

#[test]
fn a_rate_step_shows_in_the_prey_rate_column_at_its_second_and_the_prey_follow_it() {
    // change-rate-up: 0.006 prey/s, then 0.02 from 2400 s. Over 30 runs of 3000 s the prey
    // put down before and after the step are Poisson with means 30·0.006·2400 = 432 and
    // 30·0.02·600 = 360 (sd 20.8 and 19.0): within 4 sd of them.
    let d = tmp("rate-step");
    let (mut before, mut after) = (0.0, 0.0);
    for seed in 1..=30 {
        let out = d.join(format!("r{seed}"));
        let o = preyswarm(&[
            "run",
            "--preset",
            "change-rate-up",
            "--set",
            "run.duration=3000",
            "--seed",
            &seed.to_string(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = text(&out.join("timeseries.csv"));
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (rate, appeared) = (col("prey_rate"), col("prey_appeared"));
        let rows: Vec<Vec<f64>> =
            lines.map(|l| l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect()).collect();
        for r in &rows {
            let expected = if r[0] < 2400.0 { 0.006 } else { 0.02 };
            assert_eq!(r[rate], expected, "second {}", r[0]);
        }
        before += rows[2400][appeared];
        after += rows[3000][appeared] - rows[2400][appeared];
    }
    assert!((before - 432.0).abs() < 4.0 * 432f64.sqrt(), "{before} prey before the step");
    assert!((after - 360.0).abs() < 4.0 * 360f64.sqrt(), "{after} prey after it");
}

#[test]
fn schedule_writes_the_sheet_of_a_seed_s_prey_whole() {
    let d = tmp("schedule");
    let out = d.join("sheet");
    let o = preyswarm(&["schedule", "--preset", "thesis-efficiency", "--seed", "5", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = text(&out.join("schedule.csv"));
    let prey = csv.lines().count() - 1;
    assert!(String::from_utf8_lossy(&o.stdout).starts_with(&format!("{prey} prey for seed 5")));
    for k in 1..=prey {
        assert!(out.join(format!("figures/prey_{k:03}.svg")).is_file());
    }
    let manifest: serde_json::Value = serde_json::from_str(&text(&out.join("manifest.json"))).unwrap();
    assert_eq!((manifest["command"].as_str(), manifest["seed"].as_u64()), (Some("schedule"), Some(5)));
    // The run of that seed never puts a prey down before the sheet's second (later only
    // while a robot or another prey is on the spot).
    let run = d.join("run");
    let o = preyswarm(&["run", "--preset", "thesis-efficiency", "--seed", "5", "--out", run.to_str().unwrap(), "-q"]);
    assert!(o.status.success());
    let ts = text(&run.join("timeseries.csv"));
    let appeared: Vec<u32> = ts.lines().skip(1).map(|l| l.split(',').nth(7).unwrap().parse().unwrap()).collect();
    for (k, row) in csv.lines().skip(1).enumerate() {
        let second: usize = row.split(',').nth(1).unwrap().parse().unwrap();
        assert!(second == 0 || appeared[second - 1] as usize <= k, "prey {} is down before second {second}", k + 1);
    }
    assert!(appeared[appeared.len() - 1] as usize <= prey && appeared[appeared.len() - 1] > 0);
    // And at most of the sheet's seconds a prey does go down (a shifted or foreign schedule
    // would put them down at other seconds).
    let seconds: Vec<usize> = csv.lines().skip(1).map(|r| r.split(',').nth(1).unwrap().parse().unwrap()).collect();
    let on_time = seconds.iter().filter(|&&s| s > 0 && appeared[s] > appeared[s - 1]).count();
    assert!(4 * on_time >= 3 * prey, "a prey went down at only {on_time} of the sheet's {prey} seconds");
    // Asked again without --force into a directory of another command, it refuses.
    let o = preyswarm(&["schedule", "--preset", "thesis-efficiency", "--out", run.to_str().unwrap()]);
    assert!(!o.status.success());
}

#[test]
fn record_sheets_filled_in_import_into_what_the_analyses_read() {
    let d = tmp("sheets");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // E0: a sheet of three trials, two of them filled.
    let o = preyswarm(&["sheet", "e0", "--trials", "3", "--out", &s(&d.join("e0"))]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sheet = text(&d.join("e0/e0.csv"));
    assert!(text(&d.join("e0/e0.html")).contains("<td>3</td>"));
    let filled = sheet.replace("1,,,,", "1,2,06:56,yes,").replace("2,,,,", "2,Mind4,300.5,no,stopped");
    std::fs::write(d.join("e0.csv"), filled).unwrap();
    let o = preyswarm(&["import", "e0", &s(&d.join("e0.csv")), "--out", &s(&d.join("trials"))]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(text(&d.join("trials/trials.csv")), "time_s,found,robot\n416,true,Mind2\n300.5,false,Mind4\n");
    let o = preyswarm(&["analyse", "--e0", &s(&d.join("trials/trials.csv")), "-q", "--out", &s(&d.join("e0-report"))]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A bad cell is named by file and line, and nothing is written.
    std::fs::write(d.join("bad.csv"), sheet.replace("3,,,,", "3,1,soon,yes,")).unwrap();
    let o = preyswarm(&["import", "e0", &s(&d.join("bad.csv")), "--out", &s(&d.join("bad"))]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.csv, line 4: time `soon` is not a time"));
    assert!(!o.status.success() && !d.join("bad").exists());

    // Counts: a 600 s run's sheet, counted every 120 s, into a run directory as the base
    // station writes it.
    let o = preyswarm(&[
        "sheet",
        "counts",
        "--preset",
        "thesis-efficiency",
        "--set",
        "run.duration=600",
        "--every",
        "120",
        "--out",
        &s(&d.join("counts")),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let counts = text(&d.join("counts/counts.csv"));
    assert_eq!(counts.lines().count(), 7, "{counts}");
    let filled = counts
        .replace("0,00:00,,", "0,00:00,0,")
        .replace("240,04:00,,", "240,04:00,2,")
        .replace("480,08:00,,", "480,08:00,1,");
    std::fs::write(d.join("counts.csv"), filled).unwrap();
    let run = d.join("base");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("events.csv"), "time_s,robot,event\n3.0,Mind1,exit\n200.4,Mind1,retrieval\n").unwrap();
    std::fs::write(
        run.join("summary.json"),
        r#"{"duration_s": 600.0, "logs_lost": [], "robots": [{"name": "Mind1"}]}"#,
    )
    .unwrap();
    std::fs::write(run.join("manifest.json"), r#"{"command": "base"}"#).unwrap();
    let o = preyswarm(&["import", "counts", &s(&d.join("counts.csv")), "--run", &s(&run)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let logs = preyswarm_study::logs::RunLogs::read_dir(&run).unwrap();
    let prey = logs.prey_in_arena.expect("the counts are the run's prey_in_arena");
    assert_eq!(prey.len(), 601);
    assert_eq!((prey[0], prey[239], prey[240], prey[479], prey[480], prey[600]), (0, 0, 2, 2, 1, 1));
    // Again without --force: refused, the file kept.
    let o = preyswarm(&["import", "counts", &s(&d.join("counts.csv")), "--run", &s(&run)]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("give --force"));
}

#[test]
fn a_large_run_on_two_threads_writes_the_colony_series_unless_asked_for_each_robot() {
    let d = tmp("large");
    let base = preyswarm_sim::config::Loaded::preset("thesis-efficiency", &[]).unwrap().config.into_inner();
    let mut c = preyswarm_sim::bench::at_thesis_density(&base, 10_001);
    c.run.duration = 2.0;
    let file = d.join("large.toml");
    std::fs::write(&file, c.to_toml()).unwrap();
    let run = |extra: &[&str], out: &Path| {
        let o = preyswarm(
            &[&["run", file.to_str().unwrap(), "--threads", "2", "--out", out.to_str().unwrap()], extra].concat(),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let said = run(&[], &d.join("colony"));
    assert!(said.contains("10001 robots: each one's figures are in robot_summary.csv\n"), "{said}");
    // A row for each robot in the table, and no record of each in summary.json.
    assert_eq!(text(&d.join("colony/robot_summary.csv")).lines().count(), 1 + 10_001);
    let summary: serde_json::Value = serde_json::from_str(&text(&d.join("colony/summary.json"))).unwrap();
    assert!(summary.get("robots").is_none() && summary["duration_s"] == 2.0, "{summary}");
    assert!(said.contains("--robot-series") && !said.contains("Mind1 "), "{said}");
    assert_eq!(text(&d.join("colony/robot_timeseries.csv")), "time_s,robot,state,p_leave\n");
    assert!(!text(&d.join("colony/timeseries.csv")).contains("pl_Mind1"));
    run(&["--robot-series"], &d.join("each"));
    assert_eq!(text(&d.join("each/robot_timeseries.csv")).lines().count(), 1 + 3 * 10_001);
    assert!(text(&d.join("each/timeseries.csv")).lines().next().unwrap().ends_with("pl_Mind10001"));
    // The same run either way.
    assert_eq!(text(&d.join("colony/events.csv")), text(&d.join("each/events.csv")));
}
