//! Avoid front: the concave-corner turn (thesis §4, `ActionAvoidFront`; digest §3.3).
//!
//! When something is closer than `obstacle_mm` to the body in the front sector, turn left by
//! `base_turn_deg + z`, where `z` is the angle of the wall ahead from the two front
//! transducers 3 and 4 (each 10° off the axis): `z = atan((s4 − s3)/(s3 + s4) · tan b)`,
//! `b = 80°` (thesis eq. 4.4). With the wall's normal at angle φ to the robot axis the two
//! ranges are `D/cos(10° ∓ φ)`, so `(s4 − s3)/(s3 + s4) = tan 10° · tan φ`: `z` is φ, and
//! turning by `90° + φ` leaves the wall on the right, parallel.
//!
//! The thesis code takes `|s4 − s3|`, so it always turns by at least 90° (a wall nearer on the
//! right makes it over-turn by 2|z|), and it asks for the turn again every cycle while the
//! front is blocked, so the robot spins at its top rotational speed and overshoots when the
//! front clears. It never sets a speed, so the robot creeps on at whatever a lower priority
//! asks. The constructor's turn amount (95) is never used by its `fire`. The `fixed` preset
//! takes the signed angle (clamped to ±`max_wall_angle_deg`), holds one absolute target
//! heading per turn (re-aimed only if the front is still blocked when it gets there) and
//! turns in place; see [`AvoidFrontParams`].

use serde::{Deserialize, Serialize};

use super::Behaviour;
use crate::controller::desired::{Desired, MAX_STRENGTH};
use crate::controller::perception::Perception;
use p3d_protocol::units::fix_angle_deg;

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AvoidFrontParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority (thesis: 98).
    pub priority: i32,
    /// Turn when the front is closer than this to the body, mm (thesis: 400).
    pub obstacle_mm: f64,
    /// The front sector, degrees (thesis: −30..30).
    pub front_sector_deg: [f64; 2],
    /// Turn left by this plus the wall angle, degrees (thesis code: 90).
    pub base_turn_deg: f64,
    /// The angle `b` of eq. 4.4, degrees (thesis: 80).
    pub beam_angle_deg: f64,
    /// Use the signed wall angle (thesis code: false, it takes |s4 − s3|).
    pub signed_wall_angle: bool,
    /// Clamp the wall angle to ±this, degrees (thesis: 90, no clamp).
    pub max_wall_angle_deg: f64,
    /// Hold one target heading per turn instead of asking for the whole turn again every
    /// cycle (thesis: false).
    pub latch_turn: bool,
    /// A latched turn is done within this of its target, degrees.
    pub heading_done_deg: f64,
    /// Also ask for a speed while turning (thesis: false).
    pub set_speed: bool,
    /// That speed, mm/s.
    pub turn_speed_mm_s: f64,
}

impl AvoidFrontParams {
    /// The thesis code: `ActionAvoidFront(400, 95)` at priority 98.
    pub fn thesis() -> Self {
        Self {
            enabled: true,
            priority: 98,
            obstacle_mm: 400.0,
            front_sector_deg: [-30.0, 30.0],
            base_turn_deg: 90.0,
            beam_angle_deg: 80.0,
            signed_wall_angle: false,
            max_wall_angle_deg: 90.0,
            latch_turn: false,
            heading_done_deg: 3.0,
            set_speed: false,
            turn_speed_mm_s: 0.0,
        }
    }
}

/// The wall angle of eq. 4.4 from transducers 3 and 4, degrees; `signed: false` is the
/// thesis code's `|s4 − s3|`.
pub fn wall_angle_deg(s3: f64, s4: f64, beam_angle_deg: f64, signed: bool) -> f64 {
    let diff = if signed { s4 - s3 } else { (s4 - s3).abs() };
    let sum = s3 + s4;
    if sum <= 0.0 {
        return 0.0;
    }
    (beam_angle_deg.to_radians().tan() * diff)
        .atan2(sum)
        .to_degrees()
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct AvoidFront {
    p: AvoidFrontParams,
    target: Option<f64>,
}

impl AvoidFront {
    /// Avoid front with these parameters.
    pub fn new(p: AvoidFrontParams) -> Self {
        Self { p, target: None }
    }

    fn turn(&self, input: &Perception) -> f64 {
        let z = wall_angle_deg(
            input.sonar(3),
            input.sonar(4),
            self.p.beam_angle_deg,
            self.p.signed_wall_angle,
        );
        let lim = self.p.max_wall_angle_deg.abs();
        self.p.base_turn_deg + z.clamp(-lim, lim)
    }
}

impl Behaviour for AvoidFront {
    fn name(&self) -> &'static str {
        "avoid_front"
    }

    fn phase(&self) -> Option<&'static str> {
        self.target.map(|_| "turning")
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, _now: f64) -> Desired {
        let mut d = Desired::new();
        if !self.p.enabled {
            return d;
        }
        let blocked = input.sector_body(self.p.front_sector_deg) < self.p.obstacle_mm;
        let th = input.pose.th_deg;
        if !self.p.latch_turn {
            self.target = None;
            if blocked {
                d.set_delta_heading(self.turn(input));
            }
            return d;
        }
        if let Some(t) = self.target {
            if fix_angle_deg(t - th).abs() <= self.p.heading_done_deg {
                self.target = None;
            }
        }
        if self.target.is_none() && blocked {
            self.target = Some(fix_angle_deg(th + self.turn(input)));
        }
        if let Some(t) = self.target {
            d.set_heading(t, MAX_STRENGTH);
            if self.p.set_speed {
                d.set_vel(self.p.turn_speed_mm_s);
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::desired::ChannelKind;
    use crate::controller::perception::Scripted;

    /// Ranges of transducers 3 and 4 (at ±10°) to a wall whose normal is at `phi` degrees.
    fn ranges(d: f64, phi: f64) -> (f64, f64) {
        let r = |a: f64| d / (a - phi).to_radians().cos();
        (r(10.0), r(-10.0))
    }

    #[test]
    fn the_signed_angle_recovers_the_wall_orientation() {
        for phi in [-30.0, -10.0, 0.0, 5.0, 20.0] {
            let (s3, s4) = ranges(600.0, phi);
            let z = wall_angle_deg(s3, s4, 80.0, true);
            assert!((z - phi).abs() < 1e-6, "{phi}: {z}");
            // The thesis's unsigned form loses the side.
            let u = wall_angle_deg(s3, s4, 80.0, false);
            assert!((u - phi.abs()).abs() < 1e-6);
        }
    }

    fn blocked(phi: f64, th: f64) -> Perception {
        let (s3, s4) = ranges(300.0, phi);
        Scripted::at(0.0, 0.0, th, 0.0)
            .sonar(3, s3)
            .sonar(4, s4)
            .build()
    }

    #[test]
    fn thesis_turns_left_by_90_plus_the_unsigned_angle_every_cycle() {
        let mut b = AvoidFront::new(AvoidFrontParams::thesis());
        // A wall nearer on the right (normal at −20°): the thesis turns 110, not 70.
        let p = blocked(-20.0, 0.0);
        let d = b.fire(&p, &Desired::new(), 0.0);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 110.0).abs() < 1e-6);
        assert_eq!(d.value(ChannelKind::Vel), None, "no speed of its own");
        // Again next cycle, from wherever the robot is by then.
        let d = b.fire(&blocked(-20.0, 30.0), &Desired::new(), 0.1);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 110.0).abs() < 1e-6);
        // Clear ahead: nothing.
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0).sonar(3, 2000.0).build();
        assert!(b.fire(&p, &Desired::new(), 0.2).is_empty());
    }

    #[test]
    fn fixed_holds_one_signed_target_per_turn() {
        let mut p = AvoidFrontParams::thesis();
        p.signed_wall_angle = true;
        p.latch_turn = true;
        p.set_speed = true;
        p.max_wall_angle_deg = 45.0;
        let mut b = AvoidFront::new(p);
        let mut d = b.fire(&blocked(-20.0, 0.0), &Desired::new(), 0.0);
        d.account_for_heading(0.0);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 70.0).abs() < 1e-6);
        assert_eq!(d.value(ChannelKind::Vel), Some(0.0));
        // Part-way round, still blocked: the same absolute target.
        let mut d = b.fire(&blocked(-20.0, 40.0), &Desired::new(), 0.1);
        d.account_for_heading(40.0);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 30.0).abs() < 1e-6);
        // There, and the front is clear: done.
        let clear = Scripted::at(0.0, 0.0, 69.0, 0.2).build();
        assert!(b.fire(&clear, &Desired::new(), 0.2).is_empty());
        // There but still blocked: a new turn from here.
        let mut b2 = b.clone();
        b2.target = Some(70.0);
        let mut d = b2.fire(&blocked(0.0, 70.0), &Desired::new(), 0.3);
        d.account_for_heading(70.0);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 90.0).abs() < 1e-6);
    }
}
