//! Session behaviour through the core: bytes in, packets out.

use crate::config::SimConfig;
use crate::core::SimCore;
use crate::session::SessionKind;
use crate::world::{bundled, MapFile, World};
use p3d_protocol::packet::ServerPacket;
use p3d_protocol::{decode_all, Command};

fn world() -> World {
    World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap())
}

fn core(kind: SessionKind) -> (SimCore, usize) {
    let mut c = SimCore::new(SimConfig::default(), world());
    let r = c.add_robot(kind, false);
    c.attach(r).unwrap();
    (c, r)
}

fn send(c: &mut SimCore, r: usize, cmds: &[Command]) {
    for cmd in cmds {
        c.feed(r, &cmd.to_bytes().unwrap());
    }
}

fn packets(c: &mut SimCore, r: usize) -> Vec<ServerPacket> {
    let (frames, stats) = decode_all(&c.take_output(r));
    assert_eq!(stats.bad_checksum, 0);
    frames
        .iter()
        .map(|f| ServerPacket::parse(f.as_ref()).unwrap())
        .collect()
}

fn run(c: &mut SimCore, seconds: f64) {
    for _ in 0..(seconds / c.config().step).round() as usize {
        c.step();
    }
}

fn handshake(c: &mut SimCore, r: usize) {
    send(c, r, &[Command::Pulse, Command::Sync1, Command::Sync2]);
    let p = packets(c, r);
    assert_eq!(p.len(), 3, "{p:?}");
    send(c, r, &[Command::Open]);
}

fn sips(p: &[ServerPacket]) -> usize {
    p.iter()
        .filter(|p| matches!(p, ServerPacket::Sip(_)))
        .count()
}

#[test]
fn handshake_as_mobilesim() {
    let (mut c, r) = core(SessionKind::MobileSim);
    send(&mut c, r, &[Command::Pulse]);
    assert_eq!(packets(&mut c, r), vec![ServerPacket::SyncEcho(0)]);
    send(&mut c, r, &[Command::Sync1]);
    assert_eq!(packets(&mut c, r), vec![ServerPacket::SyncEcho(1)]);
    send(&mut c, r, &[Command::Sync2]);
    let ServerPacket::RobotId(id) = &packets(&mut c, r)[0] else {
        panic!()
    };
    assert_eq!(
        (id.name.as_str(), id.class.as_str(), id.subclass.as_str()),
        ("MobileSim", "Pioneer", "p3dx")
    );
    // Byte for byte MobileSim's reply (protocol.md §1.9).
    let mut c2 = core(SessionKind::MobileSim);
    send(
        &mut c2.0,
        c2.1,
        &[Command::Pulse, Command::Sync1, Command::Sync2],
    );
    let out = c2.0.take_output(c2.1);
    assert!(out.ends_with(&[0x70, 0x33, 0x64, 0x78, 0x00, 0x93, 0x45]));
}

#[test]
fn out_of_sequence_sync_is_adopted() {
    let (mut c, r) = core(SessionKind::MobileSim);
    send(&mut c, r, &[Command::Sync1]);
    assert_eq!(packets(&mut c, r), vec![ServerPacket::SyncEcho(1)]);
    send(&mut c, r, &[Command::Sync2]);
    assert!(matches!(packets(&mut c, r)[0], ServerPacket::RobotId(_)));
}

#[test]
fn no_sip_before_open_then_one_every_cycle() {
    let (mut c, r) = core(SessionKind::MobileSim);
    send(&mut c, r, &[Command::Pulse, Command::Sync1, Command::Sync2]);
    let _ = packets(&mut c, r);
    run(&mut c, 1.0);
    assert_eq!(sips(&packets(&mut c, r)), 0);
    send(&mut c, r, &[Command::Open]);
    run(&mut c, 1.0);
    assert_eq!(sips(&packets(&mut c, r)), 10);
    let mut last = None;
    for _ in 0..3 {
        run(&mut c, 0.1);
        let p = packets(&mut c, r);
        assert_eq!(sips(&p), 1);
        last = p.into_iter().find_map(|p| match p {
            ServerPacket::Sip(s) => Some(s),
            _ => None,
        });
    }
    let s = last.unwrap();
    assert!(
        s.motors_enabled(),
        "MobileSim's first session starts enabled"
    );
    assert!(s.sonar_enabled());
    // The full MobileSim tail through STATE_OF_CHARGE.
    assert!(s.tail.state_of_charge.is_some() && s.tail.uc_time_us.is_none());
    assert_eq!(s.tail.temperature_c, Some(-127));
}

#[test]
fn config_reply_and_batteryinfo_is_not_exit() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    send(&mut c, r, &[Command::Config, Command::BatteryInfo(1)]);
    let p = packets(&mut c, r);
    let ServerPacket::Config(cfg) = &p[0] else {
        panic!("{p:?}")
    };
    assert_eq!(cfg.serial_number, "SIM");
    assert_eq!(cfg.name, "MobileSim");
    assert_eq!((cfg.front_bumps, cfg.rear_bumps), (5, 5));
    assert_eq!(cfg.watchdog_ms, 2000);
    assert_eq!(c.exit_requested(), None);
    assert!(c.closing(r).is_none());
}

#[test]
fn close_ends_a_tcp_session_and_returns_a_serial_one_to_sync() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    send(&mut c, r, &[Command::Close]);
    assert_eq!(c.closing(r), Some("client sent CLOSE"));

    let (mut c, r) = core(SessionKind::Firmware);
    handshake(&mut c, r);
    run(&mut c, 0.5);
    assert!(sips(&packets(&mut c, r)) > 0);
    send(&mut c, r, &[Command::Close]);
    run(&mut c, 0.5);
    assert_eq!(sips(&packets(&mut c, r)), 0);
    assert!(c.closing(r).is_none());
    // A new handshake works on the same line.
    handshake(&mut c, r);
    run(&mut c, 0.3);
    assert_eq!(sips(&packets(&mut c, r)), 3);
}

#[test]
fn firmware_starts_with_motors_off_and_stays_open_when_the_client_vanishes() {
    let (mut c, r) = core(SessionKind::Firmware);
    handshake(&mut c, r);
    run(&mut c, 0.2);
    let p = packets(&mut c, r);
    let s = p
        .iter()
        .find_map(|p| match p {
            ServerPacket::Sip(s) => Some(s),
            _ => None,
        })
        .unwrap();
    assert!(!s.motors_enabled());
    c.detach(r);
    run(&mut c, 1.0);
    assert!(c.sending(r), "a vanished client leaves the robot open");
    assert!(sips(&packets(&mut c, r)) >= 9);
    // A new client gets SIPs during its handshake, as after a crash; CLOSE resets it.
    c.attach(r).unwrap();
    send(&mut c, r, &[Command::Close]);
    assert!(!c.sending(r));
}

#[test]
fn watchdog_stops_the_robot_and_motion_resumes() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    send(&mut c, r, &[Command::Enable(true), Command::Vel(300)]);
    run(&mut c, 1.5);
    assert!(c.robot(r).unwrap().drive.velocities().0 > 250.0);
    // Silence: after 2 s the robot stops.
    run(&mut c, 3.5);
    assert_eq!(c.robot(r).unwrap().drive.velocities().0, 0.0);
    assert_eq!(c.session_stats(r).unwrap().watchdog_trips, 1);
    // Any packet revives it toward the last commanded speed.
    send(&mut c, r, &[Command::Pulse]);
    run(&mut c, 1.5);
    assert!(c.robot(r).unwrap().drive.velocities().0 > 250.0);
}

#[test]
fn watchdog_trips_at_the_first_step_past_its_time() {
    // At the step the silence first exceeds the watchdog time, not at the next SIP: most
    // steps send none, and a session's cycle with nothing to do is skipped.
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    send(&mut c, r, &[Command::Enable(true), Command::Vel(300)]);
    // The last packet a few steps off the SIPs' cycle (a trip put off to the next SIP
    // would then come late).
    for _ in 0..3 {
        c.step();
    }
    send(&mut c, r, &[Command::Pulse]);
    let (sent, watchdog) = (c.time(), c.config().watchdog);
    let step = c.config().step;
    let mut tripped_at = None;
    for _ in 0..((watchdog + 1.0) / step).round() as usize {
        c.step();
        if tripped_at.is_none() && c.session_stats(r).unwrap().watchdog_trips == 1 {
            tripped_at = Some(c.time());
        }
    }
    let t = tripped_at.expect("the watchdog tripped");
    assert!(t - sent > watchdog, "tripped after {} s", t - sent);
    assert!(
        t - sent <= watchdog + step * 1.01,
        "tripped {} s after the watchdog time",
        t - sent - watchdog
    );
}

#[test]
fn stuck_handshakes_and_eleventh_sync_are_dropped() {
    let (mut c, r) = core(SessionKind::MobileSim);
    send(&mut c, r, &[Command::Pulse]);
    run(&mut c, 10.5);
    assert_eq!(c.closing(r), Some("handshake timed out"));

    let (mut c, r) = core(SessionKind::MobileSim);
    for _ in 0..10 {
        send(&mut c, r, &[Command::Pulse]);
    }
    assert!(c.closing(r).is_none());
    send(&mut c, r, &[Command::Pulse]);
    assert_eq!(c.closing(r), Some("handshake did not complete"));
}

#[test]
fn encoder_io_simstat_follow_their_requests() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    run(&mut c, 0.05);
    let _ = packets(&mut c, r);
    send(
        &mut c,
        r,
        &[
            Command::Encoder(2),
            Command::IoRequest(1),
            Command::SimStat(2),
        ],
    );
    run(&mut c, 0.3);
    let p = packets(&mut c, r);
    let ids: Vec<u8> = p.iter().map(ServerPacket::id).collect();
    // SIMSTAT before each SIP, ENCODER after each, one IO packet.
    assert_eq!(
        ids,
        vec![0x62, 0x32, 0x90, 0xF0, 0x62, 0x32, 0x90, 0x62, 0x32, 0x90]
    );
    send(&mut c, r, &[Command::Encoder(0), Command::SimStat(1)]);
    assert!(matches!(packets(&mut c, r)[..], [ServerPacket::SimStat(_)]));
    send(&mut c, r, &[Command::SimStat(0)]);
    run(&mut c, 0.2);
    assert_eq!(
        packets(&mut c, r)
            .iter()
            .map(ServerPacket::id)
            .collect::<Vec<_>>(),
        vec![0x32, 0x32]
    );
}

#[test]
fn aria_simulated_laser_sequence_starts_the_laser() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    // What ARIA's ArSimulatedLaser sends: 36 start, 37 end, 38 increment, then 35 = 2.
    send(
        &mut c,
        r,
        &[
            Command::GripperVal(-90),
            Command::GripperPacRequest(90),
            Command::GyroCalCw(100),
            Command::AdSel(2),
        ],
    );
    run(&mut c, 0.05);
    let p = packets(&mut c, r);
    assert_eq!(sips(&p), 1);
    let laser: Vec<_> = p
        .iter()
        .filter_map(|p| match p {
            ServerPacket::LaserExt(l) => Some(l),
            _ => None,
        })
        .collect();
    assert_eq!(laser.len(), 6);
    assert_eq!(laser.iter().map(|l| l.readings.len()).sum::<usize>(), 181);
    // The laser packets follow the SIP.
    let first_laser = p.iter().position(|p| p.id() == 0x61).unwrap();
    assert_eq!(p[first_laser - 1].id(), 0x32);
}

#[test]
fn garbage_and_bad_checksums_are_ignored() {
    let (mut c, r) = core(SessionKind::MobileSim);
    c.feed(r, b"WMS2\r\xFA\xFB\x03\x00\x00\x01garbage");
    c.feed(r, &Command::Pulse.to_bytes().unwrap());
    assert_eq!(packets(&mut c, r), vec![ServerPacket::SyncEcho(0)]);
    let st = c.decoder_stats(r).unwrap();
    assert_eq!(st.bad_checksum, 1);
    assert!(st.bytes_skipped > 5);
}

#[test]
fn flooding_client_is_dropped() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    let pulse = Command::Pulse.to_bytes().unwrap();
    let flood: Vec<u8> = pulse
        .iter()
        .copied()
        .cycle()
        .take(pulse.len() * 2500)
        .collect();
    c.feed(r, &flood);
    assert_eq!(c.closing(r), Some("client flooded commands"));
}

#[test]
fn sim_set_pose_and_reset() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    send(
        &mut c,
        r,
        &[
            Command::SimSetPose {
                x: 1000,
                y: -500,
                th: 45,
            },
            Command::SimStat(1),
        ],
    );
    let p = packets(&mut c, r);
    let ServerPacket::SimStat(s) = p.last().unwrap() else {
        panic!()
    };
    assert_eq!((s.true_x_mm, s.true_y_mm, s.true_th_deg), (1000, -500, 45));
    send(&mut c, r, &[Command::SimReset, Command::SimStat(1)]);
    let p = packets(&mut c, r);
    let ServerPacket::SimStat(s) = p.last().unwrap() else {
        panic!()
    };
    assert_eq!((s.true_x_mm, s.true_y_mm), (0, 0));
}

#[test]
fn sim_exit_and_siminfo() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    send(
        &mut c,
        r,
        &[Command::SimCtrl(p3d_protocol::SimCtrl::RequestSimInfo)],
    );
    let p = packets(&mut c, r);
    assert!(matches!(&p[0], ServerPacket::SimInfo(i) if i.devices.len() == 2));
    send(&mut c, r, &[Command::SimExit(3)]);
    assert_eq!(c.exit_requested(), Some(3));
}

#[test]
fn vel2_and_dhead_move_as_commanded() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    send(&mut c, r, &[Command::Vel2 { left: -5, right: 5 }]);
    run(&mut c, 2.0);
    let (v, w) = c.robot(r).unwrap().drive.velocities();
    // ±100 mm/s wheels: no translation, rotation deg(100 × 0.0056) = 32°/s, capped by SETRV 150.
    assert!(v.abs() < 1e-9);
    assert!((w - 32.09).abs() < 0.1, "{w}");
    send(&mut c, r, &[Command::RVel(0), Command::DHead(-90)]);
    let th0 = c.robot(r).unwrap().odo.th.to_degrees();
    run(&mut c, 4.0);
    let th1 = c.robot(r).unwrap().odo.th.to_degrees();
    let turned = p3d_protocol::units::fix_angle_deg(th1 - th0);
    assert!((turned + 90.0).abs() < 10.0, "{th0} -> {th1}");
}

#[test]
fn reset_stops_and_announces() {
    let (mut c, r) = core(SessionKind::Firmware);
    handshake(&mut c, r);
    send(&mut c, r, &[Command::Enable(true), Command::Vel(300)]);
    run(&mut c, 1.0);
    let _ = packets(&mut c, r);
    send(&mut c, r, &[Command::Reset]);
    let p = packets(&mut c, r);
    assert!(
        matches!(p.last(), Some(ServerPacket::Reset { id: 0xFF, .. })),
        "{p:?}"
    );
    run(&mut c, 0.5);
    assert_eq!(sips(&packets(&mut c, r)), 0);
    assert!(!c.robot(r).unwrap().drive.motors_enabled());
}

#[test]
fn sim_ctrl_loads_a_map_off_the_clock_and_reports_it() {
    let (mut c, r) = core(SessionKind::MobileSim);
    handshake(&mut c, r);
    let dir = std::env::temp_dir().join(format!("p3d-simctrl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tiny.map");
    std::fs::write(
        &path,
        "2D-Map\nCairn: RobotHome 500 700 90 \"\" ICON \"Home\"\nLINES\n0 0 2000 0\n2000 0 2000 2000\n",
    )
    .unwrap();
    let p = path.to_string_lossy().to_string();
    let load = |c: &mut SimCore, p: &str| {
        send(
            c,
            r,
            &[Command::SimCtrl(p3d_protocol::SimCtrl::LoadMap {
                path: p.into(),
            })],
        )
    };
    load(&mut c, &p);
    // The request waits for the loader; meanwhile the robot runs on the old map.
    let old = c.world().segments().len();
    run(&mut c, 1.0);
    assert_eq!(c.world().segments().len(), old);
    assert!(
        sips(&packets(&mut c, r)) >= 9,
        "SIPs keep coming while the map loads"
    );
    // A second request while one is loading is refused at once.
    load(&mut c, &p);
    let out = packets(&mut c, r);
    assert!(
        matches!(&out[0], ServerPacket::SimMapChanged(m) if m.loaded == 0),
        "{out:?}"
    );
    let reqs = c.take_map_requests();
    assert_eq!(reqs.len(), 1);
    let req = reqs.into_iter().next().unwrap();
    assert_eq!(
        (req.requester, req.path.as_str(), req.master),
        (r, p.as_str(), false)
    );
    let world = crate::maps::load_requested(&req.path, std::slice::from_ref(&dir));
    c.finish_map_load(req, world);
    let out = packets(&mut c, r);
    let ServerPacket::SimMapChanged(m) = &out[0] else {
        panic!("{out:?}")
    };
    assert_eq!((m.user, m.loaded, m.filename.as_str()), (0, 1, p.as_str()));
    assert_eq!(c.world().segments().len(), 2);
    let pose = c.robot(r).unwrap().true_pose;
    assert_eq!((pose.translation.x, pose.translation.y), (500.0, 700.0));
    // A file outside the allowed folders: reported as not loaded, world unchanged.
    load(&mut c, "/etc/passwd");
    let req = c.take_map_requests().pop().unwrap();
    let refused = crate::maps::load_requested(&req.path, std::slice::from_ref(&dir));
    assert!(refused.is_err());
    c.finish_map_load(req, refused);
    let out = packets(&mut c, r);
    assert!(matches!(&out[0], ServerPacket::SimMapChanged(m) if m.loaded == 0));
    assert_eq!(c.world().segments().len(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}
