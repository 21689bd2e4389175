//! ARIA's `ArActionStallRecover` with its defaults (protocol.md §6.3).
//!
//! When a wheel stalls it runs one manoeuvre of a fixed cycle of ten for up to
//! `cycles_to_move` cycles: translate at ±`speed_mm_s` and/or turn to ±`degrees_to_turn` from
//! the heading it had when it fired. A stall within `refire_window_s` of the previous one
//! advances to the next manoeuvre (the last one evidently did not help); otherwise the cycle
//! starts again at the first. Translation stops early once half the cycles are used and an
//! obstacle is within `obstacle_distance_mm` of the body in the direction of travel. It does
//! nothing while a higher priority already holds a motion channel at full strength, and
//! abandons a running manoeuvre then.
//!
//! p3d's choices where §6.3 is silent: a stall fires only when idle or on a new stall edge
//! while running (a robot pushing a wall stays stalled; re-firing every cycle would skip
//! through the whole cycle in a second); manoeuvres without a translation part hold the
//! robot still (`vel 0`), those without a turn hold the heading (`deltaHeading 0`), so lower
//! priorities cannot drive during a recovery.

use serde::{Deserialize, Serialize};

use super::Behaviour;
use crate::controller::desired::{ChannelKind, Desired, MAX_STRENGTH};
use crate::controller::perception::Perception;
use p3d_protocol::units::fix_angle_deg;

/// Parameters (ARIA's defaults in [`StallRecoverParams::aria`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StallRecoverParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority (thesis: 100).
    pub priority: i32,
    /// Stop translating when an obstacle is this close to the body, mm.
    pub obstacle_distance_mm: f64,
    /// Longest manoeuvre, cycles.
    pub cycles_to_move: u32,
    /// Translation speed, mm/s.
    pub speed_mm_s: f64,
    /// Turn, degrees.
    pub degrees_to_turn: f64,
    /// A stall this soon after the last one advances the manoeuvre, s.
    pub refire_window_s: f64,
    /// A turn is done within this of its target, degrees (ARIA's heading-done difference).
    pub heading_done_deg: f64,
}

impl StallRecoverParams {
    /// ARIA's defaults: 225 mm, 50 cycles, 150 mm/s, 45°, 5 s, 3°.
    pub fn aria() -> Self {
        Self {
            enabled: true,
            priority: 100,
            obstacle_distance_mm: 225.0,
            cycles_to_move: 50,
            speed_mm_s: 150.0,
            degrees_to_turn: 45.0,
            refire_window_s: 5.0,
            heading_done_deg: 3.0,
        }
    }
}

const BACK: u8 = 1;
const FORWARD: u8 = 2;
/// Turn toward the side chosen when firing.
const TURN: u8 = 4;
const LEFT: u8 = 8;
const RIGHT: u8 = 16;

/// ARIA's cycle of manoeuvres.
pub const SEQUENCE: [u8; 10] = [
    BACK | TURN,
    FORWARD | TURN,
    BACK,
    FORWARD,
    LEFT,
    RIGHT,
    BACK | LEFT,
    BACK | RIGHT,
    FORWARD | LEFT,
    FORWARD | RIGHT,
];

/// A running manoeuvre.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Running {
    doing: u8,
    cycles_left: u32,
    /// +1 forward, −1 back, 0 none (or done).
    direction: f64,
    /// Absolute target heading while the turn is not done.
    target: Option<f64>,
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct StallRecover {
    p: StallRecoverParams,
    running: Option<Running>,
    position: usize,
    last_fired: Option<f64>,
    was_stalled: bool,
}

impl StallRecover {
    /// A stall recovery with these parameters.
    pub fn new(p: StallRecoverParams) -> Self {
        Self {
            p,
            running: None,
            position: 0,
            last_fired: None,
            was_stalled: false,
        }
    }

    /// The manoeuvre in progress (bits of [`SEQUENCE`]), if any.
    pub fn doing(&self) -> Option<u8> {
        self.running.map(|r| r.doing)
    }

    /// Index into [`SEQUENCE`] of the last manoeuvre started.
    pub fn position(&self) -> usize {
        self.position
    }

    fn start(&mut self, input: &Perception, now: f64) {
        let advance = self
            .last_fired
            .is_some_and(|t| now - t <= self.p.refire_window_s);
        self.position = if advance {
            (self.position + 1) % SEQUENCE.len()
        } else {
            0
        };
        self.last_fired = Some(now);
        let doing = SEQUENCE.get(self.position).copied().unwrap_or(BACK | TURN);
        let side = if doing & LEFT != 0 {
            1.0
        } else if doing & RIGHT != 0 {
            -1.0
        } else if doing & TURN != 0 {
            turn_side(input)
        } else {
            0.0
        };
        let direction = if doing & BACK != 0 {
            -1.0
        } else if doing & FORWARD != 0 {
            1.0
        } else {
            0.0
        };
        self.running = Some(Running {
            doing,
            cycles_left: self.p.cycles_to_move,
            direction,
            target: (side != 0.0)
                .then(|| fix_angle_deg(input.pose.th_deg + side * self.p.degrees_to_turn)),
        });
    }
}

/// Left motor stalled: turn right; right stalled: turn left; both: toward the side with
/// more free space (the closest reading in (60, 120) against (−120, −60)).
fn turn_side(input: &Perception) -> f64 {
    match (input.stall_left, input.stall_right) {
        (true, false) => -1.0,
        (false, true) => 1.0,
        _ => {
            let left = input.polar(60.0, 120.0).range_mm;
            let right = input.polar(-120.0, -60.0).range_mm;
            if right > left {
                -1.0
            } else {
                1.0
            }
        }
    }
}

impl Behaviour for StallRecover {
    fn name(&self) -> &'static str {
        "stall_recover"
    }

    fn phase(&self) -> Option<&'static str> {
        self.running.map(|r| match r.doing {
            d if d == BACK | TURN => "back+turn",
            d if d == FORWARD | TURN => "forward+turn",
            BACK => "back",
            FORWARD => "forward",
            LEFT => "left",
            RIGHT => "right",
            d if d == BACK | LEFT => "back+left",
            d if d == BACK | RIGHT => "back+right",
            d if d == FORWARD | LEFT => "forward+left",
            _ => "forward+right",
        })
    }

    fn fire(&mut self, input: &Perception, current: &Desired, now: f64) -> Desired {
        let stalled = input.stalled();
        let edge = stalled && !self.was_stalled;
        self.was_stalled = stalled;
        if !self.p.enabled {
            return Desired::new();
        }
        let held = [
            ChannelKind::Vel,
            ChannelKind::DeltaHeading,
            ChannelKind::RotVel,
        ]
        .iter()
        .any(|k| current.get(*k).strength >= MAX_STRENGTH);
        if held {
            self.running = None;
            return Desired::new();
        }
        if stalled && (self.running.is_none() || edge) {
            self.start(input, now);
        }
        let Some(mut r) = self.running else {
            return Desired::new();
        };
        if r.cycles_left == 0 {
            self.running = None;
            return Desired::new();
        }
        let used = self.p.cycles_to_move - r.cycles_left;
        r.cycles_left -= 1;
        if r.direction != 0.0 && used >= self.p.cycles_to_move / 2 {
            let ahead = if r.direction > 0.0 {
                input.polar_body(-120.0, 120.0)
            } else {
                input.polar_body(120.0, -120.0)
            };
            if ahead < self.p.obstacle_distance_mm {
                r.direction = 0.0;
            }
        }
        if let Some(t) = r.target {
            if fix_angle_deg(t - input.pose.th_deg).abs() <= self.p.heading_done_deg {
                r.target = None;
            }
        }
        if r.direction == 0.0 && r.target.is_none() {
            self.running = None;
            return Desired::new();
        }
        self.running = Some(r);
        let mut d = Desired::new();
        d.set_vel(r.direction * self.p.speed_mm_s);
        match r.target {
            Some(t) => d.set_heading(t, MAX_STRENGTH),
            None => d.set_delta_heading(0.0),
        };
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::perception::Scripted;

    fn sr() -> StallRecover {
        StallRecover::new(StallRecoverParams::aria())
    }

    fn run(b: &mut StallRecover, p: &Perception, t: f64) -> Desired {
        let mut d = b.fire(p, &Desired::new(), t);
        d.account_for_heading(p.pose.th_deg);
        d
    }

    #[test]
    fn a_stall_starts_the_first_manoeuvre_back_and_turn_away_from_the_stalled_side() {
        let mut b = sr();
        // Left motor stalled: back off turning right (−45°).
        let p = Scripted::at(0.0, 0.0, 10.0, 1.0)
            .stalled(true, false)
            .build();
        let d = run(&mut b, &p, 1.0);
        assert_eq!(b.doing(), Some(BACK | TURN));
        assert_eq!(d.value(ChannelKind::Vel), Some(-150.0));
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() + 45.0).abs() < 1e-9);
        // Right stalled: turn left.
        let mut b = sr();
        let p = Scripted::at(0.0, 0.0, 10.0, 1.0)
            .stalled(false, true)
            .build();
        let d = run(&mut b, &p, 1.0);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 45.0).abs() < 1e-9);
    }

    #[test]
    fn both_stalled_turns_toward_the_freer_side() {
        let mut b = sr();
        // Something close on the left, nothing on the right: turn right.
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .stalled(true, true)
            .point(90.0, 400.0)
            .build();
        let d = run(&mut b, &p, 1.0);
        assert!(d.value(ChannelKind::DeltaHeading).unwrap() < 0.0);
        let mut b = sr();
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .stalled(true, true)
            .point(-90.0, 400.0)
            .build();
        let d = run(&mut b, &p, 1.0);
        assert!(d.value(ChannelKind::DeltaHeading).unwrap() > 0.0);
    }

    #[test]
    fn the_target_heading_is_kept_while_the_robot_turns_and_the_turn_ends_within_3_degrees() {
        let mut b = sr();
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .stalled(true, false)
            .build();
        run(&mut b, &p, 1.0);
        // Half-way round: still −45 absolute, so −25 relative.
        let p = Scripted::at(0.0, 0.0, -20.0, 1.1).build();
        let d = run(&mut b, &p, 1.1);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() + 25.0).abs() < 1e-9);
        // Within 3°: the turn is done, the back-off goes on with the heading held.
        let p = Scripted::at(0.0, 0.0, -43.0, 1.2).build();
        let d = run(&mut b, &p, 1.2);
        assert_eq!(d.value(ChannelKind::DeltaHeading), Some(0.0));
        assert_eq!(d.value(ChannelKind::Vel), Some(-150.0));
    }

    #[test]
    fn translation_runs_the_whole_manoeuvre_unless_an_obstacle_is_near_after_half() {
        let mut b = sr();
        let p0 = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .stalled(false, true)
            .build();
        run(&mut b, &p0, 0.0);
        // Something 100 mm behind the body from the start: ignored for the first 25 cycles.
        let behind = |t: f64| Scripted::at(0.0, 0.0, 45.0, t).point(180.0, 350.0).build();
        for i in 1..25 {
            let t = f64::from(i) * 0.1;
            let d = run(&mut b, &behind(t), t);
            assert_eq!(d.value(ChannelKind::Vel), Some(-150.0), "cycle {i}");
        }
        // Cycle 26 (25 used): the obstacle stops the translation; the turn is done too.
        let d = run(&mut b, &behind(2.5), 2.5);
        assert!(d.is_empty(), "{d:?}");
        assert_eq!(b.doing(), None);
    }

    #[test]
    fn the_manoeuvre_expires_after_50_cycles() {
        let mut b = sr();
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .stalled(false, true)
            .build();
        run(&mut b, &p, 0.0);
        // Never reaching the heading (it stays 0), nothing around: 50 cycles of back-off.
        let mut active = 1;
        for i in 1..80 {
            let t = f64::from(i) * 0.1;
            let p = Scripted::at(0.0, 0.0, 0.0, t).build();
            if !run(&mut b, &p, t).is_empty() {
                active += 1;
            }
        }
        assert_eq!(active, 50);
    }

    #[test]
    fn a_stall_within_5_s_advances_the_cycle_later_ones_restart_it() {
        let mut b = sr();
        let stalled = |t: f64| Scripted::at(0.0, 0.0, 0.0, t).stalled(true, true).build();
        let free = |t: f64| Scripted::at(0.0, 0.0, 0.0, t).build();
        run(&mut b, &stalled(0.0), 0.0);
        assert_eq!(b.position(), 0);
        // Still stalled: no re-fire while running.
        run(&mut b, &stalled(0.1), 0.1);
        assert_eq!(b.position(), 0);
        // Freed, then a new stall 2 s after the first: the next manoeuvre.
        run(&mut b, &free(0.2), 0.2);
        run(&mut b, &stalled(2.0), 2.0);
        assert_eq!(b.position(), 1);
        assert_eq!(b.doing(), Some(FORWARD | TURN));
        run(&mut b, &free(2.1), 2.1);
        let mut t = 2.2;
        for expect in 2..10 {
            run(&mut b, &stalled(t), t);
            assert_eq!(b.position(), expect);
            run(&mut b, &free(t + 0.1), t + 0.1);
            t += 1.0;
        }
        run(&mut b, &stalled(t), t);
        assert_eq!(b.position(), 0, "wraps round");
        // More than 5 s after the last: back to the first.
        run(&mut b, &free(t + 0.1), t + 0.1);
        run(&mut b, &stalled(t + 5.5), t + 5.5);
        assert_eq!(b.position(), 0);
        assert_eq!(b.doing(), Some(BACK | TURN));
    }

    #[test]
    fn pure_turns_hold_the_robot_still() {
        let mut b = sr();
        b.position = 3;
        b.last_fired = Some(0.0);
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0).stalled(true, true).build();
        let d = run(&mut b, &p, 1.0);
        assert_eq!(b.doing(), Some(LEFT));
        assert_eq!(d.value(ChannelKind::Vel), Some(0.0));
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 45.0).abs() < 1e-9);
    }

    #[test]
    fn a_full_strength_higher_priority_aborts_it() {
        let mut b = sr();
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0).stalled(true, true).build();
        run(&mut b, &p, 0.0);
        let mut above = Desired::new();
        above.set_rot_vel(10.0);
        assert!(b.fire(&p, &above, 0.1).is_empty());
        assert_eq!(b.doing(), None);
        let mut weak = Desired::new();
        weak.set(ChannelKind::Vel, 10.0, 0.5);
        assert!(
            !b.fire(&p, &weak, 0.2).is_empty(),
            "half strength does not stop it"
        );
    }
}
