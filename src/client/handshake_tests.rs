//! Step-by-step tests of the handshake against ARIA's rules and the shared captures.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use p3d_protocol::capture::{Capture, Direction, Record};
use p3d_protocol::packet::{ConfigPacket, RobotId, ServerPacket, Sip};
use p3d_protocol::{decode_all, Command};

use super::*;
use crate::client::config::{HandshakeConfig, SerialHandshake};

/// What a scripted peer does with each action: packets to send back after a delay (s).
type Peer<'a> = dyn FnMut(f64, &Action) -> Vec<(f64, ServerPacket)> + 'a;

/// Runs the handshake against a peer until it finishes or `end` seconds pass. Returns every
/// action with its time in seconds since the start.
fn drive(hs: &mut Handshake, t0: Instant, end: f64, peer: &mut Peer<'_>) -> Vec<(f64, Action)> {
    let secs = |t: Instant| t.duration_since(t0).as_secs_f64();
    let mut queue: BTreeMap<(Duration, u64), ServerPacket> = BTreeMap::new();
    let mut seq = 0u64;
    let mut log = Vec::new();
    let mut now = t0;
    loop {
        let mut drained = Vec::new();
        while let Some(a) = hs.poll_action() {
            drained.push(a);
        }
        for a in drained {
            for (delay, p) in peer(secs(now), &a) {
                let at = now.duration_since(t0) + Duration::from_secs_f64(delay);
                queue.insert((at, seq), p);
                seq += 1;
            }
            log.push((secs(now), a));
        }
        if hs.outcome().is_some() {
            return log;
        }
        let next_packet = queue.keys().next().map(|(d, _)| t0 + *d);
        let next_timeout = hs.poll_timeout();
        let next = match (next_packet, next_timeout) {
            (Some(p), Some(t)) => p.min(t),
            (Some(p), None) => p,
            (None, Some(t)) => t,
            (None, None) => return log,
        };
        if secs(next) > end {
            return log;
        }
        now = next;
        if next_packet == Some(next) {
            if let Some((_, p)) = queue.pop_first() {
                hs.on_packet(now, &p);
            }
        } else {
            hs.on_timeout(now);
        }
    }
}

fn sent(log: &[(f64, Action)]) -> Vec<(f64, Command)> {
    log.iter()
        .filter_map(|(t, a)| match a {
            Action::Send(c) => Some((*t, c.clone())),
            _ => None,
        })
        .collect()
}

fn silent(_: f64, _: &Action) -> Vec<(f64, ServerPacket)> {
    Vec::new()
}

fn mobilesim_id() -> RobotId {
    RobotId {
        name: "MobileSim".into(),
        class: "Pioneer".into(),
        subclass: "p3dx".into(),
    }
}

/// Answers like MobileSim: echoes, identification, CONFIG, nothing else.
fn mobilesim(config: bool) -> impl FnMut(f64, &Action) -> Vec<(f64, ServerPacket)> {
    move |_, a| match a {
        Action::Send(Command::Pulse) => vec![(0.03, ServerPacket::SyncEcho(0))],
        Action::Send(Command::Sync1) => vec![(0.03, ServerPacket::SyncEcho(1))],
        Action::Send(Command::Sync2) => vec![(0.03, ServerPacket::RobotId(mobilesim_id()))],
        Action::Send(Command::Config) if config => vec![(
            0.008,
            ServerPacket::Config(ConfigPacket::mobilesim("Pioneer", "p3dx", "MobileSim")),
        )],
        _ => Vec::new(),
    }
}

#[test]
fn silent_listener_matches_aria_capture() {
    let text = include_str!("../../tests/fixtures/nosrv_e_silentListener_simpleConnect.jsonl");
    let cap = Capture::parse_jsonl(text);
    let start = cap
        .records
        .iter()
        .find_map(|r| match r {
            Record::Event(e) if e.ev == "accept" => Some(e.t),
            _ => None,
        })
        .unwrap();
    let eof = cap
        .records
        .iter()
        .find_map(|r| match r {
            Record::Event(e) if e.ev == "c2s_eof" => Some(e.t - start),
            _ => None,
        })
        .unwrap();
    let recorded: Vec<(f64, Command)> = cap
        .data(Direction::C2s, None)
        .flat_map(|d| {
            let (frames, _) = decode_all(&d.bytes);
            frames
                .into_iter()
                .map(move |f| (d.t - start, Command::parse(f.as_ref())))
        })
        .collect();

    let t0 = Instant::now();
    let mut hs = Handshake::new(HandshakeConfig::default(), t0);
    let log = drive(&mut hs, t0, 60.0, &mut silent);
    let ours = sent(&log);
    assert_eq!(
        ours.iter().map(|(_, c)| c.clone()).collect::<Vec<_>>(),
        recorded.iter().map(|(_, c)| c.clone()).collect::<Vec<_>>(),
        "ARIA sends SYNC0 ×4, OPEN, SYNC0, OPEN, SYNC0"
    );
    for ((a, c), (b, _)) in ours.iter().zip(&recorded) {
        assert!((a - b).abs() < 0.015, "{c:?}: ours {a:.3} s, ARIA {b:.3} s");
    }
    let end = hs.poll_timeout();
    assert!(end.is_none());
    let Some(Err(e)) = hs.outcome() else {
        panic!("expected failure")
    };
    // ARIA closed the socket as soon as it gave up.
    let gave_up = log.last().map(|(t, _)| *t).unwrap();
    assert!(gave_up <= eof);
    let HandshakeError::NoResponse { attempts } = e else {
        panic!("{e}")
    };
    assert_eq!(attempts.len(), 1);
    let a = &attempts[0];
    assert_eq!((a.syncs, a.silent, a.dislodge_opens), (6, 6, 2));
    assert!(
        (a.elapsed.as_secs_f64() - eof).abs() < 0.015,
        "{:?} vs {eof}",
        a.elapsed
    );
    let msg = e.to_string();
    assert!(msg.contains("sent SYNC 6 times in 6.4 s"), "{msg}");
    assert!(msg.contains("OPEN twice to dislodge"), "{msg}");
    assert!(msg.contains("nothing came back"), "{msg}");
}

#[test]
fn silent_failure_time_is_aria_limit() {
    let t0 = Instant::now();
    let mut hs = Handshake::new(HandshakeConfig::default(), t0);
    drive(&mut hs, t0, 60.0, &mut silent);
    // 70 ms init gap + 6 × 1000 ms waits + 5 × 70 ms gaps.
    let Some(Err(e)) = hs.take_outcome() else {
        panic!()
    };
    assert!((e.attempts()[0].elapsed.as_secs_f64() - 6.42).abs() < 1e-6);
}

#[test]
fn mobilesim_handshake_sequence_and_timing() {
    let t0 = Instant::now();
    let mut hs = Handshake::new(HandshakeConfig::default(), t0);
    let log = drive(&mut hs, t0, 10.0, &mut mobilesim(true));
    let cmds = sent(&log);
    let names: Vec<Command> = cmds.iter().map(|(_, c)| c.clone()).collect();
    assert_eq!(
        names,
        vec![
            Command::Pulse,
            Command::Sync1,
            Command::Sync2,
            Command::Open,
            Command::Config,
            Command::BatteryInfo(1),
        ]
    );
    let t: Vec<f64> = cmds.iter().map(|(t, _)| *t).collect();
    // SYNC0 after the init gap; each SYNC 70 ms after the previous echo; OPEN 90 ms after
    // the SYNC2 reply with CONFIG right behind it; BATTERYINFO one step gap after OPEN.
    let want = [0.07, 0.17, 0.27, 0.39, 0.39, 0.46];
    for (a, b) in t.iter().zip(want) {
        assert!((a - b).abs() < 1e-9, "{t:?}");
    }
    let Some(Ok(c)) = hs.outcome() else { panic!() };
    assert!(c.simulator);
    assert!(!c.config_pending);
    assert_eq!(c.params.subclass, "p3dx");
    assert_eq!(c.config.as_ref().map(|c| c.trans_vel_max), Some(3000));
    assert_eq!(c.tries, 3);
}

#[test]
fn config_is_re_requested_then_given_up_after_one_second() {
    let t0 = Instant::now();
    let mut hs = Handshake::new(HandshakeConfig::default(), t0);
    let log = drive(&mut hs, t0, 10.0, &mut mobilesim(false));
    let cmds = sent(&log);
    let open_t = cmds.iter().find(|(_, c)| *c == Command::Open).unwrap().0;
    let configs: Vec<f64> = cmds
        .iter()
        .filter(|(_, c)| *c == Command::Config)
        .map(|(t, _)| ((t - open_t) * 1000.0).round())
        .collect();
    // Steps every 70 ms; re-request when 200 ms have passed; the last one is the
    // connect-time request ARIA makes when CONFIG is still pending.
    assert_eq!(configs, vec![0.0, 210.0, 420.0, 630.0, 840.0, 1050.0]);
    let tail: Vec<Command> = cmds.iter().rev().take(2).map(|(_, c)| c.clone()).collect();
    assert_eq!(tail, vec![Command::Config, Command::BatteryInfo(1)]);
    let Some(Ok(c)) = hs.outcome() else { panic!() };
    assert!(c.config_pending && c.config.is_none());
}

fn sip() -> ServerPacket {
    ServerPacket::Sip(Sip::default())
}

#[test]
fn robot_left_open_is_closed_then_handshake_succeeds() {
    // The robot is still open from a killed client: it sends SIPs every 100 ms until it
    // gets CLOSE, then behaves like a fresh robot.
    let t0 = Instant::now();
    let mut hs = Handshake::new(HandshakeConfig::default(), t0);
    let mut open = true;
    let mut closes = 0;
    let mut sims = mobilesim(true);
    let mut peer = |t: f64, a: &Action| {
        if open {
            if *a == Action::Send(Command::Close) {
                closes += 1;
                open = false;
                return Vec::new();
            }
            // A SIP arrives shortly after whatever we sent.
            return vec![(0.02, sip()), (0.12, sip())];
        }
        sims(t, a)
    };
    let log = drive(&mut hs, t0, 20.0, &mut peer);
    let cmds: Vec<Command> = sent(&log).into_iter().map(|(_, c)| c).collect();
    assert_eq!(cmds[0], Command::Pulse);
    assert_eq!(cmds[1], Command::Close);
    // The first SIP is answered with CLOSE; the second arrives in the 200 ms window too.
    assert_eq!(cmds[2], Command::Close);
    assert_eq!(cmds[3], Command::Pulse, "back to SYNC0");
    assert!(matches!(hs.outcome(), Some(Ok(_))));
    assert_eq!(closes, 1);
}

#[test]
fn wrong_echo_restarts_at_sync0_and_reset_packet_drains() {
    let t0 = Instant::now();
    let mut hs = Handshake::new(HandshakeConfig::default(), t0);
    let mut step = 0;
    let mut sims = mobilesim(true);
    let mut peer = |t: f64, a: &Action| {
        step += 1;
        match step {
            // SYNC0 → echo, SYNC1 → wrong echo (0): restart.
            1 => vec![(0.01, ServerPacket::SyncEcho(0))],
            2 => vec![(0.01, ServerPacket::SyncEcho(0))],
            // SYNC0 → reset packet: drained, restart.
            3 => vec![(
                0.01,
                ServerPacket::Reset {
                    id: 0xFF,
                    data: Default::default(),
                },
            )],
            _ => sims(t, a),
        }
    };
    let log = drive(&mut hs, t0, 20.0, &mut peer);
    let cmds: Vec<Command> = sent(&log).into_iter().map(|(_, c)| c).collect();
    assert_eq!(
        &cmds[..6],
        &[
            Command::Pulse,
            Command::Sync1,
            Command::Pulse,
            Command::Pulse,
            Command::Sync1,
            Command::Sync2
        ]
    );
    assert!(matches!(hs.outcome(), Some(Ok(c)) if c.tries == 6));
}

#[test]
fn gives_up_after_fifty_tries_of_nonsense() {
    let t0 = Instant::now();
    let mut hs = Handshake::new(HandshakeConfig::default(), t0);
    let mut peer = |_: f64, _: &Action| vec![(0.01, ServerPacket::SyncEcho(1))];
    let log = drive(&mut hs, t0, 600.0, &mut peer);
    assert_eq!(sent(&log).len(), 50);
    let Some(Err(HandshakeError::NoSync { attempts })) = hs.outcome() else {
        panic!("{:?}", hs.outcome())
    };
    assert_eq!(attempts[0].syncs, 50);
    assert!(hs
        .outcome()
        .unwrap()
        .as_ref()
        .unwrap_err()
        .to_string()
        .contains("never completed"));
}

fn serial(baud: u32) -> HandshakeConfig {
    HandshakeConfig {
        serial: Some(SerialHandshake::new(baud)),
        ..HandshakeConfig::default()
    }
}

#[test]
fn serial_silence_sweeps_close_then_every_baud() {
    let t0 = Instant::now();
    let mut hs = Handshake::new(serial(9600), t0);
    let log = drive(&mut hs, t0, 600.0, &mut silent);
    assert_eq!(log[0].1, Action::SendRaw(b"WMS2\r"));
    // After the second silent SYNC0: CLOSE at the five rates, 3 ms (or the bytes' time on
    // the wire) apart, then back to 9600.
    let first_sweep: Vec<&Action> = log
        .iter()
        .skip_while(|(_, a)| !matches!(a, Action::SetBaud(_)))
        .take(11)
        .map(|(_, a)| a)
        .collect();
    let mut want = Vec::new();
    for b in [9600, 38400, 115200, 19200, 57600] {
        want.push(Action::SetBaud(b));
        want.push(Action::Send(Command::Close));
    }
    want.push(Action::SetBaud(9600));
    assert_eq!(first_sweep, want.iter().collect::<Vec<_>>());
    let Some(Err(HandshakeError::NoResponse { attempts })) = hs.outcome() else {
        panic!()
    };
    let bauds: Vec<Option<u32>> = attempts.iter().map(|a| a.baud).collect();
    assert_eq!(
        bauds,
        vec![
            Some(9600),
            Some(19200),
            Some(38400),
            Some(57600),
            Some(115200)
        ]
    );
    let msg = hs.outcome().unwrap().as_ref().unwrap_err().to_string();
    assert!(
        msg.starts_with("no robot answered: at 9600 baud sent SYNC"),
        "{msg}"
    );
    assert!(msg.contains("; then at 115200 baud"), "{msg}");
    assert!(msg.contains("CLOSE at all five baud rates once"), "{msg}");
    // ARIA's 6.4 s at 9600 (plus 23 ms for the CLOSE sweep's bytes on the wire), then two
    // silent SYNC0s (2.14 s) at each other rate.
    assert_eq!(attempts[0].silent, 6);
    assert!(attempts[1..]
        .iter()
        .all(|a| a.silent == 2 && a.close_sweeps == 0));
    let total: f64 = attempts.iter().map(|a| a.elapsed.as_secs_f64()).sum();
    assert!(
        (total - (6.42 + 0.023 + 4.0 * 2.14)).abs() < 0.001,
        "{total}"
    );
}

#[test]
fn serial_sweep_finds_robot_at_another_rate() {
    let t0 = Instant::now();
    let mut hs = Handshake::new(serial(9600), t0);
    let mut rate = 9600;
    let mut sims = mobilesim(true);
    let mut peer = |t: f64, a: &Action| {
        if let Action::SetBaud(b) = a {
            rate = *b;
        }
        if rate == 38400 {
            sims(t, a)
        } else {
            Vec::new()
        }
    };
    let log = drive(&mut hs, t0, 600.0, &mut peer);
    let Some(Ok(c)) = hs.outcome() else {
        panic!("{:?}", hs.outcome())
    };
    // MobileSim's CONFIG says AUTOBAUD 2 but 38400 is not faster than the p3dx file's
    // SwitchToBaudRate, so no HOSTBAUD.
    assert_eq!(c.baud, Some(38400));
    assert!(!sent(&log)
        .iter()
        .any(|(_, c)| matches!(c, Command::HostBaud(_))));
}

#[test]
fn hostbaud_switch_is_kept_when_the_robot_answers_and_reverted_when_not() {
    for answers in [true, false] {
        let t0 = Instant::now();
        let mut hs = Handshake::new(serial(9600), t0);
        let mut rate = 9600;
        let mut sims = mobilesim(true);
        let mut peer = |t: f64, a: &Action| {
            if let Action::SetBaud(b) = a {
                rate = *b;
            }
            if rate == 38400 {
                if answers && *a == Action::Send(Command::Pulse) {
                    return vec![(0.05, sip())];
                }
                return Vec::new();
            }
            sims(t, a)
        };
        let log = drive(&mut hs, t0, 600.0, &mut peer);
        let after: Vec<Action> = log
            .iter()
            .skip_while(|(_, a)| *a != Action::Send(Command::HostBaud(2)))
            .map(|(_, a)| a.clone())
            .collect();
        let Some(Ok(c)) = hs.outcome() else { panic!() };
        if answers {
            assert_eq!(
                after,
                vec![
                    Action::Send(Command::HostBaud(2)),
                    Action::SetBaud(38400),
                    Action::Send(Command::Pulse),
                    Action::Send(Command::BatteryInfo(1)),
                ]
            );
            assert_eq!(c.baud, Some(38400));
        } else {
            // PULSE every 100 ms for 900 ms, then back to 9600.
            let pulses = after
                .iter()
                .filter(|a| **a == Action::Send(Command::Pulse))
                .count();
            assert_eq!(pulses, 9);
            assert!(after.contains(&Action::SetBaud(9600)));
            assert_eq!(c.baud, Some(9600));
        }
    }
}

#[test]
fn switch_baud_zero_never_switches() {
    let t0 = Instant::now();
    let mut cfg = serial(9600);
    cfg.switch_baud = Some(0);
    let mut hs = Handshake::new(cfg, t0);
    let log = drive(&mut hs, t0, 60.0, &mut mobilesim(true));
    assert!(!log
        .iter()
        .any(|(_, a)| matches!(a, Action::Send(Command::HostBaud(_)))));
    assert!(matches!(hs.outcome(), Some(Ok(c)) if c.baud == Some(9600)));
}

#[test]
fn robot_answering_the_close_sweep_is_followed_to_its_rate() {
    // A robot at 38400 in its SYNC state takes the sweep's CLOSE (#2) for SYNC2 and answers
    // with its identification: the client moves to 38400 at once instead of waiting out
    // the 9600 attempt.
    let t0 = Instant::now();
    let mut hs = Handshake::new(serial(9600), t0);
    let mut rate = 9600;
    let mut sims = mobilesim(true);
    let mut peer = |t: f64, a: &Action| {
        if let Action::SetBaud(b) = a {
            rate = *b;
        }
        if rate != 38400 {
            return Vec::new();
        }
        match a {
            Action::Send(Command::Close) => vec![(0.001, ServerPacket::RobotId(mobilesim_id()))],
            _ => sims(t, a),
        }
    };
    let log = drive(&mut hs, t0, 60.0, &mut peer);
    let Some(Ok(c)) = hs.outcome() else {
        panic!("{:?}", hs.outcome())
    };
    assert_eq!(c.baud, Some(38400));
    let end = log.last().map(|(t, _)| *t).unwrap();
    assert!(end < 3.0, "connected after {end} s");
}
