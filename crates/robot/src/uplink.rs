//! Both ends of the log uplink and the packet format they share (docs/model.md §7.10).
//!
//! At the end of a run each robot uploads its event log to the base over an infrared link
//! that drops packets, corrupts them, and carries at most [`MAX_PACKET`] bytes each. The
//! robot sends one data packet at a time and waits for the base's acknowledgement; without
//! one after the timeout it sends the packet again, at most `max_tries` times in all, and
//! then gives up. The [`Sender`] is a sans-I/O state machine: it is told the time and the
//! packets that arrive, and says what to put on the air; the channel is someone else's.
//!
//! # Packets
//!
//! A **data packet** (robot → base) is `seq | payload | check`: one sequence byte (the
//! packet's index modulo 256), a payload of 1 to 5 bytes, and a CRC-16/CCITT-FALSE of the
//! sequence byte and payload, big-endian. An **acknowledgement** (base → robot) is
//! `0xAC | seq | status | check`: the tag, the sequence byte it acknowledges, a status
//! (0 processed, 1 refused), and the CRC-16 of the first three bytes. A packet whose check
//! fails is dropped by whoever receives it.
//!
//! The payloads of format 1, in order (integers little-endian):
//!
//! | packet | payload | bytes |
//! |---|---|---|
//! | format | `0x01` | 1 |
//! | 9 constants | key (1 to 9, in order), u32 value | 5 each |
//! | record count | `0x10`, u32 count | 5 |
//! | each record | event code, u32 time in control cycles (0.1 s) | 5 each |
//! | trailer | `0x20`, u32 CRC-32 of every payload before it, concatenated | 5 |
//!
//! The constants: 1 robot (pool number), 2 rule (its code: 0 VDR, 1 FDR, 2 constant,
//! 3 history-totals, 4 history-mean-time, 5 time-threshold, 6 time-threshold-adaptive,
//! 7 response-threshold, 8 argos), 3 P_init, 4 P_min, 5 P_max, 6 Δ, 7 the constant rule's
//! P_l (each an f32's bits), 8 T_L and 9 the run's length (both in control cycles). The
//! event codes: 1 exit, 2 retrieval, 3 timeout, and under a rule that listens to cues
//! 4 collision, 5 heard a retrieval, 6 heard a give-up.
//!
//! **Format 2** is format 1 with the format byte `0x02` and, after constant 9, the rule's
//! own constants (`RuleKind::own_keys`, f32 bits) as keys 10 onwards. A robot sends
//! format 2 exactly when its rule has constants of its own, so the thesis's rules upload
//! as they always did.
//!
//! The sequence byte lets the base tell a repeat (its acknowledgement was lost) from the
//! next packet, so a record is never taken twice or shifted; the trailer's CRC-32 checks
//! the whole log end to end, so a corruption that slips past a packet's CRC-16 makes the
//! log lost, never altered.
//!
//! The [`Receiver`] is the base's side: a sans-I/O state machine that, fed the packets
//! that arrive, answers with the acknowledgements to send and rebuilds the robot's log. It
//! accepts a log only when every packet arrived in order, the record count matches, every
//! record is valid and the trailer's CRC-32 of the whole upload agrees; anything else is
//! reported lost with its [`LostReason`]. Both sides live here so that one module owns the
//! wire format.

use crate::leaving::{LeavingParams, MAX_OWN, RuleKind};
use crate::log::{Event, EventKind};

/// The most bytes a packet may carry: longer ones arrived corrupted on the real robots.
pub const MAX_PACKET: usize = 8;
/// The most payload bytes of a data packet.
pub const MAX_PAYLOAD: usize = 5;
/// The format of an upload whose rule has no constants of its own.
pub const FORMAT: u8 = 1;
/// The format of an upload that carries its rule's own constants (keys 10 onwards).
pub const FORMAT_OWN: u8 = 2;
/// First byte of an acknowledgement.
pub const ACK_TAG: u8 = 0xAC;
/// Payload tag of the record count.
pub const COUNT_TAG: u8 = 0x10;
/// Payload tag of the trailer.
pub const TRAILER_TAG: u8 = 0x20;
/// How many constants format 1 carries.
pub const CONSTANTS: u8 = 9;
/// The most constants an upload carries (format 2 with a rule of [`MAX_OWN`] own constants).
pub const MAX_CONSTANTS: usize = CONSTANTS as usize + MAX_OWN;

/// One packet: at most [`MAX_PACKET`] bytes.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Packet {
    bytes: [u8; MAX_PACKET],
    len: u8,
}

impl core::fmt::Debug for Packet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Packet({:02x?})", self.as_bytes())
    }
}

impl Packet {
    /// A packet from bytes, if there are at most [`MAX_PACKET`] of them.
    pub fn from_bytes(b: &[u8]) -> Option<Packet> {
        if b.len() > MAX_PACKET {
            return None;
        }
        let mut bytes = [0; MAX_PACKET];
        bytes[..b.len()].copy_from_slice(b);
        Some(Packet { bytes, len: b.len() as u8 })
    }
    /// The bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len as usize]
    }
    /// Writes the packet into `buf` and returns its length; `buf`'s bytes past the packet
    /// are overwritten too (a copy of fixed size, which a colony's uploads make once for
    /// every acknowledgement).
    pub fn copy_to(&self, buf: &mut [u8; MAX_PACKET]) -> usize {
        *buf = self.bytes;
        self.len()
    }
    /// The bytes, for a channel that corrupts them.
    pub fn as_bytes_mut(&mut self) -> &mut [u8] {
        &mut self.bytes[..self.len as usize]
    }
    /// Its length in bytes.
    pub fn len(&self) -> usize {
        self.len as usize
    }
    /// Whether it carries no bytes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection).
pub fn crc16(data: &[u8]) -> u16 {
    // Two bytes a step, by two lookups that do not wait on each other: the table is linear
    // (T[a ^ b] = T[a] ^ T[b]), so two byte steps, (c << 8) ^ T[(c >> 8) ^ b0] and then b1,
    // come to T2[(c >> 8) ^ b0] ^ T[(c & 0xFF) ^ b1]. A packet's check covers at most seven
    // bytes, which a byte at a time would look up one after another, each waiting on the last.
    let mut pairs = data.chunks_exact(2);
    let crc = pairs.by_ref().fold(0xFFFF, |crc: u16, b| {
        CRC16_TABLE2[((crc >> 8) as u8 ^ b[0]) as usize] ^ CRC16_TABLE[(crc as u8 ^ b[1]) as usize]
    });
    pairs.remainder().iter().fold(crc, |crc, &b| crc16_step(crc, b))
}

/// [`crc16`]'s register after one more byte `b`.
#[inline]
const fn crc16_step(crc: u16, b: u8) -> u16 {
    (crc << 8) ^ CRC16_TABLE[((crc >> 8) as u8 ^ b) as usize]
}

/// What eight shifts of [`crc16`]'s register do to each top byte: a byte at a time instead
/// of a bit at a time, the same checks (a base uploads a whole colony's logs at the end
/// of a run). 512 bytes, made at compile time.
const CRC16_TABLE: [u16; 256] = {
    let mut t = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut k = 0;
        while k < 8 {
            crc = if crc & 0x8000 != 0 { (crc << 1) ^ 0x1021 } else { crc << 1 };
            k += 1;
        }
        t[i] = crc;
        i += 1;
    }
    t
};

/// Sixteen shifts of [`crc16`]'s register for each top byte (the low byte zero), i.e. two
/// steps over zero bytes: the first of a pair of bytes' lookups. 512 bytes, made at compile
/// time.
const CRC16_TABLE2: [u16; 256] = {
    let mut t = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = crc16_step(crc16_step((i as u16) << 8, 0), 0);
        i += 1;
    }
    t
};

/// The [`crc16`] of every acknowledgement's first three bytes, `[ACK_TAG, seq, status]`, by
/// status code (0 processed, 1 refused) and sequence byte: made at compile time, so that
/// neither end computes it for each of a colony's acknowledgements (1 KiB).
const ACK_CRC: [[u16; 256]; 2] = {
    let mut t = [[0u16; 256]; 2];
    let mut s = 0;
    while s < 2 {
        let mut seq = 0;
        while seq < 256 {
            t[s][seq] = crc16_step(crc16_step(crc16_step(0xFFFF, ACK_TAG), seq as u8), s as u8);
            seq += 1;
        }
        s += 1;
    }
    t
};

/// [`Crc32`]'s table, as [`CRC16_TABLE`] is [`crc16`]'s (1 KiB).
const CRC32_TABLE: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = i as u32;
        let mut k = 0;
        while k < 8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
            k += 1;
        }
        t[i] = crc;
        i += 1;
    }
    t
};

/// An incremental CRC-32 (ISO-HDLC: reflected polynomial 0xEDB88320, as in zlib).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crc32(u32);

impl Default for Crc32 {
    fn default() -> Self {
        Crc32(0xFFFF_FFFF)
    }
}

impl Crc32 {
    /// Feeds bytes.
    pub fn update(&mut self, data: &[u8]) {
        for &b in data {
            self.0 = (self.0 >> 8) ^ CRC32_TABLE[(self.0 as u8 ^ b) as usize];
        }
    }
    /// The checksum of everything fed so far.
    pub fn value(&self) -> u32 {
        !self.0
    }
}

/// A data packet carrying `payload` (1 to [`MAX_PAYLOAD`] bytes) as packet `seq`.
pub fn data_packet(seq: u8, payload: &[u8]) -> Packet {
    assert!(!payload.is_empty() && payload.len() <= MAX_PAYLOAD, "payloads are 1 to 5 bytes");
    let mut p = [0u8; MAX_PAYLOAD];
    p[..payload.len()].copy_from_slice(payload);
    data_packet_of(seq, p, payload.len())
}

/// [`data_packet`] of the first `n` bytes of `p` (1 to [`MAX_PAYLOAD`], the rest zeros), as
/// the [`Sender`] makes each of its packets: copies of fixed size only.
fn data_packet_of(seq: u8, p: [u8; MAX_PAYLOAD], n: usize) -> Packet {
    let mut b = [seq, p[0], p[1], p[2], p[3], p[4], 0, 0];
    let n = 1 + n.min(MAX_PAYLOAD);
    let [c0, c1] = crc16(&b[..n]).to_be_bytes();
    b[n] = c0;
    b[n + 1] = c1;
    Packet { bytes: b, len: (n + 2) as u8 }
}

/// The sequence byte and payload of a data packet, or `None` if its length or check is wrong.
pub fn parse_data(p: &[u8]) -> Option<(u8, &[u8])> {
    if p.len() < 4 || p.len() > MAX_PACKET {
        return None;
    }
    let (body, check) = p.split_at(p.len() - 2);
    (crc16(body).to_be_bytes() == check).then(|| (body[0], &body[1..]))
}

/// What an acknowledgement says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AckStatus {
    /// The packet was processed.
    Processed,
    /// The base cannot use this upload (an unknown format or a malformed log); stop.
    Refused,
}

/// An acknowledgement of packet `seq`.
pub fn ack_packet(seq: u8, status: AckStatus) -> Packet {
    let s = match status {
        AckStatus::Processed => 0,
        AckStatus::Refused => 1,
    };
    let [c0, c1] = ACK_CRC[s as usize][seq as usize].to_be_bytes();
    Packet { bytes: [ACK_TAG, seq, s, c0, c1, 0, 0, 0], len: 5 }
}

/// The sequence byte and status of an acknowledgement, or `None` if it is not a valid one.
pub fn parse_ack(p: &[u8]) -> Option<(u8, AckStatus)> {
    // A status byte other than 0 and 1 makes no acknowledgement, whatever its check says.
    let &[ACK_TAG, seq, s @ (0 | 1), c0, c1] = p else { return None };
    if ACK_CRC[s as usize][seq as usize].to_be_bytes() != [c0, c1] {
        return None;
    }
    let status = if s == 0 { AckStatus::Processed } else { AckStatus::Refused };
    Some((seq, status))
}

/// The experiment's constants as the robot reports them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct UploadHeader {
    /// The robot's pool number.
    pub robot: u32,
    /// Its leaving rule.
    pub rule: RuleKind,
    /// P_init.
    #[cfg_attr(feature = "std", serde(serialize_with = "shortest_f32"))]
    pub p_init: f32,
    /// P_min.
    #[cfg_attr(feature = "std", serde(serialize_with = "shortest_f32"))]
    pub p_min: f32,
    /// P_max.
    #[cfg_attr(feature = "std", serde(serialize_with = "shortest_f32"))]
    pub p_max: f32,
    /// Δ.
    #[cfg_attr(feature = "std", serde(serialize_with = "shortest_f32"))]
    pub delta: f32,
    /// The constant rule's probability.
    #[cfg_attr(feature = "std", serde(serialize_with = "shortest_f32"))]
    pub constant_p: f32,
    /// T_L, in control cycles.
    pub t_l_cycles: u32,
    /// The run's length, in control cycles.
    pub duration_cycles: u32,
    /// The rule's own constants, in the order of `RuleKind::own_keys` (the rest 0);
    /// absent from files for the rules that have none.
    #[cfg_attr(feature = "std", serde(default, skip_serializing_if = "all_zero", serialize_with = "shortest_f32s"))]
    pub own: [f32; MAX_OWN],
}

#[cfg(feature = "std")]
fn all_zero(v: &[f32; MAX_OWN]) -> bool {
    v.iter().all(|&x| x == 0.0)
}

#[cfg(feature = "std")]
fn shortest_f32s<S: serde::Serializer>(v: &[f32; MAX_OWN], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(MAX_OWN))?;
    for x in v {
        seq.serialize_element(&x.to_string().parse().unwrap_or(*x as f64))?;
    }
    seq.end()
}

/// Writes an f32 as the shortest decimal that reads back to it (0.005, not the
/// 0.004999999888241291 of its widening to f64), so files show the constants as set.
#[cfg(feature = "std")]
fn shortest_f32<S: serde::Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(v.to_string().parse().unwrap_or(*v as f64))
}

impl UploadHeader {
    /// The header of robot `robot` under the leaving rule `leaving` (its constants sent
    /// as f32), with T_L and the run's length in control cycles.
    pub fn new(robot: u32, leaving: &LeavingParams, t_l_cycles: u32, duration_cycles: u32) -> UploadHeader {
        UploadHeader {
            robot,
            rule: leaving.rule,
            p_init: leaving.p_init as f32,
            p_min: leaving.p_min as f32,
            p_max: leaving.p_max as f32,
            delta: leaving.delta as f32,
            constant_p: leaving.constant_p as f32,
            t_l_cycles,
            duration_cycles,
            own: leaving.own().0.map(|v| v as f32),
        }
    }

    /// The format this header uploads as: [`FORMAT_OWN`] if its rule has constants of its
    /// own, else [`FORMAT`].
    pub fn format(&self) -> u8 {
        if self.rule.own_keys().is_empty() { FORMAT } else { FORMAT_OWN }
    }

    /// The leaving rule and constants as they arrived (f32 widened to f64), from which the
    /// analysis replays the robot's P_l. Constants the header does not carry (another
    /// rule's) take their defaults.
    pub fn leaving(&self) -> LeavingParams {
        LeavingParams {
            rule: self.rule,
            p_init: self.p_init as f64,
            p_min: self.p_min as f64,
            p_max: self.p_max as f64,
            delta: self.delta as f64,
            constant_p: self.constant_p as f64,
            ..LeavingParams::default()
        }
        .with_own(&self.own.map(|v| v as f64))
    }

    /// How many constants the upload carries: 9, and the rule's own.
    pub fn constant_count(&self) -> usize {
        CONSTANTS as usize + self.rule.own_keys().len()
    }

    /// The `i`-th constant (from 0) as its (key, value) pair in the order they are sent: 1
    /// to 9, then the rule's own (10 onwards); `None` past the last.
    pub fn constant(&self, i: usize) -> Option<(u8, u32)> {
        let v = match i {
            0 => self.robot,
            1 => self.rule.code(),
            2 => self.p_init.to_bits(),
            3 => self.p_min.to_bits(),
            4 => self.p_max.to_bits(),
            5 => self.delta.to_bits(),
            6 => self.constant_p.to_bits(),
            7 => self.t_l_cycles,
            8 => self.duration_cycles,
            _ if i < self.constant_count() => self.own[i - CONSTANTS as usize].to_bits(),
            _ => return None,
        };
        Some((i as u8 + 1, v))
    }

    /// The constants as (key, value) pairs in the order they are sent: 1 to 9, then the
    /// rule's own (10 onwards).
    #[cfg(feature = "std")]
    pub fn constants(&self) -> Vec<(u8, u32)> {
        (0..self.constant_count()).filter_map(|i| self.constant(i)).collect()
    }

    /// Rebuilds a header from its constants in key order, if they are valid: 9, and then
    /// exactly as many more as the rule has constants of its own.
    pub fn from_constants(values: &[u32]) -> Option<UploadHeader> {
        let rule = RuleKind::from_code(*values.get(1)?)?;
        let n = rule.own_keys().len();
        if values.len() != CONSTANTS as usize + n {
            return None;
        }
        let mut own = [0.0; MAX_OWN];
        for (o, &v) in own.iter_mut().zip(&values[CONSTANTS as usize..]) {
            *o = f32::from_bits(v);
        }
        Some(UploadHeader {
            robot: values[0],
            rule,
            p_init: f32::from_bits(values[2]),
            p_min: f32::from_bits(values[3]),
            p_max: f32::from_bits(values[4]),
            delta: f32::from_bits(values[5]),
            constant_p: f32::from_bits(values[6]),
            t_l_cycles: values[7],
            duration_cycles: values[8],
            own,
        })
    }
}

fn tagged(tag: u8, v: u32) -> [u8; 5] {
    let b = v.to_le_bytes();
    [tag, b[0], b[1], b[2], b[3]]
}

/// How many packets an upload of `records` records under `header` takes: the format, the
/// constants, the count, the records and the trailer.
pub fn packet_count(header: &UploadHeader, records: usize) -> usize {
    header.constant_count() + records + 3
}

/// Payload `i` (from 0) of an upload of `events` under `header`, as bytes and length;
/// `crc` is the CRC-32 of every payload before it, which only the trailer (the last) uses.
/// `None` past the trailer. Each payload is made when it is due, so an upload needs no
/// more memory than its log.
pub fn payload(header: &UploadHeader, events: &[Event], i: usize, crc: &Crc32) -> Option<([u8; MAX_PAYLOAD], usize)> {
    let nc = header.constant_count();
    let p = if i == 0 {
        return Some(([header.format(), 0, 0, 0, 0], 1));
    } else if i <= nc {
        let (k, v) = header.constant(i - 1)?;
        tagged(k, v)
    } else if i == nc + 1 {
        tagged(COUNT_TAG, events.len() as u32)
    } else if let Some(e) = events.get(i - nc - 2) {
        tagged(e.kind.code(), e.cycle)
    } else if i == nc + 2 + events.len() {
        tagged(TRAILER_TAG, crc.value())
    } else {
        return None;
    };
    Some((p, MAX_PAYLOAD))
}

/// The payloads of an upload of `events` under `header`, in order, all at once (for tests
/// and tools; the [`Sender`] makes each when it is due).
#[cfg(feature = "std")]
pub fn payloads(header: &UploadHeader, events: &[Event]) -> Vec<Vec<u8>> {
    let mut crc = Crc32::default();
    let mut out = Vec::with_capacity(packet_count(header, events.len()));
    while let Some((p, n)) = payload(header, events, out.len(), &crc) {
        crc.update(&p[..n]);
        out.push(p[..n].to_vec());
    }
    out
}

/// The most bytes of a framed packet on a serial line: COBS adds one, the delimiter one.
pub const MAX_FRAME: usize = MAX_PACKET + 2;

/// A packet framed for a byte stream (a serial IR tower): COBS-encoded, so that it holds
/// no zero byte, then a zero delimiter. A receiver that joins mid-stream, or sees garbage,
/// resynchronises at the next zero. Returns the frame's bytes and length.
pub fn frame(packet: &[u8]) -> ([u8; MAX_FRAME], usize) {
    let packet = &packet[..packet.len().min(MAX_PACKET)];
    let mut out = [0u8; MAX_FRAME];
    let (mut code_at, mut n, mut code) = (0, 1, 1u8);
    for &b in packet {
        if b == 0 {
            out[code_at] = code;
            code_at = n;
            n += 1;
            code = 1;
        } else {
            out[n] = b;
            n += 1;
            code += 1;
        }
    }
    out[code_at] = code;
    out[n] = 0;
    (out, n + 1)
}

/// Takes a byte stream apart into the packets framed by [`frame`]. A frame that does not
/// decode, or is longer than a packet can be, is dropped whole: garbage costs at most the
/// packets it overlaps.
#[derive(Clone, Debug, Default)]
pub struct Deframer {
    buf: [u8; MAX_FRAME],
    len: usize,
    overlong: bool,
    dropped: u32,
}

impl Deframer {
    /// A deframer waiting for the first delimiter's data.
    pub fn new() -> Deframer {
        Deframer::default()
    }

    /// Feeds one byte: the packet it completes, if any.
    pub fn push(&mut self, b: u8) -> Option<Packet> {
        if b != 0 {
            if self.len < MAX_FRAME {
                self.buf[self.len] = b;
                self.len += 1;
            } else {
                self.overlong = true;
            }
            return None;
        }
        let (len, overlong) = (self.len, self.overlong);
        self.len = 0;
        self.overlong = false;
        if len == 0 {
            return None;
        }
        let p = if overlong { None } else { unframe(&self.buf[..len]) };
        if p.is_none() {
            self.dropped += 1;
        }
        p
    }

    /// Frames dropped so far as undecodable or too long (garbage on the line).
    pub fn dropped(&self) -> u32 {
        self.dropped
    }
}

/// Decodes one COBS frame (without its delimiter) into a packet, if it is one.
fn unframe(f: &[u8]) -> Option<Packet> {
    let mut out = [0u8; MAX_PACKET];
    let (mut i, mut n) = (0, 0);
    while i < f.len() {
        let code = f[i] as usize;
        let end = i + code;
        if code == 0 || end > f.len() {
            return None;
        }
        for &b in &f[i + 1..end] {
            *out.get_mut(n)? = b;
            n += 1;
        }
        i = end;
        // Packets are shorter than 254 bytes, so every code but the last stands for a zero.
        if i < f.len() {
            *out.get_mut(n)? = 0;
            n += 1;
        }
    }
    Packet::from_bytes(&out[..n])
}

/// Where an upload stands, from the robot's side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SenderState {
    /// Packets remain to be acknowledged.
    Sending,
    /// Every packet was acknowledged.
    Delivered,
    /// A packet went unacknowledged after every try, or the base refused the upload.
    GaveUp,
}

/// The robot's side of one upload: stop-and-wait with a timeout and a bounded number of
/// tries per packet. Times are milliseconds on any clock that only goes forward. It
/// borrows the log and builds each packet when it is first due, keeping only that one.
#[derive(Clone, Debug)]
pub struct Sender<'a> {
    header: UploadHeader,
    events: &'a [Event],
    /// The packet being sent (index `next`), and the CRC-32 of the payloads before it.
    packet: Packet,
    crc: Crc32,
    next: usize,
    count: usize,
    tries: u32,
    deadline: Option<u64>,
    state: SenderState,
    timeout_ms: u64,
    max_tries: u32,
    sent: u32,
}

impl<'a> Sender<'a> {
    /// An upload of `events` under `header`, waiting `timeout_ms` for each acknowledgement
    /// and sending each packet at most `max_tries` times (the thesis: 1000 ms, 10).
    pub fn new(header: &UploadHeader, events: &'a [Event], timeout_ms: u64, max_tries: u32) -> Sender<'a> {
        let mut s = Sender {
            header: *header,
            events,
            packet: Packet { bytes: [0; MAX_PACKET], len: 0 },
            crc: Crc32::default(),
            next: 0,
            count: packet_count(header, events.len()),
            tries: 0,
            deadline: None,
            state: SenderState::Sending,
            timeout_ms,
            max_tries: max_tries.max(1),
            sent: 0,
        };
        s.make_packet();
        s
    }

    /// Builds packet `next` (its payload, sequence byte and check).
    fn make_packet(&mut self) {
        if let Some((p, n)) = payload(&self.header, self.events, self.next, &self.crc) {
            self.packet = data_packet_of(self.next as u8, p, n);
        }
    }

    /// Where the upload stands.
    pub fn state(&self) -> SenderState {
        self.state
    }

    /// Packets put on the air so far, repeats included.
    pub fn packets_sent(&self) -> u32 {
        self.sent
    }

    /// Packets in the whole upload.
    pub fn packet_count(&self) -> usize {
        self.count
    }

    /// When the upload next needs [`Sender::poll_transmit`] if no acknowledgement comes.
    pub fn next_timeout(&self) -> Option<u64> {
        if self.state == SenderState::Sending { Some(self.deadline.unwrap_or(0)) } else { None }
    }

    /// What to put on the air at `now_ms`: the next packet if none is waiting for its
    /// acknowledgement, the same packet again once the wait is over, or nothing. After the
    /// last try's wait the sender gives up.
    pub fn poll_transmit(&mut self, now_ms: u64) -> Option<Packet> {
        if self.state != SenderState::Sending {
            return None;
        }
        match self.deadline {
            Some(d) if now_ms < d => None,
            Some(_) if self.tries >= self.max_tries => {
                self.state = SenderState::GaveUp;
                None
            }
            _ => {
                self.tries += 1;
                self.sent += 1;
                self.deadline = Some(now_ms + self.timeout_ms);
                Some(self.packet)
            }
        }
    }

    /// An acknowledgement arrived. A corrupted one, or one for another packet, is ignored.
    pub fn handle_ack(&mut self, bytes: &[u8]) {
        if self.state != SenderState::Sending || self.deadline.is_none() {
            return;
        }
        let Some((seq, status)) = parse_ack(bytes) else { return };
        if seq != self.next as u8 {
            return;
        }
        match status {
            AckStatus::Refused => self.state = SenderState::GaveUp,
            AckStatus::Processed => {
                self.crc.update(&self.packet.as_bytes()[1..self.packet.len() - 2]);
                self.next += 1;
                self.tries = 0;
                self.deadline = None;
                if self.next == self.count {
                    self.state = SenderState::Delivered;
                } else {
                    self.make_packet();
                }
            }
        }
    }
}

/// Decodes a record payload: event code and time in control cycles.
pub fn parse_record(payload: &[u8]) -> Option<Event> {
    if payload.len() != 5 {
        return None;
    }
    let kind = EventKind::from_code(payload[0])?;
    let cycle = u32::from_le_bytes([payload[1], payload[2], payload[3], payload[4]]);
    Some(Event { cycle, kind })
}

#[cfg(feature = "std")]
/// Why the base could not rebuild a log.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LostReason {
    /// The upload stopped before its last packet (the robot gave up on a packet).
    Incomplete {
        /// Packets the base had processed.
        packets: u32,
        /// Records it had of those announced (if the count had arrived).
        records: u32,
        /// Records announced, if the count packet arrived.
        announced: Option<u32>,
    },
    /// A packet that passed its check did not fit the format.
    Malformed(String),
    /// The trailer's CRC-32 did not match what arrived.
    ChecksumMismatch,
}

#[cfg(feature = "std")]
impl std::fmt::Display for LostReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LostReason::Incomplete { packets, records, announced } => match announced {
                Some(n) => write!(f, "upload incomplete after {packets} packets ({records} of {n} records)"),
                None => write!(f, "upload incomplete after {packets} packets (before the record count)"),
            },
            LostReason::Malformed(m) => write!(f, "malformed upload: {m}"),
            LostReason::ChecksumMismatch => write!(f, "the log's checksum does not match what arrived"),
        }
    }
}

#[cfg(feature = "std")]
/// What the base made of an upload.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The log arrived whole.
    Whole {
        /// The constants the robot reported.
        header: UploadHeader,
        /// Its records, exactly as it logged them.
        records: Vec<Event>,
    },
    /// The log did not arrive whole.
    Lost(LostReason),
}

#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq)]
enum Stage {
    Format,
    Constants(u8),
    Count,
    Records,
    Trailer,
    Complete,
    Failed(LostReason),
}

#[cfg(feature = "std")]
/// The base's side of one upload.
#[derive(Clone, Debug)]
pub struct Receiver {
    processed: u32,
    stage: Stage,
    crc: Crc32,
    format: u8,
    constants: [u32; MAX_CONSTANTS],
    announced: Option<u32>,
    records: Vec<Event>,
    header: Option<UploadHeader>,
    robot: Option<u32>,
}

#[cfg(feature = "std")]
impl Default for Receiver {
    fn default() -> Self {
        Receiver::new()
    }
}

#[cfg(feature = "std")]
fn u32_at(p: &[u8]) -> u32 {
    u32::from_le_bytes([p[1], p[2], p[3], p[4]])
}

#[cfg(feature = "std")]
impl Receiver {
    /// A base waiting for the first packet of an upload.
    pub fn new() -> Receiver {
        Receiver {
            processed: 0,
            stage: Stage::Format,
            crc: Crc32::default(),
            format: FORMAT,
            constants: [0; MAX_CONSTANTS],
            announced: None,
            records: Vec::new(),
            header: None,
            robot: None,
        }
    }

    /// A packet arrived: returns the acknowledgement to send, if any. A packet that fails
    /// its check is dropped unanswered; a repeat of the last packet is acknowledged again
    /// but not processed twice.
    pub fn receive(&mut self, bytes: &[u8]) -> Option<Packet> {
        let (seq, payload) = parse_data(bytes)?;
        let expected = self.processed as u8;
        if self.processed > 0 && seq == expected.wrapping_sub(1) {
            let status = if matches!(self.stage, Stage::Failed(_)) { AckStatus::Refused } else { AckStatus::Processed };
            return Some(ack_packet(seq, status));
        }
        if seq != expected {
            return None;
        }
        match self.stage {
            Stage::Complete => return None,
            Stage::Failed(_) => return Some(ack_packet(seq, AckStatus::Refused)),
            _ => {}
        }
        match self.process(payload) {
            Ok(()) => {
                self.processed += 1;
                Some(ack_packet(seq, AckStatus::Processed))
            }
            Err(reason) => {
                self.processed += 1;
                self.stage = Stage::Failed(reason);
                Some(ack_packet(seq, AckStatus::Refused))
            }
        }
    }

    fn process(&mut self, p: &[u8]) -> Result<(), LostReason> {
        let bad = |m: String| Err(LostReason::Malformed(m));
        match self.stage {
            Stage::Format => {
                if p != [FORMAT] && p != [FORMAT_OWN] {
                    return bad(format!("unknown format packet {p:02x?}"));
                }
                self.format = p[0];
                self.stage = Stage::Constants(1);
            }
            Stage::Constants(k) => {
                if p.len() != 5 || p[0] != k {
                    return bad(format!("expected constant {k}, got {p:02x?}"));
                }
                self.constants[k as usize - 1] = u32_at(p);
                if k == 1 {
                    self.robot = Some(self.constants[0]);
                }
                // From constant 2 on, the rule says how many constants follow.
                let own = match (k, RuleKind::from_code(self.constants[1])) {
                    (1, _) => 0,
                    (_, Some(rule)) => rule.own_keys().len() as u8,
                    (_, None) => return bad(format!("unknown rule code {}", self.constants[1])),
                };
                if k >= 2 && (self.format == FORMAT_OWN) != (own > 0) {
                    return bad(format!("format {} does not fit rule code {}", self.format, self.constants[1]));
                }
                if k == CONSTANTS + own {
                    self.header = Some(
                        UploadHeader::from_constants(&self.constants[..k as usize])
                            .ok_or_else(|| LostReason::Malformed("invalid constants".into()))?,
                    );
                    self.stage = Stage::Count;
                } else {
                    self.stage = Stage::Constants(k + 1);
                }
            }
            Stage::Count => {
                if p.len() != 5 || p[0] != COUNT_TAG {
                    return bad(format!("expected the record count, got {p:02x?}"));
                }
                let n = u32_at(p);
                self.announced = Some(n);
                self.records = Vec::with_capacity(n.min(1 << 16) as usize);
                self.stage = if n == 0 { Stage::Trailer } else { Stage::Records };
            }
            Stage::Records => {
                let Some(e) = parse_record(p) else { return bad(format!("invalid record {p:02x?}")) };
                if self.records.last().is_some_and(|l| l.cycle > e.cycle) {
                    return bad("records out of time order".into());
                }
                self.records.push(e);
                if Some(self.records.len() as u32) == self.announced {
                    self.stage = Stage::Trailer;
                }
            }
            Stage::Trailer => {
                if p.len() != 5 || p[0] != TRAILER_TAG {
                    return bad(format!("expected the trailer, got {p:02x?}"));
                }
                if u32_at(p) != self.crc.value() {
                    return Err(LostReason::ChecksumMismatch);
                }
                self.stage = Stage::Complete;
                return Ok(());
            }
            Stage::Complete | Stage::Failed(_) => unreachable!("handled by receive"),
        }
        self.crc.update(p);
        Ok(())
    }

    /// The robot's number, once its first constant has arrived.
    pub fn robot(&self) -> Option<u32> {
        self.robot
    }

    /// Packets processed so far (each once, repeats not counted).
    pub fn processed(&self) -> u32 {
        self.processed
    }

    /// Whether the whole log has arrived and checked out.
    pub fn is_complete(&self) -> bool {
        self.stage == Stage::Complete
    }

    /// What the base has, now that the upload is over.
    pub fn outcome(&self) -> Outcome {
        match &self.stage {
            Stage::Complete => Outcome::Whole {
                header: self.header.expect("complete uploads have a header"),
                records: self.records.clone(),
            },
            Stage::Failed(r) => Outcome::Lost(r.clone()),
            _ => Outcome::Lost(LostReason::Incomplete {
                packets: self.processed,
                records: self.records.len() as u32,
                announced: self.announced,
            }),
        }
    }
}

#[cfg(test)]
mod framing_tests {
    use super::*;

    #[test]
    fn frames_carry_any_packet_through_a_stream_and_garbage_costs_only_what_it_overlaps() {
        let packets: Vec<Packet> = [
            &[0u8][..],
            &[0, 0, 0],
            &[1, 2, 3, 4, 5, 6, 7, 8],
            &[0xAC, 0, 1, 0, 0],
            &[7, 0, 0, 0, 9, 0, 0, 0],
            &[0xFF; 8],
        ]
        .iter()
        .map(|b| Packet::from_bytes(b).unwrap())
        .collect();
        let mut stream = vec![0x55, 0x13, 0x00]; // garbage, then a delimiter
        for p in &packets {
            let (f, n) = frame(p.as_bytes());
            assert!(f[..n - 1].iter().all(|&b| b != 0) && f[n - 1] == 0 && n <= MAX_FRAME);
            stream.extend_from_slice(&f[..n]);
        }
        stream.extend_from_slice(&[9; 40]); // a long run of garbage with no delimiter
        stream.push(0);
        stream.extend_from_slice(&frame(packets[2].as_bytes()).0[..10]);
        let mut d = Deframer::new();
        let got: Vec<Packet> = stream.iter().filter_map(|&b| d.push(b)).collect();
        let mut want = packets.clone();
        want.push(packets[2]);
        assert_eq!(got, want);
        // Garbage before the first delimiter (a three-byte "frame" that does not decode)
        // and the overlong run are the two frames dropped.
        assert_eq!(d.dropped(), 2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crcs_match_their_published_check_values() {
        // The standard check input "123456789".
        assert_eq!(crc16(b"123456789"), 0x29B1);
        let mut c = Crc32::default();
        c.update(b"12345");
        c.update(b"6789");
        assert_eq!(c.value(), 0xCBF4_3926);
    }

    /// The two CRCs as their definitions say, a bit at a time.
    fn crc16_by_bits(data: &[u8]) -> u16 {
        let mut crc: u16 = 0xFFFF;
        for &b in data {
            crc ^= (b as u16) << 8;
            for _ in 0..8 {
                crc = if crc & 0x8000 != 0 { (crc << 1) ^ 0x1021 } else { crc << 1 };
            }
        }
        crc
    }

    fn crc32_by_bits(data: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in data {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
            }
        }
        !crc
    }

    #[test]
    fn the_acknowledgements_checks_by_table_are_their_crcs_by_bits() {
        for (s, status) in [(0u8, AckStatus::Processed), (1, AckStatus::Refused)] {
            for seq in 0..=255u8 {
                let want = crc16_by_bits(&[ACK_TAG, seq, s]).to_be_bytes();
                let a = ack_packet(seq, status);
                assert_eq!(a.as_bytes(), [ACK_TAG, seq, s, want[0], want[1]], "ack {seq} {status:?}");
                assert_eq!(parse_ack(a.as_bytes()), Some((seq, status)));
                // Any one bit flipped in it makes it no acknowledgement at all.
                for bit in 0..40 {
                    let mut b = a;
                    b.as_bytes_mut()[bit / 8] ^= 1 << (bit % 8);
                    assert_eq!(parse_ack(b.as_bytes()), None, "ack {seq} {status:?}, bit {bit}");
                }
            }
        }
        // A status byte the format does not know is refused even with a right check.
        let c = crc16_by_bits(&[ACK_TAG, 7, 2]).to_be_bytes();
        assert_eq!(parse_ack(&[ACK_TAG, 7, 2, c[0], c[1]]), None);
    }

    #[test]
    fn packets_copy_whole_and_pad_with_zeros() {
        for n in 0..=MAX_PACKET {
            let b: Vec<u8> = (1..=n as u8).collect();
            let p = Packet::from_bytes(&b).expect("fits");
            assert_eq!(p.as_bytes(), &b[..]);
            let mut buf = [0xEE; MAX_PACKET];
            assert_eq!(p.copy_to(&mut buf), n);
            assert_eq!(&buf[..n], &b[..]);
            assert!(buf[n..].iter().all(|&x| x == 0), "{buf:?}");
        }
        assert_eq!(Packet::from_bytes(&[0; MAX_PACKET + 1]), None);
        for n in 1..=MAX_PAYLOAD {
            let payload: Vec<u8> = (10..10 + n as u8).collect();
            let d = data_packet(3, &payload);
            let c = crc16_by_bits(&d.as_bytes()[..1 + n]).to_be_bytes();
            assert_eq!(d.as_bytes(), [&[3][..], &payload, &c].concat());
            assert_eq!(parse_data(d.as_bytes()), Some((3, &payload[..])));
        }
    }

    #[test]
    fn the_crcs_by_table_are_the_crcs_by_bits() {
        // Every byte alone, and strings of every length to 64 from a fixed sequence.
        let mut state = 0x9E37_79B9_7F4A_7C15_u64;
        let mut strings: Vec<Vec<u8>> = (0..=255u8).map(|b| vec![b]).collect();
        for len in 0..=64 {
            strings.push(
                (0..len)
                    .map(|_| {
                        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                        (state >> 56) as u8
                    })
                    .collect(),
            );
        }
        for s in &strings {
            assert_eq!(crc16(s), crc16_by_bits(s), "{s:?}");
            let mut c = Crc32::default();
            let (a, b) = s.split_at(s.len() / 3);
            c.update(a);
            c.update(b);
            assert_eq!(c.value(), crc32_by_bits(s), "{s:?}");
        }
    }

    #[test]
    fn packets_round_trip_and_a_flipped_bit_is_caught() {
        let p = data_packet(7, &[2, 0x10, 0x27, 0, 0]);
        assert_eq!(p.len(), MAX_PACKET);
        assert_eq!(parse_data(p.as_bytes()), Some((7, &[2u8, 0x10, 0x27, 0, 0][..])));
        for bit in 0..p.len() * 8 {
            let mut q = p;
            q.as_bytes_mut()[bit / 8] ^= 1 << (bit % 8);
            assert_eq!(parse_data(q.as_bytes()), None, "bit {bit}");
        }
        let a = ack_packet(200, AckStatus::Processed);
        assert_eq!(parse_ack(a.as_bytes()), Some((200, AckStatus::Processed)));
        assert_eq!(parse_ack(ack_packet(3, AckStatus::Refused).as_bytes()), Some((3, AckStatus::Refused)));
        let mut b = a;
        b.as_bytes_mut()[1] ^= 4;
        assert_eq!(parse_ack(b.as_bytes()), None);
        assert_eq!(parse_data(&[1, 2, 3]), None);
        assert_eq!(Packet::from_bytes(&[0; 9]), None);
    }

    #[test]
    fn rules_travel_as_the_documented_codes_with_their_own_constants() {
        let codes = [
            (RuleKind::Vdr, 0, 0),
            (RuleKind::Fdr, 1, 0),
            (RuleKind::Constant, 2, 0),
            (RuleKind::HistoryTotals, 3, 0),
            (RuleKind::HistoryMeanTime, 4, 0),
            (RuleKind::TimeThreshold, 5, 1),
            (RuleKind::TimeThresholdAdaptive, 6, 5),
            (RuleKind::ResponseThreshold, 7, 5),
            (RuleKind::Argos, 8, 5),
        ];
        assert_eq!(codes.len(), RuleKind::ALL.len());
        for (rule, code, own) in codes {
            let leaving = LeavingParams {
                rule,
                rest_threshold: 45.0,
                theta_init: 200.0,
                give_up_p: 0.01,
                ..LeavingParams::default()
            };
            let h = UploadHeader::new(2, &leaving, 2280, 24000);
            let c = h.constants();
            assert_eq!(c.len(), 9 + own, "{rule:?}");
            assert_eq!(c.iter().map(|x| x.0).collect::<Vec<_>>(), (1..=(9 + own) as u8).collect::<Vec<_>>());
            assert_eq!(c[1], (2, code));
            assert_eq!(h.format(), if own == 0 { FORMAT } else { FORMAT_OWN });
            let values: Vec<u32> = c.iter().map(|x| x.1).collect();
            assert_eq!(UploadHeader::from_constants(&values), Some(h));
            // One constant short or one too many is no header.
            assert_eq!(UploadHeader::from_constants(&values[..values.len() - 1]), None);
            assert_eq!(UploadHeader::from_constants(&[values.clone(), vec![0]].concat()), None);
            // The rule's own constants come back as set; another rule's take their defaults.
            let back = h.leaving();
            assert_eq!(back.own(), (leaving.own().0.map(|v| v as f32 as f64), own));
            assert_eq!(back.theta_init, if rule == RuleKind::ResponseThreshold { 200.0 } else { 110.0 });
            // And the whole upload goes through the base's receiver.
            let events = [Event { cycle: 10, kind: EventKind::Exit }, Event { cycle: 99, kind: EventKind::Timeout }];
            let mut base = Receiver::new();
            for (seq, p) in payloads(&h, &events).iter().enumerate() {
                assert!(base.receive(data_packet(seq as u8, p).as_bytes()).is_some());
            }
            assert_eq!(base.outcome(), Outcome::Whole { header: h, records: events.to_vec() });
        }
        let mut bad: Vec<u32> =
            UploadHeader::new(2, &LeavingParams::default(), 2280, 24000).constants().iter().map(|x| x.1).collect();
        bad[1] = 99;
        assert_eq!(UploadHeader::from_constants(&bad), None);
    }

    #[test]
    fn a_format_that_does_not_fit_its_rule_is_refused() {
        // Format 1 announcing a rule with constants of its own, and format 2 announcing one
        // without: both are malformed at constant 2.
        for (format, rule) in [(FORMAT, RuleKind::Argos), (FORMAT_OWN, RuleKind::Vdr)] {
            let h = UploadHeader::new(1, &LeavingParams { rule, ..LeavingParams::default() }, 2280, 100);
            let mut p = payloads(&h, &[]);
            p[0] = vec![format];
            let mut base = Receiver::new();
            for (seq, payload) in p.iter().take(3).enumerate() {
                base.receive(data_packet(seq as u8, payload).as_bytes());
            }
            assert!(
                matches!(base.outcome(), Outcome::Lost(LostReason::Malformed(ref m)) if m.contains("does not fit")),
                "{:?}",
                base.outcome()
            );
        }
    }
}
