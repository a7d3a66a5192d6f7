//! Threshold calibration from the robot's own readings (docs/model.md §7.6).
//!
//! At the start of each experiment every robot is put in three fixed poses and samples
//! its own sensors; averaging them absorbs the differences between robots' sensors, as on
//! the real MindS-bots. Each threshold gets a noise margin on the side that makes its
//! predicate hold in the pose it was calibrated in: the margin is a number of standard
//! deviations of the samples, with a floor, so a single noisy reading does not flip a
//! predicate in the very pose that defines it.

#[cfg(feature = "std")]
use crate::LIGHT_MAX;
use core::fmt;
#[cfg(feature = "std")]
use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use serde::{Deserialize, Serialize};

/// Readings sampled in the calibration poses.
#[derive(Clone, Copy, Debug)]
pub struct CalibrationSamples<'a> {
    /// Front readings with a black object inside the open gripper (defines B_T).
    pub prey_in_gripper: &'a [u16],
    /// Front readings with a black object 20 cm ahead (defines P_T).
    pub prey_ahead: &'a [u16],
    /// Back readings with the robot in the nest, its back to the light (defines N_T).
    pub in_nest: &'a [u16],
}

/// How the margins are set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationParams {
    /// Margin in standard deviations of the samples.
    pub margin_sd: f64,
    /// Smallest margin, in reading units.
    pub min_margin: f64,
}

#[cfg(feature = "std")]
impl Params for CalibrationParams {
    const PARAMS: &'static [Param] = &[
        Param::new(
            "margin_sd",
            "sd",
            "each threshold's margin from its pose's mean, in standard deviations of the samples",
            Provenance::Choice,
        )
        .range(0.0, 100.0),
        Param::new("min_margin", "reading", "the smallest margin", Provenance::Choice).range(0.0, LIGHT_MAX as f64),
    ];

    /// Both keys have only their bounds (checked by the configuration).
    fn check(&self, _: &Check) -> Result<(), RangeError> {
        Ok(())
    }
}

impl Default for CalibrationParams {
    fn default() -> Self {
        CalibrationParams { margin_sd: 3.0, min_margin: 6.0 }
    }
}

/// The calibrated thresholds of one robot, in reading units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// B_T: `prey_in_gripper` holds when the front reading is at most this.
    pub b_t: u16,
    /// P_T: `prey_near` holds when the front reading is at most this.
    pub p_t: u16,
    /// N_T: `in_nest` holds when the back reading is at least this.
    pub n_t: u16,
    /// Standard deviation of the front samples (the robot's own estimate of its noise).
    pub front_sd: f64,
    /// Standard deviation of the back samples.
    pub back_sd: f64,
}

/// Why calibration failed.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationError {
    /// A pose produced no samples.
    NoSamples(&'static str),
    /// At least half of a pose's samples lie at the end of the sensor's scale (0 or
    /// [`crate::LIGHT_MAX`]): the sensor is saturated in the pose (its median is the end of
    /// the scale), so a threshold computed from the samples would hold far beyond the pose
    /// (a robot would believe itself in the nest anywhere near it, and log retrievals it
    /// never made). A few samples clipped by noise around a reading inside the scale are
    /// not saturation: they move the mean by a fraction of the noise.
    Saturated {
        /// The pose.
        pose: &'static str,
        /// The sensor read in it.
        sensor: &'static str,
        /// The reading at the end of the scale.
        reading: u16,
    },
    /// The thresholds do not separate a prey in the gripper from one 20 cm ahead.
    NotSeparated {
        /// The B_T that was computed.
        b_t: u16,
        /// The P_T that was computed.
        p_t: u16,
    },
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibrationError::NoSamples(pose) => write!(f, "no calibration samples for the {pose} pose"),
            CalibrationError::Saturated { pose, sensor, reading } => write!(
                f,
                "calibration failed: the {sensor} sensor reads {reading}, the end of its scale, in the {pose} pose; it is saturated there and its threshold would not mark the pose (lower the robot's gain or the light: traits.{sensor}_gain, light.{sensor}_intensity)"
            ),
            CalibrationError::NotSeparated { b_t, p_t } => write!(
                f,
                "calibration failed: P_T ({p_t}) must exceed B_T ({b_t}); the front sensor cannot tell a prey ahead from one in the gripper"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for CalibrationError {}

/// The mean and sample standard deviation of a pose's readings of `sensor`.
fn mean_sd(samples: &[u16], pose: &'static str, sensor: &'static str) -> Result<(f64, f64), CalibrationError> {
    if samples.is_empty() {
        return Err(CalibrationError::NoSamples(pose));
    }
    // One pass for the readings at either end and the sum: in integers, exact, and so the
    // same as the sum in doubles in order (each partial sum an integer far below 2^53).
    let (mut low, mut high, mut sum) = (0usize, 0usize, 0u64);
    for &s in samples {
        low += usize::from(s == 0);
        high += usize::from(s == crate::LIGHT_MAX);
        sum += u64::from(s);
    }
    for (reading, count) in [(0, low), (crate::LIGHT_MAX, high)] {
        if 2 * count >= samples.len() {
            return Err(CalibrationError::Saturated { pose, sensor, reading });
        }
    }
    let n = samples.len() as f64;
    let mean = sum as f64 / n;
    let var = if samples.len() > 1 {
        samples
            .iter()
            .map(|&s| {
                let d = s as f64 - mean;
                d * d
            })
            .sum::<f64>()
            / (n - 1.0)
    } else {
        0.0
    };
    Ok((mean, libm::sqrt(var)))
}

fn to_reading(x: f64) -> u16 {
    libm::round(x).clamp(0.0, crate::LIGHT_MAX as f64) as u16
}

impl Thresholds {
    /// Computes B_T, P_T and N_T from calibration samples.
    pub fn calibrate(
        samples: &CalibrationSamples<'_>,
        params: &CalibrationParams,
    ) -> Result<Thresholds, CalibrationError> {
        let (grip_mean, grip_sd) = mean_sd(samples.prey_in_gripper, "prey-in-gripper", "front")?;
        let (ahead_mean, ahead_sd) = mean_sd(samples.prey_ahead, "prey-ahead", "front")?;
        let (nest_mean, nest_sd) = mean_sd(samples.in_nest, "in-nest", "back")?;
        let margin = |sd: f64| (params.margin_sd * sd).max(params.min_margin);
        let b_t = to_reading(grip_mean + margin(grip_sd));
        let p_t = to_reading(ahead_mean + margin(ahead_sd));
        let n_t = to_reading(nest_mean - margin(nest_sd));
        if p_t <= b_t {
            return Err(CalibrationError::NotSeparated { b_t, p_t });
        }
        Ok(Thresholds { b_t, p_t, n_t, front_sd: grip_sd.max(ahead_sd), back_sd: nest_sd })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_are_means_plus_margins_on_the_predicates_side() {
        let grip = [50, 52, 48, 50];
        let ahead = [500, 500, 500, 500];
        let nest = [700, 710, 690, 700];
        let t = Thresholds::calibrate(
            &CalibrationSamples { prey_in_gripper: &grip, prey_ahead: &ahead, in_nest: &nest },
            &CalibrationParams { margin_sd: 3.0, min_margin: 6.0 },
        )
        .unwrap();
        // grip: mean 50, sample sd sqrt(8/3)=1.633, 3 sd = 4.9 < 6 → 56.
        assert_eq!(t.b_t, 56);
        // ahead: sd 0 → floor margin 6.
        assert_eq!(t.p_t, 506);
        // nest: mean 700, sd sqrt(200/3)=8.165, 3 sd = 24.49 → 675.5 → 676 (rounded).
        assert_eq!(t.n_t, 676);
    }

    #[test]
    fn calibration_fails_when_ahead_and_gripper_cannot_be_told_apart() {
        let grip = [400];
        let ahead = [395];
        let nest = [700];
        let err = Thresholds::calibrate(
            &CalibrationSamples { prey_in_gripper: &grip, prey_ahead: &ahead, in_nest: &nest },
            &CalibrationParams::default(),
        )
        .unwrap_err();
        assert!(matches!(err, CalibrationError::NotSeparated { .. }));
        let err = Thresholds::calibrate(
            &CalibrationSamples { prey_in_gripper: &[], prey_ahead: &ahead, in_nest: &nest },
            &CalibrationParams::default(),
        )
        .unwrap_err();
        assert_eq!(err, CalibrationError::NoSamples("prey-in-gripper"));
    }

    #[test]
    fn calibration_fails_on_a_saturated_pose_instead_of_marking_the_whole_scale() {
        let (grip, ahead) = ([50, 52], [500, 505]);
        let nest = [990, 1000, 1000];
        let samples = CalibrationSamples { prey_in_gripper: &grip, prey_ahead: &ahead, in_nest: &nest };
        let err = Thresholds::calibrate(&samples, &CalibrationParams::default()).unwrap_err();
        assert_eq!(err, CalibrationError::Saturated { pose: "in-nest", sensor: "back", reading: 1000 });
        assert!(err.to_string().contains("traits.back_gain"), "{err}");
        let grip = [0, 3];
        let samples = CalibrationSamples { prey_in_gripper: &grip, prey_ahead: &ahead, in_nest: &[990, 995] };
        let err = Thresholds::calibrate(&samples, &CalibrationParams::default()).unwrap_err();
        assert_eq!(err, CalibrationError::Saturated { pose: "prey-in-gripper", sensor: "front", reading: 0 });
        let nest = [990, 999];
        let samples = CalibrationSamples { prey_in_gripper: &[50, 52], prey_ahead: &ahead, in_nest: &nest };
        assert!(Thresholds::calibrate(&samples, &CalibrationParams::default()).is_ok());
        // One sample of five clipped at 0 by noise around a dark reading of about 8 is not
        // saturation: the robot calibrates, its B_T a margin above the mean.
        let grip = [0, 9, 12, 7, 10];
        let samples = CalibrationSamples { prey_in_gripper: &grip, prey_ahead: &ahead, in_nest: &nest };
        let t = Thresholds::calibrate(&samples, &CalibrationParams::default()).unwrap();
        assert!(t.b_t > 8 && t.b_t < 30, "{t:?}");
    }
}
