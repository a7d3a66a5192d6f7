//! preyswarm's control program on a Cortex-M4F board.
//!
//! This example runs the very controller the simulator runs (`preyswarm-robot` without
//! `std`, its log in a fixed 512-record buffer) every 100 ms on a *trace board*: a
//! [`Board`] whose readings come from a trace the simulator recorded (`preyswarm trace`)
//! and whose commands go to a file, over ARM semihosting. Built for
//! `thumbv7em-none-eabihf` and run under QEMU's `mps2-an386`, it reads `trace.bin` from
//! QEMU's working directory and writes `firmware-out.bin`: every command, then the packets
//! of its log upload to a base that acknowledges each, then the instructions it counted
//! (format: `preyswarm_robot::trace::Output`). A real robot's firmware keeps `main`'s
//! shape and replaces `TraceBoard` with its own drivers: the light sensors and bumpers on
//! its ADC and GPIO, the track and gripper motors on PWM, the clock on SysTick, the IR
//! tower on a UART.
//!
//! Instructions are counted with SysTick, which QEMU's `-icount` drives from the number of
//! instructions executed: the firmware first times 1000 `nop`s, so the count per control
//! step does not depend on QEMU's clock or shift. The stack is painted at the start and
//! its deepest use measured at the end.

#![no_std]
#![no_main]

use core::panic::PanicInfo;
use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln, nr, syscall};
use preyswarm_robot::board::{self, Board, Clock, IrLink};
use preyswarm_robot::leaving::{Cue, Rule};
use preyswarm_robot::log::ArrayLog;
use preyswarm_robot::trace::{self, COMMAND, Cycle, MAGIC, MAX_HEADER, RECORD, TraceHeader};
use preyswarm_robot::uplink::{AckStatus, MAX_PACKET, Packet, Sender, SenderState, ack_packet, parse_data};
use preyswarm_robot::{Command, Controller, Readings};

/// Records the robot's event log holds (8 bytes each): a 2400 s run logs 15 to 60.
const LOG: usize = 512;
/// Control cycles read from, or written to, the host at a time.
const CHUNK: usize = 256;

/// A file on the host, through semihosting.
struct File(usize);

impl File {
    /// Opens `name` (NUL-terminated) in a semihosting `mode`.
    fn open(name: &str, mode: usize) -> Option<File> {
        // SAFETY: OPEN reads `name.len() - 1` bytes of a NUL-terminated string we own.
        let h = unsafe { syscall!(OPEN, name.as_ptr(), mode, name.len() - 1) };
        (h as isize != -1).then_some(File(h))
    }

    /// Reads up to `buf.len()` bytes; returns how many arrived (fewer only at the end).
    fn read(&self, buf: &mut [u8]) -> usize {
        // SAFETY: READ writes at most `buf.len()` bytes into `buf`; it returns the bytes
        // it did not read.
        let left = unsafe { syscall!(READ, self.0, buf.as_mut_ptr(), buf.len()) };
        buf.len() - left.min(buf.len())
    }

    /// Writes all of `buf`.
    fn write(&self, buf: &[u8]) {
        // SAFETY: WRITE reads `buf.len()` bytes of `buf`; it returns the bytes not written.
        let left = unsafe { syscall!(WRITE, self.0, buf.as_ptr(), buf.len()) };
        assert!(left == 0, "the host would not take the output");
    }
}

/// The board of the replay: readings from the trace, commands to the output, a base on
/// the IR link that acknowledges every packet, and SysTick to count instructions.
struct TraceBoard {
    input: File,
    output: File,
    records: [u8; RECORD * CHUNK],
    have: usize,
    at: usize,
    commands: [u8; COMMAND * CHUNK],
    written: usize,
    /// The cues of the cycle last read, to hear after its step.
    heard: [Option<Cue>; 2],
    now_ms: u64,
    cycle: u64,
    /// Owned so that nothing else reconfigures the counter.
    _syst: SYST,
    /// SysTick's value when the readings were handed over.
    read_at: u32,
    ticks_per_1000: u64,
    worst: u64,
    worst_cycle: u64,
    total: u64,
    ack: Option<Packet>,
}

/// SysTick counts down, 24 bits wide.
fn elapsed(from: u32, to: u32) -> u64 {
    (from.wrapping_sub(to) & 0x00FF_FFFF) as u64
}

impl TraceBoard {
    fn new(input: File, output: File, mut syst: SYST) -> TraceBoard {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        let mut b = TraceBoard {
            input,
            output,
            records: [0; RECORD * CHUNK],
            have: 0,
            at: 0,
            commands: [0; COMMAND * CHUNK],
            written: 0,
            heard: [None; 2],
            now_ms: 0,
            cycle: 0,
            _syst: syst,
            read_at: 0,
            ticks_per_1000: 0,
            worst: 0,
            worst_cycle: 0,
            total: 0,
            ack: None,
        };
        b.ticks_per_1000 = b.time_1000_nops();
        b
    }

    /// SysTick ticks of 1000 `nop`s, less those of an empty measurement.
    fn time_1000_nops(&mut self) -> u64 {
        let a = SYST::get_current();
        let b = SYST::get_current();
        // SAFETY: a thousand no-operations.
        unsafe { core::arch::asm!(".rept 1000", "nop", ".endr", options(nomem, nostack, preserves_flags)) };
        let c = SYST::get_current();
        elapsed(b, c).saturating_sub(elapsed(a, b)).max(1)
    }

    fn next_cycle(&mut self) -> Cycle {
        if self.at == self.have {
            self.have = self.input.read(&mut self.records);
            self.at = 0;
            assert!(self.have >= RECORD && self.have.is_multiple_of(RECORD), "the trace ends before its last cycle");
        }
        let rec: &[u8; RECORD] = self.records[self.at..self.at + RECORD].try_into().expect("RECORD bytes");
        self.at += RECORD;
        Cycle::decode(rec).expect("a valid trace record")
    }

    fn flush(&mut self) {
        self.output.write(&self.commands[..self.written]);
        self.written = 0;
    }
}

impl Clock for TraceBoard {
    fn now_ms(&mut self) -> u64 {
        self.now_ms
    }
}

impl Board for TraceBoard {
    fn read(&mut self) -> Readings {
        let c = self.next_cycle();
        self.heard = c.heard;
        self.cycle += 1;
        self.read_at = SYST::get_current();
        c.readings
    }

    fn command(&mut self, command: &Command) {
        let ticks = elapsed(self.read_at, SYST::get_current());
        let instructions = (ticks * 1000 + self.ticks_per_1000 / 2) / self.ticks_per_1000;
        self.total += instructions;
        if instructions > self.worst {
            self.worst = instructions;
            self.worst_cycle = self.cycle;
        }
        self.commands[self.written..self.written + COMMAND].copy_from_slice(&trace::encode_command(command));
        self.written += COMMAND;
        if self.written == self.commands.len() {
            self.flush();
        }
    }

    /// The trace is the clock: the next cycle's readings are there at once.
    fn wait_until(&mut self, ms: u64) {
        self.now_ms = self.now_ms.max(ms);
    }
}

impl IrLink for TraceBoard {
    fn send(&mut self, packet: &[u8]) {
        self.output.write(&[packet.len() as u8]);
        self.output.write(packet);
        self.ack = parse_data(packet).map(|(seq, _)| ack_packet(seq, AckStatus::Processed));
    }

    fn receive(&mut self, buf: &mut [u8; MAX_PACKET], until_ms: u64) -> Option<usize> {
        match self.ack.take() {
            Some(a) => {
                buf[..a.len()].copy_from_slice(a.as_bytes());
                Some(a.len())
            }
            None => {
                self.now_ms = self.now_ms.max(until_ms);
                None
            }
        }
    }
}

/// The stack below the caller's frame that [`paint_stack`] fills, and the pattern.
const PAINTED: usize = 256 * 1024;
const PAINT: u32 = 0x5EED_F00D;

/// Fills the [`PAINTED`] bytes below the current stack pointer (less a margin for this
/// function's own frame) with [`PAINT`]; returns the lowest address painted.
#[inline(never)]
fn paint_stack() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let bottom = sp - PAINTED;
    let mut p = bottom;
    while p < sp - 256 {
        // SAFETY: unused stack below this frame, inside the 4 MB of RAM.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    bottom
}

/// The stack's deepest use since [`paint_stack`]: bytes from the top of RAM down to the
/// lowest word no longer painted.
fn stack_used(bottom: usize) -> usize {
    let mut p = bottom;
    // SAFETY: reads of the region paint_stack wrote.
    while unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    unsafe extern "C" {
        static _stack_start: u32;
    }
    // SAFETY: only the symbol's address is taken.
    let top = (&raw const _stack_start) as usize;
    top - p
}

fn replay(syst: SYST, painted: usize) -> Result<u32, &'static str> {
    let input = File::open("trace.bin\0", nr::open::R_BINARY).ok_or("cannot open trace.bin")?;
    let mut head = [0u8; 12];
    if input.read(&mut head) != 12 || head[..8] != MAGIC {
        return Err("trace.bin is not a preyswarm trace");
    }
    let n = u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize;
    let mut buf = [0u8; MAX_HEADER];
    if n > MAX_HEADER || input.read(&mut buf[..n]) != n {
        return Err("the trace's header is cut short");
    }
    let header = TraceHeader::decode(&buf[..n]).ok_or("the trace's header is not valid")?;
    let output = File::open("firmware-out.bin\0", nr::open::W_TRUNC_BINARY).ok_or("cannot create firmware-out.bin")?;
    let mut robot: Controller<Rule, ArrayLog<LOG>> = header.controller();
    let mut b = TraceBoard::new(input, output, syst);

    // The experiment: one control cycle per 100 ms tick.
    for k in 1..=header.cycles as u64 {
        b.wait_until(k * 100);
        board::cycle(&mut b, &mut robot);
        trace::after_step(&mut robot, &b.heard);
    }
    b.flush();

    // The log upload, to a base that acknowledges every packet.
    let up = robot.upload_header(header.robot);
    let mut sender = Sender::new(&up, robot.log(), 1000, 10);
    b.output.write(&(sender.packet_count() as u32).to_le_bytes());
    if board::upload(&mut b, &mut sender) != SenderState::Delivered {
        return Err("the upload was not delivered");
    }
    for v in [b.worst, b.worst_cycle, b.total, stack_used(painted) as u64] {
        b.output.write(&v.to_le_bytes());
    }
    Ok(header.cycles)
}

#[entry]
fn main() -> ! {
    // SAFETY: the only use of the core peripherals, before anything else runs.
    let p = unsafe { cortex_m::Peripherals::steal() };
    let painted = paint_stack();
    let code = match replay(p.SYST, painted) {
        Ok(cycles) => {
            hprintln!("preyswarm-firmware: {} control cycles replayed", cycles);
            debug::EXIT_SUCCESS
        }
        Err(e) => {
            hprintln!("preyswarm-firmware: {}", e);
            debug::EXIT_FAILURE
        }
    };
    debug::exit(code);
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("preyswarm-firmware panicked: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
