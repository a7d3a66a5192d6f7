//! Embeds what the binary was built from: the git commit of the checkout ("unknown"
//! outside one, or without git), the target triple and the build profile. They reach every
//! manifest through `preyswarm_sim::provenance`.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (out.status.success() && !s.is_empty()).then_some(s)
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]);
    // Rebuild when the checked-out commit changes: HEAD moves on a checkout, the branch's
    // ref (loose, or packed) on a commit.
    // Only files that exist: cargo takes a missing one as changed, and would run this script
    // and rebuild everything above it on every build of a checkout without packed refs.
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        let branch = git(&["symbolic-ref", "-q", "HEAD"]);
        for file in ["HEAD", "packed-refs"].into_iter().chain(branch.as_deref()) {
            let path = std::path::Path::new(&dir).join(file);
            if path.exists() {
                println!("cargo:rerun-if-changed={}", path.display());
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rustc-env=PREYSWARM_COMMIT={}", commit.as_deref().unwrap_or("unknown"));
    println!("cargo:rustc-env=PREYSWARM_TARGET={}", std::env::var("TARGET").unwrap_or_else(|_| "unknown".into()));
    println!("cargo:rustc-env=PREYSWARM_PROFILE={}", std::env::var("PROFILE").unwrap_or_else(|_| "unknown".into()));
}
