//! Throughput benchmarks, in robot-seconds simulated per wall-second.
//!
//! A robot-second is one robot simulated for one second (ten control cycles with their
//! world steps). The figure is per thread: every run here is single-threaded, so it is
//! also the figure per core.

use crate::config::{Checked, Config};
use crate::run::{RunOptions, run};
use std::time::Instant;

/// A configuration of `robots` robots at the thesis's density: the arena, nest, light,
/// prey annulus and calibration poses scaled by √(robots/4) in length (so the area per
/// robot is the thesis's), the prey rate by robots/4, the distances the controller
/// assumes scaled with the arena, and the robots starting spread over the whole nest.
pub fn at_thesis_density(base: &Config, robots: u32) -> Config {
    let s = (robots as f64 / 4.0).sqrt();
    let mut c = base.clone();
    c.colony.robots = robots;
    c.colony.members = Vec::new();
    c.arena.radius *= s;
    c.arena.nest_radius *= s;
    c.light.back_falloff *= s;
    c.light.front_falloff *= s;
    c.prey.inner_radius *= s;
    c.prey.outer_radius = (c.prey.outer_radius * s).min(c.arena.radius - c.prey.radius);
    c.prey.rate *= robots as f64 / 4.0;
    c.calibration.front_distance *= s;
    c.calibration.nest_distance *= s;
    c.controller.switch_distance *= s;
    c.controller.t_l *= s;
    // Spread the robots over the whole nest, so that they start at the same density
    // whatever their number (a ring packed at the thesis's spacing would make a solid crowd).
    c.colony.start_inner = 0.0;
    c.colony.start_outer = c.arena.nest_radius - c.body.radius;
    c
}

/// One benchmark measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// What was run.
    pub label: String,
    /// Robots per run.
    pub robots: u32,
    /// Runs made.
    pub runs: u32,
    /// Robot-seconds simulated in all.
    pub robot_seconds: f64,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

impl Measurement {
    /// Robot-seconds per wall-second.
    pub fn rate(&self) -> f64 {
        self.robot_seconds / self.wall_s
    }
    /// Wall nanoseconds per robot-second.
    pub fn ns_per_robot_second(&self) -> f64 {
        1e9 * self.wall_s / self.robot_seconds
    }
}

/// Runs `config` with seeds 1, 2, … until at least `min_wall_s` wall seconds have passed,
/// without recording time series, and measures the throughput.
pub fn measure(label: &str, config: &Checked, min_wall_s: f64) -> Result<Measurement, crate::RunError> {
    let start = Instant::now();
    let mut robot_seconds = 0.0;
    let mut runs = 0u32;
    loop {
        runs += 1;
        let r = run(config, runs as u64, RunOptions { timeseries: false, ..RunOptions::default() })?;
        robot_seconds += r.robot_cycles as f64 / preyswarm_robot::CYCLES_PER_S as f64;
        let wall = start.elapsed().as_secs_f64();
        if wall >= min_wall_s {
            return Ok(Measurement {
                label: label.to_string(),
                robots: config.colony.robots,
                runs,
                robot_seconds,
                wall_s: wall,
            });
        }
    }
}
