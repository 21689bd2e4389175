//! Helpers shared by the unit tests.

use std::path::PathBuf;

use super::grid::{CellIndex, CellRect, GridGeometry, OccupancyGrid};
use super::update::OccupancyMap;

/// A hand-made map: each written cell's value is its occupancy.
pub(super) struct FixedMap(pub OccupancyGrid<f32>);

impl OccupancyMap for FixedMap {
    fn geometry(&self) -> GridGeometry {
        *self.0.geometry()
    }

    fn occupancy(&self, c: CellIndex) -> Option<f32> {
        self.0.known(c)
    }

    fn known_bounds(&self) -> Option<CellRect> {
        self.0.known_bounds()
    }

    fn known_occupancy(&self) -> Box<dyn Iterator<Item = (CellIndex, f32)> + '_> {
        Box::new(self.0.known_cells())
    }
}

/// A fresh directory under the system temp dir, removed on drop.
pub(super) struct TempDir(pub PathBuf);

impl TempDir {
    pub(super) fn new(tag: &str) -> Self {
        static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("p3d-mapping-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
