//! Configurations: presets, overrides, round trips, and clear errors for bad input.

use preyswarm_sim::config::{Checked, ConfigError, Loaded, Source};
use preyswarm_sim::presets;

fn err(text: &str, sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Loaded::from_text(text, Source::File("exp.toml".into()), &sets).unwrap_err().to_string()
}

#[test]
fn every_preset_loads_and_validates() {
    for name in presets::names() {
        let l = Loaded::preset(name, &[]).unwrap();
        assert_eq!(l.name(), name);
    }
    assert_eq!(Loaded::preset("thesis-control", &[]).unwrap().config.leaving.constant_p, 1.0);
    assert_eq!(Loaded::preset("thesis-vdr", &[]).unwrap().config.prey.initial, 8);
}

#[test]
fn the_commented_toml_loads_back_to_the_same_configuration_and_comments_every_key() {
    let sets =
        ["traits.speed={ dist = \"uniform\", min = 0.9, max = 1.1 }".to_string(), "uplink.loss=0.25".to_string()];
    for name in presets::names() {
        for sets in [&[][..], &sets[..]] {
            let l = Loaded::preset(name, sets).unwrap();
            let text = l.config.to_commented_toml();
            let back = Loaded::from_text(&text, Source::File("commented.toml".into()), &[]).unwrap();
            assert_eq!(back.config, l.config, "{name} {sets:?}");
            assert_eq!(back.config.to_commented_toml(), text, "{name}: printing again changes nothing");
            // Every key of the registry that the file holds has its comment just above it.
            let lines: Vec<&str> = text.lines().collect();
            let mut section = String::new();
            let mut commented = 0;
            for (k, line) in lines.iter().enumerate() {
                if line.starts_with('[') {
                    section = line.trim_matches(|c| c == '[' || c == ']').to_string();
                }
                let key = match line.split_once(" = ") {
                    Some((key, _)) if !line.starts_with('#') => format!("{section}.{key}"),
                    _ if line.starts_with('[') => section.clone(),
                    _ => continue,
                };
                if let Some((_, p)) = preyswarm_sim::Config::registry().into_iter().find(|(k, _)| *k == key) {
                    let above = lines[k - 1];
                    assert!(above.starts_with("# ") && above.contains(p.meaning), "{name}: {key}: {above}");
                    if !p.unit.is_empty() {
                        assert!(above.contains(&format!("[{}]", p.unit)), "{name}: {key} lacks its unit: {above}");
                    }
                    commented += 1;
                }
            }
            // Every key the file holds has its comment (a list of tables once).
            assert_eq!(commented, l.config.values().len(), "{name}: comments");
        }
    }
}

#[test]
fn the_resolved_toml_loads_back_to_the_same_configuration() {
    for name in presets::names() {
        let l = Loaded::preset(name, &[]).unwrap();
        let text = l.config.to_toml();
        let back = Loaded::from_text(&text, Source::File("resolved.toml".into()), &[]).unwrap();
        assert_eq!(back.config, l.config, "{name}");
        // Every section is spelled out.
        for section in [
            "[run]",
            "[colony]",
            "[leaving]",
            "[controller]",
            "[arena]",
            "[light]",
            "[prey]",
            "[body]",
            "[front_sensor]",
            "[calibration]",
            "[traits",
        ] {
            assert!(text.contains(section), "{name}: no {section}");
        }
    }
}

#[test]
fn set_overrides_any_key() {
    let l = Loaded::preset(
        "thesis-efficiency",
        &[
            "colony.robots=40".into(),
            "colony.members=[]".into(),
            "leaving.rule=fdr".into(),
            "traits.speed={dist=\"constant\", value=1.0}".into(),
        ],
    )
    .unwrap();
    assert_eq!(l.config.colony.robots, 40);
    assert_eq!(l.config.members().len(), 40);
    assert_eq!(l.config.leaving.rule.name(), "fdr");
    assert_eq!(l.config.traits.speed, preyswarm_world::Dist::Constant { value: 1.0 });
    assert_eq!(l.overrides.len(), 4);
}

#[test]
fn an_unknown_key_names_the_file_and_the_full_key() {
    let e = err("[colony]\nrobotz = 3\n", &[]);
    assert!(e.starts_with("exp.toml: key `colony.robotz`"), "{e}");
    assert!(e.contains("unknown field") && e.contains("robots"), "{e}");
    let e = err("", &["leaving.deltaa=0.1"]);
    assert!(e.contains("`leaving.deltaa`"), "{e}");
    let e = err("[nonsense]\n", &[]);
    assert!(e.contains("`nonsense`"), "{e}");
}

#[test]
fn a_wrong_type_names_the_key_and_what_was_expected() {
    let e = err("[colony]\nrobots = \"four\"\n", &[]);
    assert!(e.contains("`colony.robots`") && e.contains("invalid type"), "{e}");
    let e = err("[leaving]\nrule = \"sometimes\"\n", &[]);
    assert!(e.contains("`leaving.rule`") && e.contains("vdr"), "{e}");
    let e = err("[traits]\nspeed = { dist = \"normal\", mean = 1.0 }\n", &[]);
    assert!(e.contains("traits.speed") && e.contains("sd"), "{e}");
}

#[test]
fn out_of_range_values_are_rejected_with_what_is_allowed() {
    let cases: &[(&str, &str, &str)] = &[
        ("leaving.p_max=1.5", "`leaving.p_max` = 1.5", "must be from 0 to 1 per s"),
        ("leaving.constant_p=-0.2", "`leaving.constant_p` = -0.2", "must be from 0 to 1 per s"),
        ("leaving.p_min=0.2", "`leaving.p_min` = 0.2", "must not exceed leaving.p_max (0.05)"),
        ("leaving.p_min=0", "`leaving.p_min` = 0", "must be above 0 and at most 1 per s"),
        ("run.duration=-5", "`run.duration` = -5", "must be above 0 and at most 100000000 s"),
        ("controller.t_l=-1", "`controller.t_l` = -1", "must be above 0"),
        ("colony.robots=0", "`colony.robots` = 0", "must be from 1 to 1000000"),
        ("prey.outer_radius=1.5", "`prey.outer_radius` = 1.5", "inside the arena"),
        ("prey.inner_radius=1.2", "`prey.inner_radius` = 1.2", "less than prey.outer_radius"),
        ("arena.nest_radius=3", "`arena.nest_radius` = 3", "arena.radius"),
        ("colony.members=[1,1,2,3]", "`colony.members`", "distinct"),
        ("colony.members=[1,2]", "`colony.members`", "exactly colony.robots (4)"),
        (
            "traits.front_noise={dist=\"uniform\", min=-1.0, max=2.0}",
            "`traits.front_noise.min` = -1",
            "must be from 0 to 1000 reading",
        ),
        ("run.duration=nan", "`run.duration` = NaN", "finite"),
        ("body.top_speed=1e300", "`body.top_speed` = 1e300", "must be above 0 and at most 2 m/s"),
        ("body.top_speed=1.0", "`body.top_speed` = 1", "must not exceed body.radius = 0.09 m"),
        ("colony.start_outer=1.5", "`colony.start_outer` = 1.5", "robots start inside the arena"),
        ("traits.speed={dist=\"normal\", mean=1.0, sd=4.0}", "`traits.speed.sd` = 4", "mean ± 3 sd"),
    ];
    for (set, key, allowed) in cases {
        let e = Loaded::preset("thesis-efficiency", &[set.to_string()]).unwrap_err();
        assert!(matches!(e, ConfigError::Range { .. }), "{set}: {e:?}");
        let m = e.to_string();
        assert!(m.starts_with("preset `thesis-efficiency`: key "), "{m}");
        assert!(m.contains(key) && m.contains(allowed), "{set}: {m}");
    }
}

#[test]
fn malformed_text_and_set_arguments_are_reported() {
    let e = err("[run\nduration = 3\n", &[]);
    assert!(e.starts_with("exp.toml: not valid TOML"), "{e}");
    assert!(e.contains("line 1"), "{e}");
    let e = err("", &["colony.robots"]);
    assert!(e.contains("expected key.path=value"), "{e}");
    let e = err("[run]\nduration = 3.0\n", &["run.duration.x=3"]);
    assert!(e.contains("`duration` is a value"), "{e}");
    let e = Loaded::preset("nope", &[]).unwrap_err().to_string();
    assert!(e.contains("thesis-efficiency"), "{e}");
    let e = Loaded::file(std::path::Path::new("/no/such/file.toml"), &[]).unwrap_err().to_string();
    assert!(e.starts_with("/no/such/file.toml: cannot read"), "{e}");
}

#[test]
fn a_set_value_is_one_toml_value_and_nothing_is_spliced_in() {
    // A newline would once have added a key that then vanished.
    let e = err("", &["run.duration=10\nrobotz = 5"]);
    assert!(e.contains("one TOML value"), "{e}");
    let e = err("", &["run.duration=10\n[colony]\nrobots = 9"]);
    assert!(e.contains("one TOML value"), "{e}");
    let e = err("", &["leaving.rule=fdr\u{1b}"]);
    assert!(e.contains("control character"), "{e}");
    let e = err("", &["colony.members=[1, 2"]);
    assert!(e.contains("not valid TOML"), "{e}");
    // A bare word is still a string, a value in quotes too, and arrays span lines.
    let sets = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let l =
        Loaded::preset("thesis-efficiency", &sets(&["leaving.rule=fdr", "colony.robots=2", "colony.members=[1,\n 3]"]))
            .unwrap();
    assert_eq!(l.config.leaving.rule.name(), "fdr");
    assert_eq!(l.config.colony.members, [1, 3]);
    // A key path deeper than any key is refused before anything is built from it.
    let deep = format!("{}=1", vec!["a"; 50_000].join("."));
    let e = err("", &[&deep]);
    assert!(e.contains("at most 8 parts"), "{}", &e[..200.min(e.len())]);
    // And a huge key is echoed shortened.
    let huge = format!("{}=1", "k".repeat(10_000_000));
    let e = err("", &[&huge]);
    assert!(e.len() < 1000 && e.contains("bytes in all"), "{} bytes", e.len());
}

#[test]
fn a_configuration_built_in_code_is_checked_before_it_can_run() {
    let mut c = Loaded::preset("thesis-efficiency", &[]).unwrap().config.into_inner();
    c.arena.radius = 0.0;
    let e = Checked::new(c.clone(), "code").unwrap_err();
    assert!(
        matches!(e, ConfigError::Range { ref key, ref file, .. } if key == "arena.radius" && file == "code"),
        "{e}"
    );
    c.arena.radius = 1.2;
    c.run.duration = f64::NAN;
    assert!(Checked::new(c.clone(), "code").is_err());
    c.run.duration = 60.0;
    // Checked, it runs: `run` and `Sim` take nothing else.
    let checked = Checked::new(c, "code").unwrap();
    assert_eq!(preyswarm_sim::run(&checked, 1, Default::default()).unwrap().duration_s, 60.0);
}

/// The keys of `table` under `prefix` that hold values, descending into tables the
/// registry does not name as keys.
fn leaves(table: &toml::Table, prefix: &str, registry: &[String], out: &mut Vec<String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) if !registry.contains(&key) => leaves(t, &key, registry, out),
            _ => out.push(key),
        }
    }
}

#[test]
fn the_registry_names_every_key_of_the_configuration_once_with_a_unit_meaning_and_provenance() {
    let registry: Vec<String> = preyswarm_sim::Config::registry().into_iter().map(|(k, _)| k).collect();
    let mut c = Loaded::preset("thesis-efficiency", &["colony.pool_seed=3".into()]).unwrap().config.into_inner();
    c.colony.members = vec![1, 2, 3, 4];
    c.uplink.ack_loss = Some(0.1);
    c.prey.patch = Some(preyswarm_world::params::Patch { angle: 0.0, width: 60.0, weight: 2.0, speed: 0.0 });
    let table = toml::Table::try_from(&c).unwrap();
    let mut found = Vec::new();
    leaves(&table, "", &registry, &mut found);
    let (mut a, mut b) = (found.clone(), registry.clone());
    a.sort();
    b.sort();
    assert_eq!(a, b, "the file's keys and the registry's");
    b.dedup();
    assert_eq!(b.len(), registry.len(), "no key twice");
    for (key, p) in preyswarm_sim::Config::registry() {
        assert!(!p.meaning.is_empty(), "{key} has a meaning");
    }
    // Every key has a value in `values`, and `explain` shows it.
    let values = c.values();
    assert_eq!(values.len(), registry.len());
    assert_eq!(values["leaving.rule"], "\"vdr\"");
    assert_eq!(values["traits.speed"], "{ dist = \"normal\", mean = 1.0, sd = 0.05 }");
    let explain = c.explain(false);
    assert_eq!(explain.lines().count(), registry.len() + 1);
    let line = explain.lines().find(|l| l.starts_with("controller.t_l ")).unwrap();
    assert!(line.contains("228.0") && line.contains(" s ") && line.contains("thesis"), "{line}");
}

/// The text between the parameter table's markers in a file of the repository.
fn generated_table(file: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let begin = "<!-- parameters: begin -->\n";
    let start = text.find(begin).unwrap_or_else(|| panic!("{file} has no parameter table")) + begin.len();
    let end = text[start..].find("<!-- parameters: end -->").unwrap() + start;
    text[start..end].to_string()
}

#[test]
fn the_parameter_tables_of_the_model_and_the_readme_are_the_registry_s() {
    let expected = Loaded::preset("thesis-efficiency", &[]).unwrap().config.explain(true);
    for file in ["docs/model.md", "README.md"] {
        assert_eq!(
            generated_table(file),
            expected,
            "{file}: regenerate with `preyswarm config --preset thesis-efficiency --explain --markdown`"
        );
    }
}

/// The configuration of `preset` as a TOML table.
fn preset_table(preset: &str) -> toml::Table {
    Loaded::preset(preset, &[]).unwrap().config.to_toml().parse().unwrap()
}

/// The value at a dotted key.
fn at<'a>(t: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let (section, leaf) = key.rsplit_once('.').unwrap();
    let mut v = t;
    for part in section.split('.') {
        v = v.get(part)?.as_table()?;
    }
    v.get(leaf)
}

#[test]
fn every_number_of_every_preset_has_finite_bounds_except_the_seeds() {
    for name in presets::names() {
        let table = preset_table(name);
        for (key, p) in preyswarm_sim::Config::registry() {
            let numeric = match at(&table, &key) {
                Some(toml::Value::Integer(_) | toml::Value::Float(_)) => true,
                // The patch is checked field by field by its section (a_prey_schedule_is_checked…).
                Some(toml::Value::Table(_)) if key == "prey.patch" => false,
                Some(toml::Value::Table(t)) => t.values().any(|v| v.is_float() || v.is_integer()),
                // Lists of tables (the prey's schedule and bursts) are checked element by
                // element by their section (a_prey_schedule_is_checked_element_by_element…).
                Some(toml::Value::Array(_)) => !["prey.schedule", "prey.bursts"].contains(&key.as_str()),
                _ => false,
            };
            if key.ends_with("seed") {
                assert!(p.bounds.is_none(), "{key}: a seed is any whole number a file can hold");
            } else if numeric {
                let b = p.bounds.unwrap_or_else(|| panic!("{name}: the number {key} has no bounds"));
                assert!(b.min.is_finite() && b.max.is_finite() && b.min < b.max, "{key}: {b:?}");
            }
        }
    }
}

#[test]
fn every_bound_is_enforced_with_the_key_and_its_unit_named() {
    let table = preset_table("thesis-efficiency");
    let mut checked = 0;
    for (key, p) in preyswarm_sim::Config::registry() {
        let Some(b) = p.bounds else { continue };
        let default = at(&table, &key).cloned();
        let whole = matches!(default, Some(toml::Value::Integer(_)) | Some(toml::Value::Array(_)));
        let step = |v: f64| if whole { 1.0 } else { (v.abs() * 1e-6).max(1e-9) };
        let mut outside = vec![b.max + step(b.max), f64::INFINITY, f64::NAN];
        outside.push(if b.min_open { b.min } else { b.min - step(b.min) });
        for v in outside {
            let (text, named) = match (&default, whole) {
                (Some(toml::Value::Table(_)), _) => {
                    (format!("{{ dist = \"constant\", value = {} }}", toml::Value::Float(v)), format!("{key}.value"))
                }
                (Some(toml::Value::Array(_)), _) => (format!("[{}]", v as i64), key.clone()),
                (_, true) if v.is_finite() => (format!("{}", v as i64), key.clone()),
                (_, true) => continue,
                _ => (toml::Value::Float(v).to_string(), key.clone()),
            };
            let set = format!("{key}={text}");
            let e = Loaded::preset("thesis-efficiency", std::slice::from_ref(&set)).expect_err(&set);
            let m = e.to_string();
            match &e {
                ConfigError::Range { key: k, allowed, .. } => {
                    assert_eq!(k, &named, "{set}: {m}");
                    if v.is_finite() && !p.unit.is_empty() {
                        assert!(allowed.ends_with(&format!(" {}", p.unit)), "{set}: the unit is named: {m}");
                    }
                }
                // A whole number beyond its type (a pool number above 2³² − 1) is refused by type.
                ConfigError::Key { key: k, .. } => assert!(k.starts_with(&key), "{set}: {m}"),
                _ => panic!("{set}: {m}"),
            }
            checked += 1;
        }
    }
    assert!(checked > 200, "{checked} values checked");
}

#[test]
fn a_prey_schedule_is_checked_element_by_element_and_loads_from_a_file() {
    let ok = "[prey]\nrate = 0.006\n[[prey.schedule]]\nfrom = 100.0\nrate = 0.02\nramp = 50.0\n[[prey.bursts]]\nat = 10.0\ncount = 3\n";
    let l = Loaded::from_text(ok, Source::File("exp.toml".into()), &[]).unwrap();
    assert_eq!(l.config.prey.schedule.len(), 1);
    assert_eq!((l.config.prey.schedule[0].ramp, l.config.prey.bursts[0].count), (50.0, 3));
    let step = |from: f64, rate: f64, ramp: f64| {
        format!("[[prey.schedule]]\nfrom = {from:?}\nrate = {rate:?}\nramp = {ramp:?}\n")
    };
    for (text, key, says) in [
        (step(-1.0, 0.1, 0.0), "prey.schedule[0].from", "from 0"),
        (step(10.0, -0.1, 0.0), "prey.schedule[0].rate", "from 0 to 100"),
        (step(10.0, 0.1, -5.0), "prey.schedule[0].ramp", "from 0"),
        (step(100.0, 0.1, 60.0) + &step(150.0, 0.2, 0.0), "prey.schedule[1].from", "from 160 s"),
        (step(100.0, 0.1, 0.0) + &step(50.0, 0.2, 0.0), "prey.schedule[1].from", "from 100 s"),
        ("[[prey.bursts]]\nat = 5.0\ncount = 200000\n".to_string(), "prey.bursts[0].count", "at most 100000"),
        (step(10.0, 90.0, 0.0) + "[run]\nduration = 1000000.0\n", "prey.schedule", "10 million"),
    ] {
        let e = err(&text, &[]);
        assert!(e.contains("exp.toml") && e.contains(key) && e.contains(says), "{text}: {e}");
    }
    for (patch, key) in [
        ("{ angle = 0.0, width = 0.0, weight = 2.0 }", "prey.patch.width"),
        ("{ angle = 0.0, width = 60.0, weight = -1.0 }", "prey.patch.weight"),
        ("{ angle = 900.0, width = 60.0, weight = 2.0 }", "prey.patch.angle"),
        ("{ angle = 0.0, width = 60.0, weight = 2.0, speed = 1000.0 }", "prey.patch.speed"),
    ] {
        let e = err(&format!("[prey]\npatch = {patch}\n"), &[]);
        assert!(e.contains(key), "{patch}: {e}");
    }
    let e = err("[[prey.schedule]]\nfrom = 1.0\nrate = 0.1\nspeed = 3.0\n", &[]);
    assert!(e.contains("speed"), "an unknown key in a step is named: {e}");
    // On the command line too.
    let sets = ["prey.schedule=[{ from = 100.0, rate = 0.05 }]".to_string()];
    let l = Loaded::preset("thesis-efficiency", &sets).unwrap();
    assert_eq!(l.config.prey.schedule[0].rate, 0.05);
}

#[test]
fn the_moving_patch_preset_turns_a_richer_sector_once_in_its_run() {
    let c = Loaded::preset("moving-patch", &[]).unwrap().config;
    let q = c.prey.patch.unwrap();
    assert_eq!((q.width, q.weight), (60.0, 6.0));
    assert!((q.speed * c.run.duration - 360.0).abs() < 1e-9, "one turn in {} s", c.run.duration);
}

#[test]
fn the_changing_environment_presets_change_their_rate_at_2400_s() {
    for (name, before, after) in [("change-rate-up", 0.006, 0.02), ("change-rate-down", 0.02, 0.002)] {
        let c = Loaded::preset(name, &[]).unwrap().config;
        let p = &c.prey;
        assert_eq!(c.run.duration, 7200.0, "{name}");
        assert_eq!(preyswarm_world::prey::rate_at(p, 2399.0), before, "{name}");
        assert_eq!(preyswarm_world::prey::rate_at(p, 2400.0), after, "{name}");
    }
}

/// The README's headings, outside its code blocks, and the lines of prose that hold a
/// heading's marker mid-line (a heading a reflow has run into the paragraph before it).
fn readme_headings() -> (Vec<String>, Vec<String>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let (mut headings, mut swallowed, mut in_code) = (Vec::new(), Vec::new(), false);
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
        } else if !in_code && line.starts_with('#') {
            headings.push(line.to_string());
        } else if !in_code && (line.contains(" ## ") || line.contains(" ### ")) {
            swallowed.push(line.to_string());
        }
    }
    (headings, swallowed)
}

#[test]
fn the_readme_keeps_each_section_a_user_looks_for_under_a_heading_of_its_own() {
    let (headings, swallowed) = readme_headings();
    assert!(swallowed.is_empty(), "README.md: headings run into prose: {swallowed:?}");
    for section in [
        "## Install",
        "## Presets",
        "## Configuration",
        "## Output files",
        "## Performance",
        "## Determinism",
        "## Architecture",
        "## The viewer",
        "## Citing",
    ] {
        assert!(headings.iter().any(|h| h == section), "README.md has no heading {section:?}");
    }
}
