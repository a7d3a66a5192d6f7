//! Traces: one robot's control cycles as the simulator ran them (the readings in, the cues
//! heard, the commands out), to replay on the robot's firmware and compare cycle for cycle
//! (docs/model.md §7.17).
//!
//! A trace file is the 8 bytes [`MAGIC`], the length of the header as a little-endian
//! u32, the [`TraceHeader`] (postcard-encoded: everything needed to build the same
//! controller), then one record of [`RECORD`] bytes per control cycle:
//!
//! | bytes | content |
//! |---|---|
//! | 0–1 | the shared front input, u16 LE |
//! | 2–3 | the back light reading, u16 LE |
//! | 4 | the front bumper, 0 or 1 |
//! | 5 | the cues heard after the step: the first in the low nibble, a second in the high one (event codes 5 and 6; 0: none) |
//! | 6–14 | the command: left and right track as f32 bits LE, the gripper motor (0 off, 1 close, 2 open) |
//!
//! The firmware's answer (see [`Output`]) is its command of every cycle in the same 9-byte
//! form, then the packets of its log upload, then the instruction counts it measured.

use crate::leaving::{Cue, LeavingParams, Rule};
use crate::log::{EventKind, LogBuffer};
use crate::{Command, Controller, ControllerParams, GripperMotor, Readings, Thresholds};
use serde::{Deserialize, Serialize};

/// The first bytes of a trace file.
pub const MAGIC: [u8; 8] = *b"PSTRACE1";
/// Bytes per control cycle in a trace.
pub const RECORD: usize = 15;
/// Bytes of a command.
pub const COMMAND: usize = 9;
/// The longest encoded header (far more than the parameters take).
pub const MAX_HEADER: usize = 1024;

/// What it takes to build the robot's controller exactly as the simulator built it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceHeader {
    /// The robot's pool number (its upload's robot constant).
    pub robot: u32,
    /// The seed of its controller's random stream.
    pub controller_seed: u64,
    /// Whether it started searching (E0) rather than resting.
    pub start_searching: bool,
    /// Control cycles recorded.
    pub cycles: u32,
    /// The control program's parameters.
    pub controller: ControllerParams,
    /// Its leaving rule.
    pub leaving: LeavingParams,
    /// Its calibrated thresholds.
    pub thresholds: Thresholds,
}

impl TraceHeader {
    /// The controller the trace starts from, logging into a buffer of type `L`.
    pub fn controller<L: LogBuffer>(&self) -> Controller<Rule, L> {
        let mut c =
            Controller::with_buffer(self.controller, self.thresholds, self.leaving.build(), self.controller_seed);
        if self.start_searching {
            c.start_searching();
        }
        c
    }

    /// The header's bytes, written into `buf`: what follows the length in a trace file.
    pub fn encode<'b>(&self, buf: &'b mut [u8]) -> Option<&'b mut [u8]> {
        postcard::to_slice(self, buf).ok()
    }

    /// A header from its bytes, if they are one.
    pub fn decode(bytes: &[u8]) -> Option<TraceHeader> {
        postcard::from_bytes(bytes).ok()
    }
}

/// One recorded control cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cycle {
    /// The readings the controller stepped on.
    pub readings: Readings,
    /// The nest-mates' broadcasts it took in after the step, in order (rules that listen
    /// only).
    pub heard: [Option<Cue>; 2],
    /// The command it answered.
    pub command: Command,
}

fn cue_code(c: Option<Cue>) -> u8 {
    c.map_or(0, |c| c.event().code())
}

fn cue_of(code: u8) -> Option<Option<Cue>> {
    match EventKind::from_code(code) {
        None if code == 0 => Some(None),
        Some(EventKind::HeardSuccess) => Some(Some(Cue::HeardSuccess)),
        Some(EventKind::HeardFailure) => Some(Some(Cue::HeardFailure)),
        _ => None,
    }
}

impl Cycle {
    /// The cycle's [`RECORD`] bytes.
    pub fn encode(&self) -> [u8; RECORD] {
        let mut b = [0u8; RECORD];
        b[0..2].copy_from_slice(&self.readings.front.to_le_bytes());
        b[2..4].copy_from_slice(&self.readings.back.to_le_bytes());
        b[4] = self.readings.front_bumper as u8;
        b[5] = cue_code(self.heard[0]) | cue_code(self.heard[1]) << 4;
        b[6..].copy_from_slice(&encode_command(&self.command));
        b
    }

    /// A cycle from its bytes, if they are valid.
    pub fn decode(b: &[u8; RECORD]) -> Option<Cycle> {
        let readings = Readings {
            front: u16::from_le_bytes([b[0], b[1]]),
            back: u16::from_le_bytes([b[2], b[3]]),
            front_bumper: match b[4] {
                0 => false,
                1 => true,
                _ => return None,
            },
        };
        let heard = [cue_of(b[5] & 0x0F)?, cue_of(b[5] >> 4)?];
        let command = decode_command(b[6..].try_into().ok()?)?;
        Some(Cycle { readings, heard, command })
    }
}

/// A command's [`COMMAND`] bytes: both tracks' f32 bits, then the gripper motor.
pub fn encode_command(c: &Command) -> [u8; COMMAND] {
    let mut b = [0u8; COMMAND];
    b[0..4].copy_from_slice(&c.left.to_bits().to_le_bytes());
    b[4..8].copy_from_slice(&c.right.to_bits().to_le_bytes());
    b[8] = match c.gripper {
        GripperMotor::Off => 0,
        GripperMotor::Close => 1,
        GripperMotor::Open => 2,
    };
    b
}

/// A command from its bytes, if the gripper's byte is valid.
pub fn decode_command(b: &[u8; COMMAND]) -> Option<Command> {
    let f = |i: usize| f32::from_bits(u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]));
    let gripper = match b[8] {
        0 => GripperMotor::Off,
        1 => GripperMotor::Close,
        2 => GripperMotor::Open,
        _ => return None,
    };
    Some(Command { left: f(0), right: f(4), gripper })
}

/// After a cycle's step, what the simulator did between steps: the robot's own broadcast
/// taken (a robot puts it on the air), then the cues heard, in order.
pub fn after_step<L: LogBuffer>(c: &mut Controller<Rule, L>, heard: &[Option<Cue>; 2]) {
    c.take_broadcast();
    for cue in heard.iter().flatten() {
        c.hear(*cue);
    }
}

/// A trace file whole: its header and cycles (host only).
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// How to build the controller.
    pub header: TraceHeader,
    /// Every control cycle, in order.
    pub cycles: Vec<Cycle>,
}

#[cfg(feature = "std")]
impl Trace {
    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut buf = [0u8; MAX_HEADER];
        let head = self.header.encode(&mut buf).expect("the parameters fit in MAX_HEADER bytes");
        let mut out = Vec::with_capacity(12 + head.len() + RECORD * self.cycles.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&(head.len() as u32).to_le_bytes());
        out.extend_from_slice(head);
        for c in &self.cycles {
            out.extend_from_slice(&c.encode());
        }
        out
    }

    /// A trace from a file's bytes, or what is wrong with them.
    pub fn from_bytes(b: &[u8]) -> Result<Trace, String> {
        if b.len() < 12 || b[..8] != MAGIC {
            return Err("not a preyswarm trace (it does not start with PSTRACE1)".into());
        }
        let n = u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize;
        let head = b.get(12..12 + n).ok_or("the trace ends inside its header")?;
        let header = TraceHeader::decode(head).ok_or("the trace's header is not valid")?;
        let body = &b[12 + n..];
        if body.len() != RECORD * header.cycles as usize {
            return Err(format!(
                "the trace holds {} bytes of records, its header announces {} cycles of {RECORD}",
                body.len(),
                header.cycles
            ));
        }
        let cycles = body
            .chunks_exact(RECORD)
            .enumerate()
            .map(|(i, r)| {
                Cycle::decode(r.try_into().expect("RECORD bytes")).ok_or(format!("cycle {} is not valid", i + 1))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Trace { header, cycles })
    }
}

/// What a firmware writes back after replaying a trace: its commands, its upload's packets
/// and the instructions it counted (host only, to read it).
///
/// The file: [`COMMAND`] bytes per cycle; a u32 LE packet count and each packet as a length
/// byte and its bytes; then four u64 LE: the most instructions one control step took, the
/// cycle (from 1) where it did, the instructions of all steps together, and the deepest
/// use of the stack in bytes.
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// The command of every cycle.
    pub commands: Vec<Command>,
    /// The upload's packets in the order sent (a base that acknowledges each).
    pub packets: Vec<Vec<u8>>,
    /// The most instructions of one control step.
    pub worst_instructions: u64,
    /// The cycle of that step (from 1).
    pub worst_cycle: u64,
    /// The instructions of every step together.
    pub total_instructions: u64,
    /// The most stack the firmware used, in bytes.
    pub stack_bytes: u64,
}

#[cfg(feature = "std")]
impl Output {
    /// A firmware's output for a trace of `cycles` cycles, or what is wrong with it.
    pub fn from_bytes(b: &[u8], cycles: usize) -> Result<Output, String> {
        let short = || format!("the output ends early ({} bytes)", b.len());
        let body = b.get(..COMMAND * cycles).ok_or_else(short)?;
        let commands = body
            .chunks_exact(COMMAND)
            .enumerate()
            .map(|(i, c)| {
                decode_command(c.try_into().expect("COMMAND bytes")).ok_or(format!("command {} is not valid", i + 1))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut at = COMMAND * cycles;
        let count = u32::from_le_bytes(b.get(at..at + 4).ok_or_else(short)?.try_into().expect("4 bytes"));
        at += 4;
        let mut packets = Vec::new();
        for _ in 0..count {
            let n = *b.get(at).ok_or_else(short)? as usize;
            packets.push(b.get(at + 1..at + 1 + n).ok_or_else(short)?.to_vec());
            at += 1 + n;
        }
        let word = |k: usize| -> Result<u64, String> {
            Ok(u64::from_le_bytes(b.get(at + 8 * k..at + 8 * k + 8).ok_or_else(short)?.try_into().expect("8 bytes")))
        };
        let out = Output {
            commands,
            packets,
            worst_instructions: word(0)?,
            worst_cycle: word(1)?,
            total_instructions: word(2)?,
            stack_bytes: word(3)?,
        };
        if b.len() != at + 32 {
            return Err(format!("{} bytes follow the output's end", b.len() - at - 32));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::leaving::RuleKind;

    #[test]
    fn a_trace_reads_back_as_written_and_refuses_what_is_not_one() {
        let header = TraceHeader {
            robot: 3,
            controller_seed: 0xDEAD_BEEF_0123,
            start_searching: true,
            cycles: 3,
            controller: ControllerParams { t_l: 200.5, log_capacity: 77, ..ControllerParams::default() },
            leaving: LeavingParams { rule: RuleKind::Argos, social_delta: 0.125, ..LeavingParams::default() },
            thresholds: Thresholds { b_t: 61, p_t: 502, n_t: 699, front_sd: 2.25, back_sd: 3.5 },
        };
        let cycles = vec![
            Cycle {
                readings: Readings { front: 1023, back: 12, front_bumper: true },
                heard: [None, None],
                command: Command::STOP,
            },
            Cycle {
                readings: Readings { front: 40, back: 999, front_bumper: false },
                heard: [Some(Cue::HeardFailure), Some(Cue::HeardSuccess)],
                command: Command { left: -0.3, right: 0.7, gripper: GripperMotor::Open },
            },
            Cycle {
                readings: Readings { front: 0, back: 0, front_bumper: false },
                heard: [Some(Cue::HeardSuccess), None],
                command: Command::gripper(GripperMotor::Close),
            },
        ];
        let t = Trace { header, cycles };
        let bytes = t.to_bytes();
        assert_eq!(bytes.len(), 12 + u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize + 3 * RECORD);
        assert_eq!(Trace::from_bytes(&bytes), Ok(t.clone()));
        // A cut file, a wrong magic, a bad bumper byte and a cue that is not one are refused.
        assert!(Trace::from_bytes(&bytes[..bytes.len() - 1]).unwrap_err().contains("announces 3 cycles"));
        let mut bad = bytes.clone();
        bad[0] = b'X';
        assert!(Trace::from_bytes(&bad).is_err());
        let first = bytes.len() - 3 * RECORD;
        let mut bad = bytes.clone();
        bad[first + 4] = 2;
        assert_eq!(Trace::from_bytes(&bad), Err("cycle 1 is not valid".into()));
        let mut bad = bytes;
        bad[first + 5] = 0x02; // a retrieval is not a cue
        assert_eq!(Trace::from_bytes(&bad), Err("cycle 1 is not valid".into()));
    }
}
