//! Whole robots in the world: the control program and the mechanics together.

use preyswarm_robot::{EventKind, State};
use preyswarm_sim::Sim;
use preyswarm_sim::config::{Checked, Loaded};
use preyswarm_sim::{RunOptions, run};
use preyswarm_world::{PreyArrival, PreySchedule, TraitDists, Vec2};

fn config(sets: &[&str]) -> Checked {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Loaded::preset("thesis-efficiency", &sets).unwrap().config
}

/// A staged run: robots of the default trait distributions at given poses, prey at given
/// places at time 0, robots starting as the configuration says.
fn staged(cfg: &Checked, robots: &[(Vec2, f64)], prey: &[Vec2]) -> Sim {
    let traits = TraitDists::default();
    let bodies: Vec<_> = robots.iter().enumerate().map(|(i, &(p, h))| (traits.draw(1, i as u32 + 1), p, h)).collect();
    let schedule = PreySchedule { arrivals: prey.iter().map(|&pos| PreyArrival { second: 0, pos }).collect() };
    let members: Vec<u32> = (1..=robots.len() as u32).collect();
    Sim::with_setup(cfg, 1, &bodies, schedule, &members).unwrap()
}

#[test]
fn one_robot_retrieves_a_prey_placed_in_front_of_it() {
    let cfg = config(&["colony.robots=1", "colony.start=\"search\"", "prey.rate=0"]);
    // At 0.8 m facing along the tangent, a prey 5 cm ahead of the gripper (within P_T's
    // pose, 7 cm).
    let robot = Vec2::new(0.8, 0.0);
    let prey = robot + Vec2::new(0.0, 0.09 + 0.04 + 0.05);
    let mut sim = staged(&cfg, &[(robot, std::f64::consts::FRAC_PI_2)], &[prey]);
    let mut states = vec![];
    for _ in 0..3000 {
        sim.step();
        let s = sim.controllers[0].state();
        if states.last() != Some(&s) {
            states.push(s);
        }
        if s == State::Rest {
            break;
        }
    }
    assert_eq!(states, vec![State::Search, State::Retrieve, State::Deposit, State::Rest], "states went {states:?}");
    assert_eq!(sim.world.prey_retrieved(), 1);
    assert_eq!(sim.world.prey_in_arena(), 0);
    let log = sim.controllers[0].log();
    assert_eq!(log.iter().map(|e| e.kind).collect::<Vec<_>>(), vec![EventKind::Exit, EventKind::Retrieval]);
    // VDR success: 0.033 + 0.005.
    assert!((sim.controllers[0].leaving_probability() - 0.038).abs() < 1e-12);
    // Deposited in the nest, the robot rests inside it with its back to the light.
    let v = sim.world.robot(0);
    assert!(v.pos.norm() < cfg.arena.nest_radius, "resting at {:?}", v.pos);
    assert!(!v.holding);
}

#[test]
fn a_robot_that_finds_nothing_gives_up_after_t_l_and_returns_to_the_nest() {
    let cfg = config(&["colony.robots=1", "colony.start=\"search\"", "prey.rate=0", "controller.t_l=60"]);
    let mut sim = staged(&cfg, &[(Vec2::new(0.25, 0.0), 0.0)], &[]);
    let mut gave_up_at = None;
    for _ in 0..6000 {
        sim.step();
        let c = &sim.controllers[0];
        if gave_up_at.is_none() && c.state() == State::GiveUp {
            gave_up_at = Some(c.time_s());
        }
        if gave_up_at.is_some() && c.state() == State::Rest {
            break;
        }
    }
    let c = &sim.controllers[0];
    assert!((gave_up_at.expect("it gave up") - 60.1).abs() < 1e-9);
    assert_eq!(c.state(), State::Rest, "it found its way back to the nest");
    assert_eq!(c.log()[1].kind, EventKind::Timeout);
    assert!((c.leaving_probability() - 0.028).abs() < 1e-12, "VDR failure: 0.033 − 0.005");
    assert!(sim.world.robot(0).pos.norm() < cfg.arena.nest_radius);
}

#[test]
fn two_robots_reaching_the_same_prey_both_grip_it_and_only_one_brings_it_home() {
    let cfg = config(&["colony.robots=2", "colony.start=\"search\"", "prey.rate=0"]);
    // Facing each other across a prey, each 1 cm from it.
    let prey = Vec2::new(0.0, 0.8);
    let reach = 0.09 + 0.04 + 0.01;
    let robots = [(prey - Vec2::new(reach, 0.0), 0.0), (prey + Vec2::new(reach, 0.0), std::f64::consts::PI)];
    let mut sim = staged(&cfg, &robots, &[prey]);
    let mut both_holding = false;
    let mut both_retrieving = false;
    let mut seq: [Vec<State>; 2] = [vec![], vec![]];
    for _ in 0..12_000 {
        sim.step();
        both_holding |= sim.world.prey().any(|q| q.holders == 2);
        let s = [sim.controllers[0].state(), sim.controllers[1].state()];
        both_retrieving |= s == [State::Retrieve, State::Retrieve];
        for i in 0..2 {
            if seq[i].last() != Some(&s[i]) {
                seq[i].push(s[i]);
            }
        }
        if sim.world.prey_retrieved() == 1 {
            break;
        }
    }
    assert!(both_holding, "both grippers closed on the prey: {seq:?} retrieved {}", sim.world.prey_retrieved());
    assert!(both_retrieving, "both robots believed they had it");
    assert_eq!(sim.world.prey_retrieved(), 1);
    // The loser's prey went from its gripper while it pulled: Retrieve → Search.
    let lost = |q: &Vec<State>| q.windows(2).any(|w| w == [State::Retrieve, State::Search]);
    assert!(lost(&seq[0]) || lost(&seq[1]), "nobody lost the prey: {seq:?}");
    let retrievals: usize =
        (0..2).map(|i| sim.controllers[i].log().iter().filter(|e| e.kind == EventKind::Retrieval).count()).sum();
    assert!(retrievals <= 1, "{seq:?}");
}

#[test]
fn a_full_run_forages_adapts_and_splits() {
    let cfg = config(&[]);
    let r = run(&cfg, 4, RunOptions::default()).unwrap();
    let kinds = |k: EventKind| r.events().iter().filter(|e| e.kind == k).count();
    assert!(kinds(EventKind::Exit) > 4 && kinds(EventKind::Retrieval) > 0 && kinds(EventKind::Timeout) > 0);
    assert!(r.prey_appeared > 0);
    let pl: Vec<f64> = r.robots.iter().map(|x| x.final_p_leave).collect();
    assert!(pl.iter().any(|&p| p != 0.033), "P_l moved: {pl:?}");
    // Every row counts every robot once, and the log and the world agree on retrievals
    // (all deposits happen in the nest).
    for row in &r.timeseries {
        assert_eq!(row.states.iter().sum::<u32>(), 4);
        assert!(row.prey_retrieved <= row.prey_appeared);
    }
    assert_eq!(r.timeseries.len(), 2401);
    let last = r.timeseries.last().unwrap();
    assert!((last.duty_time_s - r.duty_time_s).abs() < 1e-6);
    assert_eq!(last.retrievals as usize, kinds(EventKind::Retrieval));
}

#[test]
fn duty_time_counts_trips_from_exit_to_retrieval_or_timeout() {
    let cfg = config(&[]);
    let r = run(&cfg, 2, RunOptions::default()).unwrap();
    // Recompute from the event list alone.
    let mut open = vec![None; 4];
    let mut total = 0.0;
    for e in &r.events() {
        match e.kind {
            EventKind::Exit => open[e.robot] = Some(e.time_s()),
            _ => {
                if let Some(s) = open[e.robot].take() {
                    total += e.time_s() - s;
                }
            }
        }
    }
    for s in open.into_iter().flatten() {
        total += r.duration_s - s;
    }
    assert!((total - r.duty_time_s).abs() < 1e-6, "{total} vs {}", r.duty_time_s);
    let nu = r.nu().unwrap();
    assert!((nu - r.retrievals() as f64 / total).abs() < 1e-12);
}

#[test]
fn the_time_to_find_preset_stops_when_the_prey_is_gripped() {
    let cfg = Loaded::preset("thesis-time-to-find", &[]).unwrap().config;
    let r = run(&cfg, 3, RunOptions::default()).unwrap();
    assert_eq!(r.stopped_because.name(), "prey-found");
    let t = r.first_grasp_s.unwrap();
    assert!((r.duration_s - t).abs() < 1e-9);
    assert_eq!(r.events()[0].kind, EventKind::Exit);
    assert_eq!(r.events()[0].time_s(), 0.0);
}

#[test]
fn pool_robots_keep_their_traits_across_runs_and_presets() {
    let a = run(&config(&[]), 5, RunOptions { timeseries: false, ..RunOptions::default() }).unwrap();
    let b = run(
        &Loaded::preset("thesis-control", &[]).unwrap().config,
        5,
        RunOptions { timeseries: false, ..RunOptions::default() },
    )
    .unwrap();
    let c = run(&config(&["colony.members=[4,3,2,1]"]), 5, RunOptions { timeseries: false, ..RunOptions::default() })
        .unwrap();
    for i in 0..4 {
        assert_eq!(a.robots[i].traits, b.robots[i].traits);
        assert_eq!(a.robots[i].traits, c.robots[3 - i].traits);
        assert_eq!(a.robots[i].name, c.robots[3 - i].name);
    }
}

#[test]
fn the_activity_counts_are_consistent_and_grow_with_crowding() {
    let at = |robots: u32| {
        let l = Loaded::preset("thesis-control", &[format!("colony.robots={robots}")]).unwrap();
        let r = run(&l.config, 2, RunOptions { timeseries: false, ..RunOptions::default() }).unwrap();
        let a = r.activity;
        assert!(a.blocked + a.circling <= a.active && a.active <= r.robot_cycles, "{a:?}");
        // Control robots leave at the first draw: nearly always active.
        assert!(a.active as f64 > 0.9 * r.robot_cycles as f64, "{a:?} of {}", r.robot_cycles);
        a.blocked as f64 / a.active as f64
    };
    let (few, many) = (at(2), at(24));
    assert!(few > 0.0 && many > 2.0 * few, "blocked share {few} with 2 robots, {many} with 24");
}

#[test]
fn a_run_whose_logs_outgrow_the_limit_stops_with_an_error() {
    let c = config(&["run.duration=600"]);
    let options = RunOptions { timeseries: false, max_logged_events: 10, ..RunOptions::default() };
    let e = run(&c, 1, options).unwrap_err();
    assert!(e.to_string().contains("more than a run may keep"), "{e}");
    let r = run(&c, 1, RunOptions { timeseries: false, ..RunOptions::default() }).unwrap();
    assert!(r.events().len() > 10, "the same run within the default limit logs more than 10 events");
}

#[test]
fn pools_of_hundreds_of_the_default_robots_calibrate_despite_noise_clipped_at_the_scale() {
    // Among hundreds of robots drawn from the default traits, some read a few dark
    // samples at 0: noise, not saturation, and the colony runs (as `preyswarm bench` does).
    let base = Loaded::preset("thesis-efficiency", &[]).unwrap().config;
    for robots in [100, 400] {
        let mut c = preyswarm_sim::bench::at_thesis_density(&base, robots);
        c.run.duration = 2.0;
        let c = Checked::new(c, "bench").unwrap();
        let r = run(&c, 1, RunOptions { timeseries: false, ..RunOptions::default() }).unwrap();
        assert_eq!(r.robots.len(), robots as usize);
    }
    // A back sensor saturated in the nest pose still fails, naming the robot and the key.
    let bright = config(&["traits.back_gain={ dist = \"uniform\", min = 1.3, max = 1.35 }"]);
    let e = run(&bright, 1, RunOptions::default()).unwrap_err().to_string();
    assert!(e.contains("Mind1") && e.contains("saturated") && e.contains("traits.back_gain"), "{e}");
}

/// An argos robot that has just come back to rest after a give-up, its broadcast pending.
fn back_from_a_give_up() -> preyswarm_robot::Controller {
    use preyswarm_robot::{Controller, ControllerParams, LeavingParams, Readings, RuleKind, Thresholds};
    let thresholds = Thresholds { b_t: 60, p_t: 500, n_t: 700, front_sd: 2.0, back_sd: 2.0 };
    let leaving = LeavingParams { rule: RuleKind::Argos, give_up_p: 0.0, ..LeavingParams::default() };
    let mut c = Controller::new(ControllerParams::default(), thresholds, leaving.build(), 3);
    c.start_searching();
    let open = Readings { front: 800, back: 200, front_bumper: false };
    while c.state() == State::Search {
        c.step(&open);
    }
    c.step(&Readings { back: 700, ..open });
    assert_eq!(c.state(), State::Rest);
    c
}

#[test]
fn a_broadcast_reaches_the_resting_nest_mates_in_range_unless_it_is_lost() {
    use preyswarm_sim::broadcast::deliver;
    use preyswarm_world::rng::{Stream, stream};
    let heard = |loss: f64| {
        let cfg = config(&["leaving.rule=argos", "broadcast.range=0.35", &format!("broadcast.loss={loss}")]);
        // Robot 1 is 0.3 m from the sender, robot 2 0.4 m: only robot 1 is in range.
        let poses = [(Vec2::new(0.0, 0.0), 0.0), (Vec2::new(0.3, 0.0), 0.0), (Vec2::new(-0.4, 0.0), 0.0)];
        let mut sim = staged(&cfg, &poses, &[]);
        sim.controllers[0] = back_from_a_give_up();
        let mut rng = stream(1, Stream::Broadcast, 0);
        deliver(&cfg.broadcast, &sim.world, &mut sim.controllers, &mut rng);
        assert!(sim.controllers[0].take_broadcast().is_none(), "a broadcast is delivered once");
        let got = |i: usize| sim.controllers[i].log().iter().filter(|e| e.kind == EventKind::HeardFailure).count();
        (got(0), got(1), got(2))
    };
    assert_eq!(heard(0.0), (0, 1, 0));
    assert_eq!(heard(1.0), (0, 0, 0));
}

#[test]
fn argos_runs_deliver_broadcasts_and_replay_the_same_on_any_repeat() {
    let cfg = config(&["leaving.rule=argos", "run.duration=1200"]);
    let a = run(&cfg, 11, RunOptions::default()).unwrap();
    let b = run(&cfg, 11, RunOptions::default()).unwrap();
    let logs = |r: &preyswarm_sim::RunResult| r.robots.iter().map(|x| x.log.clone()).collect::<Vec<_>>();
    assert_eq!(logs(&a), logs(&b));
    // Somebody heard somebody, and every heard cue was logged at rest.
    let heard = a.count(EventKind::HeardSuccess) + a.count(EventKind::HeardFailure);
    assert!(heard > 0, "no broadcast heard in 1200 s of four robots sharing a nest");
    // Under VDR nothing of the kind is logged, and the run is the thesis's.
    let vdr = run(&config(&["run.duration=1200"]), 11, RunOptions::default()).unwrap();
    assert_eq!(
        vdr.count(EventKind::HeardSuccess) + vdr.count(EventKind::HeardFailure) + vdr.count(EventKind::Collision),
        0
    );
}

#[test]
fn every_rule_s_p_l_replays_from_the_log_that_reached_the_base() {
    use preyswarm_robot::RuleKind;
    use preyswarm_robot::leaving::replay;
    for rule in RuleKind::ALL {
        let cfg = config(&[&format!("leaving.rule=\"{}\"", rule.name()), "run.duration=1500"]);
        let r = run(&cfg, 5, RunOptions::default()).unwrap();
        for robot in &r.robots {
            let (Some(log), Some(h)) = (&robot.log, &robot.header) else { continue };
            assert_eq!(h.rule, rule);
            let replayed = replay(h.leaving().build(), log, h.t_l_cycles).last().unwrap().1;
            // The header carries the constants as f32: the replay is the robot's own to that.
            assert!(
                (replayed - robot.final_p_leave).abs() < 1e-6 * robot.final_p_leave.max(1e-3),
                "{rule:?} {}: replayed {replayed}, the robot's {}",
                robot.name,
                robot.final_p_leave
            );
        }
    }
}

#[test]
fn each_robots_record_carries_its_own_traits_and_distance_driven() {
    // 40 robots, so that a record given another robot's body would show.
    let c = config(&["colony.robots=40", "run.duration=300.0"]);
    let r = run(&c, 7, RunOptions { timeseries: false, ..RunOptions::default() }).unwrap();
    let mut sim = Sim::new(&c, 7).unwrap();
    for _ in 0..3000 {
        sim.step();
    }
    let distances: Vec<f64> = (0..40).map(|i| sim.world.robot(i).distance).collect();
    assert!(distances.iter().any(|&d| d != distances[0]), "the robots drove different distances");
    for (i, rec) in r.robots.iter().enumerate() {
        assert_eq!(rec.traits, c.traits.draw(c.colony.pool_seed, rec.pool_id), "{}", rec.name);
        assert_eq!(rec.distance_m, distances[i], "{}", rec.name);
    }
}
