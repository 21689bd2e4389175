//! What behaviours see: a snapshot of the robot built from a [`RobotState`], or scripted by
//! a test.
//!
//! Behaviours are pure functions of a [`Perception`], their own memory and the time, so they
//! can be tested from recorded or scripted states without any I/O. The range queries are
//! ARIA's: [`Perception::polar`] is `currentReadingPolar` on the current sonar buffer
//! (protocol.md §6.1), measured from the robot centre; [`Perception::polar_body`] subtracts
//! the robot radius as the thesis does ("distance from the body"); [`Perception::sonar`] is
//! `getSonarRange(i)`, the raw range from the transducer.

use arrayvec::ArrayVec;
use p3d_protocol::odometry::PoseMm;
use p3d_protocol::params::RobotParams;

use super::memory::{Body, RecentEcho};
use crate::client::sonar::{Closest, RangeBuffer, RangePoint};
use crate::client::state::{Bumpers, SonarState, MAX_SONAR};
use crate::client::RobotState;

/// ARIA's `ArSonarDevice` maximum range, mm: what a query returns when nothing qualifies and
/// what a transducer without a reading counts as.
pub const SONAR_MAX_MM: f64 = 5000.0;

/// The robot as the behaviours see it in one cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct Perception {
    /// Time of the SIP, seconds since the session started.
    pub t_s: f64,
    /// Number of the SIP in the session.
    pub sip: u64,
    /// Global (odometric) pose, mm, mm, degrees.
    pub pose: PoseMm,
    /// Raw odometric heading, degrees (HEAD is sent in this frame).
    pub encoder_th_deg: f64,
    /// Translational velocity, mm/s.
    pub vel_mm_s: f64,
    /// Rotational velocity, deg/s.
    pub rot_vel_deg_s: f64,
    /// ARIA's robot radius, mm (250 for the P3-DX).
    pub radius_mm: f64,
    /// Per transducer: last range, when, world point.
    pub sonar: ArrayVec<SonarState, MAX_SONAR>,
    /// ARIA's current sonar buffer.
    pub current: RangeBuffer,
    /// Left wheel stalled.
    pub stall_left: bool,
    /// Right wheel stalled.
    pub stall_right: bool,
    /// Bump rings (pressed bits only where the ring counts).
    pub bumpers: Bumpers,
    /// Motors enabled.
    pub motors_enabled: bool,
    /// The body outline.
    pub body: Body,
    /// Remembered echoes and bumper contacts in the robot frame (filled by the controller
    /// from its echo memory; see [`crate::controller::memory`]).
    pub recent: Vec<RecentEcho>,
}

impl Perception {
    /// The snapshot of a client state; `radius_mm` is the parameter file's RobotRadius.
    pub fn from_state(st: &RobotState, radius_mm: f64) -> Self {
        Self {
            t_s: st.t_s,
            sip: st.link.sips,
            pose: st.pose,
            encoder_th_deg: st.encoder_pose.th_deg,
            vel_mm_s: st.vel_mm_s,
            rot_vel_deg_s: st.rot_vel_deg_s,
            radius_mm,
            sonar: st.sonar.clone(),
            current: st.current.clone(),
            stall_left: st.stall_left,
            stall_right: st.stall_right,
            bumpers: st.bumpers,
            motors_enabled: st.motors_enabled,
            body: Body::default(),
            recent: Vec::new(),
        }
    }

    /// The same with the robot's body outline.
    pub fn with_body(mut self, body: Body) -> Self {
        self.body = body;
        self
    }

    /// How far the nearest remembered echo (at most `max_age_s` old) in the path ahead is
    /// from the front edge, mm: the path is the body's width plus `margin_mm` either side.
    pub fn path_clearance(&self, max_age_s: f64, margin_mm: f64) -> f64 {
        let b = &self.body;
        let half = b.half_width_mm + margin_mm;
        self.recent
            .iter()
            .filter(|e| e.age_s <= max_age_s && e.x_mm > 0.0 && e.y_mm.abs() <= half)
            .map(|e| e.x_mm - b.front_mm)
            .fold(f64::INFINITY, f64::min)
    }

    /// ARIA `currentReadingPolar(start, end)`: distance from the robot centre, mm.
    pub fn polar(&self, start_deg: f64, end_deg: f64) -> Closest {
        self.current.closest_polar(&self.pose, start_deg, end_deg)
    }

    /// `currentReadingPolar(start, end) - getRobotRadius()`: the thesis's distance from the
    /// body, mm.
    pub fn polar_body(&self, start_deg: f64, end_deg: f64) -> f64 {
        self.polar(start_deg, end_deg).range_mm - self.radius_mm
    }

    /// [`Perception::polar_body`] over a `[start, end]` sector.
    pub fn sector_body(&self, s: [f64; 2]) -> f64 {
        self.polar_body(s[0], s[1])
    }

    /// `getSonarRange(n)`: the last range of transducer `n` from the transducer, mm, or the
    /// maximum range before its first reading.
    pub fn sonar(&self, n: u8) -> f64 {
        self.sonar_state(n)
            .and_then(|s| s.range_mm)
            .unwrap_or(SONAR_MAX_MM)
    }

    /// Transducer `n`'s state.
    pub fn sonar_state(&self, n: u8) -> Option<&SonarState> {
        self.sonar.iter().find(|s| s.number == n)
    }

    /// The world point of transducer `n`'s last reading, if it is at most `max_age_s` old
    /// and an echo (a maximum-range reading means nothing was heard: its "point" is only
    /// where the beam gave up).
    pub fn sonar_point(&self, n: u8, max_age_s: f64) -> Option<(f64, f64)> {
        let s = self.sonar_state(n)?;
        if self.t_s - s.t_s > max_age_s || s.range_mm.is_none_or(|r| r >= SONAR_MAX_MM) {
            return None;
        }
        s.world_mm
    }

    /// Either wheel stalled.
    pub fn stalled(&self) -> bool {
        self.stall_left || self.stall_right
    }
}

/// Builds [`Perception`]s for tests and offline analysis: a P3-DX (ARIA geometry,
/// protocol.md §5.2) at a pose, with readings placed where its transducers would put them.
#[derive(Debug, Clone)]
pub struct Scripted {
    p: Perception,
    params: RobotParams,
}

impl Scripted {
    /// A still robot at `pose` (mm, mm, deg) at time `t_s`, no readings, motors on.
    pub fn at(x_mm: f64, y_mm: f64, th_deg: f64, t_s: f64) -> Self {
        let params = RobotParams::p3dx();
        let sonar = params
            .sonar
            .iter()
            .take(MAX_SONAR)
            .map(|u| SonarState {
                number: u.number,
                ..SonarState::default()
            })
            .collect();
        Self {
            p: Perception {
                t_s,
                sip: 1,
                pose: PoseMm::new(x_mm, y_mm, th_deg),
                encoder_th_deg: th_deg,
                vel_mm_s: 0.0,
                rot_vel_deg_s: 0.0,
                radius_mm: params.robot_radius,
                sonar,
                current: RangeBuffer::new(24, 5.0, SONAR_MAX_MM),
                stall_left: false,
                stall_right: false,
                bumpers: Bumpers {
                    front_segments: 5,
                    rear_segments: 5,
                    ..Bumpers::default()
                },
                motors_enabled: true,
                body: Body::from_params(&params),
                recent: Vec::new(),
            },
            params,
        }
    }

    /// A remembered echo at (x, y) in the robot frame (mm, x ahead, y left), found now.
    pub fn recent(mut self, x_mm: f64, y_mm: f64) -> Self {
        self.p.recent.push(RecentEcho {
            x_mm,
            y_mm,
            age_s: 0.0,
            contact: false,
        });
        self
    }

    /// Transducer `n` read `range_mm` (from the transducer, along its axis) now; the point
    /// goes into the current buffer when within range, as the client does.
    pub fn sonar(mut self, n: u8, range_mm: f64) -> Self {
        let Some(u) = self.params.sonar_unit(n).cloned() else {
            return self;
        };
        let (sin_a, cos_a) = u.heading_deg.to_radians().sin_cos();
        let lx = u.x_mm + range_mm * cos_a;
        let ly = u.y_mm + range_mm * sin_a;
        let (x, y) = self.to_world(lx, ly);
        let t_s = self.p.t_s;
        if let Some(s) = self.p.sonar.iter_mut().find(|s| s.number == n) {
            *s = SonarState {
                number: n,
                range_mm: Some(range_mm),
                t_s,
                world_mm: Some((x, y)),
                fresh: true,
            };
        }
        if lx.hypot(ly) < SONAR_MAX_MM {
            self.p.current.push(RangePoint {
                x_mm: x,
                y_mm: y,
                t_s,
            });
        }
        self
    }

    /// A point in the current buffer at `bearing_deg` (robot frame) and `range_mm` from the
    /// centre, as any transducer might have put it there.
    pub fn point(mut self, bearing_deg: f64, range_mm: f64) -> Self {
        let (s, c) = bearing_deg.to_radians().sin_cos();
        let (x, y) = self.to_world(range_mm * c, range_mm * s);
        self.p.current.push(RangePoint {
            x_mm: x,
            y_mm: y,
            t_s: self.p.t_s,
        });
        self
    }

    /// Velocities, mm/s and deg/s.
    pub fn moving(mut self, vel_mm_s: f64, rot_vel_deg_s: f64) -> Self {
        self.p.vel_mm_s = vel_mm_s;
        self.p.rot_vel_deg_s = rot_vel_deg_s;
        self
    }

    /// Stall flags.
    pub fn stalled(mut self, left: bool, right: bool) -> Self {
        self.p.stall_left = left;
        self.p.stall_right = right;
        self
    }

    /// Pressed bumper segments (bit i = segment i) of the five-segment rings.
    pub fn bumped(mut self, front: u8, rear: u8) -> Self {
        self.p.bumpers.front = front;
        self.p.bumpers.rear = rear;
        self
    }

    /// The raw odometric heading differs from the global one (after a `moveTo`).
    pub fn encoder_heading(mut self, th_deg: f64) -> Self {
        self.p.encoder_th_deg = th_deg;
        self
    }

    /// The perception.
    pub fn build(self) -> Perception {
        self.p
    }

    fn to_world(&self, lx: f64, ly: f64) -> (f64, f64) {
        let pose = self.p.pose;
        let (s, c) = pose.th_deg.to_radians().sin_cos();
        (pose.x_mm + lx * c - ly * s, pose.y_mm + lx * s + ly * c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripted_readings_land_where_the_client_puts_them() {
        // Facing +y; sonar 7 (69, −136, −90°) reads 400: the point is 536 mm to the right
        // (+x) and 69 mm ahead.
        let p = Scripted::at(1000.0, 0.0, 90.0, 3.0).sonar(7, 400.0).build();
        let (x, y) = p.sonar_point(7, 1.0).unwrap();
        assert!(
            (x - 1536.0).abs() < 1e-9 && (y - 69.0).abs() < 1e-9,
            "{x} {y}"
        );
        assert_eq!(p.sonar(7), 400.0);
        assert_eq!(p.sonar(8), SONAR_MAX_MM, "no reading yet");
        let c = p.polar(-100.0, -80.0);
        assert!((c.range_mm - 69f64.hypot(536.0)).abs() < 1e-9);
        assert!((p.polar_body(-100.0, -80.0) - (c.range_mm - 250.0)).abs() < 1e-9);
        // Nothing on the left: the maximum range.
        assert_eq!(p.polar(80.0, 100.0).range_mm, SONAR_MAX_MM);
        // Too old for a 1 s window at t = 5.
        let mut q = p.clone();
        q.t_s = 5.0;
        assert_eq!(q.sonar_point(7, 1.0), None);
        // No echo: no point.
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .sonar(7, SONAR_MAX_MM)
            .build();
        assert_eq!(p.sonar_point(7, 1.0), None);
    }

    #[test]
    fn scripted_points_are_at_their_bearing() {
        let p = Scripted::at(0.0, 0.0, 45.0, 0.0)
            .point(-30.0, 800.0)
            .build();
        let c = p.polar(-31.0, -29.0);
        assert!((c.range_mm - 800.0).abs() < 1e-9);
        assert!((c.angle_deg.unwrap() + 30.0).abs() < 1e-9);
    }
}
