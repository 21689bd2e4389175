//! ARIA `.map` files of the occupied cells, so a built map can be loaded as a simulator world.
//!
//! Layout (`../shared/reference/protocol.md` section 7.1): the `2D-Map` intro line, metadata
//! (`MinPos`, `MaxPos`, `NumPoints`, `PointsAreSorted`, `Resolution`, only when there are
//! points, because ARIA's loader refuses `NumPoints: 0`; no line keywords, because there are
//! no lines and it refuses `NumLines: 0` too), then `DATA` with one `x y` line (integer mm)
//! per occupied cell centre. Points are sorted by x then y so the file is reproducible; the header
//! still says `PointsAreSorted: false` because ARIA's own sort order is not documented there,
//! and "false" is never wrong.

use std::fmt::Write as _;
use std::path::Path;

use super::{write_atomic, MapIoError};
use crate::mapping::update::{CellState, OccupancyMap, Thresholds};

/// The `.map` text of `map`'s occupied cells.
pub fn encode_aria_map<M: OccupancyMap + ?Sized>(map: &M, thresholds: &Thresholds) -> String {
    let geom = map.geometry();
    let mut points: Vec<(i64, i64)> = map
        .known_occupancy()
        .filter(|&(_, p)| thresholds.classify(Some(p)) == CellState::Occupied)
        .map(|(c, _)| {
            let p = geom.cell_center(c);
            (p.x.round() as i64, p.y.round() as i64)
        })
        .collect();
    points.sort_unstable();
    points.dedup();
    let bounds = points
        .iter()
        .fold(None, |acc: Option<((i64, i64), (i64, i64))>, &(x, y)| {
            Some(acc.map_or(((x, y), (x, y)), |(lo, hi)| {
                ((lo.0.min(x), lo.1.min(y)), (hi.0.max(x), hi.1.max(y)))
            }))
        });
    let (min, max) = (bounds.map(|b| b.0), bounds.map(|b| b.1));
    let mut s = String::with_capacity(160 + points.len() * 12);
    let _ = writeln!(s, "2D-Map");
    // ARIA's loader refuses `NumPoints: 0` and `NumLines: 0`: the point keywords only when
    // there are points, and no line keywords at all (an occupancy map has no lines).
    if let (Some(min), Some(max)) = (min, max) {
        let _ = writeln!(s, "MinPos: {} {}", min.0, min.1);
        let _ = writeln!(s, "MaxPos: {} {}", max.0, max.1);
        let _ = writeln!(s, "NumPoints: {}", points.len());
        let _ = writeln!(s, "PointsAreSorted: false");
        let _ = writeln!(s, "Resolution: {}", geom.resolution_mm().round() as i64);
    }
    let _ = writeln!(s, "DATA");
    for (x, y) in points {
        let _ = writeln!(s, "{x} {y}");
    }
    s
}

/// [`encode_aria_map`] written atomically to `path`.
pub fn write_aria_map<M: OccupancyMap + ?Sized>(
    path: &Path,
    map: &M,
    thresholds: &Thresholds,
) -> Result<(), MapIoError> {
    write_atomic(path, encode_aria_map(map, thresholds).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::grid::{CellIndex, GridGeometry, OccupancyGrid};
    use crate::mapping::test_support::FixedMap as Fixed;
    use crate::mapping::test_support::TempDir;

    #[test]
    fn occupied_cell_centres_become_data_points() {
        let mut g = OccupancyGrid::new(GridGeometry::default(), -1.0);
        g.set(CellIndex::new(-2, 3), 0.9);
        g.set(CellIndex::new(40, -1), 0.99);
        g.set(CellIndex::new(5, 5), 0.1); // free: not a point
        g.set(CellIndex::new(6, 5), 0.5); // unknown: not a point
        let text = encode_aria_map(&Fixed(g.clone()), &Thresholds::default());
        let expected = "2D-Map\nMinPos: -75 -25\nMaxPos: 2025 175\nNumPoints: 2\nPointsAreSorted: false\nResolution: 50\n\
                        DATA\n-75 175\n2025 -25\n";
        assert_eq!(text, expected);
        let dir = TempDir::new("aria");
        let p = dir.0.join("built.map");
        write_aria_map(&p, &Fixed(g), &Thresholds::default()).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), expected);
        let empty = OccupancyGrid::new(GridGeometry::default(), -1.0);
        assert_eq!(
            encode_aria_map(&Fixed(empty), &Thresholds::default()),
            "2D-Map\nDATA\n"
        );
    }
}
