//! Throughput benchmarks, in robot-seconds simulated per wall-second.
//!
//! A robot-second is one robot simulated for one second (ten control cycles with their
//! world steps). A measurement gives the figure for the whole process, on the threads it
//! was given; over the threads, it is the figure per core.

use crate::config::{Checked, Config};
use crate::run::{RunOptions, run};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The `--set` overrides that put `robots` robots on `base` at the thesis's density: the
/// arena, nest, light, prey annulus and calibration poses scaled by √(robots/4) in length
/// (so the area per robot is the thesis's), the prey rate by robots/4, the distances the
/// controller assumes scaled with the arena, and the robots starting spread over the whole
/// nest. What `--thesis-density N` adds after the other overrides, so that the manifest
/// names each value it changed.
pub fn thesis_density_sets(base: &Config, robots: u32) -> Vec<String> {
    let s = (robots as f64 / 4.0).sqrt();
    // `{:?}` writes the shortest text that reads back as the same f64, always as a float.
    let set = |key: &str, v: f64| format!("{key}={v:?}");
    let radius = base.arena.radius * s;
    let nest = base.arena.nest_radius * s;
    vec![
        format!("colony.robots={robots}"),
        "colony.members=[]".to_string(),
        set("arena.radius", radius),
        set("arena.nest_radius", nest),
        set("light.back_falloff", base.light.back_falloff * s),
        set("light.front_falloff", base.light.front_falloff * s),
        set("prey.inner_radius", base.prey.inner_radius * s),
        set("prey.outer_radius", (base.prey.outer_radius * s).min(radius - base.prey.radius)),
        set("prey.rate", base.prey.rate * robots as f64 / 4.0),
        set("calibration.front_distance", base.calibration.front_distance * s),
        set("calibration.nest_distance", base.calibration.nest_distance * s),
        set("controller.switch_distance", base.controller.switch_distance * s),
        set("controller.t_l", base.controller.t_l * s),
        // Spread over the whole nest, so that they start at the same density whatever
        // their number (a ring packed at the thesis's spacing would make a solid crowd).
        set("colony.start_inner", 0.0),
        set("colony.start_outer", nest - base.body.radius),
    ]
}

/// `base` with [`thesis_density_sets`] applied: `robots` robots at the thesis's density
/// (not range-checked: [`Checked::new`] does that).
pub fn at_thesis_density(base: &Config, robots: u32) -> Config {
    let mut table: toml::Table = base.to_toml().parse().expect("a configuration's TOML parses");
    for set in thesis_density_sets(base, robots) {
        crate::config::apply_set(&mut table, &set).expect("the density's overrides are well formed");
    }
    crate::config::from_table(table, "thesis density").expect("the density's overrides name keys of a configuration")
}

/// `config` with its robots starting spread over the whole arena instead of over the nest:
/// at the thesis's density ([`at_thesis_density`]), the same area per robot with far less
/// crowding. What `bench --spread` measures, to tell what a colony's crowding costs from
/// how the simulator's own cost grows with the number of robots.
pub fn spread_over_arena(mut config: Config) -> Config {
    config.colony.start_inner = 0.0;
    config.colony.start_outer = preyswarm_world::world::start_limit(config.arena.radius, config.body.radius);
    config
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

/// Runs `config` on `threads` threads with seeds 1, 2, … until at least `min_wall_s` wall
/// seconds have passed, without recording time series, and measures the throughput.
pub fn measure(label: &str, config: &Checked, threads: usize, min_wall_s: f64) -> Result<Measurement, crate::RunError> {
    let start = Instant::now();
    let mut robot_seconds = 0.0;
    let mut runs = 0u32;
    loop {
        runs += 1;
        let r = run(config, runs as u64, RunOptions { timeseries: false, threads, ..RunOptions::default() })?;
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

/// Where a configuration's steps spend their wall time ([`measure_phases`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseProfile {
    /// The time in each part of the steps, in seconds.
    pub phases: crate::step::StepPhases,
    /// The steps' whole time, in seconds.
    pub steps_s: f64,
    /// Robot-seconds simulated.
    pub robot_seconds: f64,
}

impl PhaseProfile {
    /// Nanoseconds per robot-second in the control cycles, the grids, the moves, sensing,
    /// and the rest of the steps (the run's own bookkeeping: activity, time).
    pub fn ns_per_robot_second(&self) -> [f64; 5] {
        let p = &self.phases;
        let parts = [p.control_s, p.world.grids_s, p.world.moves_s, p.world.sensing_s];
        let rest = self.steps_s - parts.iter().sum::<f64>();
        let [c, g, m, s] = parts;
        [c, g, m, s, rest].map(|t| 1e9 * t / self.robot_seconds)
    }
}

/// Runs `config` on `threads` threads with seeds 1, 2, … until at least `min_wall_s` wall
/// seconds have passed, as [`measure`] does, timing each part of every step
/// ([`crate::Sim::count_phase_times`]) and the steps as a whole (not the set-up or the end).
pub fn measure_phases(config: &Checked, threads: usize, min_wall_s: f64) -> Result<PhaseProfile, crate::RunError> {
    let start = Instant::now();
    let threads = preyswarm_world::Threads::new(threads).map_err(crate::RunError::Threads)?;
    let cycles = config.cycles();
    let mut total = PhaseProfile::default();
    for seed in 1.. {
        let mut sim = crate::Sim::on_threads(config, seed, threads.clone())?;
        sim.count_phase_times();
        let t = Instant::now();
        for _ in 0..cycles {
            sim.step();
        }
        total.steps_s += t.elapsed().as_secs_f64();
        total.phases += sim.phase_times().expect("counted since the set-up");
        total.robot_seconds += config.colony.robots as f64 * cycles as f64 / preyswarm_robot::CYCLES_PER_S as f64;
        if start.elapsed().as_secs_f64() >= min_wall_s {
            break;
        }
    }
    Ok(total)
}

/// Two colonies' costs per robot-second, measured in turn ([`measure_interleaved`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Interleaved {
    /// The steps' wall time per robot-second of the smaller colony and of the larger, in
    /// nanoseconds.
    pub ns_per_robot_second: [f64; 2],
    /// Robot-seconds each simulated.
    pub robot_seconds: [f64; 2],
    /// Runs of each begun (the last of the smaller may be cut short).
    pub runs: [u64; 2],
    /// Where each colony's steps spent that time, timed in the same stretches: how each
    /// part's cost grows with the colony, as `--phases` gives it with `--interleave`.
    pub phases: [PhaseProfile; 2],
}

/// Steps of the larger colony per turn in [`measure_interleaved`]: about a tenth of a
/// second of wall time at 10⁵ robots, short beside the machine's changes of load.
pub const INTERLEAVE_STEPS: u64 = 10;

/// Steps `small` and `big` (the colony with more robots) in turn on `threads` threads:
/// [`INTERLEAVE_STEPS`] steps of the larger, then as many robot-steps of the smaller, each in
/// whole runs with seeds 1, 2, …, until the larger has run whole runs for at least
/// `min_wall_s` wall seconds (and at least one). The two costs per robot-second, of the
/// steps alone as [`measure_phases`] times them (not the set-up or the end), are then
/// measured in the same stretches of a shared machine: their ratio is how the cost grows
/// with the colony, whatever the machine's load does meanwhile. Each part of the steps is
/// timed too ([`Interleaved::phases`]).
pub fn measure_interleaved(
    small: &Checked,
    big: &Checked,
    threads: usize,
    min_wall_s: f64,
) -> Result<Interleaved, crate::RunError> {
    let threads = preyswarm_world::Threads::new(threads).map_err(crate::RunError::Threads)?;
    let configs = [small, big];
    let sizes = configs.map(|c| u64::from(c.colony.robots));
    let cycles = configs.map(|c| c.cycles());
    let mut sims: [Option<(crate::Sim, u64)>; 2] = [None, None];
    let (mut wall, mut out) = ([0.0; 2], Interleaved::default());
    loop {
        // The larger colony's turn ends early where its run does; the smaller then makes as
        // many robot-steps as it did.
        let mut turn = INTERLEAVE_STEPS * sizes[1];
        for k in [1, 0] {
            let mut robot_steps = 0;
            while robot_steps < turn {
                let (sim, done) = match &mut sims[k] {
                    Some(s) => s,
                    empty => {
                        out.runs[k] += 1;
                        let mut sim = crate::Sim::on_threads(configs[k], out.runs[k], threads.clone())?;
                        sim.count_phase_times();
                        empty.insert((sim, 0))
                    }
                };
                let t = Instant::now();
                sim.step();
                wall[k] += t.elapsed().as_secs_f64();
                *done += 1;
                robot_steps += sizes[k];
                if *done == cycles[k] {
                    out.phases[k].phases += sim.phase_times().expect("counted since the set-up");
                    sims[k] = None;
                    if k == 1 {
                        break;
                    }
                }
            }
            turn = robot_steps;
            out.robot_seconds[k] += robot_steps as f64 / preyswarm_robot::CYCLES_PER_S as f64;
        }
        if sims[1].is_none() && wall[1] >= min_wall_s {
            break;
        }
    }
    out.ns_per_robot_second = [0, 1].map(|k| 1e9 * wall[k] / out.robot_seconds[k]);
    for k in [0, 1] {
        // The smaller colony's last run may be cut short: its steps count too.
        if let Some((sim, _)) = &sims[k] {
            out.phases[k].phases += sim.phase_times().expect("counted since the set-up");
        }
        (out.phases[k].steps_s, out.phases[k].robot_seconds) = (wall[k], out.robot_seconds[k]);
    }
    Ok(out)
}

/// The floor a swarm step can reach, written for the benchmark: the least any simulator of
/// these robots must do each 100 ms step, with none of preyswarm's sensing, control or
/// prey. Robots are points of `radius` in a disc, in structure-of-arrays `f64`; each step
/// integrates their motion (straight at top speed, a small random turn), rebuilds a
/// uniform grid (a counting sort by cell, which also stores the robots cell after cell, so
/// that neighbours are near in memory at any size), resolves contacts in the 3×3 cells
/// around each robot (pushing overlapping pairs apart), and queries the front cone (the
/// nearest robot within the front sensor's range and half-angle). Its cost per robot-step
/// is the limit a real step is compared with, measured in the same run.
#[derive(Clone, Debug)]
pub struct MinimalSwarm {
    x: Vec<f64>,
    y: Vec<f64>,
    heading: Vec<f64>,
    next_x: Vec<f64>,
    next_y: Vec<f64>,
    next_heading: Vec<f64>,
    seen: Vec<f32>,
    cell_of: Vec<u32>,
    start: Vec<u32>,
    fill: Vec<u32>,
    /// Each robot's cell as the sort stores it (then swapped into `cell_of`).
    sorted_cell: Vec<u32>,
    side: usize,
    cell: f64,
    arena: f64,
    radius: f64,
    rng: rand_xoshiro::Xoshiro256PlusPlus,
}

/// The front sensor's range and half-angle the minimal step's cone query uses (the
/// defaults of `[front_sensor]`).
const CONE: (f64, f64) = (0.35, 22.0);

impl MinimalSwarm {
    /// `robots` robots of `radius` spread over a disc of radius `arena` (metres).
    pub fn new(robots: usize, arena: f64, radius: f64, seed: u64) -> MinimalSwarm {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let (mut x, mut y, mut heading) =
            (Vec::with_capacity(robots), Vec::with_capacity(robots), Vec::with_capacity(robots));
        for _ in 0..robots {
            let r = (arena - radius) * rng.random::<f64>().sqrt();
            let a = std::f64::consts::TAU * rng.random::<f64>();
            x.push(r * a.cos());
            y.push(r * a.sin());
            heading.push(std::f64::consts::TAU * rng.random::<f64>());
        }
        let cell = (2.0 * radius).max(CONE.0);
        let side = ((2.0 * arena / cell).ceil() as usize).max(1);
        MinimalSwarm {
            next_x: x.clone(),
            next_y: y.clone(),
            next_heading: heading.clone(),
            x,
            y,
            heading,
            seen: vec![0.0; robots],
            cell_of: vec![0; robots],
            start: vec![0; side * side + 1],
            fill: vec![0; side * side + 1],
            sorted_cell: vec![0; robots],
            side,
            cell,
            arena,
            radius,
            rng,
        }
    }

    fn cell_index(&self, x: f64, y: f64) -> usize {
        let c = |v: f64| (((v + self.arena) / self.cell) as usize).min(self.side - 1);
        c(y) * self.side + c(x)
    }

    /// One 100 ms step of every robot.
    pub fn step(&mut self) {
        use rand::RngExt;
        let (dt, speed) = (0.1, 0.12);
        let n = self.x.len();
        // Integration, kept inside the arena.
        let limit = self.arena - self.radius;
        for i in 0..n {
            self.heading[i] += 0.2 * (self.rng.random::<f64>() - 0.5);
            let (s, c) = self.heading[i].sin_cos();
            let (mut x, mut y) = (self.x[i] + speed * dt * c, self.y[i] + speed * dt * s);
            let d = x.hypot(y);
            if d > limit {
                (x, y) = (x * limit / d, y * limit / d);
                self.heading[i] += std::f64::consts::PI;
            }
            self.x[i] = x;
            self.y[i] = y;
        }
        // Grid rebuild: a counting sort of the robots by cell, which also stores them in
        // that order, so that a cell's robots are contiguous and neighbours near in memory.
        self.start.iter_mut().for_each(|s| *s = 0);
        for i in 0..n {
            let k = self.cell_index(self.x[i], self.y[i]);
            self.cell_of[i] = k as u32;
            self.start[k + 1] += 1;
        }
        for k in 1..self.start.len() {
            self.start[k] += self.start[k - 1];
        }
        self.fill.copy_from_slice(&self.start);
        for i in 0..n {
            let k = self.cell_of[i] as usize;
            let at = self.fill[k] as usize;
            self.fill[k] += 1;
            self.next_x[at] = self.x[i];
            self.next_y[at] = self.y[i];
            self.next_heading[at] = self.heading[i];
            self.sorted_cell[at] = k as u32;
        }
        std::mem::swap(&mut self.x, &mut self.next_x);
        std::mem::swap(&mut self.y, &mut self.next_y);
        std::mem::swap(&mut self.heading, &mut self.next_heading);
        std::mem::swap(&mut self.cell_of, &mut self.sorted_cell);
        // Contacts and the front cone, from the 3×3 cells around each robot.
        let (min_d2, range2, cos_half) = ((2.0 * self.radius).powi(2), CONE.0 * CONE.0, CONE.1.to_radians().cos());
        for i in 0..n {
            let (xi, yi) = (self.x[i], self.y[i]);
            let (hs, hc) = self.heading[i].sin_cos();
            let (cx, cy) = (self.cell_of[i] as usize % self.side, self.cell_of[i] as usize / self.side);
            let (mut px, mut py, mut nearest) = (0.0, 0.0, f64::INFINITY);
            for gy in cy.saturating_sub(1)..=(cy + 1).min(self.side - 1) {
                for gx in cx.saturating_sub(1)..=(cx + 1).min(self.side - 1) {
                    let k = gy * self.side + gx;
                    for j in self.start[k] as usize..self.start[k + 1] as usize {
                        if j == i {
                            continue;
                        }
                        let (dx, dy) = (self.x[j] - xi, self.y[j] - yi);
                        let d2 = dx * dx + dy * dy;
                        if d2 < min_d2 && d2 > 0.0 {
                            let d = d2.sqrt();
                            let push = 0.5 * (2.0 * self.radius - d) / d;
                            px -= dx * push;
                            py -= dy * push;
                        }
                        if d2 < range2 && d2 < nearest && dx * hc + dy * hs >= d2.sqrt() * cos_half {
                            nearest = d2;
                        }
                    }
                }
            }
            self.next_x[i] = xi + px;
            self.next_y[i] = yi + py;
            self.seen[i] = if nearest.is_finite() { nearest.sqrt() as f32 } else { f32::INFINITY };
        }
        std::mem::swap(&mut self.x, &mut self.next_x);
        std::mem::swap(&mut self.y, &mut self.next_y);
    }

    /// How many robots see another in their front cone now (for tests).
    pub fn seeing(&self) -> usize {
        self.seen.iter().filter(|s| s.is_finite()).count()
    }

    /// Positions now (for tests).
    pub fn positions(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x.iter().copied().zip(self.y.iter().copied())
    }
}

/// Runs the minimal step on as many robots, in the same arena, as `config` for
/// `config.run.duration` simulated seconds at a time until `min_wall_s` have passed.
pub fn measure_minimal(label: &str, config: &Checked, min_wall_s: f64) -> Measurement {
    let n = config.colony.robots;
    let steps = config.cycles();
    let start = Instant::now();
    let (mut runs, mut robot_seconds) = (0u32, 0.0);
    loop {
        runs += 1;
        let mut s = MinimalSwarm::new(n as usize, config.arena.radius, config.body.radius, runs as u64);
        for _ in 0..steps {
            s.step();
        }
        std::hint::black_box(s.seeing());
        robot_seconds += n as f64 * config.run.duration;
        let wall = start.elapsed().as_secs_f64();
        if wall >= min_wall_s {
            return Measurement { label: label.to_string(), robots: n, runs, robot_seconds, wall_s: wall };
        }
    }
}

/// The process's resident set now, in bytes (Linux; `None` elsewhere).
pub fn resident_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// The process's peak resident set since the last [`reset_peak`], in bytes (Linux).
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Resets the peak resident set to the present one (Linux; a no-op elsewhere).
pub fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// What one run of a configuration costs besides its steps: peak memory per robot, and
/// the wall time of its set-up and of its end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// The process's peak resident set during the run, less its resident set before, over
    /// the robots, in bytes (`None` where the system does not say). Measured in a fresh
    /// process, it is the run's own: memory an earlier run freed would hide part of it.
    pub bytes_per_robot: Option<f64>,
    /// Building the run: the robots' traits, poses and calibration, the prey schedule, the
    /// world and its first sense, in seconds.
    pub setup_s: f64,
    /// The run's end: every log uploaded, the result gathered, and all of it freed, in
    /// seconds.
    pub teardown_s: f64,
    /// How crowded the colony was: [`preyswarm_world::World::crowding`] (the mean number
    /// of other robots within the front sensor's reach of a robot) averaged over the run's
    /// whole seconds. A step's sensing and contacts cost more per robot the larger it is.
    pub crowding: f64,
}

/// Runs `config` with seed 1 for its duration on `threads` threads, as a run without time
/// series does, and measures its [`Footprint`].
pub fn footprint(config: &Checked, threads: usize) -> Result<Footprint, crate::RunError> {
    reset_peak();
    let before = resident_bytes();
    let t0 = Instant::now();
    let threads = preyswarm_world::Threads::new(threads).map_err(crate::RunError::Threads)?;
    let mut sim = crate::Sim::on_threads(config, 1, threads)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let cycles = config.cycles();
    let (mut crowding, mut seconds) = (0.0, 0u32);
    for cycle in 1..=cycles {
        sim.step();
        if cycle % preyswarm_robot::CYCLES_PER_S as u64 == 0 {
            crowding += sim.world.crowding();
            seconds += 1;
        }
    }
    let crowding = if seconds > 0 { crowding / seconds as f64 } else { sim.world.crowding() };
    let t1 = Instant::now();
    let result = crate::run::gather(sim, config, 1, cycles, crate::config::Stop::Duration, None);
    std::hint::black_box(result.prey_retrieved);
    let peak = peak_resident_bytes();
    drop(result);
    let teardown_s = t1.elapsed().as_secs_f64();
    let bytes_per_robot = before.zip(peak).map(|(b, p)| p.saturating_sub(b) as f64 / config.colony.robots as f64);
    Ok(Footprint { bytes_per_robot, setup_s, teardown_s, crowding })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two(a: (f64, f64, f64), b: (f64, f64, f64)) -> MinimalSwarm {
        let mut s = MinimalSwarm::new(2, 1.2, 0.09, 1);
        (s.x, s.y, s.heading) = (vec![a.0, b.0], vec![a.1, b.1], vec![a.2, b.2]);
        s
    }

    #[test]
    fn the_minimal_step_pushes_overlapping_robots_apart_and_sees_only_ahead() {
        // 10 cm apart (bodies of 9 cm overlap by 8 cm), both heading +x: after a step they
        // are further apart, and only the one behind sees the other.
        let mut s = two((0.0, 0.0, 0.0), (0.10, 0.0, 0.0));
        s.step();
        let p: Vec<(f64, f64)> = s.positions().collect();
        assert!(p[1].0 - p[0].0 > 0.15, "{p:?}");
        assert!(s.seen[0].is_finite() && s.seen[1].is_infinite(), "{:?}", s.seen);
        // Far apart: no push, nobody seen.
        let mut s = two((-0.8, 0.0, 0.0), (0.8, 0.0, std::f64::consts::PI));
        s.step();
        assert_eq!(s.seeing(), 0);
        // The same seed, the same swarm, stored cell after cell.
        let run = || {
            let mut s = MinimalSwarm::new(500, 5.0, 0.09, 3);
            (0..50).for_each(|_| s.step());
            assert!(s.cell_of.windows(2).all(|w| w[0] <= w[1]), "stored in cell order");
            let mut cells = s.cell_of.clone();
            cells.dedup();
            assert!(cells.len() > 50, "over many cells: {}", cells.len());
            s.positions().collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn at_the_thesis_density_each_robot_has_the_thesis_area_and_prey_rate() {
        let base = crate::Loaded::preset("thesis-efficiency", &[]).unwrap().config.into_inner();
        let per_robot =
            |c: &Config| (c.arena.radius.powi(2) / c.colony.robots as f64, c.prey.rate / c.colony.robots as f64);
        for n in [1u32, 7, 2000, 1_000_000] {
            let c = at_thesis_density(&base, n);
            let ((a, r), (a0, r0)) = (per_robot(&c), per_robot(&base));
            assert!((a / a0 - 1.0).abs() < 1e-12 && (r / r0 - 1.0).abs() < 1e-12, "{n}: {a} {r} against {a0} {r0}");
            assert_eq!(c.colony.start_outer, c.arena.nest_radius - c.body.radius);
            assert!((c.controller.t_l / c.arena.radius - base.controller.t_l / base.arena.radius).abs() < 1e-12);
        }
        // Four robots: the thesis's own arena, only their start spread over the nest.
        let mut four = at_thesis_density(&base, 4);
        assert_ne!(four, base);
        (four.colony.start_inner, four.colony.start_outer) = (base.colony.start_inner, base.colony.start_outer);
        four.colony.members.clone_from(&base.colony.members);
        assert_eq!(four, base);
        // Through the command line's path, the overrides load to the same configuration.
        let sets = thesis_density_sets(&base, 10_001);
        let loaded = crate::Loaded::preset("thesis-efficiency", &sets).unwrap();
        assert_eq!(*loaded.config, at_thesis_density(&base, 10_001));
    }

    #[test]
    fn timing_the_parts_of_a_step_changes_nothing_and_accounts_for_the_steps() {
        // Enough robots to store their bodies in space order, on two threads.
        let base = crate::Loaded::preset("thesis-efficiency", &[]).unwrap().config.into_inner();
        let mut c = at_thesis_density(&base, 5000);
        c.run.duration = 2.0;
        let c = Checked::new(c, "test").unwrap();
        let threads = preyswarm_world::Threads::new(2).unwrap();
        let (mut timed, mut plain) =
            (crate::Sim::on_threads(&c, 3, threads.clone()).unwrap(), crate::Sim::on_threads(&c, 3, threads).unwrap());
        timed.count_phase_times();
        for _ in 0..60 {
            timed.step();
            plain.step();
            assert_eq!(timed.readings(), plain.readings());
            assert_eq!(timed.commands(), plain.commands());
        }
        assert!((0..5000).all(|i| timed.world.robot(i) == plain.world.robot(i)));
        assert_eq!(plain.phase_times(), None);
        let p = timed.phase_times().unwrap();
        assert!([p.control_s, p.world.grids_s, p.world.moves_s, p.world.sensing_s].iter().all(|&t| t > 0.0), "{p:?}");
        // Over whole runs: every part took time, and together no more than the steps.
        let mut small = base.clone();
        small.run.duration = 30.0;
        let small = Checked::new(small, "test").unwrap();
        let prof = measure_phases(&small, 1, 0.05).unwrap();
        let ns = prof.ns_per_robot_second();
        assert!(ns[..4].iter().all(|&x| x > 0.0) && ns[4] >= 0.0, "{ns:?}");
        let runs = prof.robot_seconds / (4.0 * 30.0);
        assert!(runs >= 1.0 && runs.fract() == 0.0, "{runs}");
    }

    #[test]
    fn two_colonies_measured_in_turn_simulate_as_many_robot_seconds_in_whole_runs() {
        let config = |n: u32, duration: &str| {
            let set = format!("run.duration={duration}");
            let c = crate::Loaded::preset("thesis-efficiency", &[set]).unwrap().config.into_inner();
            Checked::new(at_thesis_density(&c, n), "test").unwrap()
        };
        // Runs of 50 steps, and of 51 (not a whole number of turns).
        for (duration, robot_seconds) in [("5", 1000.0), ("5.1", 1020.0)] {
            let (small, big) = (config(20, duration), config(200, duration));
            let m = measure_interleaved(&small, &big, 1, 0.0).unwrap();
            // One whole run of the larger colony (nothing asked for more), and as many
            // robot-steps of the smaller: ten whole runs of 20 robots for one of 200.
            assert_eq!(m.robot_seconds, [robot_seconds; 2], "{duration} s");
            assert_eq!(m.runs, [10, 1], "{duration} s");
            assert!(m.ns_per_robot_second.iter().all(|&ns| ns > 0.0), "{m:?}");
            // The parts of the same steps, for each colony: each took time, and together no
            // more than the steps.
            for (p, ns) in m.phases.iter().zip(m.ns_per_robot_second) {
                assert_eq!((p.robot_seconds, 1e9 * p.steps_s / p.robot_seconds), (robot_seconds, ns));
                let parts = p.ns_per_robot_second();
                assert!(parts[..4].iter().all(|&x| x > 0.0) && parts[4] >= 0.0, "{parts:?}");
            }
        }
    }

    #[test]
    fn a_spread_colony_starts_over_the_whole_arena_and_is_less_crowded() {
        let base = crate::Loaded::preset("thesis-efficiency", &[]).unwrap().config.into_inner();
        for n in [100u32, 20_000] {
            let nest = at_thesis_density(&base, n);
            let spread = spread_over_arena(nest.clone());
            // Only where they start differs.
            let mut same = spread.clone();
            same.colony.start_outer = nest.colony.start_outer;
            assert_eq!(same, nest);
            let start = |c: &Config| {
                let sim = crate::Sim::new(&Checked::new(c.clone(), "test").unwrap(), 1).unwrap();
                let far = (0..n as usize).map(|i| sim.world.robot(i).pos.norm()).fold(0.0, f64::max);
                (far, sim.world.crowding())
            };
            let ((far_nest, crowd_nest), (far_spread, crowd_spread)) = (start(&nest), start(&spread));
            assert!(far_nest <= nest.arena.nest_radius, "{n}: {far_nest}");
            // Out to the wall: as far as a start may be, less a spacing.
            let wall = preyswarm_world::world::start_limit(nest.arena.radius, nest.body.radius);
            assert!(far_spread <= wall && far_spread > wall - 0.2, "{n}: {far_spread} against {wall}");
            assert!(crowd_spread < 0.5 * crowd_nest, "{n}: {crowd_spread} against {crowd_nest}");
        }
    }
}
