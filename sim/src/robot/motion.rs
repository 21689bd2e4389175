//! How a robot moves: its drive's step against the walls and the other robots (stall and
//! bumpers on contact), and its odometry.

use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};
use p3d_protocol::units::{fix_angle_deg, fix_angle_rad};

use super::SimRobot;
use crate::fleet::Obstacles;

impl SimRobot {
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

    /// Whether the body at `pose` touches a wall (unless surely clear of them) or a robot
    /// (likewise).
    pub(super) fn touches_at<O: Obstacles + ?Sized>(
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
    pub(super) fn bodies_clear<O: Obstacles + ?Sized>(&self, world: &O) -> f64 {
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
    pub(super) fn surely_clear_of_bodies<O: Obstacles + ?Sized>(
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
    pub(super) fn surely_clear_of_walls(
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
    pub(super) fn collide<O: Obstacles + ?Sized>(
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
    pub(super) fn mark_stall(&mut self, moved: bool, turned: bool, bumps: (u8, u8)) {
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
        if self.hot.bumpers {
            (self.front_bumps, self.rear_bumps) = bumps;
        }
    }

    /// Bumper segments touched by the body at `pose`: each contact's bearing from the robot
    /// centre picks a segment of the front ring (bearing within ±90°) or the rear ring,
    /// 5 segments of 27° each, numbered as ARIA's `ArBumpers` places them (front segment 0
    /// at +54°, rear segment 0 at −126°).
    pub(super) fn bump_bits<O: Obstacles + ?Sized>(
        &self,
        world: &O,
        pose: &Isometry2<f64>,
    ) -> (u8, u8) {
        let mut front = 0u8;
        let mut rear = 0u8;
        for c in world.contacts_with(&self.body_at(pose)) {
            let (f, r) = bump_of(pose.inverse_transform_point(&c.point));
            front |= f;
            rear |= r;
        }
        (front, rear)
    }

    pub(super) fn integrate_odometry(&mut self, dist: f64, dth: f64, dt: f64, rot_vel_deg: f64) {
        let e = self.odom_error.next(&mut self.rng);
        let dth_o = dth * (1.0 + e.th);
        if dist != 0.0 {
            let (sin, cos) = self.odo_trig.sin_cos(self.odo.th + dth_o / 2.0);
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
        let (tpm, half_track) = self.hot.wheels;
        let _ = (dt, rot_vel_deg);
        self.encoders.0 += (dist - dth_o * half_track) * tpm;
        self.encoders.1 += (dist + dth_o * half_track) * tpm;
    }
}

/// The bumper segment (front bits, rear bits) at a contact point in the robot frame: five
/// segments a ring, 27° each from 67.5° left of the axis.
pub(super) fn bump_of(local: Point2<f64>) -> (u8, u8) {
    let bearing = local.y.atan2(local.x).to_degrees();
    let seg = |b: f64| ((67.5 - b) / 27.0).floor().clamp(0.0, 4.0) as u8;
    if local.x >= 0.0 {
        (1 << seg(bearing), 0)
    } else {
        (0, 1 << seg(fix_angle_deg(bearing - 180.0)))
    }
}

/// A step's turn is small: its sine and cosine by their series (the sine to x^7, the
/// cosine to x^6: what they leave out is below 3e-13 at the 0.1 rad of the fastest turn in
/// a 10 ms step); `None` for a larger angle.
#[inline]
fn small_sin_cos(x: f64) -> Option<(f64, f64)> {
    (x.abs() < 0.1).then(|| {
        let x2 = x * x;
        (
            x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))),
            1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0)),
        )
    })
}

/// The sine and cosine of an angle that moves a little at a time (the odometric heading,
/// every step): the last ones turned by the small difference, so a step costs no library
/// `sin_cos`; taken from the library again after a jump or [`OdoTrig::FRESH_EVERY`] steps,
/// so rounding cannot build up.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct OdoTrig {
    /// The angle, its sine and cosine, and the steps since the library gave them.
    last: Option<(f64, f64, f64, u32)>,
}

impl OdoTrig {
    const FRESH_EVERY: u32 = 1024;

    pub(super) fn sin_cos(&mut self, a: f64) -> (f64, f64) {
        let turned = self.last.and_then(|(a0, s0, c0, n)| {
            if n >= Self::FRESH_EVERY {
                return None;
            }
            let d = a - a0;
            // Small enough that the series is exact to the last bit (its first term left
            // out is below 1e-18), so only rounding adds up.
            if d.abs() >= 0.02 {
                return None;
            }
            let (ds, dc) = small_sin_cos(d)?;
            Some((s0 * dc + c0 * ds, c0 * dc - s0 * ds, n + 1))
        });
        let (s, c, n) = turned.unwrap_or_else(|| {
            let (s, c) = a.sin_cos();
            (s, c, 0)
        });
        self.last = Some((a, s, c, n));
        (s, c)
    }
}

/// The pose after moving `dist` along the heading while turning `dth` (exact arc), with
/// rotation algebra only: one `sin_cos` of the small turn, no `atan2`.
pub(super) fn advance(pose: &Isometry2<f64>, dist: f64, dth: f64) -> Isometry2<f64> {
    let (c, s) = (pose.rotation.cos_angle(), pose.rotation.sin_angle());
    let (ds, dc) = small_sin_cos(dth).unwrap_or_else(|| dth.sin_cos());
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
pub(super) fn overlap<O: Obstacles + ?Sized>(world: &O, body: &[Point2<f64>]) -> f64 {
    world
        .contacts_with(body)
        .iter()
        .map(|c| (c.exit - c.entry).norm())
        .sum()
}
