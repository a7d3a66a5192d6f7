//! `preyswarm view`: a browser viewer served from 127.0.0.1.
//!
//! The simulation runs in a thread of its own and publishes a snapshot after each slice
//! of work; requests only copy the latest snapshot, so a closed, slow or stalled page never
//! holds up the simulation, and any number of pages can watch. The simulation works in
//! slices of about 20 ms, so no request waits longer for the lock. Every asset is compiled
//! into the binary; the only files ever read are the replay directory's `manifest.json`,
//! `trajectory.bin`, `events.csv`, `summary.json` and `robot_summary.csv`, under fixed
//! names, regular files only.
//!
//! Only its own page and its own user may use it: a request whose `Host` is not the
//! loopback address it serves is refused (DNS rebinding), and a control must be JSON, come
//! from no other origin, and carry the session's token, which only the served page holds.

use anyhow::{Context, Result};
use preyswarm_http::{self as http, Guard, Request, Response};
use preyswarm_robot::{CYCLES_PER_S, RuleKind, State, seconds};
use preyswarm_robot::{Event, EventKind};
use preyswarm_sim::config::{Checked, Config, Loaded};
use preyswarm_sim::record::RecordingIndex;
use preyswarm_sim::tally::Trips;
use preyswarm_sim::{Sim, robot_name};
use preyswarm_study::logs::{parse_events_from, robot_traits, summary_lists_robots};
use preyswarm_world::Threads;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant};

const PAGE: &str = include_str!("view.html");
/// The most cycles waiting to be simulated.
const MAX_PENDING: u64 = 1_000_000;
/// The most robots a live view may have.
const MAX_ROBOTS: u32 = 1_000_000;
/// The most robots the page draws one by one; a larger colony is drawn as a heat map.
const MAX_DRAWN: usize = 2000;
/// The side of the heat map's square grid over the arena, in cells.
const HEAT_CELLS: usize = 128;
/// The heat map's layers: the robots in each of the five states (by `State::index`),
/// then the prey.
const HEAT_LAYERS: usize = 6;
/// Bins of the P_l histogram drawn for a large colony, 0.001 wide from 0; the last
/// holds every P_l from 0.059 up.
const PL_BINS: usize = 60;

fn viewable(c: &Config) -> Result<(), String> {
    if c.colony.robots > MAX_ROBOTS {
        return Err(format!("the viewer shows at most {MAX_ROBOTS} robots (colony.robots = {})", c.colony.robots));
    }
    Ok(())
}

/// The cell of the heat map holding (x, y) in an arena of this radius. The grid covers
/// the arena's bounding square, row 0 at its top (y = +radius), column 0 at its left; a
/// point on or beyond an edge is in the edge's cell.
fn heat_cell(x: f64, y: f64, radius: f64) -> usize {
    let g = HEAT_CELLS as f64;
    let col = ((x + radius) / (2.0 * radius) * g).floor().clamp(0.0, g - 1.0) as usize;
    let row = ((radius - y) / (2.0 * radius) * g).floor().clamp(0.0, g - 1.0) as usize;
    row * HEAT_CELLS + col
}

/// The heat map of a colony: cell after cell (row by row), the robots in each state and
/// the prey in it, [`HEAT_LAYERS`] counts a cell, each a little-endian u16 (saturating).
fn heat(sim: &Sim) -> Vec<u8> {
    let w = &sim.world;
    let radius = w.params().arena.radius;
    let mut counts = vec![0u16; HEAT_CELLS * HEAT_CELLS * HEAT_LAYERS];
    let mut add = |x: f64, y: f64, layer: usize| {
        let c = &mut counts[heat_cell(x, y, radius) * HEAT_LAYERS + layer];
        *c = c.saturating_add(1);
    };
    for (i, c) in sim.controllers.iter().enumerate() {
        let p = w.robot(i).pos;
        add(p.x, p.y, c.state().index());
    }
    for q in w.prey() {
        add(q.pos.x, q.pos.y, HEAT_LAYERS - 1);
    }
    counts.iter().flat_map(|c| c.to_le_bytes()).collect()
}

/// The robots in each bin of P_l ([`PL_BINS`] bins 0.001 wide; the last is open above).
fn pl_histogram(sim: &Sim) -> Vec<u32> {
    let mut bins = vec![0u32; PL_BINS];
    for c in &sim.controllers {
        let bin = (c.leaving_probability() / 0.001).floor().max(0.0) as usize;
        bins[bin.min(PL_BINS - 1)] += 1;
    }
    bins
}

struct Live {
    config: Checked,
    seed: u64,
    sim: Sim,
    cycle: u64,
    playing: bool,
    /// Simulated seconds per wall-clock second; infinite for as fast as possible.
    speed: f64,
    pending_steps: u64,
    version: u64,
    /// (second, robots searching, prey in the arena).
    history: Vec<[u32; 3]>,
    /// The colony's bookkeeping from the robots' logs, fed each new event as it is logged.
    trips: Trips,
    /// Events of each robot's log already fed to `trips`.
    tallied: Vec<usize>,
    error: Option<String>,
}

impl Live {
    fn new(config: Checked, seed: u64, version: u64, threads: Threads) -> Result<Live> {
        let sim = Sim::on_threads(&config, seed, threads).map_err(|e| anyhow::anyhow!("{e}"))?;
        let n = sim.controllers.len();
        let mut l = Live {
            trips: Trips::new(n),
            tallied: vec![0; n],
            config,
            seed,
            sim,
            cycle: 0,
            playing: true,
            speed: 1.0,
            pending_steps: 0,
            version,
            history: Vec::new(),
            error: None,
        };
        l.record_history();
        Ok(l)
    }

    fn step(&mut self) {
        self.sim.step();
        self.cycle += 1;
        for (i, c) in self.sim.controllers.iter().enumerate() {
            for e in &c.log()[self.tallied[i]..] {
                self.trips.on(i, e.kind, e.cycle);
            }
            self.tallied[i] = c.log().len();
        }
        if self.cycle.is_multiple_of(CYCLES_PER_S as u64) {
            self.record_history();
        }
    }

    fn record_history(&mut self) {
        let searching = self
            .sim
            .controllers
            .iter()
            .filter(|c| matches!(c.state(), State::Search | State::Retrieve | State::Deposit))
            .count() as u32;
        self.history.push([
            (self.cycle / CYCLES_PER_S as u64) as u32,
            searching,
            self.sim.world.prey_in_arena() as u32,
        ]);
    }

    /// ν from the robots' logs so far: retrievals over duty time, prey per robot-hour.
    fn nu(&self) -> Option<f64> {
        self.trips.nu_per_hour(self.cycle as u32)
    }

    /// The state the page polls. A colony of more than [`MAX_DRAWN`] robots comes as a heat
    /// map and a P_l histogram instead of each robot and prey.
    fn snapshot(&self) -> String {
        let w = &self.sim.world;
        let p = w.params();
        let count = self.sim.controllers.len();
        let large = count > MAX_DRAWN;
        let (heat, pl_hist) = if large {
            use base64::Engine as _;
            let counts = base64::engine::general_purpose::STANDARD.encode(heat(&self.sim));
            (json!({ "cells": HEAT_CELLS, "layers": HEAT_LAYERS, "counts": counts }), json!(pl_histogram(&self.sim)))
        } else {
            (Value::Null, Value::Null)
        };
        // A large colony is in the heat map, not robot by robot.
        let drawn = if large { &[][..] } else { &self.sim.controllers[..] };
        let robots: Vec<Value> = drawn
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let v = w.robot(i);
                json!({
                    "name": robot_name(self.sim.members[i]),
                    "x": (v.pos.x * 1e4).round() / 1e4,
                    "y": (v.pos.y * 1e4).round() / 1e4,
                    "h": (v.heading * 1e4).round() / 1e4,
                    "s": c.state().index(),
                    "hold": v.holding,
                    "pl": c.leaving_probability(),
                })
            })
            .collect();
        let prey: Vec<[f64; 2]> = w
            .prey()
            .filter(|_| !large)
            .map(|q| [(q.pos.x * 1e4).round() / 1e4, (q.pos.y * 1e4).round() / 1e4])
            .collect();
        json!({
            "mode": "live",
            "version": self.version,
            "time": seconds(self.cycle),
            "playing": self.playing,
            "speed": if self.speed.is_finite() { json!(self.speed) } else { json!("max") },
            "seed": self.seed,
            "rule": self.config.leaving.rule.name(),
            "rate": self.config.prey.rate,
            // The prey rate at this second, as the schedule has it.
            "rate_now": preyswarm_world::prey::rate_at(&self.config.prey, seconds(self.cycle).floor()),
            // The richer sector where prey appear now, in degrees counter-clockwise from east.
            "patch": self.config.prey.patch.map(|q| {
                let middle = q.middle_at(seconds(self.cycle).floor());
                json!({ "from": middle - q.width / 2.0, "to": middle + q.width / 2.0, "weight": q.weight })
            }),
            "arena": { "radius": p.arena.radius, "nest": p.arena.nest_radius, "body": p.body.radius, "prey": p.prey.radius,
                       "inner": p.prey.inner_radius, "outer": p.prey.outer_radius },
            "count": count,
            "robots": robots,
            "prey": prey,
            "prey_count": w.prey_in_arena(),
            "heat": heat,
            "pl_hist": pl_hist,
            "appeared": w.prey_appeared(),
            "retrieved": w.prey_retrieved(),
            "nu": self.nu(),
            "history_len": self.history.len(),
            "error": self.error,
        })
        .to_string()
    }

    /// The robot nearest (x, y), if there is one.
    fn nearest(&self, x: f64, y: f64) -> Option<usize> {
        let w = &self.sim.world;
        (0..self.sim.controllers.len())
            .map(|i| (i, w.robot(i).pos))
            .min_by(|a, b| ((a.1.x - x).hypot(a.1.y - y)).total_cmp(&(b.1.x - x).hypot(b.1.y - y)))
            .map(|(i, _)| i)
    }

    fn robot(&self, i: usize) -> Option<Value> {
        let c = self.sim.controllers.get(i)?;
        let v = self.sim.world.robot(i);
        let log: Vec<Value> = c.log().iter().map(|e| json!([e.time_s(), e.kind.name()])).collect();
        Some(json!({
            "i": i,
            "x": v.pos.x,
            "y": v.pos.y,
            "name": robot_name(self.sim.members[i]),
            "state": c.state().name(),
            "behaviour": format!("{:?}", c.behaviour()),
            "p_leave": c.leaving_probability(),
            "holding": v.holding,
            "distance_m": v.distance,
            "traits": self.sim.world.traits(i),
            "thresholds": c.thresholds(),
            "log": log,
        }))
    }
}

struct Shared {
    live: Mutex<Live>,
    snapshot: RwLock<Arc<String>>,
}

fn publish(shared: &Shared, live: &Live) {
    let s = Arc::new(live.snapshot());
    *shared.snapshot.write().expect("snapshot lock") = s;
}

/// The simulation thread: advances the run at the chosen speed and publishes snapshots.
fn simulate(shared: Arc<Shared>) {
    let mut last = Instant::now();
    let mut owed = 0.0f64;
    loop {
        let started = Instant::now();
        let dt = started.duration_since(last).as_secs_f64().min(0.25);
        last = started;
        {
            let mut live = shared.live.lock().expect("live lock");
            let mut steps = std::mem::take(&mut live.pending_steps);
            if live.playing {
                if live.speed.is_finite() {
                    owed += live.speed * dt * CYCLES_PER_S as f64;
                    let whole = owed.floor();
                    owed -= whole;
                    steps += whole as u64;
                } else {
                    // As fast as possible, in slices of about 20 ms so controls stay responsive.
                    let deadline = started + Duration::from_millis(20);
                    while Instant::now() < deadline {
                        for _ in 0..50 {
                            live.step();
                        }
                    }
                }
            } else {
                owed = 0.0;
            }
            // A slice of about 20 ms; what is left waits for the next one, so no request
            // waits long for the lock.
            let deadline = started + Duration::from_millis(20);
            let mut done = 0;
            while done < steps {
                live.step();
                done += 1;
                if done % 8 == 0 && Instant::now() >= deadline {
                    break;
                }
            }
            live.pending_steps = (live.pending_steps + steps - done).min(MAX_PENDING);
            publish(&shared, &live);
        }
        std::thread::sleep(Duration::from_millis(15));
    }
}

fn json_response(status: u16, v: &Value) -> Response {
    json_text(status, &v.to_string())
}

/// A response of JSON already serialised.
fn json_text(status: u16, body: &str) -> Response {
    Response::new(status, "application/json", body)
}

fn control(shared: &Shared, body: &Value) -> Result<Value, String> {
    let action = body["action"].as_str().ok_or("missing \"action\"")?;
    let mut live = shared.live.lock().expect("live lock");
    match action {
        "play" => live.playing = true,
        "pause" => live.playing = false,
        "step" => {
            let n = match &body["cycles"] {
                Value::Null => 1,
                v => v
                    .as_u64()
                    .filter(|n| (1..=100_000).contains(n))
                    .ok_or("cycles is a whole number from 1 to 100000")?,
            };
            live.playing = false;
            live.pending_steps = (live.pending_steps + n).min(MAX_PENDING);
        }
        "speed" => {
            live.speed = match &body["value"] {
                Value::String(s) if s == "max" => f64::INFINITY,
                v => v
                    .as_f64()
                    .filter(|x| x.is_finite() && *x > 0.0 && *x <= 10_000.0)
                    .ok_or("speed is a number in (0, 10000] or \"max\"")?,
            }
        }
        "restart" => {
            let mut c = Config::clone(&live.config);
            if let Some(r) = body["rule"].as_str() {
                c.leaving.rule = RuleKind::from_name(r).ok_or_else(|| {
                    let names: Vec<&str> = RuleKind::ALL.iter().map(|k| k.name()).collect();
                    format!("unknown rule `{r}`: one of {}", names.join(", "))
                })?;
            }
            if let Some(n) = body["robots"].as_u64() {
                c.colony.robots = u32::try_from(n).map_err(|_| format!("{n} robots: at most {}", u32::MAX))?;
                c.colony.members.clear();
            }
            if let Some(r) = body["rate"].as_f64() {
                c.prey.rate = r;
            }
            let c = Checked::new(c, "restart").map_err(|e| e.to_string())?;
            viewable(&c)?;
            let seed = body["seed"].as_u64().unwrap_or(live.seed.wrapping_add(1));
            let version = live.version + 1;
            let (speed, playing) = (live.speed, live.playing);
            let threads = live.sim.threads().clone();
            let mut fresh = Live::new(c, seed, version, threads).map_err(|e| e.to_string())?;
            fresh.speed = speed;
            fresh.playing = playing;
            *live = fresh;
        }
        other => return Err(format!("unknown action `{other}`")),
    }
    publish(shared, &live);
    Ok(json!({ "ok": true }))
}

enum Mode {
    Live(Arc<Shared>),
    Replay {
        /// `trajectory.bin`, open, whose frames the page asks for one at a time.
        trajectory: Arc<std::sync::Mutex<std::fs::File>>,
        /// Where each frame lies in it.
        index: Arc<RecordingIndex>,
        /// `/replay/recording.json`: the recording's header and each frame's own fields
        /// ([`recording_json`]).
        recording: Arc<String>,
        /// Each robot's events from `events.csv`, by name, in time order: the page asks for
        /// a clicked robot's alone, never for the whole file.
        events: Arc<HashMap<String, Vec<Event>>>,
        summary: Arc<String>,
        /// Each robot's traits from `robot_summary.csv`, where `summary.json` does not list
        /// the robots (above 10,000; empty otherwise).
        traits: Arc<HashMap<String, preyswarm_world::Traits>>,
        name: String,
        /// ν at each frame of the recording, prey per robot-hour, from the logs.
        nu: Arc<Vec<Option<f64>>>,
        /// The prey rate and the richer sector at each frame, from the run's configuration
        /// (`null` where the manifest does not give it).
        prey: Arc<Value>,
    },
}

/// The answer to a request the guard let in; `page` is the viewer's page with the
/// session's token.
fn handle(mode: &Mode, page: &str, req: &Request) -> Response {
    match (req.method.as_str(), req.path(), mode) {
        ("GET", "/" | "/index.html", _) => Response::new(200, "text/html; charset=utf-8", page),
        ("GET", "/api/mode", Mode::Live(_)) => {
            json_response(200, &json!({ "mode": "live", "cycles_per_s": CYCLES_PER_S }))
        }
        ("GET", "/api/mode", Mode::Replay { name, nu, prey, .. }) => json_response(
            200,
            &json!({ "mode": "replay", "name": name, "cycles_per_s": CYCLES_PER_S, "nu": nu.as_slice(),
                     "rate": prey["rate"], "patch": prey["patch"] }),
        ),
        ("GET", "/api/state", Mode::Live(s)) => {
            let snap = s.snapshot.read().expect("snapshot lock").clone();
            json_text(200, &snap)
        }
        ("GET", "/api/history", Mode::Live(s)) => {
            let since = req.query("since").and_then(|v| v.parse::<usize>().ok()).unwrap_or(0);
            let version = req.query("version").and_then(|v| v.parse::<u64>().ok());
            let live = s.live.lock().expect("live lock");
            let from = if version == Some(live.version) { since.min(live.history.len()) } else { 0 };
            json_response(200, &json!({ "version": live.version, "from": from, "rows": &live.history[from..] }))
        }
        ("GET", "/api/robot", Mode::Live(s)) => {
            let number = |k: &str| req.query(k).and_then(|v| v.parse::<f64>().ok()).filter(|v| v.is_finite());
            let live = s.live.lock().expect("live lock");
            let i = match (req.query("i"), number("x"), number("y")) {
                (Some(i), _, _) => i.parse::<usize>().ok(),
                (None, Some(x), Some(y)) => live.nearest(x, y),
                _ => None,
            };
            match i {
                Some(i) => match live.robot(i) {
                    Some(v) => json_response(200, &v),
                    None => Response::error(404, "no such robot"),
                },
                None => Response::error(
                    400,
                    "give the robot as ?i=INDEX, or a point as ?x=X&y=Y (m) for the robot nearest it",
                ),
            }
        }
        ("POST", "/api/control", Mode::Live(s)) => match serde_json::from_slice::<Value>(&req.body) {
            Ok(body) => match control(s, &body) {
                Ok(v) => json_response(200, &v),
                Err(m) => Response::error(400, &m),
            },
            Err(e) => Response::error(400, &format!("body is not JSON: {e}")),
        },
        ("GET", "/replay/recording.json", Mode::Replay { recording, .. }) => {
            Response::new(200, "application/json", recording.as_bytes())
        }
        // One frame's bytes as trajectory.bin has them: the page never asks for the whole
        // file, which a large colony's recording makes up to a gigabyte.
        ("GET", "/replay/frame", Mode::Replay { trajectory, index, .. }) => {
            match req.query("k").map(|k| k.parse::<usize>().map(|k| index.frames.get(k))) {
                Some(Ok(Some(f))) => match read_span(&trajectory.lock().expect("recording lock"), f.bytes.clone()) {
                    Ok(bytes) => Response::new(200, "application/octet-stream", bytes),
                    Err(e) => Response::error(500, &format!("the recording cannot be read again: {e}")),
                },
                Some(Ok(None)) => {
                    Response::error(404, &format!("no such frame: the recording has {}", index.frames.len()))
                }
                _ => Response::error(400, "give the frame as ?k=NUMBER, from 0"),
            }
        }
        ("GET", "/replay/events", Mode::Replay { events, .. }) => match req.query("robot") {
            // A robot that logged nothing has no events: an empty list, not an error.
            Some(name) => json_response(
                200,
                &json!(events.get(&name).into_iter().flatten().map(|e| (e.time_s(), e.kind)).collect::<Vec<_>>()),
            ),
            None => Response::error(400, "give the robot as ?robot=NAME"),
        },
        ("GET", "/replay/summary.json", Mode::Replay { summary, .. }) => {
            Response::new(200, "application/json", summary.as_bytes())
        }
        ("GET", "/replay/traits", Mode::Replay { traits, .. }) => match req.query("robot") {
            Some(name) => match traits.get(&name) {
                Some(t) => json_response(200, &json!(t)),
                None => Response::error(404, "no such robot in robot_summary.csv"),
            },
            None => Response::error(400, "give the robot as ?robot=NAME"),
        },
        ("GET" | "POST", _, _) => Response::error(404, "no such resource"),
        _ => Response::error(405, "method not allowed"),
    }
}

/// What the viewer shows.
pub enum Watch {
    /// A live run of this configuration, starting with this seed, stepped on this many
    /// threads.
    Live(Box<Loaded>, u64, usize),
    /// The recording in this run directory.
    Replay(PathBuf),
}

/// Serves the viewer until the process is stopped.
pub fn serve(what: Watch, port: u16) -> Result<()> {
    let mode = match what {
        Watch::Live(loaded, seed, threads) => {
            viewable(&loaded.config).map_err(anyhow::Error::msg)?;
            let threads = Threads::new(threads).map_err(anyhow::Error::msg)?;
            let live = Live::new(loaded.config, seed, 0, threads)?;
            let shared = Arc::new(Shared { snapshot: RwLock::new(Arc::new(live.snapshot())), live: Mutex::new(live) });
            let s = shared.clone();
            std::thread::Builder::new().name("simulation".into()).spawn(move || simulate(s))?;
            Mode::Live(shared)
        }
        Watch::Replay(dir) => load_replay(&dir)?,
    };
    let listener = std::net::TcpListener::bind(("127.0.0.1", port))
        .map_err(|e| anyhow::anyhow!("cannot listen on 127.0.0.1:{port}: {e}"))?;
    let addr = listener.local_addr().map(|a| a.port()).unwrap_or(port);
    crate::out!("preyswarm viewer at http://127.0.0.1:{addr}/ (Ctrl-C to stop)");
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    let guard = Guard::new(addr);
    let page = PAGE.replace("__PREYSWARM_TOKEN__", &guard.token);
    http::serve(listener, 8, guard, move |req| handle(&mode, &page, req))?;
    Ok(())
}

/// The largest replay file served, in bytes.
pub const MAX_REPLAY_FILE: u64 = 1 << 30;

/// Reads `dir/name` if it is a regular file of at most `limit` bytes, never through a
/// symbolic link; `Ok(None)` if it is absent.
fn read_regular(dir: &Path, name: &str, limit: u64) -> Result<Option<Vec<u8>>> {
    use std::io::Read as _;
    let Some((mut file, len)) = open_regular(dir, name, limit)? else { return Ok(None) };
    let path = dir.join(name);
    let mut bytes = Vec::with_capacity(len as usize);
    file.read_to_end(&mut bytes).with_context(|| path.display().to_string())?;
    not_grown(&file, &path, limit)?;
    Ok(Some(bytes))
}

/// Refuses a file [`open_regular`] opened, once read, if it gave more than the `limit` it
/// was opened with: it grew while it was read.
fn not_grown(file: &std::io::Take<std::fs::File>, path: &Path, limit: u64) -> Result<()> {
    if file.limit() == 0 {
        anyhow::bail!("{}: refused: it grew beyond the {limit} bytes a replay file may have", path.display());
    }
    Ok(())
}

/// Opens `dir/name` as [`read_regular`] reads it, to be read as a stream: the file, which
/// yields at most one byte more than `limit`, and its length when opened.
fn open_regular(dir: &Path, name: &str, limit: u64) -> Result<Option<(std::io::Take<std::fs::File>, u64)>> {
    use std::io::Read as _;
    let path = dir.join(name);
    let mut open = std::fs::OpenOptions::new();
    open.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        open.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = match open.open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => anyhow::bail!("{}: refused ({e}; replay files must be regular files, not links)", path.display()),
    };
    let meta = file.metadata().with_context(|| path.display().to_string())?;
    if !meta.is_file() {
        anyhow::bail!("{}: refused: not a regular file", path.display());
    }
    if meta.len() > limit {
        anyhow::bail!(
            "{}: refused: {} bytes, more than the {limit} a replay file may have",
            path.display(),
            meta.len()
        );
    }
    Ok(Some((file.take(limit + 1), meta.len())))
}

fn load_replay(dir: &Path) -> Result<Mode> {
    let Some(manifest) = read_regular(dir, "manifest.json", 1 << 24)? else {
        anyhow::bail!("{}: not a complete run directory (no manifest.json)", dir.display());
    };
    let tpath = dir.join(preyswarm_sim::output::TRAJECTORY_FILE);
    let (file, _) = open_regular(dir, preyswarm_sim::output::TRAJECTORY_FILE, MAX_REPLAY_FILE)?
        .with_context(|| format!("{}: no recording here (make one with `preyswarm run --record`)", tpath.display()))?;
    // Read once as a stream, to check it, find where each frame lies and count each frame's
    // robots searching, retrieving or depositing (the chart's line); never held whole.
    let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
    let mut busy = Vec::new();
    let recording = preyswarm_sim::record::index_from(&mut reader, |robots| busy.push(busy_robots(robots)))
        .map_err(|e| anyhow::anyhow!("{}: {e}", tpath.display()))?;
    not_grown(reader.get_ref(), &tpath, MAX_REPLAY_FILE)?;
    let file = reader.into_inner().into_inner();
    let epath = dir.join("events.csv");
    // A large colony's long run makes events.csv hundreds of megabytes: it is read as a
    // stream, a row at a time (none: no robot logged anything).
    let logs = match open_regular(dir, "events.csv", MAX_REPLAY_FILE)? {
        Some((mut file, _)) => {
            let logs = parse_events_from(&mut file, &epath.display().to_string())?;
            not_grown(&file, &epath, MAX_REPLAY_FILE)?;
            logs
        }
        None => Vec::new(),
    };
    let summary = match read_regular(dir, "summary.json", MAX_REPLAY_FILE)? {
        Some(b) => String::from_utf8(b)
            .map_err(|_| anyhow::anyhow!("{}: not UTF-8 text", dir.join("summary.json").display()))?,
        None => "{}".to_string(),
    };
    // Above 10,000 robots summary.json lists none: their traits are robot_summary.csv's,
    // looked up one robot at a time as the page asks.
    let listed = summary_lists_robots(&summary);
    // A million robots' table is 246 MB: it is read as a stream, a row at a time.
    let table = if listed { None } else { open_regular(dir, "robot_summary.csv", MAX_REPLAY_FILE)? };
    let traits = match table {
        Some((file, _)) => robot_traits(file, &dir.join("robot_summary.csv").display().to_string())?,
        None => HashMap::new(),
    };
    // parse_events gives each robot one log, in time order.
    let by_robot: HashMap<String, Vec<Event>> = logs.into_iter().map(|log| (log.name, log.events)).collect();
    let nu = nu_at_frames(&recording, &by_robot);
    Ok(Mode::Replay {
        recording: Arc::new(recording_json(&recording, &busy).to_string()),
        // The frames are read from the file, kept open, as the page asks for them: a
        // recording may take a gigabyte, which the server never holds (a run written again
        // over the directory puts new files in place of the old, which the open file is).
        trajectory: Arc::new(std::sync::Mutex::new(file)),
        prey: Arc::new(prey_at_frames(&recording, &manifest)),
        index: Arc::new(recording),
        events: Arc::new(by_robot),
        summary: Arc::new(summary),
        traits: Arc::new(traits),
        name: dir.display().to_string(),
        nu: Arc::new(nu),
    })
}

/// The bytes `span` of `file`.
fn read_span(mut file: &std::fs::File, span: std::ops::Range<usize>) -> std::io::Result<Vec<u8>> {
    use std::io::{Read as _, Seek as _};
    file.seek(std::io::SeekFrom::Start(span.start as u64))?;
    let mut bytes = vec![0; span.len()];
    file.read_exact(&mut bytes)?;
    Ok(bytes)
}

/// How many of a frame's robots' records ([`preyswarm_sim::record::ROBOT_BYTES`] each)
/// are of robots searching, retrieving or depositing.
fn busy_robots(robots: &[u8]) -> usize {
    robots.chunks_exact(preyswarm_sim::record::ROBOT_BYTES).filter(|r| (1..=3).contains(&r[10])).count()
}

/// What the replay page needs of a recording before any frame: its robots' names, the
/// arena's dimensions, and each frame's cycle, prey appeared, retrieved and lying, and
/// robots searching, retrieving or depositing (`busy`, the chart's line).
fn recording_json(recording: &RecordingIndex, busy: &[usize]) -> Value {
    let n = recording.names.len();
    let frames: Vec<Value> =
        recording.frames.iter().zip(busy).map(|(f, b)| json!([f.cycle, f.appeared, f.retrieved, f.prey, b])).collect();
    let [radius, nest, body, prey, inner, outer] = recording.dimensions;
    json!({
        "robots": n,
        "cycles_per_frame": recording.cycles_per_frame,
        "arena": { "radius": radius, "nest": nest, "body": body, "prey": prey, "inner": inner, "outer": outer },
        "names": recording.names,
        "frames": frames,
    })
}

/// The prey rate and the richer sector (from, to, weight; degrees) at each frame of a
/// recording, from its run's configuration in `manifest`; nulls if that does not parse.
fn prey_at_frames(recording: &RecordingIndex, manifest: &[u8]) -> Value {
    let prey = serde_json::from_slice::<Value>(manifest)
        .ok()
        .and_then(|m| serde_json::from_value::<preyswarm_world::params::PreyParams>(m["config"]["prey"].clone()).ok());
    let Some(prey) = prey else { return json!({ "rate": null, "patch": null }) };
    let times = recording.frames.iter().map(|f| seconds(f.cycle as u64).floor());
    let rate: Vec<f64> = times.clone().map(|t| preyswarm_world::prey::rate_at(&prey, t)).collect();
    let patch: Option<Vec<Value>> = prey.patch.map(|q| {
        times
            .map(|t| {
                let m = q.middle_at(t);
                json!({ "from": m - q.width / 2.0, "to": m + q.width / 2.0, "weight": q.weight })
            })
            .collect()
    });
    json!({ "rate": rate, "patch": patch })
}

/// ν at each frame of a recording, from the events of its robots by name (a robot of the
/// logs that the recording does not name is left out), through the one tally of the run
/// itself.
fn nu_at_frames(recording: &RecordingIndex, logs: &HashMap<String, Vec<Event>>) -> Vec<Option<f64>> {
    let mut events: Vec<(u32, usize, EventKind)> = Vec::new();
    for (i, name) in recording.names.iter().enumerate() {
        events.extend(logs.get(name).into_iter().flatten().map(|e| (e.cycle, i, e.kind)));
    }
    events.sort();
    let mut trips = Trips::new(recording.names.len());
    let mut next = 0;
    recording
        .frames
        .iter()
        .map(|f| {
            trips.feed_until(&events, &mut next, f.cycle);
            trips.nu_per_hour(f.cycle)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_live_tally_fed_step_by_step_equals_a_tally_of_the_whole_logs() {
        let loaded = Loaded::preset("thesis-control", &["run.duration=1200".into()]).unwrap();
        let mut live = Live::new(loaded.config, 3, 0, Threads::new(1).unwrap()).unwrap();
        let mut checked = 0;
        for step in 1..=12000u32 {
            live.step();
            if step % 500 == 0 {
                let mut whole = Trips::new(live.sim.controllers.len());
                for (i, c) in live.sim.controllers.iter().enumerate() {
                    for e in c.log() {
                        whole.on(i, e.kind, e.cycle);
                    }
                }
                assert_eq!(live.nu(), whole.nu_per_hour(step), "at cycle {step}");
                checked += live.nu().is_some() as u32;
            }
        }
        assert!(checked > 5, "the control colony searches from the first second");
        assert!(live.trips.retrievals() > 0, "and retrieves within 1200 s");
    }

    #[test]
    fn the_heat_map_counts_each_robot_by_state_in_its_cell_and_each_prey() {
        let loaded = Loaded::preset("thesis-efficiency", &[]).unwrap();
        let config = preyswarm_sim::bench::at_thesis_density(&loaded.config, 3000);
        let config = Checked::new(config, "test").unwrap();
        let mut live = Live::new(config, 2, 0, Threads::new(1).unwrap()).unwrap();
        for _ in 0..300 {
            live.step();
        }
        let (sim, radius) = (&live.sim, live.config.arena.radius);
        let bytes = heat(sim);
        assert_eq!(bytes.len(), HEAT_CELLS * HEAT_CELLS * HEAT_LAYERS * 2);
        let count = |cell: usize, layer: usize| {
            let k = 2 * (cell * HEAT_LAYERS + layer);
            u16::from_le_bytes([bytes[k], bytes[k + 1]]) as usize
        };
        // Each layer holds as many as there are robots in its state (prey: in the arena).
        let mut by_state = [0usize; HEAT_LAYERS];
        for c in &sim.controllers {
            by_state[c.state().index()] += 1;
        }
        by_state[HEAT_LAYERS - 1] = sim.world.prey_in_arena();
        for (layer, &n) in by_state.iter().enumerate() {
            assert_eq!((0..HEAT_CELLS * HEAT_CELLS).map(|k| count(k, layer)).sum::<usize>(), n, "layer {layer}");
        }
        assert!(by_state[0] > 0 && by_state[1] > 0 && by_state[5] > 0, "{by_state:?}");
        // Each robot is in the cell over its position, row 0 at the top: count them back.
        let g = HEAT_CELLS as f64;
        let mut cells = vec![[0usize; HEAT_LAYERS]; HEAT_CELLS * HEAT_CELLS];
        for (i, c) in sim.controllers.iter().enumerate() {
            let p = sim.world.robot(i).pos;
            let col = ((p.x / radius + 1.0) / 2.0 * g) as usize;
            let row = ((1.0 - p.y / radius) / 2.0 * g) as usize;
            cells[row * HEAT_CELLS + col][c.state().index()] += 1;
        }
        for (k, cell) in cells.iter().enumerate() {
            for (layer, &n) in cell.iter().enumerate().take(HEAT_LAYERS - 1) {
                assert_eq!(count(k, layer), n, "cell {k} layer {layer}");
            }
        }
        assert_eq!(heat_cell(-radius, radius, radius), 0);
        assert_eq!(heat_cell(radius, -radius, radius), HEAT_CELLS * HEAT_CELLS - 1);
        // The P_l histogram holds every robot, each in the bin of its P_l.
        let hist = pl_histogram(sim);
        assert_eq!(hist.iter().sum::<u32>() as usize, sim.controllers.len());
        let p = sim.controllers[7].leaving_probability();
        assert!(hist[((p * 1000.0) as usize).min(PL_BINS - 1)] > 0);
        // The robot nearest a robot's own position is that robot; the snapshot carries the
        // map, no robot one by one, and the colony's size.
        let at = sim.world.robot(123).pos;
        assert_eq!(live.nearest(at.x, at.y), Some(123));
        let snap: Value = serde_json::from_str(&live.snapshot()).unwrap();
        assert_eq!((snap["count"].as_u64(), snap["robots"].as_array().map(Vec::len)), (Some(3000), Some(0)));
        use base64::Engine as _;
        let decoded =
            base64::engine::general_purpose::STANDARD.decode(snap["heat"]["counts"].as_str().unwrap()).unwrap();
        assert_eq!(decoded, bytes);
    }

    /// The run directory `preyswarm-view-NAME-PID` in the system's temporary directory,
    /// written afresh: 600 s of the thesis-efficiency preset, seed 3, recorded every
    /// `every` cycles.
    fn recorded_run(name: &str, every: u32) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("preyswarm-view-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let loaded = Loaded::preset("thesis-efficiency", &["run.duration=600".into()]).unwrap();
        let options = preyswarm_sim::RunOptions { trajectory_every: every, ..Default::default() };
        let r = preyswarm_sim::run(&loaded.config, 3, options).unwrap();
        preyswarm_sim::output::write_run(&d, preyswarm_sim::output::Existing::Refuse, &loaded, &r).unwrap();
        d
    }

    #[test]
    fn a_replay_serves_each_robot_s_events_alone_as_events_csv_has_them() {
        let d = recorded_run("events", 5);
        let get = |mode: &Mode, target: &str| {
            let req = Request { method: "GET".into(), target: target.into(), headers: vec![], body: vec![] };
            let res = handle(mode, "", &req);
            (res.status, serde_json::from_slice::<Value>(&res.body).unwrap_or(Value::Null))
        };
        // Each robot's rows of events.csv, read here line by line.
        let csv = std::fs::read_to_string(d.join("events.csv")).unwrap();
        let rows = |robot: &str| -> Vec<(f64, String)> {
            let cells = csv.lines().skip(1).map(|l| l.split(',').collect::<Vec<_>>());
            cells.filter(|c| c[1] == robot).map(|c| (c[0].parse().unwrap(), c[2].to_string())).collect()
        };
        let mode = load_replay(&d).unwrap();
        let mut seen = 0;
        for robot in ["Mind1", "Mind2", "Mind3", "Mind4"] {
            let (status, v) = get(&mode, &format!("/replay/events?robot={robot}"));
            let served: Vec<(f64, String)> = serde_json::from_value(v).unwrap();
            assert_eq!((status, &served), (200, &rows(robot)), "{robot}");
            seen += served.len();
        }
        assert!(seen > 8, "{seen} events in all");
        // A robot that logged nothing has none; a request without a robot is refused; and
        // the whole file is not served.
        assert_eq!(get(&mode, "/replay/events?robot=Mind9"), (200, json!([])));
        assert_eq!(get(&mode, "/replay/events").0, 400);
        assert_eq!(get(&mode, "/replay/events.csv").0, 404);
        // A name a browser must encode (a space, a comma, an ampersand, an accent) is found
        // as the page asks for it, with encodeURIComponent.
        std::fs::write(d.join("events.csv"), "time_s,robot,event\n1.0,\"r 1,é&x\",exit\n2.5,\"r 1,é&x\",timeout\n")
            .unwrap();
        let mode = load_replay(&d).unwrap();
        let (status, v) = get(&mode, "/replay/events?robot=r%201%2C%C3%A9%26x");
        assert_eq!((status, v), (200, json!([[1.0, "exit"], [2.5, "timeout"]])));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_replay_serves_its_recording_s_frames_one_at_a_time_as_trajectory_bin_has_them() {
        let d = recorded_run("frames", 50);
        let file = std::fs::read(d.join("trajectory.bin")).unwrap();
        let whole = preyswarm_sim::record::decode(&file).unwrap();
        let mode = load_replay(&d).unwrap();
        let get = |target: &str| {
            let req = Request { method: "GET".into(), target: target.into(), headers: vec![], body: vec![] };
            let res = handle(&mode, "", &req);
            (res.status, res.body)
        };
        let (status, body) = get("/replay/recording.json");
        assert_eq!(status, 200);
        let rec: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!((rec["robots"].as_u64(), rec["cycles_per_frame"].as_u64()), (Some(4), Some(50)));
        assert_eq!(rec["names"], json!(whole.names));
        assert_eq!(rec["arena"]["radius"].as_f64(), Some(whole.dimensions[0] as f64));
        // Each frame's own fields, and its robots searching, retrieving or depositing.
        let fields: Vec<Value> = whole
            .frames
            .iter()
            .map(|f| {
                let busy = f.robots.iter().filter(|r| (1..=3).contains(&r.state)).count();
                json!([f.cycle, f.appeared, f.retrieved, f.prey.len(), busy])
            })
            .collect();
        assert_eq!(rec["frames"], json!(fields));
        assert!(fields.iter().any(|f| f[4] != 0) && fields.iter().any(|f| f[3] != 0));
        // The frames one after the other, after the header (magic, three counts, six
        // dimensions, the names), are the file; each opens with its cycle and holds its
        // robots and prey.
        let header = 8 + 12 + 24 + whole.names.iter().map(|n| 1 + n.len()).sum::<usize>();
        let mut served = Vec::new();
        for (k, f) in whole.frames.iter().enumerate() {
            let (status, bytes) = get(&format!("/replay/frame?k={k}"));
            assert_eq!(status, 200, "frame {k}");
            assert_eq!(bytes[..4], f.cycle.to_le_bytes(), "frame {k}");
            assert_eq!(bytes.len(), 14 + 14 * 4 + 8 * f.prey.len(), "frame {k}");
            served.push(bytes);
        }
        assert_eq!([&file[..header], &served.concat()].concat(), file);
        // A run written again over the directory puts a new trajectory.bin in place of the
        // old: the replay still serves the recording it loaded.
        std::fs::write(d.join("new.bin"), b"another recording").unwrap();
        std::fs::rename(d.join("new.bin"), d.join("trajectory.bin")).unwrap();
        for (k, bytes) in served.iter().enumerate() {
            assert_eq!(&get(&format!("/replay/frame?k={k}")).1, bytes, "frame {k}");
        }
        // A frame beyond the last, or none named, is refused; the whole file is not served.
        assert_eq!(get(&format!("/replay/frame?k={}", whole.frames.len())).0, 404);
        for bad in ["/replay/frame", "/replay/frame?k=-1", "/replay/frame?k=x", "/replay/trajectory.bin"] {
            assert_eq!(get(bad).0, if bad.ends_with(".bin") { 404 } else { 400 }, "{bad}");
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_replay_is_refused_without_its_manifest_and_a_linked_file_is_never_read() {
        let d = std::env::temp_dir().join(format!("preyswarm-view-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let loaded = Loaded::preset("thesis-control", &["run.duration=60".into()]).unwrap();
        let r = preyswarm_sim::run(
            &loaded.config,
            1,
            preyswarm_sim::RunOptions { trajectory_every: 5, ..Default::default() },
        )
        .unwrap();
        let run = d.join("r");
        preyswarm_sim::output::write_run(&run, preyswarm_sim::output::Existing::Refuse, &loaded, &r).unwrap();
        assert!(load_replay(&run).is_ok());
        // A link in place of the events: refused, and the target's text never served.
        std::fs::write(d.join("secret"), "time_s,robot,event\n1.0,Mind1,exit\n").unwrap();
        std::fs::remove_file(run.join("events.csv")).unwrap();
        std::os::unix::fs::symlink(d.join("secret"), run.join("events.csv")).unwrap();
        let e = load_replay(&run).err().expect("a link is refused").to_string();
        assert!(e.contains("events.csv") && e.contains("refused"), "{e}");
        // A directory in place of a file, and no manifest.
        std::fs::remove_file(run.join("events.csv")).unwrap();
        std::fs::create_dir(run.join("events.csv")).unwrap();
        assert!(load_replay(&run).err().unwrap().to_string().contains("regular file"));
        std::fs::remove_file(run.join("manifest.json")).unwrap();
        assert!(load_replay(&run).err().unwrap().to_string().contains("manifest.json"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_file_that_grows_past_its_limit_while_it_is_read_is_refused() {
        use std::io::{Read as _, Write as _};
        let d = std::env::temp_dir().join(format!("preyswarm-view-grown-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        // Ten bytes when opened with a limit of 12, then grown by `more` before it is read.
        for (more, refused) in [(2, false), (3, true)] {
            std::fs::write(d.join("f"), [b'x'; 10]).unwrap();
            let (mut file, len) = open_regular(&d, "f", 12).unwrap().unwrap();
            assert_eq!(len, 10);
            std::fs::OpenOptions::new().append(true).open(d.join("f")).unwrap().write_all(&vec![b'y'; more]).unwrap();
            let mut bytes = Vec::new();
            file.read_to_end(&mut bytes).unwrap();
            let checked = not_grown(&file, &d.join("f"), 12);
            assert_eq!(checked.is_err(), refused, "grown by {more}");
            if let Err(e) = checked {
                assert!(e.to_string().contains("grew beyond the 12 bytes"), "{e}");
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}
