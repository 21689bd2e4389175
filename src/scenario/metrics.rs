//! Scoring a run from the simulator's **true** trajectory (one point per SIP) and the world's
//! segments; nothing here uses what the controller believed.
//!
//! Definitions (all distances in mm, from the true pose):
//! * **band distance**: the distance from the robot centre to the nearest wall point within
//!   ±`right_sector_half_deg` (45°) of the robot's right (bearings −135°..−45°), minus the
//!   ARIA robot radius (250 mm): the thesis's own "distance from the body" to the wall being
//!   followed. Along a straight wall it is the perpendicular distance; turning in place in
//!   a concave corner it switches from one wall to the other at the 45° point; going round a
//!   convex corner it is the distance to the corner. `None` when no wall is within
//!   `sector_range_mm` on that side.
//! * **acquired**: the first sample with the band distance inside the band
//!   [`band_low_mm`, `band_high_mm`] (350–450) while heading within `acquire_align_deg` (20°)
//!   of that wall's direction: the wall has been found and is being followed.
//! * **following time**: every sample from acquisition to the end, whatever happens (corners,
//!   recoveries, losing the wall); **band share**: the fraction of following samples whose
//!   band distance is in the band; **lost share**: the fraction with no wall within
//!   `lost_mm` (1000) on the right.
//! * **clearance**: the smallest distance from the body polygon (the simulator's outline of
//!   the P3-DX) to any wall; **collisions**: rising edges of the simulator's stall or bumper
//!   flags.
//! * **circuit**: back within `circuit_radius_mm` (600) of a point passed since the last
//!   circuit ended (the first lap starts where the wall was acquired), after turning at least
//!   `circuit_turn_deg` (300°, net, either way) and travelling at least the perimeter of the
//!   world's bounding box inset by the following distance (`2·(w − 2·650) + 2·(h − 2·650)`)
//!   since that point: a robot that leaves an island and goes round the room closes its
//!   circuit where the room's lap began, not where it first found a wall.
//! * **convex corner passed**: each convex corner of the world (see
//!   [`super::geometry::convex_corners`]) has a region where it is the nearest wall point; a
//!   robot going round the corner crosses that region and the direction from the corner to the
//!   robot sweeps the corner's exterior angle (90° for a box corner, 180° round the end of a
//!   thin wall). A pass is a stretch of samples within `corner_reach_mm` (1000) of the corner
//!   (from the body) during which the sweep, counted while the corner is the nearest wall
//!   point, reaches the exterior angle less `corner_tolerance_deg` (15°), without the wall
//!   ever being lost (band distance ≤ `corner_reach_mm`).

use nalgebra::{Isometry2, Point2, Vector2};
use p3d_protocol::units::fix_angle_deg;
use p3d_sim::robot::TrajectoryPoint;
use p3d_sim::world::World;
use serde::Serialize;

use super::geometry::{convex_corners, Clearance, Corner};

/// The metric's parameters (defaults: the band and the thesis's geometry).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricsConfig {
    /// Band, mm from the body.
    pub band_low_mm: f64,
    /// Band, mm from the body.
    pub band_high_mm: f64,
    /// ARIA's robot radius, mm.
    pub radius_mm: f64,
    /// Half-width of the right-hand sector, degrees.
    pub right_sector_half_deg: f64,
    /// How far the right-hand sector looks, mm from the centre.
    pub sector_range_mm: f64,
    /// Heading within this of the wall's direction to count as acquired, degrees.
    pub acquire_align_deg: f64,
    /// No wall within this on the right counts as lost, mm from the body.
    pub lost_mm: f64,
    /// Circuit: how close to its beginning, mm.
    pub circuit_radius_mm: f64,
    /// Circuit: net turn, degrees.
    pub circuit_turn_deg: f64,
    /// Corners: how close counts as going round, mm from the body.
    pub corner_reach_mm: f64,
    /// Corners: sweep tolerance, degrees.
    pub corner_tolerance_deg: f64,
    /// Wall followed: a wall sample counts when the centre passed this close, mm (the
    /// band's far edge plus the robot radius plus 100).
    pub followed_mm: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            band_low_mm: 350.0,
            band_high_mm: 450.0,
            radius_mm: 250.0,
            right_sector_half_deg: 45.0,
            sector_range_mm: 3000.0,
            acquire_align_deg: 20.0,
            lost_mm: 1000.0,
            circuit_radius_mm: 600.0,
            circuit_turn_deg: 300.0,
            corner_reach_mm: 1000.0,
            corner_tolerance_deg: 15.0,
            followed_mm: 800.0,
        }
    }
}

/// One scored sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Seconds since the controller started.
    pub t: f64,
    /// True pose: x mm, y mm, heading degrees.
    pub pose: [f64; 3],
    /// Band distance, mm from the body (`None`: no wall on the right).
    pub band_mm: Option<f64>,
    /// Body clearance, mm.
    pub clearance_mm: f64,
    /// Stalled or bumped here.
    pub contact: bool,
}

/// One corner's passes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CornerReport {
    /// The corner.
    pub corner: Corner,
    /// Completed passes.
    pub passes: u32,
    /// Seconds (since the controller started) at which each pass ended.
    pub pass_times_s: Vec<f64>,
    /// Largest sweep seen in one stretch near it, degrees.
    pub best_sweep_deg: f64,
}

/// Everything measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Per SIP.
    pub samples: Vec<Sample>,
    /// Seconds from the start to acquisition.
    pub acquired_s: Option<f64>,
    /// Following time, s.
    pub following_s: f64,
    /// Share of following time in the band.
    pub band_share: f64,
    /// Share of following time with the wall lost.
    pub lost_share: f64,
    /// Mean band distance while following (where defined), mm.
    pub band_mean_mm: Option<f64>,
    /// Median band distance while following (where defined), mm: where the robot usually
    /// is, unmoved by the excursions at corners.
    pub band_median_mm: Option<f64>,
    /// Smallest body clearance, mm, and when (s).
    pub min_clearance_mm: f64,
    /// When the smallest clearance happened, s.
    pub min_clearance_t_s: f64,
    /// Rising edges of stall-or-bump.
    pub collisions: u32,
    /// Samples with stall or bump set.
    pub contact_samples: u32,
    /// End time of each completed circuit, s.
    pub circuits_s: Vec<f64>,
    /// Path length, mm.
    pub travelled_mm: f64,
    /// Convex corners.
    pub corners: Vec<CornerReport>,
    /// Share of the wall the robot can reach (the faces on its own side of every wall,
    /// sampled every 100 mm) that it passed within `followed_mm` of its centre.
    pub wall_followed_share: f64,
}

/// Scores `traj` (samples at `t ≥ t0` only; times reported relative to `t0`).
pub fn score(
    traj: &[TrajectoryPoint],
    t0: f64,
    world: &World,
    body: &[Point2<f64>],
    cfg: &MetricsConfig,
) -> Metrics {
    let traj: Vec<&TrajectoryPoint> = traj.iter().filter(|p| p.t >= t0).collect();
    let clear = Clearance::new(world);
    let mut samples = Vec::with_capacity(traj.len());
    let mut acquired_s = None;
    let mut collisions = 0;
    let mut contact_samples = 0;
    let mut was_contact = false;
    let mut min_clear = (f64::INFINITY, 0.0);
    let segs = world.segments();
    for p in &traj {
        let iso = Isometry2::new(Vector2::new(p.x_mm, p.y_mm), p.th_rad);
        let centre = Point2::new(p.x_mm, p.y_mm);
        let t = p.t - t0;
        let hit = world.cone_cast(
            centre,
            p.th_rad - std::f64::consts::FRAC_PI_2,
            cfg.right_sector_half_deg.to_radians(),
            cfg.sector_range_mm,
        );
        let band = hit.map(|h| h.distance - cfg.radius_mm);
        if acquired_s.is_none() {
            if let (Some(h), Some(b)) = (hit, band) {
                let in_band = (cfg.band_low_mm..=cfg.band_high_mm).contains(&b);
                let aligned = segs.get(h.segment_index).is_some_and(|s| {
                    let dir = (s.b.y - s.a.y).atan2(s.b.x - s.a.x).to_degrees();
                    let rel = fix_angle_deg(p.th_rad.to_degrees() - dir);
                    rel.abs().min(180.0 - rel.abs()) <= cfg.acquire_align_deg
                });
                if in_band && aligned {
                    acquired_s = Some(t);
                }
            }
        }
        let body_w: Vec<Point2<f64>> = body.iter().map(|v| iso * v).collect();
        let c = clear.of(world, &body_w, centre);
        if c < min_clear.0 {
            min_clear = (c, t);
        }
        let contact = p.stalled || p.bumped;
        if contact {
            contact_samples += 1;
            if !was_contact {
                collisions += 1;
            }
        }
        was_contact = contact;
        samples.push(Sample {
            t,
            pose: [p.x_mm, p.y_mm, p.th_rad.to_degrees()],
            band_mm: band,
            clearance_mm: c,
            contact,
        });
    }
    let following: Vec<&Sample> = match acquired_s {
        Some(a) => samples.iter().filter(|s| s.t >= a).collect(),
        None => Vec::new(),
    };
    let n = following.len().max(1) as f64;
    let in_band = following
        .iter()
        .filter(|s| {
            s.band_mm
                .is_some_and(|b| (cfg.band_low_mm..=cfg.band_high_mm).contains(&b))
        })
        .count() as f64;
    let lost = following
        .iter()
        .filter(|s| s.band_mm.is_none_or(|b| b > cfg.lost_mm))
        .count() as f64;
    let mut defined: Vec<f64> = following.iter().filter_map(|s| s.band_mm).collect();
    let band_mean_mm =
        (!defined.is_empty()).then(|| defined.iter().sum::<f64>() / defined.len() as f64);
    defined.sort_by(f64::total_cmp);
    let band_median_mm = defined.get(defined.len() / 2).copied();
    let following_s = match (following.first(), following.last()) {
        (Some(a), Some(b)) => b.t - a.t,
        _ => 0.0,
    };
    let from = acquired_s.map_or(0, |a| samples.iter().take_while(|s| s.t < a).count());
    let circuits_s = circuits(samples.get(from..).unwrap_or_default(), world, cfg);
    let travelled_mm = path_length(&samples);
    let free = samples
        .first()
        .map_or(Point2::origin(), |s| Point2::new(s.pose[0], s.pose[1]));
    let corners = convex_corners(world, free)
        .into_iter()
        .map(|c| corner_passes(c, &samples, world, cfg))
        .collect();
    let wall_followed_share = wall_followed(world, &samples, free, cfg.followed_mm);
    Metrics {
        wall_followed_share,
        acquired_s,
        following_s,
        band_share: if following.is_empty() {
            0.0
        } else {
            in_band / n
        },
        lost_share: if following.is_empty() { 0.0 } else { lost / n },
        band_mean_mm,
        band_median_mm,
        min_clearance_mm: if min_clear.0.is_finite() {
            min_clear.0
        } else {
            0.0
        },
        min_clearance_t_s: min_clear.1,
        collisions,
        contact_samples,
        circuits_s,
        travelled_mm,
        corners,
        samples,
    }
}

/// See [`Metrics::wall_followed_share`].
fn wall_followed(world: &World, samples: &[Sample], start: Point2<f64>, reach_mm: f64) -> f64 {
    // The path, thinned to points 100 mm apart.
    let mut path: Vec<Point2<f64>> = Vec::new();
    for s in samples {
        let p = Point2::new(s.pose[0], s.pose[1]);
        if path.last().is_none_or(|q| (p - q).norm() >= 100.0) {
            path.push(p);
        }
    }
    let (mut reachable, mut followed) = (0u64, 0u64);
    for seg in world.segments() {
        let d = seg.b - seg.a;
        let len = d.norm();
        if !(len.is_finite() && len > 1.0) {
            continue;
        }
        let n = nalgebra::Vector2::new(-d.y, d.x) / len;
        let k = (len / 100.0).ceil().max(1.0) as usize;
        for i in 0..k {
            let on = seg.a + d * ((i as f64 + 0.5) / k as f64);
            for side in [1.0, -1.0] {
                let q = on + n * (60.0 * side);
                if !super::geometry::same_region(world, start, q) {
                    continue;
                }
                reachable += 1;
                followed += u64::from(path.iter().any(|p| (p - q).norm() <= reach_mm));
            }
        }
    }
    if reachable == 0 {
        0.0
    } else {
        followed as f64 / reachable as f64
    }
}

/// Length of the path through the samples' positions, mm.
fn path_length(samples: &[Sample]) -> f64 {
    samples
        .windows(2)
        .map(|w| match w {
            [a, b] => step_mm(a, b),
            _ => 0.0,
        })
        .fold(0.0, |t, s| t + s)
}

fn step_mm(a: &Sample, b: &Sample) -> f64 {
    (b.pose[0] - a.pose[0]).hypot(b.pose[1] - a.pose[1])
}

fn circuits(samples: &[Sample], world: &World, cfg: &MetricsConfig) -> Vec<f64> {
    let b = world.bounds();
    let inset = 2.0 * (cfg.radius_mm + (cfg.band_low_mm + cfg.band_high_mm) / 2.0);
    let min_travel = (2.0
        * ((b.max.x - b.min.x - inset).max(0.0) + (b.max.y - b.min.y - inset).max(0.0)))
    .max(cfg.circuit_radius_mm * 4.0);
    let mut out = Vec::new();
    let Some(first) = samples.first() else {
        return out;
    };
    // The lap so far, thinned to points 100 mm apart: (x, y, travelled, turned) at each.
    let mut lap: Vec<(f64, f64, f64, f64)> = vec![(first.pose[0], first.pose[1], 0.0, 0.0)];
    let mut turned = 0.0;
    let mut travelled = 0.0;
    for w in samples.windows(2) {
        let [a, b] = w else { continue };
        travelled += step_mm(a, b);
        turned += fix_angle_deg(b.pose[2] - a.pose[2]);
        let (x, y) = (b.pose[0], b.pose[1]);
        let closed = lap.iter().any(|&(px, py, pt, pr)| {
            travelled - pt >= min_travel
                && (turned - pr).abs() >= cfg.circuit_turn_deg
                && (x - px).hypot(y - py) <= cfg.circuit_radius_mm
        });
        if closed {
            out.push(b.t);
            lap.clear();
            lap.push((x, y, 0.0, 0.0));
            turned = 0.0;
            travelled = 0.0;
        } else if lap
            .last()
            .is_none_or(|&(px, py, _, _)| (x - px).hypot(y - py) >= 100.0)
        {
            lap.push((x, y, travelled, turned));
        }
    }
    out
}

/// Whether the nearest wall point to `centre` belongs to `corner`.
fn nearest_is(corner: &Corner, world: &World, centre: Point2<f64>, reach: f64) -> bool {
    let Some(h) = world.nearest_surface(centre, reach) else {
        return false;
    };
    corner.segments.contains(&h.segment_index)
        || corner.vertices.iter().any(|v| (v - h.point).norm() < 1.0)
}

fn corner_passes(
    corner: Corner,
    samples: &[Sample],
    world: &World,
    cfg: &MetricsConfig,
) -> CornerReport {
    let reach = cfg.corner_reach_mm + cfg.radius_mm;
    let need = corner.exterior_deg - cfg.corner_tolerance_deg;
    let mut passes = 0;
    let mut pass_times_s = Vec::new();
    let mut best = 0.0f64;
    // The current stretch: sweep so far, last angle while nearest, wall lost in it.
    let mut stretch: Option<(f64, Option<f64>, bool)> = None;
    for s in samples {
        let centre = Point2::new(s.pose[0], s.pose[1]);
        let d = corner
            .vertices
            .iter()
            .map(|v| (v - centre).norm())
            .fold(f64::INFINITY, f64::min);
        if d > reach {
            stretch = None;
            continue;
        }
        let (mut sweep, mut last, mut lost) = stretch.unwrap_or((0.0, None, false));
        lost |= s.band_mm.is_none_or(|b| b > cfg.corner_reach_mm);
        if nearest_is(&corner, world, centre, reach) {
            let a = (centre.y - corner.centre.y)
                .atan2(centre.x - corner.centre.x)
                .to_degrees();
            if let Some(l) = last {
                sweep += fix_angle_deg(a - l);
            }
            last = Some(a);
        } else {
            last = None;
        }
        best = best.max(sweep.abs());
        if sweep.abs() >= need && !lost {
            passes += 1;
            pass_times_s.push(s.t);
            // Count each crossing once: start afresh.
            stretch = Some((0.0, None, false));
            continue;
        }
        stretch = Some((sweep, last, lost));
    }
    CornerReport {
        corner,
        passes,
        pass_times_s,
        best_sweep_deg: best,
    }
}

/// The `q` quantile of `v` (nearest rank; NaN for no values): how the scenario suite
/// reports its distributions.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let i = ((s.len() as f64 - 1.0) * q).round() as usize;
    s.get(i).copied().unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;
    use p3d_sim::world::{bundled, MapFile};

    fn world(name: &str) -> World {
        World::from_map(&MapFile::parse(bundled(name).unwrap()).unwrap())
    }

    fn body() -> Vec<Point2<f64>> {
        p3d_sim::model::RobotModel::for_subclass("p3dx").body
    }

    fn pt(t: f64, x: f64, y: f64, th_deg: f64) -> TrajectoryPoint {
        TrajectoryPoint {
            t,
            x_mm: x,
            y_mm: y,
            th_rad: th_deg.to_radians(),
            stalled: false,
            bumped: false,
        }
    }

    /// A perfect lap of world1 650 mm from the walls (400 from the body), CCW, at 200 mm/s,
    /// turning in place at the corners.
    fn lap() -> Vec<TrajectoryPoint> {
        let corners: [(f64, f64, f64); 4] = [
            (-2350.0, -1350.0, 0.0),
            (2350.0, -1350.0, 90.0),
            (2350.0, 1350.0, 180.0),
            (-2350.0, 1350.0, 270.0),
        ];
        let mut out = Vec::new();
        let mut t = 0.0;
        for (i, (x, y, th)) in corners.iter().enumerate() {
            let (nx, ny, _) = corners[(i + 1) % 4];
            let len = (nx - x).hypot(ny - y);
            let steps = (len / 20.0) as usize;
            for k in 0..steps {
                let f = k as f64 / steps as f64;
                out.push(pt(t, x + (nx - x) * f, y + (ny - y) * f, *th));
                t += 0.1;
            }
            for k in 1..=9 {
                out.push(pt(t, nx, ny, th + f64::from(k) * 10.0));
                t += 0.1;
            }
        }
        out.push(pt(t, -2350.0, -1350.0, 360.0));
        out
    }

    #[test]
    fn a_perfect_lap_is_all_in_band_and_one_circuit() {
        let w = world("world1");
        let m = score(&lap(), 0.0, &w, &body(), &MetricsConfig::default());
        assert_eq!(m.acquired_s, Some(0.0));
        assert!(m.band_share > 0.999, "{}", m.band_share);
        assert_eq!(m.lost_share, 0.0);
        assert_eq!(m.circuits_s.len(), 1, "{:?}", m.circuits_s);
        assert_eq!(m.collisions, 0);
        // Along a wall the body's side (212.5 from the centre) is 437.5 away; turning in the
        // corners a rear corner of the body comes closer.
        assert!(
            m.min_clearance_mm > 300.0 && m.min_clearance_mm < 437.6,
            "{}",
            m.min_clearance_mm
        );
    }

    #[test]
    fn band_distance_is_from_the_body_on_the_right() {
        let w = world("world1");
        // 400 mm from the wall centre-to-wall on the right (y = −2000): 150 from the body.
        let m = score(
            &[pt(0.0, 0.0, -1600.0, 0.0)],
            0.0,
            &w,
            &body(),
            &MetricsConfig::default(),
        );
        assert!((m.samples[0].band_mm.unwrap() - 150.0).abs() < 1e-9);
        assert_eq!(m.acquired_s, None, "not in band yet");
        // Facing the other way that wall is on the left: the right sees the far one.
        let m = score(
            &[pt(0.0, 0.0, 500.0, 180.0)],
            0.0,
            &w,
            &body(),
            &MetricsConfig::default(),
        );
        assert!((m.samples[0].band_mm.unwrap() - (1500.0 - 250.0)).abs() < 1e-6);
        // Nothing within the sector's range: no band distance.
        let m = score(
            &[pt(0.0, 0.0, -1600.0, 180.0)],
            0.0,
            &w,
            &body(),
            &MetricsConfig::default(),
        );
        assert_eq!(m.samples[0].band_mm, None);
    }

    #[test]
    fn contacts_count_as_collisions_once_per_episode() {
        let w = world("world1");
        let mut t: Vec<TrajectoryPoint> =
            (0..10).map(|i| pt(f64::from(i), 0.0, 0.0, 0.0)).collect();
        t[3].stalled = true;
        t[4].bumped = true;
        t[7].stalled = true;
        let m = score(&t, 0.0, &w, &body(), &MetricsConfig::default());
        assert_eq!((m.collisions, m.contact_samples), (2, 3));
    }

    #[test]
    fn going_round_the_block_passes_its_corner() {
        let w = world("world3");
        // West along y = 2350 under the block, round (8000, 3000) at 650 mm, north along
        // x = 7350.
        let mut traj = Vec::new();
        let mut t = 0.0;
        for k in 0..40 {
            traj.push(pt(t, 9500.0 - f64::from(k) * 37.5, 2350.0, 180.0));
            t += 0.1;
        }
        for k in 0..=45 {
            let a = (-90.0 - f64::from(k) * 2.0f64).to_radians();
            traj.push(pt(
                t,
                8000.0 + 650.0 * a.cos(),
                3000.0 + 650.0 * a.sin(),
                180.0 - f64::from(k) * 2.0,
            ));
            t += 0.1;
        }
        for k in 0..40 {
            traj.push(pt(t, 7350.0, 3000.0 + f64::from(k) * 20.0, 90.0));
            t += 0.1;
        }
        let m = score(&traj, 0.0, &w, &body(), &MetricsConfig::default());
        let c = m
            .corners
            .iter()
            .find(|c| c.corner.centre == Point2::new(8000.0, 3000.0))
            .unwrap();
        assert_eq!(c.passes, 1, "{c:?}");
        let partition = m
            .corners
            .iter()
            .find(|c| c.corner.exterior_deg == 180.0)
            .unwrap();
        assert_eq!(partition.passes, 0);
        // Turning back before the end is no pass.
        let back: Vec<TrajectoryPoint> = traj
            .iter()
            .take(40 + 20)
            .cloned()
            .chain(traj.iter().take(40 + 20).rev().cloned())
            .collect();
        let m = score(&back, 0.0, &w, &body(), &MetricsConfig::default());
        let c = m
            .corners
            .iter()
            .find(|c| c.corner.centre == Point2::new(8000.0, 3000.0))
            .unwrap();
        assert_eq!(c.passes, 0, "{c:?}");
    }
}
