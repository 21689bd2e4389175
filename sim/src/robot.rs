//! One simulated robot: true pose, motion controller, odometry with error, sensors, body
//! collision with stall and bumper bits, and the SIP it would send.
//!
//! The robot knows nothing about sockets or sessions; [`crate::session`] drives it. Every
//! random draw comes from the robot's own seeded generator, so a run is reproducible from
//! `--seed`.
//!
//! Here the robot's state and its step; how it moves (drive, collisions, odometry) is in
//! `motion`, the packets it reports in `packets`, and the sensor models in their own modules
//! ([`crate::sonar`], [`crate::laser`], [`crate::compass`]).

use std::sync::Arc;

use arrayvec::ArrayVec;
use nalgebra::{Isometry2, Point2};
use p3d_protocol::units::{fix_angle_rad, Conversions};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::compass::Compass;
use crate::drive::{Drive, Limits};
use crate::fleet::Obstacles;
use crate::laser::Laser;
use crate::model::RobotModel;
use crate::odometry_error::{OdometryError, OdometryErrorMode};
use crate::sonar::{SonarLayout, SonarModel, SonarRing};

/// How a robot is configured.
#[derive(Debug, Clone)]
pub struct RobotConfig {
    /// Physical model.
    pub model: RobotModel,
    /// Sonar model.
    pub sonar: SonarModel,
    /// Compass.
    pub compass: Compass,
    /// Odometry error.
    pub odometry_error: OdometryErrorMode,
    /// Simulate the bump rings (MobileSim does not).
    pub bumpers: bool,
    /// Motors enabled at power-on (MobileSim: yes for the first session; firmware: no).
    pub motors_at_start: bool,
    /// Battery, decivolts.
    pub battery_dv: u16,
    /// Random seed.
    pub seed: u64,
    /// MobileSim's ramp and odometry rounding.
    pub mobilesim_timing: bool,
}

/// One recorded moment of the true trajectory.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrajectoryPoint {
    /// Simulated seconds.
    pub t: f64,
    /// True x, mm.
    pub x_mm: f64,
    /// True y, mm.
    pub y_mm: f64,
    /// True heading, rad.
    pub th_rad: f64,
    /// Stalled at this moment.
    pub stalled: bool,
    /// Any bumper pressed.
    pub bumped: bool,
}

/// The odometric pose the firmware integrates: mm, mm, rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdoPose {
    /// mm
    pub x: f64,
    /// mm
    pub y: f64,
    /// rad
    pub th: f64,
}

/// The part of a robot's [`RobotConfig`] its step and its SIP read.
#[derive(Debug, Clone, Copy)]
struct HotConfig {
    /// Encoder ticks per mm and half the wheel track, mm, from the model.
    wheels: (f64, f64),
    bumpers: bool,
    mobilesim_timing: bool,
    compass: Compass,
    conv: Conversions,
}

/// A simulated robot.
#[derive(Debug, Clone)]
pub struct SimRobot {
    /// Configuration it was built with, not changed after ([`SimRobot::config`]; boxed:
    /// most of it is read only at the handshake, and a fleet's robots are stepped together,
    /// so each robot's step state is kept small).
    pub(crate) config: Box<RobotConfig>,
    /// What of `config` is read every step or every SIP, kept here (a fleet's thousand
    /// boxed configs were a cache miss per robot and step).
    hot: HotConfig,
    /// True pose in the world, mm / rad.
    pub true_pose: Isometry2<f64>,
    /// Where SIM_RESET puts it.
    pub home: Isometry2<f64>,
    /// Odometric pose.
    pub odo: OdoPose,
    /// The odometric heading's sine and cosine, kept from step to step.
    odo_trig: motion::OdoTrig,
    /// The last move's distance, turn, step and rotational velocity, until
    /// [`SimRobot::finish_move`] has integrated them.
    unfinished: Option<(f64, f64, f64, f64)>,
    /// Motion controller.
    pub drive: Drive,
    sonar: SonarRing,
    /// Sonar switched on.
    pub sonar_on: bool,
    /// Laser.
    pub laser: Laser,
    odom_error: OdometryError,
    rng: Pcg64,
    stalled: bool,
    front_bumps: u8,
    rear_bumps: u8,
    /// Bumper segments (front, rear) another robot pressed this step (see
    /// [`SimRobot::struck_at`]).
    struck: (u8, u8),
    /// Where this step's move would have put the body when that touched another robot.
    pressed: Option<Isometry2<f64>>,
    /// Battery, decivolts.
    pub battery_dv: u16,
    /// Fault flags (bit 1: temperature warning).
    pub fault_flags: u16,
    /// Temperature, °C (−127 = none).
    pub temperature_c: i8,
    /// Digital outputs.
    pub dig_out: u8,
    /// BUMPSTALL setting (stored).
    pub bump_stall: i16,
    encoders: (f64, f64),
    /// Simulated seconds since power-on.
    pub time: f64,
    /// Number of times the body was stopped by a collision, translation or turn (rising
    /// edges of the stall).
    pub collisions: u64,
    /// Of [`SimRobot::collisions`], those where the body touched another robot.
    pub robot_contacts: u64,
    /// Broad phase: a point and how far the nearest wall is from it. While the body stays
    /// within that distance of it, no collision test is needed.
    clearance: Option<(Point2<f64>, f64)>,
    /// Broad phase for the other robots: a point, how far the nearest other body was from it,
    /// and the bodies' clock then ([`Obstacles::body_clock`]).
    body_clearance: Option<(Point2<f64>, f64, f64, u64)>,
    /// Largest distance of a body vertex from the centre of rotation.
    body_radius: f64,
    /// The body outline (the model's first 16 vertices), kept here rather than behind the
    /// model's pointer: a fleet's robots read it every step.
    body: ArrayVec<Point2<f64>, 16>,
    /// Steps since the bumper contacts were last computed.
    bump_check: u32,
    trajectory: Option<Vec<TrajectoryPoint>>,
    /// Each transducer's last reading sent in a SIP: number, raw range, simulated time.
    last_sonar: Vec<(u8, u16, f64)>,
}

impl SimRobot {
    /// The sonar model this robot runs.
    pub fn sonar_model(&self) -> SonarModel {
        self.sonar.model()
    }

    /// Each transducer's last reading sent in a SIP: number, raw range (mm for the P3-DX),
    /// simulated time it was sent.
    pub fn last_sonar(&self) -> &[(u8, u16, f64)] {
        &self.last_sonar
    }

    /// A robot at `pose`.
    pub fn new(config: RobotConfig, pose: Isometry2<f64>) -> Self {
        let m = &config.model;
        let limits = Limits {
            max_vel: m.default_vel_mm_s,
            max_rot_vel: m.default_rot_vel_deg_s,
            accel: m.default_accel_mm_s2,
            decel: m.default_decel_mm_s2,
            rot_accel: m.default_rot_accel_deg_s2,
            rot_decel: m.default_rot_decel_deg_s2,
        };
        let hard = Limits {
            max_vel: m.max_vel_mm_s,
            max_rot_vel: m.max_rot_vel_deg_s,
            accel: m.max_accel_mm_s2,
            decel: m.max_accel_mm_s2,
            rot_accel: m.max_rot_accel_deg_s2,
            rot_decel: m.max_rot_accel_deg_s2,
        };
        let sonar = SonarRing::new(config.sonar, &m.params.sonar);
        let laser = Laser::new(m.laser_x_mm);
        let mut drive = Drive::new(limits, hard, config.motors_at_start);
        drive.instant_reversal = config.mobilesim_timing;
        SimRobot {
            drive,
            sonar,
            sonar_on: true,
            laser,
            odom_error: OdometryError::new(config.odometry_error),
            rng: Pcg64::seed_from_u64(config.seed),
            battery_dv: config.battery_dv,
            true_pose: pose,
            home: pose,
            odo: OdoPose::default(),
            odo_trig: motion::OdoTrig::default(),
            unfinished: None,
            stalled: false,
            front_bumps: 0,
            rear_bumps: 0,
            struck: (0, 0),
            pressed: None,
            fault_flags: 0,
            temperature_c: -127,
            dig_out: 0xFF,
            bump_stall: 0,
            encoders: (0.0, 0.0),
            time: 0.0,
            collisions: 0,
            robot_contacts: 0,
            trajectory: None,
            last_sonar: Vec::new(),
            clearance: None,
            body_clearance: None,
            bump_check: 0,
            body_radius: config
                .model
                .body
                .iter()
                .map(|p| p.coords.norm())
                .fold(0.0, f64::max),
            body: config.model.body.iter().take(16).copied().collect(),
            hot: HotConfig {
                wheels: (config.model.ticks_per_mm, config.model.track_mm / 2.0),
                bumpers: config.bumpers,
                mobilesim_timing: config.mobilesim_timing,
                compass: config.compass,
                conv: config.model.conversions(),
            },
            config: Box::new(config),
        }
    }

    /// Starts keeping the true trajectory (one point per [`SimRobot::record_trajectory`]).
    pub fn keep_trajectory(&mut self) {
        self.trajectory.get_or_insert_with(Vec::new);
    }

    /// Adds the current true pose to the kept trajectory.
    pub fn record_trajectory(&mut self) {
        let point = TrajectoryPoint {
            t: self.time,
            x_mm: self.true_pose.translation.x,
            y_mm: self.true_pose.translation.y,
            th_rad: self.true_pose.rotation.angle(),
            stalled: self.stalled,
            bumped: self.bumpers() != (0, 0),
        };
        if let Some(t) = self.trajectory.as_mut() {
            t.push(point);
        }
    }

    /// The kept trajectory.
    pub fn trajectory(&self) -> &[TrajectoryPoint] {
        self.trajectory.as_deref().unwrap_or_default()
    }

    /// The body polygon at a pose, world frame (on the stack: this runs every step).
    pub fn body_at(&self, pose: &Isometry2<f64>) -> ArrayVec<Point2<f64>, 16> {
        self.body.iter().map(|p| pose * p).collect()
    }

    /// Whether the robot is stalled now.
    pub fn stalled(&self) -> bool {
        self.stalled
    }

    /// (front, rear) bumper segments pressed now, bit i = segment i.
    pub fn bumpers(&self) -> (u8, u8) {
        (
            self.front_bumps | self.struck.0,
            self.rear_bumps | self.struck.1,
        )
    }

    /// Another robot's body pressed into this one at `point` (this robot's frame, mm): the
    /// bumper segment there is pressed until the step ends. The wheels are not stalled.
    pub fn struck_at(&mut self, point: Point2<f64>) {
        let (front, rear) = motion::bump_of(point);
        self.struck.0 |= front;
        self.struck.1 |= rear;
    }

    /// A new step: no other robot presses on this one yet.
    #[inline]
    pub fn unstrike(&mut self) {
        self.struck = (0, 0);
    }

    /// Where the last move would have put the body, if it pressed into another robot there
    /// (the simulation then presses that robot's bumpers).
    #[inline]
    pub fn take_pressed(&mut self) -> Option<Vec<Point2<f64>>> {
        let p = self.pressed.take()?;
        Some(self.body_at(&p).to_vec())
    }

    /// Starts the robot's clock at `t` (a robot added to a running simulation): its sonar
    /// ring fires from `t` on, not from 0 (which would fire every period since 0 at its
    /// first step, thousands of beams in one step for a robot added after a minute).
    pub fn start_clock(&mut self, t: f64) {
        self.time = t;
        self.sonar.reset(t);
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &RobotConfig {
        &self.config
    }

    /// Uses the fleet's copy of this robot's sonar layout ([`SonarRing::share_layout`]).
    pub fn share_sonar_layout(&mut self, shared: &mut Vec<Arc<SonarLayout>>) {
        self.sonar.share_layout(shared);
    }

    /// Starts the sonar ring afresh from now (the first transducer of each bank, no
    /// readings waiting), as when a client attaches to a robot nobody was connected to.
    pub fn restart_sonar(&mut self) {
        self.sonar.reset(self.time);
    }

    /// Switches sonar on or off (SONAR command, session start).
    pub fn set_sonar(&mut self, on: bool) {
        if on && !self.sonar_on {
            self.sonar.reset(self.time);
        }
        self.sonar_on = on;
    }

    /// SETO: odometry back to 0,0,0.
    pub fn reset_odometry(&mut self) {
        self.odo = OdoPose::default();
    }

    /// SETO with MobileSim's extension: odometry to this pose (mm, mm, deg).
    pub fn set_odometry(&mut self, x: f64, y: f64, th_deg: f64) {
        self.odo = OdoPose {
            x,
            y,
            th: fix_angle_rad(th_deg.to_radians()),
        };
    }

    /// SIM_SET_POSE: the true pose only.
    pub fn teleport(&mut self, pose: Isometry2<f64>) {
        self.true_pose = pose;
        self.clearance = None;
        self.body_clearance = None;
        self.laser.moved = true;
    }

    /// SIM_RESET: true pose home, odometry zero.
    pub fn reset_to_home(&mut self) {
        self.true_pose = self.home;
        self.clearance = None;
        self.body_clearance = None;
        self.reset_odometry();
        self.laser.moved = true;
    }

    /// Advances the robot by `dt` seconds in `world`: [`SimRobot::move_step`], then
    /// [`SimRobot::sense`].
    pub fn step<O: Obstacles + ?Sized>(&mut self, dt: f64, world: &O) {
        self.move_step(dt, world);
        self.sense(world);
    }

    /// Fires the sonar transducers due by now, from where the robot is.
    pub fn sense<O: Obstacles + ?Sized>(&mut self, world: &O) {
        self.finish_move();
        // Most steps no transducer is due: then nothing here needs the other robots.
        if self.sonar_fires_by(self.time) {
            let pose = self.true_pose;
            let clear = self.bodies_clear(world);
            self.sonar
                .step(self.time, &pose, world, clear, &mut self.rng);
        }
    }

    /// The wall clearance this robot's moves keep (see `surely_clear_of_walls`): no wall
    /// is nearer than `.1` to the point `.0`, if known.
    pub fn wall_clearance(&self) -> Option<(Point2<f64>, f64)> {
        self.clearance
    }

    /// Whether [`SimRobot::sense`] at time `now` fires sonar (the costly part of sensing).
    pub fn sonar_fires_by(&self, now: f64) -> bool {
        self.sonar_on && self.sonar.fires_by(now)
    }
}

mod motion;
mod packets;

#[cfg(test)]
mod tests;
