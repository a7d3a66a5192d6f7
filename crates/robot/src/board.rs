//! The hardware abstraction: what a robot's board gives the control program, and the loops
//! that run the program on any board (docs/model.md §7.17).
//!
//! A board implements three traits, usually on one type: [`Clock`] (milliseconds that only
//! go forward), [`Board`] (the readings of a control cycle in, the motor and gripper
//! commands out, a wait for the next 100 ms tick) and [`IrLink`] (the infrared link to the
//! base, as packets of bytes). [`run`] drives a [`Controller`] on a board for a number of
//! cycles, [`cycle`] does one, and [`upload`] sends the log with a [`Sender`] over the
//! link. The simulator implements the same traits, so the code it runs is the code a robot
//! runs: its robots step through [`cycle`], and its uplink is [`upload`] over a lossy
//! simulated channel.

use crate::leaving::LeavingRule;
use crate::log::LogBuffer;
use crate::uplink::{MAX_PACKET, Packet, Sender, SenderState};
use crate::{CYCLES_PER_S, Command, Controller, Readings};

/// A clock in milliseconds that only goes forward.
pub trait Clock {
    /// Milliseconds since the board started (or any fixed origin).
    fn now_ms(&mut self) -> u64;
}

/// A robot's sensors and motors.
pub trait Board: Clock {
    /// The raw readings of this control cycle: the shared front input (light or back
    /// bumper), the back light sensor and the front bumper.
    fn read(&mut self) -> Readings;
    /// Drives the two tracks and the gripper motor as `command` says until the next one.
    fn command(&mut self, command: &Command);
    /// Waits until the clock reads `ms` (returns at once if it is past).
    fn wait_until(&mut self, ms: u64);
}

/// The infrared link to the base station: packets of at most [`MAX_PACKET`] bytes.
pub trait IrLink: Clock {
    /// Puts one packet on the air.
    fn send(&mut self, packet: &[u8]);
    /// Puts one of the uplink's packets on the air: [`IrLink::send`] of its bytes, unless the
    /// link takes the packet itself (a simulated one, saving a copy per packet).
    fn send_packet(&mut self, packet: &Packet) {
        self.send(packet.as_bytes());
    }
    /// Waits until a packet arrives or the clock reads `until_ms`, whichever is first: the
    /// packet's length in `buf`, or `None` at the deadline.
    fn receive(&mut self, buf: &mut [u8; MAX_PACKET], until_ms: u64) -> Option<usize>;
}

/// One control cycle on `board`: read, step the controller, command. Returns the command.
pub fn cycle<B: Board + ?Sized, R: LeavingRule, L: LogBuffer>(board: &mut B, c: &mut Controller<R, L>) -> Command {
    let readings = board.read();
    let command = c.step(&readings);
    board.command(&command);
    command
}

/// Runs `cycles` control cycles on `board`, one every 100 ms from the clock's reading now.
pub fn run<B: Board + ?Sized, R: LeavingRule, L: LogBuffer>(board: &mut B, c: &mut Controller<R, L>, cycles: u32) {
    let start = board.now_ms();
    let period = 1000 / CYCLES_PER_S as u64;
    for k in 1..=cycles as u64 {
        board.wait_until(start + k * period);
        cycle(board, c);
    }
}

/// Uploads a log over `link` with `sender` until every packet is acknowledged or the
/// sender gives up (stop-and-wait: send, wait for the acknowledgement until the timeout,
/// send again). Returns how it ended.
pub fn upload<K: IrLink + ?Sized>(link: &mut K, sender: &mut Sender<'_>) -> SenderState {
    let mut buf = [0u8; MAX_PACKET];
    loop {
        if let Some(p) = sender.poll_transmit(link.now_ms()) {
            link.send_packet(&p);
        }
        let Some(deadline) = sender.next_timeout() else { return sender.state() };
        if let Some(n) = link.receive(&mut buf, deadline) {
            sender.handle_ack(&buf[..n]);
        }
    }
}
