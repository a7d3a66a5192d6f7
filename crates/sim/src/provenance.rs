//! What produced an output: the preyswarm version, the git commit it was built from, the
//! target and the build profile, and the command line of the process. Every manifest
//! carries these in one `provenance` block, and only there: two outputs of the same work
//! made by different builds or command lines (another `--threads`, a shard, a resume)
//! differ in that block and nowhere else.

/// The git commit the binary was built from, or "unknown" when it was built outside a
/// checkout (as from a published crate) or without git.
pub const COMMIT: &str = env!("PREYSWARM_COMMIT");
/// The target triple the binary was built for.
pub const TARGET: &str = env!("PREYSWARM_TARGET");
/// The cargo profile the binary was built with (`release`, `debug`).
pub const PROFILE: &str = env!("PREYSWARM_PROFILE");

/// The version line `preyswarm --version` prints after the name: version, commit, target
/// and profile.
pub fn long_version() -> String {
    format!("{} (commit {COMMIT}, {TARGET}, {PROFILE})", crate::VERSION)
}

/// The `provenance` block of a manifest: version, commit, target, profile, and the
/// command line of the process writing it (as the operating system gave it, lossily
/// decoded).
pub fn block() -> serde_json::Value {
    let command: Vec<String> = std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect();
    serde_json::json!({
        "version": crate::VERSION,
        "commit": COMMIT,
        "target": TARGET,
        "profile": PROFILE,
        "command_line": command,
    })
}

/// `manifest` without its `provenance` block: what two outputs of the same work share.
/// Byte-identity claims (same seed, threads, shards, resume, clusters) hold for this.
pub fn without(manifest: &serde_json::Value) -> serde_json::Value {
    let mut m = manifest.clone();
    if let Some(o) = m.as_object_mut() {
        o.remove("provenance");
    }
    m
}
