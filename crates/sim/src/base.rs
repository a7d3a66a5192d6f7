//! The base station: the base side of the uplink on a byte stream from a serial IR tower
//! (docs/model.md §7.18).
//!
//! [`Base`] is sans-I/O: fed the bytes that arrive and the time, it answers with the bytes
//! to send back (framed acknowledgements) and keeps one [`Receiver`] per upload. Packets
//! are framed on the line by [`preyswarm_robot::uplink::frame`], so garbage costs only the
//! packets it overlaps. Robots upload one after another; an upload begins with its format
//! packet (packet 0, one byte of payload, the only one-byte payload there is), which also
//! ends the upload before it: a robot that disconnects half-way is reported lost with its
//! reason when the next one begins, or when nothing has arrived for the idle time. An
//! upload counts from its robot's number (packet 1) on: a format packet is the same bytes
//! whether it repeats the open upload's first packet or begins another robot's, so a
//! robot that stops after its format packet leaves no trace. A
//! robot whose last acknowledgement was lost sends its last packet again; the base still
//! answers it until the next upload begins. [`Base::run_files`] writes what arrived as a
//! run directory that `preyswarm analyse` reads unchanged.

use crate::step::robot_name;
use crate::timeseries::{csv_text, csv_writer};
use preyswarm_robot::CYCLES_PER_S;
use preyswarm_robot::uplink::{Deframer, Outcome, Receiver, frame, parse_data};
use serde_json::json;

/// One upload the base has seen, open or finished.
#[derive(Clone, Debug)]
pub struct Upload {
    /// Its place among the uploads (from 1).
    pub index: usize,
    receiver: Receiver,
    /// Valid data packets that arrived, repeats included.
    pub packets: u32,
    /// Of those, repeats of a packet already processed (the robot's retries).
    pub repeats: u32,
    last_ms: u64,
    /// What the base made of it, once it is over.
    pub outcome: Option<Outcome>,
}

impl Upload {
    /// The robot's number, once its first constant has arrived.
    pub fn robot(&self) -> Option<u32> {
        self.receiver.robot()
    }

    /// Whether the whole log has arrived and checked out.
    pub fn complete(&self) -> bool {
        self.receiver.is_complete()
    }

    /// The robot's name (`Mind3`), or the upload's place if its number never arrived.
    pub fn name(&self) -> String {
        self.robot().map_or_else(|| format!("upload {} (robot unknown)", self.index), robot_name)
    }

    /// A status line: packets, retries, and complete, receiving or lost with the reason.
    pub fn status(&self) -> String {
        let state = match &self.outcome {
            Some(Outcome::Whole { records, .. }) => format!("complete, {} records", records.len()),
            Some(Outcome::Lost(r)) => format!("LOST: {r}"),
            None if self.complete() => "complete".to_string(),
            None => "receiving".to_string(),
        };
        format!("{:<8} packets {:>5}  retries {:>4}  {state}", self.name(), self.packets, self.repeats)
    }
}

/// The base station's state.
#[derive(Clone, Debug)]
pub struct Base {
    deframer: Deframer,
    idle_ms: u64,
    uploads: Vec<Upload>,
}

impl Base {
    /// A base that closes an upload when nothing of it has arrived for `idle_ms`.
    pub fn new(idle_ms: u64) -> Base {
        Base { deframer: Deframer::new(), idle_ms, uploads: Vec::new() }
    }

    /// Bytes arrived at `now_ms`: appends the bytes to send back to `reply`. Returns
    /// whether any upload's state changed (for a live display).
    pub fn feed(&mut self, bytes: &[u8], now_ms: u64, reply: &mut Vec<u8>) -> bool {
        let mut changed = false;
        for &b in bytes {
            let Some(p) = self.deframer.push(b) else { continue };
            let Some((seq, payload)) = parse_data(p.as_bytes()) else { continue };
            let open = self.uploads.last().filter(|u| u.outcome.is_none());
            // A format packet begins an upload. It may also repeat the open upload's own
            // first packet (its acknowledgement lost): the two are the same bytes, so an
            // upload that has not yet sent its robot's number simply starts afresh.
            if seq == 0 && payload.len() == 1 {
                self.close_open();
                let index = self.uploads.len() + 1;
                self.uploads.push(Upload {
                    index,
                    receiver: Receiver::new(),
                    packets: 0,
                    repeats: 0,
                    last_ms: now_ms,
                    outcome: None,
                });
            } else if open.is_none() {
                continue; // a stray packet between uploads
            }
            let u = self.uploads.last_mut().expect("an open upload");
            let before = u.receiver.processed();
            u.packets += 1;
            u.last_ms = now_ms;
            if let Some(ack) = u.receiver.receive(p.as_bytes()) {
                let (f, n) = frame(ack.as_bytes());
                reply.extend_from_slice(&f[..n]);
            }
            u.repeats += (u.receiver.processed() == before) as u32;
            changed = true;
        }
        changed
    }

    /// The time is `now_ms`: closes the open upload if it has been idle too long. Returns
    /// whether it did.
    pub fn tick(&mut self, now_ms: u64) -> bool {
        match self.uploads.last() {
            Some(u) if u.outcome.is_none() && now_ms.saturating_sub(u.last_ms) > self.idle_ms => {
                self.close_open();
                true
            }
            _ => false,
        }
    }

    /// Closes the open upload with its outcome; one that never said its robot's number
    /// (only its format packet arrived) is dropped, as nothing of it can be told apart
    /// from a repeat or reported.
    fn close_open(&mut self) {
        if let Some(u) = self.uploads.last_mut().filter(|u| u.outcome.is_none()) {
            if u.robot().is_none() {
                self.uploads.pop();
            } else {
                u.outcome = Some(u.receiver.outcome());
            }
        }
    }

    /// Closes the open upload (the session is over).
    pub fn finish(&mut self) {
        self.close_open();
    }

    /// Every upload so far, in order.
    pub fn uploads(&self) -> &[Upload] {
        &self.uploads
    }

    /// Uploads that are over.
    pub fn closed(&self) -> usize {
        self.uploads.iter().filter(|u| u.outcome.is_some()).count()
    }

    /// Frames dropped as garbage so far.
    pub fn garbage(&self) -> u32 {
        self.deframer.dropped()
    }

    /// The run directory's files: `events.csv` (the whole logs, in time order),
    /// `summary.json` (each upload's robot, header, packets, retries and outcome; the
    /// lost logs; the run's length, the longest any header reports) and `manifest.json`
    /// (`manifest` with the provenance block added). Closes the open upload first.
    pub fn run_files(&mut self, manifest: serde_json::Value) -> Vec<(&'static str, Vec<u8>)> {
        self.close_open();
        let mut rows = Vec::new();
        let mut robots = Vec::new();
        let mut lost = Vec::new();
        let mut duration_cycles = 0u32;
        for u in &self.uploads {
            let name = u.name();
            match u.outcome.as_ref().expect("closed") {
                Outcome::Whole { header, records } => {
                    duration_cycles = duration_cycles.max(header.duration_cycles);
                    rows.extend(records.iter().map(|e| (e.cycle, name.clone(), e.kind.name())));
                    robots.push(json!({
                        "name": name, "pool_id": header.robot, "header": header,
                        "upload": { "whole": true, "packets": u.packets, "retries": u.repeats },
                    }));
                }
                Outcome::Lost(reason) => {
                    lost.push(name.clone());
                    robots.push(json!({
                        "name": name, "pool_id": u.robot(),
                        "upload": { "whole": false, "packets": u.packets, "retries": u.repeats, "lost_reason": reason.to_string() },
                    }));
                }
            }
        }
        rows.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
        let mut w = csv_writer(Vec::new());
        let _ = w.write_record(["time_s", "robot", "event"]);
        for (cycle, name, kind) in &rows {
            let _ = w.write_record([crate::output::event_time(*cycle).as_str(), name, kind]);
        }
        let summary = json!({
            "duration_s": duration_cycles as f64 / CYCLES_PER_S as f64,
            "uploads": self.uploads.len(),
            "garbage_frames": self.garbage(),
            "logs_lost": lost,
            "robots": robots,
        });
        let mut manifest = manifest;
        manifest["provenance"] = crate::provenance::block();
        vec![
            ("events.csv", csv_text(w).into_bytes()),
            ("summary.json", serde_json::to_vec_pretty(&summary).expect("JSON")),
            ("manifest.json", serde_json::to_vec_pretty(&manifest).expect("JSON")),
        ]
    }
}
