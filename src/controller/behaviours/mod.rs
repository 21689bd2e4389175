//! The behaviours: ARIA's stock stall recovery and bumpers, and the thesis's five
//! wall-following actions, one file each. Each is a plain struct: its parameters, its
//! memory, and [`Behaviour::fire`], a function of the [`Perception`], the desired already
//! accumulated from higher priorities, and the time.

pub mod avoid_front;
pub mod avoid_side;
pub mod bumpers;
pub mod find_wall;
pub mod follow;
pub mod leave_island;
pub mod parallel;
pub mod stall_recover;
pub mod turn_corner;

use p3d_protocol::units::fix_angle_deg;

use super::desired::Desired;
use super::perception::Perception;

/// One behaviour: ARIA's `ArAction`.
pub trait Behaviour: Send + std::fmt::Debug {
    /// The name in traces and parameter files.
    fn name(&self) -> &'static str;

    /// What it wants this cycle. `current` is what the higher priorities asked (their merged
    /// total); `now` is the SIP time in seconds. Return an empty [`Desired`] to stay out.
    fn fire(&mut self, input: &Perception, current: &Desired, now: f64) -> Desired;

    /// The state of a behaviour with memory, for the trace ("turning", "search", …).
    fn phase(&self) -> Option<&'static str> {
        None
    }
}

/// A wall seen by a front/rear pair of side transducers (7 and 8 on the right of a
/// P3-DX), from the world points of their last echoes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallEstimate {
    /// Direction along the wall from the rear echo to the front one, global degrees.
    pub dir_deg: f64,
    /// Perpendicular distance from the robot centre to the wall line, mm.
    pub centre_mm: f64,
    /// Robot heading minus wall direction, degrees: + = pointing away from a right wall.
    pub yaw_deg: f64,
    /// The two echoes the line goes through, global mm.
    pub front: (f64, f64),
    /// The rear echo (see `front`), global mm.
    pub rear: (f64, f64),
}

/// How far `q` lies along the line from `origin` in direction `dir_deg` (global mm, degrees).
pub fn along(origin: (f64, f64), dir_deg: f64, q: (f64, f64)) -> f64 {
    let (s, c) = dir_deg.to_radians().sin_cos();
    (q.0 - origin.0) * c + (q.1 - origin.1) * s
}

/// The wall on the right through the echoes of `front` and `rear` (each at most
/// `max_age_s` old); `None` when either is missing, the two are too close together to give
/// a direction, or the line does not pass on the robot's right.
///
/// The points are where the client places each echo: on the transducer axis at the measured
/// range, with the pose at the time of the reading. For a one-ray sonar they lie on the wall;
/// for a 30° cone the range is to the nearest point in the cone, so they sit on the axis at
/// the perpendicular distance, and the line through them still has the wall's direction to
/// within `atan(sin ψ) ≈ ψ` and its distance.
pub fn right_wall(p: &Perception, front: u8, rear: u8, max_age_s: f64) -> Option<WallEstimate> {
    let (fx, fy) = p.sonar_point(front, max_age_s)?;
    let (rx, ry) = p.sonar_point(rear, max_age_s)?;
    let (vx, vy) = (fx - rx, fy - ry);
    let len = vx.hypot(vy);
    if len < 50.0 {
        return None;
    }
    // Signed distance of the centre from the line: positive when the robot is on its left.
    let (cx, cy) = (p.pose.x_mm - rx, p.pose.y_mm - ry);
    let side = (vx * cy - vy * cx) / len;
    if side <= 0.0 {
        return None;
    }
    let dir = vy.atan2(vx).to_degrees();
    Some(WallEstimate {
        dir_deg: dir,
        centre_mm: side,
        yaw_deg: fix_angle_deg(p.pose.th_deg - dir),
        front: (fx, fy),
        rear: (rx, ry),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::perception::Scripted;

    #[test]
    fn a_wall_parallel_on_the_right() {
        // Facing +x, 400 mm readings from transducers at y = −136: the wall is 536 mm away.
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .sonar(7, 400.0)
            .sonar(8, 400.0)
            .build();
        let w = right_wall(&p, 7, 8, 1.0).unwrap();
        assert!((w.centre_mm - 536.0).abs() < 1e-9);
        assert!(w.dir_deg.abs() < 1e-9 && w.yaw_deg.abs() < 1e-9);
    }

    #[test]
    fn a_ray_sonar_at_an_angle_gives_the_wall_direction() {
        // A wall along y = −600; robot at the origin heading +10° (away from it). A one-ray
        // transducer at (x, −136) in the robot frame, pointing −90°, reads the distance along
        // its axis to the wall.
        let th: f64 = 10.0;
        let (s, c) = th.to_radians().sin_cos();
        let range = |x: f64| {
            let ty = x * s + (-136.0) * c; // transducer y in the world
            (ty + 600.0) / c
        };
        let p = Scripted::at(0.0, 0.0, th, 0.0)
            .sonar(7, range(69.0))
            .sonar(8, range(-157.0))
            .build();
        let w = right_wall(&p, 7, 8, 1.0).unwrap();
        assert!((w.centre_mm - 600.0).abs() < 1e-6, "{w:?}");
        assert!((w.yaw_deg - 10.0).abs() < 1e-6, "{w:?}");
    }

    #[test]
    fn missing_or_stale_echoes_give_nothing() {
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0).sonar(7, 400.0).build();
        assert!(right_wall(&p, 7, 8, 1.0).is_none());
        let mut p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .sonar(7, 400.0)
            .sonar(8, 400.0)
            .build();
        p.t_s = 2.0;
        assert!(right_wall(&p, 7, 8, 1.0).is_none());
    }
}
