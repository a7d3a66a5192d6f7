//! The lossy infrared channel and the upload of a robot's log over it.
//!
//! The [`Channel`] drops and corrupts packets (flipping real bits), separately for data
//! and acknowledgements, from its own seeded stream; [`upload`] runs a robot's
//! [`Sender`] against the base's [`Receiver`] across it. Both ends and the packet format
//! are [`preyswarm_robot::uplink`]'s.

use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use preyswarm_robot::Event;
use preyswarm_robot::board::{Clock, IrLink};
use preyswarm_robot::uplink::{MAX_PACKET, Outcome, Packet, Receiver, Sender, SenderState, UploadHeader};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// The `[uplink]` section of the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UplinkParams {
    /// Upload the logs over the simulated link; when false, logs are taken directly.
    pub enabled: bool,
    /// Chance that a packet is lost: a data packet, and an acknowledgement too unless
    /// `ack_loss` says otherwise.
    pub loss: f64,
    /// Chance that a data packet that arrives is corrupted.
    pub corruption: f64,
    /// Chance that an acknowledgement is lost, if not `loss`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ack_loss: Option<f64>,
    /// Chance that an acknowledgement that arrives is corrupted.
    pub ack_corruption: f64,
    /// How long the robot waits for an acknowledgement, in seconds.
    pub timeout: f64,
    /// How many times the robot sends a packet at most.
    pub tries: u32,
    /// Time to carry one packet across the link, in seconds.
    pub airtime: f64,
}

impl Default for UplinkParams {
    fn default() -> Self {
        UplinkParams {
            enabled: true,
            loss: 0.05,
            corruption: 0.02,
            ack_loss: None,
            ack_corruption: 0.02,
            timeout: 1.0,
            tries: 10,
            airtime: 0.02,
        }
    }
}

impl Params for UplinkParams {
    const PARAMS: &'static [Param] = &[
        Param::new(
            "enabled",
            "",
            "upload the logs over the simulated link (false: take them directly)",
            Provenance::Choice,
        ),
        Param::new(
            "loss",
            "",
            "chance that a packet is lost: data, and acknowledgements unless ack_loss is set",
            Provenance::Choice,
        )
        .range(0.0, 1.0),
        Param::new("corruption", "", "chance that a data packet that arrives is corrupted", Provenance::Choice)
            .range(0.0, 1.0),
        Param::new("ack_loss", "", "chance that an acknowledgement is lost (unset: loss)", Provenance::Choice)
            .range(0.0, 1.0),
        Param::new(
            "ack_corruption",
            "",
            "chance that an acknowledgement that arrives is corrupted",
            Provenance::Choice,
        )
        .range(0.0, 1.0),
        Param::new("timeout", "s", "how long the robot waits for an acknowledgement", Provenance::Thesis)
            .range(0.001, 3600.0),
        Param::new("tries", "", "how many times the robot sends a packet at most", Provenance::Thesis)
            .range(1.0, 1000.0),
        Param::new("airtime", "s", "time to carry one packet across the link", Provenance::Choice).above(0.0, 1800.0),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        let half = self.timeout / 2.0;
        c.within(
            "airtime",
            self.airtime,
            0.0,
            half,
            &format!("must be in [0, {} / 2 = {half}] s, or no acknowledgement arrives in time", c.key("timeout")),
        )
    }
}

/// The infrared link: loses and corrupts packets.
#[derive(Clone, Debug)]
pub struct Channel<R> {
    params: UplinkParams,
    rng: R,
}

impl<R: rand::Rng> Channel<R> {
    /// A channel with the loss and corruption of `params`, drawing from `rng`.
    pub fn new(params: UplinkParams, rng: R) -> Channel<R> {
        Channel { params, rng }
    }

    fn carry(&mut self, mut p: Packet, loss: f64, corruption: f64) -> Option<Packet> {
        if self.rng.random::<f64>() < loss {
            return None;
        }
        if self.rng.random::<f64>() < corruption && !p.is_empty() {
            // One to three flipped bits, anywhere in the packet.
            let flips = self.rng.random_range(1..=3);
            let bits = p.len() * 8;
            for _ in 0..flips {
                let b = self.rng.random_range(0..bits);
                p.as_bytes_mut()[b / 8] ^= 1 << (b % 8);
            }
        }
        Some(p)
    }

    /// A data packet crosses the link (or not).
    pub fn data(&mut self, p: Packet) -> Option<Packet> {
        let (l, c) = (self.params.loss, self.params.corruption);
        self.carry(p, l, c)
    }

    /// An acknowledgement crosses the link (or not).
    pub fn ack(&mut self, p: Packet) -> Option<Packet> {
        let (l, c) = (self.params.ack_loss.unwrap_or(self.params.loss), self.params.ack_corruption);
        self.carry(p, l, c)
    }
}

/// How one robot's upload went.
#[derive(Clone, Debug, PartialEq)]
pub struct UploadReport {
    /// What the base rebuilt.
    pub outcome: Outcome,
    /// Packets the robot put on the air, repeats included.
    pub packets_sent: u32,
    /// Packets in the upload.
    pub packets: u32,
    /// Simulated time the upload took, in seconds.
    pub time_s: f64,
    /// Whether the robot saw every packet acknowledged.
    pub robot_delivered: bool,
}

/// The simulated infrared link as a robot's board sees it ([`IrLink`]): a packet put on
/// the air crosses the [`Channel`] to the base's [`Receiver`], whose acknowledgement (if
/// any) crosses back and arrives two airtimes after the packet left. Time is virtual and
/// jumps to whatever the sender waits for.
struct SimLink<'a, R> {
    channel: &'a mut Channel<R>,
    base: Receiver,
    now: u64,
    air_ms: u64,
    ack: Option<(u64, Packet)>,
    /// Every packet put on the air, if they are kept.
    sent: Option<Vec<Packet>>,
}

impl<R: rand::Rng> Clock for SimLink<'_, R> {
    fn now_ms(&mut self) -> u64 {
        self.now
    }
}

impl<R: rand::Rng> IrLink for SimLink<'_, R> {
    fn send(&mut self, packet: &[u8]) {
        self.send_packet(&Packet::from_bytes(packet).expect("the sender's packets fit"));
    }
    fn send_packet(&mut self, p: &Packet) {
        let p = *p;
        if let Some(sent) = self.sent.as_mut() {
            sent.push(p);
        }
        self.ack = self
            .channel
            .data(p)
            .and_then(|rx| self.base.receive(rx.as_bytes()))
            .and_then(|ack| self.channel.ack(ack))
            .map(|a| (self.now + 2 * self.air_ms, a));
    }
    fn receive(&mut self, buf: &mut [u8; MAX_PACKET], until_ms: u64) -> Option<usize> {
        match self.ack.take() {
            Some((at, a)) if at <= until_ms => {
                self.now = self.now.max(at);
                Some(a.copy_to(buf))
            }
            _ => {
                self.now = self.now.max(until_ms);
                None
            }
        }
    }
}

/// Uploads one log over a channel and returns what the base made of it: the robot's own
/// upload loop ([`preyswarm_robot::board::upload`]) over the simulated link.
pub fn upload<R: rand::Rng>(
    header: &UploadHeader,
    events: &[Event],
    params: &UplinkParams,
    channel: &mut Channel<R>,
) -> UploadReport {
    upload_keeping(header, events, params, channel, false).0
}

/// As [`upload`], with every packet the robot put on the air, in order (repeats included):
/// what a base on a real line must see of the same upload over the same channel.
pub fn upload_recorded<R: rand::Rng>(
    header: &UploadHeader,
    events: &[Event],
    params: &UplinkParams,
    channel: &mut Channel<R>,
) -> (UploadReport, Vec<Packet>) {
    let (report, sent) = upload_keeping(header, events, params, channel, true);
    (report, sent.unwrap_or_default())
}

/// The upload, and every packet put on the air if `keep`: a run's uploads do not keep
/// them (a million robots' would be copied and freed for nothing).
fn upload_keeping<R: rand::Rng>(
    header: &UploadHeader,
    events: &[Event],
    params: &UplinkParams,
    channel: &mut Channel<R>,
    keep: bool,
) -> (UploadReport, Option<Vec<Packet>>) {
    let timeout_ms = (params.timeout * 1000.0).round().max(1.0) as u64;
    let air_ms = (params.airtime * 1000.0).round().max(0.0) as u64;
    let mut sender = Sender::new(header, events, timeout_ms, params.tries);
    let mut link = SimLink { channel, base: Receiver::new(), now: 0, air_ms, ack: None, sent: keep.then(Vec::new) };
    let state = preyswarm_robot::board::upload(&mut link, &mut sender);
    let report = UploadReport {
        outcome: link.base.outcome(),
        packets_sent: sender.packets_sent(),
        packets: sender.packet_count() as u32,
        time_s: link.now as f64 / 1000.0,
        robot_delivered: state == SenderState::Delivered,
    };
    (report, link.sent)
}

/// One row of the link's reliability table.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkRow {
    /// Loss rate of data packets and of acknowledgements alike.
    pub loss: f64,
    /// Uploads tried.
    pub trials: u32,
    /// Uploads the base rebuilt whole.
    pub whole: u32,
    /// Uploads the base reported lost.
    pub lost: u32,
    /// Uploads the base accepted with content other than what was sent (must be 0).
    pub altered: u32,
    /// Mean simulated upload time over all trials, in seconds.
    pub mean_time_s: f64,
    /// Mean packets put on the air per upload.
    pub mean_packets_sent: f64,
}

/// Measures the link: for each loss rate, `trials` uploads of random logs of `records`
/// records (headed by the default configuration's constants) over a channel with that loss
/// for data and acknowledgements and the corruption rates of `base`, each compared with
/// what was sent.
pub fn link_table(base: &UplinkParams, losses: &[f64], trials: u32, records: u32, seed: u64) -> Vec<LinkRow> {
    use preyswarm_robot::{ControllerParams, EventKind, LeavingParams, cycles};
    use preyswarm_world::rng::{Stream, stream};
    // The constants of a thesis run head every log.
    let (leaving, t_l) = (LeavingParams::default(), cycles(ControllerParams::default().t_l));
    losses
        .iter()
        .enumerate()
        .map(|(k, &loss)| {
            let params = UplinkParams { loss, ack_loss: None, ..*base };
            let mut row =
                LinkRow { loss, trials, whole: 0, lost: 0, altered: 0, mean_time_s: 0.0, mean_packets_sent: 0.0 };
            for t in 0..trials {
                let mut rng = stream(seed, Stream::Uplink, ((k as u64) << 32) | t as u64);
                let mut cycle = 0u32;
                let log: Vec<Event> = (0..records)
                    .map(|_| {
                        cycle += rng.random_range(0..3000);
                        Event { cycle, kind: EventKind::ALL[rng.random_range(0..3)] }
                    })
                    .collect();
                let header = UploadHeader::new(t + 1, &leaving, t_l, cycle);
                let mut channel = Channel::new(params, rng);
                let r = upload(&header, &log, &params, &mut channel);
                match r.outcome {
                    Outcome::Whole { header: h, records } => {
                        if h == header && records == log {
                            row.whole += 1;
                        } else {
                            row.altered += 1;
                        }
                    }
                    Outcome::Lost(_) => row.lost += 1,
                }
                row.mean_time_s += r.time_s / trials as f64;
                row.mean_packets_sent += r.packets_sent as f64 / trials as f64;
            }
            row
        })
        .collect()
}
