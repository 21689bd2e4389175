//! Exact 2-D primitives behind the world queries: ray/segment, sector/segment and convex
//! polygon/segment. Both the grid-accelerated queries and the brute-force references in the tests
//! call these same functions, so "fast" and "obviously right" give bit-identical answers.

use nalgebra::{Point2, Vector2};

/// A segment with the values every query needs precomputed, laid out flat for the hot loops.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prepared {
    pub a: Point2<f64>,
    /// `b - a`.
    pub d: Vector2<f64>,
    /// `1 / |d|^2`.
    pub inv_len2: f64,
    /// `1 / |d|`.
    pub inv_len: f64,
}

impl Prepared {
    /// `None` for a degenerate (zero-length or non-finite) segment, which no query could hit sensibly.
    pub(super) fn new(a: Point2<f64>, b: Point2<f64>) -> Option<Prepared> {
        let d = b - a;
        let len2 = d.norm_squared();
        let finite = a.x.is_finite() && a.y.is_finite() && b.x.is_finite() && b.y.is_finite();
        (finite && len2 > 1e-18 && len2.is_finite()).then(|| Prepared {
            a,
            d,
            inv_len2: 1.0 / len2,
            inv_len: 1.0 / len2.sqrt(),
        })
    }

    /// Unit normal (either side; callers take absolute values).
    pub(super) fn normal(&self) -> Vector2<f64> {
        Vector2::new(-self.d.y, self.d.x) * self.inv_len
    }
}

/// The z component of `u x v`: positive when `v` turns left of `u`.
pub(super) fn cross(u: Vector2<f64>, v: Vector2<f64>) -> f64 {
    u.x * v.y - u.y * v.x
}

/// Whether `o` is on the outer side of (or on the line of) edge `seg` of a counter-clockwise
/// polygon: to its right.
#[inline]
pub(super) fn faces(seg: &Prepared, o: Point2<f64>) -> bool {
    cross(seg.d, o - seg.a) <= 0.0
}

/// Distance along the unit ray `o + s u` to the segment, if `0 <= s <= max`. A ray exactly parallel
/// to the segment (including running along it) does not hit: it grazes a surface of zero width.
#[inline]
pub(crate) fn ray_segment(
    o: Point2<f64>,
    u: Vector2<f64>,
    seg: &Prepared,
    max: f64,
) -> Option<f64> {
    let w = seg.a - o;
    let denom = cross(u, seg.d);
    if denom == 0.0 {
        return None;
    }
    // s = cross(w, d) / denom, t = cross(w, u) / denom; compare numerators to avoid dividing misses.
    let (num_s, num_t, denom) = if denom > 0.0 {
        (cross(w, seg.d), cross(w, u), denom)
    } else {
        (-cross(w, seg.d), -cross(w, u), -denom)
    };
    if num_t < 0.0 || num_t > denom || num_s < 0.0 || num_s > max * denom {
        return None;
    }
    Some(num_s / denom)
}

/// Angle in `[0, pi/2]` between a direction and the surface normal of `seg`: 0 is head-on.
/// (`acos` of the normalised dot product measured cheaper than an `atan2` of the components.)
pub(crate) fn incidence(dir: Vector2<f64>, seg: &Prepared) -> f64 {
    let n = dir.norm();
    if n == 0.0 {
        return 0.0;
    }
    (seg.normal().dot(&dir).abs() / n).clamp(0.0, 1.0).acos()
}

/// A circular sector (apex `o`, half-width < 90 deg) as three half-planes `g . (p - o) >= 0`: right
/// edge, left edge and "in front". With half-width below 90 deg their intersection is the convex
/// wedge; the range limit is applied by distance.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Wedge {
    pub o: Point2<f64>,
    /// Unit vectors along the axis and the right and left edges.
    pub axis: Vector2<f64>,
    pub right: Vector2<f64>,
    pub left: Vector2<f64>,
    /// `cos(half_width)`: a direction `e` is inside iff `e . axis >= cos_half_width`.
    pub cos_half_width: f64,
    pub g: [Vector2<f64>; 3],
    pub max: f64,
}

impl Wedge {
    pub(super) fn new(o: Point2<f64>, heading: f64, half_width: f64, max: f64) -> Wedge {
        Wedge::from_sin_cos(o, heading.sin_cos(), half_width.sin_cos(), max)
    }

    /// From `(sin, cos)` of heading and half-width, so callers that already have them skip the
    /// trigonometry: the edges are the axis rotated by -/+ half_width.
    pub(crate) fn from_sin_cos(
        o: Point2<f64>,
        (sh, ch): (f64, f64),
        (sw, cw): (f64, f64),
        max: f64,
    ) -> Wedge {
        let right = Vector2::new(ch * cw + sh * sw, sh * cw - ch * sw);
        let left = Vector2::new(ch * cw - sh * sw, sh * cw + ch * sw);
        Wedge {
            o,
            axis: Vector2::new(ch, sh),
            right,
            left,
            cos_half_width: cw,
            // cross(right, q) >= 0, cross(q, left) >= 0, axis . q >= 0.
            g: [
                Vector2::new(-right.y, right.x),
                Vector2::new(left.y, -left.x),
                Vector2::new(ch, sh),
            ],
            max,
        }
    }

    /// The bounding box of the wedge cut at radius `r` from its apex: the apex, both edges'
    /// ends and each axis direction within the wedge (where the arc reaches farthest that
    /// way). No trigonometry: the wedge carries its unit vectors. Below 90 deg of half-width
    /// (a wedge's domain).
    pub(crate) fn bounding_box(&self, r: f64) -> (Point2<f64>, Point2<f64>) {
        let o = self.o;
        let mut lo = o;
        let mut hi = o;
        let mut add = |u: Vector2<f64>| {
            let p = o + u * r;
            lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
        };
        add(self.right);
        add(self.left);
        let c = self.cos_half_width;
        if self.axis.x >= c {
            hi.x = hi.x.max(o.x + r);
        }
        if -self.axis.x >= c {
            lo.x = lo.x.min(o.x - r);
        }
        if self.axis.y >= c {
            hi.y = hi.y.max(o.y + r);
        }
        if -self.axis.y >= c {
            lo.y = lo.y.min(o.y - r);
        }
        (lo, hi)
    }

    /// The closest point of `seg` inside the wedge, as `(distance^2, t)` with the point at
    /// `a + t d`, if not farther than `best` (`best2` = `best^2`, passed to keep a sqrt out of the
    /// loop).
    ///
    /// Method: clip the segment's parameter range `[0, 1]` by each half-plane (linear in `t`), then
    /// minimise `|a + t d - o|^2` over what is left; the minimiser of a convex quadratic over an
    /// interval is the clamped vertex, so the answer is exact.
    #[inline]
    pub(super) fn closest(&self, seg: &Prepared, best: f64, best2: f64) -> Option<(f64, f64)> {
        let a = seg.a - self.o;
        // Perpendicular distance to the carrier line bounds the answer from below.
        if cross(a, seg.d).abs() * seg.inv_len > best {
            return None;
        }
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for g in &self.g {
            let c0 = g.dot(&a);
            let c1 = g.dot(&seg.d);
            let c_end = c0 + c1;
            if c0 >= 0.0 && c_end >= 0.0 {
                continue;
            }
            if c0 < 0.0 && c_end < 0.0 {
                return None;
            }
            // The endpoints straddle the line, so c1 != 0 and the root is within [0, 1].
            let root = -c0 / c1;
            if c1 > 0.0 {
                if root > t0 {
                    t0 = root;
                }
            } else if root < t1 {
                t1 = root;
            }
            if t0 > t1 {
                return None;
            }
        }
        let t = (-a.dot(&seg.d) * seg.inv_len2).clamp(t0, t1);
        let q = a + seg.d * t;
        let d2 = q.norm_squared();
        (d2 <= best2).then_some((d2, t))
    }

    /// Whether the circle of radius `r` about `c` may meet the wedge: false only if it lies
    /// wholly outside one of the half-planes (a superset of the circles that meet it, loose
    /// near the apex, as [`Wedge::may_touch_box`]); no square root.
    #[inline]
    pub(crate) fn may_meet_circle(&self, c: Point2<f64>, r: f64) -> bool {
        let v = c - self.o;
        self.g.iter().all(|g| g.dot(&v) >= -r)
    }

    /// Whether the closed axis-aligned box `[lo, hi]` may touch the wedge: false only if the box lies
    /// entirely outside one of the half-planes (conservative near the apex, never wrong the other way).
    #[inline]
    pub(super) fn may_touch_box(&self, lo: Point2<f64>, hi: Point2<f64>) -> bool {
        self.g.iter().all(|g| {
            let x = if g.x >= 0.0 { hi.x } else { lo.x };
            let y = if g.y >= 0.0 { hi.y } else { lo.y };
            g.x * (x - self.o.x) + g.y * (y - self.o.y) >= 0.0
        })
    }
}

/// A convex polygon as inward half-planes, for clipping segments (Cyrus-Beck).
#[derive(Debug, Clone)]
pub(crate) struct ConvexPolygon {
    /// `(vertex, inward normal)` per edge.
    edges: Vec<(Point2<f64>, Vector2<f64>)>,
    pub lo: Point2<f64>,
    pub hi: Point2<f64>,
}

impl ConvexPolygon {
    /// `None` for fewer than 3 vertices, non-finite vertices or zero area.
    pub(super) fn new(vertices: &[Point2<f64>]) -> Option<ConvexPolygon> {
        if vertices.len() < 3
            || vertices
                .iter()
                .any(|p| !p.x.is_finite() || !p.y.is_finite())
        {
            return None;
        }
        let next = vertices.iter().cycle().skip(1);
        let twice_area: f64 = vertices
            .iter()
            .zip(next.clone())
            .map(|(p, q)| p.x * q.y - q.x * p.y)
            .sum();
        if twice_area == 0.0 {
            return None;
        }
        let sign = twice_area.signum();
        let edges = vertices
            .iter()
            .zip(next)
            .map(|(p, q)| {
                let e = q - p;
                (*p, Vector2::new(-e.y, e.x) * sign)
            })
            .collect();
        let mut lo = vertices.first().copied()?;
        let mut hi = lo;
        for p in vertices {
            lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        Some(ConvexPolygon { edges, lo, hi })
    }

    /// The parameter range `[t0, t1]` of `seg` inside the closed polygon, if any.
    #[inline]
    pub(super) fn clip(&self, seg: &Prepared) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for (v, n) in &self.edges {
            let c0 = n.dot(&(seg.a - v));
            let c1 = n.dot(&seg.d);
            if c1 == 0.0 {
                if c0 < 0.0 {
                    return None;
                }
                continue;
            }
            let root = -c0 / c1;
            if c1 > 0.0 {
                t0 = t0.max(root);
            } else {
                t1 = t1.min(root);
            }
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}
