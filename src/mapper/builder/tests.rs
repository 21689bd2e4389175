use super::*;
use crate::mapping::{CellState, Thresholds};
use bytes::BytesMut;
use p3d_protocol::packet::{RobotId, SipTail, SonarReading};

fn robot_id() -> Vec<u8> {
    let mut b = BytesMut::new();
    ServerPacket::RobotId(RobotId {
        name: "MobileSim".into(),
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
