//! One simulated robot: true pose, motion controller, odometry with error, sensors, body
//! collision with stall and bumper bits, and the SIP it would send.
//!
//! The robot knows nothing about sockets or sessions; [`crate::session`] drives it. Every
//! random draw comes from the robot's own seeded generator, so a run is reproducible from
//! `--seed`.
//!
//! Why one file: one robot's step (drive, collisions, sensors, watchdog) reads and writes one
//! `Robot`; the sensor models are in their own modules ([`crate::sonar`], [`crate::laser`],
//! [`crate::compass`]).

use arrayvec::ArrayVec;
use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};
use p3d_protocol::packet::sip::{flag_bits, stall_bits};
use p3d_protocol::packet::{EncoderPacket, IoPacket, SimStat, Sip, SipTail};
use p3d_protocol::units::{fix_angle_deg, fix_angle_rad, THPOS_RAD};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::compass::Compass;
use crate::drive::{Drive, Limits};
use crate::fleet::Obstacles;
use crate::laser::Laser;
use crate::model::RobotModel;
use crate::odometry_error::{OdometryError, OdometryErrorMode};
use crate::sonar::{SonarModel, SonarRing};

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

/// A simulated robot.
#[derive(Debug, Clone)]
pub struct SimRobot {
    /// Configuration it was built with (boxed: most of it is read only at the handshake,
    /// and a fleet's robots are stepped together, so each robot's step state is kept
    /// small).
    pub config: Box<RobotConfig>,
    /// Encoder ticks per mm and half the wheel track, mm, from the model (read every step).
    wheels: (f64, f64),
    /// True pose in the world, mm / rad.
    pub true_pose: Isometry2<f64>,
    /// Where SIM_RESET puts it.
    pub home: Isometry2<f64>,
    /// Odometric pose.
    pub odo: OdoPose,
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
            wheels: (config.model.ticks_per_mm, config.model.track_mm / 2.0),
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
        let (front, rear) = bump_of(point);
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

    /// Moves the robot by `dt` seconds of its drive, against what is in `world` (stall and
    /// bumpers), and integrates its odometry.
    pub fn move_step<O: Obstacles + ?Sized>(&mut self, dt: f64, world: &O) {
        self.finish_move();
        self.pressed = None;
        let out = self.drive.step(dt, self.odo.th.to_degrees());
        let dth = out.rot_vel.to_radians() * dt;
        let dist = out.vel * dt;
        let candidate = advance(&self.true_pose, dist, dth);
        let walls_clear = self.surely_clear_of_walls(world.walls(), &candidate);
        let bodies_clear = self.surely_clear_of_bodies(world, &candidate);
        let (applied_dist, applied_dth) = if walls_clear && bodies_clear {
            self.stalled = false;
            self.front_bumps = 0;
            self.rear_bumps = 0;
            self.true_pose = candidate;
            (dist, dth)
        } else if self.touches_at(world, &candidate, walls_clear, bodies_clear) {
            self.collide(world, &candidate, dist, dth)
        } else {
            // Free, but still pressing against a wall if a millimetre more would touch it:
            // then the stall and the bumpers stay as they are (a robot pushing a wall stays
            // stalled, it does not flicker).
            let probe = advance(&candidate, dist.signum(), 0.0);
            let pressing = dist != 0.0 && self.stalled && world.touches(&self.body_at(&probe));
            if !pressing {
                self.stalled = false;
                self.front_bumps = 0;
                self.rear_bumps = 0;
            }
            self.true_pose = candidate;
            (dist, dth)
        };
        self.unfinished = Some((applied_dist, applied_dth, dt, out.rot_vel));
    }

    /// What finishes a [`SimRobot::move_step`] and concerns nobody but this robot: the drive's
    /// heading goal, the odometry and the clock. [`SimRobot::sense`] and the next
    /// `move_step` do it first if it is not done, so a fleet can move its robots one after
    /// the other and leave this to the part of the step that runs on every core.
    #[inline]
    pub fn finish_move(&mut self) {
        if let Some((dist, dth, dt, rot_vel)) = self.unfinished.take() {
            self.drive.settle_heading(self.odo.th.to_degrees());
            self.integrate_odometry(dist, dth, dt, rot_vel);
            self.time += dt;
        }
    }

    /// Fires the sonar transducers due by now, from where the robot is.
    pub fn sense<O: Obstacles + ?Sized>(&mut self, world: &O) {
        self.finish_move();
        if self.sonar_on {
            let pose = self.true_pose;
            let clear = self.bodies_clear(world);
            self.sonar
                .step(self.time, &pose, world, clear, &mut self.rng);
        }
    }

    /// Whether [`SimRobot::sense`] at time `now` fires sonar (the costly part of sensing).
    pub fn sonar_fires_by(&self, now: f64) -> bool {
        self.sonar_on && self.sonar.fires_by(now)
    }

    /// Whether the body at `pose` touches a wall (unless surely clear of them) or a robot
    /// (likewise).
    fn touches_at<O: Obstacles + ?Sized>(
        &self,
        world: &O,
        pose: &Isometry2<f64>,
        walls_clear: bool,
        bodies_clear: bool,
    ) -> bool {
        let body = self.body_at(pose);
        (!walls_clear && world.walls().intersects_polygon(&body))
            || (!bodies_clear && world.touches_bodies(&body))
    }

    /// How far from any point of this body the other robots' bodies are at least, from the
    /// cached gap ([`SimRobot::surely_clear_of_bodies`]); 0 when not known. The sensors skip
    /// the other robots within it.
    fn bodies_clear<O: Obstacles + ?Sized>(&self, world: &O) -> f64 {
        let (travel, epoch) = world.body_clock();
        let centre = Point2::from(self.true_pose.translation.vector);
        match self.body_clearance {
            Some((at, gap, t0, e0)) if e0 == epoch => {
                (gap - (centre - at).norm() - (travel - t0) - self.body_radius).max(0.0)
            }
            _ => 0.0,
        }
    }

    /// Whether the body at `pose` certainly touches no other robot, from the cached gap to the
    /// nearest other body (refreshed when used up): that gap, less
    /// how far this robot has gone from where it was measured and how far any body may have
    /// moved since ([`Obstacles::body_clock`]), must exceed this body's radius.
    fn surely_clear_of_bodies<O: Obstacles + ?Sized>(
        &mut self,
        world: &O,
        pose: &Isometry2<f64>,
    ) -> bool {
        let centre = Point2::from(pose.translation.vector);
        let margin = self.body_radius + 1.0;
        let (travel, epoch) = world.body_clock();
        let left = |(at, gap, t0, e0): (Point2<f64>, f64, f64, u64)| {
            if e0 != epoch {
                return f64::NEG_INFINITY;
            }
            gap - (centre - at).norm() - (travel - t0)
        };
        if self.body_clearance.is_some_and(|c| left(c) > margin) {
            return true;
        }
        // Looking a few body lengths around is enough to skip the test for a while.
        let reach = 4.0 * self.body_radius + 2000.0;
        let fresh = (centre, world.body_gap(centre, reach), travel, epoch);
        self.body_clearance = Some(fresh);
        left(fresh) > margin
    }

    /// Whether the body at `pose` certainly touches no wall, from the cached clearance (the
    /// distance from a remembered point to the nearest wall, refreshed when used up). In open
    /// space this replaces the polygon test of nearly every step.
    fn surely_clear_of_walls(
        &mut self,
        world: &crate::world::World,
        pose: &Isometry2<f64>,
    ) -> bool {
        let centre = Point2::from(pose.translation.vector);
        // Within 1 mm of contact the exact test decides (and keeps the stall state honest).
        let margin = self.body_radius + 1.0;
        let fresh = |c: Point2<f64>| {
            // Looking further than a body length ahead would only cost time.
            let reach = self.body_radius + 1000.0;
            let d = world
                .nearest_surface(c, reach)
                .map_or(reach, |h| h.distance);
            (c, d)
        };
        let (at, clear) = match self.clearance {
            Some((at, clear)) if (centre - at).norm() + margin < clear => return true,
            // Close to a wall: the exact test decides; look again after 50 mm of travel.
            Some((at, clear)) if (centre - at).norm() < 50.0 => (at, clear),
            _ => fresh(centre),
        };
        self.clearance = Some((at, clear));
        (centre - at).norm() + margin < clear
    }

    /// Handles a step whose end pose would overlap the world. Translation is blocked (stall,
    /// as MobileSim); rotation goes ahead only if it does not push the body into a wall. A
    /// robot already overlapping a wall (teleported there) may make any move that does not
    /// deepen the overlap, so it can back out.
    fn collide<O: Obstacles + ?Sized>(
        &mut self,
        world: &O,
        candidate: &Isometry2<f64>,
        dist: f64,
        dth: f64,
    ) -> (f64, f64) {
        let body_now = self.body_at(&self.true_pose);
        let current_overlap = if world.touches(&body_now) {
            overlap(world, &body_now)
        } else {
            0.0
        };
        // Which bumper segments are pressed: on first contact, then once per 100 ms while
        // pushing (the contact barely changes step to step).
        self.bump_check = self.bump_check.wrapping_add(1);
        let bumps = if !self.stalled || self.bump_check.is_multiple_of(10) {
            self.bump_bits(world, candidate)
        } else {
            (self.front_bumps, self.rear_bumps)
        };
        if current_overlap > 0.0 {
            if overlap(world, &self.body_at(candidate)) <= current_overlap {
                self.true_pose = *candidate;
                return (dist, dth);
            }
            self.mark_stall(dist != 0.0, dth != 0.0, bumps);
            return (0.0, 0.0);
        }
        // Move as far as the wall lets (bisection on the fraction of the step), so the body
        // ends up touching it rather than stopping short by up to a step. A robot already
        // stalled against the wall is touching it: no search.
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let rounds = if self.stalled { 0 } else { 8 };
        for _ in 0..rounds {
            let mid = (lo + hi) / 2.0;
            let p = advance(&self.true_pose, dist * mid, dth * mid);
            if world.touches(&self.body_at(&p)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let mut moved = (dist * lo, dth * lo);
        self.true_pose = advance(&self.true_pose, moved.0, moved.1);
        // The rest of the turn, without translation, if it fits.
        let rest = dth - moved.1;
        if rest != 0.0 {
            let turned = advance(&self.true_pose, 0.0, rest);
            if !world.touches(&self.body_at(&turned)) {
                self.true_pose = turned;
                moved.1 = dth;
            }
        }
        let blocked = dist != 0.0 || moved.1 != dth;
        if blocked && world.touches_bodies(&self.body_at(candidate)) {
            self.pressed = Some(*candidate);
            if !self.stalled {
                self.robot_contacts += 1;
            }
        }
        self.mark_stall(dist != 0.0, moved.1 != dth, bumps);
        moved
    }

    /// Something stopped the body: translation (`moved`), or a turn (`turned`; the body
    /// would swing into it). Either stalls the wheels, as a real robot's motors stall.
    fn mark_stall(&mut self, moved: bool, turned: bool, bumps: (u8, u8)) {
        if moved || turned {
            if !self.stalled {
                self.collisions += 1;
            }
            self.stalled = true;
            if moved {
                self.drive.blocked();
            }
            if turned {
                self.drive.turn_blocked();
            }
        }
        if self.config.bumpers {
            (self.front_bumps, self.rear_bumps) = bumps;
        }
    }

    /// Bumper segments touched by the body at `pose`: each contact's bearing from the robot
    /// centre picks a segment of the front ring (bearing within ±90°) or the rear ring,
    /// 5 segments of 27° each, numbered as ARIA's `ArBumpers` places them (front segment 0
    /// at +54°, rear segment 0 at −126°).
    fn bump_bits<O: Obstacles + ?Sized>(&self, world: &O, pose: &Isometry2<f64>) -> (u8, u8) {
        let mut front = 0u8;
        let mut rear = 0u8;
        for c in world.contacts_with(&self.body_at(pose)) {
            let (f, r) = bump_of(pose.inverse_transform_point(&c.point));
            front |= f;
            rear |= r;
        }
        (front, rear)
    }

    fn integrate_odometry(&mut self, dist: f64, dth: f64, dt: f64, rot_vel_deg: f64) {
        let e = self.odom_error.next(&mut self.rng);
        let dth_o = dth * (1.0 + e.th);
        if dist != 0.0 {
            let (sin, cos) = (self.odo.th + dth_o / 2.0).sin_cos();
            self.odo.x += dist * (1.0 + e.x) * cos;
            self.odo.y += dist * (1.0 + e.y) * sin;
        }
        let th = self.odo.th + dth_o;
        // Already in (−π, π] nearly always: no division then.
        self.odo.th = if th > -std::f64::consts::PI && th <= std::f64::consts::PI {
            th
        } else {
            fix_angle_rad(th)
        };
        // Wheel travel from the odometric motion, for ENCODER packets.
        let (tpm, half_track) = self.wheels;
        let _ = (dt, rot_vel_deg);
        self.encoders.0 += (dist - dth_o * half_track) * tpm;
        self.encoders.1 += (dist + dth_o * half_track) * tpm;
    }

    /// The SIP for this moment (protocol.md §4.5, MobileSim's layout and tail).
    pub fn sip<O: Obstacles + ?Sized>(&mut self, world: &O) -> Sip {
        let conv = self.config.model.conversions();
        let (vel, rot_vel) = self.drive.velocities();
        let wheel = (rot_vel / conv.diff_conv).to_radians();
        let i16r = |v: f64| v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
        let mut stall = 0u16;
        if self.stalled {
            stall |= stall_bits::LEFT_STALL | stall_bits::RIGHT_STALL;
        }
        let (front, rear) = self.bumpers();
        for i in 0..5u8 {
            if front & (1 << i) != 0 {
                stall |= stall_bits::front_segment(i);
            }
            if rear & (1 << i) != 0 {
                stall |= stall_bits::rear_segment(i);
            }
        }
        let mut flags = 0u16;
        if self.drive.motors_enabled() {
            flags |= flag_bits::MOTORS;
        }
        if self.sonar_on {
            flags |= flag_bits::SONAR_ALL;
        }
        let sonar = if self.sonar_on {
            let pose = self.true_pose;
            let clear = self.bodies_clear(world);
            self.sonar.take_for_sip(&pose, world, clear, &mut self.rng)
        } else {
            Vec::new()
        };
        // Kept for watchers (the live view), with when and from where they were sent.
        for r in &sonar {
            match self.last_sonar.iter_mut().find(|(n, _, _)| *n == r.number) {
                Some(slot) => *slot = (r.number, r.range_raw, self.time),
                None => self.last_sonar.push((r.number, r.range_raw, self.time)),
            }
        }
        let (x_raw, y_raw, th_raw) = if self.config.mobilesim_timing {
            // MobileSim: pose in whole mm and whole degrees, divided and truncated.
            let deg = self.odo.th.to_degrees().round();
            (
                conv.mm_to_pos_units(self.odo.x.round()),
                conv.mm_to_pos_units(self.odo.y.round()),
                (deg.to_radians() / 0.001534) as i16,
            )
        } else {
            (
                conv.mm_to_pos_units(self.odo.x),
                conv.mm_to_pos_units(self.odo.y),
                (self.odo.th / THPOS_RAD).round() as i64 as i16,
            )
        };
        let compass = self.config.compass;
        let compass_raw = compass.reading(self.true_pose.rotation.angle(), &mut self.rng);
        let battery = self.battery_dv.min(255) as u8;
        let mut tail = SipTail::mobilesim(battery, self.dig_out, i16r(rot_vel * 10.0));
        tail.battery_x10 = Some(self.battery_dv);
        tail.fault_flags = Some(self.fault_flags);
        tail.temperature_c = Some(self.temperature_c);
        Sip {
            moving: false,
            x_raw,
            y_raw,
            th_raw,
            left_vel_raw: i16r(vel - wheel),
            right_vel_raw: i16r(vel + wheel),
            battery_dv: battery,
            stall_bumpers: stall,
            control_raw: 0,
            flags,
            compass_raw,
            sonar: sonar
                .into_iter()
                .take(p3d_protocol::packet::sip::MAX_SONAR_PER_SIP)
                .collect(),
            tail,
        }
    }

    /// SIMSTAT (protocol.md §4.8) with this robot's true pose.
    pub fn simstat(&self, step_ms: u16, real_ms: u16, last_ms: u16) -> SimStat {
        let p = &self.true_pose;
        let e = self.odom_error.last;
        let e7 = |v: f64| (v * 1e7).round() as i32;
        SimStat {
            flags: SimStat::FLAG_ODOM_ERROR,
            sim_interval_ms: step_ms,
            real_interval_ms: real_ms,
            last_interval_ms: last_ms,
            true_x_mm: p.translation.x.round() as i32,
            true_y_mm: p.translation.y.round() as i32,
            true_z_mm: 0,
            true_th_deg: fix_angle_deg(p.rotation.angle().to_degrees()).round() as i32,
            gps_quality: -1,
            odom_err_x_e7: e7(e.x),
            odom_err_y_e7: e7(e.y),
            odom_err_th_e7: e7(e.th),
            ..SimStat::default()
        }
    }

    /// ENCODERpac.
    pub fn encoder_packet(&self) -> EncoderPacket {
        let t = |v: f64| v.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32;
        EncoderPacket {
            left_ticks: t(self.encoders.0),
            right_ticks: t(self.encoders.1),
        }
    }

    /// IOpac: one digital input byte (all high), the digital outputs, and one analog channel
    /// carrying the battery voltage divided down to the 0–5 V input (×0.2).
    pub fn io_packet(&self) -> IoPacket {
        let analog = (f64::from(self.battery_dv) / 10.0 * 0.2 / 0.004_882_8).round() as u16;
        IoPacket {
            digital_in: vec![0xFF],
            digital_out: vec![self.dig_out],
            analog_raw: vec![analog.min(0x0FFF)],
        }
    }

    /// One laser scan's packets.
    pub fn laser_packets<O: Obstacles + ?Sized>(
        &mut self,
        world: &O,
    ) -> Vec<p3d_protocol::ServerPacket> {
        let odo = (self.odo.x, self.odo.y, self.odo.th.to_degrees());
        let pose = self.true_pose;
        let clear = self.bodies_clear(world);
        self.laser
            .scan_packets(&pose, odo, world, clear, &mut self.rng)
    }
}

/// The bumper segment (front bits, rear bits) at a contact point in the robot frame: five
/// segments a ring, 27° each from 67.5° left of the axis.
fn bump_of(local: Point2<f64>) -> (u8, u8) {
    let bearing = local.y.atan2(local.x).to_degrees();
    let seg = |b: f64| ((67.5 - b) / 27.0).floor().clamp(0.0, 4.0) as u8;
    if local.x >= 0.0 {
        (1 << seg(bearing), 0)
    } else {
        (0, 1 << seg(fix_angle_deg(bearing - 180.0)))
    }
}

/// The pose after moving `dist` along the heading while turning `dth` (exact arc), with
/// rotation algebra only: one `sin_cos` of the small turn, no `atan2`.
fn advance(pose: &Isometry2<f64>, dist: f64, dth: f64) -> Isometry2<f64> {
    let (c, s) = (pose.rotation.cos_angle(), pose.rotation.sin_angle());
    // A step's turn is small: its sine and cosine by their series (to x^7, below 1e-15 for
    // the 0.1 rad of the fastest turn in a 10 ms step), else the library's.
    let (ds, dc) = if dth.abs() < 0.1 {
        let x2 = dth * dth;
        (
            dth * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))),
            1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0)),
        )
    } else {
        dth.sin_cos()
    };
    let turn = UnitComplex::from_cos_sin_unchecked(dc, ds);
    // Displacement in the robot frame along the arc, then rotated into the world.
    let (fx, fy) = if dth.abs() < 1e-9 {
        (dist, 0.0)
    } else {
        let r = dist / dth;
        (r * ds, r * (1.0 - dc))
    };
    let mut out = *pose;
    out.translation.vector += Vector2::new(c * fx - s * fy, s * fx + c * fy);
    out.rotation = pose.rotation * turn;
    out.rotation.renormalize_fast();
    out
}

/// How much wall lies inside a body polygon (total length of overlapping segment parts).
fn overlap<O: Obstacles + ?Sized>(world: &O, body: &[Point2<f64>]) -> f64 {
    world
        .contacts_with(body)
        .iter()
        .map(|c| (c.exit - c.entry).norm())
        .sum()
}

#[cfg(test)]
mod tests;
