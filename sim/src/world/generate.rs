//! Synthetic worlds for benchmarks and tests: large, reproducible, and shaped like buildings.
//!
//! * [`maze`]: a perfect maze of square cells, for benchmarks on huge worlds.
//! * [`office`]: office-like floors with rooms, corridors, doorways, angled walls and islands,
//!   for testing wall following in rooms nobody tuned it in (`random:SEED` as a world name).

mod furnish;
mod layout;
mod office;
mod shapes;

#[cfg(test)]
mod check;
#[cfg(test)]
mod office_tests;

pub use office::{office, office_with_summary, Doorway, Island, IslandKind, OfficeSummary};

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::{Cairn, MapFile, MapLine};

/// Pitch used when `cell_mm` is not a positive finite number: wide enough for a P3-DX to pass.
const DEFAULT_CELL_MM: f64 = 1500.0;

/// A perfect maze of `cols` x `rows` square cells of side `cell_mm`, lower-left corner at the origin,
/// carved by a randomised depth-first search seeded with `seed` (same seed, same maze, on every
/// platform). Each remaining cell wall is its own `LINES` entry, so the segment count is
/// `cols * rows + cols + rows + 1`: `maze(seed, 100, 100, 1500.0)` gives 10 201 segments over 150 m.
/// The robot starts in the middle of cell (0, 0), heading +x.
pub fn maze(seed: u64, cols: usize, rows: usize, cell_mm: f64) -> MapFile {
    let (cols, rows) = (cols.max(1), rows.max(1));
    let cell = if cell_mm.is_finite() && cell_mm > 0.0 {
        cell_mm
    } else {
        DEFAULT_CELL_MM
    };
    // east[c + r * cols]: wall on the east side of cell (c, r); north likewise.
    let mut east = vec![true; cols * rows];
    let mut north = vec![true; cols * rows];
    let mut visited = vec![false; cols * rows];
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut stack = vec![(0usize, 0usize)];
    if let Some(v) = visited.first_mut() {
        *v = true;
    }
    while let Some(&(c, r)) = stack.last() {
        let mut options = [(0usize, 0usize, 0u8); 4];
        let mut n = 0;
        let neighbours = [
            (c + 1 < cols).then(|| (c + 1, r, 0u8)),
            (c > 0).then(|| (c.wrapping_sub(1), r, 1u8)),
            (r + 1 < rows).then(|| (c, r + 1, 2u8)),
            (r > 0).then(|| (c, r.wrapping_sub(1), 3u8)),
        ];
        for (nc, nr, dir) in neighbours.into_iter().flatten() {
            if !visited.get(nc + nr * cols).copied().unwrap_or(true) {
                if let Some(slot) = options.get_mut(n) {
                    *slot = (nc, nr, dir);
                    n += 1;
                }
            }
        }
        if n == 0 {
            stack.pop();
            continue;
        }
        let Some(&(nc, nr, dir)) = options.get(rng.random_range(0..n)) else {
            break;
        };
        let wall = match dir {
            0 => east.get_mut(c + r * cols),
            1 => east.get_mut(nc + nr * cols),
            2 => north.get_mut(c + r * cols),
            _ => north.get_mut(nc + nr * cols),
        };
        if let Some(w) = wall {
            *w = false;
        }
        if let Some(v) = visited.get_mut(nc + nr * cols) {
            *v = true;
        }
        stack.push((nc, nr));
    }
    let p = |c: usize, r: usize| Point2::new(c as f64 * cell, r as f64 * cell);
    let mut lines = Vec::new();
    for c in 0..cols {
        lines.push(MapLine {
            a: p(c, 0),
            b: p(c + 1, 0),
        });
    }
    for r in 0..rows {
        lines.push(MapLine {
            a: p(0, r),
            b: p(0, r + 1),
        });
    }
    for r in 0..rows {
        for c in 0..cols {
            if east.get(c + r * cols).copied().unwrap_or(false) {
                lines.push(MapLine {
                    a: p(c + 1, r),
                    b: p(c + 1, r + 1),
                });
            }
            if north.get(c + r * cols).copied().unwrap_or(false) {
                lines.push(MapLine {
                    a: p(c, r + 1),
                    b: p(c + 1, r + 1),
                });
            }
        }
    }
    MapFile {
        resolution_mm: Some(0.0),
        lines,
        cairns: vec![Cairn {
            kind: "RobotHome".to_owned(),
            x_mm: cell / 2.0,
            y_mm: cell / 2.0,
            theta_deg: 0.0,
            internal_name: String::new(),
            icon: "ICON".to_owned(),
            label: "Home".to_owned(),
            data: Vec::new(),
        }],
        ..MapFile::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maze_is_deterministic_and_large() {
        let a = maze(7, 100, 100, 1500.0);
        assert_eq!(a.lines.len(), 100 * 100 + 100 + 100 + 1);
        assert_eq!(a, maze(7, 100, 100, 1500.0));
        assert_ne!(a.lines, maze(8, 100, 100, 1500.0).lines);
    }

    #[test]
    fn degenerate_arguments_still_give_a_closed_cell() {
        let m = maze(0, 0, 0, f64::NAN);
        assert_eq!(m.lines.len(), 4);
    }
}
