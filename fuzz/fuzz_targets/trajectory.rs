//! The trajectory reader (`view --replay` indexes `trajectory.bin` with it and serves its
//! frames one at a time) against arbitrary bytes: a recording or an error, never a panic,
//! never more frames than the bytes could hold, and the index and the decoder agreeing.
#![no_main]

use libfuzzer_sys::fuzz_target;
use preyswarm_sim::record::{decode, index};

fuzz_target!(|data: &[u8]| {
    match (index(data), decode(data)) {
        (Ok(ix), Ok(r)) => {
            // A frame takes at least 14 bytes (cycle, counts, prey count).
            assert!(r.frames.len() * 14 <= data.len());
            assert!(r.frames.iter().all(|f| f.robots.len() == r.names.len()));
            assert_eq!((ix.names, ix.frames.len()), (r.names, r.frames.len()));
            // The frames lie one after another within the bytes, each opening with its
            // cycle.
            let mut at = ix.frames.first().map_or(0, |f| f.bytes.start);
            for (span, f) in ix.frames.iter().zip(&r.frames) {
                assert_eq!(span.bytes.start, at);
                assert!(span.bytes.end <= data.len());
                assert_eq!(data[at..at + 4], f.cycle.to_le_bytes());
                at = span.bytes.end;
            }
        }
        (Err(a), Err(b)) => assert_eq!(a, b),
        (a, b) => panic!("the index says {:?}, the decoder {:?}", a.err(), b.err()),
    }
});
