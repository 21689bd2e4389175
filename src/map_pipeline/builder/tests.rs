use super::source::{SONAR_BEAM_DEVICE as SONAR_BEAM, SONAR_RAY_DEVICE as SONAR_RAY};
use super::*;
use crate::mapping::{CellState, Thresholds};
use bytes::BytesMut;
use p3d_protocol::packet::{RobotId, SipTail, SonarReading};

/// A real robot's SYNC2 reply (so `--sonar-model auto` reads the beam model, which the
/// synthetic readings below follow).
fn robot_id() -> Vec<u8> {
    id_named("Pioneer")
}

fn id_named(name: &str) -> Vec<u8> {
    let mut b = BytesMut::new();
    ServerPacket::RobotId(RobotId {
        name: name.into(),
        class: "Pioneer".into(),
        subclass: "p3dx".into(),
    })
    .encode(&mut b)
    .unwrap();
    b.to_vec()
}

/// A p3dx SIP at (x mm, 0, heading 0) with a long wall 600 mm to the right of the centre:
/// each transducer reads the nearest point of the wall inside its 30° beam, as a real sonar
/// (and the simulator's realistic model) does (sonar 7 and 8, pointing −90° from y = −136,
/// read 464 mm), or nothing if its beam does not reach the wall.
fn sip(x_mm: f64, all: bool) -> Vec<u8> {
    let numbers: Vec<u8> = if all {
        (0..16).collect()
    } else {
        vec![7, 15, 8, 0]
    };
    let params = RobotParams::p3dx();
    let sonar = numbers
        .into_iter()
        .map(|n| {
            let u = params.sonar_unit(n).unwrap();
            let d = 600.0 + u.y_mm;
            // The beam direction closest to straight down (−90°).
            let a = (-90.0f64).clamp(u.heading_deg - 15.0, u.heading_deg + 15.0);
            let s = a.to_radians().sin();
            let range = if s < -0.05 { d / -s } else { 5000.0 };
            SonarReading {
                number: n,
                range_raw: range.min(5000.0).round() as u16,
            }
        })
        .collect();
    let s = Sip {
        x_raw: (x_mm / 0.485).round() as u16,
        battery_dv: 130,
        sonar,
        tail: SipTail::mobilesim(130, 0, 0),
        ..Sip::default()
    };
    let mut b = BytesMut::new();
    s.encode(&mut b).unwrap();
    b.to_vec()
}

fn build(method: Method, all: bool) -> MapBuilder {
    let mut b = MapBuilder::new(MapBuildConfig {
        method,
        ..MapBuildConfig::default()
    })
    .unwrap();
    b.on_bytes(0.0, &robot_id());
    for k in 0..60 {
        let t = 0.1 * f64::from(k);
        // 200 mm/s along +x.
        b.on_bytes(t, &sip(20.0 * f64::from(k), all));
    }
    b
}

#[test]
fn a_wall_on_the_right_is_mapped_where_it_is() {
    for method in [
        Method::LogOdds,
        Method::Bayes,
        Method::DempsterShafer,
        Method::Himm,
    ] {
        let b = build(method, true);
        assert_eq!(b.stats().sips, 60);
        assert_eq!(b.stats().readings, 60 * 16);
        let map = b.map();
        let geom = map.geometry();
        let th = Thresholds::default();
        // Beside the path, where beams from several sonar cross each cell. (Behind the start,
        // only the rear sonar's oblique arcs ever reach, and nothing clears them: a straight
        // drive is the worst case for a cone model.)
        let occupied: Vec<_> = map
            .known_occupancy()
            .filter(|(c, _)| map.classify(*c, &th) == CellState::Occupied)
            .map(|(c, _)| geom.cell_center(c))
            .filter(|p| (-100.0..1300.0).contains(&p.x))
            .collect();
        assert!(!occupied.is_empty(), "{method}: nothing occupied");
        // Nearly every occupied cell is on the wall line y = −600 (within a cell and a bit);
        // the oblique rear sonar's 30° arcs reach behind the wall, where no later beam can
        // clear them, so a few cells there may stay marked.
        let on_wall = occupied
            .iter()
            .filter(|p| (p.y + 600.0).abs() <= 100.0)
            .count();
        let precision = on_wall as f64 / occupied.len() as f64;
        if std::env::var_os("P3D_DBG").is_some() {
            let off: Vec<_> = occupied
                .iter()
                .filter(|p| (p.y + 600.0).abs() > 100.0)
                .collect();
            eprintln!(
                "{method}: {} off-wall cells: {:?}",
                off.len(),
                &off[..off.len().min(12)]
            );
        }
        assert!(precision >= 0.9, "{method}: precision {precision:.2}");
        // The wall is covered along the path (x from ~0 to ~1180).
        let xs: Vec<f64> = occupied
            .iter()
            .filter(|p| (p.y + 600.0).abs() <= 100.0)
            .map(|p| p.x)
            .collect();
        let span = xs.iter().cloned().fold(f64::MIN, f64::max)
            - xs.iter().cloned().fold(f64::MAX, f64::min);
        assert!(span > 900.0, "{method}: wall covered over {span} mm only");
    }
}

#[test]
fn path_and_restart_on_a_new_session() {
    let mut b = build(Method::LogOdds, false);
    let last = *b.path().last().unwrap();
    assert!((last.x_mm - 1180.0).abs() < 1.0, "{last:?}");
    // A new SYNC2 reply: odometry starts again, the path continues from its own origin.
    b.on_bytes(10.0, &robot_id());
    b.on_bytes(10.1, &sip(5000.0, false));
    assert!((b.path().last().unwrap().x_mm).abs() < 1e-9);
}

#[test]
fn reading_times_follow_the_firing_schedule() {
    // Two SIPs 100 ms apart, the robot moving 20 mm: in a 4-reading SIP the first pair
    // was fired 40 ms before the SIP, so its pose is interpolated 60% of the way.
    let p0 = PoseMm::new(0.0, 0.0, 0.0);
    let p1 = PoseMm::new(20.0, 0.0, 10.0);
    let at = interpolate(Some((0.0, p0)), (0.1, p1), 0.1 - 0.04);
    assert!((at.x_mm - 12.0).abs() < 1e-9);
    assert!((at.th_deg - 6.0).abs() < 1e-9);
    // Across ±180° the shorter way.
    let a = PoseMm::new(0.0, 0.0, 170.0);
    let b = PoseMm::new(0.0, 0.0, -170.0);
    let mid = interpolate(Some((0.0, a)), (1.0, b), 0.5);
    assert!((mid.th_deg.abs() - 180.0).abs() < 1e-9, "{mid:?}");
}

#[test]
fn garbage_and_unknown_packets_do_not_disturb_the_map() {
    let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
    b.on_bytes(0.0, b"\xFA\xFB\x03\xFF\x00");
    b.on_bytes(0.0, &robot_id());
    b.on_bytes(0.1, &[0x00, 0xFA, 0x13, 0x37]);
    b.on_bytes(0.2, &sip(0.0, true));
    // A SIP-typed frame that is too short to be a SIP: a parse error, counted.
    let mut bad = BytesMut::new();
    p3d_protocol::frame::encode_frame(0x32, &[1, 2, 3], &mut bad).unwrap();
    b.on_bytes(0.3, &bad);
    assert_eq!(b.stats().sips, 1);
    assert_eq!(b.stats().parse_errors, 1);
}

#[test]
fn far_echoes_are_used_as_free_space_only() {
    let mut b = MapBuilder::new(MapBuildConfig {
        use_no_echo: true,
        ..MapBuildConfig::default()
    })
    .unwrap();
    b.on_bytes(0.0, &robot_id());
    let s = Sip {
        sonar: [SonarReading {
            number: 3,
            range_raw: 4200,
        }]
        .into_iter()
        .collect(),
        ..Sip::default()
    };
    let mut bytes = BytesMut::new();
    s.encode(&mut bytes).unwrap();
    for k in 0..20 {
        b.on_bytes(f64::from(k) * 0.1, &bytes);
    }
    let map = b.map();
    let th = Thresholds::default();
    assert!(map
        .known_occupancy()
        .all(|(c, _)| map.classify(c, &th) != CellState::Occupied));
    assert!(map
        .known_occupancy()
        .any(|(c, _)| map.classify(c, &th) == CellState::Free));
}

fn encode(p: &ServerPacket) -> Vec<u8> {
    let mut b = BytesMut::new();
    p.encode(&mut b).unwrap();
    b.to_vec()
}

fn sim_info(kind: &str) -> Vec<u8> {
    encode(&ServerPacket::SimInfo(p3d_protocol::packet::SimInfo {
        app_name: "MobileSim".into(),
        version: "test".into(),
        flags: 0,
        devices: vec![p3d_protocol::packet::SimDevice {
            name: "sonar_1".into(),
            kind: kind.into(),
            index: 0,
            status: 1,
        }],
    }))
}

#[test]
fn auto_sonar_model_follows_the_robot_and_the_simulator_announcement() {
    let run = |id: &[u8], info: Option<&str>, sips: u32| {
        let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
        b.on_bytes(0.0, id);
        if let Some(kind) = info {
            b.on_bytes(0.05, &sim_info(kind));
        }
        for k in 0..sips {
            b.on_bytes(0.1 * f64::from(k + 1), &sip(20.0 * f64::from(k), true));
        }
        b
    };
    // A real robot: beam, at once.
    let b = run(&robot_id(), None, 3);
    assert_eq!(b.stats().sonar_model, Some(SonarModelKind::Beam));
    assert_eq!(b.stats().readings, 3 * 16);
    // A simulator that says which.
    for (kind, model) in [
        (SONAR_BEAM, SonarModelKind::Beam),
        (SONAR_RAY, SonarModelKind::Ray),
        ("sonar", SonarModelKind::Ray),
    ] {
        let b = run(&id_named("MobileSim"), Some(kind), 3);
        assert_eq!(b.stats().sonar_model, Some(model), "{kind}");
    }
    // A simulator that does not: its SIPs wait (a bounded number) for SIMINFO, then rays.
    let mut b = run(&id_named("AMRISim"), None, 5);
    assert_eq!(b.stats().sonar_model, None);
    assert_eq!(b.stats().readings, 0);
    b.finish().unwrap();
    assert_eq!(b.stats().sonar_model, Some(SonarModelKind::Ray));
    assert_eq!(b.stats().readings, 5 * 16);
    let b = run(&id_named("MobileSim"), None, 25);
    assert_eq!(b.stats().sonar_model, Some(SonarModelKind::Ray));
    assert_eq!(b.stats().readings, 25 * 16);
}

#[test]
fn true_pose_comes_from_simstat_with_its_heading_normalised() {
    let stat = |x: i32, y: i32, th: i32| {
        encode(&ServerPacket::SimStat(p3d_protocol::packet::SimStat {
            true_x_mm: x,
            true_y_mm: y,
            true_th_deg: th,
            ..Default::default()
        }))
    };
    let mut b = MapBuilder::new(MapBuildConfig {
        pose: PoseSource::True,
        ..MapBuildConfig::default()
    })
    .unwrap();
    b.on_bytes(0.0, &robot_id());
    // A SIP before any SIMSTAT is skipped and counted.
    b.on_bytes(0.05, &sip(0.0, true));
    // MobileSim's accumulated heading: 5040 + 0, then 5130 = 90 degrees.
    b.on_bytes(0.1, &stat(-1500, -1600, 5040));
    b.on_bytes(0.1, &sip(999.0, true));
    b.on_bytes(0.2, &stat(-1500, -1400, 5130));
    b.on_bytes(0.2, &sip(5.0, true));
    assert_eq!(b.stats().no_true_pose, 1);
    let path = b.path();
    assert_eq!(path.len(), 2);
    // The map frame starts at the first true pose, whatever the odometry says.
    assert!(path[0].x_mm.abs() < 1e-9 && path[0].y_mm.abs() < 1e-9);
    assert!((path[1].x_mm - 0.0).abs() < 1e-9 && (path[1].y_mm - 200.0).abs() < 1e-9);
    assert!((path[1].th_deg - 90.0).abs() < 1e-9, "{:?}", path[1]);
    b.finish().unwrap();
    // Without SIMSTAT in the stream: a clear error.
    let mut b = MapBuilder::new(MapBuildConfig {
        pose: PoseSource::True,
        ..MapBuildConfig::default()
    })
    .unwrap();
    b.on_bytes(0.0, &robot_id());
    b.on_bytes(0.1, &sip(0.0, true));
    assert_eq!(b.finish(), Err(MapBuildError::NoTruePose));
}

#[test]
fn front_only_robots_fire_one_transducer_per_period_and_lack_sonar_8() {
    let cfg = p3d_protocol::packet::ConfigPacket {
        front_sonar: 1,
        rear_sonar: 0,
        ..p3d_protocol::packet::ConfigPacket::mobilesim("Pioneer", "p3dx", "robot")
    };
    let mut b = MapBuilder::new(MapBuildConfig {
        method: Method::Thesis,
        ..MapBuildConfig::default()
    })
    .unwrap();
    b.on_bytes(0.0, &robot_id());
    b.on_bytes(0.0, &encode(&ServerPacket::Config(cfg)));
    assert!(!b.has_rear_sonar());
    assert_eq!(b.source.banks(), 1);
    for k in 0..10 {
        b.on_bytes(0.1 * f64::from(k + 1), &sip(20.0 * f64::from(k), false));
    }
    let e = b.finish().unwrap_err();
    assert!(
        matches!(e, MapBuildError::MissingSonar { sonar: 8, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("no rear sonar"), "{e}");
}

#[test]
fn nothing_to_map_is_an_error_not_an_empty_map() {
    let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
    b.on_bytes(0.0, &robot_id());
    assert_eq!(b.finish(), Err(MapBuildError::NoSips));
    // SIPs without sonar readings.
    let s = Sip::default();
    let mut bytes = BytesMut::new();
    s.encode(&mut bytes).unwrap();
    b.on_bytes(0.1, &bytes);
    assert!(matches!(b.finish(), Err(MapBuildError::EmptyMap { .. })));
}

#[test]
fn a_fixed_range_artefact_is_recognised_and_dropped() {
    let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
    b.on_bytes(0.0, &robot_id());
    for k in 0..200u32 {
        let x = 150.0 * f64::from(k);
        // Every SIP: the wall readings, plus one transducer (in turn) reading 2465 mm.
        let mut bytes = sip(x, false);
        let s = Sip {
            x_raw: (x / 0.485).round() as u16,
            sonar: [SonarReading {
                number: (k % 16) as u8,
                range_raw: 2465,
            }]
            .into_iter()
            .collect(),
            ..Sip::default()
        };
        let mut more = BytesMut::new();
        s.encode(&mut more).unwrap();
        bytes.extend_from_slice(&more);
        b.on_bytes(0.1 * f64::from(k + 1), &bytes);
    }
    assert_eq!(b.artefact_ranges(), &[2465]);
    assert!(b.stats().artefacts > 150, "{:?}", b.stats());
}

#[test]
fn an_echo_beyond_a_certain_wall_is_dropped_as_multipath() {
    let mut b = MapBuilder::new(MapBuildConfig {
        sonar_model: SonarModelChoice::Ray,
        ..MapBuildConfig::default()
    })
    .unwrap();
    b.on_bytes(0.0, &robot_id());
    let one = |range: u16| {
        let s = Sip {
            sonar: [SonarReading {
                number: 3,
                range_raw: range,
            }]
            .into_iter()
            .collect(),
            ..Sip::default()
        };
        let mut bytes = BytesMut::new();
        s.encode(&mut bytes).unwrap();
        bytes.to_vec()
    };
    // A wall at 1000 mm, seen many times...
    for k in 0..20 {
        b.on_bytes(0.1 * f64::from(k), &one(1000));
    }
    assert_eq!(b.stats().contradicted, 0);
    // ...then an echo from far behind it.
    b.on_bytes(3.0, &one(1800));
    assert_eq!(b.stats().contradicted, 1);
    // Just behind the wall (within the margin) is not.
    b.on_bytes(3.1, &one(1100));
    assert_eq!(b.stats().contradicted, 1);
}

#[test]
fn no_echo_readings_are_ignored_by_default() {
    let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
    b.on_bytes(0.0, &robot_id());
    let s = Sip {
        sonar: [SonarReading {
            number: 3,
            range_raw: 5000,
        }]
        .into_iter()
        .collect(),
        ..Sip::default()
    };
    let mut bytes = BytesMut::new();
    s.encode(&mut bytes).unwrap();
    b.on_bytes(0.1, &bytes);
    assert_eq!(b.stats().no_echo, 1);
    assert_eq!(b.map().known_occupancy().count(), 0);
}
