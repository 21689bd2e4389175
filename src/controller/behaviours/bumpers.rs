//! ARIA's `ArActionBumpers` with its defaults (protocol.md §6.4).
//!
//! A front bump while moving forward (or a rear bump while moving backward) starts a
//! two-part manoeuvre: back off (drive forward after a rear hit) at `back_off_speed_mm_s`
//! with the heading held for `back_off_time_s` — at speed 0 if the bumper facing the
//! back-off direction gets pressed too — then turn in place toward a heading chosen from
//! which segments were hit, for at most `turn_time_s` or until within `heading_done_deg`.
//!
//! Bump bits only reach this behaviour for rings that count: the client honours a ring the
//! parameter file enables or that CONFIG reports (a bare `p3dx.p` enables neither, so on a
//! robot whose CONFIG reports no segments the behaviour never fires, as in ARIA).

use serde::{Deserialize, Serialize};

use super::Behaviour;
use crate::controller::desired::{Desired, MAX_STRENGTH};
use crate::controller::perception::Perception;
use p3d_protocol::units::fix_angle_deg;

/// Parameters (ARIA's defaults in [`BumpersParams::aria`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpersParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority (thesis: 99).
    pub priority: i32,
    /// Back-off speed, mm/s.
    pub back_off_speed_mm_s: f64,
    /// How long to back off, s.
    pub back_off_time_s: f64,
    /// Longest turn afterwards, s.
    pub turn_time_s: f64,
    /// The angle the bump ring spans, degrees (`ArBumpers` angleRange).
    pub turn_range_deg: f64,
    /// Bumps count only above this speed in their direction, mm/s.
    pub trigger_speed_mm_s: f64,
    /// The turn is done within this of its target, degrees.
    pub heading_done_deg: f64,
}

impl BumpersParams {
    /// ARIA's defaults: 100 mm/s for 3 s, turn up to 3 s, 135° ring, 25 mm/s, 3°.
    pub fn aria() -> Self {
        Self {
            enabled: true,
            priority: 99,
            back_off_speed_mm_s: 100.0,
            back_off_time_s: 3.0,
            turn_time_s: 3.0,
            turn_range_deg: 135.0,
            trigger_speed_mm_s: 25.0,
            heading_done_deg: 3.0,
        }
    }
}

/// How far to turn after a hit on `pressed` (bit i = segment i of `segments`), degrees
/// (+ = left): each segment sits at `i·R/n + R/2n − R/2` (R = `range_deg`), the mean `avg` of
/// the pressed ones gives `sign(avg)·(R/2 − |avg|)`, and a centred hit (`avg = 0`) `+R/2`. A
/// hit far to one side needs only a small turn away; a head-on hit the largest.
pub fn turn_amount(pressed: u8, segments: u8, range_deg: f64) -> f64 {
    let n = f64::from(segments.max(1));
    let half = range_deg / 2.0;
    let angles: Vec<f64> = (0..segments.min(8))
        .filter(|i| pressed & (1u8 << i) != 0)
        .map(|i| f64::from(i) * range_deg / n + half / n - half)
        .collect();
    if angles.is_empty() {
        return 0.0;
    }
    let avg = angles.iter().sum::<f64>() / angles.len() as f64;
    if avg == 0.0 {
        half
    } else {
        avg.signum() * (half - avg.abs())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Idle,
    /// Backing off (`forward` after a rear hit) since `since`, then turning to `target`.
    BackOff {
        since: f64,
        forward: bool,
        target: f64,
    },
    Turn {
        since: f64,
        target: f64,
    },
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct Bumpers {
    p: BumpersParams,
    state: State,
}

impl Bumpers {
    /// Bumpers with these parameters.
    pub fn new(p: BumpersParams) -> Self {
        Self {
            p,
            state: State::Idle,
        }
    }

    /// The target heading of a manoeuvre in progress.
    pub fn target(&self) -> Option<f64> {
        match self.state {
            State::Idle => None,
            State::BackOff { target, .. } | State::Turn { target, .. } => Some(target),
        }
    }
}

impl Behaviour for Bumpers {
    fn name(&self) -> &'static str {
        "bumpers"
    }

    fn phase(&self) -> Option<&'static str> {
        match self.state {
            State::Idle => None,
            State::BackOff { .. } => Some("back-off"),
            State::Turn { .. } => Some("turn"),
        }
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, now: f64) -> Desired {
        if !self.p.enabled {
            return Desired::new();
        }
        let b = input.bumpers;
        let th = input.pose.th_deg;
        if self.state == State::Idle {
            let range = self.p.turn_range_deg;
            if b.front != 0 && input.vel_mm_s > self.p.trigger_speed_mm_s {
                let turn = turn_amount(b.front, b.front_segments, range);
                self.state = State::BackOff {
                    since: now,
                    forward: false,
                    target: fix_angle_deg(th + turn),
                };
            } else if b.rear != 0 && input.vel_mm_s < -self.p.trigger_speed_mm_s {
                let turn = turn_amount(b.rear, b.rear_segments, range);
                self.state = State::BackOff {
                    since: now,
                    forward: true,
                    target: fix_angle_deg(th - turn),
                };
            }
        }
        if let State::BackOff { since, target, .. } = self.state {
            if now - since >= self.p.back_off_time_s {
                self.state = State::Turn { since: now, target };
            }
        }
        if let State::Turn { since, target } = self.state {
            let done = fix_angle_deg(target - th).abs() <= self.p.heading_done_deg;
            if done || now - since >= self.p.turn_time_s {
                self.state = State::Idle;
            }
        }
        let mut d = Desired::new();
        match self.state {
            State::Idle => {}
            State::BackOff { forward, .. } => {
                // Blocked in the back-off direction too: stay put, keep the heading.
                let blocked = if forward { b.front != 0 } else { b.rear != 0 };
                let speed = match (blocked, forward) {
                    (true, _) => 0.0,
                    (false, true) => self.p.back_off_speed_mm_s,
                    (false, false) => -self.p.back_off_speed_mm_s,
                };
                d.set_vel(speed).set_delta_heading(0.0);
            }
            State::Turn { target, .. } => {
                d.set_vel(0.0).set_heading(target, MAX_STRENGTH);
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

    #[test]
    fn turn_amount_follows_the_aria_formula() {
        // Five segments at −54, −27, 0, 27, 54 (segment 0 is the left-most: ArBumpers places
        // front segment i at −(angle)).
        assert_eq!(
            turn_amount(0b00100, 5, 135.0),
            67.5,
            "centre hit: the full turn"
        );
        assert!((turn_amount(0b00001, 5, 135.0) + 13.5).abs() < 1e-9);
        assert!((turn_amount(0b10000, 5, 135.0) - 13.5).abs() < 1e-9);
        assert!((turn_amount(0b00010, 5, 135.0) + 40.5).abs() < 1e-9);
        // Two segments: their mean, (−54 − 27)/2 = −40.5 → −27.
        assert!((turn_amount(0b00011, 5, 135.0) + 27.0).abs() < 1e-9);
        // Symmetric hits average to 0: the full turn left.
        assert_eq!(turn_amount(0b10001, 5, 135.0), 67.5);
        assert_eq!(turn_amount(0, 5, 135.0), 0.0);
    }

    fn fire(b: &mut Bumpers, p: &Perception, t: f64) -> Desired {
        let mut d = b.fire(p, &Desired::new(), t);
        d.account_for_heading(p.pose.th_deg);
        d
    }

    #[test]
    fn a_front_hit_backs_off_for_3_s_then_turns_for_at_most_3_s() {
        let mut b = Bumpers::new(BumpersParams::aria());
        let hit = Scripted::at(0.0, 0.0, 0.0, 10.0)
            .moving(200.0, 0.0)
            .bumped(0b00100, 0)
            .build();
        let d = fire(&mut b, &hit, 10.0);
        assert_eq!(d.value(ChannelKind::Vel), Some(-100.0));
        assert_eq!(d.value(ChannelKind::DeltaHeading), Some(0.0));
        assert_eq!(b.target(), Some(67.5));
        for i in 1..30 {
            let t = 10.0 + f64::from(i) * 0.1;
            let p = Scripted::at(0.0, 0.0, 0.0, t).moving(-100.0, 0.0).build();
            assert_eq!(fire(&mut b, &p, t).value(ChannelKind::Vel), Some(-100.0));
        }
        // 3 s later: turn in place to heading + 67.5.
        let p = Scripted::at(0.0, 0.0, 0.0, 13.0).build();
        let d = fire(&mut b, &p, 13.0);
        assert_eq!(d.value(ChannelKind::Vel), Some(0.0));
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 67.5).abs() < 1e-9);
        // Never getting there: given up 3 s after the turn began.
        let p = Scripted::at(0.0, 0.0, 10.0, 15.9).build();
        assert!(!fire(&mut b, &p, 15.9).is_empty());
        let p = Scripted::at(0.0, 0.0, 10.0, 16.0).build();
        assert!(fire(&mut b, &p, 16.0).is_empty());
    }

    #[test]
    fn the_turn_ends_within_3_degrees() {
        let mut b = Bumpers::new(BumpersParams::aria());
        let hit = Scripted::at(0.0, 0.0, 90.0, 0.0)
            .moving(100.0, 0.0)
            .bumped(0b00001, 0)
            .build();
        fire(&mut b, &hit, 0.0);
        assert_eq!(b.target(), Some(76.5));
        let p = Scripted::at(0.0, 0.0, 90.0, 3.0).build();
        assert!(!fire(&mut b, &p, 3.0).is_empty());
        let p = Scripted::at(0.0, 0.0, 78.0, 3.5).build();
        assert!(fire(&mut b, &p, 3.5).is_empty());
    }

    #[test]
    fn a_rear_hit_drives_forward_and_turns_the_other_way() {
        let mut b = Bumpers::new(BumpersParams::aria());
        let hit = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .moving(-100.0, 0.0)
            .bumped(0, 0b00001)
            .build();
        let d = fire(&mut b, &hit, 0.0);
        assert_eq!(d.value(ChannelKind::Vel), Some(100.0));
        assert_eq!(b.target(), Some(13.5), "heading − (−13.5)");
    }

    #[test]
    fn bumps_count_only_when_moving_toward_them() {
        let mut b = Bumpers::new(BumpersParams::aria());
        for (vel, front, rear) in [(20.0, 1, 0), (-100.0, 1, 0), (100.0, 0, 1), (-20.0, 0, 1)] {
            let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
                .moving(vel, 0.0)
                .bumped(front, rear)
                .build();
            assert!(fire(&mut b, &p, 0.0).is_empty(), "{vel} {front} {rear}");
        }
    }

    #[test]
    fn backing_into_something_stops_the_back_off() {
        let mut b = Bumpers::new(BumpersParams::aria());
        let hit = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .moving(200.0, 0.0)
            .bumped(0b00100, 0)
            .build();
        fire(&mut b, &hit, 0.0);
        let p = Scripted::at(0.0, 0.0, 0.0, 0.5)
            .moving(-100.0, 0.0)
            .bumped(0, 0b00100)
            .build();
        assert_eq!(fire(&mut b, &p, 0.5).value(ChannelKind::Vel), Some(0.0));
    }
}
