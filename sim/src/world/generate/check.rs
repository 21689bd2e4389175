//! Measures a generated map from its segments alone, the way a reviewer would: rasterised flood
//! fills for closedness and reach, exact distances for clearances and passages, and the free-side
//! angle at every vertex for the corners. Knows nothing about how the generator works.

use std::collections::{HashMap, VecDeque};
use std::f64::consts::PI;

use nalgebra::{Point2, Vector2};

use crate::world::{MapFile, World};

type P = Point2<f64>;

/// Grid pitch of the flood fills, mm.
pub(super) const CELL_MM: f64 = 50.0;
/// A P3-DX's turning radius (0.33 m) and 50 mm to spare.
pub(super) const DISC_MM: f64 = 380.0;

pub(super) fn point_segment(p: P, a: P, b: P) -> (f64, P) {
    let d = b - a;
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = a + d * t;
    ((p - q).norm(), q)
}

/// Distance between two segments and the closest pair of points.
pub(super) fn closest_pair(a0: P, a1: P, b0: P, b1: P) -> (f64, P, P) {
    let cross = |o: P, a: P, b: P| (a - o).perp(&(b - o));
    if cross(a0, a1, b0) * cross(a0, a1, b1) < 0.0 && cross(b0, b1, a0) * cross(b0, b1, a1) < 0.0 {
        return (0.0, a0, a0);
    }
    let mut best = (f64::INFINITY, a0, a0);
    for (p, (d, q)) in [
        (a0, point_segment(a0, b0, b1)),
        (a1, point_segment(a1, b0, b1)),
    ] {
        if d < best.0 {
            best = (d, p, q);
        }
    }
    for (q, (d, p)) in [
        (b0, point_segment(b0, a0, a1)),
        (b1, point_segment(b1, a0, a1)),
    ] {
        if d < best.0 {
            best = (d, p, q);
        }
    }
    best
}

struct Grid {
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
}

impl Grid {
    fn idx(&self, p: P) -> Option<usize> {
        let (i, j) = ((p.x - self.x0) / CELL_MM, (p.y - self.y0) / CELL_MM);
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| i as usize + j as usize * self.nx)
    }

    fn neighbours(&self, k: usize) -> impl Iterator<Item = usize> {
        let (i, j, nx, ny) = (k % self.nx, k / self.nx, self.nx, self.ny);
        [
            (i > 0).then(|| k - 1),
            (i + 1 < nx).then(|| k + 1),
            (j > 0).then(|| k - nx),
            (j + 1 < ny).then(|| k + nx),
        ]
        .into_iter()
        .flatten()
    }

    fn on_border(&self, k: usize) -> bool {
        let (i, j) = (k % self.nx, k / self.nx);
        i == 0 || j == 0 || i + 1 == self.nx || j + 1 == self.ny
    }

    /// 4-connected flood fill from `from` through cells where `open` holds.
    fn fill(&self, from: usize, open: &[bool]) -> Vec<bool> {
        let mut seen = vec![false; self.nx * self.ny];
        if !open.get(from).copied().unwrap_or(false) {
            return seen;
        }
        let mut queue = VecDeque::from([from]);
        seen[from] = true;
        while let Some(k) = queue.pop_front() {
            for n in self.neighbours(k) {
                if open[n] && !seen[n] {
                    seen[n] = true;
                    queue.push_back(n);
                }
            }
        }
        seen
    }

    /// Every cell whose centre is within `r` of the segment (plain arithmetic: this is the hot
    /// loop of the checks, and unoptimised test builds are slow with vector types).
    fn stamp(&self, a: P, b: P, r: f64, out: &mut [bool]) {
        let (ax, ay, dx, dy) = (a.x, a.y, b.x - a.x, b.y - a.y);
        let l2 = dx * dx + dy * dy;
        let r2 = r * r;
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n.saturating_sub(1));
        let i0 = clamp((ax.min(b.x) - r - self.x0) / CELL_MM, self.nx);
        let i1 = clamp((ax.max(b.x) + r - self.x0) / CELL_MM, self.nx);
        let j0 = clamp((ay.min(b.y) - r - self.y0) / CELL_MM, self.ny);
        let j1 = clamp((ay.max(b.y) + r - self.y0) / CELL_MM, self.ny);
        for j in j0..=j1 {
            let py = self.y0 + (j as f64 + 0.5) * CELL_MM - ay;
            let row = j * self.nx;
            for i in i0..=i1 {
                let px = self.x0 + (i as f64 + 0.5) * CELL_MM - ax;
                let t = if l2 > 0.0 {
                    ((px * dx + py * dy) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (ex, ey) = (px - t * dx, py - t * dy);
                if ex * ex + ey * ey <= r2 {
                    out[row + i] = true;
                }
            }
        }
    }
}

/// A free-side corner at a vertex: `angle_deg` is the free-space angle for a concave corner and
/// the solid angle for a convex one.
#[derive(Debug, Clone, Copy)]
pub(super) struct Corner {
    pub angle_deg: f64,
    pub convex: bool,
}

#[derive(Debug)]
pub(super) struct Analysis {
    /// The point flood fill from the start reached the edge of the walls' bounding box.
    pub leaks: bool,
    /// Segment ends that no other segment shares: gaps in the outline.
    pub dangling: usize,
    pub start_clearance: f64,
    /// Distance to the first wall straight ahead of the start, and whether that wall belongs to
    /// the building (not an island).
    pub first_wall: Option<(f64, bool)>,
    /// Share of the floor a point reaches from the start that the robot's disc sweeps.
    pub disc_share: f64,
    /// Free floor a point reaches, m^2.
    pub free_m2: f64,
    /// Islands (segment groups not joined to the building).
    pub islands: usize,
    /// Smallest gap between an island and anything else, mm.
    pub island_gap: f64,
    /// Free passages narrower than 1 m: width, middle, and the two segments (indices into the
    /// map's lines).
    pub narrow: Vec<(f64, P, usize, usize)>,
    pub corners: Vec<Corner>,
    /// Free vertices whose sides could not be probed (too tight to tell).
    pub unprobed: usize,
    /// Segments of 0.5 m or more neither along nor across the longest one (5 deg or more off).
    pub angled_walls: usize,
    /// Bounding box of the walls, m.
    pub size_m: (f64, f64),
    pub segments: usize,
}

fn key(p: P) -> (i64, i64) {
    (p.x.round() as i64, p.y.round() as i64)
}

fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Whether the straight line from `p` to `q` (closest points of two walls) crosses no other wall
/// and does not run along one (the side of a block between its top and the wall it stands on):
/// only then is the gap between them a passage.
fn open_between(segs: &[(P, P)], p: P, q: P) -> bool {
    let mid = nalgebra::center(&p, &q);
    if segs.iter().any(|&(a, b)| point_segment(mid, a, b).0 < 1.0) {
        return false;
    }
    let d = q - p;
    let (p, q) = (p + d * 1e-3, q - d * 1e-3);
    let cross = |o: P, a: P, b: P| (a - o).perp(&(b - o));
    !segs.iter().any(|&(a, b)| {
        cross(p, q, a) * cross(p, q, b) < 0.0 && cross(a, b, p) * cross(a, b, q) < 0.0
    })
}

pub(super) fn analyse(map: &MapFile) -> Analysis {
    let segs: Vec<(P, P)> = map.lines.iter().map(|l| (l.a, l.b)).collect();
    let world = World::from_map(map);
    let start = world.start_pose();
    let s = P::from(start.translation.vector);
    let (lo, hi) = map.lines_bounds().unwrap_or((s, s));
    let grid = Grid {
        x0: lo.x - 2.0 * CELL_MM,
        y0: lo.y - 2.0 * CELL_MM,
        nx: ((hi.x - lo.x) / CELL_MM) as usize + 5,
        ny: ((hi.y - lo.y) / CELL_MM) as usize + 5,
    };
    let n = grid.nx * grid.ny;
    // Walls drawn by sampling every 10 mm: consecutive samples are in 8-adjacent cells, and a
    // 4-connected fill cannot cross an 8-connected line.
    let mut wall = vec![false; n];
    for &(a, b) in &segs {
        let steps = ((b - a).norm() / 10.0).ceil() as usize + 1;
        for k in 0..=steps {
            if let Some(c) = grid.idx(a + (b - a) * (k as f64 / steps as f64)) {
                wall[c] = true;
            }
        }
    }
    let from = grid.idx(s).unwrap_or(0);
    let open: Vec<bool> = wall.iter().map(|w| !w).collect();
    let reach = grid.fill(from, &open);
    let leaks = (0..n).any(|k| reach[k] && grid.on_border(k));
    let free_cells = reach.iter().filter(|r| **r).count();

    // The disc: centres at least DISC_MM from every wall, reached from the start, then swept.
    let mut near = vec![false; n];
    for &(a, b) in &segs {
        grid.stamp(a, b, DISC_MM, &mut near);
    }
    let centres = grid.fill(from, &near.iter().map(|x| !x).collect::<Vec<_>>());
    // Sweeping the disc from the edge of the centres' region covers all it can reach.
    let r = (DISC_MM / CELL_MM) as i64;
    let offsets: Vec<(i64, i64)> = (-r..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f64) * CELL_MM * CELL_MM <= DISC_MM * DISC_MM)
        .collect();
    let mut swept = centres.clone();
    for k in 0..n {
        if centres[k] && grid.neighbours(k).any(|m| !centres[m]) {
            let (i, j) = ((k % grid.nx) as i64, (k / grid.nx) as i64);
            for &(dx, dy) in &offsets {
                let (x, y) = (i + dx, j + dy);
                if x >= 0 && y >= 0 && (x as usize) < grid.nx && (y as usize) < grid.ny {
                    swept[x as usize + y as usize * grid.nx] = true;
                }
            }
        }
    }
    let covered = (0..n).filter(|&k| reach[k] && swept[k]).count();
    let free_at = |p: P| grid.idx(p).is_some_and(|k| reach[k]);

    // Endpoint degree and groups of joined segments.
    let mut ends: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, &(a, b)) in segs.iter().enumerate() {
        ends.entry(key(a)).or_default().push(i);
        ends.entry(key(b)).or_default().push(i);
    }
    let dangling = ends.values().filter(|v| v.len() < 2).count();
    let mut parent: Vec<usize> = (0..segs.len()).collect();
    for list in ends.values() {
        for w in list.windows(2) {
            let (a, b) = (root(&mut parent, w[0]), root(&mut parent, w[1]));
            parent[a] = b;
        }
    }
    let group: Vec<usize> = (0..segs.len()).map(|i| root(&mut parent, i)).collect();
    let leftmost = (0..segs.len())
        .min_by(|&i, &j| {
            let x = |k: usize| segs[k].0.x.min(segs[k].1.x);
            x(i).total_cmp(&x(j))
        })
        .map(|i| group[i]);
    let mut groups: Vec<usize> = group.clone();
    groups.sort_unstable();
    groups.dedup();
    let islands = groups.len().saturating_sub(1);

    let mut island_gap = f64::INFINITY;
    let mut narrow = Vec::new();
    for i in 0..segs.len() {
        for j in i + 1..segs.len() {
            let ((a0, a1), (b0, b1)) = (segs[i], segs[j]);
            let shared = [a0, a1]
                .iter()
                .any(|p| key(*p) == key(b0) || key(*p) == key(b1));
            let (d, p, q) = closest_pair(a0, a1, b0, b1);
            if group[i] != group[j] {
                island_gap = island_gap.min(d);
            }
            if !shared && d > 0.0 && d < 1000.0 {
                let mid = nalgebra::center(&p, &q);
                if free_at(mid) && open_between(&segs, p, q) {
                    narrow.push((d, mid, i, j));
                }
            }
        }
    }

    let start_clearance = segs
        .iter()
        .map(|&(a, b)| point_segment(s, a, b).0)
        .fold(f64::INFINITY, f64::min);
    let first_wall = world
        .ray_cast(s, start.rotation.angle(), f64::INFINITY)
        .map(|h| (h.distance, Some(group[h.segment_index]) == leftmost));

    // Corners: at each vertex, the sectors between consecutive segments; a free sector under
    // 180 deg is a concave corner, over 180 deg a convex one.
    let mut corners = Vec::new();
    let mut unprobed = 0;
    for (&(x, y), list) in &ends {
        let v = P::new(x as f64, y as f64);
        let mut dirs: Vec<f64> = list
            .iter()
            .map(|&i| {
                let (a, b) = segs[i];
                let other = if key(a) == (x, y) { b } else { a };
                (other.y - v.y).atan2(other.x - v.x)
            })
            .collect();
        dirs.sort_by(f64::total_cmp);
        for k in 0..dirs.len() {
            let from = dirs[k];
            let to = if k + 1 < dirs.len() {
                dirs[k + 1]
            } else {
                dirs[0] + 2.0 * PI
            };
            let sector = (to - from).to_degrees();
            if dirs.len() < 2 || (sector - 180.0).abs() < 0.5 {
                continue;
            }
            let mid = (from + to) / 2.0;
            let u = Vector2::new(mid.cos(), mid.sin());
            let o = v + u;
            let room = world
                .ray_cast(o, mid, f64::INFINITY)
                .map_or(1000.0, |h| h.distance);
            let r = (room / 2.0).min(300.0);
            if r < 30.0 {
                unprobed += 1;
                continue;
            }
            if free_at(o + u * r) {
                let convex = sector > 180.0;
                corners.push(Corner {
                    angle_deg: if convex { 360.0 - sector } else { sector },
                    convex,
                });
            }
        }
    }

    let longest = segs
        .iter()
        .max_by(|a, b| (a.1 - a.0).norm().total_cmp(&(b.1 - b.0).norm()));
    let reference = longest.map_or(0.0, |&(a, b)| (b.y - a.y).atan2(b.x - a.x));
    let angled_walls = segs
        .iter()
        .filter(|&&(a, b)| {
            let off = ((b.y - a.y).atan2(b.x - a.x) - reference)
                .to_degrees()
                .rem_euclid(90.0);
            (a - b).norm() >= 500.0 && (5.0..=85.0).contains(&off)
        })
        .count();

    Analysis {
        leaks,
        dangling,
        start_clearance,
        first_wall,
        disc_share: covered as f64 / free_cells.max(1) as f64,
        free_m2: free_cells as f64 * CELL_MM * CELL_MM / 1e6,
        islands,
        island_gap,
        narrow,
        corners,
        unprobed,
        angled_walls,
        size_m: ((hi.x - lo.x) / 1000.0, (hi.y - lo.y) / 1000.0),
        segments: segs.len(),
    }
}
