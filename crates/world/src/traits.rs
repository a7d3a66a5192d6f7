//! Individual differences between robots (docs/model.md §7.3).
//!
//! No two MindS-bots are alike. Each robot of a pool gets its traits once, from named
//! distributions and its own random stream (master seed, pool number), so robot MindK is
//! the same robot in every run that uses the same seed, whatever else the run contains.

use crate::params::READING_MAX;
use crate::rng::{Stream, stream};
use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// A named distribution for one trait.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "lowercase", deny_unknown_fields)]
pub enum Dist {
    /// Always `value`.
    Constant {
        /// The value.
        value: f64,
    },
    /// Uniform on [min, max].
    Uniform {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Normal with the given mean and standard deviation, truncated to mean ± 3 sd.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
    },
}

impl Dist {
    /// Draws one value.
    pub fn sample<R: rand::Rng>(&self, rng: &mut R) -> f64 {
        match *self {
            Dist::Constant { value } => value,
            Dist::Uniform { min, max } => min + (max - min) * rng.random::<f64>(),
            Dist::Normal { mean, sd } => loop {
                let z: f64 = StandardNormal.sample(rng);
                if z.abs() <= 3.0 {
                    break mean + sd * z;
                }
            },
        }
    }

    /// Checks what relates the distribution's own numbers (a uniform's `min` not above
    /// its `max`); the values it can give are checked against the key's bounds by the
    /// configuration.
    pub fn check(&self, c: &Check, key: &str) -> Result<(), RangeError> {
        let c = c.sub(key);
        match *self {
            Dist::Uniform { min, max } if min > max => {
                Err(c.fail("min", min, &format!("must not exceed {} ({max})", c.key("max"))))
            }
            _ => Ok(()),
        }
    }

    /// The smallest and largest value this distribution can give.
    pub fn support(&self) -> (f64, f64) {
        match *self {
            Dist::Constant { value } => (value, value),
            Dist::Uniform { min, max } => (min, max),
            Dist::Normal { mean, sd } => (mean - 3.0 * sd, mean + 3.0 * sd),
        }
    }
}

/// The distributions of every trait.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TraitDists {
    /// Multiplier of the front sensor's reading.
    pub front_gain: Dist,
    /// Offset added to the front reading, in reading units.
    pub front_offset: Dist,
    /// Standard deviation of the front reading's noise, in reading units.
    pub front_noise: Dist,
    /// Multiplier of the back sensor's reading.
    pub back_gain: Dist,
    /// Standard deviation of the back reading's noise.
    pub back_noise: Dist,
    /// Multiplier of the robot's track speeds.
    pub speed: Dist,
    /// Chance of losing a held prey per metre pulled (a hazard rate, 1/m).
    pub grip_loss: Dist,
}

impl Default for TraitDists {
    fn default() -> Self {
        TraitDists {
            front_gain: Dist::Normal { mean: 1.0, sd: 0.05 },
            front_offset: Dist::Normal { mean: 0.0, sd: 10.0 },
            front_noise: Dist::Uniform { min: 3.0, max: 7.0 },
            back_gain: Dist::Normal { mean: 1.0, sd: 0.05 },
            back_noise: Dist::Uniform { min: 3.0, max: 7.0 },
            speed: Dist::Normal { mean: 1.0, sd: 0.05 },
            grip_loss: Dist::Uniform { min: 0.05, max: 2.43 },
        }
    }
}

impl Params for TraitDists {
    const PARAMS: &'static [Param] = &[
        Param::new(
            "front_gain",
            "",
            "distribution of the multiplier of the front sensor's reading",
            Provenance::Choice,
        )
        .above(0.0, 10.0),
        Param::new(
            "front_offset",
            "reading",
            "distribution of the offset added to the front reading",
            Provenance::Choice,
        )
        .range(-READING_MAX, READING_MAX),
        Param::new(
            "front_noise",
            "reading",
            "distribution of the standard deviation of the front reading's noise",
            Provenance::Choice,
        )
        .range(0.0, READING_MAX),
        Param::new("back_gain", "", "distribution of the multiplier of the back sensor's reading", Provenance::Choice)
            .above(0.0, 10.0),
        Param::new(
            "back_noise",
            "reading",
            "distribution of the standard deviation of the back reading's noise",
            Provenance::Choice,
        )
        .range(0.0, READING_MAX),
        Param::new("speed", "", "distribution of the multiplier of the robot's track speeds", Provenance::Choice)
            .above(0.0, 10.0),
        Param::new(
            "grip_loss",
            "1/m",
            "distribution of the hazard of losing a held prey per metre pulled (its upper end calibrated)",
            Provenance::CalibratedColony,
        )
        .range(0.0, 1000.0),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        for (key, d) in [
            ("front_gain", self.front_gain),
            ("front_offset", self.front_offset),
            ("front_noise", self.front_noise),
            ("back_gain", self.back_gain),
            ("back_noise", self.back_noise),
            ("speed", self.speed),
        ] {
            d.check(c, key)?;
        }
        self.grip_loss.check(c, "grip_loss")
    }
}

/// One robot's traits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Traits {
    /// See [`TraitDists::front_gain`].
    pub front_gain: f64,
    /// See [`TraitDists::front_offset`].
    pub front_offset: f64,
    /// See [`TraitDists::front_noise`].
    pub front_noise: f64,
    /// See [`TraitDists::back_gain`].
    pub back_gain: f64,
    /// See [`TraitDists::back_noise`].
    pub back_noise: f64,
    /// See [`TraitDists::speed`].
    pub speed: f64,
    /// See [`TraitDists::grip_loss`].
    pub grip_loss: f64,
}

impl Traits {
    /// A nominal robot: unit gains, no offset, no noise, nominal speed, perfect grip.
    pub const NOMINAL: Traits = Traits {
        front_gain: 1.0,
        front_offset: 0.0,
        front_noise: 0.0,
        back_gain: 1.0,
        back_noise: 0.0,
        speed: 1.0,
        grip_loss: 0.0,
    };
}

impl TraitDists {
    /// The traits of pool robot number `pool_id` (1 for Mind1) under `seed`.
    pub fn draw(&self, seed: u64, pool_id: u32) -> Traits {
        let mut rng = stream(seed, Stream::Traits, pool_id as u64);
        Traits {
            front_gain: self.front_gain.sample(&mut rng),
            front_offset: self.front_offset.sample(&mut rng),
            front_noise: self.front_noise.sample(&mut rng).max(0.0),
            back_gain: self.back_gain.sample(&mut rng),
            back_noise: self.back_noise.sample(&mut rng).max(0.0),
            speed: self.speed.sample(&mut rng),
            grip_loss: self.grip_loss.sample(&mut rng).max(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pool_robot_is_the_same_robot_whatever_else_is_drawn() {
        let d = TraitDists::default();
        assert_eq!(d.draw(9, 3), d.draw(9, 3));
        assert_ne!(d.draw(9, 3), d.draw(9, 4));
        assert_ne!(d.draw(9, 3), d.draw(10, 3));
    }

    #[test]
    fn draws_stay_in_their_support() {
        let d = TraitDists::default();
        for id in 1..500 {
            let t = d.draw(1, id);
            assert!((0.85..=1.15).contains(&t.front_gain));
            assert!((3.0..=7.0).contains(&t.front_noise));
            assert!((0.05..=2.43).contains(&t.grip_loss));
        }
    }
}
