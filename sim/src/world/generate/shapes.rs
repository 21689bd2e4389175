//! Plane geometry for the world generator: convex polygons with tagged edges, the slab cut that
//! turns one region into two rooms and the wall between them, and distances.
//!
//! Only `+ - * /` and `sqrt` are used (all correctly rounded in IEEE 754), never `sin`, `cos` or
//! `atan2`, whose last bit differs between C libraries: the same seed must give the same
//! millimetres on every platform.

use nalgebra::{Point2, Vector2};
use rand::Rng;
use rand_pcg::Pcg64;

pub(super) type P = Point2<f64>;
pub(super) type V = Vector2<f64>;

/// A uniform draw from `[lo, hi)`, or `lo` when the range is empty (rand's `random_range` would
/// panic, and a degenerate room must not).
pub(super) fn uniform(rng: &mut Pcg64, lo: f64, hi: f64) -> f64 {
    let x: f64 = rng.random();
    if hi > lo {
        lo + (hi - lo) * x
    } else {
        lo
    }
}

/// +1 or -1, evenly.
pub(super) fn sign(rng: &mut Pcg64) -> f64 {
    if rng.random_bool(0.5) {
        1.0
    } else {
        -1.0
    }
}

pub(super) fn cross(a: V, b: V) -> f64 {
    a.x * b.y - a.y * b.x
}

pub(super) fn len(v: V) -> f64 {
    (v.x * v.x + v.y * v.y).sqrt()
}

/// `v` scaled to length 1, or `None` for a (nearly) zero vector.
pub(super) fn unit(v: V) -> Option<V> {
    let l = len(v);
    (l > 1e-9 && l.is_finite()).then(|| v / l)
}

/// `v` turned 90 degrees counter-clockwise.
pub(super) fn perp(v: V) -> V {
    V::new(-v.y, v.x)
}

pub(super) fn point_segment(p: P, a: P, b: P) -> f64 {
    let d = b - a;
    let l2 = d.x * d.x + d.y * d.y;
    let t = if l2 > 0.0 {
        ((p - a).dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    len(p - (a + d * t))
}

/// Distance between two closed segments: 0 if they touch or cross.
pub(super) fn segment_segment(a0: P, a1: P, b0: P, b1: P) -> f64 {
    let side = |o: P, a: P, b: P| cross(a - o, b - o);
    let (d0, d1) = (side(a0, a1, b0), side(a0, a1, b1));
    let (d2, d3) = (side(b0, b1, a0), side(b0, b1, a1));
    if d0 * d1 <= 0.0 && d2 * d3 <= 0.0 && (d0 != 0.0 || d1 != 0.0 || d2 != 0.0 || d3 != 0.0) {
        return 0.0;
    }
    point_segment(a0, b0, b1)
        .min(point_segment(a1, b0, b1))
        .min(point_segment(b0, a0, a1))
        .min(point_segment(b1, a0, a1))
}

/// Smallest distance between the edges of two closed polygons (0 if they touch or cross; a
/// polygon wholly inside the other is not detected, callers rule that out by construction).
pub(super) fn polygon_polygon(a: &[P], b: &[P]) -> f64 {
    let mut best = f64::INFINITY;
    for (p0, p1) in ring(a) {
        for (q0, q1) in ring(b) {
            best = best.min(segment_segment(p0, p1, q0, q1));
        }
    }
    best
}

/// Consecutive vertex pairs of a closed polygon, the last back to the first.
pub(super) fn ring(poly: &[P]) -> impl Iterator<Item = (P, P)> + '_ {
    poly.iter()
        .zip(poly.iter().cycle().skip(1))
        .map(|(&a, &b)| (a, b))
}

/// Twice the signed area: positive for counter-clockwise vertices.
pub(super) fn area2(poly: &[P]) -> f64 {
    ring(poly).map(|(a, b)| a.x * b.y - b.x * a.y).sum()
}

/// Width of a convex polygon: the smallest distance between two parallel lines that hold it,
/// which is always reached with one line along an edge.
pub(super) fn min_width(poly: &[P]) -> f64 {
    ring(poly)
        .filter_map(|(a, b)| {
            let n = perp(unit(b - a)?);
            let spread = poly.iter().map(|&p| (p - a).dot(&n));
            let (lo, hi) = spread.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s), hi.max(s))
            });
            Some(hi - lo)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Whether `p` is inside (or on) a convex counter-clockwise polygon.
pub(super) fn inside_convex(p: P, poly: &[P]) -> bool {
    ring(poly).all(|(a, b)| cross(b - a, p - a) >= 0.0)
}

/// Cosine of the angle at `v` between the rays towards `a` and `b`.
pub(super) fn cos_angle(a: P, v: P, b: P) -> f64 {
    match (unit(a - v), unit(b - v)) {
        (Some(x), Some(y)) => x.dot(&y),
        _ => 1.0,
    }
}

/// Whether the angle at `v` between the rays towards `a` and `b` is within `[lo, hi]`, given as
/// cosines (`cos_hi <= cos <= cos_lo`).
pub(super) fn angle_within(a: P, v: P, b: P, cos_lo: f64, cos_hi: f64) -> bool {
    let c = cos_angle(a, v, b);
    (cos_hi..=cos_lo).contains(&c)
}

/// What a region's edge is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Tag {
    /// The building's outer wall.
    Outline,
    /// One face of an inner wall: `side` is +1 for the face along `n`, -1 for the other.
    Face { wall: usize, side: i8 },
}

/// A convex counter-clockwise polygon; edge `i` runs from `v[i]` to `v[i + 1]` and is `tags[i]`.
#[derive(Debug, Clone)]
pub(super) struct Region {
    pub v: Vec<P>,
    pub tags: Vec<Tag>,
}

impl Region {
    pub(super) fn edges(&self) -> impl Iterator<Item = (P, P, Tag)> + '_ {
        ring(&self.v)
            .zip(self.tags.iter())
            .map(|((a, b), &t)| (a, b, t))
    }

    /// Extent of the region along the unit vector `n`: (min, max) of `n . v`.
    pub(super) fn extent(&self, n: V) -> (f64, f64) {
        self.v
            .iter()
            .map(|p| p.coords.dot(&n))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s), hi.max(s))
            })
    }

    pub(super) fn area(&self) -> f64 {
        area2(&self.v) / 2.0
    }
}

/// An inner wall: the band `|n . (p - o)| <= t / 2`, `u` along it (`u = perp(n)`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Wall {
    pub o: P,
    pub n: V,
    pub u: V,
    pub t: f64,
}

impl Wall {
    /// The point at distance `s` along the wall on face `side`.
    pub(super) fn face_point(&self, s: f64, side: i8) -> P {
        self.o + self.u * s + self.n * (f64::from(side) * self.t / 2.0)
    }

    pub(super) fn along(&self, p: P) -> f64 {
        (p - self.o).dot(&self.u)
    }
}

/// What a slab cut of a region gives: the part on the `+n` side, the part on the `-n` side, and
/// the two ends of the wall where it meets the region's boundary (solid on both sides, drawn so
/// that the map shows the wall joined to what it stands on).
pub(super) struct Cut {
    pub plus: Region,
    pub minus: Region,
    pub ends: [(P, P); 2],
}

/// Cuts `r` by the wall `w` (index `wall`). Refuses (returns `None`) unless the wall crosses the
/// region cleanly: it enters and leaves through two different edges, each face meets those edges
/// at least `margin` from their ends, and passes at least `margin` from every corner (so the
/// pocket between the wall and a nearby corner is never narrower than that). Each crossing
/// point is computed once and shared by the region, the wall end and (later) the door cuts, so the
/// drawn outline joins exactly.
pub(super) fn slab_cut(r: &Region, w: &Wall, wall: usize, margin: f64) -> Option<Cut> {
    let h = w.t / 2.0;
    let f: Vec<f64> = r.v.iter().map(|p| (p - w.o).dot(&w.n)).collect();
    if f.iter().any(|x| x.abs() < h + margin) {
        return None;
    }
    let n = r.v.len();
    let mut plus = Region {
        v: Vec::new(),
        tags: Vec::new(),
    };
    let mut minus = plus.clone();
    let mut ends = Vec::new();
    for i in 0..n {
        let (p, q) = (*r.v.get(i)?, *r.v.get((i + 1) % n)?);
        let (fp, fq) = (*f.get(i)?, *f.get((i + 1) % n)?);
        let tag = *r.tags.get(i)?;
        if fp > h {
            plus.v.push(p);
            plus.tags.push(tag);
        } else {
            minus.v.push(p);
            minus.tags.push(tag);
        }
        if (fp > h) == (fq > h) {
            continue;
        }
        // The edge crosses the whole band: both face lines, at points `margin` clear of its ends.
        let at = |level: f64| p + (q - p) * ((fp - level) / (fp - fq));
        let (xp, xm) = (at(h), at(-h));
        let edge_len = len(q - p);
        let clear = |x: P| len(x - p) >= margin && len(x - q) >= margin;
        if !(clear(xp) && clear(xm)) || edge_len < 2.0 * margin {
            return None;
        }
        if fp > h {
            // Leaving the + side: + region closes along face +, - region opens on this edge.
            plus.v.push(xp);
            plus.tags.push(Tag::Face { wall, side: 1 });
            minus.v.push(xm);
            minus.tags.push(tag);
            ends.push((xp, xm));
        } else {
            minus.v.push(xm);
            minus.tags.push(Tag::Face { wall, side: -1 });
            plus.v.push(xp);
            plus.tags.push(tag);
            ends.push((xm, xp));
        }
    }
    let [a, b]: [(P, P); 2] = ends.try_into().ok()?;
    (plus.v.len() >= 3 && minus.v.len() >= 3).then_some(Cut {
        plus,
        minus,
        ends: [a, b],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(side: f64) -> Region {
        Region {
            v: vec![
                P::new(0.0, 0.0),
                P::new(side, 0.0),
                P::new(side, side),
                P::new(0.0, side),
            ],
            tags: vec![Tag::Outline; 4],
        }
    }

    #[test]
    fn a_slab_cut_splits_a_square_into_two_rooms_and_a_wall() {
        let w = Wall {
            o: P::new(5000.0, 0.0),
            n: V::new(1.0, 0.0),
            u: V::new(0.0, 1.0),
            t: 100.0,
        };
        let cut = slab_cut(&square(10_000.0), &w, 0, 500.0).unwrap();
        assert!((cut.plus.area() - 4950.0 * 10_000.0).abs() < 1e-6);
        assert!((cut.minus.area() - 4950.0 * 10_000.0).abs() < 1e-6);
        assert!((min_width(&cut.plus.v) - 4950.0).abs() < 1e-9);
        for (a, b) in cut.ends {
            assert!((len(b - a) - 100.0).abs() < 1e-9);
        }
        assert!(cut.plus.tags.contains(&Tag::Face { wall: 0, side: 1 }));
        assert!(cut.minus.tags.contains(&Tag::Face { wall: 0, side: -1 }));
        // Too close to a corner: refused.
        let near = Wall {
            o: P::new(300.0, 0.0),
            ..w
        };
        assert!(slab_cut(&square(10_000.0), &near, 0, 500.0).is_none());
    }

    #[test]
    fn distances() {
        let (a, b) = (P::new(0.0, 0.0), P::new(10.0, 0.0));
        assert_eq!(
            segment_segment(a, b, P::new(5.0, -1.0), P::new(5.0, 1.0)),
            0.0
        );
        assert_eq!(
            segment_segment(a, b, P::new(12.0, 0.0), P::new(20.0, 0.0)),
            2.0
        );
        assert_eq!(
            segment_segment(a, b, P::new(3.0, 4.0), P::new(7.0, 4.0)),
            4.0
        );
        assert_eq!(point_segment(P::new(-3.0, 4.0), a, b), 5.0);
    }
}
