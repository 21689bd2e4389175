//! Rays over the [`World`], accelerated by its [`Grid`](super::index::Grid), and the bookkeeping
//! shared by all queries.
//!
//! Every query returns the same answer as testing every segment with the primitives in
//! [`geom`](super::geom) (the tests check this against brute force); the grid only decides which
//! segments need testing and when the answer can no longer change. Ties between segments at exactly
//! the same distance go to the lower segment index, so results are deterministic.

use nalgebra::{Point2, UnitComplex, Vector2};

use super::geom::{self, Prepared};
use super::{RayHit, World};

/// Worlds with at most this many segments are scanned linearly by rays and polygons: for a handful
/// of walls that beats any traversal (crossover measured at 16-25 segments).
pub(super) const LINEAR_MAX: usize = 16;

/// Best candidate so far: squared distance (or ray distance), segment, parameter on the segment.
#[derive(Debug, Clone, Copy)]
pub(super) struct Best {
    pub key: f64,
    pub index: usize,
    pub t: f64,
}

impl Best {
    pub(super) fn offer(best: &mut Option<Best>, key: f64, index: usize, t: f64) {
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
        if !angle.is_finite() {
            return None;
        }
        self.ray_cast_heading(origin, UnitComplex::new(angle), max_range)
    }

    /// [`World::ray_cast`] with the direction as a rotation, so a caller that composes poses
    /// (`pose.rotation * beam_offset`) casts without any trigonometry.
    pub fn ray_cast_heading(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        max_range: f64,
    ) -> Option<RayHit> {
        let u = Vector2::new(heading.cos_angle(), heading.sin_angle());
        let finite =
            origin.x.is_finite() && origin.y.is_finite() && u.x.is_finite() && u.y.is_finite();
        if !finite || max_range.is_nan() {
            return None;
        }
        let max = max_range.max(0.0);
        let best = if self.prepared.len() <= LINEAR_MAX {
            let mut best = None;
            self.for_each_facing(origin, |index, seg| {
                self.offer_ray(&mut best, origin, u, max, index, seg);
            });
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
}
