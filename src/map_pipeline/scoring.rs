//! Scoring a built map against a simulator world: the world's walls brought into the map's
//! (odometric) frame with the robot's start pose.

use nalgebra::{Isometry2, Point2, Vector2};
use p3d_sim::world::World;

use crate::mapping::score::Wall;
use crate::mapping::{score_map, MapScore, OccupancyMap, ScoreConfig};

/// The world's walls in the frame of a map whose origin is the robot's start pose `start`
/// (mm, mm, rad in world coordinates).
pub fn walls_in_map_frame(world: &World, start: &Isometry2<f64>) -> Vec<Wall> {
    let inv = start.inverse();
    world
        .segments()
        .iter()
        .map(|s| (inv * s.a, inv * s.b))
        .collect()
}

/// A start pose from x, y (mm) and θ (degrees).
pub fn pose_deg(x: f64, y: f64, th_deg: f64) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(x, y), th_deg.to_radians())
}

/// Scores `map` (map frame) against `world`, given where the map's origin is in the world.
pub fn score_against_world<M: OccupancyMap + ?Sized>(
    map: &M,
    world: &World,
    start: &Isometry2<f64>,
    trajectory: &[Point2<f64>],
) -> MapScore {
    score_map(
        map,
        &walls_in_map_frame(world, start),
        trajectory,
        &ScoreConfig::default(),
    )
}
