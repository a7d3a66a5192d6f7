//! The light-sensor models, as pure functions of what the sensor sees (docs/model.md §7.4).
//!
//! The world uses them every step; calibration uses the same functions in its fixed
//! poses, so a threshold means the same thing in both.

use crate::params::{FrontSensorParams, LightParams};
use preyswarm_robot::LIGHT_MAX;

/// How much of the front sensor's view an object covers, in [0, 1]: `darkness` for an
/// object at distance `r` (sensor to near surface, metres) on the sensor's axis, falling
/// with distance as 1/(1 + (r/half_distance)²) and with the bearing φ off the axis as
/// 1/(1 + u²), u = (1 − cos φ)/(1 − cos half_angle), so that it halves at `half_angle`.
/// The bearing is given by its cosine, so no inverse trigonometry is needed.
pub fn coverage(p: &FrontSensorParams, r: f64, cos_bearing: f64, darkness: f64) -> f64 {
    FrontModel::new(p).coverage(r, cos_bearing, darkness)
}

/// The front sensor's coverage model with its constants worked out once.
#[derive(Clone, Copy, Debug)]
pub struct FrontModel {
    range: f64,
    inv_half_distance: f64,
    inv_lobe: f64,
}

impl FrontModel {
    /// The model of the given parameters.
    pub fn new(p: &FrontSensorParams) -> FrontModel {
        FrontModel {
            range: p.range,
            inv_half_distance: 1.0 / p.half_distance,
            inv_lobe: 1.0 / (1.0 - libm::cos(p.half_angle.to_radians())),
        }
    }

    /// See [`coverage`].
    #[inline]
    pub fn coverage(&self, r: f64, cos_bearing: f64, darkness: f64) -> f64 {
        if r > self.range || cos_bearing <= 0.0 {
            return 0.0;
        }
        let q = r * self.inv_half_distance;
        let u = (1.0 - cos_bearing) * self.inv_lobe;
        darkness / ((1.0 + q * q) * (1.0 + u * u))
    }
}

/// x^e, by repeated squaring when e is a small whole number (the common case, and exact
/// to the last bit on every machine), by `libm::pow` otherwise.
fn power(x: f64, e: f64) -> f64 {
    if e.fract() == 0.0 && (0.0..=64.0).contains(&e) {
        let (mut base, mut n, mut acc) = (x, e as u32, 1.0);
        while n > 0 {
            if n & 1 == 1 {
                acc *= base;
            }
            base *= base;
            n >>= 1;
        }
        acc
    } else {
        libm::pow(x, e)
    }
}

/// The nest light's pool on the floor as the front sensor sees it, at distance `d` from
/// the centre.
pub fn front_pool(light: &LightParams, d: f64) -> f64 {
    light.front_intensity / (1.0 + power(d / light.front_falloff, light.front_exponent))
}

/// The front reading before gain, offset and noise, for a sensor at distance `d` from the
/// centre whose view is covered by a total `covered` in [0, 1].
pub fn front_raw(p: &FrontSensorParams, light: &LightParams, d: f64, covered: f64) -> f64 {
    let c2 = covered * covered;
    p.white * (1.0 - covered) + p.black * covered + front_pool(light, d) * (1.0 - c2 * c2)
}

/// The back reading before gain and noise, for a sensor at distance `d` from the centre
/// whose looking direction makes an angle with cosine `cos_facing` with the way to the
/// light.
pub fn back_raw(light: &LightParams, d: f64, cos_facing: f64) -> f64 {
    let q = d / light.back_falloff;
    let intensity = light.back_intensity / (1.0 + q * q);
    light.back_ambient + intensity * (light.back_omni + (1.0 - light.back_omni) * cos_facing.max(0.0))
}

/// A raw light value as the 10-bit sensor reports it: `gain · raw + offset + sd · z`,
/// rounded and saturated to `0..=LIGHT_MAX`. `z` is a standard normal draw.
pub fn to_reading(raw: f64, gain: f64, offset: f64, sd: f64, z: f64) -> u16 {
    let v = gain * raw + offset + sd * z;
    round_to_reading(v)
}

/// `v.round().clamp(0.0, LIGHT_MAX) as u16`, the same for every `v` (NaN reads 0), without
/// the call to a software `round` that a processor without SSE4.1's rounding instruction
/// needs: every reading is rounded twice per robot and step.
#[inline]
fn round_to_reading(v: f64) -> u16 {
    // Saturating first changes nothing (what rounds below 0 or above the top saturates
    // anyway); then the truncation is exact, and so is `v - t` (a double's fraction is a
    // double).
    let v = v.clamp(0.0, LIGHT_MAX as f64);
    let t = v as u16;
    if v - t as f64 >= 0.5 { t + 1 } else { t }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_falls_with_distance_and_bearing() {
        let p = FrontSensorParams::default();
        assert!((coverage(&p, 0.0, 1.0, 1.0) - 1.0).abs() < 1e-12);
        assert!((coverage(&p, p.half_distance, 1.0, 1.0) - 0.5).abs() < 1e-12);
        let half = p.half_angle.to_radians().cos();
        assert!((coverage(&p, 0.0, half, 1.0) - 0.5).abs() < 1e-12);
        assert!((coverage(&p, p.half_distance, half, 1.0) - 0.25).abs() < 1e-12);
        assert_eq!(coverage(&p, p.range + 0.01, 1.0, 1.0), 0.0);
        assert_eq!(coverage(&p, 0.05, 0.0, 1.0), 0.0, "nothing is seen beside or behind the sensor");
        assert!((coverage(&p, 0.0, 1.0, 0.5) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn whole_powers_match_the_general_power() {
        for x in [0.0, 0.3, 1.0, 1.7, 2.5] {
            for e in [0.0, 1.0, 2.0, 4.0, 7.0] {
                assert!((power(x, e) - libm::pow(x, e)).abs() <= 1e-12 * libm::pow(x, e).max(1.0));
            }
        }
        assert_eq!(power(2.0, 0.5), libm::pow(2.0, 0.5));
    }

    #[test]
    fn a_covered_sensor_reads_black_whatever_the_light() {
        let p = FrontSensorParams::default();
        let l = LightParams::default();
        assert!((front_raw(&p, &l, 0.0, 1.0) - p.black).abs() < 1e-12);
        assert!((front_raw(&p, &l, 1.0, 0.0) - (p.white + front_pool(&l, 1.0))).abs() < 1e-12);
    }

    #[test]
    fn a_reading_is_rounded_half_away_from_zero_and_saturated_as_round_does() {
        let reference = |v: f64| v.round().clamp(0.0, LIGHT_MAX as f64) as u16;
        let half = 0.5f64;
        let below_half = f64::from_bits(half.to_bits() - 1);
        let mut values = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            1e300,
            -1e300,
            4e9,
            -4e9,
        ];
        for k in -(LIGHT_MAX as i32 + 100)..LIGHT_MAX as i32 + 100 {
            let k = k as f64;
            for f in [0.0, 0.25, below_half, half, f64::from_bits(half.to_bits() + 1), 0.75, 1.0 - f64::EPSILON] {
                values.extend([k + f, k - f]);
            }
        }
        for v in values {
            assert_eq!(round_to_reading(v), reference(v), "{v:e} ({:#x})", v.to_bits());
        }
        assert_eq!(round_to_reading(2.5), 3);
        assert_eq!(round_to_reading(LIGHT_MAX as f64 - 0.5), LIGHT_MAX);
        assert_eq!(round_to_reading(LIGHT_MAX as f64 - 1.5), LIGHT_MAX - 1);
        assert_eq!(round_to_reading(below_half), 0);
        assert_eq!(round_to_reading(-0.5), 0);
    }

    #[test]
    fn the_back_sensor_sees_the_light_most_when_facing_it() {
        let l = LightParams::default();
        assert!(back_raw(&l, 0.5, 1.0) > back_raw(&l, 0.5, 0.0));
        assert_eq!(back_raw(&l, 0.5, -1.0), back_raw(&l, 0.5, 0.0));
        assert!(back_raw(&l, 0.3, 1.0) > back_raw(&l, 0.6, 1.0));
        assert_eq!(to_reading(5000.0, 1.0, 0.0, 0.0, 0.0), LIGHT_MAX);
        assert_eq!(to_reading(-5.0, 1.0, 0.0, 0.0, 0.0), 0);
        assert_eq!(to_reading(100.4, 1.0, 0.0, 1.0, 0.5), 101);
    }
}
