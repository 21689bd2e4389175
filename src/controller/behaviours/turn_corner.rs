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
//! `fixed` form ([`CornerMode::Arc`]): once recognised, drive a clockwise arc around the
//! corner: `arc_speed_mm_s` with the rotational velocity `v/R` for `R = arc_radius_mm` (the
//! wanted distance from the centre to the corner), corrected by `orbit_gain` × how much the
//! nearest echo on the right half is farther than `R`, so the robot orbits the corner point at
//! the following distance whatever the delay of the sonar that noticed it. The arc ends when
//! the side pair sees a wall again within `reacquire_yaw_deg` of the heading (after at least
//! `min_turn_deg`), when the front gets blocked, after `max_turn_deg` or `timeout_s`.

use serde::{Deserialize, Serialize};

use super::{right_wall, Behaviour};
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
    /// Arc: extra clockwise turn rate per mm the corner is farther than the radius, deg/s.
    pub orbit_gain_deg_s_per_mm: f64,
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
            orbit_gain_deg_s_per_mm: 0.05,
            max_rot_vel_deg_s: 40.0,
            reacquire_yaw_deg: 15.0,
            min_turn_deg: 45.0,
            max_turn_deg: 200.0,
            timeout_s: 20.0,
            transducers: [7, 8],
            reading_max_age_s: 0.5,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Arc {
    since: f64,
    last_th: f64,
    turned: f64,
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct TurnCorner {
    p: TurnCornerParams,
    arc: Option<Arc>,
}

impl TurnCorner {
    /// Turn corner with these parameters.
    pub fn new(p: TurnCornerParams) -> Self {
        Self { p, arc: None }
    }

    /// The thesis's corner condition.
    pub fn corner(&self, input: &Perception) -> bool {
        let d = self.p.distance_mm;
        input.sector_body(self.p.right_sector_deg) > d
            && input.sector_body(self.p.front_sector_deg) > d
            && input.sector_body(self.p.rear_sector_deg) < d
    }

    fn arc(&mut self, input: &Perception, now: f64, d: &mut Desired) {
        let p = &self.p;
        let th = input.pose.th_deg;
        if self.arc.is_none() && self.corner(input) {
            self.arc = Some(Arc {
                since: now,
                last_th: th,
                turned: 0.0,
            });
        }
        let Some(mut a) = self.arc else {
            return;
        };
        // Clockwise turn so far, from the heading changes (no wrap trouble).
        a.turned -= fix_angle_deg(th - a.last_th);
        a.last_th = th;
        let [f, r] = p.transducers;
        let back = a.turned >= p.min_turn_deg
            && right_wall(input, f, r, p.reading_max_age_s)
                .is_some_and(|w| w.yaw_deg.abs() <= p.reacquire_yaw_deg);
        let blocked = input.sector_body(p.front_sector_deg) < p.distance_mm;
        if back || blocked || a.turned >= p.max_turn_deg || now - a.since >= p.timeout_s {
            self.arc = None;
            return;
        }
        self.arc = Some(a);
        let radius = p.arc_radius_mm.max(1.0);
        let nearest = input.polar(-180.0, 0.0).range_mm;
        let rate = (p.arc_speed_mm_s / radius).to_degrees()
            + p.orbit_gain_deg_s_per_mm * (nearest - radius);
        let rate = rate.clamp(0.0, p.max_rot_vel_deg_s.abs());
        d.set_vel(p.arc_speed_mm_s).set_rot_vel(-rate);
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

    #[test]
    fn arc_orbits_at_the_radius_and_turns_harder_when_farther() {
        let mut b = TurnCorner::new(arc_params());
        let d = b.fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0);
        let base = (150.0f64 / 650.0).to_degrees();
        assert_eq!(d.value(ChannelKind::Vel), Some(150.0));
        assert!((d.value(ChannelKind::RotVel).unwrap() + base).abs() < 1e-9);
        // Latched: the condition no longer holds (the corner is now to the side), yet the
        // arc goes on, turning harder because the corner is 100 mm farther than wanted.
        let p = Scripted::at(0.0, 0.0, -10.0, 0.1).point(-90.0, 750.0).build();
        let d = b.fire(&p, &Desired::new(), 0.1);
        assert!((d.value(ChannelKind::RotVel).unwrap() + base + 5.0).abs() < 1e-9);
    }

    #[test]
    fn arc_ends_when_the_wall_is_back_the_front_blocks_or_enough_was_turned() {
        let mut b = TurnCorner::new(arc_params());
        b.fire(&wall_ended(0.0, 0.0), &Desired::new(), 0.0);
        // A wall along the new heading after a 90° turn: done.
        let p = Scripted::at(0.0, 0.0, -90.0, 5.0)
            .sonar(7, 514.0)
            .sonar(8, 514.0)
            .build();
        assert!(b.fire(&p, &Desired::new(), 5.0).is_empty());
        // The same sight after only 20° is not enough.
        let mut b = TurnCorner::new(arc_params());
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
        let mut b = TurnCorner::new(arc_params());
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
