//! `analyse` believes nothing it is given: contradictions and impossible values in run
//! directories are refused with the file and what is wrong.

use preyswarm_sim::config::Loaded;
use preyswarm_sim::{RunOptions, output, run};
use preyswarm_study::logs::{RunLogs, parse_events};
use preyswarm_study::reproduce::analyse_dirs;
use std::path::{Path, PathBuf};

fn run_dir(root: &Path, name: &str, seed: u64) -> PathBuf {
    let loaded = Loaded::preset("thesis-control", &["run.duration=600".to_string()]).unwrap();
    let r = run(&loaded.config, seed, RunOptions::default()).unwrap();
    let d = root.join(name);
    output::write_run(&d, output::Existing::Replace, &loaded, &r).unwrap();
    d
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("preyswarm-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Edits a JSON file of `dir` in place.
fn edit(dir: &Path, file: &str, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join(file);
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
}

fn refused(dir: &Path, says: &[&str]) {
    let e = RunLogs::read_dir(dir).unwrap_err().to_string();
    assert!(says.iter().all(|s| e.contains(s)), "{e}");
}

#[test]
fn events_with_repeated_rows_or_control_characters_in_names_are_refused() {
    let e = parse_events("time_s,robot,event\n1.0,Mind1,exit\n1.0,Mind1,exit\n", "events.csv").unwrap_err();
    assert_eq!(e.line, Some(3));
    assert!(e.to_string().contains("repeated"), "{e}");
    // Different events at one time are a robot's life, not a repeat.
    assert!(parse_events("time_s,robot,event\n1.0,Mind1,timeout\n1.0,Mind1,exit\n", "e").is_ok());
    for name in ["Mind\u{1b}[31m1", "Mind\u{1}", &"M".repeat(65)] {
        let text = format!("time_s,robot,event\n1.0,{name},exit\n");
        let e = parse_events(&text, "events.csv").unwrap_err().to_string();
        assert!(e.contains("robot name"), "{e}");
    }
}

#[test]
fn contradictory_or_impossible_run_directories_are_refused() {
    let root = scratch("dirs");
    let d = run_dir(&root, "c", 3);
    assert!(RunLogs::read_dir(&d).is_ok());
    // A robot named lost whose events are there.
    edit(&d, "summary.json", |v| v["logs_lost"] = serde_json::json!(["Mind1"]));
    refused(&d, &["logs_lost", "Mind1"]);
    let d = run_dir(&root, "c", 3);
    // Leaving constants outside their ranges would give P_l outside [0, 1].
    edit(&d, "manifest.json", |v| v["config"]["leaving"]["p_min"] = serde_json::json!(0.9));
    refused(&d, &["manifest.json", "p_min"]);
    let d = run_dir(&root, "c", 3);
    edit(&d, "summary.json", |v| v["duration_s"] = serde_json::json!(0.0));
    refused(&d, &["duration"]);
    let d = run_dir(&root, "c", 3);
    edit(&d, "summary.json", |v| v["prey_appeared"] = serde_json::json!(1u64 << 40));
    refused(&d, &["prey_appeared"]);
    let d = run_dir(&root, "c", 3);
    edit(&d, "summary.json", |v| v["duration_s"] = serde_json::json!(10.0));
    refused(&d, &["last event"]);
}

#[test]
fn a_directory_given_twice_is_refused() {
    let root = scratch("twice");
    let (b, c) = (run_dir(&root, "b", 1), run_dir(&root, "c", 2));
    assert!(analyse_dirs(std::slice::from_ref(&b), std::slice::from_ref(&c), 1, true).is_ok());
    let e = analyse_dirs(std::slice::from_ref(&b), std::slice::from_ref(&b), 1, true).unwrap_err().to_string();
    assert!(e.contains("same run directory"), "{e}");
    // Also through another spelling of the path.
    let other = root.join(".").join("b");
    let e = analyse_dirs(&[b.clone(), c.clone()], &[c.clone(), other], 1, true).unwrap_err().to_string();
    assert!(e.contains("same run directory"), "{e}");
}

#[test]
fn csv_saved_by_a_spreadsheet_reads_as_the_plain_file() {
    let plain = "time_s,robot,event\n1.0,Mind1,exit\n230.5,Mind1,timeout\n2.0,Mind2,exit\n";
    let spreadsheet = "\u{feff}\"time_s\",\"robot\",\"event\"\r\n\"1.0\",\"Mind1\",\"exit\"\r\n230.5, Mind1 ,timeout\r\n\r\n2.0,\"Mind2\",exit\r\n";
    assert_eq!(parse_events(spreadsheet, "e.csv").unwrap(), parse_events(plain, "e.csv").unwrap());
    let trials = preyswarm_study::logs::parse_trials("\u{feff}time_s;x\r\n", "t.csv");
    assert!(trials.unwrap_err().to_string().contains("time_s and found"));
    let a = preyswarm_study::logs::parse_trials(
        "\u{feff}\"time_s\",\"found\",robot\r\n\"12.5\",TRUE,\"Mind, the 1st\"\r\n",
        "t",
    )
    .unwrap();
    assert_eq!((a[0].time_s, a[0].found, a[0].robot.as_str()), (12.5, true, "Mind, the 1st"));
    // A field with a comma inside quotes is one field, not two; an unclosed quote is named.
    let e = parse_events("time_s,robot,event\n1.0,\"Mind,1\",exit,extra\n", "e.csv").unwrap_err();
    assert_eq!(e.line, Some(2));
}

#[test]
fn tables_written_as_csv_read_back_cell_for_cell() {
    let mut t = preyswarm_report::Table::new("t", "a table", &["name", "value"], true);
    t.push(vec!["a, b".into(), "say \"hi\"".into()]);
    t.push(vec!["two\nlines".into(), "1.5".into()]);
    let text = t.csv();
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let rows: Vec<Vec<String>> = r.records().map(|x| x.unwrap().iter().map(String::from).collect()).collect();
    assert_eq!(rows, vec![vec!["a, b".to_string(), "say \"hi\"".into()], vec!["two\nlines".into(), "1.5".into()]]);
}
