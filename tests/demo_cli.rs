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
}
