//! Synthetic end-to-end runs: ideal sonar readings from a robot circling inside a 4 x 3 m
//! room, integrated with every method, scored against the room's walls.

use nalgebra::{Isometry2, Point2, Vector2};

use super::score::{score_map, ScoreConfig, Wall};
use super::thesis::{ThesisConfig, ThesisUpdater};
use super::update::{new_updater, MapUpdater, Method, ScanReading, SonarScan};
use super::{GridGeometry, MapScore, SonarObservation};

/// Thesis table 3.1 sonar geometry: x, y (mm), heading (deg), robot frame.
const SONARS: [(f64, f64, f64); 16] = [
    (115.0, 130.0, 90.0),
    (155.0, 115.0, 50.0),
    (190.0, 80.0, 30.0),
    (210.0, 25.0, 10.0),
    (210.0, -25.0, -10.0),
    (190.0, -80.0, -30.0),
    (155.0, -115.0, -50.0),
    (115.0, -130.0, -90.0),
    (-115.0, -130.0, -90.0),
    (-155.0, -115.0, -130.0),
    (-190.0, -80.0, -150.0),
    (-210.0, -25.0, -170.0),
    (-210.0, 25.0, 170.0),
    (-190.0, 80.0, 150.0),
    (-155.0, 115.0, 130.0),
    (-115.0, 130.0, 90.0),
];
const MAX_RANGE: f64 = 5000.0;

fn room() -> Vec<Wall> {
    let p = |x, y| Point2::new(x, y);
    vec![
        (p(0.0, 0.0), p(4000.0, 0.0)),
        (p(4000.0, 0.0), p(4000.0, 3000.0)),
        (p(4000.0, 3000.0), p(0.0, 3000.0)),
        (p(0.0, 3000.0), p(0.0, 0.0)),
    ]
}

/// Distance along the ray from `o` in direction `d` (unit) to segment `ab`, if it hits.
fn ray_hit(o: Point2<f64>, d: Vector2<f64>, a: Point2<f64>, b: Point2<f64>) -> Option<f64> {
    let e = b - a;
    let denom = d.x * e.y - d.y * e.x;
    if denom.abs() < 1e-12 {
        return None;
    }
    let ao = a - o;
    let t = (ao.x * e.y - ao.y * e.x) / denom;
    let u = (ao.x * d.y - ao.y * d.x) / denom;
    (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
}

/// An ideal sonar: the nearest wall within +-15 degrees of the axis (first echo), sampled
/// with 31 rays, or max range.
fn ideal_range(pose: &Isometry2<f64>, walls: &[Wall]) -> f64 {
    let o = Point2::from(pose.translation.vector);
    let axis = pose.rotation.angle();
    (0..31)
        .filter_map(|k| {
            let a = axis + (f64::from(k) - 15.0).to_radians();
            let d = Vector2::new(a.cos(), a.sin());
            walls
                .iter()
                .filter_map(|(p, q)| ray_hit(o, d, *p, *q))
                .reduce(f64::min)
        })
        .fold(MAX_RANGE, f64::min)
}

/// Robot poses going counter-clockwise round a loop 800 mm inside the walls, 40 mm steps,
/// turning on the spot in 10-degree steps at the corners; two laps.
fn poses() -> Vec<Isometry2<f64>> {
    let corners: [(f64, f64); 4] = [
        (800.0, 800.0),
        (3200.0, 800.0),
        (3200.0, 2200.0),
        (800.0, 2200.0),
    ];
    let mut out = Vec::new();
    for _lap in 0..2 {
        for (i, &(x0, y0)) in corners.iter().enumerate() {
            let (x1, y1) = corners[(i + 1) % 4];
            let heading = (y1 - y0).atan2(x1 - x0);
            let n = (x1 - x0).hypot(y1 - y0) / 40.0;
            for k in 0..n as usize {
                let t = k as f64 / n;
                out.push(Isometry2::new(
                    Vector2::new(x0 + t * (x1 - x0), y0 + t * (y1 - y0)),
                    heading,
                ));
            }
            for k in 0..9 {
                out.push(Isometry2::new(
                    Vector2::new(x1, y1),
                    heading + f64::from(k) * 10f64.to_radians(),
                ));
            }
        }
    }
    out
}

fn run(updater: &mut dyn MapUpdater) -> (Vec<Point2<f64>>, MapScore) {
    let walls = room();
    let mut trajectory = Vec::new();
    for pose in poses() {
        let readings: Vec<ScanReading> = SONARS
            .iter()
            .enumerate()
            .map(|(i, &(x, y, th))| {
                let sensor = pose * Isometry2::new(Vector2::new(x, y), th.to_radians());
                ScanReading {
                    sonar: i,
                    obs: SonarObservation::new(sensor, ideal_range(&sensor, &walls), MAX_RANGE),
                }
            })
            .collect();
        updater.integrate_scan(&SonarScan {
            robot_pose: pose,
            compass_deg: None,
            readings: &readings,
        });
        trajectory.push(Point2::from(pose.translation.vector));
    }
    let score = score_map(&*updater, &walls, &trajectory, &ScoreConfig::default());
    (trajectory, score)
}

#[test]
fn every_method_maps_the_room() {
    let geom = GridGeometry::default();
    for method in Method::ALL {
        let mut u = new_updater(method, geom);
        let (_, s) = run(u.as_mut());
        println!("{method}: {s}");
        match method {
            Method::LogOdds | Method::Bayes => {
                assert!(s.precision >= 0.9, "{method}: {s}");
                assert!(s.recall >= 0.8, "{method}: {s}");
                assert!(s.free_space_error < 0.02, "{method}: {s}");
            }
            Method::DempsterShafer => {
                assert!(s.precision >= 0.9, "{method}: {s}");
                assert!(s.recall >= 0.8, "{method}: {s}");
            }
            // Axis-only updates put oblique first echoes on the axis, off the wall: HIMM
            // relies on many passes to erase them, and two laps are few.
            Method::Himm => {
                assert!(s.precision >= 0.7, "{method}: {s}");
                assert!(s.recall >= 0.8, "{method}: {s}");
            }
            // As coded (0.95) the thesis method accepts nothing; see thesis.rs.
            Method::Thesis => assert_eq!(s.occupied_cells, 0, "{s}"),
        }
    }
}

#[test]
fn thesis_method_as_written_marks_the_followed_walls() {
    let mut u = ThesisUpdater::new(GridGeometry::default(), ThesisConfig::as_written());
    let (_, s) = run(&mut u);
    println!("thesis (P > 0.5): {s}");
    assert!(s.occupied_cells > 20, "{s}");
    assert!(s.precision >= 0.9, "{s}");
    let log = u.take_log();
    assert!(!log.is_empty());
    assert!(log.iter().all(|l| l.p > 0.5 && l.compass_deg == -1.0));
}

#[test]
fn integration_is_deterministic() {
    let geom = GridGeometry::default();
    for method in [
        Method::Bayes,
        Method::LogOdds,
        Method::DempsterShafer,
        Method::Himm,
    ] {
        let mut a = new_updater(method, geom);
        let mut b = new_updater(method, geom);
        let (_, sa) = run(a.as_mut());
        let (_, sb) = run(b.as_mut());
        assert_eq!(sa, sb);
        let ca: Vec<_> = a.known_occupancy().collect();
        let cb: Vec<_> = b.known_occupancy().collect();
        assert_eq!(ca, cb, "{method}");
    }
}
