//! `preyswarm base` end to end over a pseudo-terminal pair: robots' uploads go through a
//! seeded lossy channel onto one end, the base station reads the other. The outcome of each
//! upload (the log delivered, or lost with its reason) and every packet put on the air must
//! equal the in-process uplink's for the same channel seed; and the run directory the base
//! writes must be one `analyse` reads.
#![cfg(unix)]

use preyswarm_robot::board::{Clock, IrLink, upload};
use preyswarm_robot::uplink::{Deframer, MAX_PACKET, Outcome, Packet, Sender, SenderState, UploadHeader, frame};
use preyswarm_robot::{Event, EventKind};
use preyswarm_sim::uplink::{Channel, UplinkParams, upload_recorded};
use preyswarm_world::rng::{Stream, stream};
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, FromRawFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// A pseudo-terminal pair: the master end, the slave's path, and the slave held open so
/// the master never reads end-of-file while the base opens it.
fn pty() -> (File, String, File) {
    // SAFETY: plain libc calls on descriptors this function owns.
    unsafe {
        let m = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY);
        assert!(m >= 0 && libc::grantpt(m) == 0 && libc::unlockpt(m) == 0, "no pseudo-terminal");
        let mut name = [0 as libc::c_char; 128];
        assert_eq!(libc::ptsname_r(m, name.as_mut_ptr(), name.len()), 0);
        let path = std::ffi::CStr::from_ptr(name.as_ptr()).to_str().unwrap().to_string();
        let s = libc::open(name.as_ptr(), libc::O_RDWR | libc::O_NOCTTY);
        assert!(s >= 0);
        let mut t: libc::termios = std::mem::zeroed();
        assert_eq!(libc::tcgetattr(s, &mut t), 0);
        libc::cfmakeraw(&mut t);
        assert_eq!(libc::tcsetattr(s, libc::TCSANOW, &t), 0);
        (File::from_raw_fd(m), path, File::from_raw_fd(s))
    }
}

/// Waits up to `ms` for bytes on `f`; returns what arrived (empty on timeout).
fn read_some(f: &mut File, ms: i32, buf: &mut [u8]) -> usize {
    let mut p = libc::pollfd { fd: f.as_raw_fd(), events: libc::POLLIN, revents: 0 };
    // SAFETY: one pollfd of a descriptor we own.
    if unsafe { libc::poll(&mut p, 1, ms) } <= 0 {
        return 0;
    }
    f.read(buf).unwrap_or(0)
}

/// A robot's IR link onto the line: packets cross the seeded channel before the line, and
/// acknowledgements after it, exactly as in the simulated uplink. The clock is virtual; a
/// packet the channel lost or corrupted (which the base drops unanswered) is not waited
/// for in real time.
struct LineLink<'a> {
    line: &'a mut File,
    channel: &'a mut Channel<preyswarm_world::rng::StreamRng>,
    deframer: Deframer,
    now: u64,
    answered: bool,
    sent: Vec<Packet>,
    stop_after: Option<usize>,
}

impl<'a> LineLink<'a> {
    /// A robot on `line` whose packets cross `channel`; it goes silent after `stop_after`
    /// packets, if given (a robot that disconnects).
    fn new(
        line: &'a mut File,
        channel: &'a mut Channel<preyswarm_world::rng::StreamRng>,
        stop_after: Option<usize>,
    ) -> Self {
        LineLink { line, channel, deframer: Deframer::new(), now: 0, answered: false, sent: Vec::new(), stop_after }
    }
}

impl Clock for LineLink<'_> {
    fn now_ms(&mut self) -> u64 {
        self.now
    }
}

impl IrLink for LineLink<'_> {
    fn send(&mut self, packet: &[u8]) {
        let p = Packet::from_bytes(packet).unwrap();
        self.sent.push(p);
        if self.stop_after.is_some_and(|n| self.sent.len() > n) {
            self.answered = false; // disconnected: nothing reaches the line
            return;
        }
        self.answered = match self.channel.data(p) {
            Some(rx) => {
                let (f, n) = frame(rx.as_bytes());
                self.line.write_all(&f[..n]).unwrap();
                rx == p
            }
            None => false,
        };
    }

    fn receive(&mut self, buf: &mut [u8; MAX_PACKET], until_ms: u64) -> Option<usize> {
        if std::mem::take(&mut self.answered) {
            let start = Instant::now();
            let mut b = [0u8; 64];
            'wait: while start.elapsed() < Duration::from_secs(20) {
                let n = read_some(self.line, 100, &mut b);
                for &x in &b[..n] {
                    if let Some(ack) = self.deframer.push(x) {
                        if let Some(a) = self.channel.ack(ack) {
                            buf[..a.len()].copy_from_slice(a.as_bytes());
                            self.now += 40;
                            return Some(a.len());
                        }
                        break 'wait;
                    }
                }
            }
        }
        self.now = self.now.max(until_ms);
        None
    }
}

fn log(n: u32, seed: u32) -> Vec<Event> {
    let kinds = [EventKind::Exit, EventKind::Retrieval, EventKind::Exit, EventKind::Timeout];
    (0..n).map(|i| Event { cycle: 37 * i + seed * 3 + i * i % 11, kind: kinds[(i as usize) % 4] }).collect()
}

fn header(robot: u32, records: u32) -> UploadHeader {
    let leaving = preyswarm_robot::LeavingParams::default();
    UploadHeader::new(robot, &leaving, 2280, 24_000 + records)
}

fn base(port: &str, robots: usize, out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_preyswarm"))
        .args(["base", "--port", port, "--robots", &robots.to_string(), "--ack-timeout", "0.05", "-q", "--out"])
        .arg(out)
        .spawn()
        .unwrap()
}

fn finish(mut child: Child) {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            assert!(s.success(), "base failed: {s}");
            return;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "base did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("preyswarm-base-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// What the base's summary.json says of each upload: the robot and its lost reason, if any.
fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn the_base_on_a_line_equals_the_in_process_uplink_packet_for_packet() {
    let mut whole_seen = 0;
    for (k, loss) in [0.0, 0.2, 0.5].into_iter().enumerate() {
        let params = UplinkParams { loss, ..UplinkParams::default() };
        let (mut master, path, _slave) = pty();
        let out = tmp(&format!("loss{k}"));
        let uploads: Vec<(UploadHeader, Vec<Event>)> =
            (1..=6).map(|r| (header(r, 10 + 3 * r), log(10 + 3 * r, r))).collect();
        // In process, over the simulated link, each robot's own channel stream.
        let expected: Vec<_> = uploads
            .iter()
            .enumerate()
            .map(|(i, (h, l))| {
                upload_recorded(
                    h,
                    l,
                    &params,
                    &mut Channel::new(params, stream(9 + k as u64, Stream::Uplink, i as u64)),
                )
            })
            .collect();
        // The base sees the uploads that said their robot's number.
        let visible: Vec<usize> = (0..uploads.len())
            .filter(|&i| {
                !matches!(
                    expected[i].0.outcome,
                    Outcome::Lost(preyswarm_robot::uplink::LostReason::Incomplete { packets: 0 | 1, .. })
                )
            })
            .collect();
        let child = base(&path, visible.len(), &out);
        std::thread::sleep(Duration::from_millis(300));
        for (i, (h, l)) in uploads.iter().enumerate() {
            let mut channel = Channel::new(params, stream(9 + k as u64, Stream::Uplink, i as u64));
            let mut link = LineLink::new(&mut master, &mut channel, None);
            let mut sender = Sender::new(h, l, 1000, params.tries);
            let state = upload(&mut link, &mut sender);
            assert_eq!(link.sent, expected[i].1, "loss {loss}, robot {}: the packets on the air", i + 1);
            assert_eq!(state == SenderState::Delivered, expected[i].0.robot_delivered);
        }
        finish(child);
        let s = summary(&out);
        let robots = s["robots"].as_array().unwrap();
        assert_eq!(robots.len(), visible.len(), "loss {loss}: {s}");
        let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
        for (r, &i) in robots.iter().zip(&visible) {
            let name = format!("Mind{}", i + 1);
            assert_eq!(r["name"], name.as_str());
            match &expected[i].0.outcome {
                Outcome::Whole { header, records } => {
                    whole_seen += 1;
                    assert_eq!(r["upload"]["whole"], true, "loss {loss}, {name}");
                    assert_eq!(serde_json::from_value::<UploadHeader>(r["header"].clone()).unwrap(), *header);
                    let rows: Vec<&str> = events.lines().filter(|l| l.contains(&format!(",{name},"))).collect();
                    let want: Vec<String> = records
                        .iter()
                        .map(|e| format!("{}.{},{name},{}", e.cycle / 10, e.cycle % 10, e.kind.name()))
                        .collect();
                    assert_eq!(rows, want, "loss {loss}, {name}: the log as sent, unaltered");
                }
                Outcome::Lost(reason) => {
                    assert_eq!(r["upload"]["lost_reason"], reason.to_string().as_str(), "loss {loss}, {name}");
                    assert!(s["logs_lost"].as_array().unwrap().iter().any(|x| x == name.as_str()));
                }
            }
        }
        if loss == 0.0 {
            // A clean line delivers everything, and analyse takes the directory as it is.
            assert_eq!(visible.len(), 6);
            let (a, control) = (tmp("analyse"), tmp("control"));
            std::fs::create_dir_all(&control).unwrap();
            for f in ["events.csv", "summary.json", "manifest.json"] {
                std::fs::copy(out.join(f), control.join(f)).unwrap();
            }
            let o = Command::new(env!("CARGO_BIN_EXE_preyswarm"))
                .args(["analyse", "-q", "--base"])
                .arg(&out)
                .arg("--control")
                .arg(&control)
                .arg("--out")
                .arg(&a)
                .output()
                .unwrap();
            assert!(o.status.success(), "analyse refused the base's directory: {}", String::from_utf8_lossy(&o.stderr));
        }
    }
    assert!(whole_seen >= 10, "most uploads arrive whole ({whole_seen})");
}

#[test]
fn the_base_survives_a_robot_that_disconnects_garbage_and_uploads_in_a_row() {
    let params = UplinkParams { loss: 0.0, corruption: 0.0, ack_corruption: 0.0, ..UplinkParams::default() };
    let (mut master, path, _slave) = pty();
    let out = tmp("survive");
    let child = base(&path, 3, &out);
    std::thread::sleep(Duration::from_millis(300));
    let send = |master: &mut File, robot: u32, stop_after: Option<usize>| {
        let (h, l) = (header(robot, 12), log(12, robot));
        let mut channel = Channel::new(params, stream(1, Stream::Uplink, robot as u64));
        let mut link = LineLink::new(master, &mut channel, stop_after);
        upload(&mut link, &mut Sender::new(&h, &l, 1000, 3))
    };
    // Robot 1 goes after seven packets (its record count never arrives); garbage follows.
    assert_eq!(send(&mut master, 1, Some(7)), SenderState::GaveUp);
    master.write_all(&[0x13, 0x37, 0x00, 0xFF, 0xFF, 0xFF, 0x42, 0x00, 0x00]).unwrap();
    master.write_all(&[0x55; 50]).unwrap();
    master.write_all(&[0x00]).unwrap();
    // Robots 2 and 3 upload one after the other.
    assert_eq!(send(&mut master, 2, None), SenderState::Delivered);
    assert_eq!(send(&mut master, 3, None), SenderState::Delivered);
    finish(child);
    let s = summary(&out);
    let names: Vec<&str> = s["robots"].as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["Mind1", "Mind2", "Mind3"]);
    assert_eq!(s["logs_lost"], serde_json::json!(["Mind1"]));
    assert_eq!(s["robots"][0]["upload"]["lost_reason"], "upload incomplete after 7 packets (before the record count)");
    assert!(s["garbage_frames"].as_u64().unwrap() >= 2, "{s}");
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    for robot in [2, 3] {
        assert_eq!(events.lines().filter(|l| l.contains(&format!(",Mind{robot},"))).count(), 12);
    }
    assert!(!events.contains("Mind1"));
}

/// A base waiting for four robots, with the flags `extra`, that receives robot `robot`'s
/// whole log of `records` records and is then left to `then`: what it printed, and its run
/// directory.
fn one_of_four(name: &str, extra: &[&str], robot: u32, records: u32, then: impl FnOnce(&Child)) -> (Output, PathBuf) {
    let params = UplinkParams { loss: 0.0, corruption: 0.0, ack_corruption: 0.0, ..UplinkParams::default() };
    let (mut master, path, _slave) = pty();
    let out = tmp(name);
    let child = Command::new(env!("CARGO_BIN_EXE_preyswarm"))
        .args(["base", "--port", &path, "--robots", "4", "--ack-timeout", "0.05", "-q", "--out"])
        .arg(&out)
        .args(extra)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let (h, l) = (header(robot, records), log(records, robot));
    let mut channel = Channel::new(params, stream(1, Stream::Uplink, robot as u64));
    let mut link = LineLink::new(&mut master, &mut channel, None);
    assert_eq!(upload(&mut link, &mut Sender::new(&h, &l, 1000, 10)), SenderState::Delivered);
    then(&child);
    (child.wait_with_output().unwrap(), out)
}

#[test]
fn a_base_waiting_for_robots_that_never_come_writes_what_arrived() {
    let (o, out) = one_of_four("give-up", &["--give-up", "1"], 7, 5, |_| {});
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("writing the 1 uploads received, of the 4 expected"));
    let s = summary(&out);
    assert_eq!(s["robots"][0]["name"], "Mind7");
    assert_eq!(s["robots"][0]["upload"]["whole"], true);
}

#[test]
fn a_base_stopped_by_ctrl_c_writes_what_arrived() {
    // Three robots still to come, and 900 s before it would give up: Ctrl-C.
    let mut stopped = None;
    let (o, out) = one_of_four("interrupted", &[], 9, 6, |child| {
        // SAFETY: a signal to the child this test spawned.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) }, 0);
        stopped = Some(Instant::now());
    });
    assert!(stopped.unwrap().elapsed() < Duration::from_secs(10), "the base went on after Ctrl-C");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("interrupted: writing the 1 uploads received, of the 4 expected")
    );
    let s = summary(&out);
    assert_eq!(s["robots"][0]["name"], "Mind9");
    assert_eq!(s["robots"][0]["upload"]["whole"], true);
    assert_eq!(std::fs::read_to_string(out.join("events.csv")).unwrap().matches("Mind9").count(), 6);
}
