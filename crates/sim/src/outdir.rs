//! Output directories that appear whole or not at all.
//!
//! A command builds its directory under a temporary sibling (`.NAME.partial-PID`), writes
//! `manifest.json` last, and swaps it into place in one rename (on Linux an atomic
//! exchange with the previous directory), so an interrupted command leaves the previous
//! complete directory or the new one, never a mixture, and no stale file of an earlier
//! run survives a re-run. A directory that already holds outputs is replaced only when the
//! caller says so ([`Existing`]).

use std::fmt;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The file that marks a complete output directory; written last.
pub const MANIFEST: &str = "manifest.json";

/// What to do with a target directory that already holds files.
pub enum Existing<'a> {
    /// Refuse it: the user named a directory that holds other outputs.
    Refuse,
    /// Replace it whole (`--force`), if it is an output directory (it has a manifest):
    /// a directory of other files is never deleted.
    Replace,
    /// Replace it if its manifest passes the test (a default-named directory of the same
    /// configuration and seed, so that the same command can be run twice); refuse it
    /// otherwise.
    ReplaceIf(&'a dyn Fn(&serde_json::Value) -> bool),
}

/// Why an output directory could not be written.
#[derive(Debug)]
pub enum OutDirError {
    /// The target holds other outputs and may not be replaced.
    Occupied(PathBuf),
    /// The target holds files that are not an output directory's (no manifest).
    Foreign(PathBuf),
    /// The target exists and is not a directory.
    NotADirectory(PathBuf),
    /// A file could not be written or the directory not moved into place.
    Io(PathBuf, std::io::Error),
}

impl fmt::Display for OutDirError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutDirError::Occupied(p) => write!(
                f,
                "{} already holds other outputs; choose another --out, or give --force to replace it whole",
                p.display()
            ),
            OutDirError::Foreign(p) => write!(
                f,
                "{} holds files that are not a preyswarm output (no {MANIFEST}); it is not replaced, even with --force: choose another --out",
                p.display()
            ),
            OutDirError::NotADirectory(p) => write!(f, "{} exists and is not a directory", p.display()),
            OutDirError::Io(p, e) => write!(f, "writing {}: {e}", p.display()),
        }
    }
}

impl std::error::Error for OutDirError {}

/// Writes the directory `target` whole: `files` (paths relative to it, `/`-separated,
/// `manifest.json` among them or not) into a temporary sibling, the manifest last, then
/// swapped into place. `existing` says whether a non-empty `target` may be replaced.
pub fn write_dir<'a>(
    target: &Path,
    existing: Existing<'_>,
    files: impl IntoIterator<Item = (&'a str, &'a [u8])>,
) -> Result<(), OutDirError> {
    let staging = Staging::begin(target, existing)?;
    staging.write(files)?;
    staging.commit()
}

/// An output directory being built: a temporary sibling of its target, which
/// [`Staging::commit`] swaps into place whole. Dropped without a commit (an error, a
/// panic), it is removed and the target is left as it was.
pub struct Staging {
    tmp: PathBuf,
    target: PathBuf,
}

impl Staging {
    /// Starts building `target`: checks that it may be written (`existing`), clears any
    /// temporary sibling a dead process left, and creates this one.
    pub fn begin(target: &Path, existing: Existing<'_>) -> Result<Staging, OutDirError> {
        let occupied = match std::fs::read_dir(target) {
            Ok(mut entries) => entries.next().is_some(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
            Err(_) if target.exists() && !target.is_dir() => return Err(OutDirError::NotADirectory(target.into())),
            Err(e) => return Err(OutDirError::Io(target.into(), e)),
        };
        if occupied {
            let allowed = match existing {
                Existing::Refuse => false,
                Existing::Replace if !target.join(MANIFEST).is_file() => {
                    return Err(OutDirError::Foreign(target.into()));
                }
                Existing::Replace => true,
                Existing::ReplaceIf(same) => std::fs::read(target.join(MANIFEST))
                    .ok()
                    .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
                    .is_some_and(|m| same(&m)),
            };
            if !allowed {
                return Err(OutDirError::Occupied(target.into()));
            }
        }
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| OutDirError::Io(parent.clone(), e))?;
        remove_stale(&parent, &name);
        let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| OutDirError::Io(tmp.clone(), e))?;
        Ok(Staging { tmp, target: target.into() })
    }

    /// The temporary directory, to write files into directly (a file streamed as it is
    /// made); `manifest.json` must come through [`Staging::write`], last.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Writes `files` into the temporary directory, the manifest last, each synced.
    pub fn write<'a>(&self, files: impl IntoIterator<Item = (&'a str, &'a [u8])>) -> Result<(), OutDirError> {
        build(&self.tmp, files)
    }

    /// Writes the file `name` of the unfinished directory through `write`, buffered, and
    /// syncs it: for a file too large to be built in memory first.
    pub fn stream(
        &self,
        name: &str,
        write: &mut dyn FnMut(&mut dyn std::io::Write) -> std::io::Result<()>,
    ) -> Result<(), OutDirError> {
        let full = self.tmp.join(name);
        let io = |e| OutDirError::Io(full.clone(), e);
        let mut out = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&full).map_err(io)?);
        write(&mut out).map_err(io)?;
        out.into_inner().map_err(|e| io(e.into_error()))?.sync_all().map_err(io)
    }

    /// Swaps the complete directory into place; what was there is removed.
    pub fn commit(self) -> Result<(), OutDirError> {
        swap_into_place(&self.tmp, &self.target).map_err(|e| OutDirError::Io(self.target.clone(), e))
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        // After a commit this is the previous directory; before one, the unfinished one.
        let _ = std::fs::remove_dir_all(&self.tmp);
    }
}

/// Writes the files into `dir`, the manifest last, each synced.
fn build<'a>(dir: &Path, files: impl IntoIterator<Item = (&'a str, &'a [u8])>) -> Result<(), OutDirError> {
    let io = |p: PathBuf| move |e| OutDirError::Io(p, e);
    std::fs::create_dir_all(dir).map_err(io(dir.into()))?;
    let mut manifest = None;
    let write = |path: &str, bytes: &[u8]| -> Result<(), OutDirError> {
        let full = dir.join(path);
        if let Some(p) = full.parent() {
            std::fs::create_dir_all(p).map_err(io(p.into()))?;
        }
        let mut f = std::fs::File::create(&full).map_err(io(full.clone()))?;
        f.write_all(bytes).and_then(|()| f.sync_all()).map_err(io(full))
    };
    for (path, bytes) in files {
        if path == MANIFEST {
            manifest = Some(bytes);
        } else {
            write(path, bytes)?;
        }
    }
    if let Some(bytes) = manifest {
        write(MANIFEST, bytes)?;
    }
    Ok(())
}

/// Moves the complete `tmp` to `target`; what was at `target` ends up at `tmp`.
fn swap_into_place(tmp: &Path, target: &Path) -> std::io::Result<()> {
    if !target.exists() || std::fs::read_dir(target).is_ok_and(|mut d| d.next().is_none()) {
        // Nothing there, or an empty directory, which a rename replaces.
        return std::fs::rename(tmp, target);
    }
    exchange(tmp, target)
}

#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| CString::new(p.as_os_str().as_bytes()).map_err(std::io::Error::other);
    let (ca, cb) = (c(a)?, c(b)?);
    // SAFETY: both are valid NUL-terminated paths that outlive the call.
    let r = unsafe { libc::renameat2(libc::AT_FDCWD, ca.as_ptr(), libc::AT_FDCWD, cb.as_ptr(), libc::RENAME_EXCHANGE) };
    if r == 0 {
        return Ok(());
    }
    let e = std::io::Error::last_os_error();
    // Filesystems without the exchange fall back to two renames.
    match e.raw_os_error() {
        Some(libc::EINVAL) | Some(libc::ENOSYS) => two_renames(a, b),
        _ => Err(e),
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    two_renames(a, b)
}

/// The old `b` aside, `a` in its place, the old one at `a`: not atomic, but never a mixture.
fn two_renames(a: &Path, b: &Path) -> std::io::Result<()> {
    let aside = a.with_extension("old");
    std::fs::rename(b, &aside)?;
    if let Err(e) = std::fs::rename(a, b) {
        let _ = std::fs::rename(&aside, b);
        return Err(e);
    }
    std::fs::rename(&aside, a)
}

/// Removes the temporary siblings of `name` left by processes that no longer run.
fn remove_stale(parent: &Path, name: &str) {
    let prefix = format!(".{name}.partial-");
    let Ok(entries) = std::fs::read_dir(parent) else { return };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = file.strip_prefix(&prefix).and_then(|p| p.split('.').next()?.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !alive(pid) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") { Path::new(&format!("/proc/{pid}")).exists() } else { true }
}

/// Writes one file whole: its parent created if need be, the bytes to a temporary name
/// beside it (`NAME.PID.tmp`), synced, then renamed over `path`, so a reader finds the old
/// file or the new one, never part of one. For files that live on in a directory that is
/// not replaced whole (a sweep's records and tables).
pub fn write_whole(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(p) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(p)?;
    }
    let tmp = path.with_extension(format!("{}.tmp", std::process::id()));
    let mut f = std::fs::File::create(&tmp)?;
    f.write_all(bytes).and_then(|()| f.sync_all())?;
    std::fs::rename(&tmp, path)
}

/// Whether `dir` is a complete output directory: its manifest is there and parses.
pub fn is_complete(dir: &Path) -> bool {
    std::fs::read(dir.join(MANIFEST)).ok().is_some_and(|b| serde_json::from_slice::<serde_json::Value>(&b).is_ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("preyswarm-outdir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn listing(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn a_directory_is_replaced_whole_and_nothing_stale_survives() {
        let root = scratch("whole");
        let t = root.join("run");
        write_dir(&t, Existing::Refuse, [("a.csv", &b"1"[..]), ("trajectory.bin", b"x"), (MANIFEST, b"{\"seed\":1}")])
            .unwrap();
        assert_eq!(listing(&t), ["a.csv", MANIFEST, "trajectory.bin"]);
        // A second write without the trajectory: it is gone, and no temporary is left.
        write_dir(&t, Existing::Replace, [("a.csv", &b"2"[..]), ("sub/b.csv", b"3"), (MANIFEST, b"{\"seed\":2}")])
            .unwrap();
        assert_eq!(listing(&t), ["a.csv", MANIFEST, "sub"]);
        assert_eq!(std::fs::read(t.join("a.csv")).unwrap(), b"2");
        assert_eq!(listing(&root), ["run"]);
        assert!(is_complete(&t));
    }

    #[test]
    fn an_occupied_directory_is_refused_unless_its_manifest_matches() {
        let root = scratch("occupied");
        let t = root.join("out");
        std::fs::create_dir_all(&t).unwrap();
        std::fs::write(t.join("mine.txt"), b"keep").unwrap();
        let e = write_dir(&t, Existing::Refuse, [(MANIFEST, &b"{}"[..])]).unwrap_err();
        assert!(e.to_string().contains("--force"), "{e}");
        assert_eq!(listing(&t), ["mine.txt"]);
        // No manifest there: a test of it cannot pass.
        let same = |m: &serde_json::Value| m["seed"] == 1;
        assert!(write_dir(&t, Existing::ReplaceIf(&same), [(MANIFEST, &b"{\"seed\":1}"[..])]).is_err());
        std::fs::write(t.join(MANIFEST), b"{\"seed\":1}").unwrap();
        write_dir(&t, Existing::ReplaceIf(&same), [(MANIFEST, &b"{\"seed\":1}"[..])]).unwrap();
        assert_eq!(listing(&t), [MANIFEST]);
        // Not even --force replaces a directory that is not an output.
        assert!(write_dir(&root.join("out2"), Existing::Refuse, [(MANIFEST, &b"{}"[..])]).is_ok());
        let home = root.join("home");
        std::fs::create_dir_all(&home).unwrap();
        std::fs::write(home.join("thesis.tex"), b"precious").unwrap();
        let e = write_dir(&home, Existing::Replace, [(MANIFEST, &b"{}"[..])]).unwrap_err();
        assert!(matches!(e, OutDirError::Foreign(_)), "{e}");
        assert_eq!(std::fs::read(home.join("thesis.tex")).unwrap(), b"precious");
        // An empty directory is no obstacle, a file in the way is named.
        let empty = root.join("empty");
        std::fs::create_dir(&empty).unwrap();
        write_dir(&empty, Existing::Refuse, [(MANIFEST, &b"{}"[..])]).unwrap();
        std::fs::write(root.join("file"), b"").unwrap();
        let e = write_dir(&root.join("file"), Existing::Replace, [(MANIFEST, &b"{}"[..])]).unwrap_err();
        assert!(matches!(e, OutDirError::NotADirectory(_)), "{e}");
    }

    #[test]
    fn a_failed_build_leaves_the_previous_directory_and_no_temporary() {
        let root = scratch("failed");
        let t = root.join("out");
        write_dir(&t, Existing::Refuse, [("a.csv", &b"old"[..]), (MANIFEST, b"{}")]).unwrap();
        // A path that cannot be a file (its parent is a file written just before).
        let e = write_dir(&t, Existing::Replace, [("a.csv", &b"new"[..]), ("a.csv/b", b"x"), (MANIFEST, b"{}")]);
        assert!(e.is_err());
        assert_eq!(std::fs::read(t.join("a.csv")).unwrap(), b"old");
        assert_eq!(listing(&root), ["out"]);
        // A temporary left by a process that has gone is cleared by the next write.
        std::fs::create_dir_all(root.join(".out.partial-4000000000")).unwrap();
        write_dir(&t, Existing::Replace, [(MANIFEST, &b"{}"[..])]).unwrap();
        assert_eq!(listing(&root), ["out"]);
    }
}
