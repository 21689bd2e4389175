//! Turn corner: around a convex corner (thesis `ActionTurnCorner`; digest §3.5).
//!
//! The corner is recognised as the thesis does: nothing within `distance_mm` of the body on
//! the right (−100..0) or in front (−30..30), but something within it behind on the right
//! (−180..−90): the wall just ended behind the robot.
//!
//! Thesis form ([`CornerMode::Thesis`]): ask for a `−turn_deg` (−178°) heading change every
//! cycle while that holds. Sent as HEAD, that spins the robot clockwise at its top rotational
//! speed on the spot (it asks for no speed, so it moves only at whatever a lower priority
//! asks), and the condition flickers as the spin moves the readings between sectors.
//!
//! `fixed` form ([`CornerMode::Arc`]): orbit the corner point.
//! * While the side pair sees the wall, remember its line and the last echo of the front
//!   transducer on it: the wall reaches at least that far. A corner counts only within
//!   `wall_memory_s` of last seeing the wall (a convex corner is the end of the wall being
//!   followed; without this, the first SIPs after connecting, which carry only a few
//!   readings, look like one).
//! * At the corner, its point is that last echo moved back by `corner_lead_mm` (a 30° beam
//!   keeps hearing the wall's end for a while after passing it; a ray does not).
//! * Then drive clockwise round that point at `arc_speed_mm_s` from odometry alone (the
//!   realistic sonar rarely hears a corner: its edges are seen obliquely and reflect the
//!   pulse away): the rotational velocity is the circle's `v/r`, plus `heading_gain` × the
//!   error from the heading that keeps the corner on the right, steered in or out by
//!   `orbit_gain` × (r − `arc_radius_mm`), where r is the distance to the corner point or
//!   to the nearest echo in `orbit_sector_deg`, whichever is closer (the sonar does hear the
//!   faces either side of the corner once it is round them).
//! * The orbit ends when the side pair sees a wall again within `reacquire_yaw_deg` of the
//!   heading (after at least `min_turn_deg`), when the front gets blocked, after
//!   `max_turn_deg` or `timeout_s`.

use serde::{Deserialize, Serialize};

use super::{along, right_wall, Behaviour};
use crate::controller::desired::Desired;
use crate::controller::perception::Perception;
use p3d_protocol::units::fix_angle_deg;

/// How the corner is turned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CornerMode {
    /// A −178° heading change every cycle while the corner condition holds.
    Thesis,
    /// A latched clockwise arc around the corner point.
    Arc,
}

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurnCornerParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority (thesis: 95).
    pub priority: i32,
    /// The corner condition's distance from the body, mm (thesis: 500).
    pub distance_mm: f64,
    /// Thesis mode: the heading change asked each cycle, degrees (thesis: 178, clockwise).
    pub turn_deg: f64,
    /// Right sector, degrees (thesis: −100..0).
    pub right_sector_deg: [f64; 2],
    /// Front sector, degrees (thesis: −30..30).
    pub front_sector_deg: [f64; 2],
    /// Rear-right sector, degrees (thesis: −180..−90).
    pub rear_sector_deg: [f64; 2],
    /// How the corner is turned.
    pub mode: CornerMode,
    /// Arc: speed, mm/s.
    pub arc_speed_mm_s: f64,
    /// Arc: distance to keep from the corner point, centre to corner, mm.
    pub arc_radius_mm: f64,
    /// Arc: heading correction toward the corner per mm beyond the radius, degrees.
    pub orbit_gain_deg_per_mm: f64,
    /// Arc: turn rate per degree of heading error, 1/s.
    pub heading_gain_per_s: f64,
    /// Arc: how far the last echo of the wall is taken to overshoot its end, mm.
    pub corner_lead_mm: f64,
    /// Arc: echoes in this sector closer than the corner point steer the orbit out, deg.
    pub orbit_sector_deg: [f64; 2],
    /// Arc: the largest rotational speed, deg/s.
    pub max_rot_vel_deg_s: f64,
    /// Arc: hand back to wall following when the side pair sees a wall this close to the
    /// heading, degrees.
    pub reacquire_yaw_deg: f64,
    /// Arc: …but not before this much of a turn, degrees.
    pub min_turn_deg: f64,
    /// Arc: give up after this much of a turn, degrees.
    pub max_turn_deg: f64,
    /// Arc: give up after this long, s.
    pub timeout_s: f64,
    /// Arc: the side transducer pair (front, rear) that reacquires the wall.
    pub transducers: [u8; 2],
    /// Arc: echoes older than this are not used, s.
    pub reading_max_age_s: f64,
    /// Arc: the corner must come within this of the side pair last seeing a wall, s.
    pub wall_memory_s: f64,
    /// Arc: a wall counts (for the memory and to end the arc) within this of the body, mm.
    pub wall_range_mm: f64,
}

impl TurnCornerParams {
    /// The thesis code: `ActionTurnCorner(500, 178)` at priority 95.
    pub fn thesis() -> Self {
        Self {
            enabled: true,
            priority: 95,
            distance_mm: 500.0,
            turn_deg: 178.0,
            right_sector_deg: [-100.0, 0.0],
            front_sector_deg: [-30.0, 30.0],
            rear_sector_deg: [-180.0, -90.0],
            mode: CornerMode::Thesis,
            arc_speed_mm_s: 150.0,
            arc_radius_mm: 650.0,
            orbit_gain_deg_per_mm: 0.1,
            heading_gain_per_s: 1.5,
            corner_lead_mm: 70.0,
            orbit_sector_deg: [-150.0, -30.0],
            max_rot_vel_deg_s: 40.0,
            reacquire_yaw_deg: 15.0,
            min_turn_deg: 30.0,
            max_turn_deg: 200.0,
            timeout_s: 20.0,
            transducers: [7, 8],
            reading_max_age_s: 0.5,
            wall_memory_s: 2.0,
            wall_range_mm: 1000.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Arc {
    since: f64,
    last_th: f64,
    turned: f64,
    /// The corner, global mm.
    centre: (f64, f64),
}

/// The wall last seen: a point on it, its direction, the farthest echo on it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Seen {
    at: f64,
    point: (f64, f64),
    dir_deg: f64,
    end: (f64, f64),
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct TurnCorner {
    p: TurnCornerParams,
    arc: Option<Arc>,
    seen: Option<Seen>,
}

impl TurnCorner {
    /// Turn corner with these parameters.
    pub fn new(p: TurnCornerParams) -> Self {
        Self {
            p,
            arc: None,
            seen: None,
        }
    }

    /// The thesis's corner condition.
    pub fn corner(&self, input: &Perception) -> bool {
        let d = self.p.distance_mm;
        input.sector_body(self.p.right_sector_deg) > d
            && input.sector_body(self.p.front_sector_deg) > d
            && input.sector_body(self.p.rear_sector_deg) < d
    }

    /// The corner point, global mm, of an orbit in progress.
    pub fn corner_point(&self) -> Option<(f64, f64)> {
        self.arc.map(|a| a.centre)
    }

    /// Remembers the wall the side pair sees and how far along it the front echo reaches.
    fn remember(&mut self, input: &Perception, now: f64) -> Option<super::WallEstimate> {
        let p = &self.p;
        let [f, r] = p.transducers;
        let wall = right_wall(input, f, r, p.reading_max_age_s)?;
        if wall.yaw_deg.abs() > 45.0 || wall.centre_mm - input.radius_mm >= p.wall_range_mm {
            return None;
        }
        let (front, rear) = (wall.front, wall.rear);
        let along_wall = |q: (f64, f64)| along(rear, wall.dir_deg, q);
        // Keep the farthest echo along this wall (it only grows while the robot drives on).
        let end = match self.seen {
            Some(old)
                if now - old.at <= p.wall_memory_s && along_wall(old.end) > along_wall(front) =>
            {
                old.end
            }
            _ => front,
        };
        self.seen = Some(Seen {
            at: now,
            point: rear,
            dir_deg: wall.dir_deg,
            end,
        });
        Some(wall)
    }

    fn arc(&mut self, input: &Perception, now: f64, d: &mut Desired) {
        let th = input.pose.th_deg;
        let wall = self.remember(input, now);
        let p = &self.p;
        if self.arc.is_none() && self.corner(input) {
            if let Some(seen) = self.seen.filter(|s| now - s.at <= p.wall_memory_s) {
                let (s, c) = seen.dir_deg.to_radians().sin_cos();
                // The end echo projected on the wall line, moved back by the lead.
                let t = along(seen.point, seen.dir_deg, seen.end) - p.corner_lead_mm;
                self.arc = Some(Arc {
                    since: now,
                    last_th: th,
                    turned: 0.0,
                    centre: (seen.point.0 + t * c, seen.point.1 + t * s),
                });
            }
        }
        let Some(mut a) = self.arc else {
            return;
        };
        // Clockwise turn so far, from the heading changes (no wrap trouble).
        a.turned -= fix_angle_deg(th - a.last_th);
        a.last_th = th;
        let back = a.turned >= p.min_turn_deg
            && wall.is_some_and(|w| w.yaw_deg.abs() <= p.reacquire_yaw_deg);
        let blocked = input.sector_body(p.front_sector_deg) < p.distance_mm;
        if back || blocked || a.turned >= p.max_turn_deg || now - a.since >= p.timeout_s {
            self.arc = None;
            return;
        }
        self.arc = Some(a);
        let (dx, dy) = (a.centre.0 - input.pose.x_mm, a.centre.1 - input.pose.y_mm);
        let r = dx.hypot(dy).max(1.0);
        // Anything heard closer on the right than the corner is thought to be wins.
        let heard = input.sector_body(p.orbit_sector_deg) + input.radius_mm;
        let lim = 30.0;
        let correction =
            (p.orbit_gain_deg_per_mm * (r.min(heard) - p.arc_radius_mm)).clamp(-lim, lim);
        // The corner on the right: heading = direction to it + 90°, less the correction.
        let want = dy.atan2(dx).to_degrees() + 90.0 - correction;
        let rate =
            -(p.arc_speed_mm_s / r).to_degrees() + p.heading_gain_per_s * fix_angle_deg(want - th);
        let top = p.max_rot_vel_deg_s.abs();
        d.set_vel(p.arc_speed_mm_s)
            .set_rot_vel(rate.clamp(-top, top));
    }
}

impl Behaviour for TurnCorner {
    fn name(&self) -> &'static str {
        "turn_corner"
    }

    fn phase(&self) -> Option<&'static str> {
        self.arc.map(|_| "arc")
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, now: f64) -> Desired {
        let mut d = Desired::new();
        if !self.p.enabled {
            return d;
        }
        match self.p.mode {
            CornerMode::Thesis => {
                if self.corner(input) {
                    d.set_delta_heading(-self.p.turn_deg);
                }
            }
            CornerMode::Arc => self.arc(input, now, &mut d),
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::desired::ChannelKind;
    use crate::controller::perception::Scripted;

    /// The wall ended: only a reading behind on the right, 650 mm from the centre.
    fn wall_ended(th: f64, t: f64) -> Perception {
        Scripted::at(0.0, 0.0, th, t).point(-120.0, 650.0).build()
    }

    #[test]
    fn the_corner_condition() {
        let b = TurnCorner::new(TurnCornerParams::thesis());
        assert!(b.corner(&wall_ended(0.0, 0.0)));
        // The wall still beside the robot: no corner.
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .point(-120.0, 650.0)
            .point(-90.0, 650.0)
            .build();
        assert!(!b.corner(&p));
        // Something ahead: not a convex corner.
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .point(-120.0, 650.0)
            .point(0.0, 700.0)
            .build();
        assert!(!b.corner(&p));
        // Nothing behind either: open space, not a corner.
        assert!(!b.corner(&Scripted::at(0.0, 0.0, 0.0, 0.0).build()));
    }

    #[test]
    fn thesis_asks_for_minus_178_every_cycle() {
        let mut b = TurnCorner::new(TurnCornerParams::thesis());
        let d = b.fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0);
        assert_eq!(d.value(ChannelKind::DeltaHeading), Some(-178.0));
        assert_eq!(d.value(ChannelKind::Vel), None);
    }

    fn arc_params() -> TurnCornerParams {
        TurnCornerParams {
            mode: CornerMode::Arc,
            ..TurnCornerParams::thesis()
        }
    }

    /// An arc-mode behaviour that was following a wall until a moment ago.
    fn following() -> TurnCorner {
        let mut b = TurnCorner::new(arc_params());
        let p = Scripted::at(0.0, 0.0, 0.0, -0.5)
            .sonar(7, 514.0)
            .sonar(8, 514.0)
            .build();
        assert!(b.fire(&p, &Desired::new(), -0.5).is_empty());
        b
    }

    #[test]
    fn arc_needs_a_wall_followed_just_before() {
        let mut b = TurnCorner::new(arc_params());
        assert!(b
            .fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0)
            .is_empty());
        let mut b = following();
        assert!(
            b.fire(&wall_ended(0.0, 3.0), &Desired::new(), 3.0)
                .is_empty(),
            "too long ago"
        );
        let mut b = following();
        assert!(!b
            .fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0)
            .is_empty());
    }

    #[test]
    fn arc_orbits_the_last_echo_less_the_lead() {
        let mut b = following();
        let d = b.fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0);
        // The wall's last front echo was at (69, −650); less the 70 mm lead: (−1, −650),
        // right beside the robot, 650 mm away: the plain circle, v/r clockwise.
        let (cx, cy) = b.corner_point().unwrap();
        assert!(
            (cx + 1.0).abs() < 1e-9 && (cy + 650.0).abs() < 1e-9,
            "{cx} {cy}"
        );
        assert_eq!(d.value(ChannelKind::Vel), Some(150.0));
        let circle = (150.0f64 / 650.0).to_degrees();
        assert!(
            (d.value(ChannelKind::RotVel).unwrap() + circle).abs() < 0.2,
            "{d:?}"
        );
        // Drifted 100 mm out, still heading along: aim 10° in, so turn harder.
        let p = Scripted::at(0.0, 100.0, 0.0, 0.1).build();
        let w = b
            .fire(&p, &Desired::new(), 0.1)
            .value(ChannelKind::RotVel)
            .unwrap();
        assert!(w < -circle - 10.0, "{w}");
        // Too close: turn less, or even the other way.
        let p = Scripted::at(0.0, -100.0, 0.0, 0.2).build();
        let w = b
            .fire(&p, &Desired::new(), 0.2)
            .value(ChannelKind::RotVel)
            .unwrap();
        assert!(w > -circle + 10.0, "{w}");
    }

    #[test]
    fn arc_ends_when_the_wall_is_back_the_front_blocks_or_enough_was_turned() {
        let mut b = following();
        b.fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0);
        // A wall along the new heading after a 90° turn: done.
        let p = Scripted::at(0.0, 0.0, -90.0, 5.0)
            .sonar(7, 514.0)
            .sonar(8, 514.0)
            .build();
        assert!(b.fire(&p, &Desired::new(), 5.0).is_empty());
        // The same sight after only 20° is not enough (30° are).
        let mut b = following();
        b.fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0);
        let p = Scripted::at(0.0, 0.0, -20.0, 1.0)
            .sonar(7, 514.0)
            .sonar(8, 514.0)
            .build();
        assert!(!b.fire(&p, &Desired::new(), 1.0).is_empty());
        // Front blocked: hand over to avoid-front.
        let p = Scripted::at(0.0, 0.0, -30.0, 1.1).point(0.0, 600.0).build();
        assert!(b.fire(&p, &Desired::new(), 1.1).is_empty());
        // Turned past the maximum (in steps, so the wrap is followed).
        let mut b = following();
        b.fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0);
        let mut th = 0.0;
        let mut ended_at = None;
        for i in 1..40 {
            th = fix_angle_deg(th - 10.0);
            let p = Scripted::at(0.0, 0.0, th, f64::from(i) * 0.1).build();
            if b.fire(&p, &Desired::new(), f64::from(i) * 0.1).is_empty() {
                ended_at = Some(i);
                break;
            }
        }
        assert_eq!(ended_at, Some(20), "200° in 10° steps");
    }
}
