//! RosAria bags made with Python's `rosbags` from a simulated session: `p3d import` gives
//! back the session's poses and new sonar readings, and the maps from the bag are the maps
//! of the session's readings.
//!
//! What is compared:
//! * poses: every SIP's raw x, y and th (XPOS/YPOS/THPOS units) equal the original's. The
//!   bag holds the poses `p3d map` integrated from the original (m, a quaternion); the
//!   importer sends the raw values whose integration is nearest them, so equality of the
//!   raw values means the map's poses are the original's bit for bit.
//! * sonar: the readings of each imported SIP are exactly those of the original SIP whose
//!   range differs from that transducer's previous one (the only ones a RosAria bag can
//!   show: it republishes every transducer's latest range each cycle), in the same order,
//!   and each range within 1 mm (they are whole mm, so equal).
//! * maps: for every method, the known cells and their occupancy of the map built from the
//!   bag equal those of the map built from the original session with its readings cut to
//!   the reproducible ones (same SIP times, same SYNC2/CONFIG), bit for bit.
//!
//! Needs `rosbags`: .ci/run installs it in a virtual environment and sets
//! `P3D_ROSBAGS_PYTHON` and `P3D_REQUIRE_ROSBAGS=1`; elsewhere the tests say "skipped:
//! rosbags not installed" and pass.

mod bags_support;

use bags_support::*;

#[test]
fn ros1_bags_of_every_compression_and_mcap_import_exactly() {
    let Some(py) = rosbags_python() else {
        return;
    };
    let dir = temp_dir("import");
    let session = demo_session(&dir);
    let data = dir.join("data.json");
    std::fs::write(&data, session.bag_data_json()).unwrap();
    let mut bags = Vec::new();
    for comp in ["none", "bz2", "lz4"] {
        let out = dir.join(format!("rosaria-{comp}.bag"));
        make_bag(&py, &data, &out, "ros1", comp);
        bags.push(out);
    }
    let mcap = make_bag(&py, &data, &dir.join("rosaria-ros2"), "mcap", "none");
    bags.push(mcap);
    for bag in &bags {
        let out = dir.join("imported.jsonl");
        let o = p3d(&["import", s(bag), "--out", s(&out)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let summary = String::from_utf8_lossy(&o.stdout);
        assert!(summary.contains("rear sonar yes"), "{summary}");
        let records = load(&out);
        let reference = session.reference_records(&header_of(&records));
        let imported = sips_of(&records);
        assert_eq!(imported.len(), session.sips.len(), "{}", bag.display());
        for (k, ((_, got), want)) in imported.iter().zip(&session.sips).enumerate() {
            assert_eq!(
                (got.x_raw & 0x7FFF, got.y_raw & 0x7FFF, got.th_raw),
                (
                    want.sip.x_raw & 0x7FFF,
                    want.sip.y_raw & 0x7FFF,
                    want.sip.th_raw
                ),
                "SIP {k} of {}",
                bag.display()
            );
            let got: Vec<(u8, u16)> = got.sonar.iter().map(|r| (r.number, r.range_raw)).collect();
            assert_eq!(got, want.new, "SIP {k} of {}", bag.display());
        }
        assert_same_maps(&reference, &load(&out), &bag.display().to_string());
    }
    // `p3d map BAG` is `p3d import` then `p3d map`.
    let a = dir.join("map-bag");
    let b = dir.join("map-jsonl");
    let out = dir.join("imported.jsonl");
    let bag = &bags[1];
    assert!(p3d(&["import", s(bag), "--out", s(&out)]).status.success());
    for (src, dst) in [(bag, &a), (&out, &b)] {
        let o = p3d(&["map", s(src), "--out", s(dst)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(
        std::fs::read(a.join("map.pgm")).unwrap(),
        std::fs::read(b.join("map.pgm")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_robot_without_rear_sonar_is_recognised() {
    let Some(py) = rosbags_python() else {
        return;
    };
    let dir = temp_dir("norear");
    let mut session = demo_session(&dir);
    session.drop_rear();
    let data = dir.join("data.json");
    std::fs::write(&data, session.bag_data_json()).unwrap();
    let bag = dir.join("front-only.bag");
    make_bag(&py, &data, &bag, "ros1", "none");
    let out = dir.join("imported.jsonl");
    let o = p3d(&["import", s(&bag), "--out", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("rear sonar no"));
    let config = configs_of(&load(&out));
    assert_eq!(config.iter().map(|c| c.rear_sonar).collect::<Vec<_>>(), [0]);
    let imported = sips_of(&load(&out));
    assert!(imported
        .iter()
        .all(|(_, s)| s.sonar.iter().all(|r| r.number < 8)));
    let _ = std::fs::remove_dir_all(&dir);
}
