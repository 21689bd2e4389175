//! The simulator's world as an `OccupancyGrid` (sans-IO): what `p3d sim --ros2` publishes
//! on each robot's `map` (the map a perfect mapper would make), in that robot's odometry
//! frame so that rviz2 draws it under the robot without another transform.

use nalgebra::{Isometry2, Point2};
use p3d_sim::world::World;

use super::msgs::{Header, OccupancyGrid, Pose, Time};

/// Cells beyond which no grid is made (a world 200 m across at 5 cm).
pub const MAX_CELLS: u64 = 16_000_000;

/// The world's walls rasterised at `resolution_m`: 100 on a wall, 0 elsewhere in the
/// world's bounds. `home` is where the robot's odometry started (its `odom` origin) in
/// world coordinates, mm and radians; `frame` is that odometry frame's name. `None` for an
/// empty world or one too large for [`MAX_CELLS`].
pub fn world_grid(
    world: &World,
    home: &Isometry2<f64>,
    resolution_m: f64,
    frame: &str,
) -> Option<OccupancyGrid> {
    let segs = world.segments();
    if segs.is_empty() || resolution_m.is_nan() || resolution_m <= 0.0 {
        return None;
    }
    let b = world.bounds();
    let res = resolution_m * 1000.0;
    let min = Point2::new(b.min.x - res, b.min.y - res);
    let w = (((b.max.x - min.x) / res).ceil() as u64).saturating_add(2);
    let h = (((b.max.y - min.y) / res).ceil() as u64).saturating_add(2);
    if w.saturating_mul(h) > MAX_CELLS {
        return None;
    }
    let (wu, hu) = (w as usize, h as usize);
    let mut data = vec![0i8; wu * hu];
    for s in segs {
        let len = (s.b - s.a).norm();
        let steps = ((len / (res / 2.0)).ceil() as usize).max(1);
        for i in 0..=steps {
            let p = s.a + (s.b - s.a) * (i as f64 / steps as f64);
            let ix = ((p.x - min.x) / res).floor();
            let iy = ((p.y - min.y) / res).floor();
            if ix >= 0.0 && iy >= 0.0 && (ix as usize) < wu && (iy as usize) < hu {
                if let Some(c) = data.get_mut(iy as usize * wu + ix as usize) {
                    *c = 100;
                }
            }
        }
    }
    // The grid's corner in the odometry frame: home⁻¹ · corner.
    let corner = home.inverse() * Isometry2::new(min.coords, 0.0);
    let now = Time::now();
    Some(OccupancyGrid {
        header: Header {
            stamp: now,
            frame_id: frame.to_owned(),
        },
        map_load_time: now,
        resolution: resolution_m as f32,
        width: w as u32,
        height: h as u32,
        origin: Pose::planar(
            corner.translation.x / 1000.0,
            corner.translation.y / 1000.0,
            corner.rotation.angle(),
        ),
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use p3d_sim::world::{Segment, Surface};

    #[test]
    fn a_wall_is_occupied_where_it_is() {
        // One wall from (0, 1000) to (2000, 1000) mm; the robot started at (500, 0) facing +y.
        let world = World::from_segments(
            vec![Segment {
                a: Point2::new(0.0, 1000.0),
                b: Point2::new(2000.0, 1000.0),
                surface: Surface::Smooth,
            }],
            Isometry2::identity(),
        );
        let home = Isometry2::new(Vector2::new(500.0, 0.0), std::f64::consts::FRAC_PI_2);
        let g = world_grid(&world, &home, 0.1, "odom").unwrap();
        assert_eq!(g.header.frame_id, "odom");
        let occupied: Vec<(u32, u32)> = (0..g.height)
            .flat_map(|y| (0..g.width).map(move |x| (x, y)))
            .filter(|(x, y)| g.data[(y * g.width + x) as usize] == 100)
            .collect();
        assert!(occupied.len() >= 20, "{}", occupied.len());
        // Every occupied cell's centre, taken to the odometry frame, is 1 m ahead of the
        // robot's start (odom x = world y), across odom y = 0.5 .. -1.5 m.
        let yaw = g.origin.orientation.yaw();
        for (x, y) in occupied {
            let (cx, cy) = ((x as f64 + 0.5) * 0.1, (y as f64 + 0.5) * 0.1);
            let ox = g.origin.position.x + cx * yaw.cos() - cy * yaw.sin();
            let oy = g.origin.position.y + cx * yaw.sin() + cy * yaw.cos();
            assert!((ox - 1.0).abs() < 0.11, "{ox}");
            assert!((-1.56..=0.56).contains(&oy), "{oy}");
        }
        assert!(world_grid(&World::empty(), &home, 0.1, "odom").is_none());
    }
}
