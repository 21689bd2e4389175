//! Building a map from a robot's byte stream: the same code live (fed by the client's
//! recording tap) and offline (fed by a recording file), so both give the same map.
//!
//! Each SIP gives the robot's odometric pose (ARIA's integrator), the compass, and the sonar
//! readings taken since the previous SIP. A reading's time is estimated from the firing
//! schedule: a SIP that carries every transducer the robot has is a snapshot taken when it
//! was sent (what MobileSim does); otherwise each array the robot has fired one transducer
//! every 40 ms, in order, the last firing just before the SIP (two readings per firing with
//! both arrays, one with the front array only). The robot pose at that time is interpolated
//! between the two SIPs around it, and the transducer pose follows from the parameter file's
//! geometry.
//!
//! Which sensor model reads the sonar (a ray for simulators that trace one, a beam for real
//! sonar) and which arrays the robot has come from the stream itself ([`source`]). Two
//! defences against what real sonar does beyond the models: fixed-range artefacts are
//! recognised and dropped ([`artefact`]), and an echo whose acoustic axis crosses a cell the
//! map already holds for certain well before its range is taken for a multipath echo (a
//! glancing reflection that came back off something farther away) and not used
//! ([`ContradictionConfig`]).
//!
//! The map is in the frame of the first pose used: the robot's pose at the first SIP is
//! (0, 0, 0), whether poses come from odometry or (`--pose true`) from a simulator's SIMSTAT.
//!
//! The pipeline's steps (pose per reading, firing-order timing, sensor model choice, the
//! multipath test) all read and write the builder's state, so they stay here; the
//! self-contained parts are split off ([`artefact`], [`source`]), its settings and errors are
//! in `builder/config.rs` and the tests in `builder/tests.rs`.

pub mod artefact;
mod config;
pub mod source;

pub use self::config::{ContradictionConfig, MapBuildConfig, MapBuildError, PoseSource};

use nalgebra::{Isometry2, Point2, Vector2};
use p3d_protocol::capture::{DataRecord, Direction};
use p3d_protocol::odometry::{Odometry, PoseMm};
use p3d_protocol::packet::{ServerPacket, SimStat, Sip, SonarReading};
use p3d_protocol::params::{RobotParams, SonarUnit};
use p3d_protocol::units::fix_angle_deg;
use p3d_protocol::PacketDecoder;
use serde::Serialize;

use self::artefact::ArtefactDetector;
pub use self::source::SonarModelChoice;
use self::source::SonarSource;
use super::compass::HeadingEstimator;
use crate::mapping::{
    new_updater_with, GeometryError, GridGeometry, MapUpdater, Method, ScanReading, SonarModelKind,
    SonarObservation, SonarScan, ThesisConfig, ThesisLogLine, ThesisUpdater,
};

/// The update rule in use; the thesis method is kept by type for its text log.
enum Updater {
    Thesis(Box<ThesisUpdater>),
    Other(Box<dyn MapUpdater + Send>),
}

impl Updater {
    fn get(&self) -> &(dyn MapUpdater + Send) {
        match self {
            Self::Thesis(t) => t.as_ref(),
            Self::Other(b) => b.as_ref(),
        }
    }

    fn get_mut(&mut self) -> &mut (dyn MapUpdater + Send) {
        match self {
            Self::Thesis(t) => t.as_mut(),
            Self::Other(b) => b.as_mut(),
        }
    }
}

/// One point of the robot's path in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathPoint {
    /// Seconds (the stream's clock).
    pub t: f64,
    /// mm
    pub x_mm: f64,
    /// mm
    pub y_mm: f64,
    /// degrees
    pub th_deg: f64,
    /// Compass byte of that SIP, degrees.
    pub compass_deg: f64,
}

/// Counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct BuildStats {
    /// SIPs used.
    pub sips: u64,
    /// Sonar readings integrated.
    pub readings: u64,
    /// Readings with no echo (max range).
    pub no_echo: u64,
    /// Frames that did not parse.
    pub parse_errors: u64,
    /// Readings dropped as fixed-range artefacts.
    pub artefacts: u64,
    /// Echoes dropped as multipath (their axis crosses a certain cell well before them).
    pub contradicted: u64,
    /// Readings of range 0 (no reading at all) or from a transducer the parameters lack.
    pub invalid: u64,
    /// SIPs skipped with `--pose true` because no SIMSTAT had come yet.
    pub no_true_pose: u64,
    /// The sensor model the readings were read with (once known).
    pub sonar_model: Option<SonarModelKind>,
}

/// A SIP whose readings wait for the sonar model to be known.
#[derive(Debug, Clone)]
struct HeldSip {
    t: f64,
    pose: PoseMm,
    prev: Option<(f64, PoseMm)>,
    compass_raw: u8,
    sonar: Vec<SonarReading>,
}

/// A map under construction.
pub struct MapBuilder {
    cfg: MapBuildConfig,
    /// For bytes fed offline ([`MapBuilder::on_record`]); the connection the bytes came on
    /// and the time of its last record.
    decoder: PacketDecoder,
    decoding: Option<(u32, f64)>,
    params: RobotParams,
    odo: Option<Odometry>,
    heading: HeadingEstimator,
    updater: Updater,
    last: Option<(f64, PoseMm)>,
    latest: Vec<Option<f64>>,
    path: Vec<PathPoint>,
    stats: BuildStats,
    thesis_log: Vec<ThesisLogLine>,
    source: SonarSource,
    artefacts: ArtefactDetector,
    held: Vec<HeldSip>,
    /// The latest SIMSTAT pose (world frame) and the first one used (the map origin).
    true_pose: Option<PoseMm>,
    true_origin: Option<Isometry2<f64>>,
    /// Transducers that reported at least once (bit n = sonar n).
    seen_sonar: u64,
}

impl std::fmt::Debug for MapBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MapBuilder")
            .field("method", &self.cfg.method)
            .field("stats", &self.stats)
            .finish()
    }
}

impl MapBuilder {
    /// A builder. Until the robot's SYNC2 reply names its subclass, a p3dx is assumed.
    pub fn new(cfg: MapBuildConfig) -> Result<Self, GeometryError> {
        let geometry = GridGeometry::new(cfg.resolution_mm, Point2::origin())?;
        let updater = match cfg.method {
            Method::Thesis => Updater::Thesis(Box::new(ThesisUpdater::new(
                geometry,
                ThesisConfig {
                    accept_above: cfg.thesis_accept_above,
                    ..ThesisConfig::default()
                },
            ))),
            m => Updater::Other(new_updater_with(m, geometry, &cfg.updaters)),
        };
        let params = cfg.params.clone().unwrap_or_else(RobotParams::p3dx);
        Ok(Self {
            updater,
            heading: HeadingEstimator::new(cfg.heading, cfg.calibration.clone()),
            source: SonarSource::new(cfg.sonar_model),
            artefacts: ArtefactDetector::new(cfg.artefacts),
            cfg,
            decoder: PacketDecoder::new(),
            decoding: None,
            params,
            odo: None,
            last: None,
            latest: vec![None; 256],
            path: Vec::new(),
            stats: BuildStats::default(),
            thesis_log: Vec::new(),
            held: Vec::new(),
            true_pose: None,
            true_origin: None,
            seen_sonar: 0,
        })
    }

    /// Feeds one record of a capture; only robot-to-client bytes matter. Each connection's
    /// bytes are decoded on their own and ended as the live client ends them (see
    /// [`p3d_protocol::capture::for_each_frame`]), so a recording gives the packets the live
    /// stream gave.
    pub fn on_record(&mut self, rec: &DataRecord) {
        if rec.dir != Direction::S2c {
            return;
        }
        if self.decoding.is_some_and(|(conn, _)| conn != rec.conn) {
            self.end_bytes();
        }
        self.decoding = Some((rec.conn, rec.t));
        self.on_bytes(rec.t, &rec.bytes);
    }

    /// Feeds bytes the robot sent, received at time `t` (seconds).
    pub fn on_bytes(&mut self, t: f64, bytes: &[u8]) {
        let mut d = std::mem::take(&mut self.decoder);
        d.push(bytes, |p| self.on_parsed(t, p));
        self.decoder = d;
    }

    /// The bytes fed so far end (a connection closed): packets behind incomplete frame
    /// candidates are decoded, with the time of the last bytes.
    fn end_bytes(&mut self) {
        let t = self.decoding.take().map_or(0.0, |(_, t)| t);
        let mut d = std::mem::take(&mut self.decoder);
        d.finish(|p| self.on_parsed(t, p));
    }

    /// One item of a live client's decoded stream ([`crate::client::stream`]).
    pub fn on_timed(&mut self, item: &crate::client::Timed) {
        if let crate::client::StreamItem::Packet(p) = &item.item {
            self.on_packet(item.t, p);
        }
    }

    fn on_parsed(&mut self, t: f64, p: Result<ServerPacket, p3d_protocol::ParseError>) {
        match p {
            Ok(p) => self.on_packet(t, &p),
            Err(_) => self.stats.parse_errors += 1,
        }
    }

    /// A packet the robot sent, received at time `t` (seconds).
    pub fn on_packet(&mut self, t: f64, p: &ServerPacket) {
        match p {
            ServerPacket::RobotId(id) => {
                // A new session: its odometry starts again.
                self.flush_held(SonarModelKind::Ray);
                self.params = self
                    .cfg
                    .params
                    .clone()
                    .unwrap_or_else(|| RobotParams::for_subclass(&id.subclass));
                self.source.on_robot_id(id);
                self.odo = None;
                self.last = None;
                self.true_pose = None;
            }
            ServerPacket::Config(c) => self.source.on_config(c),
            ServerPacket::SimInfo(info) => {
                self.source.on_sim_info(info);
                self.release_held();
            }
            ServerPacket::SimStat(s) => self.true_pose = Some(true_pose_of(s)),
            ServerPacket::Sip(sip) => {
                let odo = self
                    .odo
                    .get_or_insert_with(|| Odometry::new(self.params.conversions()));
                odo.on_sip(sip.x_raw, sip.y_raw, sip.th_raw);
                let pose = odo.pose();
                self.on_sip(t, sip, pose);
            }
            _ => {}
        }
    }

    fn on_sip(&mut self, t: f64, sip: &Sip, odo_pose: PoseMm) {
        let pose = match self.cfg.pose {
            PoseSource::Odometry => {
                let th = self.heading.heading(odo_pose.th_deg, sip.compass_raw);
                PoseMm::new(odo_pose.x_mm, odo_pose.y_mm, th)
            }
            PoseSource::True => {
                let Some(world) = self.true_pose else {
                    self.stats.no_true_pose += 1;
                    return;
                };
                let origin = *self.true_origin.get_or_insert_with(|| to_isometry(&world));
                from_isometry(&(origin.inverse() * to_isometry(&world)))
            }
        };
        let prev = self.last.replace((t, pose));
        self.stats.sips += 1;
        self.path.push(PathPoint {
            t,
            x_mm: pose.x_mm,
            y_mm: pose.y_mm,
            th_deg: pose.th_deg,
            compass_deg: p3d_protocol::units::compass_deg(sip.compass_raw),
        });
        let held = HeldSip {
            t,
            pose,
            prev,
            compass_raw: sip.compass_raw,
            sonar: sip.sonar.iter().copied().collect(),
        };
        self.held.push(held);
        self.release_held();
    }

    /// Integrates the held SIPs if the sonar model is known by now.
    fn release_held(&mut self) {
        if let Some(kind) = self.source.kind(self.held.len()) {
            self.flush_held(kind);
        }
    }

    fn flush_held(&mut self, kind: SonarModelKind) {
        if self.held.is_empty() {
            return;
        }
        if self.stats.sonar_model.is_none() {
            tracing::debug!(
                model = kind.name(),
                "sonar readings read with the {} model",
                kind.name()
            );
        }
        self.stats.sonar_model = Some(kind);
        // Once decided (a SIMINFO came, or the wait ran out), it stays so for the session.
        self.source.settle(kind);
        for h in std::mem::take(&mut self.held) {
            self.integrate_sip(&h, kind);
        }
    }

    fn integrate_sip(&mut self, h: &HeldSip, kind: SonarModelKind) {
        let (t, pose, prev) = (h.t, h.pose, h.prev);
        let conv = self.params.conversions();
        let n = h.sonar.len();
        let fitted = self
            .params
            .sonar
            .iter()
            .filter(|u| self.source.has_transducer(u.number))
            .count()
            .max(1);
        let snapshot = n >= fitted && n > 0;
        let banks = self.source.banks();
        let firings = n.div_ceil(banks);
        let trusted = match (kind, self.cfg.method) {
            (SonarModelKind::Ray, _) => self.cfg.max_trusted_ray_range_mm,
            (SonarModelKind::Beam, Method::Himm) => self.cfg.max_trusted_axis_range_mm,
            (SonarModelKind::Beam, _) => self.cfg.max_trusted_range_mm,
        };
        let mut readings = Vec::with_capacity(n + 2);
        for (i, r) in h.sonar.iter().enumerate() {
            let Some(unit) = self.params.sonar_unit(r.number).copied() else {
                self.stats.invalid += 1;
                continue;
            };
            if r.range_raw == 0 {
                self.stats.invalid += 1;
                continue;
            }
            self.seen_sonar |= 1u64 << r.number.min(63);
            let measured = conv.range_mm(r.range_raw);
            if let Some(slot) = self.latest.get_mut(usize::from(r.number)) {
                *slot = Some(measured);
            }
            // Artefacts are judged on every reading short of the no-echo range, so one
            // beyond the trusted range is not used as "no echo" either.
            if measured < self.cfg.sonar_max_range_mm
                && self
                    .artefacts
                    .observe(r.range_raw, r.number, pose.x_mm, pose.y_mm, fitted)
            {
                self.stats.artefacts += 1;
                continue;
            }
            let range = if measured > trusted {
                self.cfg.sonar_max_range_mm
            } else {
                measured
            };
            let echo = range < self.cfg.sonar_max_range_mm;
            let age = if snapshot {
                0.0
            } else {
                (firings - 1 - i / banks) as f64 * self.cfg.fire_period_s
            };
            self.stats.readings += 1;
            if !echo {
                self.stats.no_echo += 1;
                if !self.cfg.use_no_echo && self.cfg.method != Method::Thesis {
                    continue;
                }
            }
            let at = interpolate(prev, (t, pose), t - age);
            let obs = self.observation(&at, &unit, range).with_kind(kind);
            if echo && self.contradicted(&obs) {
                self.stats.contradicted += 1;
                continue;
            }
            readings.push(ScanReading {
                sonar: usize::from(r.number),
                obs,
            });
        }
        let robot_pose = to_isometry(&pose);
        let compass = Some(
            self.cfg
                .calibration
                .apply(p3d_protocol::units::compass_deg(h.compass_raw)),
        );
        if self.cfg.method == Method::Thesis {
            // The thesis program read sonar 7 and 8 with getSonarRange every cycle: the
            // latest reading of each, however old. Supply them when this SIP has none.
            for number in [7u8, 8] {
                let present = readings.iter().any(|r| r.sonar == usize::from(number));
                if let (false, Some(Some(range)), Some(unit)) = (
                    present,
                    self.latest.get(usize::from(number)).copied(),
                    self.params.sonar_unit(number).copied(),
                ) {
                    readings.push(ScanReading {
                        sonar: usize::from(number),
                        obs: self.observation(&pose, &unit, range).with_kind(kind),
                    });
                }
            }
        }
        self.updater.get_mut().integrate_scan(&SonarScan {
            robot_pose,
            compass_deg: compass,
            readings: &readings,
        });
        if let Updater::Thesis(u) = &mut self.updater {
            self.thesis_log.extend(u.take_log());
        }
    }

    /// Whether `obs`'s acoustic axis (and, for a beam, two lines beside it) crosses a
    /// certain cell well before its echo.
    fn contradicted(&self, obs: &SonarObservation) -> bool {
        let c = self.cfg.contradiction;
        // Not for the thesis method (its own 200-1500 mm gate) nor HIMM, whose +3/-1 rule
        // already lets a wall outlast a few crossing echoes: on the textbook sonar the test
        // cost HIMM 0.01-0.03 precision.
        if !c.enabled || matches!(self.cfg.method, Method::Thesis | Method::Himm) {
            return false;
        }
        let confirmed = c.confirmed_above.unwrap_or(match self.cfg.method {
            Method::DempsterShafer => 0.99,
            _ => 0.9,
        });
        let map = self.updater.get();
        let geom = map.geometry();
        let end = obs.range_mm - c.margin_mm;
        // A quarter cell: a line that passes a cell's centre within half a cell crosses it
        // over at least this much.
        let step = 0.25 * geom.resolution_mm();
        let spread = c.spread_deg.to_radians();
        let lines: &[f64] = if obs.kind == SonarModelKind::Beam && spread > 0.0 {
            &[0.0, 1.0, -1.0]
        } else {
            &[0.0]
        };
        lines.iter().any(|k| {
            let pose = obs.sensor_pose_world * Isometry2::rotation(k * spread);
            let mut last = None;
            let mut d = step;
            while d < end {
                if let Some(cell) = geom.world_to_cell(pose * Point2::new(d, 0.0)) {
                    if last != Some(cell) {
                        last = Some(cell);
                        if map.occupancy(cell).is_some_and(|o| o > confirmed) {
                            return true;
                        }
                    }
                }
                d += step;
            }
            false
        })
    }

    fn observation(&self, robot: &PoseMm, unit: &SonarUnit, range_mm: f64) -> SonarObservation {
        let sensor = Isometry2::new(
            Vector2::new(unit.x_mm, unit.y_mm),
            unit.heading_deg.to_radians(),
        );
        SonarObservation::from_robot(
            &to_isometry(robot),
            &sensor,
            range_mm,
            self.cfg.sonar_max_range_mm,
        )
    }

    /// Ends the stream: readings still waiting for a simulator's SIMINFO are read with the
    /// ray model. Then says whether the map is usable, and if not, why.
    pub fn finish(&mut self) -> Result<(), MapBuildError> {
        self.end_bytes();
        self.flush_held(SonarModelKind::Ray);
        self.check()
    }

    /// Whether what has been fed so far makes a usable map (see [`MapBuildError`]).
    pub fn check(&self) -> Result<(), MapBuildError> {
        let s = &self.stats;
        if self.cfg.pose == PoseSource::True && self.true_origin.is_none() {
            return Err(MapBuildError::NoTruePose);
        }
        if s.sips == 0 {
            return Err(MapBuildError::NoSips);
        }
        if self.cfg.method == Method::Thesis {
            for sonar in [7u8, 8] {
                let why = if !self.source.has_transducer(sonar) {
                    Some("does not have (its CONFIG reports no rear sonar array)")
                } else if self.seen_sonar & (1 << sonar) == 0 {
                    Some("never reported")
                } else {
                    None
                };
                if let Some(why) = why {
                    return Err(MapBuildError::MissingSonar {
                        method: Method::Thesis,
                        sonar,
                        why,
                    });
                }
            }
        }
        if self.map().known_bounds().is_none() {
            return Err(MapBuildError::EmptyMap {
                readings: s.readings,
                no_echo: s.no_echo,
                artefacts: s.artefacts,
                contradicted: s.contradicted,
            });
        }
        Ok(())
    }

    /// Raw range values recognised as artefacts so far.
    pub fn artefact_ranges(&self) -> &[u16] {
        self.artefacts.flagged()
    }

    /// Whether the robot has its rear sonar array, as far as the stream told.
    pub fn has_rear_sonar(&self) -> bool {
        self.source.rear_array
    }

    /// The map so far.
    pub fn map(&self) -> &(dyn MapUpdater + Send) {
        self.updater.get()
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.cfg.method
    }

    /// The robot's path so far, map frame.
    pub fn path(&self) -> &[PathPoint] {
        &self.path
    }

    /// Counters.
    pub fn stats(&self) -> BuildStats {
        self.stats
    }

    /// The thesis method's text log (`P x' y' th compass s7 s8 a x y` per accepted point).
    pub fn thesis_log(&self) -> &[ThesisLogLine] {
        &self.thesis_log
    }
}

/// SIMSTAT's true pose, heading normalised (MobileSim sends it accumulated: 5,130 for 90°).
fn true_pose_of(s: &SimStat) -> PoseMm {
    PoseMm::new(
        f64::from(s.true_x_mm),
        f64::from(s.true_y_mm),
        fix_angle_deg(f64::from(s.true_th_deg)),
    )
}

fn from_isometry(iso: &Isometry2<f64>) -> PoseMm {
    let t = iso.translation.vector;
    PoseMm::new(t.x, t.y, iso.rotation.angle().to_degrees())
}

fn to_isometry(p: &PoseMm) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(p.x_mm, p.y_mm), p.th_deg.to_radians())
}

/// The pose at time `at` between two SIPs (linear in x, y and the shorter way in θ).
fn interpolate(prev: Option<(f64, PoseMm)>, cur: (f64, PoseMm), at: f64) -> PoseMm {
    let Some((t0, p0)) = prev else { return cur.1 };
    let (t1, p1) = cur;
    if t1 <= t0 || at >= t1 {
        return p1;
    }
    let f = ((at - t0) / (t1 - t0)).clamp(0.0, 1.0);
    PoseMm::new(
        p0.x_mm + f * (p1.x_mm - p0.x_mm),
        p0.y_mm + f * (p1.y_mm - p0.y_mm),
        fix_angle_deg(p0.th_deg + f * fix_angle_deg(p1.th_deg - p0.th_deg)),
    )
}

#[cfg(test)]
mod tests;
