//! The campaign and its report: determinism, common random numbers, and logs from anywhere.

use preyswarm_report::Section;
use preyswarm_sim::campaign::{Experiment, draw_team, run_seed};
use preyswarm_sim::config::Loaded;
use preyswarm_sim::{RunOptions, Sim, output, run};
use preyswarm_study::analysis::{self, Pair};
use preyswarm_study::campaign::ReproduceOptions;
use preyswarm_study::logs::RunLogs;
use preyswarm_study::reproduce::{analyse_dirs, reproduce};

fn tables(sections: &[Section]) -> Vec<(String, String)> {
    sections.iter().flat_map(|s| s.tables.iter().map(|t| (t.name.clone(), t.csv()))).collect()
}

#[test]
fn the_same_seed_gives_the_same_report_on_one_thread_or_two() {
    let o = |threads| ReproduceOptions {
        pairs: 3,
        seed: 5,
        threads: Some(threads),
        quiet: true,
        e0_trials: 4,
        ..Default::default()
    };
    let a = reproduce(&o(1)).unwrap();
    let b = reproduce(&o(2)).unwrap();
    assert_eq!(tables(&a.sections), tables(&b.sections));
    assert_eq!(a, b);
    let c = reproduce(&ReproduceOptions { seed: 6, ..o(2) }).unwrap();
    assert_ne!(tables(&a.sections), tables(&c.sections), "another seed, another campaign");
    // Every analysis named in the issue is there.
    let names: Vec<String> = tables(&a.sections).into_iter().map(|t| t.0).collect();
    for n in [
        "e0_time_to_find",
        "e0_fit",
        "e1_p_min",
        "e2_nu",
        "e2_nu_final",
        "e2_performance",
        "e2_performance_test",
        "e2_activity",
        "e2_activity_average",
        "e2_allocation",
        "e2_pl_final",
        "e2_pl_over_time",
        "e2_individuals",
        "e2_individuals_test",
        "hypotheses",
        "model",
    ] {
        assert!(names.iter().any(|x| x == n), "no table {n}");
    }
}

#[test]
fn a_pair_shares_its_prey_schedule_and_its_robots_and_differs_only_in_the_rule() {
    let seed = run_seed(3, Experiment::Efficiency, 2);
    let team = draw_team(3, 2, 6, 4);
    let sets = vec![
        format!("colony.members=[{}]", team.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(",")),
        "colony.pool_seed=3".to_string(),
    ];
    let base = Loaded::preset("thesis-efficiency", &sets).unwrap().config;
    let control = Loaded::preset("thesis-control", &sets).unwrap().config;
    let (a, b) = (Sim::new(&base, seed).unwrap(), Sim::new(&control, seed).unwrap());
    assert!(!a.world.schedule().arrivals.is_empty());
    assert_eq!(a.world.schedule(), b.world.schedule());
    assert_eq!(a.members, b.members);
    for i in 0..4 {
        assert_eq!(a.world.traits(i), b.world.traits(i));
        assert_eq!(a.controllers[i].thresholds(), b.controllers[i].thresholds());
    }
    // The configurations differ only in the leaving rule.
    let mut c = control.clone().into_inner();
    c.leaving = base.leaving;
    assert_eq!(&c, &*base);
    // The pool is the campaign's: the same robot has the same traits in another pair.
    let other = Sim::new(&base, run_seed(3, Experiment::Efficiency, 7)).unwrap();
    assert_eq!(other.world.traits(0), a.world.traits(0));
}

#[test]
fn analysing_written_run_directories_gives_the_same_tables_as_the_runs_themselves() {
    let dir = std::env::temp_dir().join(format!("preyswarm-analyse-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut in_process = Vec::new();
    let (mut bases, mut controls) = (Vec::new(), Vec::new());
    for p in 0..3u64 {
        for (kind, preset) in [("base", "thesis-efficiency"), ("control", "thesis-control")] {
            let l = Loaded::preset(preset, &[]).unwrap();
            let r = run(&l.config, 100 + p, RunOptions::default()).unwrap();
            let d = dir.join(format!("{kind}{p}"));
            output::write_run(&d, output::Existing::Replace, &l, &r).unwrap();
            in_process.push(RunLogs::from_result(&r, "x"));
            if kind == "base" { bases.push(d) } else { controls.push(d) }
        }
    }
    let pairs: Vec<Pair<'_>> = in_process.chunks(2).map(|c| Pair { base: &c[0], control: &c[1] }).collect();
    let (direct, _) = analysis::e2(&pairs, 1);
    let read = analyse_dirs(&bases, &controls, 1, true).unwrap();
    let t_direct = tables(&direct);
    let t_read: Vec<(String, String)> =
        tables(&read.sections).into_iter().filter(|t| t.0 != "hypotheses" && t.0 != "e2_headline").collect();
    assert_eq!(t_read, t_direct);
    // Not only the tables: every paragraph and figure of every section is the same.
    assert_eq!(&read.sections[..direct.len()], &direct[..]);
    // And the report is written whole.
    let out = dir.join("report");
    let files = read.files();
    output::write_files(&out, output::Existing::Replace, files.iter().map(|f| (f.path.as_str(), f.bytes.as_slice())))
        .unwrap();
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    for s in &read.sections {
        for f in &s.figures {
            assert!(html.contains(&format!("figures/{}.svg", f.name)));
            assert!(out.join("figures").join(format!("{}.png", f.name)).exists());
            assert!(
                std::fs::read_to_string(out.join("figures").join(format!("{}.svg", f.name)))
                    .unwrap()
                    .starts_with("<svg")
            );
        }
        for t in &s.tables {
            assert_eq!(std::fs::read_to_string(out.join("tables").join(format!("{}.csv", t.name))).unwrap(), t.csv());
        }
    }
    assert!(!html.contains("http"), "the page loads nothing from the network");
    assert!(out.join("report.md").exists() && out.join("manifest.json").exists());
}

#[test]
fn a_malformed_log_is_reported_with_its_file_and_line() {
    let dir = std::env::temp_dir().join(format!("preyswarm-badlog-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("b")).unwrap();
    std::fs::create_dir_all(dir.join("c")).unwrap();
    std::fs::write(dir.join("b/events.csv"), "time_s,robot,event\n1.0,Mind1,exit\n2.0,Mind1,grab\n").unwrap();
    std::fs::write(dir.join("c/events.csv"), "time_s,robot,event\n1.0,Mind1,exit\n").unwrap();
    let e = analyse_dirs(&[dir.join("b")], &[dir.join("c")], 1, true).unwrap_err().to_string();
    assert!(e.contains("b/events.csv:3: unknown event `grab`"), "{e}");
    let e = analyse_dirs(&[dir.join("b")], &[], 1, true).unwrap_err().to_string();
    assert!(e.contains("as many --control"), "{e}");
    let e = analyse_dirs(&[dir.join("nope")], &[dir.join("c")], 1, true).unwrap_err().to_string();
    assert!(e.contains("nope/events.csv: cannot read"), "{e}");
}

#[test]
fn lost_logs_are_named_in_the_report() {
    let o = ReproduceOptions {
        pairs: 2,
        seed: 2,
        quiet: true,
        e0_trials: 2,
        sets: vec!["uplink.loss=0.6".into(), "uplink.tries=2".into()],
        ..Default::default()
    };
    let r = reproduce(&o).unwrap();
    let text: String = r.sections.iter().flat_map(|s| s.paragraphs.clone()).collect::<Vec<_>>().join("\n");
    assert!(text.contains("Logs lost on the way to the base"), "{text}");
    assert!(text.contains("Mind"), "the robots are named");
}

#[test]
fn e1_from_memory_and_from_disk_is_the_same_and_replays_the_constants_the_header_carried() {
    let dir = std::env::temp_dir().join(format!("preyswarm-e1-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut memory = Vec::new();
    let mut disk = Vec::new();
    for preset in ["thesis-vdr", "thesis-fdr"] {
        let l = Loaded::preset(preset, &[]).unwrap();
        let r = run(&l.config, 4, RunOptions::default()).unwrap();
        let d = dir.join(preset);
        output::write_run(&d, output::Existing::Replace, &l, &r).unwrap();
        // The manifest's rule is not what the robots ran: the headers are what count.
        let manifest = d.join("manifest.json");
        let text = std::fs::read_to_string(&manifest).unwrap().replace("\"delta\": 0.005", "\"delta\": 0.02");
        std::fs::write(&manifest, text).unwrap();
        memory.push(RunLogs::from_result(&r, "x"));
        disk.push(RunLogs::read_dir(&d).unwrap());
    }
    assert_eq!(disk[0].leaving.delta, 0.02, "the manifest was changed");
    for (m, d) in memory.iter().zip(&disk) {
        for (a, b) in m.robots.iter().zip(&d.robots) {
            assert_eq!(a, b, "each robot's log and constants arrive the same way");
            assert_eq!(b.leaving.delta, 0.005f32 as f64, "the header's Δ, as the f32 it travelled as");
        }
    }
    assert_eq!(analysis::e1(&memory[0], &memory[1], 8), analysis::e1(&disk[0], &disk[1], 8));
}

#[test]
fn quantiles_interpolate_as_numpy_and_ranges_are_those_of_the_separate_campaigns() {
    use preyswarm_study::campaign::run_campaign;
    use preyswarm_study::metrics::Metrics;
    use preyswarm_study::ranges::ranges;
    use preyswarm_study::stats::quantile;
    // numpy.percentile([3, 1, 4, 1.5, 9, 2.6], [2.5, 50, 97.5]) = [1.0625, 2.8, 8.375].
    let mut v = vec![3.0, 1.0, 4.0, 1.5, 9.0, 2.6];
    v.sort_by(f64::total_cmp);
    for (q, expected) in [(0.025, 1.0625), (0.5, 2.8), (0.975, 8.375)] {
        assert!((quantile(&v, q) - expected).abs() < 1e-12, "{q}");
    }
    let o = ReproduceOptions { pairs: 2, e0_trials: 3, seed: 11, quiet: true, ..Default::default() };
    let (section, all) = ranges(&o, 3).unwrap();
    for (k, m) in all.iter().enumerate() {
        let ok = ReproduceOptions { seed: 11 + k as u64, ..o.clone() };
        assert_eq!(m, &Metrics::of(&run_campaign(&ok, true).unwrap(), ok.seed), "campaign {k} is seed {}", ok.seed);
    }
    // `reproduce --campaigns` hands the campaign it reported on to the ranges as their
    // first: its metrics are those of seed 11, and the ranges come out the same.
    let (_, first) = preyswarm_study::reproduce::reproduce_and_measure(&o).unwrap();
    assert_eq!(first, all[0]);
    let (given, all_given) = preyswarm_study::ranges::ranges_with_first(&o, 3, Some(first)).unwrap();
    assert_eq!(all_given, all);
    assert_eq!(given.tables[0].rows, section.tables[0].rows);
    let t = &section.tables[0];
    let row = t.rows.iter().position(|r| r[0] == "nu_control").unwrap();
    let mut nu: Vec<f64> = all.iter().map(|m| m.get("nu_control").unwrap()).collect();
    nu.sort_by(f64::total_cmp);
    assert_eq!(t.cell(row, "median").unwrap(), format!("{:.4}", nu[1]));
    assert_eq!(t.cell(row, "thesis").unwrap(), "4.3900");
    // One histogram per metric that has data, in the table's order.
    let with_data: Vec<&str> = t.rows.iter().filter(|r| r[2] != "0").map(|r| r[0].as_str()).collect();
    let titles: Vec<&str> = section.figures[0].panels.iter().map(|p| p.title.as_str()).collect();
    assert_eq!(titles, with_data);
}

#[test]
fn t_l_from_e0_gives_e1_and_e2_the_geometric_median_of_e0() {
    use preyswarm_study::campaign::run_campaign;
    use preyswarm_study::stats::{Geometric, mean};
    let o = ReproduceOptions { pairs: 2, e0_trials: 5, seed: 3, quiet: true, t_l_from_e0: true, ..Default::default() };
    let c = run_campaign(&o, true).unwrap();
    let times: Vec<f64> = c.e0.iter().filter_map(|t| t.first_grasp_s).collect();
    let t_l = Geometric::with_mean(mean(&times)).median();
    assert_eq!(c.t_l_from_e0, Some(t_l));
    for (name, config) in &c.configurations {
        let expected = if *name == "thesis-time-to-find" { 1e6 } else { t_l };
        assert_eq!(config.controller.t_l, expected, "{name}");
    }
    // Without the flag the thesis's 228 s stays, and E0 is the same either way.
    let plain = run_campaign(&ReproduceOptions { t_l_from_e0: false, ..o.clone() }, true).unwrap();
    assert_eq!(plain.t_l_from_e0, None);
    assert_eq!(plain.configurations[1].1.controller.t_l, 228.0);
    assert_eq!(plain.e0, c.e0);
}

#[test]
fn measured_e0_trials_are_read_with_their_censoring_and_fitted_like_simulated_ones() {
    use preyswarm_study::analysis::e0::{Trials, e0_of};
    use preyswarm_study::logs::parse_trials;
    use preyswarm_study::stats::{Geometric, ks_one_sample, mean};
    let text = "\u{feff}trial,robot,time_s,found,notes\n1,R1,120.5,true,\n2,R2,600,false,battery\n3,R1,310,TRUE,\n4,R3,45.2,1,\n";
    let trials = parse_trials(text, "e0.csv").unwrap();
    assert_eq!(trials.len(), 4);
    assert!(!trials[1].found && trials[1].time_s == 600.0 && trials[1].robot == "R2");
    let (section, t_l) = e0_of(&trials, &Trials::Measured { file: "e0.csv".into() });
    let times = [120.5, 310.0, 45.2];
    let g = Geometric::with_mean(mean(&times));
    assert_eq!(t_l, Some(g.median()));
    let fit = section.tables.iter().find(|t| t.name == "e0_fit").unwrap();
    assert_eq!(fit.cell(0, "n"), Some("3"), "the censored trial is left out of the fit");
    assert_eq!(fit.cell(0, "mean_s"), Some("158.6"));
    assert_eq!(fit.cell(0, "ks_p").unwrap(), format!("{:.4}", ks_one_sample(&times, |v| g.cdf(v)).p));
    let per = section.tables.iter().find(|t| t.name == "e0_time_to_find").unwrap();
    assert_eq!(per.cell(1, "time_to_find_s"), Some("censored"));
    assert!(section.paragraphs[0].contains("1 ended without it"));
    for (bad, why) in [
        ("time_s\n1\n", "must name the columns time_s and found"),
        ("time_s,found\nabc,true\n", "not a number"),
        ("time_s,found\n5,perhaps\n", "expected true or false"),
        ("time_s,found\n-5,true\n", "outside"),
        ("time_s,found\n5\n", "expected 2 fields"),
    ] {
        let e = parse_trials(bad, "e0.csv").unwrap_err().to_string();
        assert!(e.starts_with("e0.csv:") && e.contains(why), "{bad:?}: {e}");
    }
}

#[test]
fn a_set_of_a_key_the_campaign_controls_is_refused_not_ignored() {
    let with = |sets: &[&str], t_l_from_e0: bool| ReproduceOptions {
        sets: sets.iter().map(|s| s.to_string()).collect(),
        t_l_from_e0,
        ..Default::default()
    };
    let refused = |sets: &[&str], t_l: bool, key: &str| {
        let e = preyswarm_study::campaign::check_sets(&with(sets, t_l)).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("itself"), "{sets:?}: {e}");
    };
    refused(&["colony.robots=10"], false, "colony.robots");
    refused(&["prey.rate=0.01", " colony = { robots = 10 }"], false, "colony.robots");
    refused(&["leaving.rule=fdr"], false, "leaving.rule");
    refused(&["controller.t_l=100"], true, "controller.t_l");
    // What the campaign leaves alone passes, T_L too without the flag.
    for ok in [&["prey.rate=0.01", "controller.t_l=100", "colony.start_outer=0.4"][..], &["uplink.loss=0.3"]] {
        assert!(preyswarm_study::campaign::check_sets(&with(ok, false)).is_ok(), "{ok:?}");
    }
    // And the campaign itself refuses before running anything.
    assert!(reproduce(&with(&["colony.members=[1]"], false)).is_err());
}

#[test]
fn no_legend_hides_data_in_any_figure_of_the_report() {
    for (seed, pairs) in [(1, 10), (2, 40)] {
        let r = reproduce(&ReproduceOptions { pairs, seed, quiet: true, ..Default::default() }).unwrap();
        let mut legends = 0;
        for s in &r.sections {
            for f in &s.figures {
                for (k, p) in f.panels.iter().enumerate() {
                    if let Some((rect, hidden)) = p.legend_box() {
                        legends += 1;
                        assert_eq!(
                            hidden, 0,
                            "seed {seed}: {} panel {k} ({}): the legend at {rect:?} hides data",
                            f.name, p.title
                        );
                    }
                }
            }
        }
        assert!(legends >= 8, "seed {seed}: {legends} legends");
    }
}

#[test]
fn h2_is_judged_by_the_division_test_and_every_headline_has_its_interval() {
    let r = reproduce(&ReproduceOptions { pairs: 40, seed: 3, quiet: true, ..Default::default() }).unwrap();
    let t = |name: &str| r.sections.iter().flat_map(|s| &s.tables).find(|t| t.name == name).unwrap().clone();
    let division = t("e2_division");
    let rho: f64 = division.cell(0, "rho").unwrap().parse().unwrap();
    let (lo, hi): (f64, f64) =
        (division.cell(0, "ci_low").unwrap().parse().unwrap(), division.cell(0, "ci_high").unwrap().parse().unwrap());
    assert!(lo <= rho && rho <= hi, "{lo} {rho} {hi}");
    let h = t("hypotheses");
    let outcome = h.cell(1, "outcome").unwrap();
    let boundary = preyswarm_study::analysis::hypotheses::DIVISION_BOUNDARY;
    let expected = if division.cell(0, "colonies").unwrap().parse::<usize>().unwrap() < 30 {
        "undetermined"
    } else if hi < boundary {
        "supported"
    } else if lo > boundary {
        "not supported"
    } else {
        "borderline"
    };
    assert!(outcome.starts_with(expected), "{outcome} for {lo}..{hi}");
    assert!(h.cell(1, "evidence").unwrap().contains("ρ ="), "{:?}", h.cell(1, "evidence"));
    let head = t("e2_headline");
    for k in 0..3 {
        assert!(head.cell(k, "value").unwrap().contains("95 % CI"), "{:?}", head.rows[k]);
    }
    let ci = t("e2_nu_final_ci");
    for k in 0..3 {
        let v: Vec<f64> =
            ["value", "ci_low", "ci_high"].iter().map(|c| ci.cell(k, c).unwrap().parse().unwrap()).collect();
        assert!(v[1] <= v[0] && v[0] <= v[2], "{:?}", ci.rows[k]);
    }
    assert!(t("e2_activity_average").cell(0, "base_sd").unwrap().parse::<f64>().unwrap() > 0.0);
    // Per robot: n, a Wilson interval around the share.
    let ind = t("e2_individuals");
    for k in 0..ind.rows.len() {
        let n: u64 = ind.cell(k, "runs").unwrap().parse().unwrap();
        if n == 0 {
            assert_eq!(ind.cell(k, "forager_share"), Some(""), "no data is not 0");
            continue;
        }
        let v: Vec<f64> =
            ["forager_share", "ci_low", "ci_high"].iter().map(|c| ind.cell(k, c).unwrap().parse().unwrap()).collect();
        assert!(v[1] <= v[0] && v[0] <= v[2], "{:?}", ind.rows[k]);
    }
}

/// The H2 verdict at 1000 pairs under master seeds 1 to 5 (about 3.5 minutes on two
/// cores: run by `.ci/run`, or with `--ignored`).
#[test]
#[ignore = "3.5 minutes on two cores; .ci/run runs it"]
fn the_h2_verdict_at_1000_pairs_is_the_same_for_master_seeds_1_to_5() {
    let mut verdicts = Vec::new();
    for seed in 1..=5 {
        let r = reproduce(&ReproduceOptions { pairs: 1000, seed, quiet: true, ..Default::default() }).unwrap();
        let h = r.sections.iter().flat_map(|s| &s.tables).find(|t| t.name == "hypotheses").unwrap();
        let d = r.sections.iter().flat_map(|s| &s.tables).find(|t| t.name == "e2_division").unwrap();
        let outcome = h.cell(1, "outcome").unwrap().to_string();
        // The verdict, its test and p-value are in the report.
        assert!(d.cell(0, "p").is_some_and(|p| p.parse::<f64>().is_ok()), "seed {seed}: {:?}", d.rows);
        let verdict = outcome.split(' ').next().unwrap().to_string();
        verdicts.push((seed, verdict, outcome));
    }
    let first = &verdicts[0].1;
    assert!(verdicts.iter().all(|v| &v.1 == first), "{verdicts:#?}");
}
