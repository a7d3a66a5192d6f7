//! Progress on a terminal: every long command draws it on a terminal, nothing when its
//! standard error is a pipe, and nothing at all with `-q`. The terminal is a real
//! pseudo-terminal.
#![cfg(target_os = "linux")]

use std::fs::File;
use std::io::Read;
use std::os::fd::FromRawFd;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("preyswarm-progress-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs preyswarm in `cwd` with standard output piped and standard error on a new
/// pseudo-terminal (or piped, without `pty`); returns (stdout, stderr).
fn preyswarm(cwd: &Path, args: &[&str], pty: bool) -> (String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_preyswarm"));
    cmd.current_dir(cwd).args(args).env("TERM", "xterm").stdin(Stdio::null()).stdout(Stdio::piped());
    if !pty {
        let o = cmd.stderr(Stdio::piped()).output().expect("the binary runs");
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        return (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned());
    }
    let (mut master, mut slave) = (0, 0);
    let size = libc::winsize { ws_row: 40, ws_col: 160, ws_xpixel: 0, ws_ypixel: 0 };
    // SAFETY: openpty writes two new descriptors into the integers given; the name and
    // terminal settings are optional (null), the window size is read only.
    let made = unsafe { libc::openpty(&mut master, &mut slave, std::ptr::null_mut(), std::ptr::null(), &size) };
    assert_eq!(made, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: both descriptors are new and owned here alone.
    let (mut master, slave) = unsafe { (File::from_raw_fd(master), File::from_raw_fd(slave)) };
    let child = cmd.stderr(Stdio::from(slave)).spawn().expect("the binary runs");
    // The command holds the terminal's other end until it is dropped: drop it, so that
    // the master reads to its end once the child exits.
    drop(cmd);
    let reader = std::thread::spawn(move || {
        let mut seen = Vec::new();
        let mut buf = [0u8; 4096];
        // Reading the master fails (EIO) once no process holds the terminal.
        while let Ok(n) = master.read(&mut buf) {
            if n == 0 {
                break;
            }
            seen.extend_from_slice(&buf[..n]);
        }
        seen
    });
    let o = child.wait_with_output().expect("the binary finishes");
    let err = String::from_utf8_lossy(&reader.join().unwrap()).into_owned();
    assert!(o.status.success(), "{args:?}: {err}");
    (String::from_utf8_lossy(&o.stdout).into_owned(), err)
}

/// Asserts that `args` draws progress holding `mark` on a terminal, prints its results
/// either way, and is silent with a pipe for standard error, and wholly with `-q`.
fn check(cwd: &Path, args: &[&str], mark: &str) {
    let (out, err) = preyswarm(cwd, args, true);
    assert!(err.contains(mark), "{args:?} on a terminal: no progress ({mark}) in {err:?}");
    assert!(!out.is_empty(), "{args:?}: results on standard output");
    let (out_piped, err_piped) = preyswarm(cwd, args, false);
    assert_eq!(err_piped, "", "{args:?} piped: standard error must be empty");
    assert!(!out_piped.is_empty(), "{args:?} piped: results still printed");
    let quiet: Vec<&str> = args.iter().copied().chain(["-q"]).collect();
    let (out_q, err_q) = preyswarm(cwd, &quiet, true);
    assert_eq!((out_q.as_str(), err_q.as_str()), ("", ""), "{quiet:?} on a terminal: nothing but errors");
}

#[test]
fn run_reproduce_sweep_and_analyse_show_progress_on_a_terminal_only() {
    let d = tmp("commands");
    check(
        &d,
        &["run", "--preset", "thesis-efficiency", "--set", "run.duration=20000", "--out", "r", "--force"],
        "simulated s",
    );
    check(&d, &["reproduce", "--pairs", "3", "--out", "rep", "--force"], "campaign");
    std::fs::write(
        d.join("plan.toml"),
        "preset = \"thesis-efficiency\"\nsets = [\"run.duration=300\"]\nreplicates = 2\n[[factor]]\nkey = \"colony.robots\"\nvalues = [2, 3]\n",
    )
    .unwrap();
    check(&d, &["sweep", "plan.toml", "--out", "s", "--force"], "sweep");
    for (k, preset) in [("b", "thesis-efficiency"), ("c", "thesis-control")] {
        for p in 0..2 {
            let out = format!("{k}{p}");
            preyswarm(
                &d,
                &["run", "--preset", preset, "--seed", &p.to_string(), "--out", &out, "--force", "-q"],
                false,
            );
        }
    }
    check(&d, &["analyse", "--base", "b0", "b1", "--control", "c0", "c1", "--out", "a", "--force"], "run directories");
    // analyse says what it found, as reproduce does.
    let (out, _) =
        preyswarm(&d, &["analyse", "--base", "b0", "b1", "--control", "c0", "c1", "--out", "a", "--force"], false);
    for line in ["final ν, base (VDR)", "ratio of final ν", "sign test", "permutation test", "loafers' share", "χ²"]
    {
        assert!(out.contains(line), "analyse prints {line}:\n{out}");
    }
}

#[test]
fn calibrate_and_sensitivity_show_progress_on_a_terminal_only() {
    let d = tmp("plans");
    std::fs::write(
        d.join("cal.toml"),
        "seed = 1\n[e0]\npreset = \"thesis-time-to-find\"\ntrials = 8\nmean_s = 416.18\nn = 15\n[[parameter]]\nkey = \"calibration.prey_ahead\"\nmin = 0.07\nmax = 0.20\n[optimiser]\ndesign = 0\nmax_iters = 1\nrestarts = 0\nrefits = 0\ncurvature_step = 0\n",
    )
    .unwrap();
    check(&d, &["calibrate", "cal.toml", "--out", "cal", "--force"], "evaluations");
    std::fs::write(
        d.join("sens.toml"),
        "seed = 4\noutputs = [\"nu_base\"]\n[campaign]\npairs = 2\ne0_trials = 3\n[morris]\ntrajectories = 2\n[sobol]\nn = 0\n[[factors]]\nkey = \"front_sensor.half_distance\"\nmin = 0.06\nmax = 0.20\n",
    )
    .unwrap();
    check(&d, &["sensitivity", "sens.toml", "--out", "sens", "--force"], "campaigns");
}
