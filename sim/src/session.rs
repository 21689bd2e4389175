//! The robot-server side of the protocol for one client: handshake, commands, and the packets
//! sent every SIP cycle. Sans-IO: it takes the simulated time as an argument, reads frames,
//! writes bytes into an outbox and asks its owner for actions (close, exit, load a map, change
//! baud). The socket and the clock belong to [`crate::core`].
//!
//! Two flavours:
//! * [`SessionKind::MobileSim`] (TCP): MobileSim's handshake (protocol.md §2.4) and session
//!   rules. CLOSE or EOF ends the session and the connection.
//! * [`SessionKind::Firmware`] (serial): what ARCOS does on its HOST port: after CLOSE it waits
//!   for a new handshake on the same line; a robot left open by a vanished client keeps sending
//!   SIPs until it gets CLOSE; HOSTBAUD changes the line speed.
//!
//! Both stop the robot when no packet arrives for the watchdog time (2 s, CONFIG's WATCHDOG)
//! and let it accelerate back to the commanded speeds when packets return, as ARCOS does
//! (MobileSim only logs a warning).
//!
//! Why one file: MobileSim's session rules for one client (handshake, OPEN/CLOSE, SIM_*
//! commands, SIP timing) are one sans-IO machine over one struct.

use bytes::BytesMut;
use nalgebra::{Isometry2, Vector2};
use p3d_protocol::packet::simulator::{SONAR_BEAM_DEVICE, SONAR_RAY_DEVICE};
use p3d_protocol::packet::{RobotId, ServerPacket, SimDevice, SimInfo, Tcm2Packet};
use p3d_protocol::{Command, FrameRef, SimCtrl};

use crate::compass::{true_compass_deg, CompassModel};
use crate::fleet::Obstacles;
use crate::robot::SimRobot;

/// Which kind of server this session imitates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionKind {
    /// MobileSim over TCP.
    MobileSim,
    /// ARCOS firmware on a serial line.
    Firmware,
}

/// Session settings.
#[derive(Debug, Clone)]
pub struct SessionConfig {
    /// Flavour.
    pub kind: SessionKind,
    /// Name in the SYNC2 reply ("MobileSim", so ARIA treats us as a simulator).
    pub name: String,
    /// SIP period, s.
    pub sip_cycle: f64,
    /// Watchdog, s.
    pub watchdog: f64,
    /// A client stuck in the handshake this long is dropped, s.
    pub handshake_timeout: f64,
    /// Physics step, ms (for SIMSTAT).
    pub step_ms: u16,
    /// Real ms per step (for SIMSTAT).
    pub real_step_ms: u16,
    /// Bump rings simulated (CONFIG FRONTBUMPS / REARBUMPS).
    pub bumpers: bool,
}

/// What the owner of the session must do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Close the connection (MobileSim flavour), with the reason for the log.
    Close(&'static str),
    /// SIM_EXIT: the simulator should exit with this code.
    Exit(i32),
    /// SIM_CTRL load map.
    LoadMap {
        /// File name.
        path: String,
        /// Master-map mode.
        master: bool,
    },
    /// SIM_CTRL 3.
    ClearMasterMap,
    /// HOSTBAUD: switch the line to this rate once the outbox is flushed.
    SetBaud(u32),
    /// SIM_SET_POSE: move the robot's true pose here, unless its body would overlap a wall or
    /// another robot there. Taken by the core before the next command is read.
    SetPose(Isometry2<f64>),
    /// SIM_RESET: the robot home with its odometry at zero, on the same condition.
    Reset,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Handshake { seq: u8, packets: u32 },
    Open,
}

/// How often an optional packet is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Repeat {
    Off,
    Once,
    Always,
}

impl Repeat {
    fn from_arg(v: i16) -> Self {
        match v {
            0 => Repeat::Off,
            1 => Repeat::Once,
            _ => Repeat::Always,
        }
    }

    /// Whether to send now; a one-shot request is used up.
    fn take(&mut self) -> bool {
        match *self {
            Repeat::Off => false,
            Repeat::Once => {
                *self = Repeat::Off;
                true
            }
            Repeat::Always => true,
        }
    }
}

/// Counters for the log and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SessionStats {
    /// Commands handled.
    pub commands: u64,
    /// SIPs sent.
    pub sips: u64,
    /// Times the watchdog stopped the robot.
    pub watchdog_trips: u64,
    /// Unknown or unsupported commands ignored.
    pub ignored: u64,
    /// SIM_SET_POSE and SIM_RESET refused: the body would have overlapped a wall or a robot.
    pub refused_poses: u64,
}

/// One client's session.
#[derive(Debug, Clone)]
pub struct Session {
    cfg: SessionConfig,
    phase: Phase,
    /// Time the connection was accepted, s.
    accepted: f64,
    /// SIPs are being sent.
    sending: bool,
    next_sip: f64,
    last_packet: f64,
    watchdog_tripped: bool,
    simstat: Repeat,
    encoder: Repeat,
    io: Repeat,
    tcm2: Repeat,
    /// Counters.
    pub stats: SessionStats,
}

impl Session {
    /// A session for a connection accepted at `now`.
    pub fn new(cfg: SessionConfig, now: f64) -> Self {
        Self {
            cfg,
            phase: Phase::Handshake { seq: 0, packets: 0 },
            accepted: now,
            sending: false,
            next_sip: now,
            last_packet: now,
            watchdog_tripped: false,
            simstat: Repeat::Off,
            encoder: Repeat::Off,
            io: Repeat::Off,
            tcm2: Repeat::Off,
            stats: SessionStats::default(),
        }
    }

    /// The handshake is complete.
    pub fn connected(&self) -> bool {
        self.phase == Phase::Open
    }

    /// SIPs are being sent (after OPEN).
    pub fn sending(&self) -> bool {
        self.sending
    }

    /// Handles one verified frame from the client.
    pub fn on_frame(
        &mut self,
        now: f64,
        frame: FrameRef<'_>,
        robot: &mut SimRobot,
        out: &mut BytesMut,
        actions: &mut Vec<Action>,
    ) {
        self.last_packet = now;
        if self.watchdog_tripped {
            self.watchdog_tripped = false;
            robot.drive.held = false;
            tracing::info!("packets again: watchdog released, resuming commanded motion");
        }
        match self.phase {
            Phase::Handshake { seq, packets } => {
                self.on_handshake(now, frame, seq, packets + 1, robot, out, actions)
            }
            Phase::Open => self.on_command(now, frame, robot, out, actions),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn on_handshake(
        &mut self,
        now: f64,
        frame: FrameRef<'_>,
        seq: u8,
        packets: u32,
        robot: &mut SimRobot,
        out: &mut BytesMut,
        actions: &mut Vec<Action>,
    ) {
        if packets > 10 || now - self.accepted > self.cfg.handshake_timeout {
            actions.push(Action::Close("handshake did not complete"));
            return;
        }
        let id = frame.id;
        if id > 2 {
            tracing::debug!(id, "command during the handshake ignored");
            self.phase = Phase::Handshake { seq, packets };
            return;
        }
        if id != seq {
            // MobileSim warns and adopts the client's number, so a client may start at SYNC1.
            tracing::debug!(
                expected = seq,
                got = id,
                "out-of-sequence SYNC; adopting it"
            );
        }
        let reply = match id {
            0 | 1 => ServerPacket::SyncEcho(id),
            _ => ServerPacket::RobotId(RobotId {
                name: self.cfg.name.clone(),
                class: robot.config.model.params.class.clone(),
                subclass: robot.config.model.params.subclass.clone(),
            }),
        };
        push(out, &reply);
        if id == 2 {
            self.phase = Phase::Open;
            // "ARIA assumes sonar are on at start."
            robot.set_sonar(true);
            tracing::debug!("handshake complete");
        } else {
            self.phase = Phase::Handshake {
                seq: id + 1,
                packets,
            };
        }
    }

    fn on_command(
        &mut self,
        now: f64,
        frame: FrameRef<'_>,
        robot: &mut SimRobot,
        out: &mut BytesMut,
        actions: &mut Vec<Action>,
    ) {
        self.stats.commands += 1;
        let div = robot.config.model.params.vel2_divisor;
        let diff = robot.config.model.params.diff_conv_factor;
        let f = f64::from;
        match Command::parse_lenient(frame) {
            Command::Pulse => {}
            Command::Sync1 | Command::Open => {
                if !self.sending {
                    self.sending = true;
                    self.next_sip = now;
                }
            }
            Command::Sync2 | Command::Close => self.end(robot, actions, "client sent CLOSE"),
            Command::Enable(on) => robot.drive.set_motors(on),
            Command::SetA(v) => robot.drive.set_accel(f(v)),
            Command::SetV(v) => robot.drive.set_max_vel(f(v)),
            Command::SetO => robot.reset_odometry(),
            Command::SetOTo { x, y, th } => robot.set_odometry(f(x), f(y), f(th)),
            Command::Move(mm) => robot.drive.move_by(f(mm)),
            Command::Rotate(w) | Command::RVel(w) => robot.drive.set_rot_vel(f(w)),
            Command::SetRv(v) => robot.drive.set_max_rot_vel(f(v)),
            Command::Vel(v) => robot.drive.set_vel(f(v)),
            Command::Head(d) => robot.drive.set_heading(f(d)),
            Command::DHead(d) => robot.drive.set_heading(robot.odo.th.to_degrees() + f(d)),
            Command::SetRa(v) => robot.drive.set_rot_accel(f(v)),
            Command::Stop => robot.drive.stop(),
            Command::EStop | Command::QStop => robot.drive.estop(),
            Command::Vel2 { left, right } => {
                robot
                    .drive
                    .set_wheels(f(i16::from(left)) * div, f(i16::from(right)) * div, diff)
            }
            Command::Config => push(
                out,
                &ServerPacket::Config(robot.config.model.config_packet(
                    &self.cfg.name,
                    self.cfg.bumpers,
                    (self.cfg.watchdog * 1000.0).round() as u16,
                )),
            ),
            Command::Encoder(v) => self.encoder = Repeat::from_arg(v),
            Command::IoRequest(v) => self.io = Repeat::from_arg(v),
            Command::Tcm2(v) => {
                self.tcm2 = match v {
                    2 => Repeat::Once,
                    3 => Repeat::Always,
                    _ => Repeat::Off,
                }
            }
            Command::Sonar(v) => robot.set_sonar(v != 0),
            // ARCOS semantics: masked outputs take the new states. (MobileSim's formula
            // only ever sets a masked bit that was 0; that is not what the manual says.)
            Command::DigOut { mask, states } => {
                robot.dig_out = (robot.dig_out & !mask) | (mask & states)
            }
            Command::BumpStall(v) => robot.bump_stall = v,
            Command::HostBaud(code) => {
                if self.cfg.kind == SessionKind::Firmware {
                    if let Some(b) = p3d_protocol::units::baud_of_code(code) {
                        actions.push(Action::SetBaud(b));
                    }
                }
            }
            // Not MobileSim's old "exit simulator": ARIA sends it on every connect.
            Command::BatteryInfo(_) => {}
            Command::BatTest(dv) => robot.battery_dv = if dv <= 0 { 130 } else { dv as u16 },
            Command::DigTempTest(v) => {
                robot.fault_flags = if v != 0 {
                    robot.fault_flags | 0x0002
                } else {
                    robot.fault_flags & !0x0002
                }
            }
            Command::AnTempTest(v) => {
                robot.temperature_c = if v <= -128 {
                    -127
                } else {
                    v.clamp(-127, 127) as i8
                }
            }
            // The old SRISim laser commands MobileSim still honours, which ARIA's simulated
            // laser driver sends: 36 start, 37 end, 38 increment, 35 enable.
            Command::AdSel(v) | Command::SimLrfEnable { value: v, .. } => robot.laser.enable(v),
            Command::GripperVal(v) | Command::SimLrfSetFovStart { value: v, .. } => {
                robot.laser.start_deg = f(v)
            }
            Command::GripperPacRequest(v) | Command::SimLrfSetFovEnd { value: v, .. } => {
                robot.laser.end_deg = f(v)
            }
            Command::GyroCalCw(v) => robot.laser.set_increment_hundredths(i32::from(v)),
            Command::SimLrfSetRes { value, .. } => {
                robot.laser.set_increment_hundredths(i32::from(value))
            }
            // The core moves the robot, if nothing is in the way (it knows the other robots).
            Command::SimSetPose { x, y, th } => actions.push(Action::SetPose(Isometry2::new(
                Vector2::new(f64::from(x), f64::from(y)),
                f64::from(th).to_radians(),
            ))),
            Command::SimReset => actions.push(Action::Reset),
            Command::SimMessage(m) => tracing::info!(message = %m, "SIM_MESSAGE"),
            Command::SimExit(code) => actions.push(Action::Exit(i32::from(code))),
            Command::SimStat(v) => match v {
                1 => push(out, &ServerPacket::SimStat(self.simstat_of(robot))),
                2 => self.simstat = Repeat::Always,
                _ => self.simstat = Repeat::Off,
            },
            Command::SimCtrl(op) => match op {
                SimCtrl::LoadMap { path } => actions.push(Action::LoadMap {
                    path: path.to_string(),
                    master: false,
                }),
                SimCtrl::MasterLoadMap { path } => actions.push(Action::LoadMap {
                    path: path.to_string(),
                    master: true,
                }),
                SimCtrl::ClearMasterMap => actions.push(Action::ClearMasterMap),
                SimCtrl::RequestSimInfo => push(out, &ServerPacket::SimInfo(self.siminfo(robot))),
                SimCtrl::RotateLogs | SimCtrl::LogState { .. } | SimCtrl::Ghost => {
                    tracing::debug!(?op, "SIM_CTRL operation accepted")
                }
            },
            // A power-on-like reset: the controller announces it (ARIA drops the connection
            // on 0xFF) and comes back up waiting for a handshake, robot stopped.
            Command::Reset => {
                push(
                    out,
                    &ServerPacket::Reset {
                        id: 0xFF,
                        data: p3d_protocol::ByteString::default(),
                    },
                );
                self.end(robot, actions, "controller reset");
            }
            other => {
                self.stats.ignored += 1;
                tracing::debug!(id = other.id(), name = other.name(), "command ignored");
            }
        }
    }

    fn simstat_of(&self, robot: &SimRobot) -> p3d_protocol::packet::SimStat {
        robot.simstat(
            self.cfg.step_ms,
            self.cfg.real_step_ms,
            self.cfg.real_step_ms,
        )
    }

    fn siminfo(&self, robot: &SimRobot) -> SimInfo {
        SimInfo {
            app_name: "MobileSim".into(),
            version: concat!("p3d-sim ", env!("CARGO_PKG_VERSION")).into(),
            flags: 0,
            devices: vec![
                // The type says which sonar model runs, so a client can pick the matching
                // sensor model (ARIA does not read SIMINFO's devices).
                SimDevice {
                    name: "sonar_1".into(),
                    kind: match robot.sonar_model() {
                        crate::sonar::SonarModel::MobileSim => SONAR_RAY_DEVICE,
                        crate::sonar::SonarModel::Realistic(_) => SONAR_BEAM_DEVICE,
                    }
                    .into(),
                    index: 0,
                    status: u32::from(robot.sonar_on),
                },
                SimDevice {
                    name: "lms200_1".into(),
                    kind: "laser".into(),
                    index: 0,
                    status: u32::from(robot.laser.mode != crate::laser::LaserMode::Off),
                },
            ],
        }
    }

    /// Ends the session as CLOSE does: the robot stops, its motors and lasers go off,
    /// odometry restarts at zero for the next client.
    fn end(&mut self, robot: &mut SimRobot, actions: &mut Vec<Action>, why: &'static str) {
        robot.drive.stop();
        robot.drive.set_motors(false);
        robot.drive.held = false;
        robot.laser.enable(0);
        robot.reset_odometry();
        self.sending = false;
        self.simstat = Repeat::Off;
        self.encoder = Repeat::Off;
        self.io = Repeat::Off;
        self.tcm2 = Repeat::Off;
        self.watchdog_tripped = false;
        match self.cfg.kind {
            SessionKind::MobileSim => actions.push(Action::Close(why)),
            SessionKind::Firmware => {
                self.phase = Phase::Handshake { seq: 0, packets: 0 };
                self.accepted = self.last_packet;
            }
        }
    }

    /// The client went away (EOF or I/O error). A MobileSim session ends; firmware keeps the
    /// robot open (its watchdog will stop it) until a client sends CLOSE.
    pub fn on_disconnect(&mut self, robot: &mut SimRobot) {
        match self.cfg.kind {
            SessionKind::MobileSim => {
                let mut a = Vec::new();
                self.end(robot, &mut a, "client disconnected");
            }
            SessionKind::Firmware => {
                tracing::info!("client vanished; robot stays open as real firmware does");
            }
        }
    }

    /// Whether [`Session::on_step`] at time `now` sends a SIP (the costly part of a cycle).
    pub fn sip_due(&self, now: f64) -> bool {
        // Half a physics step of tolerance absorbs floating-point drift of the clock.
        let tolerance = f64::from(self.cfg.step_ms) / 2000.0;
        self.sending && now + tolerance >= self.next_sip
    }

    /// Whether [`Session::on_step`] at time `now` has anything to do: a handshake to time,
    /// a watchdog to trip or a SIP to send. Most steps it has not (a SIP goes out every
    /// tenth), and the cycle is then skipped whole.
    #[inline]
    pub fn has_work(&self, now: f64) -> bool {
        matches!(self.phase, Phase::Handshake { .. }) || self.watchdog_due(now) || self.sip_due(now)
    }

    /// Whether the watchdog trips at time `now`: SIPs going out and no packet from the
    /// client for longer than the watchdog time.
    #[inline]
    fn watchdog_due(&self, now: f64) -> bool {
        self.sending && !self.watchdog_tripped && now - self.last_packet > self.cfg.watchdog
    }

    /// Called after every physics step: handshake timeout, watchdog, and the SIP cycle.
    pub fn on_step<O: Obstacles + ?Sized>(
        &mut self,
        now: f64,
        robot: &mut SimRobot,
        world: &O,
        out: &mut BytesMut,
        actions: &mut Vec<Action>,
    ) {
        if let Phase::Handshake { .. } = self.phase {
            // A TCP client that has not completed the handshake 10 s after connecting is
            // dropped, so it cannot hold the robot's port. A serial line has nobody to drop.
            if self.cfg.kind == SessionKind::MobileSim
                && now - self.accepted > self.cfg.handshake_timeout
            {
                actions.push(Action::Close("handshake timed out"));
            }
            return;
        }
        if self.watchdog_due(now) {
            self.watchdog_tripped = true;
            self.stats.watchdog_trips += 1;
            robot.drive.held = true;
            tracing::warn!(
                seconds = self.cfg.watchdog,
                "no packet from the client within the watchdog time: stopping the robot"
            );
        }
        if !self.sip_due(now) {
            return;
        }
        self.next_sip = now + self.cfg.sip_cycle;
        if self.simstat.take() {
            push(out, &ServerPacket::SimStat(self.simstat_of(robot)));
        }
        let sip = robot.sip(world);
        push(out, &ServerPacket::Sip(sip));
        self.stats.sips += 1;
        robot.record_trajectory();
        if self.encoder.take() {
            push(out, &ServerPacket::Encoder(robot.encoder_packet()));
        }
        if self.io.take() {
            push(out, &ServerPacket::Io(robot.io_packet()));
        }
        if self.tcm2.take() && robot.config.compass.model != CompassModel::Off {
            let heading = true_compass_deg(robot.true_pose.rotation.angle());
            push(
                out,
                &ServerPacket::Tcm2(Tcm2Packet {
                    heading_x10: (heading * 10.0).round() as i16,
                    temperature_x10: 250,
                    ..Tcm2Packet::default()
                }),
            );
        }
        for p in robot.laser_packets(world) {
            push(out, &p);
        }
        let _ = actions;
    }
}

/// Appends a packet. Packets this module builds always fit; a failure would be a bug in the
/// packet sizes, logged rather than sent truncated.
fn push(out: &mut BytesMut, p: &ServerPacket) {
    if let Err(e) = p.encode(out) {
        tracing::error!(error = %e, packet = p.name(), "could not encode a packet");
    }
}

#[cfg(test)]
mod tests;
