//! The robot's state as the client sees it, and the tracker that updates it from packets.
//!
//! Pose and velocities follow ARIA exactly (protocol.md §4.4, the `p3d_protocol` odometry
//! integrator); sonar readings get their world point from the parameter file's transducer
//! geometry (§5.2) and feed the current and cumulative buffers (§6.1); bump rings count
//! when the parameter file enables them **or** CONFIG reports segments (FRONTBUMPS /
//! REARBUMPS), because ARIA's `p3dx.p` disables both rings and would ignore real hits.
//!
//! Why one file: the tracker turns every packet type into the one `RobotState` it owns, and its
//! sections (odometry, sonar, bumpers and stall, battery, accessories) all write that state.
//! Tests are in `state_tests.rs`.

use std::collections::VecDeque;
use std::sync::Arc;

use arrayvec::ArrayVec;
use p3d_protocol::odometry::{Odometry, PoseMm};
use p3d_protocol::packet::{
    ConfigPacket, EncoderPacket, IoPacket, RobotId, ServerPacket, SimStat, Sip,
};
use p3d_protocol::params::RobotParams;
use p3d_protocol::units::{compass_deg, Conversions};

use super::config::SonarConfig;
use super::laser::{LaserAssembler, LaserScan};
use super::sonar::{Closest, RangeBuffer, RangePoint};

/// The most transducers tracked.
pub const MAX_SONAR: usize = 32;

/// Link quality and connection status.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct LinkState {
    /// Handshake done and the link is up.
    pub connected: bool,
    /// The link is down (lost, reconnecting, or closed): the rest of the state is old.
    pub stale: bool,
    /// SIPs received in this connection.
    pub sips: u64,
    /// SIP rate, Hz (smoothed).
    pub sip_rate_hz: f64,
    /// Verified frames.
    pub frames: u64,
    /// Frames dropped for a bad checksum.
    pub bad_checksums: u64,
    /// Times the decoder lost and regained sync.
    pub resyncs: u64,
    /// Bytes skipped while resynchronising.
    pub bytes_skipped: u64,
    /// Verified frames whose payload did not parse.
    pub parse_errors: u64,
    /// Successful reconnects.
    pub reconnects: u32,
    /// Events that did not fit the event channel.
    pub dropped_events: u64,
}

/// One sonar transducer.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct SonarState {
    /// Transducer number.
    pub number: u8,
    /// Last range from the transducer, mm (`None` before the first reading).
    pub range_mm: Option<f64>,
    /// When it was read, seconds since the session started.
    pub t_s: f64,
    /// World point of the reading (global frame), mm.
    pub world_mm: Option<(f64, f64)>,
    /// Read in the latest SIP.
    pub fresh: bool,
}

/// Bump rings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Bumpers {
    /// Front segments pressed, bit i = segment i (only if the ring counts).
    pub front: u8,
    /// Rear segments pressed.
    pub rear: u8,
    /// Front segments the robot has (0 = no front ring).
    pub front_segments: u8,
    /// Rear segments the robot has.
    pub rear_segments: u8,
}

impl Bumpers {
    /// Any front segment pressed.
    pub fn front_bumped(&self) -> bool {
        self.front != 0
    }
    /// Any rear segment pressed.
    pub fn rear_bumped(&self) -> bool {
        self.rear != 0
    }
}

/// Encoder ticks (ENCODERpac 0x90).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct EncoderTicks {
    /// Left wheel, raw ticks.
    pub left: i32,
    /// Right wheel, raw ticks.
    pub right: i32,
}

/// The simulator's ground truth (SIMSTAT 0x62).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TruePose {
    /// mm
    pub x_mm: f64,
    /// mm
    pub y_mm: f64,
    /// degrees
    pub th_deg: f64,
    /// When it arrived, seconds since the session started.
    pub t_s: f64,
}

/// Largest battery voltage a Pioneer-family robot reports, V (12 V lead-acid packs, 24 V and
/// 48 V on the bigger platforms); anything above is a corrupt or foreign field.
pub const MAX_PLAUSIBLE_BATTERY_V: f64 = 60.0;

/// Values the robot sent that no P3-DX can have. They are kept as sent (the raw byte is
/// evidence), flagged here, and warned about once; consumers should not trust them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Implausible {
    /// The compass byte is past 179 (2-degree units: more than 358 degrees).
    pub compass: bool,
    /// The battery reads above [`MAX_PLAUSIBLE_BATTERY_V`].
    pub battery: bool,
}

/// Everything known about the robot. Published on a `watch` after every SIP.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotState {
    /// Link status and quality.
    pub link: LinkState,
    /// SYNC2 identification (not in the per-SIP JSON; see `p3d connect --json`).
    #[serde(skip)]
    pub robot: Option<Arc<RobotId>>,
    /// The peer is a simulator (ARIA's test).
    pub simulator: bool,
    /// The decoded CONFIG packet (not in the per-SIP JSON).
    #[serde(skip)]
    pub config: Option<Arc<ConfigPacket>>,
    /// Serial rate in use.
    pub baud: Option<u32>,
    /// Time of the latest SIP, seconds since the session started.
    pub t_s: f64,
    /// Global pose as ARIA computes it: mm, mm, degrees (see [`RobotState::th_rad`]).
    pub pose: PoseMm,
    /// Raw encoder (odometric) pose.
    pub encoder_pose: PoseMm,
    /// Translational velocity, mm/s.
    pub vel_mm_s: f64,
    /// Rotational velocity, deg/s.
    pub rot_vel_deg_s: f64,
    /// Left wheel, mm/s.
    pub left_vel_mm_s: f64,
    /// Right wheel, mm/s.
    pub right_vel_mm_s: f64,
    /// Lateral velocity, mm/s (0 on a differential drive).
    pub lat_vel_mm_s: f64,
    /// SIP type 0x33.
    pub moving: bool,
    /// Battery, volts.
    pub battery_v: f64,
    /// State of charge, percent, if reported.
    pub state_of_charge: Option<i8>,
    /// Temperature, °C, if reported.
    pub temperature_c: Option<i8>,
    /// Compass byte as sent (2-degree units).
    pub compass_raw: u8,
    /// Compass heading, degrees.
    pub compass_deg: f64,
    /// Fields of the latest SIP that cannot be right.
    pub implausible: Implausible,
    /// Motors enabled.
    pub motors_enabled: bool,
    /// Any sonar array enabled.
    pub sonar_enabled: bool,
    /// E-stop button pressed.
    pub estop_pressed: bool,
    /// Left wheel stalled.
    pub stall_left: bool,
    /// Right wheel stalled.
    pub stall_right: bool,
    /// Bump rings.
    pub bumpers: Bumpers,
    /// Digital inputs, outputs and the analog input of the SIP tail.
    pub dig_in: u8,
    /// Digital outputs.
    pub dig_out: u8,
    /// Analog input (0–255 = 0–5 V).
    pub analog: u8,
    /// Per transducer, in parameter-file order.
    pub sonar: ArrayVec<SonarState, MAX_SONAR>,
    /// ARIA's current sonar buffer (24 readings, 5 s).
    #[serde(skip)]
    pub current: RangeBuffer,
    /// ARIA's cumulative sonar buffer (64 readings, 15 s).
    #[serde(skip)]
    pub cumulative: RangeBuffer,
    /// Latest encoder ticks, when requested.
    pub encoders: Option<EncoderTicks>,
    /// Latest IO packet, when requested.
    pub io: Option<Arc<IoPacket>>,
    /// True pose from SIMSTAT, when requested from a simulator.
    pub true_pose: Option<TruePose>,
    /// Latest complete laser scan, when requested from a simulator.
    pub laser: Option<Arc<LaserScan>>,
}

impl RobotState {
    /// A state with nothing known yet.
    pub fn new(sonar: &SonarConfig) -> Self {
        Self {
            link: LinkState {
                stale: true,
                ..LinkState::default()
            },
            robot: None,
            simulator: false,
            config: None,
            baud: None,
            t_s: 0.0,
            pose: PoseMm::default(),
            encoder_pose: PoseMm::default(),
            vel_mm_s: 0.0,
            rot_vel_deg_s: 0.0,
            left_vel_mm_s: 0.0,
            right_vel_mm_s: 0.0,
            lat_vel_mm_s: 0.0,
            moving: false,
            battery_v: 0.0,
            state_of_charge: None,
            temperature_c: None,
            compass_raw: 0,
            compass_deg: 0.0,
            implausible: Implausible::default(),
            motors_enabled: false,
            sonar_enabled: false,
            estop_pressed: false,
            stall_left: false,
            stall_right: false,
            bumpers: Bumpers::default(),
            dig_in: 0,
            dig_out: 0,
            analog: 0,
            sonar: ArrayVec::new(),
            current: RangeBuffer::new(
                sonar.current_capacity,
                sonar.current_max_age.as_secs_f64(),
                sonar.max_range_mm,
            ),
            cumulative: RangeBuffer::new(
                sonar.cumulative_capacity,
                sonar.cumulative_max_age.as_secs_f64(),
                sonar.max_range_mm,
            ),
            encoders: None,
            io: None,
            true_pose: None,
            laser: None,
        }
    }

    /// Heading in radians.
    pub fn th_rad(&self) -> f64 {
        self.pose.th_deg.to_radians()
    }

    /// ARIA `currentReadingPolar(start, end)` on the current sonar buffer.
    pub fn polar(&self, start_deg: f64, end_deg: f64) -> Closest {
        self.current.closest_polar(&self.pose, start_deg, end_deg)
    }

    /// ARIA `cumulativeReadingPolar(start, end)`.
    pub fn cumulative_polar(&self, start_deg: f64, end_deg: f64) -> Closest {
        self.cumulative
            .closest_polar(&self.pose, start_deg, end_deg)
    }

    /// Last range of transducer `number`, mm.
    pub fn sonar_range(&self, number: u8) -> Option<f64> {
        self.sonar
            .iter()
            .find(|s| s.number == number)
            .and_then(|s| s.range_mm)
    }

    /// Either wheel stalled.
    pub fn stalled(&self) -> bool {
        self.stall_left || self.stall_right
    }
}

/// Discrete things that happened (edges, not levels).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub enum RobotEvent {
    /// Handshake done.
    Connected {
        /// Robot name.
        name: String,
        /// Simulator.
        simulator: bool,
    },
    /// Bumper segments were pressed (bits newly set).
    Bumped {
        /// Front segments newly pressed.
        front: u8,
        /// Rear segments newly pressed.
        rear: u8,
    },
    /// All bumpers released.
    BumpersReleased,
    /// A wheel stalled.
    Stalled {
        /// Left.
        left: bool,
        /// Right.
        right: bool,
    },
    /// No wheel stalled any more.
    StallCleared,
    /// The e-stop button changed.
    EStop(bool),
    /// The motors were enabled or disabled.
    MotorsEnabled(bool),
    /// The link is down.
    LinkLost {
        /// Why, as a sentence.
        reason: String,
    },
    /// The link is back after a reconnect.
    LinkRestored {
        /// Reconnects so far.
        reconnects: u32,
    },
}

#[derive(Debug, Clone, Copy)]
struct SonarGeom {
    number: u8,
    x: f64,
    y: f64,
    cos: f64,
    sin: f64,
}

/// Updates a [`RobotState`] from packets.
#[derive(Debug, Clone)]
pub struct Tracker {
    conv: Conversions,
    odometry: Odometry,
    geom: ArrayVec<SonarGeom, MAX_SONAR>,
    /// Index into `geom` by transducer number.
    slot: [u8; 256],
    sonar_cfg: SonarConfig,
    laser: LaserAssembler,
    first: bool,
    warned_sonar: bool,
    warned_implausible: Implausible,
    last_sip_s: Option<f64>,
}

const NO_SLOT: u8 = u8::MAX;

impl Tracker {
    /// A tracker for a robot with these parameters; fills the state's static fields.
    pub fn new(
        params: &RobotParams,
        config: Option<&ConfigPacket>,
        sonar_cfg: SonarConfig,
        state: &mut RobotState,
    ) -> Self {
        let conv = params.conversions();
        let mut geom = ArrayVec::new();
        let mut slot = [NO_SLOT; 256];
        for s in &params.sonar {
            if geom.is_full() || slot[usize::from(s.number)] != NO_SLOT {
                continue;
            }
            slot[usize::from(s.number)] = geom.len() as u8;
            let (sin, cos) = s.heading_deg.to_radians().sin_cos();
            geom.push(SonarGeom {
                number: s.number,
                x: s.x_mm,
                y: s.y_mm,
                cos,
                sin,
            });
        }
        state.sonar = geom
            .iter()
            .map(|g| SonarState {
                number: g.number,
                ..SonarState::default()
            })
            .collect();
        let front_cfg = config.map_or(0, |c| c.front_bumps);
        let rear_cfg = config.map_or(0, |c| c.rear_bumps);
        state.bumpers.front_segments =
            ring(params.front_bumpers, params.num_front_bumpers, front_cfg);
        state.bumpers.rear_segments = ring(params.rear_bumpers, params.num_rear_bumpers, rear_cfg);
        Self {
            conv,
            odometry: Odometry::new(conv),
            geom,
            slot,
            sonar_cfg,
            laser: LaserAssembler::default(),
            first: true,
            warned_sonar: false,
            warned_implausible: Implausible::default(),
            last_sip_s: None,
        }
    }

    /// After a reconnect: the next SIP defines the odometry reference again, keeping the
    /// global pose, as ARIA does.
    pub fn restart(&mut self) {
        self.odometry.restart();
        self.laser = LaserAssembler::default();
        self.last_sip_s = None;
    }

    /// The odometry integrator.
    pub fn odometry(&self) -> &Odometry {
        &self.odometry
    }

    /// ARIA `moveTo`: the current pose becomes `pose`.
    pub fn move_to(&mut self, pose: PoseMm, state: &mut RobotState) {
        self.odometry.move_to(pose);
        state.pose = self.odometry.pose();
    }

    /// Global heading minus raw odometric heading, degrees (for HEAD).
    pub fn raw_offset_deg(&self) -> f64 {
        self.odometry.pose().th_deg - self.odometry.encoder_pose().th_deg
    }

    /// Applies one packet at time `t_s`. Returns whether it was a SIP (a robot cycle).
    pub fn on_packet(
        &mut self,
        t_s: f64,
        packet: &ServerPacket,
        state: &mut RobotState,
        events: &mut VecDeque<RobotEvent>,
    ) -> bool {
        match packet {
            ServerPacket::Sip(sip) => {
                self.on_sip(t_s, sip, state, events);
                return true;
            }
            ServerPacket::Config(c) => {
                state.bumpers.front_segments =
                    state.bumpers.front_segments.max(c.front_bumps.min(7));
                state.bumpers.rear_segments = state.bumpers.rear_segments.max(c.rear_bumps.min(7));
                state.config = Some(Arc::new(c.clone()));
            }
            ServerPacket::Encoder(EncoderPacket {
                left_ticks,
                right_ticks,
            }) => {
                state.encoders = Some(EncoderTicks {
                    left: *left_ticks,
                    right: *right_ticks,
                });
            }
            ServerPacket::Io(io) => state.io = Some(Arc::new(io.clone())),
            ServerPacket::SimStat(s) => state.true_pose = Some(true_pose(s, t_s)),
            ServerPacket::Laser(p) => {
                if let Some(scan) = self.laser.on_normal(p, t_s) {
                    state.laser = Some(scan);
                }
            }
            ServerPacket::LaserExt(p) => {
                if let Some(scan) = self.laser.on_extended(p, t_s) {
                    state.laser = Some(scan);
                }
            }
            _ => {}
        }
        false
    }

    /// Applies one SIP.
    pub fn on_sip(
        &mut self,
        t_s: f64,
        sip: &Sip,
        state: &mut RobotState,
        events: &mut VecDeque<RobotEvent>,
    ) {
        let conv = self.conv;
        self.odometry.on_sip(sip.x_raw, sip.y_raw, sip.th_raw);
        let pose = self.odometry.pose();
        state.pose = pose;
        state.encoder_pose = self.odometry.encoder_pose();
        state.t_s = t_s;
        state.left_vel_mm_s = conv.vel_mm_s(sip.left_vel_raw);
        state.right_vel_mm_s = conv.vel_mm_s(sip.right_vel_raw);
        state.vel_mm_s = (state.left_vel_mm_s + state.right_vel_mm_s) / 2.0;
        state.rot_vel_deg_s =
            conv.rot_vel_deg_s(sip.tail.rot_vel_raw, sip.left_vel_raw, sip.right_vel_raw);
        state.lat_vel_mm_s = sip.tail.lat_vel_raw.map_or(0.0, |v| conv.vel_mm_s(v));
        state.moving = sip.moving;
        state.battery_v =
            f64::from(sip.tail.battery_x10.unwrap_or(u16::from(sip.battery_dv))) / 10.0;
        state.state_of_charge = sip.tail.state_of_charge;
        state.temperature_c = sip.tail.temperature_c.filter(|t| *t > -127);
        state.compass_raw = sip.compass_raw;
        state.compass_deg = compass_deg(sip.compass_raw);
        state.implausible = Implausible {
            compass: state.compass_deg >= 360.0,
            battery: state.battery_v > MAX_PLAUSIBLE_BATTERY_V,
        };
        self.warn_implausible(state);
        if let Some(io) = sip.tail.io {
            state.dig_in = io.dig_in;
            state.dig_out = io.dig_out;
            state.analog = io.analog;
        }
        self.flags(sip, state, events);
        self.sonar(t_s, sip, &pose, state);
        state.link.sips += 1;
        if let Some(prev) = self.last_sip_s.replace(t_s) {
            let dt = t_s - prev;
            if dt > 0.0 {
                let inst = 1.0 / dt;
                state.link.sip_rate_hz = if state.link.sip_rate_hz == 0.0 {
                    inst
                } else {
                    0.8 * state.link.sip_rate_hz + 0.2 * inst
                };
            }
        }
        self.first = false;
    }

    /// One warning per kind of impossible value and session.
    fn warn_implausible(&mut self, state: &RobotState) {
        let (now, warned) = (state.implausible, &mut self.warned_implausible);
        if now.compass && !warned.compass {
            warned.compass = true;
            tracing::warn!(
                compass_deg = state.compass_deg,
                "the robot reports an impossible compass heading; ignoring the compass"
            );
        }
        if now.battery && !warned.battery {
            warned.battery = true;
            tracing::warn!(
                battery_v = state.battery_v,
                "the robot reports an impossible battery voltage"
            );
        }
    }

    fn flags(&mut self, sip: &Sip, state: &mut RobotState, events: &mut VecDeque<RobotEvent>) {
        let first = self.first;
        let motors = sip.motors_enabled();
        if !first && motors != state.motors_enabled {
            events.push_back(RobotEvent::MotorsEnabled(motors));
        }
        state.motors_enabled = motors;
        state.sonar_enabled = sip.sonar_enabled();
        let estop = sip.estop_pressed();
        if estop != state.estop_pressed && (!first || estop) {
            events.push_back(RobotEvent::EStop(estop));
        }
        state.estop_pressed = estop;

        let (left, right) = (sip.left_stalled(), sip.right_stalled());
        let (new_left, new_right) = (left && !state.stall_left, right && !state.stall_right);
        if new_left || new_right {
            events.push_back(RobotEvent::Stalled {
                left: new_left,
                right: new_right,
            });
        } else if !left && !right && (state.stall_left || state.stall_right) {
            events.push_back(RobotEvent::StallCleared);
        }
        state.stall_left = left;
        state.stall_right = right;

        let b = &mut state.bumpers;
        let front = sip.front_bumpers() & mask(b.front_segments);
        let rear = sip.rear_bumpers() & mask(b.rear_segments);
        let (nf, nr) = (front & !b.front, rear & !b.rear);
        if nf != 0 || nr != 0 {
            events.push_back(RobotEvent::Bumped {
                front: nf,
                rear: nr,
            });
        } else if front == 0 && rear == 0 && (b.front != 0 || b.rear != 0) {
            events.push_back(RobotEvent::BumpersReleased);
        }
        b.front = front;
        b.rear = rear;
    }

    fn sonar(&mut self, t_s: f64, sip: &Sip, pose: &PoseMm, state: &mut RobotState) {
        for s in state.sonar.iter_mut() {
            s.fresh = false;
        }
        let cfg = &self.sonar_cfg;
        state.current.expire(t_s);
        state.cumulative.expire(t_s);
        if sip.sonar.is_empty() {
            return;
        }
        let (sin_t, cos_t) = pose.th_deg.to_radians().sin_cos();
        let max2 = cfg.max_range_mm * cfg.max_range_mm;
        let cum2 = cfg.cumulative_max_range_mm * cfg.cumulative_max_range_mm;
        for r in &sip.sonar {
            let i = self.slot[usize::from(r.number)];
            let (Some(g), Some(s)) = (
                self.geom.get(usize::from(i)),
                state.sonar.get_mut(usize::from(i)),
            ) else {
                if !self.warned_sonar {
                    self.warned_sonar = true;
                    tracing::warn!(
                        number = r.number,
                        "SIP carries a sonar the parameter file does not define; ignored"
                    );
                }
                continue;
            };
            let range = conv_range(self.conv, r.range_raw);
            // Reading in the robot frame, then into the global frame.
            let lx = g.x + range * g.cos;
            let ly = g.y + range * g.sin;
            let gx = pose.x_mm + lx * cos_t - ly * sin_t;
            let gy = pose.y_mm + lx * sin_t + ly * cos_t;
            *s = SonarState {
                number: g.number,
                range_mm: Some(range),
                t_s,
                world_mm: Some((gx, gy)),
                fresh: true,
            };
            let d2 = lx * lx + ly * ly;
            let p = RangePoint {
                x_mm: gx,
                y_mm: gy,
                t_s,
            };
            if d2 < max2 {
                state.current.push(p);
            }
            if d2 < cum2 {
                state
                    .cumulative
                    .push_spaced(p, cfg.cumulative_min_spacing_mm);
            }
        }
    }
}

fn conv_range(conv: Conversions, raw: u16) -> f64 {
    conv.range_mm(raw)
}

fn ring(enabled_in_file: bool, file_count: u8, config_count: u8) -> u8 {
    // The firmware's own count wins; otherwise the file's, if the file enables the ring.
    match (config_count, enabled_in_file) {
        (n, _) if n > 0 => n.min(7),
        (_, true) => file_count.min(7),
        _ => 0,
    }
}

fn mask(segments: u8) -> u8 {
    if segments >= 7 {
        0x7F
    } else {
        (1u8 << segments) - 1
    }
}

fn true_pose(s: &SimStat, t_s: f64) -> TruePose {
    TruePose {
        x_mm: f64::from(s.true_x_mm),
        y_mm: f64::from(s.true_y_mm),
        th_deg: f64::from(s.true_th_deg),
        t_s,
    }
}

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;
