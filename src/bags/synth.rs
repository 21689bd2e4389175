//! RosAria messages to the robot's side of a p3d capture.
//!
//! The capture is what a robot would have sent: a SYNC2 RobotId (name "RosAria import",
//! the subclass asked for), a CONFIG saying which sonar arrays the robot has, then one SIP
//! per pose message, encoded with the protocol crate's encoders as the simulator encodes
//! them. Each SIP carries:
//!
//! * x/y/th in raw units: the pose relative to the bag's first pose, in the units that
//!   `p3d map`'s odometry ([`Odometry`]) integrates back. The encoder runs that same
//!   odometry and, of the raw values within one unit of the exact inverse, sends the one
//!   whose integrated pose is nearest the bag's (and, for the heading, the wrap to ±2048
//!   units that does so: 4096 units are not quite a turn), so the map's poses are the bag's within half a raw unit
//!   (0.24 mm, 0.044° on a p3dx) and are the original's exactly when the bag came from a
//!   p3d session that started at raw (0, 0, 0).
//! * only the sonar readings that are new since the previous SIP: RosAria republishes
//!   every transducer's latest echo each cycle, so a reading is new when its range (in
//!   whole mm, RangeConvFactor units) differs from that transducer's previous one. A
//!   transducer that fired and read the same range again cannot be told from a stale one
//!   and is dropped. Ranges come from the points with the robot's sonar geometry: the
//!   point minus the transducer's position, projected on its axis. New readings go in
//!   firing order (front and rear banks in step, cycling on from the transducer after the
//!   last new one), which is the order `p3d map` dates them by.
//! * the bumpers of the latest `bumper_state`.
//!
//! A sonar message belongs to the latest pose message at or before it (RosAria publishes
//! the pose, then the sonar, of one cycle); one before the first pose goes with the first.

use bytes::BytesMut;
use p3d_protocol::capture::{DataRecord, Direction};
use p3d_protocol::odometry::Odometry;
use p3d_protocol::packet::sip::{flag_bits, stall_bits};
use p3d_protocol::packet::{ConfigPacket, RobotId, Sip, SipTail, SonarReading};
use p3d_protocol::params::{RobotParams, SonarUnit};
use p3d_protocol::units::{fix_angle_deg, Conversions};
use p3d_protocol::ServerPacket;

use super::{BagMessage, Payload};

/// The RobotId name of an imported bag.
pub const IMPORT_NAME: &str = "RosAria import";

/// What the synthesis did, counted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SynthStats {
    /// SIPs written (one per pose message).
    pub sips: u64,
    /// Sonar messages read.
    pub sonar_msgs: u64,
    /// Bumper messages read.
    pub bumper_msgs: u64,
    /// Readings new in their message (written).
    pub new_readings: u64,
    /// Readings that repeat the transducer's previous range (stale, dropped).
    pub stale_readings: u64,
    /// Points at the origin (no reading yet, or no such transducer).
    pub empty_points: u64,
    /// Points that lie on no transducer's axis, or behind it.
    pub unmatched_points: u64,
    /// Pose steps too long for one SIP (over 0x1000 units), clamped.
    pub pose_jumps: u64,
    /// Whether the rear array was found (any rear point other than the origin).
    pub rear_array: bool,
}

/// Makes the capture records (robot to client, connection 1) for `msgs` in log-time
/// order, with the geometry and units of `params` and `subclass` as the robot's name.
pub fn synthesise(
    msgs: &[BagMessage],
    params: &RobotParams,
    subclass: &str,
) -> (Vec<DataRecord>, SynthStats) {
    let mut stats = SynthStats {
        rear_array: has_rear_array(msgs, &params.sonar),
        ..SynthStats::default()
    };
    let t0 = msgs.first().map_or(0, |m| m.log_time_ns);
    let secs = |ns: u64| ns.saturating_sub(t0) as f64 * 1e-9;
    let mut records = Vec::with_capacity(msgs.len() / 2 + 2);
    records.extend(packet_record(
        0.0,
        ServerPacket::RobotId(RobotId {
            name: IMPORT_NAME.into(),
            class: "Pioneer".into(),
            subclass: subclass.into(),
        }),
    ));
    records.extend(packet_record(
        0.0,
        ServerPacket::Config(ConfigPacket {
            robot_type: "Pioneer".into(),
            subtype: subclass.into(),
            name: IMPORT_NAME.into(),
            sip_cycle_ms: 100,
            front_sonar: 1,
            rear_sonar: u8::from(stats.rear_array),
            ..ConfigPacket::default()
        }),
    ));
    let mut pose_enc = PoseEncoder::new(params.conversions());
    let mut sonar = SonarTracker::new(params);
    let mut bumpers = 0u16;
    // The pose waiting for the sonar of its cycle.
    let mut pending: Option<(f64, (u16, u16, i16))> = None;
    for m in msgs {
        match &m.payload {
            Payload::Pose { x_m, y_m, yaw } => {
                if let Some((t, raw)) = pending.take() {
                    records.extend(packet_record(t, sip_of(raw, &mut sonar, bumpers)));
                    stats.sips += 1;
                }
                let raw = pose_enc.encode(x_m * 1000.0, y_m * 1000.0, yaw.to_degrees());
                pending = Some((secs(m.log_time_ns), raw));
            }
            Payload::Sonar(points) => {
                stats.sonar_msgs += 1;
                sonar.on_points(points, &mut stats);
            }
            Payload::Bumpers { front, rear } => {
                stats.bumper_msgs += 1;
                bumpers = bumper_bits(front, rear);
            }
        }
    }
    if let Some((t, raw)) = pending.take() {
        records.extend(packet_record(t, sip_of(raw, &mut sonar, bumpers)));
        stats.sips += 1;
    }
    stats.pose_jumps = pose_enc.jumps;
    (records, stats)
}

/// One packet as a capture record; `None` for one the encoder refuses (ours are in range
/// by construction).
fn packet_record(t: f64, p: ServerPacket) -> Option<DataRecord> {
    let mut b = BytesMut::new();
    p.encode(&mut b).ok()?;
    Some(DataRecord {
        t,
        dir: Direction::S2c,
        conn: 1,
        bytes: b.to_vec(),
        line: 0,
    })
}

fn sip_of(raw: (u16, u16, i16), sonar: &mut SonarTracker<'_>, bumpers: u16) -> ServerPacket {
    ServerPacket::Sip(Sip {
        moving: false,
        x_raw: raw.0,
        y_raw: raw.1,
        th_raw: raw.2,
        left_vel_raw: 0,
        right_vel_raw: 0,
        battery_dv: 0,
        stall_bumpers: bumpers,
        control_raw: 0,
        flags: flag_bits::MOTORS | flag_bits::SONAR_ALL,
        compass_raw: 0,
        sonar: sonar.take_new(),
        tail: SipTail::default(),
    })
}

fn bumper_bits(front: &[bool], rear: &[bool]) -> u16 {
    let mut bits = 0;
    for (i, _) in front.iter().enumerate().take(7).filter(|(_, b)| **b) {
        bits |= stall_bits::front_segment(i as u8);
    }
    for (i, _) in rear.iter().enumerate().take(7).filter(|(_, b)| **b) {
        bits |= stall_bits::rear_segment(i as u8);
    }
    bits
}

fn is_empty_point(p: &[f32; 3]) -> bool {
    p.iter().all(|v| *v == 0.0)
}

/// Whether any message has a point of a rear transducer (8-15) away from the origin.
fn has_rear_array(msgs: &[BagMessage], units: &[SonarUnit]) -> bool {
    let rear: Vec<&SonarUnit> = units.iter().filter(|u| u.number >= 8).collect();
    !rear.is_empty()
        && msgs.iter().any(|m| match &m.payload {
            Payload::Sonar(points) => points.iter().enumerate().any(|(i, p)| {
                !is_empty_point(p)
                    && match_unit(units, points.len(), i, p).is_some_and(|(u, _)| u.number >= 8)
            }),
            _ => false,
        })
}

/// The transducer a point belongs to and its range (mm): by index when the cloud has one
/// point per transducer (RosAria's layout), else the transducer on whose axis it lies.
fn match_unit<'a>(
    units: &'a [SonarUnit],
    n_points: usize,
    index: usize,
    p: &[f32; 3],
) -> Option<(&'a SonarUnit, f64)> {
    let (x, y) = (f64::from(p[0]) * 1000.0, f64::from(p[1]) * 1000.0);
    let along = |u: &SonarUnit| {
        let (s, c) = u.heading_deg.to_radians().sin_cos();
        let (dx, dy) = (x - u.x_mm, y - u.y_mm);
        (dx * c + dy * s, (-dx * s + dy * c).abs())
    };
    if n_points == units.len() {
        let u = units.get(index)?;
        let (range, _) = along(u);
        return (range >= 0.0).then_some((u, range));
    }
    // A point on a transducer's axis is within a few µm of it (f32 metres); 5 mm spares
    // rounding in whatever wrote the bag.
    units
        .iter()
        .map(|u| (u, along(u)))
        .filter(|(_, (range, off))| *range >= 0.0 && *off < 5.0)
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map(|(u, (range, _))| (u, range))
}

/// Which readings of each message are new.
struct SonarTracker<'a> {
    units: &'a [SonarUnit],
    range_conv: f64,
    /// Previous range (raw units) per transducer number.
    previous: [Option<u16>; 32],
    /// New since the last SIP, by transducer number.
    fresh: Vec<SonarReading>,
    /// The firing slot (0-7) after the last new reading.
    next_slot: u8,
}

impl<'a> SonarTracker<'a> {
    fn new(params: &'a RobotParams) -> Self {
        Self {
            units: &params.sonar,
            range_conv: params.range_conv_factor.max(1e-9),
            previous: [None; 32],
            fresh: Vec::new(),
            next_slot: 0,
        }
    }

    fn on_points(&mut self, points: &[[f32; 3]], stats: &mut SynthStats) {
        for (i, p) in points.iter().enumerate() {
            if is_empty_point(p) {
                stats.empty_points += 1;
                continue;
            }
            let Some((u, range_mm)) = match_unit(self.units, points.len(), i, p) else {
                stats.unmatched_points += 1;
                continue;
            };
            let raw = (range_mm / self.range_conv)
                .round()
                .clamp(0.0, f64::from(u16::MAX)) as u16;
            let Some(prev) = self.previous.get_mut(usize::from(u.number)) else {
                stats.unmatched_points += 1;
                continue;
            };
            if *prev == Some(raw) {
                stats.stale_readings += 1;
                continue;
            }
            *prev = Some(raw);
            stats.new_readings += 1;
            // Two readings of one transducer before a SIP: the newer stands, as in a SIP.
            match self.fresh.iter_mut().find(|r| r.number == u.number) {
                Some(r) => r.range_raw = raw,
                None => self.fresh.push(SonarReading {
                    number: u.number,
                    range_raw: raw,
                }),
            }
        }
    }

    /// The new readings in firing order, and forgets them.
    fn take_new(
        &mut self,
    ) -> arrayvec::ArrayVec<SonarReading, { p3d_protocol::packet::sip::MAX_SONAR_PER_SIP }> {
        let start = self.next_slot;
        let key = |r: &SonarReading| ((r.number % 8 + 8 - start) % 8, r.number);
        self.fresh.sort_by_key(key);
        if let Some(last) = self.fresh.last() {
            self.next_slot = (last.number % 8 + 1) % 8;
        }
        self.fresh
            .drain(..)
            .take(p3d_protocol::packet::sip::MAX_SONAR_PER_SIP)
            .collect()
    }
}

/// Chooses raw x/y/th whose integration by [`Odometry`] is nearest the wanted poses.
struct PoseEncoder {
    conv: Conversions,
    odo: Odometry,
    /// Unwrapped raw x, y; raw th as sent.
    last: Option<(i64, i64, i16)>,
    /// The first pose (mm, mm, deg): the capture's origin.
    origin: (f64, f64, f64),
    jumps: u64,
}

impl PoseEncoder {
    fn new(conv: Conversions) -> Self {
        Self {
            conv,
            odo: Odometry::new(conv),
            last: None,
            origin: (0.0, 0.0, 0.0),
            jumps: 0,
        }
    }

    fn encode(&mut self, x_mm: f64, y_mm: f64, th_deg: f64) -> (u16, u16, i16) {
        let Some((lx, ly, lth)) = self.last else {
            self.origin = (x_mm, y_mm, th_deg);
            self.last = Some((0, 0, 0));
            self.odo.on_sip(0, 0, 0);
            return (0, 0, 0);
        };
        // The wanted pose in the frame of the first one (exact when that is the origin).
        let (ox, oy, oth) = self.origin;
        let (s, c) = oth.to_radians().sin_cos();
        let (dx, dy) = (x_mm - ox, y_mm - oy);
        let gx = c * dx + s * dy;
        let gy = -s * dx + c * dy;
        let gth = fix_angle_deg(th_deg - oth);
        let e = self.odo.encoder_pose();
        let mut jumped = false;
        let mut axis = |last: i64, at: f64, want: f64| -> i64 {
            let r =
                ((want / self.conv.dist_conv).round() as i64).clamp(last - 0x1000, last + 0x1000);
            if (r - last).abs() == 0x1000 {
                jumped = true;
            }
            (r - 1..=r + 1)
                .filter(|v| (v - last).abs() <= 0x1000)
                .min_by(|a, b| {
                    let err = |v: &i64| (at + self.conv.dist_mm((v - last) as f64) - want).abs();
                    err(a).total_cmp(&err(b))
                })
                .unwrap_or(r)
        };
        let nx = axis(lx, e.x_mm, gx);
        let ny = axis(ly, e.y_mm, gy);
        if jumped {
            self.jumps += 1;
        }
        // 4096 units are not exactly a turn (AngleConvFactor 0.00153 rad: 359.07 deg), so
        // the raw value across the ±2048 wrap is not the one next to it: try the step with
        // and without a turn either way, and keep the one the odometry lands nearest.
        let unit_deg = self.conv.angle_deg(1.0);
        let want = fix_angle_deg(gth - e.th_deg);
        let mut best: Option<(f64, i16)> = None;
        for turns in [0.0, -360.0, 360.0] {
            let q0 = ((want + turns) / unit_deg).round() as i64;
            for q in q0 - 1..=q0 + 1 {
                let Ok(cand) = i16::try_from(i64::from(lth) + q) else {
                    continue;
                };
                let th = fix_angle_deg(
                    e.th_deg
                        + self
                            .conv
                            .angle_deg(f64::from(i32::from(cand) - i32::from(lth))),
                );
                let err = fix_angle_deg(th - gth).abs();
                if best.is_none_or(|(b, _)| err < b) {
                    best = Some((err, cand));
                }
            }
        }
        let nth = best.map_or(lth, |(_, v)| v);
        self.last = Some((nx, ny, nth));
        let raw = ((nx & 0x7FFF) as u16, (ny & 0x7FFF) as u16, nth);
        self.odo.on_sip(raw.0, raw.1, raw.2);
        raw
    }
}
