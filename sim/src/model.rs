//! The simulated robot's physical model: body, limits, sensors' mounting, and the values its
//! firmware reports in CONFIG.
//!
//! Geometry comes from the robot's ARIA parameter set (p3d-protocol's embedded `.p` files),
//! so the simulated sonar sit exactly where the client believes they are.

use nalgebra::Point2;
use p3d_protocol::packet::ConfigPacket;
use p3d_protocol::params::RobotParams;
use p3d_protocol::units::Conversions;

/// A robot model.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// The parameter set (subclass, conversion factors, sonar geometry).
    pub params: RobotParams,
    /// Body outline in the robot frame (x forward, y left), mm, convex, counter-clockwise.
    pub body: Vec<Point2<f64>>,
    /// Top translational speed the motors can reach, mm/s.
    pub max_vel_mm_s: f64,
    /// Top rotational speed, deg/s.
    pub max_rot_vel_deg_s: f64,
    /// Top translational (de)acceleration the firmware accepts, mm/s².
    pub max_accel_mm_s2: f64,
    /// Top rotational (de)acceleration, deg/s².
    pub max_rot_accel_deg_s2: f64,
    /// Power-on current maxima and accelerations (what CONFIG reports as "current").
    pub default_vel_mm_s: f64,
    /// Power-on maximum rotational velocity, deg/s.
    pub default_rot_vel_deg_s: f64,
    /// Power-on translational acceleration, mm/s².
    pub default_accel_mm_s2: f64,
    /// Power-on translational deceleration, mm/s².
    pub default_decel_mm_s2: f64,
    /// Power-on rotational acceleration, deg/s².
    pub default_rot_accel_deg_s2: f64,
    /// Power-on rotational deceleration, deg/s².
    pub default_rot_decel_deg_s2: f64,
    /// Sonar maximum range, mm (reported when nothing echoes).
    pub sonar_max_range_mm: f64,
    /// Laser mounting: forward offset from the centre of rotation, mm.
    pub laser_x_mm: f64,
    /// Encoder ticks per mm of wheel travel.
    pub ticks_per_mm: f64,
    /// Distance between the wheels, mm (for encoder ticks and VEL2).
    pub track_mm: f64,
    /// The rear sonar array (8-15) is fitted.
    pub rear_sonar: bool,
}

impl RobotModel {
    /// The model for a subclass ("p3dx", "p3dx-sh", "p3at", "p3at-sh"; unknown ones fall
    /// back to p3dx as the client does).
    pub fn for_subclass(subclass: &str) -> Self {
        Self::from_params(RobotParams::for_subclass(subclass))
    }

    /// A model around a parameter set.
    pub fn from_params(params: RobotParams) -> Self {
        let front = params.robot_length_front;
        let rear = -params.robot_length_rear;
        let half_w = params.robot_width / 2.0;
        // An octagon: the P3-DX body is a rectangle with cut corners. The cut follows the
        // parameter file's RobotDiagonal loosely (it is documented only as "half-height to
        // diagonal of octagon"); 60 mm matches the photos of the deck.
        let c = 60.0_f64.min(half_w / 2.0);
        let body = vec![
            Point2::new(front, -(half_w - c)),
            Point2::new(front, half_w - c),
            Point2::new(front - c, half_w),
            Point2::new(rear + c, half_w),
            Point2::new(rear, half_w - c),
            Point2::new(rear, -(half_w - c)),
            Point2::new(rear + c, -half_w),
            Point2::new(front - c, -half_w),
        ];
        let at = params.subclass.starts_with("p3at");
        RobotModel {
            body,
            // P3-DX: 1.2 m/s by the manual (the thesis robot reached 1.6); P3-AT 0.7 m/s.
            max_vel_mm_s: if at { 700.0 } else { 1500.0 },
            max_rot_vel_deg_s: if at { 140.0 } else { 300.0 },
            max_accel_mm_s2: 2000.0,
            max_rot_accel_deg_s2: 600.0,
            // What MobileSim reports as the current values, so ARIA clients set the same.
            default_vel_mm_s: if at { 700.0 } else { 1500.0 },
            default_rot_vel_deg_s: 150.0,
            default_accel_mm_s2: 300.0,
            default_decel_mm_s2: 300.0,
            default_rot_accel_deg_s2: 100.0,
            default_rot_decel_deg_s2: 100.0,
            sonar_max_range_mm: 5000.0,
            laser_x_mm: if params.subclass.ends_with("-sh") {
                21.0
            } else {
                0.0
            },
            ticks_per_mm: 128.0,
            track_mm: if at { 400.0 } else { 330.0 },
            rear_sonar: params.sonar.iter().any(|u| u.number >= 8),
            params,
        }
    }

    /// The same robot with its front sonar array only.
    pub fn without_rear_sonar(mut self) -> Self {
        self.params.sonar.retain(|u| u.number < 8);
        self.rear_sonar = false;
        self
    }

    /// Unit conversions.
    pub fn conversions(&self) -> Conversions {
        self.params.conversions()
    }

    /// The CONFIG packet this robot's firmware sends (protocol.md §4.6). `name` is the
    /// robot name; `bumpers` whether the bump rings are simulated.
    pub fn config_packet(&self, name: &str, bumpers: bool, watchdog_ms: u16) -> ConfigPacket {
        let r = |v: f64| v.round().clamp(0.0, f64::from(i16::MAX)) as i16;
        let u = |v: f64| v.round().clamp(0.0, f64::from(u16::MAX)) as u16;
        let mut c = ConfigPacket::mobilesim(&self.params.class, &self.params.subclass, name);
        c.rot_vel_top = r(self.max_rot_vel_deg_s);
        c.trans_vel_top = r(self.max_vel_mm_s);
        c.rot_acc_top = r(self.max_rot_accel_deg_s2);
        c.trans_acc_top = r(self.max_accel_mm_s2);
        c.rot_vel_max = u(self.default_rot_vel_deg_s);
        c.trans_vel_max = u(self.default_vel_mm_s);
        c.rot_accel = u(self.default_rot_accel_deg_s2);
        c.rot_decel = u(self.default_rot_decel_deg_s2);
        c.trans_accel = u(self.default_accel_mm_s2);
        c.trans_decel = u(self.default_decel_mm_s2);
        c.watchdog_ms = watchdog_ms;
        c.ticks_mm = u(self.ticks_per_mm);
        if bumpers {
            c.front_bumps = 5;
            c.rear_bumps = 5;
        }
        c.rear_sonar = u8::from(self.rear_sonar);
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p3dx_body_matches_parameters() {
        let m = RobotModel::for_subclass("p3dx");
        let xs: Vec<f64> = m.body.iter().map(|p| p.x).collect();
        let ys: Vec<f64> = m.body.iter().map(|p| p.y).collect();
        assert_eq!(xs.iter().cloned().fold(f64::MIN, f64::max), 210.0);
        assert_eq!(xs.iter().cloned().fold(f64::MAX, f64::min), -301.0);
        assert_eq!(ys.iter().cloned().fold(f64::MIN, f64::max), 212.5);
        // Every sonar transducer is inside or on the body.
        for s in &m.params.sonar {
            assert!(s.x_mm <= 210.0 && s.x_mm >= -301.0 && s.y_mm.abs() <= 212.5);
        }
        let c = m.config_packet("MobileSim", true, 2000);
        assert_eq!((c.front_bumps, c.rear_bumps, c.watchdog_ms), (5, 5, 2000));
        assert_eq!(c.serial_number, "SIM");
        assert_eq!(c.autobaud, 2);
        assert_eq!((c.front_sonar, c.rear_sonar), (1, 1));
        let f = RobotModel::for_subclass("p3dx").without_rear_sonar();
        assert_eq!(f.params.sonar.len(), 8);
        assert_eq!(f.config_packet("MobileSim", true, 2000).rear_sonar, 0);
    }
}
