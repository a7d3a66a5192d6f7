//! Trajectory recordings: what `preyswarm run --record` writes and the viewer replays.
//!
//! `trajectory.bin` is little-endian binary:
//!
//! | field | type |
//! |---|---|
//! | magic | 8 bytes `PSWTRJ02` |
//! | robots N, frames F, control cycles per frame | u32 each |
//! | arena radius, nest radius, body radius, prey radius, prey annulus inner and outer radius (m) | f32 each |
//! | N names | u8 length, UTF-8 bytes |
//! | F frames | below |
//!
//! A frame: cycle (u32), prey appeared (u32), prey retrieved (u32), prey in the arena P
//! (u16); then N robots, each x, y (f32, m), heading (u16, 0 to 65535 for 0 to 2π), state
//! (u8: 0 rest, 1 search, 2 retrieve, 3 deposit, 4 give up), flags (u8: bit 0 holding a
//! prey), P_l (u16, 0 to 65535 for 0 to 1); then P prey, each x, y (f32).

use crate::step::{Sim, robot_name};

/// The magic bytes that open a recording.
pub const MAGIC: &[u8; 8] = b"PSWTRJ02";

/// The most bytes a recording's frames may take by default (1 GiB): beyond, it keeps every
/// other frame and records half as often.
pub const RECORD_BUDGET: usize = 1 << 30;

/// Builds a recording frame by frame, within a budget of bytes: when the frames would
/// take more, every other frame is dropped and frames come half as often from then on,
/// so a recording of any run covers it whole, evenly, in bounded memory.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    frames: Vec<u8>,
    /// Where each frame begins in `frames`.
    starts: Vec<usize>,
    budget: usize,
    robots: u32,
    cycles_per_frame: u32,
    header: Vec<u8>,
}

impl Recorder {
    /// A recording of `sim`, one frame every `cycles_per_frame` control cycles, within
    /// [`RECORD_BUDGET`].
    pub fn new(sim: &Sim, cycles_per_frame: u32) -> Recorder {
        Recorder::with_budget(sim, cycles_per_frame, RECORD_BUDGET)
    }

    /// As [`Recorder::new`], its frames within `budget` bytes (at least two frames are
    /// always kept).
    pub fn with_budget(sim: &Sim, cycles_per_frame: u32, budget: usize) -> Recorder {
        let p = sim.world.params();
        let mut header = Vec::new();
        for v in [
            p.arena.radius,
            p.arena.nest_radius,
            p.body.radius,
            p.prey.radius,
            p.prey.inner_radius,
            p.prey.outer_radius,
        ] {
            header.extend_from_slice(&(v as f32).to_le_bytes());
        }
        for &id in &sim.members {
            let name = robot_name(id);
            header.push(name.len() as u8);
            header.extend_from_slice(name.as_bytes());
        }
        Recorder {
            frames: Vec::new(),
            starts: Vec::new(),
            budget,
            robots: sim.members.len() as u32,
            cycles_per_frame: cycles_per_frame.max(1),
            header,
        }
    }

    /// Control cycles between frames (doubled each time the budget is reached).
    pub fn cycles_per_frame(&self) -> u32 {
        self.cycles_per_frame
    }

    /// Appends the current state of `sim` (at a cycle that is a multiple of
    /// [`Recorder::cycles_per_frame`]).
    pub fn frame(&mut self, sim: &Sim, cycle: u32) {
        if self.frames.len() > self.budget && self.starts.len() >= 2 && self.cycles_per_frame <= u32::MAX / 2 {
            self.halve();
            if !cycle.is_multiple_of(self.cycles_per_frame) {
                return;
            }
        }
        self.starts.push(self.frames.len());
        let f = &mut self.frames;
        let w = &sim.world;
        f.extend_from_slice(&cycle.to_le_bytes());
        f.extend_from_slice(&w.prey_appeared().to_le_bytes());
        f.extend_from_slice(&w.prey_retrieved().to_le_bytes());
        let prey = w.prey_in_arena().min(u16::MAX as usize);
        f.extend_from_slice(&(prey as u16).to_le_bytes());
        for (i, c) in sim.controllers.iter().enumerate() {
            let v = w.robot(i);
            f.extend_from_slice(&(v.pos.x as f32).to_le_bytes());
            f.extend_from_slice(&(v.pos.y as f32).to_le_bytes());
            let h = v.heading.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
            f.extend_from_slice(&((h * 65535.0).round() as u16).to_le_bytes());
            f.push(state_code(c.state()));
            f.push(v.holding as u8);
            f.extend_from_slice(&((c.leaving_probability().clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes());
        }
        for q in w.prey().take(prey) {
            f.extend_from_slice(&(q.pos.x as f32).to_le_bytes());
            f.extend_from_slice(&(q.pos.y as f32).to_le_bytes());
        }
    }

    /// Keeps every other frame (the first, the third, …) and records half as often.
    fn halve(&mut self) {
        let mut kept = 0;
        let ends: Vec<usize> = self.starts.iter().skip(1).copied().chain([self.frames.len()]).collect();
        let mut starts = Vec::with_capacity(self.starts.len() / 2 + 1);
        for (&a, &b) in self.starts.iter().zip(&ends).step_by(2) {
            self.frames.copy_within(a..b, kept);
            starts.push(kept);
            kept += b - a;
        }
        self.frames.truncate(kept);
        self.starts = starts;
        self.cycles_per_frame *= 2;
    }

    /// The whole file.
    pub fn finish(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.frames.len() + self.header.len() + 20);
        out.extend_from_slice(MAGIC);
        for v in [self.robots, self.starts.len() as u32, self.cycles_per_frame] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.header);
        out.extend_from_slice(&self.frames);
        out
    }
}

/// The one-byte code of a state in recordings.
pub fn state_code(s: preyswarm_robot::State) -> u8 {
    s.index() as u8
}

/// One robot in a decoded frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRobot {
    /// Position, in metres from the arena's centre.
    pub x: f32,
    /// See `x`.
    pub y: f32,
    /// Heading, in radians in [0, 2π] (to 1/65535 of a turn).
    pub heading: f64,
    /// State code: 0 rest, 1 search, 2 retrieve, 3 deposit, 4 give up.
    pub state: u8,
    /// Whether it holds a prey.
    pub holding: bool,
    /// P_l (to 1/65535).
    pub p_leave: f64,
}

/// One prey in a decoded frame, in metres from the arena's centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FramePrey {
    /// Position.
    pub x: f32,
    /// See `x`.
    pub y: f32,
}

/// A decoded frame (for tools and the viewer's server; the page decodes its own copy).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Control cycle of the frame.
    pub cycle: u32,
    /// Prey appeared so far.
    pub appeared: u32,
    /// Prey retrieved so far.
    pub retrieved: u32,
    /// Each robot, in recording order.
    pub robots: Vec<FrameRobot>,
    /// The prey lying in the arena.
    pub prey: Vec<FramePrey>,
}

/// Why bytes are not a recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// The file does not open with [`MAGIC`].
    BadMagic,
    /// The file ends inside a field that starts at this byte.
    Truncated {
        /// Offset of the field.
        at: usize,
    },
    /// The file could not be read (from [`index_from`]'s source): why.
    Unreadable(String),
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DecodeError::BadMagic => write!(f, "not a preyswarm trajectory (bad magic)"),
            DecodeError::Truncated { at } => write!(f, "truncated at byte {at}"),
            DecodeError::Unreadable(why) => write!(f, "cannot be read: {why}"),
        }
    }
}

impl std::error::Error for DecodeError {}

/// A decoded recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The robots' names, in the order of every frame.
    pub names: Vec<String>,
    /// Control cycles between frames.
    pub cycles_per_frame: u32,
    /// Arena radius, nest radius, body radius, prey radius, and the prey annulus's inner
    /// and outer radius, in metres.
    pub dimensions: [f32; 6],
    /// The frames, in order.
    pub frames: Vec<Frame>,
}

/// The bytes of one robot in a frame: x, y (f32), heading (u16), state, flags (u8), P_l
/// (u16).
pub const ROBOT_BYTES: usize = 14;
/// The bytes of a frame's own fields (cycle, prey appeared and retrieved, prey in the
/// arena), before its robots.
pub const FRAME_HEAD_BYTES: usize = 14;

/// Where one frame lies in a recording, and its own fields, found without decoding its
/// robots.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameSpan {
    /// Control cycle of the frame.
    pub cycle: u32,
    /// Prey appeared so far.
    pub appeared: u32,
    /// Prey retrieved so far.
    pub retrieved: u32,
    /// Prey lying in the arena (the frame's prey records).
    pub prey: u16,
    /// The frame's bytes in the recording: its own fields, its robots, its prey.
    pub bytes: std::ops::Range<usize>,
}

/// A recording's header and where each of its frames lies: what the viewer's server keeps
/// to serve the frames one at a time (a recording may take a gigabyte, and decoded into
/// [`Frame`]s more than twice that).
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingIndex {
    /// The robots' names, in the order of every frame.
    pub names: Vec<String>,
    /// Control cycles between frames.
    pub cycles_per_frame: u32,
    /// As [`Recording::dimensions`].
    pub dimensions: [f32; 6],
    /// The frames, in order.
    pub frames: Vec<FrameSpan>,
}

/// Reads a recording's header and finds where each frame lies, checking that every frame
/// is whole, or says what is wrong with it (the same as [`decode`] would).
pub fn index(b: &[u8]) -> Result<RecordingIndex, DecodeError> {
    index_from(b, |_| {})
}

/// [`index`] of a recording read from `source` as a stream, which need not be held whole
/// (a recording may take a gigabyte): gives `each` every frame's robots' records
/// ([`ROBOT_BYTES`] each, in recording order) as it goes. The same index, or the same
/// error, as [`index`] of the bytes `source` yields.
pub fn index_from(source: impl std::io::Read, mut each: impl FnMut(&[u8])) -> Result<RecordingIndex, DecodeError> {
    let mut c = Source { source, at: 0, buf: Vec::new() };
    if c.take(8)? != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let u32_ = |s: &[u8]| u32::from_le_bytes([s[0], s[1], s[2], s[3]]);
    let n = u32_(c.take(4)?) as usize;
    let count = u32_(c.take(4)?);
    let per = u32_(c.take(4)?);
    let d = c.take(24)?;
    let mut dimensions = [0f32; 6];
    for (k, v) in dimensions.iter_mut().enumerate() {
        *v = f32::from_le_bytes([d[4 * k], d[4 * k + 1], d[4 * k + 2], d[4 * k + 3]]);
    }
    // The counts are the file's word, to be believed only as far as its bytes go.
    let mut names = Vec::with_capacity(n.min(1 << 16));
    for _ in 0..n {
        let len = c.take(1)?[0] as usize;
        names.push(String::from_utf8_lossy(c.take(len)?).into_owned());
    }
    let mut frames = Vec::with_capacity((count as usize).min(1 << 16));
    for _ in 0..count {
        let from = c.at;
        let (cycle, appeared, retrieved) = (u32_(c.take(4)?), u32_(c.take(4)?), u32_(c.take(4)?));
        let prey = c.take(2)?;
        let prey = u16::from_le_bytes([prey[0], prey[1]]);
        each(c.records(n, ROBOT_BYTES)?);
        c.records(prey as usize, 8)?;
        frames.push(FrameSpan { cycle, appeared, retrieved, prey, bytes: from..c.at });
    }
    Ok(RecordingIndex { names, cycles_per_frame: per, dimensions, frames })
}

/// A recording read one field after another.
struct Source<R> {
    source: R,
    /// Bytes read so far.
    at: usize,
    buf: Vec<u8>,
}

impl<R: std::io::Read> Source<R> {
    /// The next `n` bytes, or where the field they would be starts if the bytes end first.
    fn take(&mut self, n: usize) -> Result<&[u8], DecodeError> {
        self.records(1, n)
    }

    /// The next `n` records of `size` bytes, or where the first one cut short starts if the
    /// bytes end first. Only the bytes there are are held, whatever `n` says.
    fn records(&mut self, n: usize, size: usize) -> Result<&[u8], DecodeError> {
        use std::io::Read as _;
        let want = (n as u64).saturating_mul(size as u64);
        self.buf.clear();
        (&mut self.source).take(want).read_to_end(&mut self.buf).map_err(|e| DecodeError::Unreadable(e.to_string()))?;
        let start = self.at;
        self.at += self.buf.len();
        if (self.buf.len() as u64) < want {
            return Err(DecodeError::Truncated { at: start + self.buf.len() / size * size });
        }
        Ok(&self.buf)
    }
}

/// Decodes a recording, or says what is wrong with it.
pub fn decode(b: &[u8]) -> Result<Recording, DecodeError> {
    let RecordingIndex { names, cycles_per_frame, dimensions, frames } = index(b)?;
    let f32_ = |s: &[u8]| f32::from_le_bytes([s[0], s[1], s[2], s[3]]);
    let frames = frames
        .into_iter()
        .map(|span| {
            let body = &b[span.bytes.start + FRAME_HEAD_BYTES..span.bytes.end];
            let (robots, prey) = body.split_at(names.len() * ROBOT_BYTES);
            let robots = robots
                .chunks_exact(ROBOT_BYTES)
                .map(|r| FrameRobot {
                    x: f32_(&r[0..4]),
                    y: f32_(&r[4..8]),
                    heading: u16::from_le_bytes([r[8], r[9]]) as f64 / 65535.0 * std::f64::consts::TAU,
                    state: r[10],
                    holding: r[11] & 1 == 1,
                    p_leave: u16::from_le_bytes([r[12], r[13]]) as f64 / 65535.0,
                })
                .collect();
            let prey = prey.chunks_exact(8).map(|q| FramePrey { x: f32_(&q[0..4]), y: f32_(&q[4..8]) }).collect();
            Frame { cycle: span.cycle, appeared: span.appeared, retrieved: span.retrieved, robots, prey }
        })
        .collect();
    Ok(Recording { names, cycles_per_frame, dimensions, frames })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Loaded;
    use crate::run::{RunOptions, run};

    #[test]
    fn a_recording_decodes_to_the_run_it_recorded() {
        let l = Loaded::preset("thesis-efficiency", &["run.duration=300".into()]).unwrap();
        let r = run(&l.config, 3, RunOptions { trajectory_every: 5, ..RunOptions::default() }).unwrap();
        let Recording { names, cycles_per_frame, dimensions, frames } = decode(r.trajectory.as_ref().unwrap()).unwrap();
        assert_eq!(names, vec!["Mind1", "Mind2", "Mind3", "Mind4"]);
        assert_eq!(cycles_per_frame, 5);
        let c = &l.config;
        let expect = [
            c.arena.radius,
            c.arena.nest_radius,
            c.body.radius,
            c.prey.radius,
            c.prey.inner_radius,
            c.prey.outer_radius,
        ];
        assert_eq!(dimensions, expect.map(|v| v as f32));
        assert_eq!(frames.len(), 601);
        assert_eq!(frames[0].cycle, 0);
        assert_eq!(frames.last().unwrap().cycle, 3000);
        let last = frames.last().unwrap();
        assert_eq!(last.appeared, r.prey_appeared);
        assert_eq!(last.retrieved, r.prey_retrieved);
        for (k, rb) in last.robots.iter().enumerate() {
            assert!((rb.p_leave - r.robots[k].final_p_leave).abs() < 1e-4);
            assert_eq!(
                rb.state,
                preyswarm_robot::State::ALL.iter().position(|s| s.name() == r.robots[k].final_state).unwrap() as u8
            );
        }
        assert!(frames.iter().all(|f| f.robots.iter().all(|p| ((p.x as f64).hypot(p.y as f64)) <= 1.2)));
        assert!(
            matches!(decode(&r.trajectory.as_ref().unwrap()[..100]), Err(DecodeError::Truncated { at }) if at < 100)
        );
        assert_eq!(decode(b"not a recording"), Err(DecodeError::BadMagic));
    }

    /// Gives one byte a read, as a slow pipe may.
    struct Trickle<'a>(&'a [u8]);

    impl std::io::Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let Some((&b, rest)) = self.0.split_first().filter(|_| !buf.is_empty()) else { return Ok(0) };
            (buf[0], self.0) = (b, rest);
            Ok(1)
        }
    }

    /// A recording decoded field by field, as its layout reads (the module's table): the
    /// reference [`index`] and [`decode`] are checked against.
    fn decoded_field_by_field(b: &[u8]) -> Result<(Recording, Vec<std::ops::Range<usize>>), DecodeError> {
        let mut at = 0usize;
        let mut take = |n: usize| -> Result<Vec<u8>, DecodeError> {
            let s = b.get(at..at + n).ok_or(DecodeError::Truncated { at })?.to_vec();
            at += n;
            Ok(s)
        };
        let u32_ = |s: Vec<u8>| u32::from_le_bytes(s.try_into().unwrap());
        let f32_ = |s: &[u8]| f32::from_le_bytes(s.try_into().unwrap());
        let u16_ = |s: &[u8]| u16::from_le_bytes(s.try_into().unwrap());
        if take(8)? != MAGIC {
            return Err(DecodeError::BadMagic);
        }
        let (n, count, per) = (u32_(take(4)?), u32_(take(4)?), u32_(take(4)?));
        let d = take(24)?;
        let dimensions = std::array::from_fn(|k| f32_(&d[4 * k..4 * k + 4]));
        let mut names = vec![];
        for _ in 0..n {
            let len = take(1)?[0] as usize;
            names.push(String::from_utf8_lossy(&take(len)?).into_owned());
        }
        let (mut frames, mut spans) = (vec![], vec![]);
        let mut from = 8 + 12 + 24 + names.iter().map(|s| 1 + s.len()).sum::<usize>();
        for _ in 0..count {
            let (cycle, appeared, retrieved) = (u32_(take(4)?), u32_(take(4)?), u32_(take(4)?));
            let p = u16_(&take(2)?);
            let mut robots = vec![];
            for _ in 0..n {
                let r = take(14)?;
                robots.push(FrameRobot {
                    x: f32_(&r[0..4]),
                    y: f32_(&r[4..8]),
                    heading: u16_(&r[8..10]) as f64 / 65535.0 * std::f64::consts::TAU,
                    state: r[10],
                    holding: r[11] & 1 == 1,
                    p_leave: u16_(&r[12..14]) as f64 / 65535.0,
                });
            }
            let mut prey = vec![];
            for _ in 0..p {
                let q = take(8)?;
                prey.push(FramePrey { x: f32_(&q[0..4]), y: f32_(&q[4..8]) });
            }
            let to = from + 14 + 14 * n as usize + 8 * p as usize;
            spans.push(from..to);
            from = to;
            frames.push(Frame { cycle, appeared, retrieved, robots, prey });
        }
        Ok((Recording { names, cycles_per_frame: per, dimensions, frames }, spans))
    }

    #[test]
    fn a_recording_is_indexed_and_decoded_as_read_field_by_field_and_refused_where_it_is_cut() {
        let l = Loaded::preset("thesis-efficiency", &["run.duration=30".into(), "prey.rate=0.5".into()]).unwrap();
        let r = run(&l.config, 3, RunOptions { trajectory_every: 50, ..RunOptions::default() }).unwrap();
        let b = r.trajectory.unwrap();
        let (whole, spans) = decoded_field_by_field(&b).unwrap();
        assert!(whole.frames.iter().any(|f| !f.prey.is_empty()), "prey lie in some frames");
        assert_eq!(decode(&b).unwrap(), whole);
        let ix = index(&b).unwrap();
        assert_eq!((&ix.names, ix.cycles_per_frame, ix.dimensions), (&whole.names, 50, whole.dimensions));
        assert_eq!(ix.frames.iter().map(|f| f.bytes.clone()).collect::<Vec<_>>(), spans);
        assert_eq!(spans.last().unwrap().end, b.len());
        for (f, w) in ix.frames.iter().zip(&whole.frames) {
            assert_eq!(
                (f.cycle, f.appeared, f.retrieved, f.prey as usize),
                (w.cycle, w.appeared, w.retrieved, w.prey.len())
            );
        }
        // Read as a stream that gives one byte a read, the same index, and each frame's
        // robots' records as they come.
        let mut robots = Vec::new();
        assert_eq!(index_from(Trickle(&b), |r| robots.push(r.to_vec())).unwrap(), ix);
        let want: Vec<&[u8]> = spans.iter().map(|s| &b[s.start + 14..s.start + 14 + 4 * 14]).collect();
        assert_eq!(robots, want);
        // Cut anywhere, it is refused as reading it field by field refuses it.
        for cut in 0..b.len() {
            let want = decoded_field_by_field(&b[..cut]).map(|(r, _)| r);
            assert!(want.is_err(), "cut at {cut}");
            assert_eq!(decode(&b[..cut]), want, "cut at {cut}");
            assert_eq!(index(&b[..cut]).err(), want.clone().err(), "cut at {cut}");
            assert_eq!(index_from(Trickle(&b[..cut]), |_| {}).err(), want.err(), "cut at {cut}");
        }
        // A header that claims more robots or frames than there are bytes holds only the
        // bytes there are, and says where they end.
        let mut huge = b[..8].to_vec();
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        huge.extend_from_slice(&b[16..]);
        assert!(matches!(index(&huge), Err(DecodeError::Truncated { .. })));
    }

    #[test]
    fn a_recording_over_its_budget_keeps_every_other_frame_and_records_half_as_often() {
        let l = Loaded::preset("thesis-efficiency", &["run.duration=300".into()]).unwrap();
        let whole = run(&l.config, 3, RunOptions { trajectory_every: 5, ..RunOptions::default() }).unwrap();
        let whole = decode(whole.trajectory.as_ref().unwrap()).unwrap();
        // The same run by hand, with a budget of about 100 frames.
        let mut sim = Sim::new(&l.config, 3).unwrap();
        let one = whole.frames[0].robots.len() * 14 + 14;
        let mut rec = Recorder::with_budget(&sim, 5, 100 * one);
        rec.frame(&sim, 0);
        for cycle in 1..=3000u32 {
            sim.step();
            if cycle.is_multiple_of(rec.cycles_per_frame()) {
                rec.frame(&sim, cycle);
            }
        }
        assert!(rec.frames.len() <= 100 * one + 2 * (one + 8 * 40), "{} bytes", rec.frames.len());
        let small = decode(&rec.finish()).unwrap();
        // 601 frames every 5 cycles become every 40 cycles: 76 frames, each the same as the
        // whole recording's frame at its cycle.
        assert_eq!(small.cycles_per_frame, 40);
        assert_eq!(small.frames.len(), 76);
        for (k, f) in small.frames.iter().enumerate() {
            assert_eq!(f.cycle, 40 * k as u32);
            assert_eq!(f, &whole.frames[8 * k]);
        }
    }
}
