//! The real ARIA ↔ AMRISim captures decode exactly: counts, poses, CONFIG fields, at every
//! chunk size, and with one corrupted byte anywhere.

use std::collections::BTreeMap;

use p3d_protocol::capture::{Capture, Direction};
use p3d_protocol::odometry::Odometry;
use p3d_protocol::packet::{ConfigPacket, ServerPacket};
use p3d_protocol::params::RobotParams;
use p3d_protocol::{decode_all, Command, Frame, FrameDecoder};

const CAPTURES: [&str; 6] = [
    "amrisim_a_simpleConnect",
    "amrisim_b3_simpleMotionCommands",
    "amrisim_b_driveSonar",
    "amrisim_c_configEncoder",
    "amrisim_d_testMobileSim_simstat_setpose_config",
    "nosrv_e_silentListener_simpleConnect",
];

fn fixture(name: &str) -> String {
    let path = format!("{}/../tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn capture(name: &str) -> Capture {
    let cap = Capture::parse_jsonl(&fixture(&format!("{name}.jsonl")));
    assert!(cap.bad_lines.is_empty(), "{name}: {:?}", cap.bad_lines);
    cap
}

fn counts(frames: &[Frame]) -> BTreeMap<u8, usize> {
    let mut m = BTreeMap::new();
    for f in frames {
        *m.entry(f.id).or_default() += 1;
    }
    m
}

#[test]
fn every_capture_decodes_without_a_bad_checksum() {
    for name in CAPTURES {
        let cap = capture(name);
        for dir in [Direction::C2s, Direction::S2c] {
            let (frames, stats) = decode_all(&cap.stream(dir, None));
            assert_eq!(stats.bad_checksum, 0, "{name} {dir:?}");
            assert_eq!(stats.bytes_skipped, 0, "{name} {dir:?}");
            for f in &frames {
                match dir {
                    Direction::S2c => {
                        ServerPacket::parse(f.as_ref()).unwrap_or_else(|e| panic!("{name}: {e}"));
                    }
                    Direction::C2s => {
                        // Every command ARIA sent has a typed form, except the bare CONFIG
                        // of testMobileSim.
                        let c = Command::parse(f.as_ref());
                        if let Command::Other { id, .. } = c {
                            assert_eq!(id, 18, "{name}: untyped {c:?}");
                        }
                        assert_eq!(c.to_bytes().unwrap(), f.to_bytes().unwrap());
                    }
                }
            }
        }
    }
}

#[test]
fn expected_packet_counts() {
    let expect = |name: &str, dir, pairs: &[(u8, usize)]| {
        let (frames, _) = decode_all(&capture(name).stream(dir, None));
        let want: BTreeMap<u8, usize> = pairs.iter().copied().collect();
        assert_eq!(counts(&frames), want, "{name} {dir:?}");
    };
    use Direction::*;
    expect(
        "amrisim_a_simpleConnect",
        S2c,
        &[(0, 1), (1, 1), (2, 1), (0x20, 1), (0x32, 32)],
    );
    expect(
        "amrisim_a_simpleConnect",
        C2s,
        &[
            (0, 7),
            (1, 2),
            (2, 2),
            (4, 2),
            (5, 2),
            (6, 1),
            (10, 1),
            (18, 1),
            (23, 2),
            (62, 1),
        ],
    );
    expect(
        "amrisim_b_driveSonar",
        S2c,
        &[(0, 1), (1, 1), (2, 1), (0x20, 1), (0x32, 153)],
    );
    expect(
        "amrisim_b3_simpleMotionCommands",
        S2c,
        &[(0, 1), (1, 1), (2, 1), (0x20, 1), (0x32, 301)],
    );
    expect(
        "amrisim_c_configEncoder",
        S2c,
        &[(0, 1), (1, 1), (2, 1), (0x20, 2), (0x32, 65)],
    );
    expect(
        "amrisim_d_testMobileSim_simstat_setpose_config",
        S2c,
        &[(0, 1), (1, 1), (2, 1), (0x20, 2), (0x32, 75), (0x62, 1)],
    );
    expect(
        "nosrv_e_silentListener_simpleConnect",
        C2s,
        &[(0, 6), (1, 2)],
    );
    expect("nosrv_e_silentListener_simpleConnect", S2c, &[]);
}

/// ARIA printed `pose=(1263,398,19.9)` at the end of driveSonar; our integrator, fed the
/// same SIPs with the parameters for the subclass SYNC2 announced, must agree.
#[test]
fn drive_sonar_final_pose_equals_arias() {
    let (frames, _) = decode_all(&capture("amrisim_b_driveSonar").stream(Direction::S2c, None));
    let mut odo = None;
    for f in &frames {
        match ServerPacket::parse(f.as_ref()).unwrap() {
            ServerPacket::RobotId(id) => {
                assert_eq!(id.subclass, "p3dx");
                odo = Some(Odometry::new(
                    RobotParams::for_subclass(&id.subclass).conversions(),
                ));
            }
            ServerPacket::Sip(s) => {
                odo.as_mut().unwrap().on_sip(s.x_raw, s.y_raw, s.th_raw);
            }
            _ => {}
        }
    }
    let p = odo.unwrap().pose();
    assert!((p.x_mm - 1263.0).abs() < 1.0, "{p:?}");
    assert!((p.y_mm - 398.0).abs() < 1.0, "{p:?}");
    // ARIA prints one decimal: 19.9, which the file's AngleConvFactor gives (2π/4096 would
    // give 19.95 and print 20.0 or 19.9 depending on rounding; check the exact value).
    assert!((p.th_deg - 19.9).abs() < 0.1, "{p:?}");
    assert_eq!(format!("{:.1}", p.th_deg), "19.9");
}

/// Every intermediate pose ARIA logged once a second lies on our trajectory.
#[test]
fn drive_sonar_logged_poses_are_on_our_trajectory() {
    let (frames, _) = decode_all(&capture("amrisim_b_driveSonar").stream(Direction::S2c, None));
    let mut odo = Odometry::new(RobotParams::p3dx().conversions());
    let mut track = Vec::new();
    for f in &frames {
        if let Ok(ServerPacket::Sip(s)) = ServerPacket::parse(f.as_ref()) {
            odo.on_sip(s.x_raw, s.y_raw, s.th_raw);
            track.push(odo.pose());
        }
    }
    let log = fixture("amrisim_b_driveSonar.client.log");
    let mut checked = 0;
    for line in log.lines().filter(|l| l.contains("pose=(")) {
        let inner = line
            .split("pose=(")
            .nth(1)
            .unwrap()
            .split(')')
            .next()
            .unwrap();
        let v: Vec<f64> = inner.split(',').map(|x| x.parse().unwrap()).collect();
        let hit = track.iter().any(|p| {
            (p.x_mm.round() - v[0]).abs() <= 1.0
                && (p.y_mm.round() - v[1]).abs() <= 1.0
                && (p.th_deg - v[2]).abs() <= 0.1
        });
        assert!(hit, "ARIA's {v:?} is not on our trajectory");
        checked += 1;
    }
    assert_eq!(checked, 17);
}

/// The CONFIG packet decoded from configEncoder matches what ARIA printed field by field.
#[test]
fn config_fields_equal_arias_log() {
    let (frames, _) = decode_all(&capture("amrisim_c_configEncoder").stream(Direction::S2c, None));
    let configs: Vec<ConfigPacket> = frames
        .iter()
        .filter_map(|f| match ServerPacket::parse(f.as_ref()) {
            Ok(ServerPacket::Config(c)) => Some(c),
            _ => None,
        })
        .collect();
    assert_eq!(configs.len(), 2);
    assert_eq!(configs[0], configs[1]);
    let c = &configs[0];

    let log = fixture("amrisim_c_configEncoder.client.log");
    // ARIA prints "Key value Key value …" lines; collect them.
    let mut printed: BTreeMap<String, String> = BTreeMap::new();
    for line in log.lines() {
        let toks: Vec<&str> = line.split_whitespace().collect();
        for pair in toks.chunks(2) {
            if let [k, v] = pair {
                printed.entry((*k).to_string()).or_insert((*v).to_string());
            }
        }
    }
    assert!(log.contains("Robot is type 'Pioneer' subtype 'p3dx'"));
    assert!(log.contains(&format!(
        "serial number '{}' name '{}'",
        c.serial_number, c.name
    )));
    assert!(log.contains(&format!("firmware version '{}'", c.version)));
    assert!(log.contains(&format!(
        "firmware bootloader version '{}'",
        c.bootloader_version
    )));
    let b = |v: u16| if v != 0 { "true" } else { "false" };
    let ours: Vec<(&str, String)> = vec![
        ("TransVelTop", c.trans_vel_top.to_string()),
        ("TransAccelTop", c.trans_acc_top.to_string()),
        ("RotVelTop", c.rot_vel_top.to_string()),
        ("RotAccelTop", c.rot_acc_top.to_string()),
        ("PWMMax", c.pwm_max.to_string()),
        ("TransVelMax", c.trans_vel_max.to_string()),
        ("TransAccel", c.trans_accel.to_string()),
        ("TransDecel", c.trans_decel.to_string()),
        ("RotVelMax", c.rot_vel_max.to_string()),
        ("RotAccel", c.rot_accel.to_string()),
        ("RotDecel", c.rot_decel.to_string()),
        ("Gripper", b(c.gripper).into()),
        ("FrontSonar", b(c.front_sonar).into()),
        ("RearSonar", b(c.rear_sonar.into()).into()),
        ("Charger", c.charger.to_string()),
        ("GyroType", c.has_gyro.to_string()),
        ("FrontBumps", c.front_bumps.to_string()),
        ("RearBumps", c.rear_bumps.to_string()),
        ("SipCycle", c.sip_cycle_ms.to_string()),
        ("SonarCycle", c.sonar_cycle_ms.to_string()),
        ("HostBaud", c.host_baud.to_string()),
        ("Aux1Baud", c.aux1_baud.to_string()),
        ("StallVal", c.stall_val.to_string()),
        ("StallCount", c.stall_count.to_string()),
        ("RevCount", c.rev_count.to_string()),
        ("Watchdog", c.watchdog_ms.to_string()),
        ("GyroRateLimit", c.gyro_rate_limit.to_string()),
        ("JoyVel", c.joy_vel.to_string()),
        ("JoyRVel", c.joy_rvel.to_string()),
        ("DriftFactor", c.drift_factor.to_string()),
        ("KinematicsDelay", c.kinematics_delay_ms.to_string()),
        ("TicksMM", c.ticks_mm.to_string()),
        ("GyroCW", c.gyro_cw.to_string()),
        ("GyroCCW", c.gyro_ccw.to_string()),
        ("LowBattery", c.low_battery_dv.to_string()),
        ("ShutdownVoltage", c.shutdown_volts_dv.to_string()),
        (
            "PowerbotChargeThreshold",
            c.powerbot_charge_threshold.to_string(),
        ),
        ("LowStateOfCharge", c.soc_low.to_string()),
        ("ShutdownStateOfCharge", c.soc_shutdown.to_string()),
        ("HighTempShutdown", c.high_temp_shutdown_c.to_string()),
        ("configFlags", format!("0x{:08x}", c.config_flags)),
    ];
    for (key, value) in ours {
        assert_eq!(printed.get(key), Some(&value), "{key}");
    }
    // "ResetBaud true" is ARIA's name for AUTOBAUD == 2; "NormalMotorPackets false" for P2MPACS 0.
    assert_eq!(c.autobaud, 2);
    assert_eq!(printed.get("ResetBaud").map(String::as_str), Some("true"));
    assert_eq!(c.p2mpacs, 0);
    assert_eq!(
        (c.rot_kp, c.rot_kv, c.rot_ki, c.trans_kp, c.trans_kv, c.trans_ki),
        (0, 0, 0, 0, 0, 0)
    );
    assert_eq!(
        (c.aux2_baud, c.aux3_baud, c.pdb_port, c.power_bits),
        (0, 0, 0, 0)
    );
    assert!(log.contains("Trans kp 0 kv 0 ki 0") && log.contains("Rot kp 0 kv 0 ki 0"));
    assert!(log.contains("PDBPort setting 0 BatteryType 0"));
    assert!(log.contains("Aux2Baud setting 0 Aux3Baud setting 0"));
    assert!(log.contains("PowerBits 00000000 00000000"));
    assert_eq!(c.fields_present, 57);
}

/// Feeding a stream in chunks of every size from 1 to 64 yields the same frames.
#[test]
fn every_chunk_size_gives_the_same_frames() {
    for name in CAPTURES {
        let cap = capture(name);
        for dir in [Direction::C2s, Direction::S2c] {
            let stream = cap.stream(dir, None);
            let (expected, _) = decode_all(&stream);
            for chunk in 1..=64 {
                let mut d = FrameDecoder::new();
                let mut got = Vec::new();
                for piece in stream.chunks(chunk) {
                    d.push(piece);
                    while let Some(f) = d.next_frame() {
                        got.push(f.to_owned());
                    }
                }
                assert_eq!(got, expected, "{name} {dir:?} chunk {chunk}");
                assert_eq!(d.stats().bytes_skipped, 0);
            }
        }
    }
}

/// One corrupted byte at any offset loses only the frame it touched; every later frame is
/// decoded again right after.
#[test]
fn one_corrupt_byte_loses_only_its_frame() {
    for name in CAPTURES {
        let cap = capture(name);
        for dir in [Direction::C2s, Direction::S2c] {
            let stream = cap.stream(dir, None);
            let (frames, _) = decode_all(&stream);
            // Byte ranges of the frames.
            let mut spans = Vec::new();
            let mut at = 0;
            for f in &frames {
                let len = f.payload.len() + 6;
                spans.push(at..at + len);
                at += len;
            }
            assert_eq!(at, stream.len());
            for (k, span) in spans.iter().enumerate() {
                // Frames are independent, so decode a window: the frame before, the hit
                // frame and enough after it to cover the longest possible bogus COUNT.
                let start = if k > 0 { spans[k - 1].start } else { 0 };
                let end_frame = spans
                    .iter()
                    .position(|s| s.start >= span.end + 600)
                    .unwrap_or(spans.len());
                let end = spans.get(end_frame).map_or(stream.len(), |s| s.start);
                let expected: Vec<&Frame> = frames[k.saturating_sub(1)..end_frame]
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| k.saturating_sub(1) + j != k)
                    .map(|(_, f)| f)
                    .collect();
                for off in span.clone() {
                    let mut window = stream[start..end].to_vec();
                    window[off - start] ^= 0xFF;
                    let (got, stats) = decode_all(&window);
                    let got: Vec<&Frame> = got.iter().collect();
                    assert_eq!(got, expected, "{name} {dir:?} frame {k} offset {off}");
                    assert!(stats.bad_checksum + stats.bytes_skipped > 0);
                }
            }
        }
    }
}

/// The same, on whole streams, for a spread of offsets: no window effects hide a problem.
#[test]
fn corrupt_byte_in_whole_stream() {
    let cap = capture("amrisim_b_driveSonar");
    let stream = cap.stream(Direction::S2c, None);
    let (frames, _) = decode_all(&stream);
    let mut ends = Vec::new();
    let mut at = 0;
    for f in &frames {
        at += f.payload.len() + 6;
        ends.push(at);
    }
    for off in (0..stream.len()).step_by(131) {
        let mut s = stream.clone();
        s[off] = s[off].wrapping_add(1);
        let (got, _) = decode_all(&s);
        let k = ends.iter().position(|e| off < *e).unwrap();
        let mut expected = frames.clone();
        expected.remove(k);
        assert_eq!(got, expected, "offset {off}");
    }
}
