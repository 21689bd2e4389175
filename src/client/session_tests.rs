//! The whole sans-IO client against a scripted robot speaking bytes.

use std::time::{Duration, Instant};

use bytes::BytesMut;
use p3d_protocol::packet::{ConfigPacket, RobotId, ServerPacket, Sip, SipTail, SonarReading};
use p3d_protocol::{decode_all, Command};

use super::*;

fn bytes_of(p: &ServerPacket) -> Vec<u8> {
    let mut b = BytesMut::new();
    p.encode(&mut b).unwrap();
    b.to_vec()
}

fn sip(x: u16) -> ServerPacket {
    let mut s = Sip {
        x_raw: x,
        flags: 0x1F,
        battery_dv: 130,
        tail: SipTail::mobilesim(130, 0xFF, 0),
        ..Sip::default()
    };
    s.sonar.push(SonarReading {
        number: 3,
        range_raw: 800,
    });
    ServerPacket::Sip(s)
}

/// Drives a session with a minimal MobileSim: answers the handshake, then one SIP per
/// 100 ms while `sips` says so. Collects outputs with their times (ms since start).
struct Bench {
    s: Session,
    t0: Instant,
    now: Instant,
    out: Vec<(u64, Output)>,
    opened: bool,
    x: u16,
}

impl Bench {
    fn new(cfg: ClientConfig) -> Self {
        let t0 = Instant::now();
        Self {
            s: Session::new(cfg, t0),
            t0,
            now: t0,
            out: Vec::new(),
            opened: false,
            x: 0,
        }
    }

    fn ms(&self) -> u64 {
        self.now.duration_since(self.t0).as_millis() as u64
    }

    fn drain(&mut self) -> Vec<ServerPacket> {
        let mut replies = Vec::new();
        while let Some(o) = self.s.poll_output() {
            if let Output::Send(c) = &o {
                match c {
                    Command::Pulse if !self.opened => replies.push(ServerPacket::SyncEcho(0)),
                    Command::Sync1 => replies.push(ServerPacket::SyncEcho(1)),
                    Command::Sync2 => replies.push(ServerPacket::RobotId(RobotId {
                        name: "MobileSim".into(),
                        class: "Pioneer".into(),
                        subclass: "p3dx".into(),
                    })),
                    Command::Open => self.opened = true,
                    Command::Config => replies.push(ServerPacket::Config(ConfigPacket::mobilesim(
                        "Pioneer",
                        "p3dx",
                        "MobileSim",
                    ))),
                    Command::Close => self.opened = false,
                    _ => {}
                }
            }
            self.out.push((self.ms(), o));
        }
        replies
    }

    /// Runs until `until_ms`, with SIPs every 100 ms after OPEN while `sips`.
    fn run(&mut self, until_ms: u64, sips: bool) {
        let mut next_sip = self.ms() + 100;
        loop {
            let replies = self.drain();
            for r in replies {
                self.s.on_bytes(self.now, &bytes_of(&r));
            }
            if let Some(o) = self.s.poll_output() {
                let ms = self.ms();
                self.out.push((ms, o));
                continue;
            }
            let timeout = self
                .s
                .poll_timeout()
                .map(|t| t.duration_since(self.t0).as_millis() as u64);
            let sip_at = (sips && self.opened).then_some(next_sip);
            let next = [timeout, sip_at, Some(until_ms)]
                .into_iter()
                .flatten()
                .min()
                .unwrap();
            if next > until_ms || self.s.is_over() && timeout.is_none() {
                self.now = self.t0 + Duration::from_millis(until_ms);
                return;
            }
            self.now = self.t0 + Duration::from_millis(next.max(self.ms()));
            if sip_at == Some(next) {
                next_sip += 100;
                self.x = self.x.wrapping_add(100) & 0x7FFF;
                let b = bytes_of(&sip(self.x));
                self.s.on_bytes(self.now, &b);
            } else if timeout == Some(next) {
                self.s.on_timeout(self.now);
            } else {
                return;
            }
        }
    }

    fn sent_since(&self, i: usize) -> Vec<Command> {
        self.out[i..]
            .iter()
            .filter_map(|(_, o)| match o {
                Output::Send(c) => Some(c.clone()),
                _ => None,
            })
            .collect()
    }

    fn sent_after(&self, ms: u64) -> Vec<Command> {
        self.out
            .iter()
            .filter(|(t, _)| *t >= ms)
            .filter_map(|(_, o)| match o {
                Output::Send(c) => Some(c.clone()),
                _ => None,
            })
            .collect()
    }
}

#[test]
fn connect_drive_stop_close() {
    let mut b = Bench::new(ClientConfig::default());
    b.run(1000, true);
    assert!(b.s.is_running());
    let first: Vec<Command> = b.sent_after(0).into_iter().take(13).collect();
    assert_eq!(
        first,
        vec![
            Command::Pulse,
            Command::Sync1,
            Command::Sync2,
            Command::Open,
            Command::Config,
            Command::BatteryInfo(1),
            // Simulators are asked which sonar they run (SIMINFO), for the mapper.
            Command::SimCtrl(p3d_protocol::SimCtrl::RequestSimInfo),
            Command::SetV(3000),
            Command::SetA(300),
            Command::SetA(-300),
            Command::SetRv(150),
            Command::SetRa(100),
            Command::SetRa(-100),
        ]
    );
    assert!(b.s.state().link.connected && !b.s.state().link.stale);
    assert!(b.s.state().simulator);
    assert_eq!(b.s.state().sonar_range(3), Some(800.0));
    assert!(b.s.state().pose.x_mm > 0.0);
    let t = b.ms();
    b.s.request(b.now, Request::SetVel(250.0)).unwrap();
    b.run(t + 100, true);
    assert_eq!(b.sent_after(t), vec![Command::Vel(250)]);
    let i = b.out.len();
    b.s.request(b.now, Request::Stop).unwrap();
    b.drain();
    assert_eq!(b.sent_since(i), vec![Command::Vel(0), Command::RVel(0)]);
    let i = b.out.len();
    b.s.close(b.now);
    b.drain();
    assert_eq!(
        b.sent_since(i),
        vec![
            Command::Vel(0),
            Command::RVel(0),
            Command::Enable(false),
            Command::Close
        ]
    );
    assert_eq!(b.out.last().map(|(_, o)| o.clone()), Some(Output::Closed));
    assert!(b.s.is_over() && b.s.state().link.stale);
    assert_eq!(b.s.request(b.now, Request::Stop), Err(NotConnected));
}

#[test]
fn requests_before_connect_are_refused() {
    let mut s = Session::new(ClientConfig::default(), Instant::now());
    assert_eq!(
        s.request(Instant::now(), Request::SetVel(1.0)),
        Err(NotConnected)
    );
    // Closing before OPEN sends nothing to the robot.
    s.close(Instant::now());
    assert_eq!(s.poll_output(), Some(Output::Closed));
}

#[test]
fn silent_robot_is_kept_alive_then_declared_lost_after_8_s() {
    let mut b = Bench::new(ClientConfig::default());
    b.run(1000, true);
    let t = b.ms();
    b.run(t + 20_000, false);
    let lost: Vec<(u64, String)> = b
        .out
        .iter()
        .filter_map(|(ms, o)| match o {
            Output::LinkLost(r) => Some((*ms, r.clone())),
            _ => None,
        })
        .collect();
    assert_eq!(lost.len(), 1);
    let (at, reason) = &lost[0];
    assert!(reason.contains("no SIP"), "{reason}");
    let last_sip = t; // the last SIP arrived at about `t`
    assert!(
        *at >= last_sip + 7900 && *at <= last_sip + 8000,
        "{at} vs {last_sip}"
    );
    // Meanwhile the robot's watchdog was fed: a PULSE at least every 600 ms.
    let pulses: Vec<u64> = b
        .out
        .iter()
        .filter(|(ms, o)| *ms > t && *ms < *at && *o == Output::Send(Command::Pulse))
        .map(|(ms, _)| *ms)
        .collect();
    assert!(pulses.len() >= 12, "{pulses:?}");
    assert!(pulses.windows(2).all(|w| w[1] - w[0] <= 600), "{pulses:?}");
    assert!(b.s.state().link.stale && !b.s.state().link.connected);
}

#[test]
fn resumed_session_keeps_pose_and_setpoints() {
    let mut b = Bench::new(ClientConfig::default());
    b.run(1000, true);
    b.s.request(b.now, Request::SetVel(200.0)).unwrap();
    b.run(1500, true);
    let x_before = b.s.state().pose.x_mm;
    b.s.on_link_error(b.now, "end of stream");
    assert!(b.s.is_over());
    b.drain();
    let s = std::mem::replace(&mut b.s, Session::new(ClientConfig::default(), b.now));
    b.s = Session::resume(ClientConfig::default(), b.now, s.into_resume());
    b.opened = false;
    // The robot's odometry restarted elsewhere; the pose continues from where it was.
    b.x = 5000;
    let t = b.ms();
    b.run(t + 1000, true);
    let st = b.s.state();
    assert!(b.s.is_running());
    assert_eq!(st.link.reconnects, 1);
    assert!(st.pose.x_mm >= x_before, "{} < {x_before}", st.pose.x_mm);
    assert!(st.pose.x_mm < x_before + 1000.0);
    let after = b.sent_after(t);
    assert!(
        after.contains(&Command::Vel(200)),
        "the setpoint is re-sent: {after:?}"
    );
    assert!(
        after.contains(&Command::SetV(3000)),
        "limits are re-sent: {after:?}"
    );
}

#[test]
fn garbage_and_corrupt_checksums_are_counted_and_state_keeps_updating() {
    let mut b = Bench::new(ClientConfig::default());
    b.run(1000, true);
    let sips0 = b.s.state().link.sips;
    for i in 0..50u16 {
        let mut good = bytes_of(&sip(1000 + i * 10));
        let mut bad = good.clone();
        let n = bad.len();
        bad[n - 1] ^= 0x55;
        let mut chunk = vec![0x00, 0xFA, 0x13, 0xFB];
        chunk.extend_from_slice(&bad);
        chunk.extend_from_slice(&[0xFA, 0xFB]);
        chunk.append(&mut good);
        b.now += Duration::from_millis(100);
        b.s.on_bytes(b.now, &chunk);
        b.drain();
    }
    let l = b.s.state().link;
    assert_eq!(l.sips - sips0, 50);
    assert!(l.bad_checksums >= 50, "{l:?}");
    assert!(l.resyncs >= 50);
    assert!(b.s.is_running());
    let (frames, _) = decode_all(&bytes_of(&sip(0)));
    assert_eq!(frames.len(), 1);
}

#[test]
fn controller_reset_drops_the_link() {
    let mut b = Bench::new(ClientConfig::default());
    b.run(1000, true);
    let reset = bytes_of(&ServerPacket::Reset {
        id: 0xFF,
        data: Default::default(),
    });
    b.s.on_bytes(b.now, &reset);
    b.drain();
    assert!(b.s.is_over());
    assert!(b
        .out
        .iter()
        .any(|(_, o)| matches!(o, Output::LinkLost(r) if r.contains("reset"))));
}

#[test]
fn limits_without_config_come_from_the_file() {
    let p = RobotParams::p3dx();
    let l = limits(&p, None);
    assert_eq!(l.desired, [0.0; 6]);
    assert_eq!(l.top[0], 2200.0);
    assert_eq!(l.top[3], 500.0);
    let c = ConfigPacket::mobilesim("Pioneer", "p3dx", "MobileSim");
    let l = limits(&p, Some(&c));
    assert_eq!(l.desired, [3000.0, 300.0, 300.0, 150.0, 100.0, 100.0]);
}
