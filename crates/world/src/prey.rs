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

impl PreySchedule {
    /// Draws the schedule for a run of `duration_s` seconds: `initial` prey at second 0
    /// (not overlapping one another, as far as 100 tries allow), then each second ⌈rate⌉
    /// chances of rate/⌈rate⌉.
    pub fn generate(p: &PreyParams, duration_s: u32, seed: u64) -> PreySchedule {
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
        if p.rate > 0.0 {
            let chances = p.rate.ceil() as u32;
            let q = p.rate / chances as f64;
            for second in 1..=duration_s {
                for _ in 0..chances {
                    if rng.random::<f64>() < q {
                        let pos = sample_annulus(&mut rng, p.inner_radius, p.outer_radius);
                        arrivals.push(PreyArrival { second, pos });
                    }
                }
            }
        }
        PreySchedule { arrivals }
    }
}
