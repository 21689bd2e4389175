//! Building a map from a robot's byte stream: the same code live (fed by the client's
//! recording tap) and offline (fed by a recording file), so both give the same map.
//!
//! Each SIP gives the robot's odometric pose (ARIA's integrator), the compass, and the sonar
//! readings taken since the previous SIP. A reading's time is estimated from the firing
//! schedule: a SIP that carries every transducer is a snapshot taken when it was sent (what
//! MobileSim does); otherwise readings came in pairs, one per bank, every 40 ms, the last
//! pair just before the SIP. The robot pose at that time is interpolated between the two
//! SIPs around it, and the transducer pose follows from the parameter file's geometry.
//!
//! The map is in the odometric frame: the robot's pose at the first SIP is (0, 0, 0).

use nalgebra::{Isometry2, Point2, Vector2};
use p3d_protocol::capture::{DataRecord, Direction};
use p3d_protocol::odometry::{Odometry, PoseMm};
use p3d_protocol::packet::{ServerPacket, Sip};
use p3d_protocol::params::{RobotParams, SonarUnit};
use p3d_protocol::units::fix_angle_deg;
use p3d_protocol::FrameDecoder;
use serde::Serialize;

use super::compass::{CompassCalibration, HeadingEstimator, HeadingSource};
use crate::mapping::{
    new_updater, GeometryError, GridGeometry, MapUpdater, Method, ScanReading, SonarObservation,
    SonarScan, ThesisConfig, ThesisLogLine, ThesisUpdater,
};

/// How a map is built.
#[derive(Debug, Clone)]
pub struct MapBuildConfig {
    /// Update rule.
    pub method: Method,
    /// Cell size, mm.
    pub resolution_mm: f64,
    /// Heading source.
    pub heading: HeadingSource,
    /// Compass calibration (identity when absent).
    pub calibration: CompassCalibration,
    /// Range a sonar reports for "no echo", mm.
    pub sonar_max_range_mm: f64,
    /// Echoes from farther than this are used as "no echo" (free space only, up to each
    /// rule's free-space limit): at 3 m a 30° beam is 1.6 m wide, so a far echo says little
    /// about where the obstacle is, and marking its whole arc occupied costs more precision
    /// than it gains recall. The thesis used only echoes below 1.5 m.
    pub max_trusted_range_mm: f64,
    /// Use "no echo" readings as evidence of free space. Off by default: a sonar that hears
    /// nothing has usually met a smooth wall at a glancing angle and had its pulse reflected
    /// away (specular reflection), so its silence says nothing about the space in its cone,
    /// and treating it as free erases walls the other readings found.
    pub use_no_echo: bool,
    /// Time between two firings of one sonar bank, s.
    pub fire_period_s: f64,
    /// The thesis method's acceptance threshold on the fused P. The thesis text says 0.5;
    /// its code says 0.95, which with the code's bugs fixed accepts nothing (see
    /// [`crate::mapping::thesis`]).
    pub thesis_accept_above: f64,
}

impl Default for MapBuildConfig {
    fn default() -> Self {
        Self {
            method: Method::LogOdds,
            resolution_mm: 50.0,
            heading: HeadingSource::Odometry,
            calibration: CompassCalibration::identity(),
            sonar_max_range_mm: 5000.0,
            max_trusted_range_mm: 3000.0,
            use_no_echo: false,
            fire_period_s: 0.040,
            thesis_accept_above: ThesisConfig::as_written().accept_above,
        }
    }
}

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
}

/// A map under construction.
pub struct MapBuilder {
    cfg: MapBuildConfig,
    decoder: FrameDecoder,
    params: RobotParams,
    odo: Option<Odometry>,
    heading: HeadingEstimator,
    updater: Updater,
    last: Option<(f64, PoseMm)>,
    latest: Vec<Option<f64>>,
    path: Vec<PathPoint>,
    stats: BuildStats,
    thesis_log: Vec<ThesisLogLine>,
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
            m => Updater::Other(new_updater(m, geometry)),
        };
        Ok(Self {
            updater,
            heading: HeadingEstimator::new(cfg.heading, cfg.calibration.clone()),
            cfg,
            decoder: FrameDecoder::new(),
            params: RobotParams::p3dx(),
            odo: None,
            last: None,
            latest: vec![None; 256],
            path: Vec::new(),
            stats: BuildStats::default(),
            thesis_log: Vec::new(),
        })
    }

    /// Feeds one record of a capture; only robot-to-client bytes matter.
    pub fn on_record(&mut self, rec: &DataRecord) {
        if rec.dir == Direction::S2c {
            self.on_bytes(rec.t, &rec.bytes);
        }
    }

    /// Feeds bytes the robot sent, received at time `t` (seconds).
    pub fn on_bytes(&mut self, t: f64, bytes: &[u8]) {
        self.decoder.push(bytes);
        while let Some(frame) = self.decoder.next_frame() {
            match ServerPacket::parse(frame) {
                Ok(ServerPacket::RobotId(id)) => {
                    // A new session: its odometry starts again.
                    self.params = RobotParams::for_subclass(&id.subclass);
                    self.odo = None;
                    self.last = None;
                }
                Ok(ServerPacket::Sip(sip)) => {
                    let odo = self
                        .odo
                        .get_or_insert_with(|| Odometry::new(self.params.conversions()));
                    odo.on_sip(sip.x_raw, sip.y_raw, sip.th_raw);
                    let pose = odo.pose();
                    self.on_sip(t, &sip, pose);
                }
                Ok(_) => {}
                Err(_) => self.stats.parse_errors += 1,
            }
        }
    }

    fn on_sip(&mut self, t: f64, sip: &Sip, odo_pose: PoseMm) {
        let th = self.heading.heading(odo_pose.th_deg, sip.compass_raw);
        let pose = PoseMm::new(odo_pose.x_mm, odo_pose.y_mm, th);
        let prev = self.last.replace((t, pose));
        self.stats.sips += 1;
        self.path.push(PathPoint {
            t,
            x_mm: pose.x_mm,
            y_mm: pose.y_mm,
            th_deg: pose.th_deg,
            compass_deg: 2.0 * f64::from(sip.compass_raw),
        });
        let conv = self.params.conversions();
        let n = sip.sonar.len();
        let snapshot = n >= self.params.sonar.len() && n > 0;
        let pairs = n.div_ceil(2);
        let mut readings = Vec::with_capacity(n + 2);
        for (i, r) in sip.sonar.iter().enumerate() {
            let Some(unit) = self.params.sonar_unit(r.number).copied() else {
                continue;
            };
            let measured = conv.range_mm(r.range_raw);
            if let Some(slot) = self.latest.get_mut(usize::from(r.number)) {
                *slot = Some(measured);
            }
            let range = if measured > self.cfg.max_trusted_range_mm {
                self.cfg.sonar_max_range_mm
            } else {
                measured
            };
            let age = if snapshot {
                0.0
            } else {
                (pairs - 1 - i / 2) as f64 * self.cfg.fire_period_s
            };
            self.stats.readings += 1;
            if range >= self.cfg.sonar_max_range_mm {
                self.stats.no_echo += 1;
                if !self.cfg.use_no_echo && self.cfg.method != Method::Thesis {
                    continue;
                }
            }
            let at = interpolate(prev, (t, pose), t - age);
            readings.push(ScanReading {
                sonar: usize::from(r.number),
                obs: self.observation(&at, &unit, range),
            });
        }
        let robot_pose = to_isometry(&pose);
        let compass = Some(self.cfg.calibration.apply(2.0 * f64::from(sip.compass_raw)));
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
                        obs: self.observation(&pose, &unit, range),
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
