//! The world's mechanics: prey placement, kinematics and contacts, the gripper, sensors.

use preyswarm_robot::{BUMPER_READING, CalibrationSamples, Command, GripperMotor, Readings, Thresholds};
use preyswarm_world::prey::sample_annulus;
use preyswarm_world::rng::{Stream, stream};
use preyswarm_world::world::{calibration_samples, calibration_samples_into};
use preyswarm_world::{PreyArrival, PreySchedule, Traits, Vec2, World, WorldParams};
use rand::RngExt;
use statrs::distribution::{ChiSquared, ContinuousCDF};

fn chi_square_p(counts: &[u64]) -> f64 {
    let n: u64 = counts.iter().sum();
    let e = n as f64 / counts.len() as f64;
    let stat: f64 = counts.iter().map(|&o| (o as f64 - e).powi(2) / e).sum();
    1.0 - ChiSquared::new((counts.len() - 1) as f64).unwrap().cdf(stat)
}

#[test]
fn prey_appear_area_uniformly_in_the_annulus() {
    let p = WorldParams::default().prey;
    let mut rng = stream(42, Stream::Prey, 0);
    let (a, b) = (p.inner_radius, p.outer_radius);
    let n = 20_000;
    let mut radial = [0u64; 20];
    let mut angular = [0u64; 16];
    for _ in 0..n {
        let q = sample_annulus(&mut rng, a, b);
        let r = q.norm();
        assert!(r >= a - 1e-12 && r <= b + 1e-12);
        // Area-uniform ⇔ r² uniform on [a², b²]: equal-area rings get equal counts.
        let u = (r * r - a * a) / (b * b - a * a);
        radial[((u * 20.0) as usize).min(19)] += 1;
        let t = q.y.atan2(q.x).rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
        angular[((t * 16.0) as usize).min(15)] += 1;
    }
    let (pr, pa) = (chi_square_p(&radial), chi_square_p(&angular));
    assert!(pr > 0.01 && pa > 0.01, "chi-square p-values: radial {pr}, angular {pa}");
    // A sampler uniform in r (not in area) puts too many prey near the inner edge: the
    // same test must reject it.
    let mut biased = [0u64; 20];
    for _ in 0..n {
        let r = a + (b - a) * rng.random::<f64>();
        let u = (r * r - a * a) / (b * b - a * a);
        biased[((u * 20.0) as usize).min(19)] += 1;
    }
    assert!(chi_square_p(&biased) < 1e-6);
}

#[test]
fn the_schedule_has_the_expected_rate_and_is_a_function_of_the_seed() {
    let mut p = WorldParams::default().prey;
    p.rate = 0.006;
    let s = PreySchedule::generate(&p, 1_000_000, 3);
    // 6000 expected; sd ≈ 77.
    let n = s.arrivals.len() as f64;
    assert!((n - 6000.0).abs() < 5.0 * 77.0, "{n} prey");
    assert!(s.arrivals.windows(2).all(|w| w[0].second <= w[1].second));
    assert_eq!(s, PreySchedule::generate(&p, 1_000_000, 3));
    assert_ne!(s, PreySchedule::generate(&p, 1_000_000, 4));
    p.initial = 8;
    p.rate = 0.0;
    let s = PreySchedule::generate(&p, 2400, 3);
    assert_eq!(s.arrivals.len(), 8);
    assert!(s.arrivals.iter().all(|a| a.second == 0));
}

fn world_with(robots: &[(Vec2, f64)], prey: &[Vec2]) -> World {
    let bodies: Vec<_> = robots.iter().map(|&(p, h)| (Traits::NOMINAL, p, h)).collect();
    let schedule = PreySchedule { arrivals: prey.iter().map(|&pos| PreyArrival { second: 0, pos }).collect() };
    World::new(WorldParams::default(), &bodies, schedule, 1)
}

#[test]
fn crowding_counts_the_other_robots_within_the_front_sensors_reach() {
    let p = WorldParams::default();
    let reach = p.front_sensor.range + p.body.radius;
    // Three in a row 0.2 m apart (the ends 0.4 m apart, within reach), one just within
    // reach of the third, one far off: 2, 2, 3, 1 and 0 others within reach.
    let x = [-0.6, -0.4, -0.2, -0.2 + reach - 0.005, 0.9];
    let w = world_with(&x.map(|x| (Vec2::new(x, 0.1), 0.0)), &[]);
    assert!(reach > 0.4 && reach < 0.6, "{reach}");
    assert!((w.crowding() - 8.0 / 5.0).abs() < 1e-12, "{}", w.crowding());
    assert_eq!(world_with(&[], &[]).crowding(), 0.0);
}

/// Fails if two of the discs of radius `r` at `bodies` overlap.
fn assert_apart(bodies: &[Vec2], r: f64, step: usize) {
    for (i, a) in bodies.iter().enumerate() {
        for b in &bodies[i + 1..] {
            assert!((*a - *b).norm() >= 2.0 * r - 1e-9, "robots overlap at step {step}: {}", (*a - *b).norm());
        }
    }
}

#[test]
fn robots_never_leave_the_arena_nor_interpenetrate_under_random_commands() {
    let p = WorldParams::default();
    let n = 40;
    let poses = preyswarm_world::world::nest_poses(&p, n, 0.2, 1.0).unwrap();
    let prey: Vec<Vec2> = (0..12).map(|k| Vec2::from_angle(k as f64 * 0.52) * 0.8).collect();
    let mut w = world_with(&poses, &prey);
    let mut rng = stream(9, Stream::World, 77);
    let mut cmds = vec![Command::STOP; n];
    let mut readings = vec![Readings::default(); n];
    let (r, pr, big) = (p.body.radius, p.prey.radius, p.arena.radius);
    for step in 0..6000 {
        if step % 7 == 0 {
            for c in cmds.iter_mut() {
                *c = match rng.random_range(0..6) {
                    0 => Command::FORWARD,
                    1 => Command::BACKWARD,
                    2 => Command::TURN_LEFT,
                    3 => Command::TURN_RIGHT,
                    4 => Command::gripper(GripperMotor::Close),
                    _ => Command::gripper(GripperMotor::Open),
                };
            }
        }
        w.step(&cmds);
        w.sense(&mut readings);
        let bodies: Vec<Vec2> = (0..n).map(|i| w.robot(i).pos).collect();
        assert_apart(&bodies, r, step);
        for (i, a) in bodies.iter().enumerate() {
            assert!(a.norm() <= big - r + 1e-9, "robot {i} left the arena at step {step}");
            for q in w.prey().filter(|q| q.holders == 0) {
                assert!((*a - q.pos).norm() >= r + pr - 1e-9, "robot {i} overlaps a free prey at step {step}");
            }
        }
    }
    // The robots did move about.
    assert!((0..n).map(|i| w.robot(i).distance).sum::<f64>() > 20.0);
}

#[test]
fn contacts_press_the_bumper_on_the_side_they_touch() {
    // Facing the wall from 5 cm away: driving forward ends on the front whisker.
    let p = WorldParams::default();
    let x = p.arena.radius - p.body.radius - 0.05;
    let mut w = world_with(&[(Vec2::new(x, 0.0), 0.0)], &[]);
    let mut out = [Readings::default()];
    for _ in 0..10 {
        w.step(&[Command::FORWARD]);
    }
    w.sense(&mut out);
    assert!(w.robot(0).front_bumper && !w.robot(0).back_bumper);
    assert!(out[0].front_bumper && out[0].front < BUMPER_READING);
    // Backing away releases it.
    w.step(&[Command::BACKWARD]);
    w.sense(&mut out);
    assert!(!out[0].front_bumper);
    // Two robots back to back: reversing presses the back lever, which the front input
    // reports at its maximum.
    let mut w = world_with(&[(Vec2::new(0.7, 0.0), 0.0), (Vec2::new(0.7 - 0.2, 0.0), 0.0)], &[]);
    for _ in 0..5 {
        w.step(&[Command::BACKWARD, Command::STOP]);
    }
    let mut out = [Readings::default(); 2];
    w.sense(&mut out);
    assert!(w.robot(0).back_bumper);
    assert_eq!(out[0].front, BUMPER_READING);
    assert!(w.robot(1).front_bumper, "the robot that was backed into feels it in front");
    assert!((w.robot(0).pos - w.robot(1).pos).norm() >= 0.18 - 1e-9);
}

#[test]
fn a_robot_meeting_the_wall_at_a_glancing_angle_skids_along_it_but_head_on_it_stops() {
    let p = WorldParams::default();
    let limit = p.arena.radius - p.body.radius;
    let x = limit - 0.02;
    // Head on (facing east at (x, 0)): it reaches the wall and stays there.
    let mut w = world_with(&[(Vec2::new(x, 0.0), 0.0)], &[]);
    for _ in 0..50 {
        w.step(&[Command::FORWARD]);
    }
    let head_on = w.robot(0).pos;
    assert!(head_on.y.abs() < 1e-9 && (head_on.norm() - limit).abs() < 1e-3, "{head_on:?}");
    // At 30° to the wall's normal, the push along the wall carries it on around the arena.
    let mut w = world_with(&[(Vec2::new(x, 0.0), std::f64::consts::FRAC_PI_6)], &[]);
    for _ in 0..50 {
        w.step(&[Command::FORWARD]);
    }
    let v = w.robot(0);
    assert!(v.pos.norm() <= limit + 1e-9, "never through the wall");
    assert!(v.pos.norm() > limit - 0.01, "it stays against the wall: {:?}", v.pos);
    // 5 s at full speed, half of it (sin 30°) along the wall: about 0.3 m, well beyond
    // the 0.02 m it had to go to touch.
    assert!(v.pos.y > 0.15, "it skidded along the wall: {:?}", v.pos);
    assert!(v.front_bumper, "the wall still presses the whisker");
}

/// A robot at (0.7, 0) facing east with a prey just in front of its gripper.
fn robot_and_prey(gap: f64, lateral: f64) -> World {
    let p = WorldParams::default();
    let prey = Vec2::new(0.7 + p.body.radius + p.prey.radius + gap, lateral);
    world_with(&[(Vec2::new(0.7, 0.0), 0.0)], &[prey])
}

#[test]
fn the_gripper_takes_9_s_to_close_and_holds_a_prey_between_its_jaws() {
    let mut w = robot_and_prey(0.01, 0.0);
    for _ in 0..89 {
        w.step(&[Command::gripper(GripperMotor::Close)]);
    }
    assert!(!w.robot(0).holding);
    w.step(&[Command::gripper(GripperMotor::Close)]);
    assert!(w.robot(0).holding);
    assert_eq!(w.first_grasp_s(), Some(9.0));
    // Pulled backwards, the prey follows.
    let before = w.prey().next().unwrap().pos;
    for _ in 0..20 {
        w.step(&[Command::BACKWARD]);
    }
    let after = w.prey().next().unwrap().pos;
    assert!(before.x - after.x > 0.2, "prey moved from {before:?} to {after:?}");
    // Opening lets go where it is; outside the nest it stays in the arena.
    for _ in 0..90 {
        w.step(&[Command::gripper(GripperMotor::Open)]);
    }
    assert!(!w.robot(0).holding);
    assert_eq!(w.prey_in_arena(), 1);
    assert_eq!(w.prey_retrieved(), 0);
}

#[test]
fn a_prey_off_the_gripper_axis_is_not_taken() {
    let mut w = robot_and_prey(0.0, 0.06);
    for _ in 0..90 {
        w.step(&[Command::gripper(GripperMotor::Close)]);
    }
    assert!(!w.robot(0).holding);
}

#[test]
fn a_prey_released_in_the_nest_is_retrieved_and_removed() {
    let p = WorldParams::default();
    // Robot facing the centre, prey between it and the centre, inside the nest radius.
    let x = 0.2 + p.body.radius + p.prey.radius + 0.005;
    let mut w = world_with(&[(Vec2::new(x, 0.0), std::f64::consts::PI)], &[Vec2::new(0.2, 0.0)]);
    for _ in 0..90 {
        w.step(&[Command::gripper(GripperMotor::Close)]);
    }
    assert!(w.robot(0).holding);
    for _ in 0..90 {
        w.step(&[Command::gripper(GripperMotor::Open)]);
    }
    assert_eq!(w.prey_retrieved(), 1);
    assert_eq!(w.prey_in_arena(), 0);
    // Gone from the robot's sight too: it reads what it would read alone where it stands.
    let (me, mut out) = (w.robot(0), [Readings::default()]);
    w.step_and_sense(&[Command::STOP], &mut out);
    let mut alone = world_with(&[(me.pos, me.heading)], &[]);
    let mut alone_out = [Readings::default()];
    alone.sense(&mut alone_out);
    assert_eq!(out[0].front, alone_out[0].front);
}

#[test]
fn a_prey_gripped_by_two_robots_holds_both_until_one_grip_slips() {
    let p = WorldParams::default();
    let reach = p.body.radius + p.prey.radius + 0.005;
    let prey = Vec2::new(0.0, 0.8);
    let mut w = world_with(
        &[(prey - Vec2::new(reach, 0.0), 0.0), (prey + Vec2::new(reach, 0.0), std::f64::consts::PI)],
        &[prey],
    );
    let close = Command::gripper(GripperMotor::Close);
    for _ in 0..90 {
        w.step(&[close, close]);
    }
    assert!(w.robot(0).holding && w.robot(1).holding);
    assert_eq!(w.prey().next().unwrap().holders, 2);
    // Both pull: nobody moves while both hold.
    let start = [w.robot(0).pos, w.robot(1).pos];
    let mut steps = 0;
    while w.robot(0).holding && w.robot(1).holding {
        assert_eq!([w.robot(0).pos, w.robot(1).pos], start);
        w.step(&[Command::BACKWARD, Command::BACKWARD]);
        steps += 1;
        assert!(steps < 20_000, "the contest never ended");
    }
    let winner = if w.robot(0).holding { 0 } else { 1 };
    for _ in 0..30 {
        w.step(&[Command::BACKWARD, Command::BACKWARD]);
    }
    assert_eq!(w.prey().next().unwrap().holders, 1);
    assert!(
        (w.robot(winner).pos - start[winner]).norm() > 0.2,
        "the winner pulls the prey away: {:?} {:?} {:?} {:?}",
        w.robot(0),
        w.robot(1),
        start,
        w.prey().next()
    );
    let q = w.prey().next().unwrap().pos;
    assert!((q - w.robot(winner).pos).norm() < p.body.radius + p.prey.radius + 0.02);
}

fn nominal_thresholds() -> Thresholds {
    let p = WorldParams::default();
    let [a, b, c] = calibration_samples(&p, &Traits::NOMINAL, 1, 0);
    Thresholds::calibrate(
        &CalibrationSamples { prey_in_gripper: &a, prey_ahead: &b, in_nest: &c },
        &preyswarm_robot::controller::ControllerParams::default().calibration,
    )
    .unwrap()
}

#[test]
fn calibration_samples_drawn_into_used_vectors_are_those_drawn_afresh() {
    let p = WorldParams::default();
    let n = p.calibration.samples as usize;
    // Noisy sensors, so that each robot's samples are its stream's.
    let t = Traits { front_noise: 4.0, back_noise: 6.0, ..Traits::NOMINAL };
    // Vectors left over from another robot's samples, longer and shorter than a pose's.
    let mut out = [vec![7u16; n + 5], vec![9u16; 3], Vec::new()];
    for index in 0..4 {
        calibration_samples_into(&p, &t, 11, index, &mut out);
        let fresh = calibration_samples(&p, &t, 11, index);
        assert_eq!(out, fresh, "robot {index}");
        assert!(fresh.iter().all(|v| v.len() == n));
    }
    // Each robot's stream is its own: two robots' samples differ.
    assert_ne!(calibration_samples(&p, &t, 11, 0), calibration_samples(&p, &t, 11, 1));
}

fn front_reading(robot: Vec2, heading: f64, prey: &[Vec2], others: &[Vec2]) -> u16 {
    let mut bodies = vec![(robot, heading)];
    bodies.extend(others.iter().map(|&o| (o, 0.0)));
    let mut w = world_with(&bodies, prey);
    let mut out = vec![Readings::default(); bodies.len()];
    w.sense(&mut out);
    out[0].front
}

#[test]
fn the_front_sensor_sees_prey_in_the_annulus_but_not_near_the_nest() {
    let t = nominal_thresholds();
    let r = WorldParams::default().body.radius;
    let pr = WorldParams::default().prey.radius;
    // Facing along the tangent at 0.9 m, a prey 5 cm ahead of the sensor is prey_near (the
    // P_T pose has it 7 cm ahead), one 25 cm ahead is not.
    let at = |d: f64, ahead: f64| {
        let robot = Vec2::new(d, 0.0);
        front_reading(robot, std::f64::consts::FRAC_PI_2, &[robot + Vec2::new(0.0, r + ahead + pr)], &[])
    };
    assert!(at(0.9, 0.05) <= t.p_t, "{} > P_T {}", at(0.9, 0.05), t.p_t);
    assert!(at(0.9, 0.25) > t.p_t, "{} <= P_T {}", at(0.9, 0.25), t.p_t);
    // The white floor alone is not, anywhere from the annulus to the wall.
    for d in [0.6, 0.8, 1.0, 1.1] {
        let robot = Vec2::new(d, 0.0);
        let floor = front_reading(robot, std::f64::consts::FRAC_PI_2, &[], &[]);
        assert!(floor as f64 > t.p_t as f64 + 3.0 * 7.0, "floor at {d} m reads {floor}, P_T {}", t.p_t);
    }
    // Inside 0.5 m the nest light hides even a prey 10 cm ahead.
    assert!(at(0.4, 0.10) > t.p_t, "{} <= P_T {}", at(0.4, 0.10), t.p_t);
    // A prey between the jaws reads at most B_T wherever it is.
    for d in [0.3, 0.7, 1.05] {
        assert!(at(d, 0.002) <= t.b_t);
    }
}

#[test]
fn a_nest_mate_looks_like_a_prey_only_if_it_is_dark_enough() {
    let t = nominal_thresholds();
    let r = WorldParams::default().body.radius;
    let robot = Vec2::new(0.9, 0.0);
    let reading = |darkness: f64, gap: f64| {
        let mut p = WorldParams::default();
        p.front_sensor.robot_darkness = darkness;
        let mate = robot + Vec2::new(0.0, r + gap + r);
        let mut w = world_with_params(p, &[(robot, std::f64::consts::FRAC_PI_2), (mate, 0.0)], &[]);
        let mut out = vec![Readings::default(); 2];
        w.sense(&mut out);
        out[0].front
    };
    let floor = front_reading(robot, std::f64::consts::FRAC_PI_2, &[], &[]);
    // As dark as a prey, a nest-mate 5 cm ahead is prey_near.
    assert!(reading(1.0, 0.05) <= t.p_t, "a black robot 5 cm ahead reads {}, P_T {}", reading(1.0, 0.05), t.p_t);
    // Half as dark, it shades the sensor but reads as no prey, even touching.
    let touching = reading(0.5, 0.001);
    assert!(touching < floor && touching > t.p_t, "floor {floor}, touching {touching}, P_T {}", t.p_t);
    // At the calibrated darkness a nest-mate a few centimetres ahead reads as a prey, so
    // robots turn to each other and approach, as the thesis's robots did; but touching, it
    // never reads as a prey between the jaws, so they bump rather than try to grasp.
    let d = WorldParams::default().front_sensor.robot_darkness;
    assert!(reading(d, 0.05) <= t.p_t, "{} > P_T {}", reading(d, 0.05), t.p_t);
    assert!(reading(d, 0.001) > t.b_t, "{} <= B_T {}", reading(d, 0.001), t.b_t);
    // Fully dark, touching, it would read as a prey between the jaws.
    assert!(reading(1.0, 0.001) <= t.b_t && touching > t.b_t);
}

#[test]
fn the_back_sensor_is_brightest_facing_the_nest_and_reads_n_t_at_the_calibration_pose() {
    let t = nominal_thresholds();
    let p = WorldParams::default();
    let read = |pos: Vec2, heading: f64| {
        let mut w = world_with(&[(pos, heading)], &[]);
        let mut out = [Readings::default()];
        w.sense(&mut out);
        out[0].back
    };
    let d = p.calibration.nest_distance;
    assert!(read(Vec2::new(d, 0.0), 0.0) >= t.n_t);
    assert!(read(Vec2::new(d + 0.1, 0.0), 0.0) < t.n_t);
    assert!(read(Vec2::new(d, 0.0), std::f64::consts::FRAC_PI_2) < t.n_t);
    // Farther from the light, lower; facing away, lower.
    assert!(read(Vec2::new(1.0, 0.0), 0.0) < read(Vec2::new(0.7, 0.0), 0.0));
    assert!(read(Vec2::new(0.7, 0.0), std::f64::consts::PI) < read(Vec2::new(0.7, 0.0), 0.0));
}

#[test]
fn same_seed_same_world() {
    let p = WorldParams::default();
    let poses = preyswarm_world::world::nest_poses(&p, 10, 0.2, 0.4).unwrap();
    let run = || {
        let bodies: Vec<_> = poses.iter().enumerate().map(|(i, &(q, h))| (p_traits(i), q, h)).collect();
        let mut prey = p.prey.clone();
        prey.rate = 0.05;
        let mut w = World::new(p.clone(), &bodies, PreySchedule::generate(&prey, 600, 5), 5);
        let mut out = vec![Readings::default(); 10];
        let mut trace = Vec::new();
        for k in 0..3000 {
            let cmds: Vec<Command> =
                (0..10).map(|i| if (k / 40 + i) % 3 == 0 { Command::TURN_LEFT } else { Command::FORWARD }).collect();
            w.step(&cmds);
            w.sense(&mut out);
            trace.extend(out.iter().map(|r| (r.front, r.back, r.front_bumper)));
        }
        (trace, (0..10).map(|i| w.robot(i).pos).collect::<Vec<_>>())
    };
    assert_eq!(run(), run());
}

fn p_traits(i: usize) -> Traits {
    preyswarm_world::TraitDists::default().draw(11, i as u32 + 1)
}

fn world_with_params(p: WorldParams, robots: &[(Vec2, f64)], prey: &[Vec2]) -> World {
    let bodies: Vec<_> = robots.iter().map(|&(p, h)| (Traits::NOMINAL, p, h)).collect();
    let schedule = PreySchedule { arrivals: prey.iter().map(|&pos| PreyArrival { second: 0, pos }).collect() };
    World::new(p, &bodies, schedule, 1)
}

#[test]
fn a_body_running_into_a_free_prey_shoves_it_only_when_prey_can_be_shoved() {
    let mut p = WorldParams::default();
    p.body.motion_noise = 0.0;
    // A robot at (0, 0.7) facing east; a prey ahead of it, off the gripper's axis so that
    // the body, not the jaws, meets it.
    let prey = Vec2::new(0.2, 0.7 + 0.06);
    let run = |shove: f64| {
        let mut q = p.clone();
        q.prey.shove = shove;
        let mut w = world_with_params(q, &[(Vec2::new(0.0, 0.7), 0.0)], &[prey]);
        let mut pressed = false;
        for _ in 0..30 {
            w.step(&[Command::FORWARD]);
            pressed |= w.robot(0).front_bumper;
        }
        (w.prey().next().unwrap().pos, w.robot(0).pos, pressed)
    };
    // Immovable prey: the robot stops at it, bumper pressed, and the prey stays put.
    let (still, robot_still, pressed) = run(0.0);
    assert_eq!(still, prey);
    assert!(pressed);
    assert!((robot_still - still).norm() < p.body.radius + p.prey.radius + 0.002);
    // Shoved: the prey moves away from the robot along the line of contact, the bumper is
    // pressed while it pushes, and bodies never overlap.
    let (moved, robot, pressed) = run(1.0);
    let d = moved - prey;
    assert!(d.norm() > 0.05, "the prey moved by {d:?}");
    assert!(d.x > 0.0 && d.y > 0.0, "pushed away from the robot's centre line: {d:?}");
    assert!(pressed);
    assert!((robot - moved).norm() >= p.body.radius + p.prey.radius - 1e-9);
    // Half the shove, less motion.
    let (half, _, _) = run(0.5);
    assert!((half - prey).norm() < d.norm());
    // A shove presses the bumper in its own step only: a robot that stops while the prey
    // it pushed has slid out of touch feels nothing.
    let mut q = p.clone();
    q.prey.shove = 1.0;
    let mut w = world_with_params(q, &[(Vec2::new(0.0, 0.7), 0.0)], &[prey]);
    let mut out = [Readings::default()];
    let mut shoved = false;
    for _ in 0..60 {
        let before = w.prey().next().unwrap().pos;
        w.step_and_sense(&[Command::FORWARD], &mut out);
        let now = w.prey().next().unwrap().pos;
        let apart = (now - w.robot(0).pos).norm() - p.body.radius - p.prey.radius;
        if now != before && apart > 0.002 {
            shoved = true;
            assert!(w.robot(0).front_bumper && out[0].front_bumper, "pressed while it pushes");
            w.step_and_sense(&[Command::STOP], &mut out);
            assert!(!w.robot(0).front_bumper && !out[0].front_bumper, "the push is over");
            break;
        }
    }
    assert!(shoved, "the prey never slid out of touch");
}

#[test]
fn a_prey_against_the_wall_cannot_be_gripped() {
    let p = WorldParams::default();
    // Facing east at the outer edge: the prey's centre 1.12 m from the centre, beyond
    // grip_radius (1.1 m), is between the jaws but lies against the wall.
    let x = 1.12 - p.body.radius - p.prey.radius - 0.01;
    let grip = |prey_x: f64| {
        let mut w = world_with(
            &[(Vec2::new(prey_x - p.body.radius - p.prey.radius - 0.01, 0.0), 0.0)],
            &[Vec2::new(prey_x, 0.0)],
        );
        for _ in 0..90 {
            w.step(&[Command::gripper(GripperMotor::Close)]);
        }
        (w.robot(0).holding, w.first_grasp_s())
    };
    assert!(x > 0.0);
    assert_eq!(grip(1.12), (false, None));
    assert_eq!(grip(1.08), (true, Some(9.0)));
}

#[test]
fn free_prey_vanish_after_exponential_lifetimes_drawn_from_the_seed() {
    // 250 prey put down at once, 10 cm apart on rings of the annulus, one robot at rest in
    // the nest: how many are left at t.
    let mut p = WorldParams::default();
    p.prey.lifetime = 100.0;
    let mut prey: Vec<Vec2> = Vec::new();
    for ring in 0..6 {
        let r = 0.55 + 0.1 * ring as f64;
        let slots = (std::f64::consts::TAU * r / 0.1).floor() as usize;
        for k in 0..slots {
            prey.push(Vec2::from_angle(std::f64::consts::TAU * k as f64 / slots as f64) * r);
        }
    }
    prey.truncate(250);
    let schedule = PreySchedule { arrivals: prey.iter().map(|&pos| PreyArrival { second: 0, pos }).collect() };
    let mut w = World::new(p.clone(), &[(Traits::NOMINAL, Vec2::new(0.0, 0.0), 0.0)], schedule.clone(), 7);
    assert_eq!(w.prey_in_arena(), 250);
    let mut left = Vec::new();
    for step in 1..=3000 {
        w.step(&[Command::STOP]);
        if step % 500 == 0 {
            left.push(w.prey_in_arena());
        }
    }
    // Survival e^(−t/100) at 50, 100, …, 300 s, with 4 binomial sd of room.
    for (k, &n) in left.iter().enumerate() {
        let t = 50.0 * (k + 1) as f64;
        let s = (-t / 100.0f64).exp();
        let sd = (250.0 * s * (1.0 - s)).sqrt();
        assert!((n as f64 - 250.0 * s).abs() < 4.0 * sd + 1.0, "at {t} s: {n} left, expected {:.0}", 250.0 * s);
    }
    assert_eq!(w.prey_vanished() as usize + w.prey_in_arena(), 250);
    // The same seed, the same lifetimes; no lifetime, no prey vanish.
    let mut again = World::new(p.clone(), &[(Traits::NOMINAL, Vec2::new(0.0, 0.0), 0.0)], schedule.clone(), 7);
    for _ in 0..3000 {
        again.step(&[Command::STOP]);
    }
    assert_eq!(again.prey_vanished(), w.prey_vanished());
    p.prey.lifetime = 0.0;
    let mut never = World::new(p, &[(Traits::NOMINAL, Vec2::new(0.0, 0.0), 0.0)], schedule, 7);
    for _ in 0..3000 {
        never.step(&[Command::STOP]);
    }
    assert_eq!((never.prey_vanished(), never.prey_in_arena()), (0, 250));
}

#[test]
fn a_world_built_and_sensed_in_one_pass_is_the_world_built_then_sensed() {
    let p = WorldParams::default();
    let r = p.body.radius;
    // A row of robots each touching the next, facing either way, one against the wall,
    // and prey put down in front of some: bumpers pressed from the start, prey in view.
    let mut bodies: Vec<_> = (0..8)
        .map(|i| (p_traits(i), Vec2::new(-0.8 + i as f64 * (2.0 * r + 0.0005), 0.1), (i % 3) as f64 * 1.7))
        .collect();
    bodies.push((p_traits(8), Vec2::new(0.0, -(p.arena.radius - r - 0.0003)), 0.4));
    let prey = [Vec2::new(-0.7, 0.4), Vec2::new(0.1, 0.3), Vec2::new(0.5, -0.2)];
    let schedule = || PreySchedule { arrivals: prey.iter().map(|&pos| PreyArrival { second: 0, pos }).collect() };
    for threads in [1, 3] {
        let threads = preyswarm_world::Threads::new(threads).unwrap();
        let mut a = World::on_threads(p.clone(), &bodies, schedule(), 3, threads.clone());
        let mut ra = vec![Readings::default(); bodies.len()];
        a.sense(&mut ra);
        let mut rb = vec![Readings::default(); bodies.len()];
        let b = World::sensed_on_threads(p.clone(), &bodies, schedule(), 3, threads, &mut rb);
        assert_eq!(ra, rb);
        let pressed = (0..bodies.len()).filter(|&i| a.robot(i).front_bumper || a.robot(i).back_bumper).count();
        assert!(pressed >= 8 && a.prey_in_arena() == 3, "{pressed} pressed, {} prey", a.prey_in_arena());
        for i in 0..bodies.len() {
            assert_eq!(a.robot(i), b.robot(i), "robot {i}");
        }
        assert!(a.prey().eq(b.prey()), "the same prey, in the same order");
    }
}

#[test]
fn a_fused_step_and_sense_gives_what_a_step_then_a_sense_give() {
    let mut p = WorldParams::default();
    p.prey.shove = 0.5;
    let n = 40;
    let poses = preyswarm_world::world::nest_poses(&p, n, 0.2, 1.0).unwrap();
    let bodies: Vec<_> = poses.iter().enumerate().map(|(i, &(q, h))| (p_traits(i), q, h)).collect();
    let prey: Vec<Vec2> = (0..16).map(|k| Vec2::from_angle(k as f64 * 0.39) * (0.45 + 0.03 * (k % 5) as f64)).collect();
    let schedule = || PreySchedule { arrivals: prey.iter().map(|&pos| PreyArrival { second: 0, pos }).collect() };
    let (mut a, mut b) = (World::new(p.clone(), &bodies, schedule(), 3), World::new(p.clone(), &bodies, schedule(), 3));
    // Re-sorted storage every few steps, in one world only: the moves skip idle robots
    // through their slots.
    b.set_resort_every(7);
    let mut rng = stream(4, Stream::World, 5);
    let mut cmds = vec![Command::STOP; n];
    let (mut ra, mut rb) = (vec![Readings::default(); n], vec![Readings::default(); n]);
    let (mut moved, mut idle, mut pressed) = (0, 0, 0);
    for step in 0..4000 {
        if step % 9 == 0 {
            for c in cmds.iter_mut() {
                *c = match rng.random_range(0..7) {
                    0 | 1 => Command::FORWARD,
                    2 => Command::BACKWARD,
                    3 => Command::TURN_LEFT,
                    4 => Command::gripper(GripperMotor::Close),
                    5 => Command::gripper(GripperMotor::Open),
                    _ => Command::STOP,
                };
            }
        }
        idle += cmds.iter().filter(|&&c| c == Command::STOP).count();
        let before: Vec<Vec2> = a.prey().map(|q| q.pos).collect();
        a.step(&cmds);
        a.sense(&mut ra);
        b.step_and_sense(&cmds, &mut rb);
        assert_eq!(ra, rb, "readings at step {step}");
        for i in 0..n {
            assert_eq!(a.robot(i), b.robot(i), "robot {i} at step {step}");
            pressed += usize::from(a.robot(i).front_bumper || a.robot(i).back_bumper);
        }
        let after: Vec<Vec2> = a.prey().map(|q| q.pos).collect();
        assert_eq!(after, b.prey().map(|q| q.pos).collect::<Vec<_>>(), "prey at step {step}");
        moved += before.iter().zip(&after).filter(|(x, y)| x != y).count();
    }
    // The situations the fused pass must get right did arise: prey pushed or dragged about,
    // robots standing idle, bumpers pressed.
    assert!(moved > 500 && idle > 10_000 && pressed > 10_000, "{moved} prey moved, {idle} idle, {pressed} pressed");
}

/// New commands for a crowd driving about: mostly forward, some backward or turning, some
/// closing or opening the gripper, some stopped.
fn crowd_commands(rng: &mut preyswarm_world::rng::StreamRng, cmds: &mut [Command]) {
    for c in cmds {
        *c = match rng.random_range(0..8) {
            0..=2 => Command::FORWARD,
            3 => Command::BACKWARD,
            4 => Command::TURN_RIGHT,
            5 => Command::gripper(GripperMotor::Close),
            6 => Command::gripper(GripperMotor::Open),
            _ => Command::STOP,
        };
    }
}

#[test]
fn moves_read_through_runs_looked_up_in_space_order_are_the_moves_through_the_grids() {
    // A crowd of 300 in a small arena among many prey, stored in space order in both
    // worlds; one looks its moves' grid runs up in slot order, the other queries the grids.
    // Half of them are fast and drive with no noise, at the grids' speed cap: a fast robot
    // can then reach one that was binned, at the rebuild, farther away than any one step
    // plus the grids' drift, as both drive at each other.
    let mut p = WorldParams::default();
    (p.arena.radius, p.body.motion_noise, p.body.turn_rate) = (3.0, 0.0, 5.0);
    let n = 300;
    let poses = preyswarm_world::world::nest_poses(&p, n, 0.3, 2.7).unwrap();
    let traits = |i| if i % 2 == 0 { Traits { speed: 7.5, ..p_traits(i) } } else { p_traits(i) };
    let bodies: Vec<_> = poses.iter().enumerate().map(|(i, &(q, h))| (traits(i), q, h)).collect();
    let prey: Vec<Vec2> = (0..120).map(|k| Vec2::from_angle(k as f64 * 0.71) * (0.35 + 0.012 * k as f64)).collect();
    let schedule = || PreySchedule { arrivals: prey.iter().map(|&pos| PreyArrival { second: 0, pos }).collect() };
    let (mut a, mut b) = (World::new(p.clone(), &bodies, schedule(), 5), World::new(p.clone(), &bodies, schedule(), 5));
    for w in [&mut a, &mut b] {
        w.set_resort_every(11);
    }
    b.set_runs_looked_up(false);
    let mut rng = stream(6, Stream::World, 2);
    let mut cmds = vec![Command::STOP; n];
    let (mut ra, mut rb) = (vec![Readings::default(); n], vec![Readings::default(); n]);
    let (mut stopped, mut held) = (0, 0);
    for step in 0..1500 {
        if step % 7 == 0 {
            crowd_commands(&mut rng, &mut cmds);
        }
        a.step_and_sense(&cmds, &mut ra);
        b.step_and_sense(&cmds, &mut rb);
        // From the first re-sort (the first step), every step's moves read the runs in the
        // one world and never in the other.
        assert!(a.moves_read_looked_up_runs() && !b.moves_read_looked_up_runs(), "step {step}");
        assert_eq!(ra, rb, "readings at step {step}");
        for i in 0..n {
            assert_eq!(a.robot(i), b.robot(i), "robot {i} at step {step}");
            stopped += usize::from(a.robot(i).front_bumper || a.robot(i).back_bumper);
            held += usize::from(a.robot(i).holding);
        }
        assert!(a.prey().eq(b.prey()), "prey at step {step}");
    }
    // Moves were stopped by bodies and prey, and prey were carried about.
    assert!(stopped > 100_000 && held > 200, "{stopped} bumpers pressed, {held} robot-steps holding");
    // The moves query the grids themselves where the runs would not hold what they can
    // meet: with one body fast enough to reach beyond the 3×3 cells, and with the robots'
    // grid sparse (the same crowd in an arena of 30 m, with ten times as many prey spread
    // over it, whose grid stays dense).
    let mut fast = bodies.clone();
    fast[7].0.speed = 40.0;
    let mut wide = p.clone();
    wide.arena.radius = 30.0;
    let spread = PreySchedule {
        arrivals: (0..3000)
            .map(|k| PreyArrival { second: 0, pos: Vec2::from_angle(k as f64 * 2.4) * (4.0 + 0.008 * k as f64) })
            .collect(),
    };
    for (p, bodies, schedule) in [(p, fast, schedule()), (wide, bodies, spread)] {
        let mut w = World::new(p, &bodies, schedule, 5);
        w.set_resort_every(1);
        w.step_and_sense(&vec![Command::FORWARD; n], &mut ra);
        assert!(!w.moves_read_looked_up_runs());
    }
}

#[test]
fn a_robot_grid_rebuilt_every_few_steps_gives_the_moves_and_readings_of_one_rebuilt_every_step() {
    // The crowd of the test above, its fast half as fast as the robot grid's period allows
    // for the runs to hold every move: the runs looked up at a rebuild must still hold what
    // a move three steps later can meet. Prey arrive over the run, are carried and vanish,
    // so that the prey's grid is rebuilt between the robots'.
    let mut p = WorldParams::default();
    (p.arena.radius, p.body.motion_noise, p.body.turn_rate) = (3.0, 0.0, 5.0);
    p.prey.lifetime = 60.0;
    let n = 300;
    let poses = preyswarm_world::world::nest_poses(&p, n, 0.3, 2.7).unwrap();
    let traits = |i| if i % 2 == 0 { Traits { speed: 3.0, ..p_traits(i) } } else { p_traits(i) };
    let bodies: Vec<_> = poses.iter().enumerate().map(|(i, &(q, h))| (traits(i), q, h)).collect();
    let prey: Vec<_> = (0..400)
        .map(|k| PreyArrival {
            second: (k / 40) as u32,
            pos: Vec2::from_angle(k as f64 * 0.71) * (0.35 + 0.006 * k as f64),
        })
        .collect();
    let schedule = || PreySchedule { arrivals: prey.clone() };
    let world = |grid_every: u64, runs: bool, cells_for_moves: bool| {
        let mut w = World::new(p.clone(), &bodies, schedule(), 5);
        w.set_resort_every(11);
        w.set_grid_every(grid_every);
        w.set_grid_cells_for_moves(cells_for_moves);
        w.set_runs_looked_up(runs);
        w
    };
    let every = preyswarm_world::world::GRID_EVERY;
    // Each world with what it is called and whether its moves read runs looked up at the
    // rebuilds. The first is rebuilt every step, the moves querying the grids, its cells as
    // large as the sensor's reach (the thesis colonies' grid); the others are rebuilt every
    // few steps, the moves reading runs or querying the grids, and in cells as small as the
    // moves' runs allow, rebuilt every few steps and every step.
    let mut worlds = [
        ("rebuilt every step", 1, false, false),
        ("through runs", every, true, false),
        ("through the grids", every, false, false),
        ("in cells for the moves", every, true, true),
        ("in cells for one step's moves", 1, true, true),
    ]
    .map(|(what, grid_every, runs, cells_for_moves)| {
        (what, runs, world(grid_every, runs, cells_for_moves), vec![Readings::default(); n])
    });
    let mut rng = stream(6, Stream::World, 3);
    let mut cmds = vec![Command::STOP; n];
    let (mut stopped, mut held) = (0, 0);
    for step in 0..1500 {
        if step % 7 == 0 {
            crowd_commands(&mut rng, &mut cmds);
        }
        for (_, _, w, r) in &mut worlds {
            w.step_and_sense(&cmds, r);
        }
        let [(_, _, a, first), rest @ ..] = &worlds;
        for (what, runs, w, _) in &worlds {
            assert_eq!(w.moves_read_looked_up_runs(), *runs, "step {step}, {what}");
        }
        for (what, _, w, r) in rest {
            assert_eq!(r, first, "readings at step {step}, {what}");
            for i in 0..n {
                assert_eq!(w.robot(i), a.robot(i), "robot {i} at step {step}, {what}");
            }
            assert!(w.prey().eq(a.prey()), "prey at step {step}, {what}");
        }
        for i in 0..n {
            stopped += usize::from(a.robot(i).front_bumper || a.robot(i).back_bumper);
            held += usize::from(a.robot(i).holding);
        }
    }
    // Moves were stopped by bodies and prey; prey came, were carried about and vanished.
    let a = &worlds[0].2;
    assert!(stopped > 100_000 && held > 200, "{stopped} bumpers pressed, {held} robot-steps holding");
    let (appeared, vanished) = (a.prey_appeared(), a.prey_vanished());
    assert!(appeared > 300 && vanished > 100, "{appeared} appeared, {vanished} vanished");
    // Bodies fast enough that their moves over the period could leave the 3×3 robot cells
    // as large as the sensor's reach around where the runs were looked up (but not the prey
    // cells) query the grids themselves, where over one step they read runs.
    let fast: Vec<_> = bodies.iter().map(|&(t, q, h)| (Traits { speed: 6.0, ..t }, q, h)).collect();
    // Cells sized for the moves are as large as the fastest body's moves over the period
    // need, so their runs hold however fast the bodies.
    for (grid_every, cells_for_moves, reads_runs) in [(1, false, true), (every, false, false), (every, true, true)] {
        let mut w = World::new(p.clone(), &fast, schedule(), 5);
        w.set_resort_every(1);
        w.set_grid_every(grid_every);
        w.set_grid_cells_for_moves(cells_for_moves);
        w.step_and_sense(&vec![Command::FORWARD; n], &mut worlds[0].3);
        assert_eq!(
            w.moves_read_looked_up_runs(),
            reads_runs,
            "every {grid_every} steps, cells for moves {cells_for_moves}"
        );
    }
}

#[test]
fn fast_robots_never_interpenetrate_either() {
    let p = WorldParams::default();
    let n = 60;
    let poses = preyswarm_world::world::nest_poses(&p, n, 0.1, 1.1).unwrap();
    let fast = Traits { speed: 7.5, ..Traits::NOMINAL };
    let bodies: Vec<_> = poses.iter().map(|&(q, h)| (fast, q, h)).collect();
    let r = p.body.radius;
    let mut w = World::new(p, &bodies, PreySchedule { arrivals: vec![] }, 1);
    let mut rng = stream(9, Stream::World, 78);
    let mut cmds = vec![Command::STOP; n];
    for step in 0..5000 {
        if step % 5 == 0 {
            for c in cmds.iter_mut() {
                *c = match rng.random_range(0..4) {
                    0 | 1 => Command::FORWARD,
                    2 => Command::TURN_LEFT,
                    _ => Command::TURN_RIGHT,
                };
            }
        }
        w.step(&cmds);
        assert_apart(&(0..n).map(|i| w.robot(i).pos).collect::<Vec<_>>(), r, step);
    }
}

#[test]
fn a_prey_swung_round_fast_by_its_holder_is_never_run_into() {
    // Held prey whirl round half a turn a step (turning rate and dragging at their
    // largest), past where their grid binned them; the other robots drive among them.
    let mut p = WorldParams::default();
    (p.body.turn_rate, p.body.drag_turn_factor, p.body.gripper_time) = (1800.0, 1.0, 0.1);
    let n = 40;
    let poses = preyswarm_world::world::nest_poses(&p, n, 0.1, 1.0).unwrap();
    let ahead = p.body.radius + p.prey.radius + 0.01;
    let prey: Vec<Vec2> = poses.iter().step_by(2).map(|&(q, h)| q + Vec2::from_angle(h) * ahead).collect();
    let (r, pr) = (p.body.radius, p.prey.radius);
    let mut w = world_with_params(p, &poses, &prey);
    let mut rng = stream(9, Stream::World, 79);
    let close = Command::gripper(GripperMotor::Close);
    let mut cmds: Vec<Command> = (0..n).map(|i| if i % 2 == 0 { close } else { Command::STOP }).collect();
    w.step(&cmds);
    let spinners = (0..n).filter(|&i| w.robot(i).holding).count();
    assert!(spinners >= 15, "{spinners} robots hold a prey");
    for step in 0..3000 {
        if step % 5 == 0 {
            for (i, c) in cmds.iter_mut().enumerate() {
                let turn = if rng.random::<bool>() { Command::TURN_LEFT } else { Command::TURN_RIGHT };
                // A holder spins; the others mostly drive.
                let spin = w.robot(i).holding || rng.random_range(0..3) == 0;
                *c = if spin { turn } else { Command::FORWARD };
            }
        }
        w.step(&cmds);
        for i in (0..n).filter(|&i| !w.robot(i).holding) {
            let a = w.robot(i).pos;
            for q in w.prey() {
                assert!((a - q.pos).norm() >= r + pr - 1e-9, "robot {i} runs into a prey at step {step}");
            }
        }
    }
}
