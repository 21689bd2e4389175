//! How good is a map? Compare it with ground-truth walls.
//!
//! Definitions (tolerance `tol` = one cell + `tolerance_extra_mm`, 100 mm at 50 mm cells):
//!
//! * **precision**: share of occupied cells whose centre lies within `tol` of a wall.
//! * **recall**: walls are sampled every `sample_step_mm` (25 mm; each sample stands for its
//!   piece of wall). A sample is *within reach* if some trajectory point is within `reach_mm`
//!   (3000 mm, where sonar readings are still useful) and, with `line_of_sight`, no wall
//!   crosses the segment from that point to within `sample_step_mm` of the sample (so a wall
//!   hidden behind another does not count, and a corner does not shadow its own samples). It
//!   is *covered* if an occupied cell centre lies within `tol` of it. Recall = covered length /
//!   reachable length. An empty trajectory makes every sample reachable.
//! * **free-space error**: share of free cells whose centre lies within one cell of a wall,
//!   i.e. free space claimed where a wall actually is.
//!
//! Ratios with an empty denominator are 0; the counts in [`MapScore`] tell them apart.

use std::collections::HashMap;
use std::fmt;

use nalgebra::{Point2, Vector2};
use serde::Serialize;

use super::grid::CellIndex;
use super::update::{CellState, OccupancyMap, Thresholds};

/// A wall segment in the map's frame, mm.
pub type Wall = (Point2<f64>, Point2<f64>);

/// Scoring parameters; see the module doc.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ScoreConfig {
    /// What makes a cell occupied or free (ROS's 0.65 / 0.196 by default).
    pub thresholds: Thresholds,
    /// Added to one cell size to make the match tolerance (50 mm).
    pub tolerance_extra_mm: f64,
    /// Wall sampling step (25 mm).
    pub sample_step_mm: f64,
    /// How far from the trajectory a wall counts as within reach (3000 mm).
    pub reach_mm: f64,
    /// Whether a wall sample counts as within reach only if no other wall hides it from the
    /// trajectory point (on by default).
    pub line_of_sight: bool,
    /// Trajectory points closer than this to the previous kept one are skipped (100 mm); a
    /// speed-up that changes reachability by at most this much.
    pub trajectory_spacing_mm: f64,
}

impl Default for ScoreConfig {
    fn default() -> Self {
        Self {
            thresholds: Thresholds::default(),
            tolerance_extra_mm: 50.0,
            sample_step_mm: 25.0,
            reach_mm: 3000.0,
            line_of_sight: true,
            trajectory_spacing_mm: 100.0,
        }
    }
}

/// The result of [`score_map`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MapScore {
    /// `occupied_near_wall / occupied_cells`, 0..=1 (0 if no cell is occupied).
    pub precision: f64,
    /// `covered_wall_mm / reachable_wall_mm`, 0..=1 (0 if no wall is within reach).
    pub recall: f64,
    /// `free_on_wall / free_cells`, 0..=1 (0 if no cell is free); lower is better.
    pub free_space_error: f64,
    /// Cells classified occupied.
    pub occupied_cells: u64,
    /// Occupied cells whose centre lies within `tolerance_mm` of a wall.
    pub occupied_near_wall: u64,
    /// Cells classified free.
    pub free_cells: u64,
    /// Free cells whose centre lies within one cell size of a wall.
    pub free_on_wall: u64,
    /// Total length of the ground-truth walls, mm.
    pub wall_length_mm: f64,
    /// Length of wall within reach of the trajectory, mm.
    pub reachable_wall_mm: f64,
    /// Length of reachable wall with an occupied cell within `tolerance_mm`, mm.
    pub covered_wall_mm: f64,
    /// The match tolerance used: one cell + `tolerance_extra_mm`, mm.
    pub tolerance_mm: f64,
}

impl fmt::Display for MapScore {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "precision {:.3} ({} of {} occupied cells within {:.0} mm of a wall), \
             recall {:.3} ({:.2} of {:.2} m of wall within reach), \
             free-space error {:.3} ({} of {} free cells on a wall)",
            self.precision,
            self.occupied_near_wall,
            self.occupied_cells,
            self.tolerance_mm,
            self.recall,
            self.covered_wall_mm / 1000.0,
            self.reachable_wall_mm / 1000.0,
            self.free_space_error,
            self.free_on_wall,
            self.free_cells
        )
    }
}

fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Score `map` against `walls`, with `trajectory` (world mm) for reachability.
pub fn score_map<M: OccupancyMap + ?Sized>(
    map: &M,
    walls: &[Wall],
    trajectory: &[Point2<f64>],
    config: &ScoreConfig,
) -> MapScore {
    let geom = map.geometry();
    let res = geom.resolution_mm();
    let tol = res + config.tolerance_extra_mm.max(0.0);
    let walls: Vec<Wall> = walls
        .iter()
        .copied()
        .filter(|(a, b)| {
            a.coords
                .iter()
                .chain(b.coords.iter())
                .all(|v| v.is_finite())
        })
        .collect();
    let traj = thin(trajectory, config.trajectory_spacing_mm);
    let step = if config.sample_step_mm > 0.0 {
        config.sample_step_mm
    } else {
        25.0
    };
    // Only the part of each wall near the map or within reach of the path can count, so the
    // walls are clipped to that box first: the cost then depends on the map and the path, not
    // on how far the walls run (a 20 km wall costs what a 20 m one does).
    let roi = region_of_interest(map, &traj, tol + res + step, config.reach_mm + step);
    let clipped: Vec<(usize, Wall, f64, f64)> = walls
        .iter()
        .enumerate()
        .filter_map(|(i, (a, b))| {
            let (t0, t1) = clip(roi?, *a, *b)?;
            Some((i, (a + (b - a) * t0, a + (b - a) * t1), t0, t1))
        })
        .collect();
    let near: Vec<Wall> = clipped.iter().map(|c| c.1).collect();
    let index = WallIndex::new(&near, tol.max(res));
    let (mut occupied, mut occ_near, mut free, mut free_on_wall) = (0u64, 0u64, 0u64, 0u64);
    for (c, p) in map.known_occupancy() {
        let centre = geom.cell_center(c);
        match config.thresholds.classify(Some(p)) {
            CellState::Occupied => {
                occupied += 1;
                occ_near += u64::from(index.any_within(centre, tol));
            }
            CellState::Free => {
                free += 1;
                free_on_wall += u64::from(index.any_within(centre, res));
            }
            CellState::Unknown => {}
        }
    }
    let (mut total, mut reachable, mut covered) = (0.0, 0.0, 0.0);
    let mut scratch = Vec::new();
    let mut next = clipped.iter().enumerate().peekable();
    for (wi, (a, b)) in walls.iter().enumerate() {
        let len = (b - a).norm();
        total += len;
        let n = (len / step).ceil().max(1.0);
        let piece = len / n;
        // Sample k sits at (k + 0.5) / n along the wall; those outside the clipped range are
        // neither within reach nor near an occupied cell.
        let (own, k0, k1) = match next.next_if(|(_, c)| c.0 == wi) {
            Some((own, &(_, _, t0, t1))) => (
                own,
                (t0 * n - 0.5).ceil().clamp(0.0, n),
                ((t1 * n - 0.5).floor() + 1.0).clamp(0.0, n),
            ),
            None => (usize::MAX, 0.0, 0.0),
        };
        if traj.is_empty() {
            reachable += piece * (n - (k1 - k0).max(0.0));
        }
        let mut k = k0;
        while k < k1 {
            let s = a + (b - a) * ((k + 0.5) / n);
            k += 1.0;
            let in_reach = traj.is_empty()
                || traj.iter().any(|q| {
                    (s - q).norm() <= config.reach_mm
                        && (!config.line_of_sight
                            || index.clear_view(*q, s, step, own, &mut scratch))
                });
            if !in_reach {
                continue;
            }
            reachable += piece;
            if occupied_cell_near(map, &config.thresholds, s, tol) {
                covered += piece;
            }
        }
    }
    MapScore {
        precision: ratio(occ_near as f64, occupied as f64),
        recall: ratio(covered, reachable),
        free_space_error: ratio(free_on_wall as f64, free as f64),
        occupied_cells: occupied,
        occupied_near_wall: occ_near,
        free_cells: free,
        free_on_wall,
        wall_length_mm: total,
        reachable_wall_mm: reachable,
        covered_wall_mm: covered,
        tolerance_mm: tol,
    }
}

/// Axis-aligned box, mm: (min, max).
type Aabb = (Point2<f64>, Point2<f64>);

/// The box outside which no wall sample can be covered or within reach: the map's known
/// cells grown by `map_pad`, and the path grown by `path_pad`.
fn region_of_interest<M: OccupancyMap + ?Sized>(
    map: &M,
    traj: &[Point2<f64>],
    map_pad: f64,
    path_pad: f64,
) -> Option<Aabb> {
    let geom = map.geometry();
    let grow = |(lo, hi): Aabb, d: f64| {
        (
            Point2::new(lo.x - d, lo.y - d),
            Point2::new(hi.x + d, hi.y + d),
        )
    };
    let union = |a: Option<Aabb>, b: Aabb| match a {
        None => b,
        Some((lo, hi)) => (
            Point2::new(lo.x.min(b.0.x), lo.y.min(b.0.y)),
            Point2::new(hi.x.max(b.1.x), hi.y.max(b.1.y)),
        ),
    };
    let mut roi = map.known_bounds().map(|r| {
        let lo = geom.cell_corner(r.min);
        let hi = geom.cell_corner(CellIndex::new(
            r.max.x.saturating_add(1),
            r.max.y.saturating_add(1),
        ));
        grow((lo, hi), map_pad)
    });
    for q in traj {
        roi = Some(union(roi, grow((*q, *q), path_pad)));
    }
    roi
}

/// The parameter range `[t0, t1]` of segment `ab` inside `roi` (Liang-Barsky), if any.
fn clip((lo, hi): Aabb, a: Point2<f64>, b: Point2<f64>) -> Option<(f64, f64)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

fn thin(trajectory: &[Point2<f64>], spacing: f64) -> Vec<Point2<f64>> {
    let mut out: Vec<Point2<f64>> = Vec::new();
    for p in trajectory
        .iter()
        .filter(|p| p.x.is_finite() && p.y.is_finite())
    {
        if out.last().is_none_or(|l| (p - l).norm() >= spacing) {
            out.push(*p);
        }
    }
    out
}

fn occupied_cell_near<M: OccupancyMap + ?Sized>(
    map: &M,
    t: &Thresholds,
    s: Point2<f64>,
    tol: f64,
) -> bool {
    let geom = map.geometry();
    let (Some(lo), Some(hi)) = (
        geom.world_to_cell(s - Vector2::new(tol, tol)),
        geom.world_to_cell(s + Vector2::new(tol, tol)),
    ) else {
        return false;
    };
    (lo.y..=hi.y).any(|y| {
        (lo.x..=hi.x).any(|x| {
            let c = CellIndex::new(x, y);
            (geom.cell_center(c) - s).norm() <= tol && map.classify(c, t) == CellState::Occupied
        })
    })
}

/// Distance from `p` to segment `ab`.
pub fn distance_to_segment(p: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

fn cross(o: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Whether segments `pq` and `ab` share a point (touching counts).
fn segments_intersect(p: Point2<f64>, q: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> bool {
    let (d1, d2) = (cross(a, b, p), cross(a, b, q));
    let (d3, d4) = (cross(p, q, a), cross(p, q, b));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |o: Point2<f64>, s: Point2<f64>, e: Point2<f64>, d: f64| {
        d == 0.0
            && o.x.min(e.x) <= s.x
            && s.x <= o.x.max(e.x)
            && o.y.min(e.y) <= s.y
            && s.y <= o.y.max(e.y)
    };
    on(a, p, b, d1) || on(a, q, b, d2) || on(p, a, q, d3) || on(p, b, q, d4)
}

/// Walls bucketed on a coarse grid, each inserted into every bucket its bounding box (grown by
/// `pad`) touches, so "any wall within r <= pad of p" only looks at p's bucket.
struct WallIndex<'a> {
    walls: &'a [Wall],
    bucket_mm: f64,
    buckets: HashMap<(i64, i64), Vec<u32>>,
}

impl<'a> WallIndex<'a> {
    fn new(walls: &'a [Wall], pad: f64) -> Self {
        let bucket_mm = 1000.0f64.max(4.0 * pad);
        let mut buckets: HashMap<(i64, i64), Vec<u32>> = HashMap::new();
        for (i, (a, b)) in walls.iter().enumerate() {
            let key = |v: f64| (v / bucket_mm).floor() as i64;
            for bx in key(a.x.min(b.x) - pad)..=key(a.x.max(b.x) + pad) {
                for by in key(a.y.min(b.y) - pad)..=key(a.y.max(b.y) + pad) {
                    // Only buckets the segment (grown by pad) really passes near.
                    let centre =
                        Point2::new((bx as f64 + 0.5) * bucket_mm, (by as f64 + 0.5) * bucket_mm);
                    if distance_to_segment(centre, *a, *b)
                        <= pad + bucket_mm * std::f64::consts::FRAC_1_SQRT_2
                    {
                        buckets.entry((bx, by)).or_default().push(i as u32);
                    }
                }
            }
        }
        Self {
            walls,
            bucket_mm,
            buckets,
        }
    }

    fn key(&self, p: Point2<f64>) -> (i64, i64) {
        (
            (p.x / self.bucket_mm).floor() as i64,
            (p.y / self.bucket_mm).floor() as i64,
        )
    }

    fn wall(&self, i: u32) -> Option<&Wall> {
        self.walls.get(i as usize)
    }

    fn any_within(&self, p: Point2<f64>, r: f64) -> bool {
        self.buckets.get(&self.key(p)).is_some_and(|ws| {
            ws.iter()
                .filter_map(|&i| self.wall(i))
                .any(|(a, b)| distance_to_segment(p, *a, *b) <= r)
        })
    }

    /// No wall crosses the segment from `q` to the point `stop_short` before `s` (on wall
    /// `own`, which is never an obstacle to its own samples).
    fn clear_view(
        &self,
        q: Point2<f64>,
        s: Point2<f64>,
        stop_short: f64,
        own: usize,
        seen: &mut Vec<u32>,
    ) -> bool {
        let d = s - q;
        let len = d.norm();
        if len <= stop_short {
            return true;
        }
        let end = q + d * ((len - stop_short) / len);
        let (k0, k1) = (self.key(q), self.key(end));
        seen.clear();
        for bx in k0.0.min(k1.0)..=k0.0.max(k1.0) {
            for by in k0.1.min(k1.1)..=k0.1.max(k1.1) {
                for &i in self.buckets.get(&(bx, by)).map_or(&[][..], Vec::as_slice) {
                    if i as usize == own || seen.contains(&i) {
                        continue;
                    }
                    seen.push(i);
                    if let Some((a, b)) = self.wall(i) {
                        if segments_intersect(q, end, *a, *b) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::grid::{GridGeometry, OccupancyGrid};
    use crate::mapping::test_support::FixedMap as Fixed;

    fn square_room() -> Vec<Wall> {
        let p = |x, y| Point2::new(x, y);
        vec![
            (p(0.0, 0.0), p(4000.0, 0.0)),
            (p(4000.0, 0.0), p(4000.0, 4000.0)),
            (p(4000.0, 4000.0), p(0.0, 4000.0)),
            (p(0.0, 4000.0), p(0.0, 0.0)),
        ]
    }

    /// Cells on a wall occupied, cells well inside free, as a perfect sensor would see them.
    fn perfect_map(walls: &[Wall]) -> OccupancyGrid<f32> {
        let mut g = OccupancyGrid::new(GridGeometry::default(), -1.0);
        for y in -4..84 {
            for x in -4..84 {
                let c = CellIndex::new(x, y);
                let p = g.geometry().cell_center(c);
                let d = walls
                    .iter()
                    .map(|(a, b)| distance_to_segment(p, *a, *b))
                    .fold(f64::INFINITY, f64::min);
                let inside = p.x > 0.0 && p.x < 4000.0 && p.y > 0.0 && p.y < 4000.0;
                if d <= 25.0 {
                    g.set(c, 1.0);
                } else if inside && d > 50.0 {
                    g.set(c, 0.0);
                }
            }
        }
        g
    }

    #[test]
    fn perfect_map_of_a_square_room_scores_full_marks() {
        let walls = square_room();
        let map = Fixed(perfect_map(&walls));
        let s = score_map(
            &map,
            &walls,
            &[Point2::new(2000.0, 2000.0)],
            &ScoreConfig::default(),
        );
        assert_eq!(s.precision, 1.0, "{s}");
        assert!(s.recall > 0.99, "{s}");
        assert_eq!(s.free_space_error, 0.0, "{s}");
        assert!((s.wall_length_mm - 16_000.0).abs() < 1e-6);
        assert!((s.reachable_wall_mm - 16_000.0).abs() < 1e-6, "{s}");
        assert!(s.to_string().starts_with("precision 1.000 ("));
        assert!(serde_json::to_string(&s).unwrap().contains("\"recall\":"));
    }

    #[test]
    fn noise_lowers_every_score() {
        let walls = square_room();
        let mut g = perfect_map(&walls);
        // Deterministic pseudo-random noise: phantom obstacles, missing wall, false free.
        let mut seed = 12345u64;
        let mut rnd = |n: i32| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) % n as u64) as i32
        };
        for _ in 0..60 {
            g.set(CellIndex::new(10 + rnd(60), 10 + rnd(60)), 0.9);
        }
        for x in 0..40 {
            g.set(CellIndex::new(x, 0), 0.5);
            g.set(CellIndex::new(x, -1), 0.5);
        }
        for y in 20..30 {
            g.set(CellIndex::new(79, y), 0.0);
            g.set(CellIndex::new(80, y), 0.0);
        }
        let s = score_map(
            &Fixed(g),
            &walls,
            &[Point2::new(2000.0, 2000.0)],
            &ScoreConfig::default(),
        );
        assert!(s.precision < 0.95 && s.precision > 0.7, "{s}");
        assert!(s.recall < 0.9 && s.recall > 0.8, "{s}");
        assert!(s.free_space_error > 0.0, "{s}");
    }

    #[test]
    fn reach_and_line_of_sight_limit_recall_to_what_could_be_seen() {
        let mut walls = square_room();
        let map = Fixed(perfect_map(&walls));
        // Robot only near the bottom wall: the top wall (3.7 m away) is out of reach.
        let traj = [Point2::new(1500.0, 300.0), Point2::new(2500.0, 300.0)];
        let s = score_map(&map, &walls, &traj, &ScoreConfig::default());
        assert!(
            s.reachable_wall_mm < 12_000.0 && s.reachable_wall_mm > 4_000.0,
            "{s}"
        );
        // A screen between robot and the left half hides it; the map never saw the screen.
        walls.push((Point2::new(1000.0, 100.0), Point2::new(1000.0, 2900.0)));
        let hidden = score_map(&map, &walls, &traj, &ScoreConfig::default());
        let no_los = score_map(
            &map,
            &walls,
            &traj,
            &ScoreConfig {
                line_of_sight: false,
                ..Default::default()
            },
        );
        assert!(
            hidden.reachable_wall_mm < no_los.reachable_wall_mm - 1000.0,
            "{hidden} / {no_los}"
        );
    }

    #[test]
    fn walls_far_beyond_the_map_only_add_length() {
        let walls = square_room();
        let map = Fixed(perfect_map(&walls));
        let mut far = walls.clone();
        // A wall through the room's floor that runs 10 km each way, and one far away.
        far.push((Point2::new(-1e7, 2000.0), Point2::new(1e7, 2000.0)));
        far.push((Point2::new(9e6, 9e6), Point2::new(-9e6, 9e6)));
        for traj in [vec![], vec![Point2::new(2000.0, 1000.0)]] {
            let near = score_map(
                &map,
                &[
                    walls.clone(),
                    vec![(Point2::new(-1e7, 2000.0), Point2::new(1e7, 2000.0))],
                ]
                .concat(),
                &traj,
                &ScoreConfig::default(),
            );
            let s = score_map(&map, &far, &traj, &ScoreConfig::default());
            assert_eq!(s.precision, near.precision);
            assert_eq!(s.free_space_error, near.free_space_error);
            assert!(
                (s.covered_wall_mm - near.covered_wall_mm).abs() < 1e-6,
                "{s}"
            );
            assert!(
                (s.wall_length_mm - 16_000.0 - 2e7 - 1.8e7).abs() < 1e-3,
                "{s}"
            );
            if traj.is_empty() {
                // Everything is within reach without a path; nothing far is covered.
                assert!((s.reachable_wall_mm - s.wall_length_mm).abs() < 1e-3, "{s}");
            } else {
                assert_eq!(s.reachable_wall_mm, near.reachable_wall_mm, "{s}");
                assert!(s.reachable_wall_mm < 20_000.0, "{s}");
            }
        }
    }

    #[test]
    fn clipping_keeps_the_sampled_part_exactly() {
        let p = Point2::new;
        let roi = (p(0.0, 0.0), p(10.0, 10.0));
        assert_eq!(
            clip(roi, p(-10.0, 5.0), p(20.0, 5.0)),
            Some((1.0 / 3.0, 2.0 / 3.0))
        );
        assert_eq!(clip(roi, p(2.0, 2.0), p(3.0, 3.0)), Some((0.0, 1.0)));
        assert_eq!(clip(roi, p(-10.0, -1.0), p(20.0, -1.0)), None);
        assert_eq!(clip(roi, p(11.0, 0.0), p(11.0, 10.0)), None);
    }

    #[test]
    fn segment_helpers() {
        let p = |x, y| Point2::new(x, y);
        assert_eq!(
            distance_to_segment(p(0.0, 5.0), p(-1.0, 0.0), p(1.0, 0.0)),
            5.0
        );
        assert_eq!(
            distance_to_segment(p(4.0, 4.0), p(0.0, 0.0), p(1.0, 0.0)),
            5.0
        );
        assert!(segments_intersect(
            p(0.0, 0.0),
            p(2.0, 2.0),
            p(0.0, 2.0),
            p(2.0, 0.0)
        ));
        assert!(segments_intersect(
            p(0.0, 0.0),
            p(1.0, 1.0),
            p(1.0, 1.0),
            p(3.0, 0.0)
        ));
        assert!(!segments_intersect(
            p(0.0, 0.0),
            p(1.0, 1.0),
            p(2.0, 2.0),
            p(3.0, 3.0)
        ));
        assert!(!segments_intersect(
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(0.0, 1.0),
            p(1.0, 1.0)
        ));
    }
}
