//! A small scripted robot for client tests: answers the handshake like MobileSim, sends a SIP
//! every 100 ms after OPEN, drives by VEL/RVEL, and can misbehave on request (stay silent,
//! inject garbage, corrupt checksums, stay open after a dropped link like real firmware,
//! listen at one baud rate on a pty).

#![allow(dead_code)]

use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::BytesMut;
use p3d_protocol::packet::{ConfigPacket, RobotId, ServerPacket, Sip, SipTail, SonarReading};
use p3d_protocol::{Command, FrameDecoder};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};

/// How the fake robot behaves.
#[derive(Debug, Clone)]
pub struct FakeConfig {
    /// Robot name in the SYNC2 reply.
    pub name: String,
    /// Answer at all.
    pub answer: bool,
    /// Write this many garbage bytes between packets (0 = none).
    pub garbage: usize,
    /// Corrupt the checksum of every n-th SIP (0 = never).
    pub corrupt_every: u32,
    /// Keep the session open when the link drops (serial firmware does; MobileSim does not).
    pub stay_open: bool,
    /// Only understand bytes when the line is at this rate (pty mode).
    pub baud: Option<u32>,
    /// Override the wheel speed, mm/s (for odometry tests).
    pub forced_speed: Option<f64>,
    /// In pty mode, switch to the rate HOSTBAUD asks for (ARCOS does).
    pub follows_hostbaud: bool,
    /// Stop reading from the client once the session is open (a peer that no longer takes
    /// bytes), while SIPs keep coming.
    pub deaf_after_open: bool,
    /// Bytes the in-memory link buffers each way.
    pub duplex_capacity: usize,
}

impl Default for FakeConfig {
    fn default() -> Self {
        Self {
            name: "MobileSim".into(),
            answer: true,
            garbage: 0,
            corrupt_every: 0,
            stay_open: false,
            baud: None,
            forced_speed: None,
            follows_hostbaud: true,
            deaf_after_open: false,
            duplex_capacity: 4096,
        }
    }
}

/// What persists across connections, and what tests look at.
#[derive(Debug)]
pub struct Model {
    /// Counts CLOSEs, for tests to wait on.
    pub closes_tx: tokio::sync::watch::Sender<u32>,
    /// OPEN received and no CLOSE since.
    pub open: bool,
    pub motors: bool,
    pub x_mm: f64,
    pub y_mm: f64,
    pub th_rad: f64,
    pub vel: f64,
    pub rot_vel_deg: f64,
    pub sips: u64,
    /// Every command received (parsed leniently), per connection.
    pub commands: Vec<Vec<Command>>,
    pub connections: u32,
    pub closes: u32,
}

pub type Shared = Arc<Mutex<Model>>;

pub fn model() -> Shared {
    Arc::new(Mutex::new(Model {
        closes_tx: tokio::sync::watch::channel(0).0,
        open: false,
        motors: false,
        x_mm: 0.0,
        y_mm: 0.0,
        th_rad: 0.0,
        vel: 0.0,
        rot_vel_deg: 0.0,
        sips: 0,
        commands: Vec::new(),
        connections: 0,
        closes: 0,
    }))
}

/// Waits (at most 5 s) until the robot has seen `n` CLOSEs.
pub async fn wait_closes(m: &Shared, n: u32) {
    let mut rx = m.lock().unwrap().closes_tx.subscribe();
    let _ = tokio::time::timeout(Duration::from_secs(5), rx.wait_for(|c| *c >= n)).await;
}

/// What the fake robot needs from its end of the link.
pub trait Line: AsyncRead + AsyncWrite + Unpin + Send + 'static {
    /// The line's current baud rate, if it has one.
    fn line_baud(&self) -> Option<u32> {
        None
    }
}

impl Line for tokio::io::DuplexStream {}
impl Line for tokio::net::TcpStream {}
impl Line for tokio_serial::SerialStream {
    fn line_baud(&self) -> Option<u32> {
        tokio_serial::SerialPort::baud_rate(self).ok()
    }
}

fn sip_bytes(m: &Model, corrupt: bool) -> Vec<u8> {
    let dist_conv = 0.485;
    let mut s = Sip {
        moving: m.vel != 0.0 || m.rot_vel_deg != 0.0,
        x_raw: ((m.x_mm / dist_conv) as i64) as u16,
        y_raw: ((m.y_mm / dist_conv) as i64) as u16,
        th_raw: (m.th_rad / p3d_protocol::units::THPOS_RAD) as i64 as i16,
        left_vel_raw: m.vel as i16,
        right_vel_raw: m.vel as i16,
        battery_dv: 130,
        flags: u16::from(m.motors) | 0x1E,
        tail: SipTail::mobilesim(130, 0xFF, (m.rot_vel_deg * 10.0) as i16),
        ..Sip::default()
    };
    for i in 0..16u8 {
        s.sonar.push(SonarReading {
            number: i,
            range_raw: 1000 + 100 * u16::from(i),
        });
    }
    let mut b = BytesMut::new();
    let _ = ServerPacket::Sip(s).encode(&mut b);
    let mut v = b.to_vec();
    if corrupt {
        if let Some(last) = v.last_mut() {
            *last ^= 0x5A;
        }
    }
    v
}

fn packet(p: &ServerPacket) -> Vec<u8> {
    let mut b = BytesMut::new();
    let _ = p.encode(&mut b);
    b.to_vec()
}

/// Serves one connection until the link closes (or CLOSE, unless `stay_open` keeps the
/// session alive for the next link).
pub async fn serve<L: Line>(mut line: L, cfg: FakeConfig, m: Shared) {
    let conn = {
        let mut g = m.lock().unwrap();
        g.connections += 1;
        if !cfg.stay_open {
            g.open = false;
        }
        g.commands.push(Vec::new());
        g.commands.len() - 1
    };
    let mut dec = FrameDecoder::new();
    let mut buf = vec![0u8; 1024];
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut seq = 0u8;
    let mut rate = cfg.baud;
    let mut deaf = false;
    let rate_ok = |line: &L, rate: Option<u32>| match rate {
        None => true,
        Some(b) => line.line_baud() == Some(b),
    };
    loop {
        let mut out: Vec<u8> = Vec::new();
        tokio::select! {
            r = line.read(&mut buf), if !deaf => {
                let n = match r { Ok(0) | Err(_) => return, Ok(n) => n };
                let mut bytes = buf[..n].to_vec();
                if !rate_ok(&line, rate) {
                    // At the wrong rate a UART sees noise.
                    for b in &mut bytes { *b = !*b; }
                }
                dec.push(&bytes);
                while let Some(f) = dec.next_frame() {
                    let c = Command::parse_lenient(f);
                    let mut g = m.lock().unwrap();
                    g.commands[conn].push(c.clone());
                    if !cfg.answer {
                        continue;
                    }
                    let open = g.open;
                    match (open, &c) {
                        (false, Command::Pulse) => out.extend(packet(&ServerPacket::SyncEcho(0))),
                        (false, Command::Sync1) => out.extend(packet(&ServerPacket::SyncEcho(1))),
                        (false, Command::Sync2) => out.extend(packet(&ServerPacket::RobotId(RobotId {
                            name: cfg.name.clone(),
                            class: "Pioneer".into(),
                            subclass: "p3dx".into(),
                        }))),
                        (false, Command::Open) => {
                            g.open = true;
                            g.motors = true;
                            deaf = cfg.deaf_after_open;
                        }
                        (true, Command::Close) | (true, Command::Sync2) => {
                            g.open = false;
                            g.closes += 1;
                            let c = g.closes;
                            g.closes_tx.send_replace(c);
                            g.vel = 0.0;
                            g.rot_vel_deg = 0.0;
                            g.motors = false;
                        }
                        (true, Command::Config) => out.extend(packet(&ServerPacket::Config(
                            ConfigPacket::mobilesim("Pioneer", "p3dx", &cfg.name),
                        ))),
                        (true, Command::Enable(on)) => g.motors = *on,
                        (true, Command::HostBaud(code)) if cfg.follows_hostbaud && rate.is_some() => {
                            rate = p3d_protocol::units::baud_of_code(*code).or(rate);
                        }
                        (true, Command::Vel(v)) => g.vel = f64::from(*v),
                        (true, Command::RVel(v)) => g.rot_vel_deg = f64::from(*v),
                        (true, Command::Stop) | (true, Command::EStop) => {
                            g.vel = 0.0;
                            g.rot_vel_deg = 0.0;
                        }
                        _ => {}
                    }
                }
            }
            _ = tick.tick() => {
                let mut g = m.lock().unwrap();
                if !(cfg.answer && g.open) { continue; }
                let dt = 0.1;
                let v = cfg.forced_speed.unwrap_or(if g.motors { g.vel } else { 0.0 });
                let w = if g.motors { g.rot_vel_deg.to_radians() } else { 0.0 };
                g.th_rad += w * dt;
                g.x_mm += v * g.th_rad.cos() * dt;
                g.y_mm += v * g.th_rad.sin() * dt;
                g.sips += 1;
                seq = seq.wrapping_add(1);
                let corrupt = cfg.corrupt_every > 0 && g.sips.is_multiple_of(u64::from(cfg.corrupt_every));
                if cfg.garbage > 0 {
                    out.extend((0..cfg.garbage).map(|i| (i as u8).wrapping_mul(37).wrapping_add(seq) | 0x80));
                }
                out.extend(sip_bytes(&g, corrupt));
            }
        }
        if !out.is_empty() {
            if !rate_ok(&line, rate) {
                for b in &mut out {
                    *b = !*b;
                }
            }
            if line.write_all(&out).await.is_err() {
                return;
            }
        }
        let open = m.lock().unwrap().open;
        if !open
            && !cfg.stay_open
            && m.lock().unwrap().closes > 0
            && m.lock().unwrap().commands[conn].contains(&Command::Close)
        {
            // MobileSim ends the session (and the socket) on CLOSE.
            return;
        }
    }
}

/// A connector that makes a fresh in-memory link per connect, served by the fake robot.
pub fn duplex_connector(
    cfg: FakeConfig,
    m: Shared,
) -> p3d::transport::FnConnector<
    impl FnMut() -> std::future::Ready<std::io::Result<tokio::io::DuplexStream>> + Send + 'static,
> {
    p3d::transport::FnConnector::new("fake robot", None, move || {
        let (client, server) = tokio::io::duplex(cfg.duplex_capacity);
        tokio::spawn(serve(server, cfg.clone(), m.clone()));
        std::future::ready(Ok(client))
    })
}

/// Connect a client with the default configuration to a fresh fake robot.
pub async fn connect_fake(
    cfg: FakeConfig,
    m: &Shared,
) -> Result<p3d::client::Robot, p3d::client::ConnectError> {
    p3d::client::Robot::connect_with(
        duplex_connector(cfg, m.clone()),
        p3d::client::ClientConfig::default(),
        None,
    )
    .await
}
