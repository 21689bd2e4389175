//! The firmware's motion controller: what VEL, RVEL, VEL2, HEAD, DHEAD, MOVE, ROTATE, STOP,
//! ESTOP and the SETx limits do to the wheel speeds (protocol.md §3.2, §7.3).
//!
//! Commands set *desired* speeds; every step the actual speeds move toward them by at most
//! the acceleration (speeding up in the same direction) or the deceleration (anything else)
//! times the step. MOVE and HEAD are position goals: the desired speed is the largest that
//! can still stop at the goal with the current deceleration (a trapezoidal profile), capped
//! by SETV / SETRV. ESTOP decelerates at the hardware limit and ignores motion commands until
//! the robot is still. While the motors are disabled motion commands are ignored, not queued.

use p3d_protocol::units::fix_angle_deg;

/// What translation is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TransGoal {
    /// Hold this velocity, mm/s.
    Vel(f64),
    /// Travel this much further along the heading, mm (signed).
    Move {
        /// Distance still to go, mm.
        remaining: f64,
    },
}

/// What rotation is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RotGoal {
    /// Hold this rotational velocity, deg/s.
    Vel(f64),
    /// Turn to this heading in the odometric frame, degrees.
    Heading(f64),
}

/// Motion limits (SETV, SETRV, SETA, SETRA).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Maximum translational speed, mm/s.
    pub max_vel: f64,
    /// Maximum rotational speed, deg/s.
    pub max_rot_vel: f64,
    /// Translational acceleration, mm/s².
    pub accel: f64,
    /// Translational deceleration, mm/s².
    pub decel: f64,
    /// Rotational acceleration, deg/s².
    pub rot_accel: f64,
    /// Rotational deceleration, deg/s².
    pub rot_decel: f64,
}

/// Deceleration used by ESTOP, mm/s² (MobileSim uses 9999).
pub const ESTOP_DECEL: f64 = 9999.0;

/// The motion controller.
#[derive(Debug, Clone)]
pub struct Drive {
    /// Current limits.
    pub limits: Limits,
    hard: Limits,
    trans: TransGoal,
    rot: RotGoal,
    vel: f64,
    rot_vel: f64,
    estop: bool,
    motors: bool,
    /// Watchdog: the robot is held still while true, goals are kept.
    pub held: bool,
    /// MobileSim's ramp: a command of the opposite sign takes effect at once (observed in
    /// the AMRISim captures: 200 → −200 mm/s and 30 → −15 °/s within one update).
    pub instant_reversal: bool,
}

/// Whether a goal was reached this step (for logs and tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveOutput {
    /// Translational velocity over the step, mm/s.
    pub vel: f64,
    /// Rotational velocity over the step, deg/s.
    pub rot_vel: f64,
}

impl Drive {
    /// A stopped controller with these power-on limits, capped by the hardware limits.
    pub fn new(limits: Limits, hard: Limits, motors: bool) -> Self {
        Self {
            limits,
            hard,
            trans: TransGoal::Vel(0.0),
            rot: RotGoal::Vel(0.0),
            vel: 0.0,
            rot_vel: 0.0,
            estop: false,
            motors,
            held: false,
            instant_reversal: false,
        }
    }

    /// Motors enabled.
    pub fn motors_enabled(&self) -> bool {
        self.motors
    }

    /// ENABLE: on or off. Turning them off stops the wheels at once (no power, no motion).
    pub fn set_motors(&mut self, on: bool) {
        self.motors = on;
        if !on {
            self.trans = TransGoal::Vel(0.0);
            self.rot = RotGoal::Vel(0.0);
            self.vel = 0.0;
            self.rot_vel = 0.0;
            self.estop = false;
        }
    }

    fn accepts_motion(&self) -> bool {
        self.motors && !self.estop
    }

    /// VEL.
    pub fn set_vel(&mut self, v: f64) {
        if self.accepts_motion() {
            self.trans = TransGoal::Vel(v);
        }
    }

    /// RVEL / ROTATE.
    pub fn set_rot_vel(&mut self, w: f64) {
        if self.accepts_motion() {
            self.rot = RotGoal::Vel(w);
        }
    }

    /// VEL2: wheel speeds in mm/s, turned into translation and rotation as the firmware's
    /// kinematics does (`diff_conv`: rad of heading per mm of wheel difference / 2).
    pub fn set_wheels(&mut self, left: f64, right: f64, diff_conv: f64) {
        if self.accepts_motion() {
            self.trans = TransGoal::Vel((left + right) / 2.0);
            self.rot = RotGoal::Vel(((right - left) / 2.0 * diff_conv).to_degrees());
        }
    }

    /// HEAD: absolute heading in the odometric frame.
    pub fn set_heading(&mut self, deg: f64) {
        if self.accepts_motion() {
            self.rot = RotGoal::Heading(fix_angle_deg(deg));
        }
    }

    /// MOVE: travel `mm` (signed) at up to SETV.
    pub fn move_by(&mut self, mm: f64) {
        if self.accepts_motion() {
            self.trans = TransGoal::Move { remaining: mm };
        }
    }

    /// STOP: decelerate both to zero.
    pub fn stop(&mut self) {
        if self.motors {
            self.trans = TransGoal::Vel(0.0);
            self.rot = RotGoal::Vel(0.0);
        }
    }

    /// ESTOP.
    pub fn estop(&mut self) {
        self.trans = TransGoal::Vel(0.0);
        self.rot = RotGoal::Vel(0.0);
        self.estop = true;
    }

    /// SETV (sign ignored).
    pub fn set_max_vel(&mut self, v: f64) {
        self.limits.max_vel = v.abs().min(self.hard.max_vel);
    }

    /// SETRV (sign ignored).
    pub fn set_max_rot_vel(&mut self, w: f64) {
        self.limits.max_rot_vel = w.abs().min(self.hard.max_rot_vel);
    }

    /// SETA: positive sets acceleration, negative deceleration; 0 is ignored.
    pub fn set_accel(&mut self, a: f64) {
        if a > 0.0 {
            self.limits.accel = a.min(self.hard.accel);
        } else if a < 0.0 {
            self.limits.decel = (-a).min(self.hard.decel);
        }
    }

    /// SETRA: as SETA for rotation.
    pub fn set_rot_accel(&mut self, a: f64) {
        if a > 0.0 {
            self.limits.rot_accel = a.min(self.hard.rot_accel);
        } else if a < 0.0 {
            self.limits.rot_decel = (-a).min(self.hard.rot_decel);
        }
    }

    /// Current goals (for status and tests).
    pub fn goals(&self) -> (TransGoal, RotGoal) {
        (self.trans, self.rot)
    }

    /// Current velocities, mm/s and deg/s.
    pub fn velocities(&self) -> (f64, f64) {
        (self.vel, self.rot_vel)
    }

    /// A collision stopped translation: the wheels are blocked.
    pub fn blocked(&mut self) {
        self.vel = 0.0;
    }

    /// A collision stopped a turn (the body would swing into something).
    pub fn turn_blocked(&mut self) {
        self.rot_vel = 0.0;
    }

    /// Advances `dt` seconds. `heading_deg` is the odometric heading (HEAD goals are in that
    /// frame). Returns the velocities to integrate over the step.
    pub fn step(&mut self, dt: f64, heading_deg: f64) -> DriveOutput {
        let l = self.limits;
        let (want_v, want_w) = if self.held || !self.motors {
            (0.0, 0.0)
        } else {
            let v = match self.trans {
                TransGoal::Vel(v) => v.clamp(-l.max_vel, l.max_vel),
                TransGoal::Move { remaining } => {
                    // Fastest speed that can still stop in the remaining distance.
                    let reach = (2.0 * l.decel * remaining.abs()).sqrt();
                    remaining.signum() * reach.min(l.max_vel)
                }
            };
            let w = match self.rot {
                RotGoal::Vel(w) => w.clamp(-l.max_rot_vel, l.max_rot_vel),
                RotGoal::Heading(target) => {
                    let err = fix_angle_deg(target - heading_deg);
                    let reach = (2.0 * l.rot_decel * err.abs()).sqrt();
                    err.signum() * reach.min(l.max_rot_vel)
                }
            };
            (v, w)
        };
        let decel = if self.estop { ESTOP_DECEL } else { l.decel };
        let rot_decel = if self.estop { ESTOP_DECEL } else { l.rot_decel };
        let v0 = self.vel;
        let w0 = self.rot_vel;
        let reverse = |cur: f64, want: f64| self.instant_reversal && cur * want < 0.0;
        self.vel = if reverse(self.vel, want_v) {
            want_v
        } else {
            ramp(self.vel, want_v, l.accel * dt, decel * dt)
        };
        self.rot_vel = if reverse(self.rot_vel, want_w) {
            want_w
        } else {
            ramp(self.rot_vel, want_w, l.rot_accel * dt, rot_decel * dt)
        };
        // Integrate with the mean speed over the step (exact for constant acceleration);
        // MobileSim's Stage moves with the new speed for the whole update.
        let out = if self.instant_reversal {
            DriveOutput {
                vel: self.vel,
                rot_vel: self.rot_vel,
            }
        } else {
            DriveOutput {
                vel: (v0 + self.vel) / 2.0,
                rot_vel: (w0 + self.rot_vel) / 2.0,
            }
        };
        if let TransGoal::Move { remaining } = &mut self.trans {
            let travelled = out.vel * dt;
            let left = *remaining - travelled;
            // Done once the goal is passed or within a millimetre and nearly still.
            *remaining = if left.signum() != remaining.signum() || left.abs() < 1.0 {
                0.0
            } else {
                left
            };
            if *remaining == 0.0 {
                self.trans = TransGoal::Vel(0.0);
            }
        }
        if self.estop && self.vel == 0.0 && self.rot_vel == 0.0 {
            self.estop = false;
        }
        out
    }

    /// Applies the heading the robot will have after this step to a HEAD goal, to finish it
    /// once reached (within half a degree and slow).
    pub fn settle_heading(&mut self, heading_deg: f64) {
        if let RotGoal::Heading(target) = self.rot {
            if fix_angle_deg(target - heading_deg).abs() < 0.5 && self.rot_vel.abs() < 5.0 {
                self.rot_vel = 0.0;
            }
        }
    }
}

/// Moves `current` toward `target` by at most `up` when speeding up in the same direction,
/// else by at most `down`.
fn ramp(current: f64, target: f64, up: f64, down: f64) -> f64 {
    let speeding_up =
        target.abs() > current.abs() && (current == 0.0 || current.signum() == target.signum());
    let step = if speeding_up { up } else { down };
    if (target - current).abs() <= step {
        target
    } else {
        current + step * (target - current).signum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive() -> Drive {
        let l = Limits {
            max_vel: 1500.0,
            max_rot_vel: 150.0,
            accel: 300.0,
            decel: 300.0,
            rot_accel: 100.0,
            rot_decel: 100.0,
        };
        let hard = Limits {
            max_vel: 1500.0,
            max_rot_vel: 300.0,
            accel: 2000.0,
            decel: 2000.0,
            rot_accel: 600.0,
            rot_decel: 600.0,
        };
        Drive::new(l, hard, true)
    }

    #[test]
    fn accelerates_at_seta_and_holds() {
        let mut d = drive();
        d.set_vel(300.0);
        let mut x = 0.0;
        for _ in 0..100 {
            x += d.step(0.01, 0.0).vel * 0.01;
        }
        // 1 s ramp to 300 mm/s at 300 mm/s²: 150 mm.
        assert!((d.velocities().0 - 300.0).abs() < 1e-9);
        assert!((x - 150.0).abs() < 0.5, "{x}");
    }

    #[test]
    fn decel_as_negative_seta() {
        let mut d = drive();
        d.set_accel(-600.0);
        assert_eq!(d.limits.decel, 600.0);
        d.set_vel(300.0);
        for _ in 0..200 {
            d.step(0.01, 0.0);
        }
        d.set_vel(0.0);
        for _ in 0..50 {
            d.step(0.01, 0.0);
        }
        assert_eq!(d.velocities().0, 0.0);
    }

    #[test]
    fn move_stops_at_the_goal() {
        let mut d = drive();
        d.set_max_vel(400.0);
        d.move_by(1000.0);
        let mut x = 0.0;
        for _ in 0..1000 {
            x += d.step(0.01, 0.0).vel * 0.01;
        }
        assert!((x - 1000.0).abs() < 5.0, "{x}");
        assert_eq!(d.velocities().0, 0.0);
        assert_eq!(d.goals().0, TransGoal::Vel(0.0));
    }

    #[test]
    fn head_turns_the_short_way_and_stops() {
        let mut d = drive();
        let mut th: f64 = 170.0;
        d.set_heading(-170.0);
        for _ in 0..500 {
            let o = d.step(0.01, th);
            th = fix_angle_deg(th + o.rot_vel * 0.01);
            d.settle_heading(th);
        }
        assert!(fix_angle_deg(th + 170.0).abs() < 1.0, "{th}");
    }

    #[test]
    fn disabled_motors_ignore_motion_and_estop_overrides() {
        let mut d = drive();
        d.set_motors(false);
        d.set_vel(500.0);
        d.step(0.1, 0.0);
        assert_eq!(d.velocities().0, 0.0);
        d.set_motors(true);
        d.set_vel(500.0);
        for _ in 0..300 {
            d.step(0.01, 0.0);
        }
        d.estop();
        d.set_vel(500.0); // ignored until stopped
        d.step(0.1, 0.0);
        assert_eq!(d.velocities().0, 0.0);
        d.set_vel(200.0);
        d.step(0.1, 0.0);
        assert!(d.velocities().0 > 0.0);
    }

    #[test]
    fn watchdog_hold_keeps_goals() {
        let mut d = drive();
        d.set_vel(300.0);
        for _ in 0..200 {
            d.step(0.01, 0.0);
        }
        d.held = true;
        for _ in 0..200 {
            d.step(0.01, 0.0);
        }
        assert_eq!(d.velocities().0, 0.0);
        d.held = false;
        for _ in 0..200 {
            d.step(0.01, 0.0);
        }
        assert_eq!(d.velocities().0, 300.0);
    }

    #[test]
    fn vel2_kinematics() {
        let mut d = drive();
        // 30 deg/s = 0.5236 rad/s; (R-L)/2 = 0.5236 / 0.0056 = 93.5 mm/s.
        d.set_wheels(200.0 - 93.5, 200.0 + 93.5, 0.0056);
        match d.goals() {
            (TransGoal::Vel(v), RotGoal::Vel(w)) => {
                assert!((v - 200.0).abs() < 1e-9);
                assert!((w - 30.0).abs() < 0.01, "{w}");
            }
            g => panic!("{g:?}"),
        }
    }
}
