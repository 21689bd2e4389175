//! Which cells a sonar cone covers, row by row, without testing every cell.
//!
//! A cone (circular sector with apex at the transducer) meets each horizontal row of cell
//! centres in one interval, the intersection of the disc with two half-planes bounded by the
//! beam edges. Computing that interval analytically per row costs a handful of flops, so the
//! per-cell work left to the update kernels is only the model itself, on contiguous slices
//! that the compiler can vectorise. A cell belongs to the cone iff its centre does.

use super::grid::{index_from_f64, CellIndex, GridGeometry};

/// A circular sector: apex, unit axis, half opening angle (< 90 degrees) and radius, all in
/// world millimetres / radians.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sector {
    pub apex_x: f64,
    pub apex_y: f64,
    pub cos: f64,
    pub sin: f64,
    pub half_angle: f64,
    pub radius: f64,
}

/// Cells `x0..=x1` of row `y` lie in the sector; `dy` = row centre y minus apex y (mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RowSpan {
    pub y: i32,
    pub x0: i32,
    pub x1: i32,
    pub dy: f64,
}

impl Sector {
    /// Every non-empty row span of the sector on `geom`, bottom row first. Empty for a
    /// degenerate sector (non-finite values, non-positive radius).
    pub fn rows(&self, geom: &GridGeometry) -> impl Iterator<Item = RowSpan> {
        let s = *self;
        let g = *geom;
        let valid = [s.apex_x, s.apex_y, s.cos, s.sin, s.half_angle, s.radius]
            .iter()
            .all(|v| v.is_finite())
            && s.radius > 0.0
            && s.half_angle > 0.0
            && s.half_angle < std::f64::consts::FRAC_PI_2;
        let (ylo, yhi) = if valid { s.y_extent() } else { (0.0, -1.0) };
        let res = g.resolution_mm();
        // Rows whose centre y lies in [ylo, yhi].
        let first = index_from_f64(((ylo - g.origin_y()) / res - 0.5).ceil());
        let last = index_from_f64(((yhi - g.origin_y()) / res - 0.5).floor());
        let (first, last) = match (first, last) {
            (Some(a), Some(b)) if valid => (a, b),
            _ => (1, 0),
        };
        let (e1x, e1y) = rotate(s.cos, s.sin, -s.half_angle);
        let (e2x, e2y) = rotate(s.cos, s.sin, s.half_angle);
        (first..=last).filter_map(move |y| {
            let dy = g.center_y(y) - s.apex_y;
            let (lo, hi) = s.row_interval(dy, (e1x, e1y), (e2x, e2y))?;
            let x0 = index_from_f64(((s.apex_x + lo - g.origin_x()) / res - 0.5).ceil())?;
            let x1 = index_from_f64(((s.apex_x + hi - g.origin_x()) / res - 0.5).floor())?;
            (x0 <= x1).then_some(RowSpan { y, x0, x1, dy })
        })
    }

    /// World y range covered by the sector.
    fn y_extent(&self) -> (f64, f64) {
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

    /// Interval of dx (relative to the apex) inside the sector on the line at height `dy`.
    fn row_interval(&self, dy: f64, e1: (f64, f64), e2: (f64, f64)) -> Option<(f64, f64)> {
        let h2 = self.radius * self.radius - dy * dy;
        if h2 < 0.0 {
            return None;
        }
        let h = h2.sqrt();
        let (mut lo, mut hi) = (-h, h);
        // Left of the clockwise edge e1: e1.x*dy - e1.y*dx >= 0.
        if e1.1 > 0.0 {
            hi = hi.min(e1.0 * dy / e1.1);
        } else if e1.1 < 0.0 {
            lo = lo.max(e1.0 * dy / e1.1);
        } else if e1.0 * dy < 0.0 {
            return None;
        }
        // Right of the counter-clockwise edge e2: dx*e2.y - dy*e2.x >= 0.
        if e2.1 > 0.0 {
            lo = lo.max(e2.0 * dy / e2.1);
        } else if e2.1 < 0.0 {
            hi = hi.min(e2.0 * dy / e2.1);
        } else if e2.0 * dy > 0.0 {
            return None;
        }
        (lo <= hi).then_some((lo, hi))
    }
}

fn rotate(c: f64, s: f64, a: f64) -> (f64, f64) {
    let (sa, ca) = a.sin_cos();
    (c * ca - s * sa, s * ca + c * sa)
}

/// atan2(y, x) for y >= 0, x >= 0 (angles in [0, pi/2]) without calling `atan2`: one
/// division and an odd minimax polynomial on [0, 1]; max error about 1e-5 rad, far below what
/// a 15-degree sonar model can tell apart. Branch-free so it vectorises.
#[inline(always)]
pub(crate) fn atan2_first_quadrant(y: f32, x: f32) -> f32 {
    let big = x.max(y);
    let small = x.min(y);
    let t = small / big.max(f32::MIN_POSITIVE);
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

/// Visit the cells crossed by the segment `start`-`end` (world mm) in order (Amanatides & Woo
/// traversal), from the cell holding `start` to the cell holding `end`; `f` gets each cell and
/// whether it is the last. Steps go through edges, never diagonally through corners, and the
/// walk always ends exactly on the end cell. Returns false (visiting nothing) if an end point
/// is not finite or outside the supported index range.
pub(crate) fn trace_segment(
    geom: &GridGeometry,
    start: (f64, f64),
    end: (f64, f64),
    mut f: impl FnMut(CellIndex, bool),
) -> bool {
    let res = geom.resolution_mm();
    let (gx0, gy0) = (
        (start.0 - geom.origin_x()) / res,
        (start.1 - geom.origin_y()) / res,
    );
    let (gx1, gy1) = (
        (end.0 - geom.origin_x()) / res,
        (end.1 - geom.origin_y()) / res,
    );
    let cells = (
        index_from_f64(gx0.floor()),
        index_from_f64(gy0.floor()),
        index_from_f64(gx1.floor()),
        index_from_f64(gy1.floor()),
    );
    let (Some(cx0), Some(cy0), Some(cx1), Some(cy1)) = cells else {
        return false;
    };
    let (dx, dy) = (gx1 - gx0, gy1 - gy0);
    let step_x = if cx1 >= cx0 { 1 } else { -1 };
    let step_y = if cy1 >= cy0 { 1 } else { -1 };
    // Segment parameter (0..1) at the next x / y cell boundary, and per cell.
    let (mut t_x, dt_x) = first_crossing(gx0, f64::from(cx0), dx);
    let (mut t_y, dt_y) = first_crossing(gy0, f64::from(cy0), dy);
    let (mut x, mut y) = (cx0, cy0);
    let steps = (i64::from(cx1) - i64::from(cx0)).abs() + (i64::from(cy1) - i64::from(cy0)).abs();
    for _ in 0..steps {
        f(CellIndex::new(x, y), false);
        let along_x = if x == cx1 {
            false
        } else if y == cy1 {
            true
        } else {
            t_x < t_y
        };
        if along_x {
            x += step_x;
            t_x += dt_x;
        } else {
            y += step_y;
            t_y += dt_y;
        }
    }
    f(CellIndex::new(x, y), true);
    true
}

/// For a coordinate starting at `g` in cell `c` and moving by `d` over the segment: the
/// segment parameter of the first cell boundary crossing and the parameter per cell.
fn first_crossing(g: f64, c: f64, d: f64) -> (f64, f64) {
    if d > 0.0 {
        ((c + 1.0 - g) / d, 1.0 / d)
    } else if d < 0.0 {
        ((g - c) / -d, -1.0 / d)
    } else {
        (f64::INFINITY, f64::INFINITY)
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
    #[test]
    fn trace_visits_a_connected_path_ending_on_the_end_cell() {
        let g = GridGeometry::default();
        for k in 0..36 {
            let th = f64::from(k) * 10.0f64.to_radians() + 0.05;
            let start = (-12.3, 41.7);
            let end = (start.0 + 2345.0 * th.cos(), start.1 + 2345.0 * th.sin());
            let mut cells = Vec::new();
            let mut lasts = 0;
            assert!(trace_segment(&g, start, end, |c, last| {
                cells.push(c);
                lasts += usize::from(last);
            }));
            assert_eq!(lasts, 1);
            assert_eq!(
                cells.first().copied(),
                g.world_to_cell(nalgebra::Point2::new(start.0, start.1))
            );
            assert_eq!(
                cells.last().copied(),
                g.world_to_cell(nalgebra::Point2::new(end.0, end.1))
            );
            for w in cells.windows(2) {
                assert_eq!((w[0].x - w[1].x).abs() + (w[0].y - w[1].y).abs(), 1);
            }
            // Every visited cell is one the segment really passes near.
            for c in &cells {
                let p = g.cell_center(*c);
                let (ux, uy) = (th.cos(), th.sin());
                let off = ((p.x - start.0) * uy - (p.y - start.1) * ux).abs();
                assert!(off <= 50.0 * std::f64::consts::SQRT_2 / 2.0 + 1e-9);
            }
        }
        assert!(!trace_segment(&g, (0.0, 0.0), (f64::NAN, 0.0), |_, _| {}));
        let mut n = 0;
        assert!(trace_segment(&g, (10.0, 10.0), (20.0, 20.0), |_, last| {
            assert!(last);
            n += 1;
        }));
        assert_eq!(n, 1);
    }
}
