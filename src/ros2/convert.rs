//! A robot's state as RosAria's messages (sans-IO): units at the edge (mm -> m, degrees ->
//! radians), frame names as RosAria and REP-105 use them.

use p3d_protocol::params::SonarUnit;

use super::msgs::{
    BumperState, Header, Odometry, PointCloud, Pose, Quaternion, TfMessage, Time, TransformStamped,
    Twist, Vector3,
};
use crate::client::RobotState;

/// The frame ids of one robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frames {
    /// Odometry frame (`odom`).
    pub odom: String,
    /// Robot frame (`base_link`).
    pub base_link: String,
    /// Frame of the sonar clouds (`sonar_frame`, at `base_link`).
    pub sonar: String,
    /// Frame of the bumper state (`bumpers_frame`).
    pub bumpers: String,
}

impl Frames {
    /// RosAria's names, each prefixed with `prefix/` when a prefix is given (RosAria's
    /// `tf_prefix`; several robots on one `/tf` need one each).
    pub fn with_prefix(prefix: &str) -> Self {
        let p = prefix.trim_matches('/');
        let name = |n: &str| {
            if p.is_empty() {
                n.to_owned()
            } else {
                format!("{p}/{n}")
            }
        };
        Self {
            odom: name("odom"),
            base_link: name("base_link"),
            sonar: name("sonar_frame"),
            bumpers: name("bumpers_frame"),
        }
    }

    /// p3d's rule: RosAria's own namespace keeps RosAria's bare names; any other namespace
    /// (`robot1`, `fleet/robot1`) prefixes the frames with it, so that robots sharing `/tf`
    /// do not collide.
    pub fn for_namespace(ns: &str) -> Self {
        if ns.trim_matches('/') == "RosAria" {
            Self::with_prefix("")
        } else {
            Self::with_prefix(ns)
        }
    }
}

fn header(stamp: Time, frame: &str) -> Header {
    Header {
        stamp,
        frame_id: frame.to_owned(),
    }
}

/// The robot's planar pose in the odometry frame, m and radians.
pub fn pose(s: &RobotState) -> Pose {
    Pose::planar(
        s.pose.x_mm / 1000.0,
        s.pose.y_mm / 1000.0,
        s.pose.th_deg.to_radians(),
    )
}

/// `pose`: RosAria's odometry (pose in `odom`, velocities in `base_link`).
pub fn odometry(s: &RobotState, f: &Frames, stamp: Time) -> Odometry {
    Odometry {
        header: header(stamp, &f.odom),
        child_frame_id: f.base_link.clone(),
        pose: pose(s),
        twist: Twist {
            linear: Vector3 {
                x: s.vel_mm_s / 1000.0,
                y: s.lat_vel_mm_s / 1000.0,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: s.rot_vel_deg_s.to_radians(),
            },
        },
    }
}

/// `/tf`: odom -> base_link, and base_link -> sonar_frame (identity: RosAria's sonar points
/// are in the robot's frame; naming it lets rviz2 draw them without a static transform).
pub fn tf(s: &RobotState, f: &Frames, stamp: Time) -> TfMessage {
    let p = pose(s);
    TfMessage {
        transforms: vec![
            TransformStamped {
                header: header(stamp, &f.odom),
                child_frame_id: f.base_link.clone(),
                translation: p.position,
                rotation: p.orientation,
            },
            TransformStamped {
                header: header(stamp, &f.base_link),
                child_frame_id: f.sonar.clone(),
                translation: Vector3::default(),
                rotation: Quaternion::default(),
            },
        ],
    }
}

/// Every transducer's latest echo as a point in the robot's frame, m (as ARIA's
/// `ArSensorReading::getLocalX/Y`, which RosAria publishes): the transducer's position plus
/// the range along its axis. Transducers with no reading yet, or unknown to the
/// parameters, are left out.
pub fn sonar_points(s: &RobotState, units: &[SonarUnit]) -> Vec<[f32; 3]> {
    s.sonar
        .iter()
        .filter_map(|r| {
            let range = r.range_mm?;
            let u = units.iter().find(|u| u.number == r.number)?;
            let (sin, cos) = u.heading_deg.to_radians().sin_cos();
            let x = (u.x_mm + range * cos) / 1000.0;
            let y = (u.y_mm + range * sin) / 1000.0;
            Some([x as f32, y as f32, 0.0])
        })
        .collect()
}

/// `sonar`.
pub fn sonar(s: &RobotState, units: &[SonarUnit], f: &Frames, stamp: Time) -> PointCloud {
    PointCloud {
        header: header(stamp, &f.sonar),
        points: sonar_points(s, units),
    }
}

/// `bumper_state`: one bool per segment the robot has (bit i = segment i).
pub fn bumpers(s: &RobotState, f: &Frames, stamp: Time) -> BumperState {
    let bits = |mask: u8, n: u8| (0..n.min(8)).map(|i| mask & (1 << i) != 0).collect();
    BumperState {
        header: header(stamp, &f.bumpers),
        front_bumpers: bits(s.bumpers.front, s.bumpers.front_segments),
        rear_bumpers: bits(s.bumpers.rear, s.bumpers.rear_segments),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::client::config::SonarConfig;
    use crate::client::state::SonarState;

    #[test]
    fn state_to_messages() {
        let mut s = RobotState::new(&SonarConfig::default());
        s.pose.x_mm = 1500.0;
        s.pose.y_mm = -250.0;
        s.pose.th_deg = 90.0;
        s.vel_mm_s = 300.0;
        s.rot_vel_deg_s = -45.0;
        s.bumpers.front = 0b00101;
        s.bumpers.front_segments = 5;
        s.bumpers.rear_segments = 5;
        s.sonar.clear();
        s.sonar.push(SonarState {
            number: 0,
            range_mm: Some(1000.0),
            ..Default::default()
        });
        s.sonar.push(SonarState {
            number: 1,
            range_mm: None,
            ..Default::default()
        });
        let f = Frames::for_namespace("RosAria");
        let t = Time { sec: 1, nanosec: 2 };
        let o = odometry(&s, &f, t);
        assert_eq!(
            (o.header.frame_id.as_str(), o.child_frame_id.as_str()),
            ("odom", "base_link")
        );
        assert_eq!(o.pose.position.x, 1.5);
        assert_eq!(o.pose.position.y, -0.25);
        assert!((o.pose.orientation.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(o.twist.linear.x, 0.3);
        assert!((o.twist.angular.z + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        let tf = tf(&s, &f, t);
        assert_eq!(tf.transforms[0].translation.x, 1.5);
        let units = [SonarUnit {
            number: 0,
            x_mm: 69.0,
            y_mm: 136.0,
            heading_deg: 90.0,
        }];
        let p = sonar_points(&s, &units);
        assert_eq!(p.len(), 1);
        assert!(
            (p[0][0] - 0.069).abs() < 1e-6 && (p[0][1] - 1.136).abs() < 1e-6,
            "{p:?}"
        );
        let b = bumpers(&s, &f, t);
        assert_eq!(b.front_bumpers, [true, false, true, false, false]);
        assert_eq!(b.rear_bumpers, [false; 5]);
        let g = Frames::for_namespace("/fleet/robot2");
        assert_eq!(g.odom, "fleet/robot2/odom");
        assert_eq!(g.base_link, "fleet/robot2/base_link");
    }
}
