//! Ray, sector and polygon queries over the [`World`], accelerated by its [`Grid`](super::index::Grid).
//!
//! Every query returns the same answer as testing every segment with the primitives in
//! [`geom`](super::geom) (the tests check this against brute force); the grid only decides which
//! segments need testing and when the answer can no longer change. Ties between segments at exactly
//! the same distance go to the lower segment index, so results are deterministic.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Point2, Vector2};

use super::geom::{self, ConvexPolygon, Prepared, Wedge};
use super::{ConeHit, Contact, RayHit, World};

/// Worlds with at most this many segments are scanned linearly: for a handful of walls that beats
/// any traversal (measured in `benches/raycast.rs`).
const LINEAR_MAX: usize = 16;

/// Best candidate so far: squared distance (or ray distance), segment, parameter on the segment.
#[derive(Debug, Clone, Copy)]
struct Best {
    key: f64,
    index: usize,
    t: f64,
}

impl Best {
    fn offer(best: &mut Option<Best>, key: f64, index: usize, t: f64) {
        let better = match best {
            None => true,
            Some(b) => key < b.key || (key == b.key && index < b.index),
        };
        if better {
            *best = Some(Best { key, index, t });
        }
    }
}

impl World {
    /// The nearest surface hit by the ray from `origin` in direction `angle`, within `max_range`
    /// (which may be infinite). A ray exactly along a segment does not hit it.
    pub fn ray_cast(&self, origin: Point2<f64>, angle: f64, max_range: f64) -> Option<RayHit> {
        if !(origin.x.is_finite() && origin.y.is_finite() && angle.is_finite()) || max_range.is_nan()
        {
            return None;
        }
        let u = Vector2::new(angle.cos(), angle.sin());
        let max = max_range.max(0.0);
        let best = if self.prepared.len() <= LINEAR_MAX {
            let mut best = None;
            for (index, seg) in self.prepared.iter().enumerate() {
                self.offer_ray(&mut best, origin, u, max, index, seg);
            }
            best
        } else {
            self.ray_grid(origin, u, max)
        }?;
        let seg = self.prepared.get(best.index)?;
        Some(RayHit {
            distance: best.key,
            point: origin + u * best.key,
            segment_index: best.index,
            incidence_angle: geom::incidence(u, seg),
        })
    }

    #[inline]
    fn offer_ray(
        &self,
        best: &mut Option<Best>,
        o: Point2<f64>,
        u: Vector2<f64>,
        max: f64,
        index: usize,
        seg: &Prepared,
    ) {
        let limit = best.map_or(max, |b| b.key);
        if let Some(s) = geom::ray_segment(o, u, seg, limit) {
            Best::offer(best, s, index, 0.0);
        }
    }

    /// Amanatides-Woo walk through the cells the ray crosses, stopping as soon as the best hit lies
    /// before the exit of the current cell (nothing in a later cell can be closer).
    fn ray_grid(&self, o: Point2<f64>, u: Vector2<f64>, max: f64) -> Option<Best> {
        let g = &self.grid;
        let (lo, hi) = (g.lo, g.hi());
        let (mut t_enter, mut t_exit) = (0.0_f64, max);
        for (o, u, lo, hi) in [(o.x, u.x, lo.x, hi.x), (o.y, u.y, lo.y, hi.y)] {
            if u == 0.0 {
                if o < lo || o > hi {
                    return None;
                }
            } else {
                let (t1, t2) = ((lo - o) / u, (hi - o) / u);
                t_enter = t_enter.max(t1.min(t2));
                t_exit = t_exit.min(t1.max(t2));
            }
        }
        if t_enter > t_exit {
            return None;
        }
        let start = o + u * t_enter;
        let (nx, ny) = (g.nx as i64, g.ny as i64);
        let mut i = g.col(start.x).clamp(0, nx - 1);
        let mut j = g.row(start.y).clamp(0, ny - 1);
        let axis = |u: f64, k: i64, lo: f64, o: f64| -> (i64, f64, f64) {
            if u > 0.0 {
                (1, (lo + (k + 1) as f64 * g.cell - o) / u, g.cell / u)
            } else if u < 0.0 {
                (-1, (lo + k as f64 * g.cell - o) / u, -g.cell / u)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (step_i, mut next_x, delta_x) = axis(u.x, i, lo.x, o.x);
        let (step_j, mut next_y, delta_y) = axis(u.y, j, lo.y, o.y);
        let mut best = None;
        loop {
            for &index in g.cell_items(i as usize, j as usize) {
                let index = index as usize;
                if let Some(seg) = self.prepared.get(index) {
                    self.offer_ray(&mut best, o, u, max, index, seg);
                }
            }
            let t_next = next_x.min(next_y);
            if best.is_some_and(|b: Best| b.key < t_next) || t_next > t_exit {
                return best;
            }
            if next_x < next_y {
                i += step_i;
                next_x += delta_x;
            } else {
                j += step_j;
                next_y += delta_y;
            }
            if !(0..nx).contains(&i) || !(0..ny).contains(&j) {
                return best;
            }
        }
    }

    /// The nearest surface point inside the sector with apex `origin`, axis `heading`, half-width
    /// `half_width` (clamped to `[0, pi]`) and radius `max_range` (may be infinite): what a sonar
    /// transducer with that beam sees first.
    ///
    /// Exact, not sampled: each candidate segment is clipped to the wedge and the closest point of
    /// the clipped piece is taken (see `geom::Wedge::closest`). Cells are visited near to far (by
    /// columns along the dominant axis of `heading`, rows outward from the apex) and the walk stops
    /// when the next cell cannot be closer than the best point found. Sectors of 90 deg half-width or
    /// more are split into narrower ones, so `half_width = pi` gives the nearest surface all around.
    pub fn cone_cast(
        &self,
        origin: Point2<f64>,
        heading: f64,
        half_width: f64,
        max_range: f64,
    ) -> Option<ConeHit> {
        let finite = origin.x.is_finite() && origin.y.is_finite() && heading.is_finite();
        if !finite || half_width.is_nan() || max_range.is_nan() {
            return None;
        }
        let half_width = half_width.abs().min(PI);
        let max = max_range.max(0.0);
        if half_width < 1e-9 {
            return self.ray_cast(origin, heading, max).map(|h| ConeHit {
                distance: h.distance,
                point: h.point,
                segment_index: h.segment_index,
                incidence_angle: h.incidence_angle,
                bearing: 0.0,
            });
        }
        let best = self.cone_best(origin, heading, half_width, max)?;
        let seg = self.prepared.get(best.index)?;
        let point = seg.a + seg.d * best.t;
        let v = point - origin;
        let bearing = if v.norm_squared() == 0.0 {
            0.0
        } else {
            wrap(v.y.atan2(v.x) - heading).clamp(-half_width, half_width)
        };
        Some(ConeHit {
            distance: best.key.sqrt(),
            point,
            segment_index: best.index,
            incidence_angle: geom::incidence(v, seg),
            bearing,
        })
    }

    /// The nearest surface point within `max_range` in any direction.
    pub fn nearest_surface(&self, point: Point2<f64>, max_range: f64) -> Option<ConeHit> {
        self.cone_cast(point, 0.0, PI, max_range)
    }

    fn cone_best(&self, o: Point2<f64>, heading: f64, half_width: f64, max: f64) -> Option<Best> {
        if half_width >= FRAC_PI_2 {
            let half = half_width / 2.0;
            let right = self.cone_best(o, heading - half, half, max);
            let left = self.cone_best(o, heading + half, half, max);
            let mut best = right;
            if let Some(b) = left {
                Best::offer(&mut best, b.key, b.index, b.t);
            }
            return best;
        }
        let wedge = Wedge::new(o, heading, half_width, max);
        if self.prepared.len() <= LINEAR_MAX {
            let mut best = None;
            for (index, seg) in self.prepared.iter().enumerate() {
                offer_cone(&mut best, &wedge, index, seg);
            }
            return best;
        }
        self.cone_grid(&wedge, half_width)
    }

    fn cone_grid(&self, wedge: &Wedge, half_width: f64) -> Option<Best> {
        let g = &self.grid;
        let o = wedge.o;
        let (lo, hi) = sector_box(wedge, half_width, g.lo, g.hi());
        let (i0, i1, j0, j1) = g.cell_range(lo, hi)?;
        let (sin_h, cos_h) = wedge.heading.sin_cos();
        let x_major = cos_h.abs() >= sin_h.abs();
        // Indices as (major, minor); `cell` maps them back to (column, row).
        let (major, minor) = if x_major {
            ((i0, i1, g.col(o.x), o.x, g.lo.x, cos_h >= 0.0), (j0, j1, g.row(o.y), o.y, g.lo.y))
        } else {
            ((j0, j1, g.row(o.y), o.y, g.lo.y, sin_h >= 0.0), (i0, i1, g.col(o.x), o.x, g.lo.x))
        };
        let cell = |a: usize, b: usize| if x_major { (a, b) } else { (b, a) };
        let gap = |k: usize, o: f64, lo: f64| {
            let k0 = lo + k as f64 * g.cell;
            (k0 - o).max(o - (k0 + g.cell)).max(0.0)
        };
        let mut best: Option<Best> = None;
        let limit = |best: &Option<Best>| best.map_or(wedge.max * wedge.max, |b| b.key);
        for (start, end, step) in sides(major.0, major.1, major.2, major.5) {
            let mut a = start;
            while in_range(a, end, step) {
                let ka = a as usize;
                let da = gap(ka, major.3, major.4);
                if da * da > limit(&best) {
                    break;
                }
                for (mstart, mend, mstep) in sides(minor.0, minor.1, minor.2, true) {
                    let mut b = mstart;
                    let mut seen = false;
                    while in_range(b, mend, mstep) {
                        let kb = b as usize;
                        let db = gap(kb, minor.3, minor.4);
                        if da * da + db * db > limit(&best) {
                            break;
                        }
                        let (i, j) = cell(ka, kb);
                        let clo = g.cell_lo(i, j);
                        let chi = Point2::new(clo.x + g.cell, clo.y + g.cell);
                        if !wedge.may_touch_box(clo, chi) {
                            if seen {
                                break;
                            }
                            b += mstep;
                            continue;
                        }
                        seen = true;
                        for &index in g.cell_items(i, j) {
                            let index = index as usize;
                            if let Some(seg) = self.prepared.get(index) {
                                offer_cone(&mut best, wedge, index, seg);
                            }
                        }
                        b += mstep;
                    }
                }
                a += step;
            }
        }
        best
    }

    /// Whether the closed convex polygon (any winding) touches or overlaps any segment. A polygon
    /// with fewer than 3 vertices, zero area or non-finite vertices touches nothing.
    pub fn intersects_polygon(&self, polygon: &[Point2<f64>]) -> bool {
        let Some(poly) = ConvexPolygon::new(polygon) else {
            return false;
        };
        self.candidates(&poly)
            .iter()
            .any(|&index| self.prepared.get(index).and_then(|s| poly.clip(s)).is_some())
    }

    /// Every segment the closed convex polygon touches, in segment order, with the overlap.
    pub fn contacts(&self, polygon: &[Point2<f64>]) -> Vec<Contact> {
        let Some(poly) = ConvexPolygon::new(polygon) else {
            return Vec::new();
        };
        self.candidates(&poly)
            .into_iter()
            .filter_map(|index| {
                let seg = self.prepared.get(index)?;
                let (t0, t1) = poly.clip(seg)?;
                let (entry, exit) = (seg.a + seg.d * t0, seg.a + seg.d * t1);
                Some(Contact {
                    segment_index: index,
                    entry,
                    exit,
                    point: nalgebra::center(&entry, &exit),
                })
            })
            .collect()
    }

    /// The contact with the lowest segment index, if the polygon touches anything.
    pub fn first_contact(&self, polygon: &[Point2<f64>]) -> Option<Contact> {
        self.contacts(polygon).into_iter().next()
    }

    /// Segment indices that may touch the polygon, sorted and without duplicates.
    fn candidates(&self, poly: &ConvexPolygon) -> Vec<usize> {
        if self.prepared.len() <= LINEAR_MAX {
            return (0..self.prepared.len()).collect();
        }
        let g = &self.grid;
        let eps = g.cell * 1e-6;
        let lo = Point2::new(poly.lo.x - eps, poly.lo.y - eps);
        let hi = Point2::new(poly.hi.x + eps, poly.hi.y + eps);
        let Some((i0, i1, j0, j1)) = g.cell_range(lo, hi) else {
            return Vec::new();
        };
        let mut out: Vec<usize> = (j0..=j1)
            .flat_map(|j| (i0..=i1).flat_map(move |i| g.cell_items(i, j)))
            .map(|&k| k as usize)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }
}

#[inline]
fn offer_cone(best: &mut Option<Best>, wedge: &Wedge, index: usize, seg: &Prepared) {
    let limit = best.map_or(wedge.max, |b| b.key.sqrt());
    if let Some((d2, t)) = wedge.closest(seg, limit) {
        Best::offer(best, d2, index, t);
    }
}

/// Index ranges on both sides of `pivot` within `[lo, hi]`, each ordered away from the pivot, the
/// side ahead (`forward` = increasing indices) first: `(start, end, step)`.
fn sides(lo: usize, hi: usize, pivot: i64, forward: bool) -> [(i64, i64, i64); 2] {
    let (lo, hi) = (lo as i64, hi as i64);
    let up = (pivot.max(lo), hi, 1);
    let down = (pivot.saturating_sub(1).min(hi), lo, -1);
    if forward {
        [up, down]
    } else {
        [(pivot.min(hi), lo, -1), (pivot.saturating_add(1).max(lo), hi, 1)]
    }
}

fn in_range(k: i64, end: i64, step: i64) -> bool {
    if step > 0 {
        k <= end
    } else {
        k >= end
    }
}

/// Bounding box of the sector (apex, both edge ends and any axis-extreme point of the arc), with the
/// radius capped where the sector leaves the grid so infinite ranges stay finite.
fn sector_box(
    w: &Wedge,
    half_width: f64,
    grid_lo: Point2<f64>,
    grid_hi: Point2<f64>,
) -> (Point2<f64>, Point2<f64>) {
    let o = w.o;
    let far = [grid_lo, grid_hi, Point2::new(grid_lo.x, grid_hi.y), Point2::new(grid_hi.x, grid_lo.y)]
        .iter()
        .map(|c| (c - o).norm())
        .fold(0.0, f64::max);
    let r = w.max.min(far);
    let mut lo = o;
    let mut hi = o;
    let mut add = |angle: f64| {
        let p = o + Vector2::new(angle.cos(), angle.sin()) * r;
        lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
    };
    add(w.heading - half_width);
    add(w.heading + half_width);
    for k in 0..4 {
        let axis = f64::from(k) * FRAC_PI_2;
        if wrap(axis - w.heading).abs() <= half_width {
            add(axis);
        }
    }
    (lo, hi)
}

/// Angle wrapped to `(-pi, pi]`.
pub(crate) fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r - 2.0 * PI
    } else {
        r
    }
}
