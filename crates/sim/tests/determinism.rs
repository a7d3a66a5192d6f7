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

/// 10 000 robots at the thesis's density for 10 s: enough robots that every per-robot
/// phase is split among the threads.
fn crowd(sets: &[&str]) -> Loaded {
    let base = Loaded::preset("thesis-efficiency", &[]).unwrap().config.into_inner();
    let mut c = preyswarm_sim::bench::at_thesis_density(&base, 10_000);
    c.run.duration = 10.0;
    let file = tmp(&format!("crowd{}.toml", sets.len()));
    std::fs::write(&file, toml::to_string(&c).unwrap()).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Loaded::file(&file, &sets).unwrap()
}

fn crowd_files(loaded: &Loaded, options: RunOptions, dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    output::run_into(dir, output::Existing::Refuse, loaded, 4, options, false).unwrap();
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    names.into_iter().map(|n| (n.clone(), std::fs::read(dir.join(&n)).unwrap())).collect()
}

#[test]
fn one_run_on_one_two_or_three_threads_writes_the_same_bytes() {
    assert_eq!(preyswarm_world::Threads::new(3).unwrap().count(), 3, "a pool of three threads starts");
    let loaded = crowd(&[]);
    let options = |threads| RunOptions { threads, trajectory_every: 5, ..RunOptions::default() };
    let one = crowd_files(&loaded, options(1), &tmp("crowd-1"));
    let names: Vec<&str> = one.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "events.csv",
            "manifest.json",
            "robot_summary.csv",
            "robot_timeseries.csv",
            "summary.json",
            "timeseries.csv",
            "trajectory.bin"
        ]
    );
    // The run did something worth comparing: exits of many robots, contacts, prey.
    let events = String::from_utf8(one[0].1.clone()).unwrap();
    assert!(events.lines().filter(|l| l.contains(",exit")).count() > 100, "{}", &events[..200]);
    let summary: serde_json::Value = serde_json::from_slice(&one[4].1).unwrap();
    assert!(summary["blocked_s"].as_f64().unwrap() > 0.0, "{}", summary["blocked_s"]);
    for threads in [2, 3] {
        let other = crowd_files(&loaded, options(threads), &tmp(&format!("crowd-{threads}")));
        for ((name, a), (_, b)) in one.iter().zip(&other) {
            assert!(a == b, "{name} differs on {threads} threads");
        }
    }
}

#[test]
fn without_the_per_robot_series_the_colony_columns_are_the_same() {
    let loaded = crowd(&["run.duration=3"]);
    let with = crowd_files(&loaded, RunOptions::default(), &tmp("series-on"));
    let without = crowd_files(
        &loaded,
        RunOptions { robot_series: false, threads: 2, ..RunOptions::default() },
        &tmp("series-off"),
    );
    let text = |f: &[(String, Vec<u8>)], name: &str| {
        String::from_utf8(f.iter().find(|(n, _)| n == name).unwrap().1.clone()).unwrap()
    };
    // The long form keeps its header only; the wide form loses exactly the pl_ columns.
    assert_eq!(text(&without, "robot_timeseries.csv"), "time_s,robot,state,p_leave\n");
    assert_eq!(text(&with, "robot_timeseries.csv").lines().count(), 1 + 4 * 10_000);
    let colony =
        |t: String| -> Vec<String> { t.lines().map(|l| l.split(',').take(13).collect::<Vec<_>>().join(",")).collect() };
    let (w, wo) = (text(&with, "timeseries.csv"), text(&without, "timeseries.csv"));
    assert_eq!(wo.lines().next().unwrap().split(',').count(), 13);
    assert_eq!(w.lines().next().unwrap().split(',').count(), 13 + 10_000);
    assert_eq!(colony(w), colony(wo));
    assert_eq!(text(&with, "events.csv"), text(&without, "events.csv"));
}

/// Everything observable of a colony: each robot's body, readings and log, and the prey.
fn observed(sim: &preyswarm_sim::Sim) -> String {
    let w = &sim.world;
    let mut s = String::new();
    for (i, c) in sim.controllers.iter().enumerate() {
        s += &format!("{:?} {:?} {:?} {:?}\n", w.robot(i), sim.readings()[i], c.log(), w.traits(i));
    }
    for q in w.prey() {
        s += &format!("{q:?}\n");
    }
    s + &format!("{} {} {}", w.prey_appeared(), w.prey_retrieved(), w.prey_pending())
}

/// Steps `loaded`'s colony with its bodies re-sorted into space order every `resort` steps
/// (0: never), and says what is observable after every `every` steps.
fn stepped(loaded: &Loaded, resort: u64, steps: u32, every: u32, threads: usize) -> Vec<String> {
    stepped_with(loaded, resort, None, steps, every, threads)
}

/// [`stepped`], the robot grid rebuilt every `grid_every` steps if given (by default every
/// step below 4096 robots, every few from there).
fn stepped_with(
    loaded: &Loaded,
    resort: u64,
    grid_every: Option<u64>,
    steps: u32,
    every: u32,
    threads: usize,
) -> Vec<String> {
    let threads = preyswarm_world::Threads::new(threads).unwrap();
    let mut sim = preyswarm_sim::Sim::on_threads(&loaded.config, 6, threads).unwrap();
    sim.world.set_resort_every(resort);
    if let Some(k) = grid_every {
        sim.world.set_grid_every(k);
    }
    (1..=steps)
        .filter_map(|k| {
            sim.step();
            k.is_multiple_of(every).then(|| observed(&sim))
        })
        .collect()
}

/// Asserts two runs observed the same, naming the first line that differs.
fn same(a: &[String], b: &[String], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        if let Some((l, (p, q))) = x.lines().zip(y.lines()).enumerate().find(|(_, (p, q))| p != q) {
            panic!("{what}: observation {k}, line {l}:\n{p}\n{q}");
        }
        assert_eq!(x, y, "{what}: observation {k}");
    }
}

#[test]
fn bodies_stored_in_space_order_move_sense_and_log_as_in_index_order() {
    // A crowd of 40 in the thesis's arena, prey often: contacts, grips and contests.
    let crowd40 = Loaded::preset("thesis-efficiency", &["colony.robots=40".into(), "prey.rate=0.5".into()]).unwrap();
    let never = stepped(&crowd40, 0, 3000, 50, 1);
    same(&stepped(&crowd40, 1, 3000, 50, 1), &never, "re-sorted every step");
    same(&stepped(&crowd40, 13, 3000, 50, 1), &never, "every 13 steps");
    let last = never.last().unwrap();
    assert!(last.contains("holding: true") && last.contains("front_bumper: true"), "grips and contacts");
    assert!(never.iter().any(|s| s.contains("holders: 2")), "a prey held by two robots");
    // 10 000 robots at the thesis's density, re-sorted as a run does (every 5 s) and every
    // 7 steps, on one and two threads.
    let big = crowd(&[]);
    let never = stepped(&big, 0, 100, 25, 1);
    same(&stepped(&big, preyswarm_world::world::RESORT_EVERY, 100, 25, 2), &never, "as a run, on two threads");
    same(&stepped(&big, 7, 100, 25, 1), &never, "every 7 steps");
    // Its robot grid rebuilt every step instead of every few, its cells the smaller: the
    // same moves, readings and logs.
    let rebuilt = stepped_with(&big, preyswarm_world::world::RESORT_EVERY, Some(1), 100, 25, 2);
    same(&rebuilt, &never, "the robot grid rebuilt every step");
}
