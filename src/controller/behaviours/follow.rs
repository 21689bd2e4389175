//! Follow: right-wall following around anything (the `fixed` preset's follower).
//!
//! The thesis follows a wall with the line through two side echoes (transducers 7 and 8) and
//! turns convex corners with a separate action that must recognise the corner first. That
//! works on long straight walls; a free-standing block, a pillar, a wall thinner than the
//! robot or a chamfer breaks the line before the corner action recognises anything. This
//! behaviour steers on the *nearest remembered echo* on the right instead, from the robot's
//! short echo memory ([`crate::controller::memory`]), so a wall, a corner's end and a
//! pillar are all the same thing: a point to keep `target_mm` from the body (centre distance
//! less the robot radius, the thesis's measure) and abeam, at −90°.
//!
//! Each cycle, with `n` the nearest echo (at most `max_age_s` old) whose bearing is within
//! `sector_deg` and whose distance `d` is under `wall_range_mm`:
//! * the heading correction is `bearing_gain · (bearing + 90°) + distance_gain · (target − d)`
//!   degrees (+ = left), clamped to ±`max_correction_deg`: a point ahead on the right (a wall
//!   closing in, a concave corner) turns the robot left, one falling behind (the end of a
//!   wall, a block's corner) turns it right round the point, at the target distance;
//! * the correction is asked as a heading change, turned at up to `max_rot_vel_deg_s`;
//! * with the path ahead blocked (something within `stop_mm` of the front edge), the
//!   correction is at least `blocked_turn_deg` to the left;
//! * the speed is `max_speed_mm_s`, less as the correction grows (down to `turn_speed_share`
//!   of it at the full correction) and as the nearest echo ahead in the robot's path gets
//!   within `slow_mm` of `stop_mm` from the front edge; 0 from there on, so the robot turns in
//!   place in a corner.
//!
//! Along a straight wall, the line through the side pair's echoes (7 and 8, as the thesis
//! follower uses) is more accurate than any one echo for a 30° beam (an oblique transducer's
//! echo sits on its axis though it came from the cone's edge): while that line is fresh, on
//! the right, within `max_wall_yaw_deg` of the heading, and nothing ahead on the right is
//! `closing_mm` nearer than it, the behaviour asks for the line's direction plus an approach
//! angle `distance_gain · (target − d)` (at most `max_approach_deg`), as an absolute heading.
//!
//! With nothing within `wall_range_mm` it stays out and lower priorities (find wall) move
//! the robot. The safety layer below every behaviour ([`crate::controller::safety`]) keeps
//! whatever this asks from bringing the body closer than its clearance to anything seen.

use serde::{Deserialize, Serialize};

use super::{right_wall, Behaviour};
use crate::controller::desired::Desired;
use crate::controller::memory::RecentEcho;
use crate::controller::perception::Perception;

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FollowParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority.
    pub priority: i32,
    /// The distance from the body kept to the nearest remembered echo, mm. 370, below the
    /// centre of the thesis band (350-450): a 30° cone's echo comes from the nearest point
    /// anywhere in the cone but is remembered on the transducer's axis, so an oblique
    /// transducer's echoes of a wall sit nearer the robot than the wall does, and the body
    /// ends up farther from the wall than the echo it keeps at the target. Chosen with
    /// `examples/suite.rs` on generated worlds random:100-119 with both sonar models
    /// (realistic band median 76.8% at 400, 85.2% at 370, 87.1% at 360; MobileSim's one
    /// ray 88.1%, 86.3%, 85.4%), then checked on worlds the choice never saw (the suite's
    /// random:0-49 and the bundled worlds, tests/controller_suite.rs).
    pub target_mm: f64,
    /// Follow only something closer than this to the body, mm.
    pub wall_range_mm: f64,
    /// Bearings (robot frame, degrees) of the echoes followed: the right side and a little
    /// of the front.
    pub sector_deg: [f64; 2],
    /// Echoes older than this are not followed, s.
    pub max_age_s: f64,
    /// Heading correction per degree of bearing off −90°.
    pub bearing_gain: f64,
    /// Heading correction per mm of distance error, degrees.
    pub distance_gain_deg_per_mm: f64,
    /// The largest correction, degrees.
    pub max_correction_deg: f64,
    /// The largest rotational velocity, deg/s.
    pub max_rot_vel_deg_s: f64,
    /// Top speed, mm/s.
    pub max_speed_mm_s: f64,
    /// Share of the top speed left at the full correction.
    pub turn_speed_share: f64,
    /// Stop when something in the path is this close to the front edge, mm.
    pub stop_mm: f64,
    /// Slow down over this distance before `stop_mm`, mm.
    pub slow_mm: f64,
    /// Half-width of the path ahead, beyond the body's half-width, mm.
    pub path_margin_mm: f64,
    /// The side pair (front, rear) whose echoes make the wall line.
    pub transducers: [u8; 2],
    /// Their echoes count for the line up to this old, s.
    pub wall_max_age_s: f64,
    /// The line counts while the robot is at most this far off its direction, degrees.
    pub max_wall_yaw_deg: f64,
    /// Along a line: the largest approach angle, degrees.
    pub max_approach_deg: f64,
    /// An echo ahead on the right this much nearer than the line ends line following, mm.
    pub closing_mm: f64,
    /// With the path blocked, turn left at least this much, degrees.
    pub blocked_turn_deg: f64,
    /// Off the line: 0 asks for the correction as a heading change; more asks for this
    /// many deg/s of rotation per degree of correction instead.
    pub turn_gain_per_s: f64,
    /// Along a line, ask for the line's direction plus an approach angle as an absolute
    /// heading (instead of the point law with the line's bearing and distance).
    pub line_heading: bool,
    /// Along a line: approach angle per mm of distance error, degrees.
    pub line_gain_deg_per_mm: f64,
}

impl Default for FollowParams {
    fn default() -> Self {
        Self {
            enabled: true,
            priority: 90,
            target_mm: 370.0,
            wall_range_mm: 1200.0,
            sector_deg: [-165.0, 15.0],
            max_age_s: 2.0,
            bearing_gain: 0.8,
            distance_gain_deg_per_mm: 0.25,
            max_correction_deg: 70.0,
            max_rot_vel_deg_s: 50.0,
            max_speed_mm_s: 200.0,
            turn_speed_share: 0.6,
            stop_mm: 250.0,
            slow_mm: 300.0,
            path_margin_mm: 100.0,
            transducers: [7, 8],
            wall_max_age_s: 1.0,
            max_wall_yaw_deg: 45.0,
            max_approach_deg: 20.0,
            closing_mm: 60.0,
            blocked_turn_deg: 45.0,
            turn_gain_per_s: 2.0,
            line_heading: false,
            line_gain_deg_per_mm: 0.15,
        }
    }
}

impl FollowParams {
    /// Off (the thesis preset has its own followers).
    pub fn off() -> Self {
        Self {
            enabled: false,
            ..Self::default()
        }
    }
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct Follow {
    p: FollowParams,
    following: bool,
    mode: &'static str,
}

impl Follow {
    /// Not following anything yet.
    pub fn new(p: FollowParams) -> Self {
        Self {
            p,
            following: false,
            mode: "point",
        }
    }

    /// The nearest followed echo and its distance from the body (centre less radius).
    fn nearest<'a>(&self, input: &'a Perception) -> Option<(&'a RecentEcho, f64)> {
        let [lo, hi] = self.p.sector_deg;
        let mut best: Option<(&RecentEcho, f64)> = None;
        for e in input.recent.iter().filter(|e| e.age_s <= self.p.max_age_s) {
            // Plainly farther than the best so far: no square root needed.
            if best.is_some_and(|(_, b)| e.plainly_beyond(b + input.radius_mm)) {
                continue;
            }
            let d = e.range_mm() - input.radius_mm;
            // The bearing (an arctangent) only for a point that would be the nearest.
            if best.is_some_and(|(_, b)| d >= b) {
                continue;
            }
            let b = e.bearing_deg();
            if b >= lo && b <= hi {
                best = Some((e, d));
            }
        }
        best
    }
}

impl Behaviour for Follow {
    fn name(&self) -> &'static str {
        "follow"
    }

    fn phase(&self) -> Option<&'static str> {
        self.following.then_some(self.mode)
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, _now: f64) -> Desired {
        let mut d = Desired::new();
        self.following = false;
        if !self.p.enabled {
            return d;
        }
        let p = &self.p;
        let Some((echo, dist)) = self.nearest(input) else {
            return d;
        };
        if dist >= p.wall_range_mm {
            return d;
        }
        self.following = true;
        let lim = p.max_correction_deg.abs();
        let ahead = input.path_clearance(self.p.max_age_s, self.p.path_margin_mm);
        let room = if p.slow_mm > 0.0 {
            ((ahead - p.stop_mm) / p.slow_mm).clamp(0.0, 1.0)
        } else if ahead > p.stop_mm {
            1.0
        } else {
            0.0
        };
        // A straight wall beside the robot: steer on its line (accurate for a 30° beam too),
        // unless something ahead on the right is nearer than that line (a corner closing in).
        let wall =
            right_wall(input, p.transducers[0], p.transducers[1], p.wall_max_age_s).filter(|w| {
                let dw = w.centre_mm - input.radius_mm;
                w.yaw_deg.abs() <= p.max_wall_yaw_deg
                    && dw < p.wall_range_mm
                    && room >= 1.0
                    && !(echo.bearing_deg() > -70.0 && dist < dw - p.closing_mm)
            });
        // The same law either way: the line gives the bearing of its nearest point (abeam
        // when the robot runs parallel) and its distance.
        if let (Some(w), true) = (wall, p.line_heading) {
            // Along a line: an absolute heading, the line's direction plus an approach angle
            // (the `fixed` parallel follower's law), which does not drift between echoes.
            self.mode = "wall";
            let dw = w.centre_mm - input.radius_mm;
            let approach = (p.line_gain_deg_per_mm * (p.target_mm - dw))
                .clamp(-p.max_approach_deg, p.max_approach_deg);
            d.set_heading(w.dir_deg + approach, 1.0)
                .set_vel(p.max_speed_mm_s * room)
                .set_max_rot_vel(p.max_rot_vel_deg_s.abs());
            return d;
        }
        let (bearing, dist, approach_lim) = match wall {
            Some(w) => {
                self.mode = "wall";
                (
                    -90.0 - w.yaw_deg,
                    w.centre_mm - input.radius_mm,
                    p.max_approach_deg,
                )
            }
            None => {
                self.mode = "point";
                (echo.bearing_deg(), dist, lim)
            }
        };
        // Stopped by something in the path ahead (a corner met at a slant): turn left at
        // least `blocked_turn_deg`, whatever the side says.
        let approach = (p.distance_gain_deg_per_mm * (p.target_mm - dist))
            .clamp(-approach_lim.abs(), approach_lim.abs());
        let mut correction = (p.bearing_gain * (bearing + 90.0) + approach).clamp(-lim, lim);
        if room <= 0.0 {
            correction = correction.max(p.blocked_turn_deg.min(lim));
        }
        let turning = if lim > 0.0 {
            1.0 - (1.0 - p.turn_speed_share.clamp(0.0, 1.0)) * correction.abs() / lim
        } else {
            1.0
        };
        // A heading change, not a rotational velocity: a lower priority's heading request
        // would override a rotational velocity (ARIA's robot acts on deltaHeading first).
        if p.turn_gain_per_s > 0.0 {
            let top = p.max_rot_vel_deg_s.abs();
            d.set_vel(p.max_speed_mm_s * turning * room)
                .set_rot_vel((p.turn_gain_per_s * correction).clamp(-top, top));
        } else {
            d.set_vel(p.max_speed_mm_s * turning * room)
                .set_delta_heading(correction)
                .set_max_rot_vel(p.max_rot_vel_deg_s.abs());
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::desired::ChannelKind;
    use crate::controller::perception::Scripted;

    fn fire(p: &Perception) -> Desired {
        Follow::new(FollowParams::default()).fire(p, &Desired::new(), p.t_s)
    }

    fn rot(d: &Desired) -> f64 {
        d.value(ChannelKind::RotVel)
            .or(d.value(ChannelKind::DeltaHeading))
            .unwrap()
    }

    #[test]
    fn a_wall_abeam_at_the_target_is_followed_straight() {
        // 620 mm from the centre = 370 from the body (the target), straight abeam.
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0).recent(0.0, -620.0).build();
        let d = fire(&p);
        assert!(rot(&d).abs() < 1e-9);
        assert_eq!(d.value(ChannelKind::Vel), Some(200.0));
        // Too close: away (left); too far: toward (right).
        assert!(
            rot(&fire(
                &Scripted::at(0.0, 0.0, 0.0, 1.0).recent(0.0, -520.0).build()
            )) > 0.0
        );
        assert!(
            rot(&fire(
                &Scripted::at(0.0, 0.0, 0.0, 1.0).recent(0.0, -720.0).build()
            )) < 0.0
        );
    }

    #[test]
    fn a_point_falling_behind_is_orbited_and_one_ahead_turns_away() {
        // The end of a wall behind on the right: turn right round it.
        let behind = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .recent(-400.0, -500.0)
            .build();
        assert!(rot(&fire(&behind)) < -10.0);
        // A wall closing in ahead on the right: turn left, slower.
        let ahead = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .recent(450.0, -450.0)
            .build();
        let d = fire(&ahead);
        assert!(rot(&d) > 10.0);
        assert!(d.value(ChannelKind::Vel).unwrap() < 200.0);
        // A wall straight ahead, close: stop and turn left in place.
        let wall = Scripted::at(0.0, 0.0, 0.0, 1.0).recent(420.0, 0.0).build();
        let d = fire(&wall);
        assert_eq!(d.value(ChannelKind::Vel), Some(0.0));
        assert!(rot(&d) > 40.0);
        // Asked as a heading change instead when the turn gain is 0.
        let mut b = Follow::new(FollowParams {
            turn_gain_per_s: 0.0,
            ..FollowParams::default()
        });
        let d = b.fire(&wall, &Desired::new(), 1.0);
        assert!(d.value(ChannelKind::DeltaHeading).unwrap() > 40.0);
        assert_eq!(d.value(ChannelKind::MaxRotVel), Some(50.0));
    }

    #[test]
    fn nothing_near_or_too_old_leaves_it_to_find_wall() {
        assert!(fire(&Scripted::at(0.0, 0.0, 0.0, 1.0).build()).is_empty());
        assert!(fire(
            &Scripted::at(0.0, 0.0, 0.0, 1.0)
                .recent(0.0, -1500.0)
                .build()
        )
        .is_empty());
        // On the left only: not followed.
        assert!(fire(&Scripted::at(0.0, 0.0, 0.0, 1.0).recent(0.0, 600.0).build()).is_empty());
        let mut p = Scripted::at(0.0, 0.0, 0.0, 1.0).recent(0.0, -650.0).build();
        if let Some(e) = p.recent.first_mut() {
            e.age_s = 5.0;
        }
        assert!(fire(&p).is_empty());
        let mut off = Follow::new(FollowParams::off());
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0).recent(0.0, -650.0).build();
        assert!(off.fire(&p, &Desired::new(), 1.0).is_empty());
    }
}
