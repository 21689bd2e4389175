//! Turning map content into obstacle segments.

use std::collections::BTreeSet;

use nalgebra::Point2;

use super::{Aabb, Segment, Surface};

/// Each `DATA` point as a `size` x `size` square centred on it, as rough segments.
///
/// Scanned maps put their points on a lattice of pitch `Resolution`, so neighbouring squares share
/// edges. Edges between two occupied lattice cells are interior (nothing outside can reach them), so
/// they are dropped, and the remaining boundary edges along each lattice line are merged into maximal
/// runs. A 60 000-point scan then becomes a few thousand segments instead of 240 000, with exactly the
/// same outline. Points off the lattice, which hand-made maps may have, keep all four edges.
pub(super) fn point_squares(points: &[Point2<f64>], size: f64) -> Vec<Segment> {
    let half = size / 2.0;
    let mut cells: BTreeSet<(i64, i64)> = BTreeSet::new();
    let mut loose: BTreeSet<(u64, u64)> = BTreeSet::new();
    for p in points {
        match (lattice_index(p.x, size), lattice_index(p.y, size)) {
            (Some(i), Some(j)) => {
                cells.insert((i, j));
            }
            _ => {
                loose.insert((p.x.to_bits(), p.y.to_bits()));
            }
        }
    }
    // Boundary edges keyed (line, position along the line); BTreeSet order makes runs consecutive.
    let mut horizontal: BTreeSet<(i64, i64)> = BTreeSet::new();
    let mut vertical: BTreeSet<(i64, i64)> = BTreeSet::new();
    for &(i, j) in &cells {
        let occupied = |di: i64, dj: i64| cells.contains(&(i + di, j + dj));
        if !occupied(0, -1) {
            horizontal.insert((j, i));
        }
        if !occupied(0, 1) {
            horizontal.insert((j + 1, i));
        }
        if !occupied(-1, 0) {
            vertical.insert((i, j));
        }
        if !occupied(1, 0) {
            vertical.insert((i + 1, j));
        }
    }
    let edge = |k: i64| (k as f64 - 0.5) * size;
    let mut out = Vec::new();
    for (line, from, to) in runs(&horizontal) {
        out.push(rough(
            Point2::new(edge(from), edge(line)),
            Point2::new(edge(to + 1), edge(line)),
        ));
    }
    for (line, from, to) in runs(&vertical) {
        out.push(rough(
            Point2::new(edge(line), edge(from)),
            Point2::new(edge(line), edge(to + 1)),
        ));
    }
    for &(x, y) in &loose {
        let (x, y) = (f64::from_bits(x), f64::from_bits(y));
        let c = [
            Point2::new(x - half, y - half),
            Point2::new(x + half, y - half),
            Point2::new(x + half, y + half),
            Point2::new(x - half, y + half),
        ];
        for (a, b) in c.iter().zip(c.iter().cycle().skip(1)) {
            out.push(rough(*a, *b));
        }
    }
    out
}

/// `Some(k)` if `v` is (within rounding) `k * size`; huge values are treated as off the lattice.
fn lattice_index(v: f64, size: f64) -> Option<i64> {
    let k = (v / size).round();
    (k.abs() < 1e12 && (v - k * size).abs() <= 1e-6 * size).then_some(k as i64)
}

/// Maximal runs of consecutive positions on each line: `(line, first, last)`.
fn runs(edges: &BTreeSet<(i64, i64)>) -> Vec<(i64, i64, i64)> {
    let mut out: Vec<(i64, i64, i64)> = Vec::new();
    for &(line, pos) in edges {
        match out.last_mut() {
            Some((l, _, last)) if *l == line && *last + 1 == pos => *last = pos,
            _ => out.push((line, pos, pos)),
        }
    }
    out
}

fn rough(a: Point2<f64>, b: Point2<f64>) -> Segment {
    Segment {
        a,
        b,
        surface: Surface::Rough,
    }
}

/// Bounding box of the segments and `start`.
pub(super) fn bounds(segments: &[Segment], start: Point2<f64>) -> Aabb {
    let mut b = Aabb {
        min: start,
        max: start,
    };
    for p in segments.iter().flat_map(|s| [s.a, s.b]) {
        b.min = Point2::new(b.min.x.min(p.x), b.min.y.min(p.y));
        b.max = Point2::new(b.max.x.max(p.x), b.max.y.max(p.y));
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_blob_becomes_its_outline() {
        // A 3 x 2 block of points at 20 mm pitch: outline 60 x 40 mm, as 4 merged segments.
        let points: Vec<_> = (0..3)
            .flat_map(|i| (0..2).map(move |j| Point2::new(i as f64 * 20.0, j as f64 * 20.0)))
            .collect();
        let segs = point_squares(&points, 20.0);
        assert_eq!(segs.len(), 4);
        let perimeter: f64 = segs.iter().map(|s| (s.b - s.a).norm()).sum();
        assert!((perimeter - 200.0).abs() < 1e-9);
        assert!(segs.iter().all(|s| s.surface == Surface::Rough));
    }

    #[test]
    fn off_lattice_and_duplicate_points() {
        let points = [
            Point2::new(5.0, 5.0),
            Point2::new(5.0, 5.0),
            Point2::new(100.0, 0.0),
        ];
        // (5, 5) is off the 20 mm lattice: one full square; (100, 0) is on it: 4 edges.
        let segs = point_squares(&points, 20.0);
        assert_eq!(segs.len(), 8);
    }
}
