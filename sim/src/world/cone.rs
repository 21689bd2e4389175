//! Sector ("cone") queries: the nearest surface a sonar beam sees.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Point2, UnitComplex};

use super::geom::{self, Prepared, Wedge};
use super::index::floor_i64;
use super::query::Best;
use super::{ConeHit, World};

/// Worlds with at most this many segments are scanned linearly by sectors, whose grid walk costs
/// more to set up than a ray's (crossover measured near 36 segments).
const CONE_LINEAR_MAX: usize = 32;

/// A sensor beam: a sector of half-width `half_width` (clamped to `[0, pi]` rad) and radius
/// `max_range` (mm, may be infinite), with its trigonometry done once for [`World::beam_cast`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beam {
    half_width: f64,
    sin_cos: (f64, f64),
    max_range: f64,
}

impl Beam {
    /// A NaN half-width counts as 0 (a ray), a NaN range as 0.
    pub fn new(half_width: f64, max_range: f64) -> Beam {
        let half_width = if half_width.is_nan() {
            0.0
        } else {
            half_width.abs().min(PI)
        };
        let max_range = if max_range.is_nan() {
            0.0
        } else {
            max_range.max(0.0)
        };
        Beam {
            half_width,
            sin_cos: half_width.sin_cos(),
            max_range,
        }
    }

    /// Half the opening angle, radians, in `[0, pi]`.
    pub fn half_width(&self) -> f64 {
        self.half_width
    }

    /// The sine and cosine of [`Beam::half_width`].
    pub fn half_sin_cos(&self) -> (f64, f64) {
        self.sin_cos
    }

    /// Radius of the sector, mm; non-negative, may be infinite.
    pub fn max_range(&self) -> f64 {
        self.max_range
    }

    /// The same sector with another radius (a NaN counts as 0), without redoing the trigonometry.
    pub fn with_range(&self, max_range: f64) -> Beam {
        Beam {
            max_range: if max_range.is_nan() {
                0.0
            } else {
                max_range.max(0.0)
            },
            ..*self
        }
    }
}

impl World {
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
        if !heading.is_finite() {
            return None;
        }
        self.beam_cast(
            origin,
            UnitComplex::new(heading),
            &Beam::new(half_width, max_range),
        )
    }

    /// [`World::cone_cast`] with the heading as a rotation and the beam's trigonometry done once:
    /// what a simulator casting the same 16 sonar beams every step wants.
    pub fn beam_cast(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        beam: &Beam,
    ) -> Option<ConeHit> {
        let (sin_h, cos_h) = (heading.sin_angle(), heading.cos_angle());
        let finite =
            origin.x.is_finite() && origin.y.is_finite() && sin_h.is_finite() && cos_h.is_finite();
        if !finite {
            return None;
        }
        if beam.half_width < 1e-9 {
            return self
                .ray_cast_heading(origin, heading, beam.max_range)
                .map(ConeHit::from);
        }
        let best = if beam.half_width >= FRAC_PI_2 {
            self.cone_split(origin, heading.angle(), beam.half_width, beam.max_range)
        } else {
            let wedge = Wedge::from_sin_cos(origin, (sin_h, cos_h), beam.sin_cos, beam.max_range);
            self.cone_wedge(&wedge)
        }?;
        let seg = self.prepared.get(best.index)?;
        let point = seg.a + seg.d * best.t;
        Some(ConeHit {
            distance: best.key.sqrt(),
            point,
            segment_index: best.index,
            incidence_angle: geom::incidence(point - origin, seg),
        })
    }

    /// The nearest surface point within `max_range` in any direction.
    pub fn nearest_surface(&self, point: Point2<f64>, max_range: f64) -> Option<ConeHit> {
        self.cone_cast(point, 0.0, PI, max_range)
    }

    /// Sectors of 90 deg half-width or more are not convex: halve them until they are.
    fn cone_split(&self, o: Point2<f64>, heading: f64, half_width: f64, max: f64) -> Option<Best> {
        let half = half_width / 2.0;
        let mut best = None;
        for h in [heading - half, heading + half] {
            let part = if half >= FRAC_PI_2 {
                self.cone_split(o, h, half, max)
            } else {
                self.cone_wedge(&Wedge::new(o, h, half, max))
            };
            if let Some(b) = part {
                Best::offer(&mut best, b.key, b.index, b.t);
            }
        }
        best
    }

    fn cone_wedge(&self, wedge: &Wedge) -> Option<Best> {
        if self.prepared.len() > CONE_LINEAR_MAX {
            return self.cone_grid(wedge);
        }
        let mut best = ConeBest::new(wedge.max);
        self.for_each_facing(wedge.o, |index, seg| best.offer(wedge, index, seg));
        best.best
    }

    fn cone_grid(&self, wedge: &Wedge) -> Option<Best> {
        let g = &self.grid;
        let (lo, hi) = sector_box(wedge, g.lo, g.hi());
        let (i0, i1, j0, j1) = g.cell_range(lo, hi)?;
        let mut best = ConeBest::new(wedge.max);
        if wedge.axis.x.abs() >= wedge.axis.y.abs() {
            self.sector_walk::<true>(wedge, (i0, i1), (j0, j1), &mut best);
        } else {
            self.sector_walk::<false>(wedge, (j0, j1), (i0, i1), &mut best);
        }
        best.best
    }

    /// Visits the cells of index box `major` x `minor` near to far: lines (columns if `X_MAJOR`,
    /// else rows) outward from the apex, the side the sector points to first, and within each line
    /// cells outward from the apex. Along each such run the distance from the apex only grows, so a
    /// run stops at the first cell farther than the best point so far, or (the sector being convex)
    /// at the first cell past the sector.
    fn sector_walk<const X_MAJOR: bool>(
        &self,
        wedge: &Wedge,
        major: (usize, usize),
        minor: (usize, usize),
        best: &mut ConeBest,
    ) {
        let g = &self.grid;
        let (o, lo, ahead) = if X_MAJOR {
            (
                (wedge.o.x, wedge.o.y),
                (g.lo.x, g.lo.y),
                (wedge.axis.x, wedge.axis.y),
            )
        } else {
            (
                (wedge.o.y, wedge.o.x),
                (g.lo.y, g.lo.x),
                (wedge.axis.y, wedge.axis.x),
            )
        };
        let pivot = |o: f64, lo: f64, (k0, k1): (usize, usize)| {
            floor_i64((o - lo) * g.inv_cell).clamp(k0 as i64, k1 as i64) as usize
        };
        let walk = Walk {
            o_a: o.0,
            o_b: o.1,
            lo_a: lo.0,
            lo_b: lo.1,
            pb: pivot(o.1, lo.1, minor),
            minor,
            ahead_b: ahead.1 >= 0.0,
        };
        let pa = pivot(o.0, lo.0, major);
        if ahead.0 >= 0.0 {
            for a in pa..=major.1 {
                if !self.sector_line::<X_MAJOR>(wedge, &walk, a, best) {
                    break;
                }
            }
            for a in (major.0..pa).rev() {
                if !self.sector_line::<X_MAJOR>(wedge, &walk, a, best) {
                    break;
                }
            }
        } else {
            for a in (major.0..=pa).rev() {
                if !self.sector_line::<X_MAJOR>(wedge, &walk, a, best) {
                    break;
                }
            }
            for a in pa + 1..=major.1 {
                if !self.sector_line::<X_MAJOR>(wedge, &walk, a, best) {
                    break;
                }
            }
        }
    }

    /// One line of the sector walk; false if the whole line is farther than the best point.
    #[inline]
    fn sector_line<const X_MAJOR: bool>(
        &self,
        wedge: &Wedge,
        walk: &Walk,
        a: usize,
        best: &mut ConeBest,
    ) -> bool {
        let da = gap(a, walk.o_a, walk.lo_a, self.grid.cell);
        if da > best.dist {
            return false;
        }
        let (pb, (b0, b1)) = (walk.pb, walk.minor);
        if walk.ahead_b {
            self.sector_run::<X_MAJOR>(wedge, walk, a, da * da, pb..=b1, best);
            self.sector_run::<X_MAJOR>(wedge, walk, a, da * da, (b0..pb).rev(), best);
        } else {
            self.sector_run::<X_MAJOR>(wedge, walk, a, da * da, (b0..=pb).rev(), best);
            self.sector_run::<X_MAJOR>(wedge, walk, a, da * da, pb + 1..=b1, best);
        }
        true
    }

    /// Cells `cells` (ordered away from the apex) of line `a`.
    #[inline]
    fn sector_run<const X_MAJOR: bool>(
        &self,
        wedge: &Wedge,
        walk: &Walk,
        a: usize,
        da2: f64,
        cells: impl Iterator<Item = usize>,
        best: &mut ConeBest,
    ) {
        let g = &self.grid;
        let mut seen = false;
        for b in cells {
            let db = gap(b, walk.o_b, walk.lo_b, g.cell);
            if da2 + db * db > best.dist2 {
                return;
            }
            let (i, j) = if X_MAJOR { (a, b) } else { (b, a) };
            let clo = g.cell_lo(i, j);
            let chi = Point2::new(clo.x + g.cell, clo.y + g.cell);
            if !wedge.may_touch_box(clo, chi) {
                if seen {
                    return;
                }
                continue;
            }
            seen = true;
            for &index in g.cell_items(i, j) {
                if let Some(seg) = self.prepared.get(index as usize) {
                    best.offer(wedge, index as usize, seg);
                }
            }
        }
    }
}

/// Nearest point so far in a sector walk, with the distance kept beside its square.
#[derive(Debug, Clone, Copy)]
struct ConeBest {
    best: Option<Best>,
    dist: f64,
    dist2: f64,
}

impl ConeBest {
    fn new(max: f64) -> ConeBest {
        ConeBest {
            best: None,
            dist: max,
            dist2: max * max,
        }
    }

    #[inline]
    fn offer(&mut self, wedge: &Wedge, index: usize, seg: &Prepared) {
        if let Some((d2, t)) = wedge.closest(seg, self.dist, self.dist2) {
            Best::offer(&mut self.best, d2, index, t);
            if d2 < self.dist2 {
                self.dist2 = d2;
                self.dist = d2.sqrt();
            }
        }
    }
}

/// The constants of one sector walk, in (major, minor) axis order.
struct Walk {
    o_a: f64,
    o_b: f64,
    lo_a: f64,
    lo_b: f64,
    /// Minor index of the apex, clamped into `minor`.
    pb: usize,
    minor: (usize, usize),
    /// Whether the sector points towards increasing minor indices.
    ahead_b: bool,
}

/// Distance along one axis from coordinate `o` to cell `k` of pitch `cell` starting at `lo`.
#[inline]
fn gap(k: usize, o: f64, lo: f64, cell: f64) -> f64 {
    let k0 = lo + k as f64 * cell;
    // Plain comparisons: `f64::max` is NaN-aware and measurably slower in this loop.
    if o < k0 {
        k0 - o
    } else if o > k0 + cell {
        o - (k0 + cell)
    } else {
        0.0
    }
}

/// Bounding box of the sector ([`Wedge::bounding_box`]), its radius capped by an upper bound on
/// the distance to the farthest grid corner, so infinite ranges stay finite.
fn sector_box(w: &Wedge, grid_lo: Point2<f64>, grid_hi: Point2<f64>) -> (Point2<f64>, Point2<f64>) {
    let o = w.o;
    let far = (o.x - grid_lo.x).abs().max((o.x - grid_hi.x).abs())
        + (o.y - grid_lo.y).abs().max((o.y - grid_hi.y).abs());
    w.bounding_box(w.max.min(far))
}
