//! When and where prey appear (docs/model.md §7.2).
//!
//! The whole schedule of a run is drawn before it starts from the prey stream alone, so a
//! paired control run can replay exactly the appearance times and positions of its base run.

use crate::Vec2;
use crate::params::PreyParams;
use crate::rng::{Stream, stream};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// One prey to put down.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PreyArrival {
    /// The whole second at which it appears (0 for the prey placed at the start).
    pub second: u32,
    /// Where, in metres from the nest centre.
    pub pos: Vec2,
}

/// The prey of a run, in order of appearance.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PreySchedule {
    /// The arrivals, sorted by second.
    pub arrivals: Vec<PreyArrival>,
}

/// A point uniform over the area of the annulus between `inner` and `outer`.
pub fn sample_annulus<R: rand::Rng>(rng: &mut R, inner: f64, outer: f64) -> Vec2 {
    let u: f64 = rng.random();
    let r = (inner * inner + u * (outer * outer - inner * inner)).sqrt();
    let a = std::f64::consts::TAU * rng.random::<f64>();
    Vec2::from_angle(a) * r
}

/// Where a prey due at `second` appears: uniform over the annulus, or, with a patch,
/// in its sector (turned by `speed` × `second`) with the sector's weight per unit area
/// against 1 elsewhere, uniform over the area within each.
pub fn sample_position<R: rand::Rng>(rng: &mut R, p: &PreyParams, second: u32) -> Vec2 {
    let Some(q) = p.patch else {
        return sample_annulus(rng, p.inner_radius, p.outer_radius);
    };
    let inside = q.weight * q.width;
    let in_patch = rng.random::<f64>() * (inside + (360.0 - q.width)) < inside;
    let (from, span) = if in_patch {
        (q.middle_at(second as f64) - q.width / 2.0, q.width)
    } else {
        (q.middle_at(second as f64) + q.width / 2.0, 360.0 - q.width)
    };
    let u: f64 = rng.random();
    let (inner, outer) = (p.inner_radius, p.outer_radius);
    let r = (inner * inner + u * (outer * outer - inner * inner)).sqrt();
    let a = (from + span * rng.random::<f64>()).to_radians();
    Vec2::from_angle(a) * r
}

impl PreySchedule {
    /// Draws the schedule for a run of `duration_s` seconds: `initial` prey at second 0
    /// (not overlapping one another, as far as 100 tries allow), then each second the
    /// prey of a burst due then (placed the same way) and ⌈r⌉ chances of r/⌈r⌉, r the rate
    /// at that second ([`rate_at`]).
    pub fn generate(p: &PreyParams, duration_s: u32, seed: u64) -> PreySchedule {
        let mut rng = stream(seed, Stream::Prey, 0);
        let mut arrivals = Vec::new();
        let mut bursts: Vec<(u32, u32)> = p.bursts.iter().map(|b| (b.at.ceil() as u32, b.count)).collect();
        bursts.sort_by_key(|b| b.0);
        let mut next_burst = 0;
        let together = |second: u32, count: u32, rng: &mut crate::rng::StreamRng, arrivals: &mut Vec<PreyArrival>| {
            let first = arrivals.len();
            for _ in 0..count {
                let mut pos = sample_position(rng, p, second);
                for _ in 0..100 {
                    if arrivals[first..].iter().all(|a: &PreyArrival| (a.pos - pos).norm() > 2.0 * p.radius + 0.01) {
                        break;
                    }
                    pos = sample_position(rng, p, second);
                }
                arrivals.push(PreyArrival { second, pos });
            }
        };
        together(0, p.initial, &mut rng, &mut arrivals);
        while next_burst < bursts.len() && bursts[next_burst].0 == 0 {
            together(0, bursts[next_burst].1, &mut rng, &mut arrivals);
            next_burst += 1;
        }
        let random = p.random_arrivals();
        for second in 1..=duration_s {
            while next_burst < bursts.len() && bursts[next_burst].0 == second {
                together(second, bursts[next_burst].1, &mut rng, &mut arrivals);
                next_burst += 1;
            }
            if !random {
                if next_burst == bursts.len() {
                    break;
                }
                continue;
            }
            let rate = rate_at(p, second as f64);
            if rate <= 0.0 {
                continue;
            }
            let chances = rate.ceil() as u32;
            let q = rate / chances as f64;
            for _ in 0..chances {
                if rng.random::<f64>() < q {
                    let pos = sample_position(&mut rng, p, second);
                    arrivals.push(PreyArrival { second, pos });
                }
            }
        }
        PreySchedule { arrivals }
    }
}

/// The prey rate at second `t` of a run: `p.rate` until the first change of the schedule,
/// then each change's rate from its `from` on, reached linearly over its `ramp` from the
/// rate before it.
pub fn rate_at(p: &PreyParams, t: f64) -> f64 {
    let mut rate = p.rate;
    for s in &p.schedule {
        if t < s.from {
            break;
        }
        rate =
            if s.ramp > 0.0 && t < s.from + s.ramp { rate + (s.rate - rate) * (t - s.from) / s.ramp } else { s.rate };
    }
    rate
}

/// The prey a run of `duration_s` seconds puts down for certain (at the start and in
/// bursts), if that is all it puts down: `None` when prey also appear at random.
pub fn scheduled_prey(p: &PreyParams, duration_s: f64) -> Option<u32> {
    let random = p.random_arrivals();
    let bursts: u32 = p.bursts.iter().filter(|b| b.at.ceil() <= duration_s).map(|b| b.count).sum();
    (!random).then_some(p.initial + bursts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Burst, RateStep};

    fn with(schedule: Vec<RateStep>, bursts: Vec<Burst>, rate: f64) -> PreyParams {
        PreyParams { rate, schedule, bursts, ..PreyParams::default() }
    }

    #[test]
    fn the_rate_steps_and_ramps_as_scheduled() {
        let p = with(
            vec![
                RateStep { from: 100.0, rate: 0.02, ramp: 0.0 },
                RateStep { from: 200.0, rate: 0.0, ramp: 100.0 },
                RateStep { from: 400.0, rate: 0.05, ramp: 0.0 },
            ],
            vec![],
            0.006,
        );
        for (t, r) in [
            (0.0, 0.006),
            (99.0, 0.006),
            (100.0, 0.02),
            (199.0, 0.02),
            (200.0, 0.02),
            (250.0, 0.01),
            (299.0, 0.0002),
            (300.0, 0.0),
            (399.0, 0.0),
            (400.0, 0.05),
            (1e6, 0.05),
        ] {
            assert!((rate_at(&p, t) - r).abs() < 1e-12, "at {t}: {} not {r}", rate_at(&p, t));
        }
    }

    /// The schedule as it was drawn before rate changes and bursts existed.
    fn constant_rate(p: &PreyParams, duration_s: u32, seed: u64) -> Vec<PreyArrival> {
        let mut rng = stream(seed, Stream::Prey, 0);
        let mut arrivals = Vec::new();
        for _ in 0..p.initial {
            let mut pos = sample_annulus(&mut rng, p.inner_radius, p.outer_radius);
            for _ in 0..100 {
                if arrivals.iter().all(|a: &PreyArrival| (a.pos - pos).norm() > 2.0 * p.radius + 0.01) {
                    break;
                }
                pos = sample_annulus(&mut rng, p.inner_radius, p.outer_radius);
            }
            arrivals.push(PreyArrival { second: 0, pos });
        }
        let chances = p.rate.ceil() as u32;
        for second in 1..=duration_s {
            for _ in 0..chances {
                if rng.random::<f64>() < p.rate / chances as f64 {
                    arrivals
                        .push(PreyArrival { second, pos: sample_annulus(&mut rng, p.inner_radius, p.outer_radius) });
                }
            }
        }
        arrivals
    }

    #[test]
    fn without_changes_the_schedule_is_the_one_every_earlier_run_drew() {
        for (rate, initial) in [(0.006, 0), (0.006, 8), (2.5, 3)] {
            let p = PreyParams { rate, initial, ..PreyParams::default() };
            for seed in 1..20 {
                assert_eq!(
                    PreySchedule::generate(&p, 2400, seed).arrivals,
                    constant_rate(&p, 2400, seed),
                    "{rate} {initial} {seed}"
                );
            }
        }
    }

    #[test]
    fn arrivals_follow_the_scheduled_rate_and_bursts_land_whole() {
        // 0.01/s for 2000 s, then 0.05/s: over 200 seeds, 20 and 100 prey a run on average.
        let p = with(vec![RateStep { from: 2000.0, rate: 0.05, ramp: 0.0 }], vec![Burst { at: 999.5, count: 7 }], 0.01);
        let (mut before, mut after, mut at_burst) = (0u32, 0u32, 0u32);
        for seed in 0..200 {
            let s = PreySchedule::generate(&p, 4000, seed);
            before += s.arrivals.iter().filter(|a| a.second < 2000).count() as u32;
            after += s.arrivals.iter().filter(|a| a.second >= 2000).count() as u32;
            at_burst += s.arrivals.iter().filter(|a| a.second == 1000).count() as u32;
        }
        // Poisson counts: 4000 ± 63 (minus ~1400 burst prey counted below) and 20000 ± 141.
        let random_before = before - 7 * 200;
        assert!((random_before as f64 - 4000.0).abs() < 4.0 * 63.0, "{random_before}");
        assert!((after as f64 - 20000.0).abs() < 4.0 * 141.0, "{after}");
        // Every burst's 7 prey at second 1000 (rounded up), beside the random ones.
        assert!((7 * 200..7 * 200 + 20).contains(&at_burst), "{at_burst}");
        // A burst alone, no random prey: exactly the bursts, and the stop can count them.
        let only = with(vec![], vec![Burst { at: 0.0, count: 2 }, Burst { at: 50.0, count: 3 }], 0.0);
        let s = PreySchedule::generate(&PreyParams { initial: 1, ..only.clone() }, 100, 1);
        let seconds: Vec<u32> = s.arrivals.iter().map(|a| a.second).collect();
        assert_eq!(seconds, [0, 0, 0, 50, 50, 50]);
        assert_eq!(scheduled_prey(&PreyParams { initial: 1, ..only.clone() }, 100.0), Some(6));
        assert_eq!(
            scheduled_prey(&PreyParams { initial: 1, ..only.clone() }, 40.0),
            Some(3),
            "a burst after the end is not due"
        );
        assert_eq!(scheduled_prey(&p, 100.0), None);
    }

    #[test]
    fn a_patch_holds_its_share_of_the_prey_and_turns() {
        use crate::params::Patch;
        let angle_of = |a: &PreyArrival| a.pos.y.atan2(a.pos.x).to_degrees();
        // Weight 4 over 90°: 4 × 90 / (4 × 90 + 270) = 4/7 of the prey fall in the sector.
        let p = PreyParams {
            rate: 0.5,
            patch: Some(Patch { angle: 0.0, width: 90.0, weight: 4.0, speed: 0.0 }),
            ..PreyParams::default()
        };
        let s = PreySchedule::generate(&p, 4000, 2);
        let n = s.arrivals.len() as f64;
        let inside = s.arrivals.iter().filter(|a| angle_of(a).abs() <= 45.0).count() as f64;
        let share = 4.0 / 7.0;
        assert!((inside / n - share).abs() < 4.0 * (share * (1.0 - share) / n).sqrt(), "{inside} of {n}");
        // Every prey stays in the annulus.
        assert!(s.arrivals.iter().all(|a| (p.inner_radius..=p.outer_radius).contains(&a.pos.norm())));
        // Turning at 0.1°/s, the sector's middle is at 180° by 1800 s: the prey of 1700 to
        // 1900 s cluster there, not at 0°.
        let turning = PreyParams { patch: Some(Patch { speed: 0.1, weight: 20.0, ..p.patch.unwrap() }), ..p.clone() };
        let late: Vec<f64> = PreySchedule::generate(&turning, 1900, 3)
            .arrivals
            .iter()
            .filter(|a| a.second >= 1700)
            .map(angle_of)
            .collect();
        let near = |c: f64| late.iter().filter(|&&a| ((a - c + 540.0) % 360.0 - 180.0).abs() <= 45.0).count();
        assert!(near(180.0) > 5 * near(0.0).max(1), "{} at 180°, {} at 0°", near(180.0), near(0.0));
    }
}
