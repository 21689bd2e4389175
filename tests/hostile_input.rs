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
    assert_eq!(
        o.status.code(),
        Some(1),
        "exit {:?}: {err}",
        o.status.code()
    );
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
            &p3d(&[
                "connect",
                CLOSED,
                "--map-out",
                "/tmp",
                &format!("--map-every={v}"),
            ]),
            "--map-every must be",
        );
    }
    refused(
        &p3d(&[
            "sim",
            "--port",
            "0",
            "--speed",
            "1e-300",
            "--duration",
            "10",
        ]),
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
    for (opt, v) in [
        ("--step", "inf"),
        ("--turn-step", "NaN"),
        ("--max-speed", "1e300"),
    ] {
        refused(&p3d(&["teleop", CLOSED, opt, v]), &format!("{opt} must be"));
    }
    refused(
        &p3d(&["demo", "--minutes", "0", "--out", "/nonexistent/x"]),
        "--minutes must be more than 0 and at most 1440, got 0",
    );
}

// 2. A failed run erased the previous one: the demo truncated D/session.jsonl before finding
// out that its world did not exist; `--record` and `--trace` truncated before connecting.

fn listing(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let bytes = std::fs::read(e.path()).unwrap_or_default();
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn a_failed_run_leaves_earlier_output_intact() {
    let d = TempDir::new("failed-run");
    let out = d.path("demo");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("session.jsonl"), b"the previous run\n").unwrap();
    std::fs::write(out.join("map.png"), b"previous map").unwrap();
    let before = listing(&out);
    refused(
        &p3d(&["demo", "--out", s(&out), "--world", "/no/such.map"]),
        "/no/such.map",
    );
    assert_eq!(listing(&out), before, "the demo folder is untouched");

    let rec = d.path("old.jsonl");
    let trace = d.path("old-trace.jsonl");
    std::fs::write(&rec, b"old recording\n").unwrap();
    std::fs::write(&trace, b"old trace\n").unwrap();
    let before = listing(&d.0);
    let o = p3d(&["connect", CLOSED, "--record", s(&rec)]);
    refused(&o, "cannot open");
    let o = p3d(&[
        "connect",
        CLOSED,
        "--behave",
        "wallfollow",
        "--record",
        s(&rec),
        "--trace",
        s(&trace),
    ]);
    refused(&o, "cannot open");
    let o = p3d(&["calibrate-compass", CLOSED, "--record", s(&rec)]);
    refused(&o, "cannot open");
    assert_eq!(listing(&d.0), before, "recordings and traces are untouched");
}

#[test]
fn a_demo_run_replaces_the_whole_previous_run() {
    let d = TempDir::new("demo-swap");
    let out = d.path("demo");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("my-notes.txt"), b"not p3d's").unwrap();
    let o = p3d(&[
        "demo",
        "--minutes",
        "0.1",
        "--method",
        "all",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("himm/map.png").exists() && out.join("session.jsonl").exists());
    let o = p3d(&["demo", "--minutes", "0.1", "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    for method in ["log-odds", "bayes", "dempster-shafer", "himm", "thesis"] {
        assert!(
            !out.join(method).exists(),
            "{method}/ of the previous run is gone"
        );
    }
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    for f in [
        "map.png",
        "session.jsonl",
        "summary.json",
        "true_trajectory.csv",
    ] {
        assert!(out.join(f).exists(), "{f}");
        assert!(manifest.contains(f), "{manifest}");
    }
    assert!(
        out.join("my-notes.txt").exists(),
        "files p3d did not write stay"
    );
    let staging = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .any(|e| e.file_name().to_string_lossy().starts_with(".p3d-"));
    assert!(!staging, "no staging folder left");
}

// 7. Errors that came too late: after the 20 s turn, after the whole session, after
// connecting.

#[test]
fn outputs_and_the_terminal_are_checked_before_connecting() {
    let d = TempDir::new("late-errors");
    let file = d.path("a-file");
    std::fs::write(&file, b"x").unwrap();
    let under_a_file = file.join("cal.json");
    refused(
        &p3d(&["calibrate-compass", CLOSED, "--out", s(&under_a_file)]),
        s(&under_a_file),
    );
    let map_dir = file.join("maps");
    let o = p3d(&["connect", CLOSED, "--map-out", s(&map_dir)]);
    refused(&o, s(&map_dir));
    // Standard input is not a terminal here: teleop says so instead of connecting.
    refused(&p3d(&["teleop", CLOSED]), "teleop needs a terminal");
}

// 5. Huge coordinates hung the scorer (a line `0 0 1e20 0`: over 60 s and 2.5 GB), and
// files were read whole, whatever their size (`image: /dev/zero` took 10 GB in 5 s).

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/amrisim_b_driveSonar.jsonl"
);

fn yaml(dir: &TempDir, image: &str) -> PathBuf {
    let p = dir.path(&format!("map-{}.yaml", image.replace('/', "_")));
    std::fs::write(
        &p,
        format!("image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"),
    )
    .unwrap();
    p
}

#[test]
fn world_extents_are_bounded() {
    let d = TempDir::new("extent");
    let far = d.path("far.map");
    std::fs::write(&far, "2D-Map\nLINES\n0 0 1e20 0\n-5000 -5000 5000 -5000\n").unwrap();
    let o = p3d(&["map", FIXTURE, "--out", s(&d.path("m")), "--world", s(&far)]);
    refused(&o, "10000000 mm");
    let o = p3d(&["demo", "--world", s(&far), "--out", s(&d.path("demo"))]);
    refused(&o, "10000000 mm");
    std::fs::write(d.path("m.pgm"), b"P5\n2 2\n255\n\x00\xfe\xcd\x00").unwrap();
    let y = yaml(&d, "m.pgm");
    let o = p3d(&["map-score", "--map", s(&y), "--world", s(&far)]);
    refused(&o, "10000000 mm");
    // Within the extent, a 20 km wall costs no more to score than a short one.
    let long = d.path("long.map");
    std::fs::write(&long, "2D-Map\nLINES\n-10000000 100 10000000 100\n").unwrap();
    let o = p3d(&["map-score", "--map", s(&y), "--world", s(&long), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["wall_length_mm"], 2e7);
}

#[test]
fn every_file_read_has_a_size_limit() {
    let d = TempDir::new("limits");
    let zero = "/dev/zero";
    let y = yaml(&d, zero);
    refused(
        &p3d(&["map-score", "--map", s(&y), "--world", "box10m"]),
        "larger than",
    );
    refused(
        &p3d(&["map-score", "--map", zero, "--world", "box10m"]),
        "larger than",
    );
    refused(&p3d(&["sim", "--port", "0", "--map", zero]), "larger than");
    refused(&p3d(&["connect", CLOSED, "--params", zero]), "larger than");
    refused(
        &p3d(&[
            "connect",
            CLOSED,
            "--behave",
            "wallfollow",
            "--param-file",
            zero,
        ]),
        "larger than",
    );
    refused(&p3d(&["replay", zero]), "larger than");
    refused(
        &p3d(&[
            "map",
            FIXTURE,
            "--calibration",
            zero,
            "--out",
            s(&d.path("o")),
        ]),
        "larger than",
    );
    std::fs::write(d.path("m.pgm"), b"P5\n2 2\n255\n\x00\xfe\xcd\x00").unwrap();
    let y = yaml(&d, "m.pgm");
    refused(
        &p3d(&[
            "map-score",
            "--map",
            s(&y),
            "--world",
            "box10m",
            "--trajectory",
            zero,
        ]),
        "larger than",
    );
}

// 8. Accepted nonsense, and the smaller things.

#[test]
fn nonsense_values_are_refused() {
    let d = TempDir::new("nonsense");
    refused(
        &p3d(&[
            "connect",
            CLOSED,
            "--behave",
            "wallfollow",
            "--param",
            "parallel.target_mm=inf",
        ]),
        "not a finite number",
    );
    for v in ["NaN", "5", "0", "1"] {
        let o = p3d(&[
            "map",
            FIXTURE,
            "--method",
            "thesis",
            "--out",
            s(&d.path("t")),
            &format!("--thesis-threshold={v}"),
        ]);
        refused(&o, "--thesis-threshold must be more than 0 and less than 1");
    }
    std::fs::write(d.path("m.pgm"), b"P5\n2 2\n255\n\x00\xfe\xcd\x00").unwrap();
    for (key, bad) in [
        ("resolution", "1e300"),
        ("resolution", "1e-9"),
        ("origin", "[1e300, 0, 0]"),
    ] {
        let good = yaml(&d, "m.pgm");
        let text = std::fs::read_to_string(&good).unwrap();
        let line = text
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap()
            .to_string();
        let y = d.path("bad.yaml");
        std::fs::write(&y, text.replace(&line, &format!("{key}: {bad}"))).unwrap();
        refused(
            &p3d(&["map-score", "--map", s(&y), "--world", "box10m"]),
            key,
        );
    }
    let p3dx = include_str!("../protocol/params/p3dx.p");
    for bad in ["0", "-0.485"] {
        let f = d.path("bad.p");
        std::fs::write(
            &f,
            p3dx.replace("DistConvFactor 0.485", &format!("DistConvFactor {bad}")),
        )
        .unwrap();
        refused(
            &p3d(&["connect", CLOSED, "--params", s(&f)]),
            "DistConvFactor expects a positive number",
        );
    }
    refused(
        &p3d(&["sim", "--port", "0", "--robots", "0"]),
        "--robots must be at least 1",
    );
}

#[test]
fn file_errors_read_well() {
    let d = TempDir::new("file-errors");
    // The path once, not twice.
    let missing = d.path("nope.yaml");
    let o = p3d(&["map-score", "--map", s(&missing), "--world", "box10m"]);
    refused(&o, "nope.yaml");
    assert_eq!(stderr(&o).matches("nope.yaml").count(), 1, "{}", stderr(&o));
    // Not a map YAML at all: say so, not "missing required key `image`".
    let o = p3d(&["map-score", "--map", FIXTURE, "--world", "box10m"]);
    refused(&o, "not a ROS map YAML file");
    // A byte-order mark does not cost line 1.
    let cap = d.path("bom.jsonl");
    let text = std::fs::read_to_string(FIXTURE).unwrap();
    std::fs::write(&cap, format!("\u{feff}{text}")).unwrap();
    let plain = p3d(&["replay", FIXTURE, "--summary-json"]);
    let bom = p3d(&["replay", s(&cap), "--summary-json"]);
    assert!(
        bom.status.success() && plain.status.success(),
        "{}",
        stderr(&bom)
    );
    assert_eq!(bom.stdout, plain.stdout);
    assert!(!stderr(&bom).contains("skipped"), "{}", stderr(&bom));
    let y = d.path("bom.yaml");
    std::fs::write(d.path("m.pgm"), b"P5\n2 2\n255\n\x00\xfe\xcd\x00").unwrap();
    let good = std::fs::read_to_string(yaml(&d, "m.pgm")).unwrap();
    std::fs::write(&y, format!("\u{feff}{good}")).unwrap();
    let o = p3d(&["map-score", "--map", s(&y), "--world", "box10m"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p = d.path("bom.p");
    std::fs::write(&p, "\u{feff}Class Pioneer\nSubclass p3dx\n").unwrap();
    let o = p3d(&["connect", CLOSED, "--params", s(&p)]);
    refused(&o, "cannot open"); // the file read; the robot is not there
                                // 100 000 bad lines: a few warnings and a count, not 100 000 lines.
    let noisy = d.path("noisy.jsonl");
    let mut t = text.clone();
    t.push_str(&"not json\n".repeat(100_000));
    std::fs::write(&noisy, t).unwrap();
    let o = p3d(&["replay", s(&noisy), "--summary-json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.lines().count() <= 12, "{} lines", err.lines().count());
    assert!(err.contains("100000 lines skipped"), "{err}");
}

#[test]
fn logs_have_no_colour_codes_when_stderr_is_not_a_terminal() {
    let o = Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args(["connect", CLOSED])
        .env("RUST_LOG", "trace")
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(
        err.contains("TRACE"),
        "trace logging produced output: {err}"
    );
    assert!(
        !err.contains('\u{1b}'),
        "escape codes in: {}",
        &err[..err.len().min(300)]
    );
}

// The simulator and the client as peers meet them: signals, SIM_EXIT, SIM_CTRL loads.
#[path = "hostile_input/peers.rs"]
mod peers;
