//! The configuration loader against arbitrary text: a configuration or an error, never a
//! panic. Lines starting with `--set ` are taken as overrides.
#![no_main]

use libfuzzer_sys::fuzz_target;
use preyswarm_sim::config::{Loaded, Source};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let (sets, body): (Vec<&str>, Vec<&str>) = text.lines().partition(|l| l.starts_with("--set "));
    let sets: Vec<String> = sets.iter().map(|l| l["--set ".len()..].to_string()).collect();
    let body = body.join("\n");
    if let Ok(l) = Loaded::from_text(&body, Source::File("fuzz.toml".into()), &sets) {
        // Whatever loads prints back to TOML that loads to the same configuration.
        let again = Loaded::from_text(&l.config.to_toml(), Source::File("again.toml".into()), &[]).expect("round trip");
        assert_eq!(again.config, l.config);
    }
});
