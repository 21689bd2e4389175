//! Hostile input to the `p3d` binary, as a careless user or a hostile peer gives it (issue 11):
//! nothing may panic (exit 101), run forever, freeze, or erase earlier output, and every
//! refusal is one clear sentence. Each test names the defect it guards against.
//!
//! Only 127.0.0.1; no test waits on the wall clock: the processes started here either fail
//! at once or are driven by what they print.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// A port on which nothing listens (the discard port is never served in test machines, and a
/// refused connection comes back at once).
const CLOSED: &str = "127.0.0.1:9";

fn p3d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run p3d")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Fails unless `p3d` refused with exit 1 and one line mentioning `needle`, without a panic.
fn refused(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "exit {:?}: {err}", o.status.code());
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(needle), "expected {needle:?} in: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one sentence: {err}");
}

struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("p3d-hostile-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

// 1. Large but finite times panicked in `Duration::from_secs_f64`; -1, NaN and inf ran forever.

#[test]
fn huge_or_meaningless_times_are_refused_with_a_sentence() {
    for v in ["1e20", "NaN", "inf", "-1", "0"] {
        refused(
            &p3d(&["sim", "--port", "0", &format!("--duration={v}")]),
            "--duration must be more than 0 s and at most 31536000 s",
        );
        refused(
            &p3d(&["connect", CLOSED, &format!("--duration={v}")]),
            "--duration must be",
        );
        refused(
            &p3d(&["connect", CLOSED, &format!("--link-timeout={v}")]),
            "--link-timeout must be",
        );
    }
    for v in ["1e300", "NaN", "0.5"] {
        refused(
            &p3d(&["connect", CLOSED, "--map-out", "/tmp", &format!("--map-every={v}")]),
            "--map-every must be",
        );
    }
    refused(
        &p3d(&["sim", "--port", "0", "--speed", "1e-300", "--duration", "10"]),
        "--speed must be",
    );
    refused(
        &p3d(&["sim", "--port", "0", "--compass-noise", "inf"]),
        "--compass-noise must be",
    );
    refused(
        &p3d(&["sim", "--port", "0", "--watchdog-ms", "0"]),
        "--watchdog-ms must be",
    );
    for (opt, v) in [("--step", "inf"), ("--turn-step", "NaN"), ("--max-speed", "1e300")] {
        refused(&p3d(&["teleop", CLOSED, opt, v]), &format!("{opt} must be"));
    }
    refused(
        &p3d(&["demo", "--minutes", "0", "--out", "/nonexistent/x"]),
        "--minutes must be more than 0 and at most 1440, got 0",
    );
}
