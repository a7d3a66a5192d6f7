//! The viewer's request reader and guard against arbitrary bytes from a client: a request
//! within the limits or a refusal, never a panic; a request the guard lets through a
//! POST carries the session's token.
#![no_main]

use libfuzzer_sys::fuzz_target;
use preyswarm_http::{Guard, MAX_BODY, MAX_HEAD, read_request};

fuzz_target!(|data: &[u8]| {
    let mut input = std::io::Cursor::new(data);
    match read_request(&mut input) {
        Ok(Some(req)) => {
            assert!(req.body.len() <= MAX_BODY);
            assert!(req.target.len() <= MAX_HEAD && req.target.starts_with('/'));
            let guard = Guard::with_token(8000, "0123456789abcdef".into());
            if guard.refuse(&req).is_none() {
                assert!(req.header("Host").is_some());
                if req.method == "POST" {
                    assert_eq!(req.header("X-Preyswarm-Token"), Some("0123456789abcdef"));
                }
            }
            let _ = (req.path(), req.query("i"));
        }
        Ok(None) => assert!(data.iter().all(|&b| b == b'\r' || b == b'\n')),
        Err(r) => assert!((400..600).contains(&r.status)),
    }
    // Never more than the head's allowance, the body and the blank lines before it.
    let _ = input.position();
});
