//! The bit-exactness claim for the real robot: the firmware build of the control program
//! (firmware/, thumbv7em-none-eabihf), run under QEMU's mps2-an386 on the readings of a
//! whole 2400 s simulated run, gives the simulator's commands cycle for cycle and the
//! host's upload packet for packet.
//!
//! It needs `qemu-system-arm` and the firmware built, so it is ignored by the plain test
//! command; `.ci/firmware` builds the firmware and runs it. It fails, never skips, when
//! either is missing.

use preyswarm_robot::trace::{Output, Trace};
use preyswarm_sim::Loaded;
use preyswarm_sim::trace::{compare, record};
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

fn firmware() -> PathBuf {
    let elf = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../firmware/target/thumbv7em-none-eabihf/release/preyswarm-firmware");
    assert!(elf.is_file(), "the firmware is not built ({}): .ci/firmware builds it", elf.display());
    elf
}

/// Runs the firmware under QEMU on `trace` in a fresh directory; returns its output.
fn on_qemu(trace: &Trace) -> Output {
    let dir = std::env::temp_dir().join(format!("preyswarm-firmware-{}-{}", std::process::id(), trace.header.robot));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("trace.bin"), trace.to_bytes()).unwrap();
    let mut child = Command::new("qemu-system-arm")
        .args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none"])
        .args(["-semihosting-config", "enable=on,target=native", "-icount", "shift=10", "-kernel"])
        .arg(firmware())
        .current_dir(&dir)
        .spawn()
        .expect("qemu-system-arm does not start (install Debian's qemu-system-arm: .ci/firmware does)");
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("the firmware did not finish under QEMU in 300 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "the firmware failed under QEMU: {status}");
    let out = std::fs::read(dir.join("firmware-out.bin")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    Output::from_bytes(&out, trace.cycles.len()).unwrap()
}

fn lock_step(preset: &str, sets: &[&str], seed: u64, robot: usize) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let config = Loaded::preset(preset, &sets).unwrap().config;
    let rec = record(&config, seed, robot).unwrap();
    assert_eq!(rec.trace.cycles.len(), 24_000, "a whole 2400 s run");
    let output = on_qemu(&rec.trace);
    // Cycle for cycle, bit for bit (f32 equality of each track, and the gripper).
    for (k, (sim, fw)) in rec.trace.cycles.iter().zip(&output.commands).enumerate() {
        assert!(
            sim.command.left.to_bits() == fw.left.to_bits()
                && sim.command.right.to_bits() == fw.right.to_bits()
                && sim.command.gripper == fw.gripper,
            "{preset} robot {robot}, cycle {}: simulator {:?}, firmware {:?}",
            k + 1,
            sim.command,
            fw
        );
    }
    let c = compare(&rec.trace, &output);
    assert!(c.identical(), "{c:?}");
    assert!(c.packets > 12 && output.packets.len() == c.packets);
    println!(
        "{preset} seed {seed} robot {robot}: {} cycles identical, {} packets identical; worst step {} instructions (cycle {}), mean {:.0}; stack {} bytes",
        c.cycles, c.packets, c.worst_instructions.0, c.worst_instructions.1, c.mean_instructions, c.stack_bytes
    );
    // The comparison does see a difference: one command changed in the simulator's record.
    let mut changed = rec.trace.clone();
    changed.cycles[9_999].command.left = -changed.cycles[9_999].command.left - 0.5;
    assert_eq!(compare(&changed, &output).first_difference.map(|d| d.0), Some(10_000));
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware build: .ci/firmware"]
fn the_firmware_under_qemu_commands_what_the_simulator_did_for_2400_s() {
    lock_step("thesis-efficiency", &[], 1, 1);
    lock_step("thesis-efficiency", &[], 1, 3);
    lock_step("thesis-control", &[], 2, 2);
    // A rule that listens: the cues heard reach the firmware too.
    lock_step("thesis-efficiency", &["leaving.rule=\"argos\""], 2, 1);
}
