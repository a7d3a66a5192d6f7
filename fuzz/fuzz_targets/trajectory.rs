//! The trajectory decoder (`view --replay` reads `trajectory.bin` with it) against
//! arbitrary bytes: a recording or an error, never a panic, and never more frames than
//! the bytes could hold.
#![no_main]

use libfuzzer_sys::fuzz_target;
use preyswarm_sim::record::decode;

fuzz_target!(|data: &[u8]| {
    if let Ok(r) = decode(data) {
        // A frame takes at least 14 bytes (cycle, counts, prey count).
        assert!(r.frames.len() * 14 <= data.len());
        assert!(r.frames.iter().all(|f| f.robots.len() == r.names.len()));
    }
});
