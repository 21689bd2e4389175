//! Record a live session, then replay it: the client's own commands must match the
//! recording exactly, and the decoded state must equal the live one.

mod client_support;

use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use client_support::{duplex_connector, model, FakeConfig};
use p3d::client::verify::{verify, verify_with_state, VerifyOptions};
use p3d::client::{ClientConfig, Recorder, Robot};
use p3d_protocol::capture::{Capture, Direction};

#[derive(Clone, Default)]
struct Buf(Arc<Mutex<Vec<u8>>>);

impl Write for Buf {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test(start_paused = true)]
async fn record_then_replay_reproduces_live_state_and_commands() {
    let m = model();
    let buf = Buf::default();
    let rec = Recorder::new(
        Box::new(buf.clone()),
        tokio::time::Instant::now().into_std(),
    );
    let cfg = FakeConfig {
        garbage: 3,
        corrupt_every: 7,
        ..FakeConfig::default()
    };
    let robot = Robot::connect_with(
        duplex_connector(cfg, m.clone()),
        ClientConfig::default(),
        Some(rec),
    )
    .await
    .unwrap();
    robot.enable_motors().await.unwrap();
    robot.set_vel(250.0).await.unwrap();
    robot.set_rot_vel(12.0).await.unwrap();
    let mut rx = robot.state();
    rx.wait_for(|s| s.link.sips >= 30).await.unwrap();
    robot.stop().await.unwrap();
    let sips = rx.borrow().link.sips;
    rx.wait_for(|s| s.link.sips >= sips + 10).await.unwrap();
    let live = rx.borrow().clone();
    robot.disconnect().await.unwrap();
    // Let the fake robot take the last bytes.
    tokio::time::sleep(Duration::from_millis(10)).await;

    let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
    if let Ok(dir) = std::env::var("P3D_KEEP_CAPTURE") {
        std::fs::write(format!("{dir}/recorded.jsonl"), &text).unwrap();
    }
    let cap = Capture::parse_jsonl(&text);
    assert!(cap.bad_lines.is_empty(), "{:?}", cap.bad_lines);
    // Byte-exact: the c2s stream is what the fake robot received.
    let c2s = cap.stream(Direction::C2s, None);
    let (frames, _) = p3d_protocol::decode_all(&c2s);
    assert_eq!(frames.len(), m.lock().unwrap().commands[0].len());

    let (report, states) = verify_with_state(&cap, VerifyOptions::default());
    let c = &report.connections[0];
    assert!(c.handshake_identical, "{report}");
    assert_eq!(c.matched, c.recorded, "{report}");
    assert_eq!(
        c.sent, c.recorded,
        "the client against its own recording sends nothing else:\n{report}"
    );
    assert_eq!(c.shifted, 0, "{report}");
    assert!(report.passed());

    // The replayed state at the end equals the live one at its last SIP.
    let replayed = &states[0];
    assert_eq!(replayed.link.sips, live.link.sips);
    assert_eq!(replayed.pose, live.pose);
    assert_eq!(replayed.sonar, live.sonar);
    assert_eq!(replayed.link.bad_checksums, live.link.bad_checksums);
    assert_eq!(replayed.link.bytes_skipped, live.link.bytes_skipped);
    assert_eq!(replayed.current, live.current);
    assert_eq!(replayed.cumulative, live.cumulative);
    assert!(live.link.bad_checksums > 0 && live.pose.x_mm > 100.0);
}

#[test]
fn a_tampered_recording_is_reported() {
    let text = include_str!("fixtures/amrisim_a_simpleConnect.jsonl");
    // Pretend the recorded client sent SYNC1 twice: the client would not.
    let tampered = text.replacen(
        "\"hex\": \"fafb03010001\"}",
        "\"hex\": \"fafb03010001fafb03010001\"}",
        1,
    );
    assert_ne!(tampered, text);
    let r = verify(&Capture::parse_jsonl(&tampered), VerifyOptions::default());
    assert!(!r.passed(), "{r}");
    let c = &r.connections[0];
    assert!(!c.handshake_identical);
    assert!(
        c.differences
            .iter()
            .any(|d| d.kind == "missing" && d.command.starts_with("SYNC1")),
        "{r}"
    );
    assert!(r.to_string().contains("DIFFERS"));
}

#[test]
fn replay_verify_cli_passes_on_aria_captures() {
    let exe = env!("CARGO_BIN_EXE_p3d");
    for f in [
        "amrisim_a_simpleConnect",
        "amrisim_b_driveSonar",
        "amrisim_b3_simpleMotionCommands",
        "amrisim_c_configEncoder",
        "amrisim_d_testMobileSim_simstat_setpose_config",
        "nosrv_e_silentListener_simpleConnect",
    ] {
        let path = format!("{}/tests/fixtures/{f}.jsonl", env!("CARGO_MANIFEST_DIR"));
        let out = std::process::Command::new(exe)
            .args(["replay", &path, "--verify"])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{f}: {stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            stdout.contains("handshake: identical byte for byte"),
            "{stdout}"
        );
        assert!(stdout.trim_end().ends_with("verify: PASS"), "{stdout}");
    }
}
