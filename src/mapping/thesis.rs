//! The thesis program's own mapping: the two-sonar fusion of appendix 1 `ActionDraw`
//! (thesis section 4.8, eqs. 4.5-4.11).
//!
//! Every cycle, with both right-side sonars 7 and 8 reading inside region I (200 < s < 1500
//! mm), for each one-degree bin `i` from -105 to -76 (the code's `i < -75`) it takes `r`, the
//! nearest buffered sonar point from the robot centre with bearing in (i, i + 1) (ARIA
//! `currentReadingPolar(i, i + 1)`), and `a = |-90 - i|`. With the thesis's sonar offsets
//! (115 mm along, 130 mm across the robot) it computes each sonar's distance and angle to that
//! point, in one of three cases:
//!
//! * obstacle nearer sonar 7 (s7 < s8), eqs. 4.5/4.6: a7 = atan((115 - r sin a)/(r cos a - 130)),
//!   a8 = atan((115 + r sin a)/(r cos a - 130)); the point is at bearing -90 + a;
//! * nearer sonar 8 (s8 < s7), eqs. 4.7/4.8: the same with the signs swapped, bearing -90 - a;
//! * equal (s7 = s8), eqs. 4.9/4.10: a7 = a8 = atan(115/(r - 130)); the point is straight to the
//!   right (bearing -90) at r.
//!
//! If the point is consistent with both readings and inside both beams, P7 and P8 come from
//! eq. 3.1 and are fused with eq. 4.11, P = P7 P8 / (P7 P8 + (1 - P7)(1 - P8)); when P exceeds
//! the acceptance threshold the point's cell is marked occupied and a log line
//! `P x' y' th compass s7 s8 a x y` is produced, as the program appended to `maplab.txt`.
//!
//! Deviations from the C++ (each is a bug fix or a Rust-side necessity):
//!
//! 1. `(r7 = s7) && (r8 = s8)` are assignments, so the test was always true and P7/P8 used the
//!    raw readings. The intent, "this point is what both sonars measured", is implemented as
//!    |r7 - s7| <= `range_tolerance_mm` and |r8 - s8| <= `range_tolerance_mm`.
//! 2. `if (s8 = s7)` is an assignment too: it overwrote s8 and ran the "equal" branch on every
//!    cycle after the other two. Implemented as |s7 - s8| <= `equal_tolerance_mm`, and the
//!    three cases are mutually exclusive (equal is checked first).
//! 3. The equal branch checked `a81 > -15` on the signed angle (always true, a81 is negative):
//!    the intended check is |a8| < 15 degrees, as in the other branches.
//! 4. Degrees and radians: ARIA's `ArMath::sin/cos/atan2` take and return degrees, so the C++
//!    is consistent when read against ARIA (it would not be with `<cmath>`); here all
//!    trigonometry is done in radians and the log reports degrees, as the thesis's did
//!    (`th`, `compass`, `a`).
//! 5. The equal branch rotated x', y' by `t`, the raw compass read once at start-up
//!    (`Draw.setComp(robot.getCompass())`), instead of the heading `th` the other branches use;
//!    here every line uses `th`.
//! 6. An empty polar bin made ARIA return its max range (5000 mm) and the code computed angles
//!    for a point that does not exist; empty bins are skipped here.
//! 7. The first `fprintf` format had no spaces between most fields; every line here is
//!    single-space separated, `%f` style (six decimals).
//! 8. `float` became `f64`.
//!
//! A finding rather than a deviation: with the intended comparisons, R = 5000 mm and the
//! 200..1500 mm gate, P never exceeds about 0.89 (the two sonars cannot both see a point at a
//! small angle and a short range), so the code's threshold of 0.95 accepts nothing; the buggy
//! C++ passed it only because the assignments replaced r7/r8 by the readings. The text of 4.8.1
//! and 4.8.3 says P > 0.5 means "obstacle". [`ThesisConfig::default`] keeps the code's 0.95;
//! [`ThesisConfig::as_written`] uses the text's 0.5 and produces usable maps.

use std::fmt;

use nalgebra::{Isometry2, Point2};
use serde::Serialize;

use super::grid::{CellIndex, CellRect, GridGeometry, OccupancyGrid};
use super::update::{MapUpdater, Method, OccupancyMap, SonarScan, UpdateStats};

/// Number of one-degree polar bins, -105..-76.
pub const BIN_COUNT: usize = 30;
/// Lower bound of the first bin (degrees, robot frame).
pub const FIRST_BIN_DEG: i32 = -105;

/// Parameters of the thesis method; the defaults are the thesis's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ThesisConfig {
    /// R in eq. 3.1 (5000 mm).
    pub max_range_mm: f64,
    /// B, half beam width (15 degrees).
    pub half_beam_deg: f64,
    /// MaxOccupied factor in eq. 3.1; the thesis code used none (1.0).
    pub max_occupied: f64,
    /// Points with fused P strictly above this are occupied (code: 0.95; text: 0.5).
    pub accept_above: f64,
    /// Both readings must satisfy `gate_min_mm < s < gate_max_mm` (region I: 200..1500).
    pub gate_min_mm: f64,
    /// Upper bound of the gate, mm (see `gate_min_mm`).
    pub gate_max_mm: f64,
    /// Intent of `(r7 = s7)`: how far the computed sonar-to-point distance may be from the
    /// reading.
    pub range_tolerance_mm: f64,
    /// Intent of `(s8 = s7)`: readings this close count as equal. 10 mm mirrors the
    /// parallel behaviour's |(s7 - s8)/2| <= 5 mm "straight" band.
    pub equal_tolerance_mm: f64,
    /// Thesis table 3.1 offsets of sonars 7 and 8: 115 mm fore/aft of the centre, 130 mm to
    /// the right.
    pub sonar_along_mm: f64,
    /// Lateral offset of both sonars from the centre, mm, to the right (see `sonar_along_mm`).
    pub sonar_across_mm: f64,
    /// Indices of the front-right (7) and rear-right (8) sonars in a [`SonarScan`].
    pub sonar_front: usize,
    /// Index of the rear-right sonar (8); see `sonar_front`.
    pub sonar_rear: usize,
}

impl Default for ThesisConfig {
    /// The thesis program as coded (threshold 0.95).
    fn default() -> Self {
        Self {
            max_range_mm: 5000.0,
            half_beam_deg: 15.0,
            max_occupied: 1.0,
            accept_above: 0.95,
            gate_min_mm: 200.0,
            gate_max_mm: 1500.0,
            range_tolerance_mm: 50.0,
            equal_tolerance_mm: 10.0,
            sonar_along_mm: 115.0,
            sonar_across_mm: 130.0,
            sonar_front: 7,
            sonar_rear: 8,
        }
    }
}

impl ThesisConfig {
    /// The thesis as written in 4.8.1/4.8.3: P > 0.5 means obstacle.
    pub fn as_written() -> Self {
        Self {
            accept_above: 0.5,
            ..Self::default()
        }
    }
}

/// What `ActionDraw::fire` read from ARIA in one cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisFrame {
    /// Robot pose (x, y in mm, heading), world frame.
    pub robot_pose: Isometry2<f64>,
    /// Calibrated compass heading in degrees; `None` for the program's "unstable sector" (-1).
    pub compass_deg: Option<f64>,
    /// Range read by the front-right sonar (7), mm.
    pub s7_mm: f64,
    /// Range read by the rear-right sonar (8), mm.
    pub s8_mm: f64,
    /// `currentReadingPolar(i, i + 1)` for i = -105..-76 (index i + 105): the nearest point's
    /// distance from the robot centre, `None` if the bin is empty.
    pub polar_mm: [Option<f64>; BIN_COUNT],
}

impl ThesisFrame {
    /// Build a frame from a sweep: s7/s8 are the readings of the configured sonars, and the
    /// polar bins are filled from the echo points of every reading in the sweep (the sweep
    /// plays the role of ARIA's current buffer; like ARIA, points farther than
    /// `max_range_mm` from the centre are left out). `None` if sonar 7 or 8 is missing.
    pub fn from_scan(scan: &SonarScan<'_>, config: &ThesisConfig) -> Option<Self> {
        let range_of = |i: usize| {
            scan.readings
                .iter()
                .find(|r| r.sonar == i)
                .map(|r| r.obs.range_mm)
        };
        let s7_mm = range_of(config.sonar_front)?;
        let s8_mm = range_of(config.sonar_rear)?;
        let mut polar_mm = [None; BIN_COUNT];
        let robot_inv = scan.robot_pose.inverse();
        for r in scan.readings {
            if !(r.obs.is_valid() && r.obs.has_echo()) {
                continue;
            }
            let p = robot_inv * r.obs.axis_point();
            let dist = p.coords.norm();
            let bearing = p.y.atan2(p.x).to_degrees();
            // ARIA's bounds are exclusive: a bearing exactly on a whole degree is in no bin.
            if dist.is_nan() || dist >= config.max_range_mm || bearing.fract() == 0.0 {
                continue;
            }
            let bin = bearing.floor() as i64 - i64::from(FIRST_BIN_DEG);
            if let Some(slot) = usize::try_from(bin).ok().and_then(|b| polar_mm.get_mut(b)) {
                *slot = Some(slot.map_or(dist, |d: f64| d.min(dist)));
            }
        }
        Some(Self {
            robot_pose: scan.robot_pose,
            compass_deg: scan.compass_deg,
            s7_mm,
            s8_mm,
            polar_mm,
        })
    }
}

/// One line of the thesis's `maplab.txt`: `P x' y' th compass s7 s8 a x y`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ThesisLogLine {
    /// Fused probability (eq. 4.11).
    pub p: f64,
    /// Robot position rotated by its heading: x' = x cos th - y sin th, y' = x sin th + y cos th
    /// (what the program logged; its MATLAB script undid it).
    pub x_rot_mm: f64,
    /// y' of the rotated robot position, mm (see `x_rot_mm`).
    pub y_rot_mm: f64,
    /// Robot heading, degrees, world frame.
    pub th_deg: f64,
    /// Calibrated compass, -1 when invalid (the program's marker).
    pub compass_deg: f64,
    /// Sonar 7 reading, mm.
    pub s7_mm: f64,
    /// Sonar 8 reading, mm.
    pub s8_mm: f64,
    /// a7 (s7 nearer or equal) or a8 (s8 nearer), degrees.
    pub a_deg: f64,
    /// Robot position, mm, world frame (not the point's: the program logged the robot).
    pub x_mm: f64,
    /// Robot position, mm, world frame.
    pub y_mm: f64,
}

impl fmt::Display for ThesisLogLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6}",
            self.p,
            self.x_rot_mm,
            self.y_rot_mm,
            self.th_deg,
            self.compass_deg,
            self.s7_mm,
            self.s8_mm,
            self.a_deg,
            self.x_mm,
            self.y_mm
        )
    }
}

/// Which of the three cases of eqs. 4.5-4.10 applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Case {
    NearFront,
    NearRear,
    Equal,
}

/// An accepted or rejected point of one bin.
#[derive(Clone, Copy, Debug, PartialEq)]
struct BinResult {
    p: f64,
    a_logged_deg: f64,
    /// The point in the robot frame (x forward, y left).
    point: Point2<f64>,
}

/// Eqs. 4.5-4.10 and 3.1 for the point in bin `bin_deg` at distance `r`; `None` if the point
/// fails the consistency or beam checks.
fn evaluate_bin(
    c: &ThesisConfig,
    case: Case,
    s7: f64,
    s8: f64,
    bin_deg: i32,
    r: f64,
) -> Option<BinResult> {
    let a = f64::from(-90 - bin_deg).abs().to_radians();
    let (rs, rc) = (r * a.sin(), r * a.cos());
    let (along, across) = (c.sonar_along_mm, c.sonar_across_mm);
    // Lateral offsets of the point from sonar 7's and 8's axes, forward distance along them,
    // and the point in the robot frame.
    let (l7, l8, fwd, point) = match case {
        Case::NearFront => (along - rs, along + rs, rc - across, Point2::new(rs, -rc)),
        Case::NearRear => (along + rs, along - rs, rc - across, Point2::new(-rs, -rc)),
        Case::Equal => (along, along, r - across, Point2::new(0.0, -r)),
    };
    let a7 = l7.atan2(fwd).to_degrees().abs();
    let a8 = l8.atan2(fwd).to_degrees().abs();
    let r7 = fwd.hypot(l7);
    let r8 = fwd.hypot(l8);
    let consistent =
        (r7 - s7).abs() <= c.range_tolerance_mm && (r8 - s8).abs() <= c.range_tolerance_mm;
    if !(consistent && a7 < c.half_beam_deg && a8 < c.half_beam_deg) {
        return None;
    }
    let (big_r, b) = (c.max_range_mm, c.half_beam_deg);
    let p7 = ((big_r - r7) / big_r + (b - a7) / b) / 2.0 * c.max_occupied;
    let p8 = ((big_r - r8) / big_r + (b - a8) / b) / 2.0 * c.max_occupied;
    let p = p7 * p8 / (p7 * p8 + (1.0 - p7) * (1.0 - p8));
    let a_logged_deg = if case == Case::NearRear { a8 } else { a7 };
    p.is_finite().then_some(BinResult {
        p,
        a_logged_deg,
        point,
    })
}

/// The thesis method as a map updater; marked cells hold the best fused P seen and read as
/// occupancy 1.0 (the thesis marks points, it has no degrees of occupancy), everything else
/// is unknown.
#[derive(Clone, Debug)]
pub struct ThesisUpdater {
    grid: OccupancyGrid<f32>,
    config: ThesisConfig,
    log: Vec<ThesisLogLine>,
    stats: UpdateStats,
}

impl ThesisUpdater {
    /// An empty map (no cell marked) and an empty log.
    pub fn new(geometry: GridGeometry, config: ThesisConfig) -> Self {
        Self {
            grid: OccupancyGrid::new(geometry, 0.0),
            config,
            log: Vec::new(),
            stats: UpdateStats::default(),
        }
    }

    /// Cells hold the highest fused P accepted there (0 = never marked).
    pub fn grid(&self) -> &OccupancyGrid<f32> {
        &self.grid
    }

    /// The configuration, as given.
    pub fn config(&self) -> &ThesisConfig {
        &self.config
    }

    /// Log lines produced since the last call, oldest first.
    pub fn take_log(&mut self) -> Vec<ThesisLogLine> {
        std::mem::take(&mut self.log)
    }

    /// Run one `ActionDraw::fire` cycle; returns the number of accepted points.
    pub fn integrate_frame(&mut self, frame: &ThesisFrame) -> usize {
        let c = self.config;
        let (s7, s8) = (frame.s7_mm, frame.s8_mm);
        let in_gate = |s: f64| s > c.gate_min_mm && s < c.gate_max_mm;
        if !(in_gate(s7) && in_gate(s8)) {
            self.stats.count(false);
            return 0;
        }
        self.stats.count(true);
        let case = if (s7 - s8).abs() <= c.equal_tolerance_mm {
            Case::Equal
        } else if s7 < s8 {
            Case::NearFront
        } else {
            Case::NearRear
        };
        let pose = frame.robot_pose;
        let (x, y) = (pose.translation.vector.x, pose.translation.vector.y);
        let th = pose.rotation.angle();
        let mut accepted = 0;
        for (k, r) in frame.polar_mm.iter().enumerate() {
            let Some(r) = *r else { continue };
            let bin = FIRST_BIN_DEG + k as i32;
            let Some(hit) = evaluate_bin(&c, case, s7, s8, bin, r) else {
                continue;
            };
            // (a NaN threshold accepts nothing)
            if hit.p.partial_cmp(&c.accept_above) != Some(std::cmp::Ordering::Greater) {
                continue;
            }
            accepted += 1;
            if let Some(cell) = self.grid.geometry().world_to_cell(pose * hit.point) {
                if let Some(v) = self.grid.entry(cell) {
                    *v = v.max(hit.p as f32);
                }
            }
            self.log.push(ThesisLogLine {
                p: hit.p,
                x_rot_mm: x * th.cos() - y * th.sin(),
                y_rot_mm: x * th.sin() + y * th.cos(),
                th_deg: th.to_degrees(),
                compass_deg: frame.compass_deg.unwrap_or(-1.0),
                s7_mm: s7,
                s8_mm: s8,
                a_deg: hit.a_logged_deg,
                x_mm: x,
                y_mm: y,
            });
        }
        accepted
    }
}

impl OccupancyMap for ThesisUpdater {
    fn geometry(&self) -> GridGeometry {
        *self.grid.geometry()
    }

    fn occupancy(&self, cell: CellIndex) -> Option<f32> {
        self.grid.known(cell).map(|_| 1.0)
    }

    fn known_bounds(&self) -> Option<CellRect> {
        self.grid.known_bounds()
    }

    fn known_occupancy(&self) -> Box<dyn Iterator<Item = (CellIndex, f32)> + '_> {
        Box::new(self.grid.known_cells().map(|(c, _)| (c, 1.0)))
    }
}

impl MapUpdater for ThesisUpdater {
    fn method(&self) -> Method {
        Method::Thesis
    }

    /// Sweeps without both sonar 7 and sonar 8 count as ignored.
    fn integrate_scan(&mut self, scan: &SonarScan<'_>) {
        match ThesisFrame::from_scan(scan, &self.config) {
            Some(frame) => {
                self.integrate_frame(&frame);
            }
            None => self.stats.count(false),
        }
    }

    fn stats(&self) -> UpdateStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::sensor_model::SonarObservation;
    use crate::mapping::update::ScanReading;
    use nalgebra::Vector2;

    /// A sweep of sonars 7 and 8 (thesis geometry) seeing a wall parallel to the robot's
    /// right side at `w7`/`w8` mm from each transducer.
    fn scan_readings(pose: &Isometry2<f64>, w7: f64, w8: f64) -> Vec<ScanReading> {
        let s7 = Isometry2::new(Vector2::new(115.0, -130.0), -90f64.to_radians());
        let s8 = Isometry2::new(Vector2::new(-115.0, -130.0), -90f64.to_radians());
        vec![
            ScanReading {
                sonar: 7,
                obs: SonarObservation::from_robot(pose, &s7, w7, 5000.0),
            },
            ScanReading {
                sonar: 8,
                obs: SonarObservation::from_robot(pose, &s8, w8, 5000.0),
            },
        ]
    }

    #[test]
    fn frame_bins_follow_aria_polar_semantics() {
        let pose = Isometry2::new(Vector2::new(1000.0, 2000.0), 0.7);
        let readings = scan_readings(&pose, 1000.0, 1000.0);
        let scan = SonarScan {
            robot_pose: pose,
            compass_deg: Some(40.0),
            readings: &readings,
        };
        let f = ThesisFrame::from_scan(&scan, &ThesisConfig::default()).unwrap();
        // Sonar 7's echo at (115, -1130): bearing -84.19 deg -> bin -85; sonar 8's -> bin -96.
        let r = 115f64.hypot(1130.0);
        let filled: Vec<(i32, f64)> = f
            .polar_mm
            .iter()
            .enumerate()
            .filter_map(|(k, d)| d.map(|d| (FIRST_BIN_DEG + k as i32, d)))
            .collect();
        assert_eq!(filled.len(), 2);
        assert_eq!(filled[0].0, -96);
        assert_eq!(filled[1].0, -85);
        assert!((filled[0].1 - r).abs() < 1e-6 && (filled[1].1 - r).abs() < 1e-6);
        assert_eq!((f.s7_mm, f.s8_mm), (1000.0, 1000.0));
        assert!(ThesisFrame::from_scan(
            &SonarScan {
                readings: &readings[..1],
                ..scan
            },
            &ThesisConfig::default()
        )
        .is_none());
    }

    #[test]
    fn parallel_wall_equal_case_matches_hand_computation() {
        let pose = Isometry2::new(Vector2::new(0.0, 0.0), 0.0);
        let readings = scan_readings(&pose, 1000.0, 1000.0);
        let scan = SonarScan {
            robot_pose: pose,
            compass_deg: None,
            readings: &readings,
        };
        let mut u = ThesisUpdater::new(GridGeometry::default(), ThesisConfig::as_written());
        u.integrate_scan(&scan);
        let log = u.take_log();
        assert_eq!(log.len(), 2);
        // Equal case, eqs. 4.9/4.10: r = |(115, 1130)|, a7 = atan(115 / (r - 130)).
        let r = 115f64.hypot(1130.0);
        let a7 = (115.0 / (r - 130.0)).atan().to_degrees();
        let r7 = (r - 130.0).hypot(115.0);
        let p7 = ((5000.0 - r7) / 5000.0 + (15.0 - a7) / 15.0) / 2.0;
        let p = p7 * p7 / (p7 * p7 + (1.0 - p7) * (1.0 - p7));
        assert!((log[0].p - p).abs() < 1e-12 && (log[0].a_deg - a7).abs() < 1e-12);
        assert_eq!(log[0].compass_deg, -1.0);
        // The point is straight to the right of the centre at r: on the wall, 6 mm off.
        let cell = u.geometry().world_to_cell(Point2::new(0.0, -r)).unwrap();
        assert_eq!(u.occupancy(cell), Some(1.0));
        assert_eq!(u.known_occupancy().count(), 1);
        // With the code's 0.95 the same frame accepts nothing (see the module doc).
        let mut strict = ThesisUpdater::new(GridGeometry::default(), ThesisConfig::default());
        strict.integrate_scan(&scan);
        assert!(strict.take_log().is_empty());
    }

    #[test]
    fn log_line_has_the_thesis_field_order() {
        let line = ThesisLogLine {
            p: 0.97,
            x_rot_mm: -1.5,
            y_rot_mm: 2.0,
            th_deg: 90.0,
            compass_deg: 181.25,
            s7_mm: 400.0,
            s8_mm: 420.0,
            a_deg: 3.0,
            x_mm: 2.0,
            y_mm: 1.5,
        };
        assert_eq!(
            line.to_string(),
            "0.970000 -1.500000 2.000000 90.000000 181.250000 400.000000 420.000000 3.000000 2.000000 1.500000"
        );
    }

    #[test]
    fn logged_rotated_position_and_heading() {
        let pose = Isometry2::new(Vector2::new(300.0, 400.0), 90f64.to_radians());
        let readings = scan_readings(&pose, 1000.0, 1000.0);
        let scan = SonarScan {
            robot_pose: pose,
            compass_deg: Some(12.0),
            readings: &readings,
        };
        let mut u = ThesisUpdater::new(GridGeometry::default(), ThesisConfig::as_written());
        u.integrate_scan(&scan);
        let l = u.take_log()[0];
        assert!((l.x_rot_mm - -400.0).abs() < 1e-9 && (l.y_rot_mm - 300.0).abs() < 1e-9);
        assert!((l.th_deg - 90.0).abs() < 1e-9);
        assert_eq!((l.compass_deg, l.x_mm, l.y_mm), (12.0, 300.0, 400.0));
    }

    #[test]
    fn gate_rejects_readings_outside_region_one() {
        let pose = Isometry2::identity();
        let mut u = ThesisUpdater::new(GridGeometry::default(), ThesisConfig::as_written());
        for (a, b) in [
            (200.0, 900.0),
            (900.0, 1500.0),
            (150.0, 150.0),
            (3000.0, 3000.0),
        ] {
            let readings = scan_readings(&pose, a, b);
            u.integrate_scan(&SonarScan {
                robot_pose: pose,
                compass_deg: None,
                readings: &readings,
            });
        }
        assert_eq!(
            u.stats(),
            UpdateStats {
                integrated: 0,
                ignored: 4
            }
        );
        assert!(u.take_log().is_empty());
    }

    #[test]
    fn near_front_case_uses_the_front_sonar_geometry() {
        // A point on sonar 7's axis at 1000 mm: robot frame (115, -1130). Sonar 8 sees it at
        // |(230, 1000)| = 1026 mm, 12.95 deg off its axis; report s8 accordingly.
        let c = ThesisConfig::as_written();
        let r = 115f64.hypot(1130.0);
        let bearing = (-1130f64).atan2(115.0).to_degrees();
        let bin = bearing.floor() as i32;
        let s8 = 230f64.hypot(1000.0);
        let hit = evaluate_bin(&c, Case::NearFront, 1000.0, s8, bin, r).unwrap();
        // The bin quantises the bearing to a whole degree, so the point moves a little.
        assert!((hit.point - Point2::new(115.0, -1130.0)).norm() < 25.0);
        assert!(hit.a_logged_deg < 1.5);
        // Mirrored: the rear case with the rear sonar nearer gives the mirrored point.
        let mirrored = evaluate_bin(&c, Case::NearRear, s8, 1000.0, bin, r).unwrap();
        assert!(
            (mirrored.point.x + hit.point.x).abs() < 1e-9
                && (mirrored.point.y - hit.point.y).abs() < 1e-9
        );
        assert!((mirrored.p - hit.p).abs() < 1e-12);
    }

    #[test]
    fn fused_probability_never_reaches_the_coded_threshold() {
        // The claim of the module doc, checked over the whole input space at a coarse step.
        let c = ThesisConfig::default();
        let mut best: f64 = 0.0;
        for s7 in (210..1500).step_by(80) {
            for s8 in (210..1500).step_by(80) {
                for case in [Case::NearFront, Case::NearRear, Case::Equal] {
                    for bin in FIRST_BIN_DEG..FIRST_BIN_DEG + BIN_COUNT as i32 {
                        for r in (200..1700).step_by(20) {
                            if let Some(h) = evaluate_bin(
                                &c,
                                case,
                                f64::from(s7),
                                f64::from(s8),
                                bin,
                                f64::from(r),
                            ) {
                                best = best.max(h.p);
                            }
                        }
                    }
                }
            }
        }
        assert!(best > 0.8 && best < 0.9, "best fused P {best}");
    }
}
