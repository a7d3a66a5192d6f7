//! The physical constants of the arena, the robots' bodies and their sensors
//! (docs/model.md §7.1–§7.5; each section's keys are in its registry, §8).
//!
//! Where the thesis gives a number it is the default; where it does not, the default is a
//! plausible value for LEGO MindS-bots, and every such value is a named key so a study can
//! change it.

use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use serde::{Deserialize, Serialize};

/// The largest sensor reading, as a number: the bound of every key given in reading units.
pub const READING_MAX: f64 = preyswarm_robot::LIGHT_MAX as f64;

/// Everything physical, grouped as in the configuration file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldParams {
    /// The arena and the nest.
    pub arena: ArenaParams,
    /// The nest light as the sensors see it.
    pub light: LightParams,
    /// The prey and the process that brings them.
    pub prey: PreyParams,
    /// The robots' bodies, tracks and grippers.
    pub body: BodyParams,
    /// The front light sensor.
    pub front_sensor: FrontSensorParams,
    /// The calibration poses.
    pub calibration: CalibrationPoses,
}

/// The arena.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArenaParams {
    /// Radius of the circular arena, in metres (2.40 m diameter).
    pub radius: f64,
    /// A prey released with its centre within this distance of the centre is retrieved,
    /// in metres.
    pub nest_radius: f64,
}

impl Default for ArenaParams {
    fn default() -> Self {
        ArenaParams { radius: 1.2, nest_radius: 0.5 }
    }
}

/// The light bulb above the nest.
///
/// The back sensor sees the bulb directly: `back_ambient + back_intensity · I(d) · (omni +
/// (1 − omni) · max(0, cos θ))` with `I(d) = 1 / (1 + (d / back_falloff)²)`, where `d` is the
/// sensor's distance from the centre and θ the angle between the way the sensor looks and
/// the way to the bulb. The front sensor sees the bulb's pool of light on the white floor:
/// `front_intensity / (1 + (d / front_falloff)^front_exponent)`, added to its reflected
/// reading; it is what hides prey near the nest.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightParams {
    /// Back sensor reading with no light at all.
    pub back_ambient: f64,
    /// Back sensor reading added by the bulb at the centre, facing it.
    pub back_intensity: f64,
    /// Distance at which the bulb's intensity on the back sensor halves, in metres.
    pub back_falloff: f64,
    /// Share of the bulb's light the back sensor sees when facing away.
    pub back_omni: f64,
    /// Front reading added by the light pool at the centre.
    pub front_intensity: f64,
    /// Distance at which the light pool halves, in metres.
    pub front_falloff: f64,
    /// How sharply the light pool ends.
    pub front_exponent: f64,
}

impl Default for LightParams {
    fn default() -> Self {
        LightParams {
            back_ambient: 20.0,
            back_intensity: 1000.0,
            back_falloff: 0.5,
            back_omni: 0.2,
            front_intensity: 550.0,
            front_falloff: 0.45,
            front_exponent: 4.0,
        }
    }
}

/// A change of the prey rate during a run (docs/model.md §7.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateStep {
    /// When the change starts, in seconds from the start.
    pub from: f64,
    /// The new rate, prey per second.
    pub rate: f64,
    /// Seconds over which the rate moves linearly from the one before to the new one (0:
    /// a step).
    #[serde(default)]
    pub ramp: f64,
}

/// Prey put down together at one moment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Burst {
    /// When, in seconds from the start (rounded up to a whole second).
    pub at: f64,
    /// How many prey.
    pub count: u32,
}

/// A sector of the annulus where prey appear more (or less) often than elsewhere, which
/// may turn about the centre (docs/model.md §7.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    /// Direction of the sector's middle at the start, degrees counter-clockwise from east.
    pub angle: f64,
    /// Angular width of the sector, degrees.
    pub width: f64,
    /// How many times denser prey appear in the sector than elsewhere (per unit area).
    pub weight: f64,
    /// How fast the sector turns, degrees per second (counter-clockwise; 0: it stays).
    #[serde(default)]
    pub speed: f64,
}

impl Patch {
    /// Direction of the sector's middle at second `t`, degrees counter-clockwise from east.
    pub fn middle_at(&self, t: f64) -> f64 {
        self.angle + self.speed * t
    }
}

impl PreyParams {
    /// Whether prey also appear at random: a rate above 0 at the start or after a change.
    pub fn random_arrivals(&self) -> bool {
        self.rate > 0.0 || self.schedule.iter().any(|s| s.rate > 0.0)
    }
}

/// The prey.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PreyParams {
    /// Expected new prey per second at the start. Each second ⌈rate⌉ independent chances
    /// of probability rate/⌈rate⌉ each: one chance of 0.006 at the thesis's rate.
    pub rate: f64,
    /// Changes of the rate during the run, in order of time: from each `from` on, the
    /// rate is `rate`, reached linearly over `ramp` seconds.
    pub schedule: Vec<RateStep>,
    /// Prey put down together: `count` prey at second `at`.
    pub bursts: Vec<Burst>,
    /// Mean lifetime of a prey, in seconds: each prey gets an exponential lifetime from
    /// when it is put down, and vanishes at the first whole second past it that finds it
    /// lying free (a held prey lives on until it is let go). 0: prey never vanish. The
    /// model's β is 1 / lifetime.
    pub lifetime: f64,
    /// A richer (or poorer) sector of the annulus, fixed or turning; none: prey appear
    /// uniformly over the annulus.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub patch: Option<Patch>,
    /// Prey placed at the start.
    pub initial: u32,
    /// Inner radius of the annulus where prey appear, in metres.
    pub inner_radius: f64,
    /// Outer radius of the annulus, in metres.
    pub outer_radius: f64,
    /// Radius of a prey, in metres.
    pub radius: f64,
    /// Hazard, per second, that a prey gripped by two robots slips from one of them (the
    /// weaker grip more likely) while either tries to move.
    pub contest_slip_rate: f64,
    /// Farthest a prey's centre may lie from the arena's centre and still be gripped, in
    /// metres: beyond it the prey lies against the wall and the jaws close on nothing.
    pub grip_radius: f64,
    /// Shoved prey: the fraction of a body's move, along the line of contact, that a free
    /// prey it runs into is pushed by (0: prey never move unless held; 1: a prey slides as
    /// far as the body would have gone).
    pub shove: f64,
}

impl Default for PreyParams {
    fn default() -> Self {
        PreyParams {
            rate: 0.006,
            schedule: Vec::new(),
            bursts: Vec::new(),
            lifetime: 0.0,
            patch: None,
            initial: 0,
            inner_radius: 0.5,
            outer_radius: 1.1,
            radius: 0.04,
            contest_slip_rate: 0.2,
            grip_radius: 1.1,
            shove: 0.0,
        }
    }
}

/// A robot's body, tracks and gripper. Bodies are discs for contacts, so a robot can
/// always turn on the spot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyParams {
    /// Contact radius of the body, in metres (an 18 cm robot).
    pub radius: f64,
    /// Top speed, in m/s.
    pub top_speed: f64,
    /// Turning rate on the spot at full speed, in degrees per second (180° in 3 s).
    pub turn_rate: f64,
    /// Turning rate while dragging a prey, as a fraction of `turn_rate` (LeavePrey's 8.75 s
    /// turn left the real robots at about 90°).
    pub drag_turn_factor: f64,
    /// Time for the gripper to go from fully open to fully closed, in seconds.
    pub gripper_time: f64,
    /// How far in front of the body a prey may be and still be gripped, in metres.
    pub grip_depth: f64,
    /// How far off the robot's axis a prey may be and still be gripped, in metres.
    pub grip_half_width: f64,
    /// Standard deviation of the per-step relative error of the track speeds.
    pub motion_noise: f64,
}

impl Default for BodyParams {
    fn default() -> Self {
        BodyParams {
            radius: 0.09,
            top_speed: 0.12,
            turn_rate: 60.0,
            drag_turn_factor: 90.0 / (60.0 * 8.75),
            gripper_time: 9.0,
            grip_depth: 0.03,
            grip_half_width: 0.035,
            motion_noise: 0.05,
        }
    }
}

/// The active front light sensor.
///
/// An object at distance `r` from the sensor (to its near surface) and at bearing φ from
/// the sensor's axis covers `darkness / ((1 + (r/half_distance)²)(1 + u²))` of its view,
/// with u = (1 − cos φ)/(1 − cos half_angle); a prey between the gripper's jaws covers it
/// all. Coverages combine as independent shadows, C = 1 − Π(1 − cᵢ). The reading is
/// `white · (1 − C) + black · C + pool · (1 − C^4)` (a touching object also shades the
/// light pool), times the robot's gain, plus its offset and noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrontSensorParams {
    /// Reading of the white floor and walls from the sensor's own LED.
    pub white: f64,
    /// Reading with a black object covering the whole view.
    pub black: f64,
    /// Distance at which a black object's coverage halves, in metres.
    pub half_distance: f64,
    /// Bearing at which coverage halves, in degrees.
    pub half_angle: f64,
    /// Objects farther than this are not seen at all, in metres.
    pub range: f64,
    /// How dark another robot's body and shadow look, relative to a black prey.
    pub robot_darkness: f64,
}

impl Default for FrontSensorParams {
    fn default() -> Self {
        FrontSensorParams {
            white: 450.0,
            black: 50.0,
            half_distance: 0.12,
            half_angle: 22.0,
            range: 0.35,
            robot_darkness: 0.885,
        }
    }
}

/// Where the robots calibrate their thresholds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationPoses {
    /// Distance of the robot from the centre for the B_T and P_T poses, in metres.
    pub front_distance: f64,
    /// Distance of the prey ahead in the P_T pose, sensor to prey surface, in metres.
    pub prey_ahead: f64,
    /// Distance of the robot's centre from the nest centre in the N_T pose (back to the
    /// light), in metres.
    pub nest_distance: f64,
    /// Samples averaged in each pose.
    pub samples: u32,
}

impl Default for CalibrationPoses {
    fn default() -> Self {
        CalibrationPoses { front_distance: 0.8, prey_ahead: 0.07, nest_distance: 0.33, samples: 20 }
    }
}

use Provenance::{CalibratedColony, CalibratedE0, Choice, Thesis};

impl Params for ArenaParams {
    const PARAMS: &'static [Param] = &[
        Param::new("radius", "m", "radius of the circular arena (2.40 m across)", Thesis).above(0.0, 1000.0),
        Param::new("nest_radius", "m", "a prey released with its centre this close to the centre is retrieved", Choice)
            .above(0.0, 1000.0),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        c.within(
            "nest_radius",
            self.nest_radius,
            f64::MIN_POSITIVE,
            self.radius,
            &format!("must be in (0, {} = {}]", c.key("radius"), self.radius),
        )
    }
}

impl Params for LightParams {
    const PARAMS: &'static [Param] = &[
        Param::new("back_ambient", "reading", "back sensor reading with no light at all", Choice)
            .range(0.0, READING_MAX),
        Param::new("back_intensity", "reading", "back reading added by the bulb at the centre, facing it", Choice)
            .range(0.0, 10.0 * READING_MAX),
        Param::new("back_falloff", "m", "distance at which the bulb's light on the back sensor halves", Choice)
            .above(0.0, 1000.0),
        Param::new("back_omni", "", "share of the bulb's light the back sensor sees when facing away", Choice)
            .range(0.0, 1.0),
        Param::new("front_intensity", "reading", "front reading added by the light pool at the centre", Choice)
            .range(0.0, 10.0 * READING_MAX),
        Param::new("front_falloff", "m", "distance at which the light pool halves", Choice).above(0.0, 1000.0),
        Param::new("front_exponent", "", "how sharply the light pool ends", Choice).above(0.0, 100.0),
    ];

    fn check(&self, _: &Check) -> Result<(), RangeError> {
        Ok(())
    }
}

impl Params for PreyParams {
    const PARAMS: &'static [Param] = &[
        Param::new("rate", "1/s", "expected new prey per second (at the start, with a schedule)", Thesis)
            .range(0.0, 100000.0),
        Param::new(
            "schedule",
            "",
            "changes of the rate during the run: a list of { from = s, rate = 1/s, ramp = s (0: a step) }",
            Choice,
        ),
        Param::new("bursts", "", "prey put down together: a list of { at = s, count = prey }", Choice),
        Param::new(
            "lifetime",
            "s",
            "mean lifetime of a prey lying free (exponential, from when it is put down; 0: prey never vanish)",
            Choice,
        )
        .range(0.0, 1e8),
        Param::new(
            "patch",
            "",
            "a sector where prey appear more often: { angle = °, width = °, weight = times denser, speed = °/s } (unset: uniform)",
            Choice,
        ),
        Param::new("initial", "prey", "prey placed at the start (8 in E1)", Thesis).range(0.0, 100000.0),
        Param::new("inner_radius", "m", "inner radius of the annulus where prey appear", Thesis).range(0.0, 1000.0),
        Param::new("outer_radius", "m", "outer radius of that annulus", Thesis).above(0.0, 1000.0),
        Param::new("radius", "m", "radius of a prey", Choice).above(0.0, 10.0),
        Param::new(
            "contest_slip_rate",
            "1/s",
            "hazard that a prey gripped by two robots slips from one of them while either pulls",
            Choice,
        )
        .range(0.0, 100.0),
        Param::new(
            "grip_radius",
            "m",
            "farthest from the centre a prey can be gripped (beyond, it lies against the wall)",
            Thesis,
        )
        .above(0.0, 1000.0),
        Param::new(
            "shove",
            "",
            "fraction of a body's move, along the line of contact, that pushes a free prey it runs into",
            Choice,
        )
        .range(0.0, 1.0),
    ];

    /// The annulus against the arena and the number of prey against the run's length
    /// are the configuration's checks.
    fn check(&self, c: &Check) -> Result<(), RangeError> {
        let mut free_from = 0.0;
        for (k, s) in self.schedule.iter().enumerate() {
            let key = |f: &str| format!("schedule[{k}].{f}");
            if !(s.from.is_finite() && s.from >= free_from && s.from <= 1e8) {
                let allowed = if k == 0 {
                    "must be a time from 0 to 100000000 s".to_string()
                } else {
                    format!("must be a time from {free_from} s (where the change before it ends) to 100000000 s")
                };
                return Err(c.fail(&key("from"), s.from, &allowed));
            }
            if !(s.rate.is_finite() && (0.0..=100_000.0).contains(&s.rate)) {
                return Err(c.fail(&key("rate"), s.rate, "must be a rate from 0 to 100000 prey per second"));
            }
            if !(s.ramp.is_finite() && (0.0..=1e8).contains(&s.ramp)) {
                return Err(c.fail(&key("ramp"), s.ramp, "must be from 0 to 100000000 s"));
            }
            free_from = s.from + s.ramp;
        }
        for (k, b) in self.bursts.iter().enumerate() {
            if !(b.at.is_finite() && (0.0..=1e8).contains(&b.at)) {
                return Err(c.fail(&format!("bursts[{k}].at"), b.at, "must be a time from 0 to 100000000 s"));
            }
            if b.count > 100_000 {
                return Err(c.fail(&format!("bursts[{k}].count"), b.count, "must be at most 100000 prey"));
            }
        }
        if let Some(q) = &self.patch {
            let c = c.sub("patch");
            if !(q.angle.is_finite() && (-360.0..=360.0).contains(&q.angle)) {
                return Err(c.fail("angle", q.angle, "must be from -360 to 360 degrees"));
            }
            if !(q.width.is_finite() && q.width > 0.0 && q.width < 360.0) {
                return Err(c.fail("width", q.width, "must be above 0 and below 360 degrees"));
            }
            if !(q.weight.is_finite() && (0.0..=1e6).contains(&q.weight)) {
                return Err(c.fail("weight", q.weight, "must be from 0 to 1000000"));
            }
            if !(q.speed.is_finite() && (-360.0..=360.0).contains(&q.speed)) {
                return Err(c.fail("speed", q.speed, "must be from -360 to 360 degrees per second"));
            }
        }
        if self.inner_radius >= self.outer_radius {
            return Err(c.fail(
                "inner_radius",
                self.inner_radius,
                &format!("must be less than {} ({})", c.key("outer_radius"), self.outer_radius),
            ));
        }
        Ok(())
    }
}

impl Params for BodyParams {
    const PARAMS: &'static [Param] = &[
        Param::new("radius", "m", "contact radius of the body (an 18 cm robot)", Thesis).above(0.0, 10.0),
        Param::new("top_speed", "m/s", "top speed of the tracks", Thesis).above(0.0, 2.0),
        Param::new("turn_rate", "°/s", "turning rate on the spot at full speed (180° in 3 s)", Thesis).above(0.0, 3600.0),
        Param::new(
            "drag_turn_factor",
            "",
            "turning rate while dragging a prey, as a fraction of turn_rate (LeavePrey's 8.75 s turn ends at about 90°)",
            Thesis,
        ).above(0.0, 1.0),
        Param::new("gripper_time", "s", "time for the gripper to go from fully open to fully closed", Thesis).range(0.1, 3600.0),
        Param::new("grip_depth", "m", "how far in front of the body a prey may be and still be gripped", Choice).range(0.0, 1.0),
        Param::new("grip_half_width", "m", "how far off the robot's axis a prey may be and still be gripped", Choice).above(0.0, 1.0),
        Param::new("motion_noise", "", "standard deviation of the per-step relative error of the track speeds", Choice).range(0.0, 0.5),
    ];

    fn check(&self, _: &Check) -> Result<(), RangeError> {
        Ok(())
    }
}

impl Params for FrontSensorParams {
    const PARAMS: &'static [Param] = &[
        Param::new("white", "reading", "reading of the white floor and walls from the sensor's own LED", Choice)
            .range(0.0, READING_MAX),
        Param::new("black", "reading", "reading with a black object covering the whole view", Choice)
            .range(0.0, READING_MAX),
        Param::new("half_distance", "m", "distance at which a black object's coverage of the view halves", Choice)
            .above(0.0, 10.0),
        Param::new("half_angle", "°", "bearing off the axis at which coverage halves", Choice).above(0.0, 90.0),
        Param::new(
            "range",
            "m",
            "objects farther than this are not seen at all (black is seen reliably 15–20 cm ahead)",
            Choice,
        )
        .above(0.0, 10.0),
        Param::new(
            "robot_darkness",
            "",
            "how dark another robot's body and shadow look, relative to a black prey",
            CalibratedColony,
        )
        .range(0.0, 1.0),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        if self.white <= self.black {
            return Err(c.fail("white", self.white, &format!("must exceed {} ({})", c.key("black"), self.black)));
        }
        Ok(())
    }
}

impl Params for CalibrationPoses {
    const PARAMS: &'static [Param] = &[
        Param::new("front_distance", "m", "distance of the robot from the centre in the B_T and P_T poses", Choice).range(0.0, 1000.0),
        Param::new(
            "prey_ahead",
            "m",
            "distance of the prey ahead in the P_T pose, sensor to the prey's near side (the thesis's 20 cm, robot centre to prey centre)",
            CalibratedE0,
        ).above(0.0, 10.0),
        Param::new(
            "nest_distance",
            "m",
            "distance of the robot from the nest centre in the N_T pose, its back to the light",
            Choice,
        ).range(0.0, 1000.0),
        Param::new("samples", "", "samples averaged in each pose", Choice).range(1.0, 10000.0),
    ];

    /// The poses against the arena and the nest are the configuration's checks.
    fn check(&self, _: &Check) -> Result<(), RangeError> {
        Ok(())
    }
}
