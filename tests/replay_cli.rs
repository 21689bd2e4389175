//! `p3d replay` as a user runs it: output shape, and bad input giving clear errors.

use std::process::Command;

fn p3d(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args(args)
        .output()
        .expect("run p3d")
}

fn fixture(name: &str) -> String {
    format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn summary_json_has_the_documented_shape() {
    let out = p3d(&[
        "replay",
        &fixture("amrisim_b_driveSonar.jsonl"),
        "--summary-json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for dir in ["c2s", "s2c"] {
        for k in ["frames", "bad_checksum", "bytes_skipped"] {
            assert!(v[dir][k].is_u64(), "{dir}.{k}");
        }
        assert_eq!(v[dir]["bad_checksum"], 0);
    }
    assert_eq!(v["s2c"]["counts"]["0x32"], 153);
    assert_eq!(v["s2c"]["counts"]["0x20"], 1);
    assert_eq!(v["c2s"]["counts"]["0x0b"], 30);
    assert_eq!(v["robot"]["name"], "AMRISim");
    assert_eq!(v["robot"]["class"], "Pioneer");
    assert_eq!(v["robot"]["subclass"], "p3dx");
    assert_eq!(v["sips"], 153);
    let p = &v["final_pose"];
    assert!((p["x_mm"].as_f64().unwrap() - 1263.0).abs() < 1.0);
    assert!((p["y_mm"].as_f64().unwrap() - 398.0).abs() < 1.0);
    assert!((p["th_deg"].as_f64().unwrap() - 19.9).abs() < 0.1);
}

#[test]
fn human_summary_and_packets_json() {
    let out = p3d(&["replay", &fixture("amrisim_a_simpleConnect.jsonl")]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("robot: AMRISim (class Pioneer, subclass p3dx)"),
        "{text}"
    );
    assert!(text.contains("SIPs: 32"), "{text}");

    let out = p3d(&[
        "replay",
        &fixture("amrisim_d_testMobileSim_simstat_setpose_config.jsonl"),
        "--packets-json",
    ]);
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let pose = lines
        .iter()
        .find(|l| l["name"] == "SIM_SET_POSE")
        .expect("SIM_SET_POSE decoded");
    assert_eq!(pose["dir"], "c2s");
    assert_eq!(pose["packet"]["arg"]["x"], 1000);
    assert_eq!(pose["packet"]["arg"]["y"], -500);
    assert_eq!(pose["packet"]["arg"]["th"], 45);
    let simstat = lines.iter().find(|l| l["name"] == "SIMSTAT").unwrap();
    assert_eq!(simstat["packet"]["fields"]["gps_quality"], -1);
    // Times are non-decreasing.
    let ts: Vec<f64> = lines.iter().map(|l| l["t"].as_f64().unwrap()).collect();
    assert!(ts.windows(2).all(|w| w[0] <= w[1]));
}

#[test]
fn malformed_records_are_reported_with_line_numbers_and_skipped() {
    let dir = std::env::temp_dir().join(format!("p3d-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.jsonl");
    let good = std::fs::read_to_string(fixture("amrisim_a_simpleConnect.jsonl")).unwrap();
    let mut lines: Vec<&str> = good.lines().collect();
    lines.insert(3, "{\"t\": 1.0, \"dir\": \"s2c\", \"hex\": \"xyz\"}");
    lines.insert(5, "garbage line");
    let cut = lines.len() - 1;
    let truncated = &lines[cut][..lines[cut].len() / 2];
    lines[cut] = truncated;
    std::fs::write(&path, lines.join("\n")).unwrap();
    let out = p3d(&["replay", path.to_str().unwrap(), "--summary-json"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 4"), "{err}");
    assert!(err.contains("line 6"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["bad_lines"].as_array().unwrap().len(), 3);
    assert_eq!(v["s2c"]["counts"]["0x32"], 32);
}

#[test]
fn unreadable_or_foreign_files_fail_clearly() {
    let out = p3d(&["replay", "/nonexistent/file.jsonl"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("p3d: error: cannot read /nonexistent/file.jsonl"),
        "{err}"
    );

    let dir = std::env::temp_dir().join(format!("p3d-replay-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bin = dir.join("noise.jsonl");
    std::fs::write(&bin, [0xFFu8, 0xFE, 0x00, 0x12, 0x80]).unwrap();
    let out = p3d(&["replay", bin.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a JSON-lines capture"));

    let txt = dir.join("notes.jsonl");
    std::fs::write(&txt, "hello\nworld\n").unwrap();
    let out = p3d(&["replay", txt.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no capture records (line 1"));

    let out = p3d(&["replay"]);
    assert_eq!(out.status.code(), Some(2), "clap usage error");
}

#[test]
fn raw_bin_streams_decode() {
    let dir = std::env::temp_dir().join(format!("p3d-replay-bin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(fixture("amrisim_b_driveSonar.jsonl")).unwrap();
    let cap = p3d_protocol::capture::Capture::parse_jsonl(&text);
    let s2c = cap.stream(p3d_protocol::capture::Direction::S2c, None);
    let path = dir.join("s2c.bin");
    // Noise in front, as on a serial line.
    let mut bytes = b"WMS2\r".to_vec();
    bytes.extend_from_slice(&s2c);
    std::fs::write(&path, &bytes).unwrap();
    let out = p3d(&["replay", path.to_str().unwrap(), "--summary-json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["s2c"]["bytes_skipped"], 5);
    assert_eq!(v["sips"], 153);
    assert!((v["final_pose"]["x_mm"].as_f64().unwrap() - 1263.0).abs() < 1.0);
}
