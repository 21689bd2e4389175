//! A p3d occupancy map as `nav_msgs/msg/OccupancyGrid` (sans-IO): the known cells' bounding
//! box, row 0 at the bottom (ROS's order, the origin at the lower-left corner), occupancy
//! probability as 0..=100, unknown -1.

use super::msgs::{Header, OccupancyGrid, Pose, Time};
use crate::mapping::update::OccupancyMap;

/// Cells beyond which no grid is made.
pub const MAX_CELLS: u64 = 16_000_000;

/// The grid of `map` in `frame` (the frame the map was built in: the robot's odometry
/// frame for p3d's live mapper). `None` while nothing is known or when too large.
pub fn occupancy_grid<M: OccupancyMap + ?Sized>(map: &M, frame: &str) -> Option<OccupancyGrid> {
    let rect = map.known_bounds()?;
    let (w, h) = (rect.width(), rect.height());
    if w == 0 || h == 0 || w.saturating_mul(h) > MAX_CELLS {
        return None;
    }
    let (wu, hu) = (usize::try_from(w).ok()?, usize::try_from(h).ok()?);
    let mut data = vec![-1i8; wu * hu];
    for (c, p) in map.known_occupancy() {
        if !rect.contains(c) {
            continue;
        }
        let col = (c.x - rect.min.x) as usize;
        let row = (c.y - rect.min.y) as usize;
        if let Some(v) = data.get_mut(row * wu + col) {
            *v = (p.clamp(0.0, 1.0) * 100.0).round() as i8;
        }
    }
    let geom = map.geometry();
    let corner = geom.cell_corner(rect.min);
    let now = Time::now();
    Some(OccupancyGrid {
        header: Header {
            stamp: now,
            frame_id: frame.to_owned(),
        },
        map_load_time: now,
        resolution: (geom.resolution_mm() / 1000.0) as f32,
        width: u32::try_from(w).ok()?,
        height: u32::try_from(h).ok()?,
        origin: Pose::planar(corner.x / 1000.0, corner.y / 1000.0, 0.0),
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::grid::{CellIndex, GridGeometry, OccupancyGrid as Grid};
    use crate::mapping::update::OccupancyMap;

    struct Cells(Grid<f32>);

    impl OccupancyMap for Cells {
        fn geometry(&self) -> GridGeometry {
            *self.0.geometry()
        }
        fn occupancy(&self, c: CellIndex) -> Option<f32> {
            self.0.known(c)
        }
        fn known_bounds(&self) -> Option<crate::mapping::CellRect> {
            self.0.known_bounds()
        }
        fn known_occupancy(&self) -> Box<dyn Iterator<Item = (CellIndex, f32)> + '_> {
            Box::new(self.0.known_cells())
        }
    }

    #[test]
    fn known_cells_bottom_row_first() {
        let geom = GridGeometry::with_resolution(50.0).unwrap();
        let mut g = Grid::new(geom, -1.0);
        g.set(CellIndex::new(-2, 3), 1.0);
        g.set(CellIndex::new(0, 4), 0.0);
        g.set(CellIndex::new(-1, 4), 0.5);
        let m = Cells(g);
        assert!(occupancy_grid(&Cells(Grid::new(geom, -1.0)), "odom").is_none());
        let o = occupancy_grid(&m, "odom").unwrap();
        assert_eq!((o.width, o.height), (3, 2));
        assert_eq!(o.resolution, 0.05);
        // Row 0 is y = 3 (the bottom), row 1 y = 4.
        assert_eq!(o.data, [100, -1, -1, -1, 50, 0]);
        let corner = geom.cell_corner(CellIndex::new(-2, 3));
        assert!((o.origin.position.x - corner.x / 1000.0).abs() < 1e-12);
        assert!((o.origin.position.y - corner.y / 1000.0).abs() < 1e-12);
    }
}
