//! The base's packet parser against arbitrary packet streams: the input is cut into
//! packets of 1 to 12 bytes (the first byte of each chunk gives its length).
#![no_main]

use libfuzzer_sys::fuzz_target;
use preyswarm_robot::uplink::{Outcome, Receiver};

fuzz_target!(|data: &[u8]| {
    let mut r = Receiver::new();
    let mut rest = data;
    while let Some((&n, tail)) = rest.split_first() {
        let len = (n as usize % 12 + 1).min(tail.len());
        let (packet, next) = tail.split_at(len);
        if let Some(ack) = r.receive(packet) {
            assert!(ack.len() <= 8);
        }
        rest = next;
    }
    if let Outcome::Whole { records, .. } = r.outcome() {
        assert!(records.windows(2).all(|w| w[0].cycle <= w[1].cycle));
    }
});
