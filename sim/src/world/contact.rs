//! Body polygon against the world: collision test and contacts (for stall and bumpers).

use nalgebra::Point2;

use super::geom::ConvexPolygon;
use super::query::LINEAR_MAX;
use super::{Contact, World};

impl World {
    /// Whether the closed convex polygon (any winding) touches or overlaps any segment. A polygon
    /// with fewer than 3 vertices, zero area or non-finite vertices touches nothing.
    pub fn intersects_polygon(&self, polygon: &[Point2<f64>]) -> bool {
        let Some(poly) = ConvexPolygon::new(polygon) else {
            return false;
        };
        self.candidates(&poly).iter().any(|&index| {
            self.prepared
                .get(index)
                .and_then(|s| poly.clip(s))
                .is_some()
        })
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
