//! Where a new robot appears.
//!
//! MobileSim puts robot *k* 1 m further in −y than the start pose, whatever is there: in a
//! factory that keeps counting after clients leave, the sixth robot in `box10m` lands inside
//! its south wall and the seventh outside the room. Here a robot goes to the first place that
//! is free, trying MobileSim's column first (so `-r`-style fleets look as they do in
//! MobileSim) and then the free space nearest the start:
//!
//! * free: no wall within the robot's radius plus a margin, and no other robot (at its
//!   current true position) within two radii plus a margin;
//! * inside: reachable from the start pose by driving, found by a flood fill over a 100 mm
//!   lattice through free cells, so a place beyond a wall (outside the room, or another closed
//!   room) is never chosen.
//!
//! Places of robots that left are free again, so they are reused. The lattice is computed once
//! per world and bounded ([`MAX_CELLS`]); if nothing is free the caller is told.

use std::collections::{HashSet, VecDeque};
use std::sync::Mutex;

use nalgebra::{Isometry2, Point2, Vector2};

use crate::world::World;

/// Lattice pitch, mm.
pub const PITCH_MM: f64 = 100.0;
/// Most lattice cells visited (a 50 m x 50 m floor at 100 mm).
pub const MAX_CELLS: usize = 250_000;
/// MobileSim's spacing of the robots it places, mm along −y.
pub const COLUMN_MM: f64 = 1000.0;
/// Free space kept beyond the robot's radius, mm.
pub const MARGIN_MM: f64 = 50.0;
/// How far past the walls' bounding box the flood fill may go, mm (maps without an outer
/// wall, and the empty world, still get room for a fleet).
const OPEN_MARGIN_MM: f64 = 10_000.0;

/// The lattice cells reachable from the start, in order of driving distance.
#[derive(Debug)]
pub struct SpawnArea {
    home: Point2<f64>,
    cells: Vec<(i64, i64)>,
    reachable: HashSet<(i64, i64)>,
    /// The lowest and highest lattice indices of `cells`.
    extent: ((i64, i64), (i64, i64)),
    /// The last call's marks, kept for the next call if it only adds robots (a fleet placed
    /// one after the other).
    marks: Mutex<Option<Marks>>,
}

/// Which cells are too near a robot, for a given list of robots.
#[derive(Debug)]
struct Marks {
    others: Vec<Point2<f64>>,
    spacing: f64,
    taken: Vec<bool>,
    /// Every cell of `cells` before this one is taken.
    first_free: usize,
}

impl SpawnArea {
    /// Flood-fills `world` from `home` through cells with `radius_mm` clear of every wall.
    pub fn new(world: &World, home: Point2<f64>, radius_mm: f64) -> SpawnArea {
        let clear_r = radius_mm + MARGIN_MM;
        let b = world.bounds();
        let (lo, hi) = (
            Point2::new(b.min.x - OPEN_MARGIN_MM, b.min.y - OPEN_MARGIN_MM),
            Point2::new(b.max.x + OPEN_MARGIN_MM, b.max.y + OPEN_MARGIN_MM),
        );
        let centre = |(i, j): (i64, i64)| {
            Point2::new(home.x + i as f64 * PITCH_MM, home.y + j as f64 * PITCH_MM)
        };
        let free = |c: (i64, i64)| {
            let p = centre(c);
            (lo.x..=hi.x).contains(&p.x)
                && (lo.y..=hi.y).contains(&p.y)
                && !world.intersects_polygon(&octagon(p, clear_r))
        };
        let mut cells = vec![(0, 0)];
        let mut reachable = HashSet::from([(0, 0)]);
        let mut queue = VecDeque::from([(0i64, 0i64)]);
        while let Some((i, j)) = queue.pop_front() {
            for n in [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)] {
                if reachable.len() >= MAX_CELLS {
                    break;
                }
                if !reachable.contains(&n) && free(n) {
                    reachable.insert(n);
                    cells.push(n);
                    queue.push_back(n);
                }
            }
        }
        // The start cell is the map's own choice even if a wall is near it; it is not free
        // space for anyone else unless the fill reached it from a free neighbour.
        let mut extent = ((0i64, 0i64), (0i64, 0i64));
        for &(i, j) in &cells {
            extent.0 = (extent.0 .0.min(i), extent.0 .1.min(j));
            extent.1 = (extent.1 .0.max(i), extent.1 .1.max(j));
        }
        SpawnArea {
            home,
            cells,
            reachable,
            extent,
            marks: Mutex::new(None),
        }
    }

    fn centre(&self, (i, j): (i64, i64)) -> Point2<f64> {
        Point2::new(
            self.home.x + i as f64 * PITCH_MM,
            self.home.y + j as f64 * PITCH_MM,
        )
    }

    /// Where a new robot goes, facing `th_rad`, given the positions of the robots already
    /// there: the first free place of MobileSim's column below the start, else the free
    /// reachable cell nearest the start; `None` if every reachable place is taken.
    pub fn choose(
        &self,
        th_rad: f64,
        others: &[Point2<f64>],
        radius_mm: f64,
    ) -> Option<Isometry2<f64>> {
        let spacing = 2.0 * radius_mm + 2.0 * MARGIN_MM;
        // The lattice cells too near another robot, marked (each robot marks the few
        // hundred around it) so the search tests a bit per cell; kept for the next call
        // when it only adds robots, so a fleet of a thousand places in a fraction of a
        // second.
        let ((i0, j0), (i1, j1)) = self.extent;
        let width = usize::try_from(i1 - i0 + 1).unwrap_or(0);
        let height = usize::try_from(j1 - j0 + 1).unwrap_or(0);
        let index = |(i, j): (i64, i64)| -> Option<usize> {
            let (x, y) = (usize::try_from(i - i0).ok()?, usize::try_from(j - j0).ok()?);
            (x < width && y < height).then_some(y * width + x)
        };
        let mut guard = self.marks.lock().unwrap_or_else(|e| e.into_inner());
        let mut marks = match guard.take() {
            Some(m) if m.spacing == spacing && others.starts_with(&m.others) => m,
            _ => Marks {
                others: Vec::new(),
                spacing,
                taken: vec![false; width.saturating_mul(height)],
                first_free: 0,
            },
        };
        let reach = (spacing / PITCH_MM).ceil() as i64 + 1;
        for o in others.get(marks.others.len()..).unwrap_or_default() {
            let ci = ((o.x - self.home.x) / PITCH_MM).round() as i64;
            let cj = ((o.y - self.home.y) / PITCH_MM).round() as i64;
            for j in (cj - reach).max(j0)..=(cj + reach).min(j1) {
                for i in (ci - reach).max(i0)..=(ci + reach).min(i1) {
                    if (self.centre((i, j)) - o).norm() < spacing {
                        if let Some(t) = index((i, j)).and_then(|k| marks.taken.get_mut(k)) {
                            *t = true;
                        }
                    }
                }
            }
        }
        marks.others = others.to_vec();
        let taken = &marks.taken;
        let untaken = |cell: (i64, i64)| index(cell).and_then(|k| taken.get(k)) == Some(&false);
        let at = |p: Point2<f64>| Isometry2::new(p.coords, th_rad);
        let step = (COLUMN_MM / PITCH_MM).round() as i64;
        let column = (0..=others.len() as i64)
            .map(|k| (0, -k * step))
            .find(|cell| self.reachable.contains(cell) && untaken(*cell));
        let (place, first_free) = match column {
            Some(cell) => (Some(at(self.centre(cell))), marks.first_free),
            None => {
                let found = self
                    .cells
                    .iter()
                    .enumerate()
                    .skip(marks.first_free)
                    .find(|(_, c)| untaken(**c));
                (
                    found.map(|(_, c)| at(self.centre(*c))),
                    found.map_or(self.cells.len(), |(k, _)| k),
                )
            }
        };
        marks.first_free = first_free;
        *guard = Some(marks);
        place
    }
}

/// A regular octagon around `c` whose inscribed circle has radius `r`.
fn octagon(c: Point2<f64>, r: f64) -> [Point2<f64>; 8] {
    let outer = r / (std::f64::consts::PI / 8.0).cos();
    std::array::from_fn(|k| {
        let a = (k as f64 + 0.5) * std::f64::consts::FRAC_PI_4;
        c + Vector2::new(a.cos(), a.sin()) * outer
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{bundled, MapFile};

    fn box10m() -> World {
        World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap())
    }

    #[test]
    fn fills_the_room_and_nothing_outside_it() {
        let w = box10m();
        let a = SpawnArea::new(&w, Point2::origin(), 250.0);
        let b = w.bounds();
        for c in &a.cells {
            let p = a.centre(*c);
            assert!(b.contains(p), "{p:?} is outside the room");
            assert!(!w.intersects_polygon(&octagon(p, 300.0)) || *c == (0, 0));
        }
        // 10 m x 10 m less a 0.3 m border and the block: about 8 800 cells of 100 mm.
        assert!(
            a.cells.len() > 7000 && a.cells.len() < 9500,
            "{}",
            a.cells.len()
        );
    }

    #[test]
    fn a_fleet_fills_the_column_then_the_nearest_free_space() {
        let w = box10m();
        let a = SpawnArea::new(&w, Point2::origin(), 250.0);
        let mut placed: Vec<Point2<f64>> = Vec::new();
        for _ in 0..12 {
            let p = a.choose(0.0, &placed, 250.0).unwrap();
            placed.push(p.translation.vector.into());
        }
        // MobileSim's column while it is inside the room: 0, -1, ... -4 m.
        for (k, p) in placed.iter().take(5).enumerate() {
            assert_eq!((p.x, p.y), (0.0, -1000.0 * k as f64));
        }
        for p in &placed {
            assert!(p.y > -4700.0 && p.y < 4700.0 && p.x.abs() < 4700.0, "{p:?}");
        }
        for (i, p) in placed.iter().enumerate() {
            for q in &placed[i + 1..] {
                assert!((p - q).norm() >= 600.0, "{p:?} {q:?}");
            }
        }
        // A robot that left frees its place for the next one.
        let gone = placed.remove(2);
        let again = a.choose(0.0, &placed, 250.0).unwrap();
        assert_eq!(Point2::from(again.translation.vector), gone);
    }

    #[test]
    fn a_full_room_has_no_place() {
        let w = World::from_map(
            &MapFile::parse(
                "2D-Map\nLINES\n-400 -400 400 -400\n400 -400 400 400\n400 400 -400 400\n-400 400 -400 -400\n",
            )
            .unwrap(),
        );
        let a = SpawnArea::new(&w, Point2::origin(), 250.0);
        let first = a.choose(0.0, &[], 250.0).unwrap();
        assert_eq!(first, Isometry2::identity());
        assert_eq!(a.choose(0.0, &[Point2::origin()], 250.0), None);
    }
}
