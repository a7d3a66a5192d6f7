//! The control program's states, transitions, behaviours and timings, driven by synthetic
//! readings exactly as a robot's sensors would deliver them.

use preyswarm_robot::controller::Behaviour;
use preyswarm_robot::leaving::{LeavingParams, LeavingRule, RuleKind};
use preyswarm_robot::{
    BUMPER_READING, Command, Controller, ControllerParams, EventKind, GripperMotor, Readings, State, Thresholds,
};

const T: Thresholds = Thresholds { b_t: 60, p_t: 500, n_t: 700, front_sd: 2.0, back_sd: 2.0 };
/// White floor far from any prey; back light of a robot far from the nest.
const OPEN: Readings = Readings { front: 800, back: 200, front_bumper: false };
const PREY_TOUCHING: Readings = Readings { front: 40, back: 200, front_bumper: true };
const PREY_HELD: Readings = Readings { front: 40, back: 200, front_bumper: false };

fn robot(rule: RuleKind, constant_p: f64) -> Controller {
    let leaving = LeavingParams { rule, constant_p, ..LeavingParams::default() };
    Controller::new(ControllerParams::default(), T, leaving.build(), 7)
}

fn searching() -> Controller {
    let mut c = robot(RuleKind::Vdr, 1.0);
    c.start_searching();
    c
}

fn run(c: &mut Controller, r: Readings, n: usize) -> Vec<Command> {
    (0..n).map(|_| c.step(&r)).collect()
}

#[test]
fn constant_probability_one_leaves_after_the_first_one_second_draw() {
    let mut c = robot(RuleKind::Constant, 1.0);
    assert_eq!(c.state(), State::Rest);
    let cmds = run(&mut c, OPEN, 9);
    assert!(cmds.iter().all(|&m| m == Command::STOP));
    assert_eq!(c.state(), State::Rest);
    c.step(&OPEN);
    assert_eq!(c.state(), State::Search);
    assert_eq!(c.log().len(), 1);
    assert_eq!(c.log()[0].kind, EventKind::Exit);
    assert!((c.log()[0].time_s() - 1.0).abs() < 1e-9);
}

#[test]
fn mean_rest_time_under_a_constant_probability_is_its_inverse() {
    // P = 0.1: the rest time is geometric on whole seconds with mean 1/P = 10 s and
    // sd sqrt(1-P)/P ≈ 9.49 s; over 2000 rests the mean's sd is ≈ 0.21 s.
    let mut total = 0.0;
    let trials = 2000;
    for seed in 0..trials {
        let leaving = LeavingParams { rule: RuleKind::Constant, constant_p: 0.1, ..LeavingParams::default() };
        let mut c = Controller::new(ControllerParams::default(), T, leaving.build(), seed);
        while c.state() == State::Rest {
            c.step(&OPEN);
        }
        total += c.time_s();
    }
    let mean = total / trials as f64;
    assert!((mean - 10.0).abs() < 0.8, "mean rest {mean}");
}

#[test]
fn a_search_that_finds_nothing_times_out_after_t_l_updates_p_l_and_returns_to_rest_in_the_nest() {
    let mut c = searching();
    let p0 = c.leaving_probability();
    // T_L = 228 s = 2280 cycles: timeout holds once more than that has passed.
    run(&mut c, OPEN, 2280);
    assert_eq!(c.state(), State::Search);
    c.step(&OPEN);
    assert_eq!(c.state(), State::GiveUp);
    let last = *c.log().last().unwrap();
    assert_eq!(last.kind, EventKind::Timeout);
    assert_eq!(last.cycle, 2281);
    assert!((c.leaving_probability() - (p0 - 0.005)).abs() < 1e-12);
    // GiveUp searches the nest, driving backwards at some point, until in_nest.
    let cmds = run(&mut c, OPEN, 200);
    assert!(cmds.iter().all(|m| m.gripper == GripperMotor::Off));
    assert_eq!(c.behaviour(), Behaviour::SearchNest);
    c.step(&Readings { back: 700, ..OPEN });
    assert_eq!(c.state(), State::Rest);
}

#[test]
fn front_bumper_during_explore_backs_off_500_ms_then_turns_500_ms() {
    let mut c = searching();
    run(&mut c, OPEN, 5);
    let bump = Readings { front_bumper: true, ..OPEN };
    let first = c.step(&bump);
    assert_eq!(first, Command::BACKWARD);
    assert_eq!(c.behaviour(), Behaviour::AvoidObstacle);
    // The bumper is released as soon as the robot backs away; the sequence goes on.
    let rest = run(&mut c, OPEN, 9);
    assert!(rest[..4].iter().all(|&m| m == Command::BACKWARD));
    let turn = rest[4];
    assert!(turn == Command::TURN_LEFT || turn == Command::TURN_RIGHT);
    assert!(rest[4..].iter().all(|&m| m == turn));
    assert_eq!(c.behaviour(), Behaviour::AvoidObstacle);
    c.step(&OPEN);
    assert_ne!(c.behaviour(), Behaviour::AvoidObstacle);
}

#[test]
fn back_bumper_drives_forward_500_ms_and_both_bumpers_stop() {
    let mut c = searching();
    let back = Readings { front: BUMPER_READING, ..OPEN };
    assert_eq!(c.step(&back), Command::FORWARD);
    let rest = run(&mut c, OPEN, 4);
    assert!(rest.iter().all(|&m| m == Command::FORWARD));
    c.step(&OPEN);
    assert_ne!(c.behaviour(), Behaviour::AvoidObstacle);
    let both = Readings { front: BUMPER_READING, front_bumper: true, ..OPEN };
    assert_eq!(c.step(&both), Command::STOP);
    assert_eq!(c.behaviour(), Behaviour::AvoidObstacle);
}

#[test]
fn a_robot_wedged_between_two_obstacles_stops_500_ms_then_turns_free() {
    let mut c = searching();
    let both = Readings { front: BUMPER_READING, front_bumper: true, ..OPEN };
    let cmds = run(&mut c, both, 11);
    assert!(cmds[..5].iter().all(|&m| m == Command::STOP), "{cmds:?}");
    let turn = cmds[5];
    assert!(turn == Command::TURN_LEFT || turn == Command::TURN_RIGHT, "{turn:?}");
    assert!(cmds[5..10].iter().all(|&m| m == turn), "the turn lasts 500 ms even while both stay pressed");
    // With the plain rule, it stops for as long as both are pressed.
    let params = ControllerParams { wedged_turn: false, ..ControllerParams::default() };
    let mut c = Controller::new(params, T, LeavingParams::default().build(), 1);
    c.start_searching();
    assert!(run(&mut c, both, 100).iter().all(|&m| m == Command::STOP));
}

#[test]
fn the_random_turn_after_a_front_bump_goes_both_ways() {
    let mut lefts = 0;
    for seed in 0..200 {
        let mut c = Controller::new(ControllerParams::default(), T, LeavingParams::default().build(), seed);
        c.start_searching();
        c.step(&Readings { front_bumper: true, ..OPEN });
        let cmds = run(&mut c, OPEN, 5);
        if cmds[4] == Command::TURN_LEFT {
            lefts += 1;
        }
    }
    assert!((70..=130).contains(&lefts), "{lefts} left turns of 200");
}

#[test]
fn hit_prey_closes_the_gripper_for_9_s_with_priority_over_avoid_then_retrieves() {
    let mut c = searching();
    // Front bumper with a prey in the gripper: CloseGripper, not AvoidObstacle.
    let first = c.step(&PREY_TOUCHING);
    assert_eq!(c.behaviour(), Behaviour::CloseGripper);
    assert_eq!(first, Command::gripper(GripperMotor::Close));
    let cmds = run(&mut c, PREY_HELD, 89);
    assert!(cmds.iter().all(|&m| m == Command::gripper(GripperMotor::Close)));
    assert_eq!(c.state(), State::Search);
    assert!(c.gripper_closed());
    c.step(&PREY_HELD);
    assert_eq!(c.state(), State::Retrieve);
    assert_eq!(c.behaviour(), Behaviour::SearchNest);
}

#[test]
fn a_failed_grasp_opens_the_gripper_again_for_9_s() {
    let mut c = searching();
    c.step(&PREY_TOUCHING);
    run(&mut c, OPEN, 89); // the prey slipped away while closing
    assert!(c.gripper_closed());
    let cmds = run(&mut c, OPEN, 90);
    assert!(cmds.iter().all(|&m| m == Command::gripper(GripperMotor::Open)));
    assert_eq!(c.state(), State::Search);
    assert!(!c.gripper_closed());
    c.step(&OPEN);
    assert_ne!(c.behaviour(), Behaviour::OpenGripper);
}

fn retrieving() -> Controller {
    let mut c = searching();
    c.step(&PREY_TOUCHING);
    run(&mut c, PREY_HELD, 90);
    assert_eq!(c.state(), State::Retrieve);
    c
}

#[test]
fn a_prey_lost_while_pulling_sends_the_robot_back_to_search_with_its_timer_running() {
    let mut c = retrieving();
    // One noisy reading above B_T is not a loss.
    c.step(&OPEN);
    c.step(&PREY_HELD);
    assert_eq!(c.state(), State::Retrieve);
    // Three in a row are.
    run(&mut c, OPEN, 3);
    assert_eq!(c.state(), State::Search);
    // The timer started at the exit: the timeout still comes 2280 cycles after it.
    let exit = c.log()[0].cycle;
    while c.state() == State::Search {
        c.step(&OPEN);
    }
    assert_eq!(c.log().last().unwrap().kind, EventKind::Timeout);
    assert_eq!(c.log().last().unwrap().cycle, exit + 2281);
}

#[test]
fn the_back_bumper_while_pulling_is_not_mistaken_for_a_lost_prey() {
    let mut c = retrieving();
    let pressed = Readings { front: BUMPER_READING, ..PREY_HELD };
    let cmds = run(&mut c, pressed, 6);
    assert_eq!(c.state(), State::Retrieve);
    assert_eq!(cmds[0], Command::FORWARD);
}

#[test]
fn search_nest_turns_to_the_brightest_bearing_then_drives_backwards() {
    let mut c = retrieving();
    // A back reading that rises to a peak as the robot turns, then falls.
    let profile = [300u16, 320, 350, 380, 400, 390, 370, 350, 330];
    let mut cmds = Vec::new();
    for &b in &profile {
        cmds.push(c.step(&Readings { back: b, ..PREY_HELD }));
    }
    let turning = cmds[0];
    assert!(turning == Command::TURN_LEFT || turning == Command::TURN_RIGHT);
    let first_back = cmds.iter().position(|&m| m == Command::BACKWARD).expect("drives back after the peak");
    assert!(cmds[..first_back].iter().all(|&m| m == turning));
    // While the reading keeps rising it keeps backing up; a fall restarts the scan.
    for b in [340u16, 360, 380, 400, 420] {
        assert_eq!(c.step(&Readings { back: b, ..PREY_HELD }), Command::BACKWARD);
    }
    let mut restarted = false;
    for _ in 0..3 {
        if c.step(&Readings { back: 380, ..PREY_HELD }) != Command::BACKWARD {
            restarted = true;
        }
    }
    assert!(restarted);
}

#[test]
fn deposit_turns_clockwise_8_75_s_opens_9_s_reorients_and_logs_a_retrieval() {
    let mut c = retrieving();
    let p0 = c.leaving_probability();
    let nest = Readings { back: 750, ..PREY_HELD };
    c.step(&nest);
    assert_eq!(c.state(), State::Deposit);
    assert_eq!(c.behaviour(), Behaviour::LeavePrey);
    // 8.75 s rounds to 88 cycles of clockwise turning (the first was in the step above).
    let cmds = run(&mut c, nest, 87);
    assert!(cmds.iter().all(|&m| m == Command::TURN_RIGHT));
    let open = Readings { back: 750, ..OPEN };
    let cmds = run(&mut c, open, 90);
    assert!(cmds.iter().all(|&m| m == Command::gripper(GripperMotor::Open)));
    assert!(!c.gripper_closed());
    assert_eq!(c.state(), State::Deposit);
    // SearchNest re-orients: a scan whose reading rises and falls, in the nest.
    for b in [600u16, 650, 700, 750, 800, 790, 770, 760, 760] {
        c.step(&Readings { back: b, ..OPEN });
        if c.state() == State::Rest {
            break;
        }
    }
    assert_eq!(c.state(), State::Rest);
    assert_eq!(c.log().last().unwrap().kind, EventKind::Retrieval);
    assert!((c.leaving_probability() - (p0 + 0.005)).abs() < 1e-12);
}

#[test]
fn prey_near_while_going_straight_heads_for_it_and_losing_it_searches_near() {
    let mut c = searching();
    // Let the initial random turn finish.
    while c.behaviour() != Behaviour::RandomWalkStraight {
        c.step(&OPEN);
        assert_eq!(c.state(), State::Search);
    }
    let near = Readings { front: 450, ..OPEN };
    assert_eq!(c.step(&near), Command::FORWARD);
    assert_eq!(c.behaviour(), Behaviour::GotoPrey);
    run(&mut c, OPEN, 2);
    assert_eq!(c.behaviour(), Behaviour::GotoPrey);
    let m = c.step(&OPEN);
    assert_eq!(c.behaviour(), Behaviour::SearchNear);
    assert!(m == Command::TURN_LEFT || m == Command::TURN_RIGHT);
}

#[test]
fn search_near_turns_for_10_s_then_returns_to_the_random_walk() {
    // Switch at the first straight cycle.
    let params = ControllerParams { switch_distance: 1e-9, ..ControllerParams::default() };
    let mut c = Controller::new(params, T, LeavingParams::default().build(), 3);
    c.start_searching();
    while c.behaviour() != Behaviour::SearchNear {
        c.step(&OPEN);
    }
    let mut n = 1;
    while c.step(&OPEN) != Command::FORWARD && c.behaviour() == Behaviour::SearchNear {
        n += 1;
    }
    assert_eq!(n, 100);
    assert_eq!(c.behaviour(), Behaviour::RandomWalkTurn);
}

#[test]
fn the_switch_probability_gives_three_quarters_of_the_diameter_on_average() {
    let p = ControllerParams::default();
    // 0.12 m/s × 0.1 s / 1.8 m.
    assert!((p.switch_probability() - 0.012 / 1.8).abs() < 1e-15);
    // Expected straight cycles 1/p, times 1.2 cm per cycle = 1.8 m.
    assert!((0.012 / p.switch_probability() - 1.8).abs() < 1e-9);
}

#[test]
fn random_walk_turns_last_between_one_and_three_seconds() {
    let mut seen = std::collections::BTreeSet::new();
    for seed in 0..300 {
        let mut c = Controller::new(ControllerParams::default(), T, LeavingParams::default().build(), seed);
        c.start_searching();
        let mut n = 0;
        while {
            c.step(&OPEN);
            c.behaviour() == Behaviour::RandomWalkTurn
        } {
            n += 1;
        }
        seen.insert(n);
    }
    assert_eq!(*seen.first().unwrap(), 10);
    assert_eq!(*seen.last().unwrap(), 30);
}

#[test]
fn same_seed_same_commands() {
    let mut a = searching();
    let mut b = searching();
    for i in 0..5000u32 {
        let r = Readings { front: 300 + (i * 37 % 600) as u16, back: (i * 13 % 900) as u16, front_bumper: i % 97 == 0 };
        assert_eq!(a.step(&r), b.step(&r));
    }
    assert_eq!(a.log(), b.log());
}

const IN_NEST: Readings = Readings { back: 700, ..OPEN };

fn under(leaving: LeavingParams, seed: u64) -> Controller {
    Controller::new(ControllerParams::default(), T, leaving.build(), seed)
}

#[test]
fn a_time_threshold_robot_leaves_exactly_after_resting_t_r_and_t_r_adapts_after_a_give_up() {
    let leaving =
        LeavingParams { rule: RuleKind::TimeThresholdAdaptive, rest_threshold: 30.0, ..LeavingParams::default() };
    let mut c = under(leaving, 5);
    run(&mut c, IN_NEST, 299);
    assert_eq!(c.state(), State::Rest);
    c.step(&IN_NEST);
    assert_eq!(c.state(), State::Search);
    assert_eq!(c.log()[0], preyswarm_robot::Event { cycle: 300, kind: EventKind::Exit });
    // It gives up after T_L (T_s), T_r grows by β = 65 s, and the next rest lasts 95 s.
    while c.state() == State::Search {
        c.step(&OPEN);
    }
    assert_eq!(c.log().last().map(|e| (e.cycle, e.kind)), Some((300 + 2281, EventKind::Timeout)));
    assert!((c.leaving_probability() - 1.0 / 95.0).abs() < 1e-12);
    c.step(&IN_NEST);
    assert_eq!(c.state(), State::Rest);
    let back = c.cycle();
    while c.state() == State::Rest {
        c.step(&IN_NEST);
    }
    // The cycle it arrived in is its first of rest: 950 cycles of rest in all.
    assert_eq!(c.cycle() - back + 1, 950);
    assert!(c.take_broadcast().is_none(), "a rule that ignores cues never broadcasts");
}

#[test]
fn an_argos_robot_logs_its_collisions_broadcasts_its_outcome_and_hears_only_at_rest() {
    let leaving = LeavingParams { rule: RuleKind::Argos, give_up_p: 0.0, ..LeavingParams::default() };
    let mut c = under(leaving, 9);
    c.start_searching();
    run(&mut c, OPEN, 5);
    let bump = Readings { front_bumper: true, ..OPEN };
    c.step(&bump);
    c.step(&bump); // still the same press: one collision
    assert_eq!(c.log().iter().filter(|e| e.kind == EventKind::Collision).count(), 1);
    assert!((c.leaving_probability() - (0.033 - 0.0005)).abs() < 1e-12);
    // Searching, it does not take in what nest-mates broadcast.
    c.hear(preyswarm_robot::leaving::Cue::HeardSuccess);
    assert!(c.log().iter().all(|e| e.kind != EventKind::HeardSuccess));
    // With G = 0 it searches until T_L, gives up, and broadcasts the give-up once back.
    while c.state() == State::Search {
        c.step(&OPEN);
    }
    assert_eq!(c.log().last().map(|e| e.kind), Some(EventKind::Timeout));
    assert!(c.take_broadcast().is_none(), "nothing is broadcast before it is back in the nest");
    c.step(&IN_NEST);
    assert_eq!(c.state(), State::Rest);
    assert_eq!(c.take_broadcast(), Some(preyswarm_robot::leaving::Cue::HeardFailure));
    assert_eq!(c.take_broadcast(), None, "once");
    // Resting, it hears: once per kind and cycle, each logged and moving P_l by δ_social.
    let before = c.leaving_probability();
    c.hear(preyswarm_robot::leaving::Cue::HeardSuccess);
    c.hear(preyswarm_robot::leaving::Cue::HeardSuccess);
    assert_eq!(c.log().iter().filter(|e| e.kind == EventKind::HeardSuccess).count(), 1);
    assert!((c.leaving_probability() - (before + 0.0025)).abs() < 1e-12);
}

/// Readings that send a robot round its states: out, a prey hit now and then, the nest.
fn wander(i: u32) -> Readings {
    let phase = i % 900;
    if phase < 300 {
        Readings { front: 450, back: 700, front_bumper: false }
    } else if phase < 310 {
        PREY_TOUCHING
    } else if phase < 600 {
        Readings { front: 300 + (i * 37 % 500) as u16, back: (i * 13 % 900) as u16, front_bumper: i.is_multiple_of(97) }
    } else {
        Readings { front: 450, back: 750, front_bumper: false }
    }
}

#[test]
fn a_full_log_keeps_a_true_prefix_ends_with_overflow_and_changes_no_command() {
    use preyswarm_robot::log::ArrayLog;
    let leaving = LeavingParams { rule: RuleKind::Constant, constant_p: 0.2, ..LeavingParams::default() };
    let big = ControllerParams::default();
    let small = ControllerParams { log_capacity: 6, ..big };
    let mut whole = Controller::new(big, T, leaving.build(), 11);
    let mut heap = Controller::new(small, T, leaving.build(), 11);
    // The firmware's buffer: 6 places asked for, 8 in the array, so 6 are used.
    let mut array: Controller<_, ArrayLog<8>> = Controller::with_buffer(small, T, leaving.build(), 11);
    for i in 0..20_000 {
        let r = wander(i);
        let c = whole.step(&r);
        assert_eq!(heap.step(&r), c, "cycle {i}: the log's size changed a command");
        assert_eq!(array.step(&r), c, "cycle {i}: the log's buffer changed a command");
    }
    let all = whole.log();
    assert!(all.len() > 10, "the run should log plenty ({} events)", all.len());
    for log in [heap.log(), array.log()] {
        assert_eq!(log.len(), 6);
        assert_eq!(&log[..5], &all[..5], "the kept records are the first five, unaltered");
        assert_eq!(log[5].kind, EventKind::Overflow);
        assert_eq!(log[5].cycle, all[5].cycle, "the overflow record stands at the first event not kept");
    }
    assert_eq!(heap.log_dropped() as usize, all.len() - 5);
    assert_eq!(array.log_dropped(), heap.log_dropped());
    assert_eq!(whole.log_dropped(), 0);
}

#[test]
fn robots_made_from_one_program_run_as_robots_made_alone() {
    // Every parameter a program works out away from its default, a small log that fills.
    let params =
        ControllerParams { t_l: 12.0, walk_turn_min: 0.3, exit_period: 2.0, log_capacity: 5, ..Default::default() };
    let leaving = LeavingParams { rule: RuleKind::Fdr, p_init: 0.4, delta: 0.05, ..LeavingParams::default() };
    let program = preyswarm_robot::Program::new(&params, leaving.build());
    // Readings that send a robot out, bump it, show it prey and bring it home.
    let readings = [OPEN, PREY_TOUCHING, PREY_HELD, Readings { front: 800, back: 900, front_bumper: false }];
    for seed in [1, 2, 3] {
        let mut alone = Controller::new(params, T, leaving.build(), seed);
        let mut made = program.robot(T, seed);
        for k in 0..20_000usize {
            let r = readings[(k / 37 + k / 101) % readings.len()];
            assert_eq!(alone.step(&r), made.step(&r), "seed {seed}, cycle {k}");
        }
        assert_eq!(alone.log(), made.log());
        assert_eq!(alone.rule().probability(), made.rule().probability());
        assert!(alone.log().len() == 5, "the log filled: {:?}", alone.log());
    }
}
