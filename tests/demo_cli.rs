//! `p3d demo` as a user runs it: the files it promises, the JSON shape scripts rely on, and
//! `p3d map` of its recorded session giving the same map.

use std::process::Command;

fn p3d(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args(args)
        .output()
        .expect("run p3d")
}

#[test]
fn demo_writes_its_files_and_json_summary() {
    let out = std::env::temp_dir().join(format!("p3d-demo-cli-{}", std::process::id()));
    let o = p3d(&[
        "demo",
        "--world",
        "world1",
        "--minutes",
        "2",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["world"], "world1");
    assert_eq!(v["method"], "log-odds");
    assert_eq!(v["sim_minutes"], 2.0);
    for k in ["wall_seconds", "band_fraction", "precision", "recall"] {
        assert!(v[k].is_f64(), "{k}: {}", v[k]);
    }
    assert!(v["collisions"].is_u64());
    assert_eq!(v["out"], out.to_str().unwrap());
    for f in [
        "map.png",
        "map.pgm",
        "map.yaml",
        "map.map",
        "trajectory.csv",
        "true_trajectory.csv",
        "session.jsonl",
        "summary.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // The map is a usable ARIA world: the simulator loads it.
    let text = std::fs::read_to_string(out.join("map.map")).unwrap();
    let map = p3d_sim::world::MapFile::parse(&text).unwrap();
    assert!(map.points.len() > 50);
    // Re-mapping the recorded session gives the same map.
    let again = out.join("again");
    let o = p3d(&[
        "map",
        out.join("session.jsonl").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("map.pgm")).unwrap(),
        std::fs::read(again.join("map.pgm")).unwrap()
    );
    // The score from map-score equals the demo's.
    let o = p3d(&[
        "map-score",
        "--map",
        out.join("map.yaml").to_str().unwrap(),
        "--world",
        "world1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((s["precision"].as_f64().unwrap() - v["precision"].as_f64().unwrap()).abs() < 0.02);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn demo_rejects_bad_options() {
    let o = p3d(&["demo", "--minutes", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--minutes"));
    let o = p3d(&["demo", "--world", "/no/such.map", "--minutes", "1"]);
    assert!(!o.status.success());
    let o = p3d(&["demo", "--method", "magic"]);
    assert_eq!(o.status.code(), Some(2));
    let o = p3d(&["demo", "--world", "random:seven", "--minutes", "1"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("random:SEED") && err.contains("random:seven"),
        "{err}"
    );
}

#[test]
fn demo_runs_in_a_generated_world() {
    let out = std::env::temp_dir().join(format!("p3d-demo-random-{}", std::process::id()));
    let o = p3d(&[
        "demo",
        "--world",
        "random:7",
        "--minutes",
        "1",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["world"], "random:7");
    assert!(v["travelled_m"].as_f64().is_some_and(|m| m > 5.0), "{v}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A robot with the front sonar array only: every beam method maps it, the thesis method
/// (which needs sonar 8) says why it cannot instead of writing an empty map, and `p3d map`
/// of the session does the same.
#[test]
fn front_only_robot_maps_and_the_thesis_method_says_it_needs_sonar_8() {
    let out = std::env::temp_dir().join(format!("p3d-demo-front-{}", std::process::id()));
    let o = p3d(&[
        "demo",
        "--world",
        "world1",
        "--minutes",
        "3",
        "--no-rear-sonar",
        "--method",
        "all",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("thesis: no map written") && err.contains("sonar 8"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let methods = v["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 4, "{methods:?}");
    for m in methods {
        assert_eq!(m["sonar_model"], "beam");
        assert!(m["precision"].as_f64().unwrap() > 0.8, "{m}");
        // With no rear array, HIMM (the acoustic axes only) sees the right wall through
        // sonar 7 alone.
        let rmin = if m["method"] == "himm" { 0.3 } else { 0.7 };
        assert!(m["recall"].as_f64().unwrap() > rmin, "{m}");
    }
    assert!(!out.join("thesis").join("map.pgm").exists());
    // Offline, the one method asked for fails with the same sentence and exit code 1.
    let o = p3d(&[
        "map",
        out.join("session.jsonl").to_str().unwrap(),
        "--method",
        "thesis",
        "--out",
        out.join("again").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no rear sonar"), "{err}");
    assert!(!out.join("again").join("map.pgm").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// `--sonar-model` and `--pose` on `p3d map`, and a recording with nothing to map.
#[test]
fn map_options_and_a_recording_without_sips() {
    let dir = std::env::temp_dir().join(format!("p3d-map-opts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/mobilesim/mobilesim098_p3d_wallfollow_world1.jsonl"
    );
    let world = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/mobilesim/world1.map"
    );
    let precision = |args: &[&str]| {
        let out = dir.join("m");
        let mut a = vec![
            "map",
            fixture,
            "--world",
            world,
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(args);
        let o = p3d(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout).to_string();
        let p: f64 = text
            .split("precision ")
            .nth(1)
            .and_then(|s| s.split_whitespace().next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("{text}"));
        (p, text)
    };
    let (auto, text) = precision(&[]);
    assert!(text.contains("ray model"), "{text}");
    assert!(auto > 0.95, "{text}");
    let (truth, text) = precision(&["--pose", "true"]);
    assert!(truth > 0.95, "{text}");
    // Forcing the beam model on MobileSim's rays is what made its maps collapse.
    let (beam, text) = precision(&["--sonar-model", "beam"]);
    assert!(text.contains("beam model"), "{text}");
    assert!(beam < auto, "{beam} vs {auto}");
    let o = p3d(&["map", fixture, "--sonar-model", "cone"]);
    assert_eq!(o.status.code(), Some(2));
    // A capture that holds no SIPs (the handshake only): an error, no 1x1 map.
    let short = dir.join("short.jsonl");
    let text = std::fs::read_to_string(fixture).unwrap();
    let head: Vec<&str> = text.lines().take(8).collect();
    std::fs::write(&short, head.join("\n")).unwrap();
    let out = dir.join("empty");
    let o = p3d(&[
        "map",
        short.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no SIPs"), "{err}");
    assert!(!out.join("map.pgm").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
