//! `p3d export` then `p3d import`: the maps are those of the original session's readings
//! (bit for bit, every method, as in tests/bags_import.rs), and Python's `rosbags` reads
//! the exported MCAP with its own deserialiser (skipped, saying so, without rosbags).

mod bags_support;

use bags_support::*;

#[test]
fn export_then_import_gives_the_same_maps() {
    let dir = temp_dir("export");
    let session = demo_session(&dir);
    let mcap = dir.join("session.mcap");
    let o = p3d(&[
        "export",
        s(&dir.join("demo/session.jsonl")),
        "--mcap",
        s(&mcap),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let back = dir.join("back.jsonl");
    let o = p3d(&["import", s(&mcap), "--out", s(&back)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let records = load(&back);
    let imported = sips_of(&records);
    assert_eq!(imported.len(), session.sips.len());
    if std::env::var("P3D_DEBUG").is_ok() {
        let mut odo = p3d_protocol::odometry::Odometry::new(session.params.conversions());
        for (k, ((_, got), want)) in imported.iter().zip(&session.sips).enumerate() {
            odo.on_sip(got.x_raw, got.y_raw, got.th_raw);
            if (730..745).contains(&k) {
                eprintln!(
                    "{k}: orig th_raw {} th {:.6} | got th_raw {} th {:.6}",
                    want.sip.th_raw,
                    want.pose.th_deg,
                    got.th_raw,
                    odo.pose().th_deg
                );
            }
        }
    }
    for (k, ((_, got), want)) in imported.iter().zip(&session.sips).enumerate() {
        assert_eq!(
            (got.x_raw & 0x7FFF, got.y_raw & 0x7FFF, got.th_raw),
            (
                want.sip.x_raw & 0x7FFF,
                want.sip.y_raw & 0x7FFF,
                want.sip.th_raw
            ),
            "SIP {k}"
        );
        let got: Vec<(u8, u16)> = got.sonar.iter().map(|r| (r.number, r.range_raw)).collect();
        assert_eq!(got, want.new, "SIP {k}");
    }
    assert_same_maps(
        &session.reference_records(&header_of(&records)),
        &records,
        "export",
    );

    if let Some(py) = rosbags_python() {
        let script =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bags/rosaria_bag.py");
        let o = std::process::Command::new(py)
            .arg(script)
            .args(["read", s(&mcap)])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let n = session.sips.len() as u64;
        for topic in [
            "/RosAria/pose nav_msgs/msg/Odometry",
            "/RosAria/sonar sensor_msgs/msg/PointCloud",
            "/RosAria/sonar_pointcloud2 sensor_msgs/msg/PointCloud2",
            "/RosAria/bumper_state rosaria/msg/BumperState",
            "/RosAria/battery_voltage std_msgs/msg/Float64",
            "/tf tf2_msgs/msg/TFMessage",
        ] {
            assert_eq!(v["counts"][topic].as_u64(), Some(n), "{topic}: {v}");
        }
        assert!(v["counts"]["/RosAria/motors_state std_msgs/msg/Bool"].as_u64() >= Some(1));
        let poses = v["poses"].as_array().unwrap();
        for (p, o) in poses.iter().zip(&session.sips) {
            assert!((p[1].as_f64().unwrap() * 1000.0 - o.pose.x_mm).abs() < 1e-6);
            assert!((p[2].as_f64().unwrap() * 1000.0 - o.pose.y_mm).abs() < 1e-6);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
