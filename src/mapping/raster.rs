//! Which cells a sonar cone covers, row by row, without testing every cell.
//!
//! A cone (circular sector with apex at the transducer) meets each horizontal row of cell
//! centres in one interval, the intersection of the disc with two half-planes bounded by the
//! beam edges. Computing that interval analytically per row costs a handful of flops, so the
//! per-cell work left to the update kernels is only the model itself, on contiguous slices
//! that the compiler can vectorise. A cell belongs to the cone iff its centre does.
//!
//! The same machinery rasterises a *ray*: a strip of half-width `half_width` along the axis
//! from the apex to the radius (with half-width half a cell, every row and column the axis
//! crosses gets at least one cell). It is what a simulator that traces one ray per transducer
//! (MobileSim) measures; it is convex too, so each row still meets it in one interval.

use super::grid::{ceil_index, floor_index, GridGeometry};

/// A circular sector: apex, unit axis, half opening angle (< 90 degrees) and radius, all in
/// world millimetres / radians. With `half_angle` 0 and `half_width` > 0 it is a ray instead:
/// the strip of cells within `half_width` of the axis, from the apex out to `radius`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sector {
    pub apex_x: f64,
    pub apex_y: f64,
    pub cos: f64,
    pub sin: f64,
    pub half_angle: f64,
    pub radius: f64,
    /// Half-width of a ray, mm (0 for a cone).
    pub half_width: f64,
}

/// Cells `x0..=x1` of row `y` lie in the sector; `dy` = row centre y minus apex y (mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RowSpan {
    pub y: i32,
    pub x0: i32,
    pub x1: i32,
    pub dy: f64,
}

/// One straight boundary (a beam edge, a side or the back of a ray) as a constraint on dx at
/// height dy.
#[derive(Clone, Copy, Debug)]
enum Edge {
    /// dx <= dy * slope + offset
    Below(f64, f64),
    /// dx >= dy * slope + offset
    Above(f64, f64),
    /// Horizontal boundary: rows with a * dy <= b are inside.
    Rows(f64, f64),
}

impl Edge {
    /// The half-plane nx * dx + ny * dy <= k.
    fn half_plane(nx: f64, ny: f64, k: f64) -> Self {
        if nx > 0.0 {
            Edge::Below(-ny / nx, k / nx)
        } else if nx < 0.0 {
            Edge::Above(-ny / nx, k / nx)
        } else {
            Edge::Rows(ny, k)
        }
    }

    /// The edge through the apex along unit `(ex, ey)`; `inside_left` = the sector is to the
    /// left of the edge direction.
    fn new(ex: f64, ey: f64, inside_left: bool) -> Self {
        // Left of e: ex*dy - ey*dx >= 0; right of e: the opposite.
        let (ex, ey) = if inside_left { (ex, ey) } else { (-ex, -ey) };
        Self::half_plane(ey, -ex, 0.0)
    }

    /// No constraint.
    const NONE: Edge = Edge::Rows(0.0, 0.0);

    #[inline]
    fn clip(self, dy: f64, lo: &mut f64, hi: &mut f64) -> bool {
        match self {
            // Plain comparisons: the operands are finite, so f64::min/max's NaN care is waste.
            Edge::Below(m, k) => {
                let v = dy * m + k;
                if v < *hi {
                    *hi = v;
                }
            }
            Edge::Above(m, k) => {
                let v = dy * m + k;
                if v > *lo {
                    *lo = v;
                }
            }
            Edge::Rows(a, b) => return a * dy <= b,
        }
        true
    }
}

/// Iterator over the row spans of a sector; all per-reading constants precomputed so a row
/// costs a square root, a few multiplies and two float-to-int conversions.
#[derive(Clone, Debug)]
pub(crate) struct Rows {
    y: i32,
    last: i32,
    /// Row centre y of row `y` is `row0 + y * res`; minus the apex y.
    row0: f64,
    res: f64,
    radius2: f64,
    /// Apex x in cell units, shifted by half a cell so that floor/ceil select cell centres.
    apex_cells: f64,
    inv_res: f64,
    edges: [Edge; 3],
}

impl Iterator for Rows {
    type Item = RowSpan;

    #[inline]
    fn next(&mut self) -> Option<RowSpan> {
        while self.y <= self.last {
            let y = self.y;
            let dy = self.row0 + f64::from(y) * self.res;
            self.y += 1;
            let h2 = self.radius2 - dy * dy;
            if h2 < 0.0 {
                continue;
            }
            let h = h2.sqrt();
            let (mut lo, mut hi) = (-h, h);
            let [e1, e2, e3] = self.edges;
            if !(e1.clip(dy, &mut lo, &mut hi)
                && e2.clip(dy, &mut lo, &mut hi)
                && e3.clip(dy, &mut lo, &mut hi))
                || lo > hi
            {
                continue;
            }
            let (Some(x0), Some(x1)) = (
                ceil_index(self.apex_cells + lo * self.inv_res),
                floor_index(self.apex_cells + hi * self.inv_res),
            ) else {
                continue;
            };
            if x0 <= x1 {
                return Some(RowSpan { y, x0, x1, dy });
            }
        }
        None
    }
}

impl Sector {
    /// Whether this is a ray (a strip along the axis) rather than a cone.
    pub(crate) fn is_ray(&self) -> bool {
        self.half_angle == 0.0 && self.half_width > 0.0
    }

    /// Every non-empty row span of the sector on `geom`, bottom row first. Empty for a
    /// degenerate sector (non-finite values, non-positive radius, neither a cone nor a ray).
    pub(crate) fn rows(&self, geom: &GridGeometry) -> Rows {
        let s = *self;
        let cone = s.half_angle > 0.0 && s.half_angle < std::f64::consts::FRAC_PI_2;
        let valid = [
            s.apex_x,
            s.apex_y,
            s.cos,
            s.sin,
            s.half_angle,
            s.radius,
            s.half_width,
        ]
        .iter()
        .all(|v| v.is_finite())
            && s.radius > 0.0
            && (cone || s.is_ray());
        let (ylo, yhi) = if valid { s.y_extent() } else { (0.0, -1.0) };
        let res = geom.resolution_mm();
        // Rows whose centre y lies in [ylo, yhi].
        let first = ceil_index((ylo - geom.origin_y()) / res - 0.5);
        let last = floor_index((yhi - geom.origin_y()) / res - 0.5);
        let (first, last) = match (first, last) {
            (Some(a), Some(b)) if valid => (a, b),
            _ => (1, 0),
        };
        let edges = if s.is_ray() {
            // |lateral| <= w with lateral = -sin dx + cos dy, and along = cos dx + sin dy >= 0.
            let w = s.half_width;
            [
                Edge::half_plane(-s.sin, s.cos, w),
                Edge::half_plane(s.sin, -s.cos, w),
                Edge::half_plane(-s.cos, -s.sin, 0.0),
            ]
        } else {
            let (e1x, e1y) = rotate(s.cos, s.sin, -s.half_angle);
            let (e2x, e2y) = rotate(s.cos, s.sin, s.half_angle);
            // Inside = left of the clockwise edge and right of the counter-clockwise one.
            [
                Edge::new(e1x, e1y, true),
                Edge::new(e2x, e2y, false),
                Edge::NONE,
            ]
        };
        Rows {
            y: first,
            last,
            row0: geom.origin_y() + 0.5 * res - s.apex_y,
            res,
            radius2: s.radius * s.radius,
            apex_cells: (s.apex_x - geom.origin_x()) / res - 0.5,
            inv_res: 1.0 / res,
            edges,
        }
    }

    /// World y range covered by the sector.
    fn y_extent(&self) -> (f64, f64) {
        if self.is_ray() {
            // The strip's four corners bound it.
            let (w, r) = (self.half_width * self.cos.abs(), self.radius * self.sin);
            let lo = (-w).min(r - w);
            let hi = w.max(r + w);
            return (self.apex_y + lo, self.apex_y + hi);
        }
        let (_, e1y) = rotate(self.cos, self.sin, -self.half_angle);
        let (_, e2y) = rotate(self.cos, self.sin, self.half_angle);
        let r = self.radius;
        let mut lo = 0.0f64.min(r * e1y).min(r * e2y);
        let mut hi = 0.0f64.max(r * e1y).max(r * e2y);
        // The arc reaches straight up (down) iff +y (-y) is within the opening angle.
        if self.sin >= self.half_angle.cos() {
            hi = r;
        }
        if -self.sin >= self.half_angle.cos() {
            lo = -r;
        }
        (self.apex_y + lo, self.apex_y + hi)
    }
}

fn rotate(c: f64, s: f64, a: f64) -> (f64, f64) {
    let (sa, ca) = a.sin_cos();
    (c * ca - s * sa, s * ca + c * sa)
}

/// `max` without NaN handling (the kernels never see NaN): a single `maxps`, so loops using
/// it vectorise; `f32::max` costs a NaN check per lane.
#[inline(always)]
pub(crate) fn fast_max(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `min` counterpart of [`fast_max`].
#[inline(always)]
pub(crate) fn fast_min(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// atan2(y, x) for y >= 0, x >= 0 (angles in [0, pi/2]) without calling `atan2`: one
/// division and an odd minimax polynomial on [0, 1]; max error about 1e-5 rad, far below what
/// a 15-degree sonar model can tell apart. Branch-free so it vectorises.
#[inline(always)]
pub(crate) fn atan2_first_quadrant(y: f32, x: f32) -> f32 {
    let big = fast_max(x, y);
    let small = fast_min(x, y);
    let t = small / fast_max(big, f32::MIN_POSITIVE);
    let t2 = t * t;
    let p = t
        * (0.999_977_26
            + t2 * (-0.332_623_47
                + t2 * (0.193_543_46
                    + t2 * (-0.116_432_87 + t2 * (0.052_653_32 + t2 * -0.011_721_2)))));
    if y > x {
        std::f32::consts::FRAC_PI_2 - p
    } else {
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn brute_force(s: &Sector, g: &GridGeometry) -> Vec<(i32, i32)> {
        let res = g.resolution_mm();
        let n = (s.radius / res).ceil() as i32 + 2;
        let c = g
            .world_to_cell(nalgebra::Point2::new(s.apex_x, s.apex_y))
            .unwrap();
        let mut out = Vec::new();
        for y in c.y - n..=c.y + n {
            for x in c.x - n..=c.x + n {
                let dx = g.center_x(x) - s.apex_x;
                let dy = g.center_y(y) - s.apex_y;
                let d = dx.hypot(dy);
                let off = (dx * s.sin - dy * s.cos)
                    .abs()
                    .atan2(dx * s.cos + dy * s.sin);
                // Skip centres within 1e-6 of a boundary: either answer is right there.
                let near_edge = (d - s.radius).abs() < 1e-6 || (off - s.half_angle).abs() < 1e-9;
                if !near_edge && d <= s.radius && off <= s.half_angle {
                    out.push((x, y));
                }
            }
        }
        out.sort_unstable();
        out
    }

    fn rasterised(s: &Sector, g: &GridGeometry) -> Vec<(i32, i32)> {
        let mut out: Vec<(i32, i32)> = s
            .rows(g)
            .flat_map(|r| (r.x0..=r.x1).map(move |x| (x, r.y)))
            .collect();
        out.sort_unstable();
        out
    }

    #[test]
    fn row_spans_match_brute_force_in_every_direction() {
        let g = GridGeometry::default();
        for k in 0..72 {
            let th = f64::from(k) * 5.0 * PI / 180.0 + 0.013;
            for (ax, ay, r) in [
                (12.0, -31.0, 1000.0),
                (-777.3, 250.1, 333.0),
                (0.0, 0.0, 4999.0),
            ] {
                let s = Sector {
                    apex_x: ax,
                    apex_y: ay,
                    cos: th.cos(),
                    sin: th.sin(),
                    half_angle: 15f64.to_radians(),
                    radius: r,
                    half_width: 0.0,
                };
                let fast = rasterised(&s, &g);
                let slow = brute_force(&s, &g);
                // The brute force skips boundary-exact centres; everything it has must be
                // there, and the fast one may only add boundary cells.
                let missing: Vec<_> = slow
                    .iter()
                    .filter(|c| fast.binary_search(c).is_err())
                    .collect();
                assert!(missing.is_empty(), "heading {k}: missing {missing:?}");
                assert!(
                    fast.len() <= slow.len() + 4,
                    "heading {k}: {} vs {}",
                    fast.len(),
                    slow.len()
                );
            }
        }
    }

    /// Cells of a ray by testing every centre against the strip.
    fn brute_force_ray(s: &Sector, g: &GridGeometry) -> Vec<(i32, i32)> {
        let res = g.resolution_mm();
        let n = (s.radius / res).ceil() as i32 + 2;
        let c = g
            .world_to_cell(nalgebra::Point2::new(s.apex_x, s.apex_y))
            .unwrap();
        let mut out = Vec::new();
        for y in c.y - n..=c.y + n {
            for x in c.x - n..=c.x + n {
                let dx = g.center_x(x) - s.apex_x;
                let dy = g.center_y(y) - s.apex_y;
                let along = dx * s.cos + dy * s.sin;
                let lateral = dy * s.cos - dx * s.sin;
                let d = dx.hypot(dy);
                let near_edge = (d - s.radius).abs() < 1e-6
                    || (lateral.abs() - s.half_width).abs() < 1e-6
                    || along.abs() < 1e-6;
                if !near_edge && d <= s.radius && along >= 0.0 && lateral.abs() <= s.half_width {
                    out.push((x, y));
                }
            }
        }
        out.sort_unstable();
        out
    }

    #[test]
    fn ray_spans_match_brute_force_and_have_no_gaps() {
        let g = GridGeometry::default();
        for k in 0..144 {
            let th = f64::from(k) * 2.5 * PI / 180.0 + 0.0071;
            for (ax, ay, r) in [
                (12.0, -31.0, 1000.0),
                (-777.3, 250.1, 333.0),
                (3.0, 4.0, 4999.0),
            ] {
                let s = Sector {
                    apex_x: ax,
                    apex_y: ay,
                    cos: th.cos(),
                    sin: th.sin(),
                    half_angle: 0.0,
                    radius: r,
                    half_width: 25.0,
                };
                assert!(s.is_ray());
                let fast = rasterised(&s, &g);
                let slow = brute_force_ray(&s, &g);
                let missing: Vec<_> = slow
                    .iter()
                    .filter(|c| fast.binary_search(c).is_err())
                    .collect();
                assert!(missing.is_empty(), "heading {k}: missing {missing:?}");
                assert!(fast.len() <= slow.len() + 4, "heading {k}");
                // Half a cell wide: no gaps. Every row and every column between the two
                // ends is covered, and every cell the axis passes through has a covered
                // cell next to it.
                for axis in [0usize, 1] {
                    let mut v: Vec<i32> = fast
                        .iter()
                        .map(|c| if axis == 0 { c.0 } else { c.1 })
                        .collect();
                    v.sort_unstable();
                    v.dedup();
                    assert!(
                        v.windows(2).all(|w| w[1] - w[0] == 1),
                        "heading {k}: gap in {v:?}"
                    );
                }
                let steps = (r / 5.0) as i32;
                for i in 1..steps {
                    let t = f64::from(i) * 5.0;
                    let p = nalgebra::Point2::new(ax + t * s.cos, ay + t * s.sin);
                    let c = g.world_to_cell(p).unwrap();
                    assert!(
                        fast.iter()
                            .any(|f| (f.0 - c.x).abs() <= 1 && (f.1 - c.y).abs() <= 1),
                        "heading {k}: nothing near the axis at {t} mm"
                    );
                }
            }
        }
    }

    #[test]
    fn degenerate_sectors_cover_nothing() {
        let g = GridGeometry::default();
        let base = Sector {
            apex_x: 0.0,
            apex_y: 0.0,
            cos: 1.0,
            sin: 0.0,
            half_angle: 0.2,
            radius: 500.0,
            half_width: 0.0,
        };
        for s in [
            Sector {
                radius: 0.0,
                ..base
            },
            Sector {
                radius: f64::NAN,
                ..base
            },
            Sector {
                apex_x: f64::INFINITY,
                ..base
            },
            Sector {
                half_angle: 2.0,
                ..base
            },
            // Neither a cone nor a ray.
            Sector {
                half_angle: 0.0,
                ..base
            },
            Sector {
                half_angle: 0.0,
                half_width: f64::NAN,
                ..base
            },
        ] {
            assert_eq!(s.rows(&g).count(), 0);
        }
    }

    #[test]
    fn fast_atan_is_accurate() {
        let mut worst = 0.0f64;
        for i in 0..=2000 {
            for (y, x) in [(f64::from(i), 1000.0), (1000.0, f64::from(i))] {
                let a = f64::from(atan2_first_quadrant(y as f32, x as f32));
                worst = worst.max((a - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-5, "worst error {worst}");
        assert_eq!(atan2_first_quadrant(0.0, 0.0), 0.0);
    }
}
