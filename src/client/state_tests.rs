//! The tracker against ARIA's decoded values and the bumper / wrap edge cases.

use std::collections::VecDeque;

use p3d_protocol::capture::{Capture, Direction};
use p3d_protocol::packet::sip::stall_bits;
use p3d_protocol::packet::{ConfigPacket, ServerPacket, Sip, SonarReading};
use p3d_protocol::params::RobotParams;
use p3d_protocol::{decode_all, FrameRef};

use super::*;
use crate::client::config::SonarConfig;

fn tracker(config: Option<&ConfigPacket>) -> (Tracker, RobotState, VecDeque<RobotEvent>) {
    let cfg = SonarConfig::default();
    let mut state = RobotState::new(&cfg);
    let t = Tracker::new(&RobotParams::p3dx(), config, cfg, &mut state);
    (t, state, VecDeque::new())
}

fn sip_with(stall_bumpers: u16) -> Sip {
    Sip {
        stall_bumpers,
        flags: 0x1F,
        battery_dv: 130,
        ..Sip::default()
    }
}

#[test]
fn drive_sonar_capture_reproduces_aria_pose_and_sonar() {
    let text = include_str!("../../tests/fixtures/amrisim_b_driveSonar.jsonl");
    let cap = Capture::parse_jsonl(text);
    let (frames, _) = decode_all(&cap.stream(Direction::S2c, None));
    let (mut t, mut s, mut ev) = tracker(None);
    let mut n = 0.0;
    for f in &frames {
        let p = ServerPacket::parse(FrameRef {
            id: f.id,
            payload: &f.payload,
        })
        .unwrap();
        if t.on_packet(n * 0.1, &p, &mut s, &mut ev) {
            n += 1.0;
        }
    }
    // The client log's last line: pose=(1263,398,19.9) sonar[0..7]=4752,4722,5000,686,582,579,676,5000
    assert_eq!(s.pose.x_mm.round(), 1263.0);
    assert_eq!(s.pose.y_mm.round(), 398.0);
    assert_eq!((s.pose.th_deg * 10.0).round() / 10.0, 19.9);
    let ranges: Vec<f64> = (0..8).map(|i| s.sonar_range(i).unwrap()).collect();
    // The log line is printed half a second before the last SIP; MobileSim's sonar noise
    // moves a reading by a millimetre in between.
    let logged = [4752.0, 4722.0, 5000.0, 686.0, 582.0, 579.0, 676.0, 5000.0];
    for (a, b) in ranges.iter().zip(logged) {
        assert!((a - b).abs() <= 1.0, "{ranges:?}");
    }
    assert_eq!(s.battery_v, 13.0);
    assert!(!s.motors_enabled, "ENABLE 0 before CLOSE");
    assert!(s.sonar_enabled);
    // The robot faces the block's corner at about 600 mm; 5000 readings never enter.
    let front = s.polar(-90.0, 90.0);
    assert!(front.range_mm < 900.0, "{front:?}");
    assert!(s.current.len() <= 24 && !s.current.is_empty());
    assert!(s.current.points().all(|p| {
        let d = (p.x_mm - s.pose.x_mm).hypot(p.y_mm - s.pose.y_mm);
        d < 5100.0
    }));
    assert!(s.sip_rate_ok());
    assert!(ev
        .iter()
        .any(|e| matches!(e, RobotEvent::MotorsEnabled(false))));
}

impl RobotState {
    fn sip_rate_ok(&self) -> bool {
        (self.link.sip_rate_hz - 10.0).abs() < 0.01
    }
}

#[test]
fn sonar_world_point_uses_transducer_geometry() {
    let (mut t, mut s, mut ev) = tracker(None);
    let mut sip = sip_with(0);
    sip.sonar.push(SonarReading {
        number: 3,
        range_raw: 1000,
    });
    sip.sonar.push(SonarReading {
        number: 0,
        range_raw: 5000,
    });
    sip.sonar.push(SonarReading {
        number: 40,
        range_raw: 100,
    });
    t.on_sip(0.0, &sip, &mut s, &mut ev);
    let s3 = s.sonar.iter().find(|x| x.number == 3).unwrap();
    let (x, y) = s3.world_mm.unwrap();
    // Transducer 3: (166, 27) facing 10°.
    assert!((x - (166.0 + 1000.0 * 10f64.to_radians().cos())).abs() < 1e-9);
    assert!((y - (27.0 + 1000.0 * 10f64.to_radians().sin())).abs() < 1e-9);
    assert!(s3.fresh);
    // The 5000 mm "no echo" reading lies beyond 5000 mm of the centre: not buffered.
    assert_eq!(s.current.len(), 1);
    assert_eq!(s.cumulative.len(), 1);
    let c = s.polar(-90.0, 90.0);
    assert!((c.range_mm - x.hypot(y)).abs() < 1e-9);
    // Unknown transducer 40 is ignored.
    assert_eq!(s.sonar.len(), 16);
    // Next SIP without readings: nothing is fresh, buffers keep the point for 5 s.
    t.on_sip(4.9, &sip_with(0), &mut s, &mut ev);
    assert!(s.sonar.iter().all(|x| !x.fresh));
    assert_eq!(s.current.len(), 1);
    t.on_sip(5.1, &sip_with(0), &mut s, &mut ev);
    assert_eq!(s.current.len(), 0);
    assert_eq!(s.cumulative.len(), 1, "cumulative keeps 15 s");
}

#[test]
fn p3dx_file_ignores_bumpers_unless_config_reports_segments() {
    let rear0 = stall_bits::rear_segment(0);
    let front2 = stall_bits::front_segment(2);
    let (mut t, mut s, mut ev) = tracker(None);
    t.on_sip(0.0, &sip_with(rear0 | front2), &mut s, &mut ev);
    assert_eq!(s.bumpers, Bumpers::default(), "p3dx.p disables both rings");
    assert!(ev.is_empty());

    // The thesis robot: 5 rear segments reported by the firmware.
    let cfg = ConfigPacket {
        rear_bumps: 5,
        ..ConfigPacket::default()
    };
    let (mut t, mut s, mut ev) = tracker(Some(&cfg));
    t.on_sip(0.0, &sip_with(0), &mut s, &mut ev);
    t.on_sip(
        0.1,
        &sip_with(rear0 | front2 | stall_bits::rear_segment(6)),
        &mut s,
        &mut ev,
    );
    assert_eq!(
        s.bumpers.rear, 0b1,
        "segment 6 is beyond the 5 the robot has"
    );
    assert_eq!(s.bumpers.front, 0);
    assert!(s.bumpers.rear_bumped());
    assert_eq!(
        ev.pop_front(),
        Some(RobotEvent::Bumped { front: 0, rear: 1 })
    );
    t.on_sip(0.2, &sip_with(0), &mut s, &mut ev);
    assert_eq!(ev.pop_front(), Some(RobotEvent::BumpersReleased));

    // A CONFIG arriving later (explicit request) enables the ring too.
    let (mut t, mut s, mut ev) = tracker(None);
    let cfg = ConfigPacket {
        front_bumps: 5,
        ..ConfigPacket::default()
    };
    t.on_packet(0.0, &ServerPacket::Config(cfg), &mut s, &mut ev);
    t.on_sip(0.1, &sip_with(front2), &mut s, &mut ev);
    assert_eq!(s.bumpers.front, 0b100);
}

#[test]
fn stall_edges() {
    let (mut t, mut s, mut ev) = tracker(None);
    t.on_sip(0.0, &sip_with(0), &mut s, &mut ev);
    t.on_sip(0.1, &sip_with(stall_bits::LEFT_STALL), &mut s, &mut ev);
    t.on_sip(
        0.2,
        &sip_with(stall_bits::LEFT_STALL | stall_bits::RIGHT_STALL),
        &mut s,
        &mut ev,
    );
    t.on_sip(0.3, &sip_with(0), &mut s, &mut ev);
    assert_eq!(
        Vec::from(ev),
        vec![
            RobotEvent::Stalled {
                left: true,
                right: false
            },
            RobotEvent::Stalled {
                left: false,
                right: true
            },
            RobotEvent::StallCleared,
        ]
    );
    assert!(!s.stalled());
}

#[test]
fn odometry_above_1_m_per_s_through_the_15_bit_wrap() {
    // 1.5 m/s at 10 Hz: 150 mm = 309 units per SIP, starting just below the wrap.
    let (mut t, mut s, mut ev) = tracker(None);
    let mut x: u16 = 0x7F00;
    for i in 0..40 {
        let sip = Sip {
            x_raw: x,
            ..sip_with(0)
        };
        t.on_sip(f64::from(i) * 0.1, &sip, &mut s, &mut ev);
        x = (x + 309) & 0x7FFF;
    }
    let want = 39.0 * 309.0 * 0.485;
    assert!(
        (s.pose.x_mm - want).abs() < 1e-6,
        "{} vs {want}",
        s.pose.x_mm
    );
    assert_eq!(s.pose.y_mm, 0.0);
}

#[test]
fn simstat_laser_encoder_io_land_in_state() {
    use p3d_protocol::packet::{EncoderPacket, LaserPacket, SimStat};
    let (mut t, mut s, mut ev) = tracker(None);
    let stat = SimStat {
        true_x_mm: 1000,
        true_y_mm: -500,
        true_th_deg: 45,
        ..SimStat::default()
    };
    t.on_packet(1.0, &ServerPacket::SimStat(stat), &mut s, &mut ev);
    assert_eq!(
        s.true_pose.map(|p| (p.x_mm, p.y_mm, p.th_deg)),
        Some((1000.0, -500.0, 45.0))
    );
    t.on_packet(
        1.0,
        &ServerPacket::Encoder(EncoderPacket {
            left_ticks: -7,
            right_ticks: 9,
        }),
        &mut s,
        &mut ev,
    );
    assert_eq!(s.encoders, Some(EncoderTicks { left: -7, right: 9 }));
    let laser = LaserPacket {
        total: 2,
        first: 0,
        ranges_mm: vec![100, 200],
        ..LaserPacket::default()
    };
    t.on_packet(1.2, &ServerPacket::Laser(laser), &mut s, &mut ev);
    assert_eq!(
        s.laser.as_ref().map(|l| l.ranges_mm.clone()),
        Some(vec![100, 200])
    );
}

#[test]
fn impossible_compass_and_battery_values_are_flagged() {
    let (mut t, mut s, mut ev) = tracker(None);
    let mut sip = sip_with(0);
    t.on_sip(0.0, &sip, &mut s, &mut ev);
    assert_eq!(s.implausible, Implausible::default());
    // 2-degree compass units: 255 would be 510 degrees.
    sip.compass_raw = 255;
    sip.tail.battery_x10 = Some(65535);
    t.on_sip(0.1, &sip, &mut s, &mut ev);
    assert_eq!(s.compass_deg, 510.0, "the value is kept as sent");
    assert_eq!(s.battery_v, 6553.5);
    assert!(
        s.implausible.compass && s.implausible.battery,
        "{:?}",
        s.implausible
    );
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["implausible"]["compass"], true);
    sip.compass_raw = 179;
    sip.tail.battery_x10 = Some(128);
    t.on_sip(0.2, &sip, &mut s, &mut ev);
    assert_eq!(s.implausible, Implausible::default());
}
