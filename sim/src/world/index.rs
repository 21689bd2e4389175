//! Uniform-grid spatial index over the world's segments.
//!
//! Why a uniform grid: the worlds are building floor plans (walls of similar scale spread over a
//! bounded area), the queries are short-range (sonar 5 m, laser ~8 m) and the index is built once per
//! map. A grid gives O(1) cell lookup, cache-friendly contiguous buckets (CSR layout: one offset array,
//! one item array), an ordered walk along a ray (Amanatides-Woo DDA) and a near-to-far walk over a
//! sector, with no pointer chasing. Trees would only pay off for wildly non-uniform maps.
//!
//! A segment is registered in every cell whose closed square, grown by a small epsilon, it touches,
//! so a query that visits the cell containing a point is guaranteed to see every segment through it.

use nalgebra::Point2;

use super::geom::Prepared;

/// Cells are at least this big (mm): smaller buys nothing at robot scale.
const MIN_CELL_MM: f64 = 50.0;
/// Aim for about this many cells per segment (tuned with `benches/raycast.rs`).
const CELLS_PER_SEGMENT: f64 = 1.0;
/// Upper bound on cells per segment, so sparse, huge maps do not allocate huge grids.
const MAX_CELLS_PER_SEGMENT: usize = 4;

#[derive(Debug, Clone)]
pub(crate) struct Grid {
    /// Lower-left corner of cell (0, 0).
    pub lo: Point2<f64>,
    pub cell: f64,
    pub inv_cell: f64,
    pub nx: usize,
    pub ny: usize,
    /// CSR layout: the segments of cell `k = j * nx + i` are `items[starts[k]..starts[k + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    /// Builds the grid over `segments` (all finite and non-degenerate), covering their bounding box.
    pub(super) fn build(segments: &[Prepared]) -> Grid {
        let (lo, hi) = bounds(segments);
        let (w, h) = ((hi.x - lo.x).max(1.0), (hi.y - lo.y).max(1.0));
        let n = segments.len().max(1);
        let max_cells = (n * MAX_CELLS_PER_SEGMENT).max(64);
        // Square roots first so absurd (but finite) map extents cannot overflow to infinity.
        let mut cell =
            (w.sqrt() * h.sqrt() / (n as f64 * CELLS_PER_SEGMENT).sqrt()).max(MIN_CELL_MM);
        if !cell.is_finite() {
            cell = f64::MAX / 4.0;
        }
        let dims = |cell: f64| {
            (
                ((w / cell).ceil() as usize).max(1),
                ((h / cell).ceil() as usize).max(1),
            )
        };
        let (mut nx, mut ny) = dims(cell);
        while nx.saturating_mul(ny) > max_cells {
            cell *= 1.25;
            (nx, ny) = dims(cell);
        }
        let geometry = GridGeometry {
            lo,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
        };
        let (starts, items) = geometry.buckets(segments);
        Grid {
            lo,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            starts,
            items,
        }
    }

    /// The segment indices registered in cell `(i, j)`; empty outside the grid.
    #[inline]
    pub(super) fn cell_items(&self, i: usize, j: usize) -> &[u32] {
        if i >= self.nx || j >= self.ny {
            return &[];
        }
        let k = j * self.nx + i;
        match (self.starts.get(k), self.starts.get(k + 1)) {
            (Some(&s), Some(&e)) => self.items.get(s as usize..e as usize).unwrap_or(&[]),
            _ => &[],
        }
    }

    /// The grid's covered area.
    pub(super) fn hi(&self) -> Point2<f64> {
        Point2::new(
            self.lo.x + self.nx as f64 * self.cell,
            self.lo.y + self.ny as f64 * self.cell,
        )
    }

    /// Cell column containing `x`, unclamped (may be negative or past the end).
    #[inline]
    pub(super) fn col(&self, x: f64) -> i64 {
        floor_i64((x - self.lo.x) * self.inv_cell)
    }

    #[inline]
    pub(super) fn row(&self, y: f64) -> i64 {
        floor_i64((y - self.lo.y) * self.inv_cell)
    }

    /// Lower-left corner of cell `(i, j)`.
    #[inline]
    pub(super) fn cell_lo(&self, i: usize, j: usize) -> Point2<f64> {
        Point2::new(
            self.lo.x + i as f64 * self.cell,
            self.lo.y + j as f64 * self.cell,
        )
    }

    /// Clamped column/row index ranges covering the box `[lo, hi]`, or `None` if it misses the grid.
    pub(super) fn cell_range(
        &self,
        lo: Point2<f64>,
        hi: Point2<f64>,
    ) -> Option<(usize, usize, usize, usize)> {
        let (i0, i1) = (self.col(lo.x).max(0), self.col(hi.x));
        let (j0, j1) = (self.row(lo.y).max(0), self.row(hi.y));
        let (i1, j1) = (i1.min(self.nx as i64 - 1), j1.min(self.ny as i64 - 1));
        (i0 <= i1 && j0 <= j1).then_some((i0 as usize, i1 as usize, j0 as usize, j1 as usize))
    }
}

/// The grid's geometry without its buckets, used while the buckets are built.
#[derive(Clone, Copy)]
struct GridGeometry {
    lo: Point2<f64>,
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
}

impl GridGeometry {
    /// Calls `f(cell_key)` for each cell the segment touches: per column, the segment is clipped to
    /// the column's (slightly widened) slab and the rows between the clipped ends are taken. This is
    /// exact up to the epsilon and costs O(cells touched), even for long diagonal walls.
    /// Two passes (count, then place) so the buckets end up in one contiguous array.
    fn buckets(&self, segments: &[Prepared]) -> (Vec<u32>, Vec<u32>) {
        let cells = self.nx * self.ny;
        let mut starts = vec![0u32; cells + 1];
        for seg in segments {
            self.for_each_cell_of(seg, |k| {
                if let Some(c) = starts.get_mut(k + 1) {
                    *c += 1;
                }
            });
        }
        for k in 0..cells {
            let before = starts.get(k).copied().unwrap_or(0);
            if let Some(c) = starts.get_mut(k + 1) {
                *c += before;
            }
        }
        let total = starts.last().copied().unwrap_or(0) as usize;
        let mut items = vec![0u32; total];
        let mut next = starts.clone();
        for (index, seg) in segments.iter().enumerate() {
            self.for_each_cell_of(seg, |k| {
                if let Some(slot) = next.get_mut(k) {
                    if let Some(item) = items.get_mut(*slot as usize) {
                        *item = index as u32;
                    }
                    *slot += 1;
                }
            });
        }
        (starts, items)
    }

    fn for_each_cell_of(&self, seg: &Prepared, mut f: impl FnMut(usize)) {
        let eps = self.cell * 1e-6 + 1e-9;
        let b = seg.a + seg.d;
        let clamp_col = |x: f64| {
            floor_i64((x - self.lo.x) * self.inv_cell).clamp(0, self.nx as i64 - 1) as usize
        };
        let clamp_row = |y: f64| {
            floor_i64((y - self.lo.y) * self.inv_cell).clamp(0, self.ny as i64 - 1) as usize
        };
        let (x_min, x_max) = (seg.a.x.min(b.x), seg.a.x.max(b.x));
        for i in clamp_col(x_min - eps)..=clamp_col(x_max + eps) {
            let slab_lo = self.lo.x + i as f64 * self.cell - eps;
            let slab_hi = slab_lo + self.cell + 2.0 * eps;
            let (t0, t1) = if seg.d.x == 0.0 {
                (0.0, 1.0)
            } else {
                let ta = (slab_lo - seg.a.x) / seg.d.x;
                let tb = (slab_hi - seg.a.x) / seg.d.x;
                (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
            };
            if t0 > t1 {
                continue;
            }
            let (ya, yb) = (seg.a.y + seg.d.y * t0, seg.a.y + seg.d.y * t1);
            for j in clamp_row(ya.min(yb) - eps)..=clamp_row(ya.max(yb) + eps) {
                f(j * self.nx + i);
            }
        }
    }
}

/// `floor` as an integer without the libm call `f64::floor` becomes on baseline x86-64 (it showed
/// up in profiles of the cone walk). Saturates like `as`; NaN gives 0.
#[inline]
pub(crate) fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t.saturating_sub(i64::from((t as f64) > v))
}

fn bounds(segments: &[Prepared]) -> (Point2<f64>, Point2<f64>) {
    let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for s in segments {
        for p in [s.a, s.a + s.d] {
            lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
    }
    if lo.x > hi.x {
        return (Point2::origin(), Point2::new(1.0, 1.0));
    }
    // A margin keeps segments on the outer boundary strictly inside the grid.
    let margin = 1.0;
    (
        Point2::new(lo.x - margin, lo.y - margin),
        Point2::new(hi.x + margin, hi.y + margin),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_i64_matches_floor() {
        for v in [
            -2.5, -2.0, -1e-300, -0.0, 0.0, 0.5, 1.0, 3.999, 1e300, -1e300,
        ] {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
        assert_eq!(floor_i64(f64::NAN), 0);
        assert_eq!(floor_i64(f64::NEG_INFINITY), i64::MIN);
        assert_eq!(floor_i64(f64::INFINITY), i64::MAX);
    }
}
