//! What the producers give the hub: a robot's state as the page draws it, from a client
//! [`RobotState`] (live or replayed) or from the simulator itself.

use nalgebra::{Isometry2, Point2, Vector2};
use p3d_protocol::params::RobotParams;

use super::hub::{BeamView, RobotView};
use crate::client::RobotState;
use crate::controller::perception::SONAR_MAX_MM;

/// Where the odometric frame sits in the scene's frame (the start pose in the world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    iso: Isometry2<f64>,
}

impl Frame {
    /// The odometric frame is the scene's frame.
    pub fn identity() -> Self {
        Self {
            iso: Isometry2::identity(),
        }
    }

    /// The odometric origin is at `start` in the scene.
    pub fn at(start: Isometry2<f64>) -> Self {
        Self { iso: start }
    }

    /// A pose (mm, mm, degrees) in the scene's frame.
    pub fn pose(&self, x: f64, y: f64, th_deg: f64) -> [f64; 3] {
        let p = self.iso * Point2::new(x, y);
        let th = th_deg + self.iso.rotation.angle().to_degrees();
        [p.x, p.y, p3d_protocol::units::fix_angle_deg(th)]
    }

    /// The map frame's origin in the scene: x, y, rotation degrees.
    pub fn origin(&self) -> [f64; 3] {
        let t = self.iso.translation.vector;
        [t.x, t.y, self.iso.rotation.angle().to_degrees()]
    }
}

/// The page's view of a client state. `true_frame` places SIMSTAT's true pose (world
/// coordinates) in the scene; `ray` says whether the sonar is drawn as rays.
pub fn robot_view(
    robot: u32,
    st: &RobotState,
    params: &RobotParams,
    frame: &Frame,
    true_in_scene: bool,
    ray: bool,
    behaviour: Option<String>,
) -> RobotView {
    let odo = [st.pose.x_mm, st.pose.y_mm, st.pose.th_deg];
    let (pose, true_pose) = match (&st.true_pose, true_in_scene) {
        (Some(tp), true) => {
            let t = [tp.x_mm, tp.y_mm, tp.th_deg];
            (t, Some(t))
        }
        _ => (frame.pose(odo[0], odo[1], odo[2]), None),
    };
    let robot_iso = Isometry2::new(Vector2::new(pose[0], pose[1]), pose[2].to_radians());
    let sonar = st
        .sonar
        .iter()
        .filter_map(|s| {
            let range = s.range_mm?;
            let u = params.sonar_unit(s.number)?;
            let at = robot_iso * Point2::new(u.x_mm, u.y_mm);
            Some(BeamView {
                n: s.number,
                x: at.x,
                y: at.y,
                th: p3d_protocol::units::fix_angle_deg(pose[2] + u.heading_deg),
                range: range.min(SONAR_MAX_MM),
                age: (st.t_s - s.t_s).max(0.0),
                echo: range < SONAR_MAX_MM,
            })
        })
        .collect();
    RobotView {
        robot,
        t: st.t_s,
        pose,
        odometry: odo,
        true_pose,
        vel: st.vel_mm_s,
        rot_vel: st.rot_vel_deg_s,
        battery_v: st.battery_v,
        motors: st.motors_enabled,
        stall: st.stall_left || st.stall_right,
        bumpers: [st.bumpers.front, st.bumpers.rear],
        sip_rate_hz: st.link.sip_rate_hz,
        bad_checksums: st.link.bad_checksums,
        body: [
            params.robot_length_front,
            params.robot_length_rear,
            params.robot_width / 2.0,
        ],
        sonar,
        ray,
        behaviour,
    }
}

/// A world's walls as the page draws them (mm, scene frame).
pub fn walls(world: &p3d_sim::world::World) -> Vec<[f64; 4]> {
    world
        .segments()
        .iter()
        .map(|s| [s.a.x, s.a.y, s.b.x, s.b.y])
        .collect()
}
