//! Parallel: right-wall following (thesis `ActionParallel`; digest §3.2).
//!
//! Thesis form ([`Measure::Sonar`], [`Steering::Thesis`]): `right` = mean of the raw ranges of
//! transducers 7 and 8 (integer, as the thesis's `int`s), speed = `speed_gain` × front
//! (capped at `max_speed_mm_s`). Outside the band the heading change is
//! `(target_mm − rightRange) · turn_gain_deg_per_mm` (rightRange from the polar right sector,
//! not from `right`); inside it the pair's difference aligns the robot: |s7 − s8|/2 ≤
//! `align_deadband_mm` straight, s7 > s8 (front farther) −`align_turn_deg`, else +. Nothing
//! at all when `right` ≥ `wall_range_mm`, or exactly on `band_high_mm` (the thesis code's
//! conditions leave that value out).
//!
//! The thesis band is on the *transducer* ranges, and transducers 7 and 8 sit 136 mm right
//! of the centre, so its 350–450 mm is 236–336 mm from the body (radius 250): 114 mm closer
//! than the "distance from the body" the thesis uses everywhere else.
//!
//! `fixed` form ([`Measure::Body`], [`Steering::Heading`]): the wall line through the two
//! echoes ([`super::right_wall`]) gives the distance from the body `d` and the wall's
//! direction; the behaviour asks for an absolute heading `wall direction +
//! clamp(approach_gain · (target − d), ±max_approach_deg)`, i.e. an approach angle
//! proportional to the distance error, so the lateral error decays smoothly (time constant
//! `1 / (v · gain)`) instead of the thesis's fixed-size nudges that oscillate through the
//! band. An absolute heading does not drift while the side transducers wait for their next
//! echo (every 320 ms on a real P3-DX). It stays out when the two echoes do not make a wall
//! (missing, older than `reading_max_age_s`, or more than `max_yaw_deg` off the heading:
//! the wall ended and one transducer sees past it).

use serde::{Deserialize, Serialize};

use super::{right_wall, Behaviour};
use crate::controller::desired::{Desired, MAX_STRENGTH};
use crate::controller::perception::Perception;

/// What the band is measured on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Mean of the raw transducer-7 and -8 ranges (thesis).
    Sonar,
    /// Perpendicular distance from the body to the wall line through their echoes.
    Body,
}

/// How the heading change is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Steering {
    /// The thesis's nudges.
    Thesis,
    /// An absolute heading: wall direction plus an approach angle.
    Heading,
}

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParallelParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority (thesis: 85).
    pub priority: i32,
    /// Lower edge of the band, mm (thesis: 350).
    pub band_low_mm: f64,
    /// Upper edge of the band, mm (thesis: 450).
    pub band_high_mm: f64,
    /// The distance aimed at, mm (thesis: 400).
    pub target_mm: f64,
    /// Follow only a wall closer than this, mm (thesis: 1000).
    pub wall_range_mm: f64,
    /// What the distance is measured on.
    pub measure: Measure,
    /// How the heading change is chosen.
    pub steering: Steering,
    /// Thesis steering outside the band: degrees per mm of error (thesis: 1/100).
    pub turn_gain_deg_per_mm: f64,
    /// Thesis steering inside the band: |s7 − s8|/2 up to this counts as parallel, mm.
    pub align_deadband_mm: f64,
    /// Thesis steering inside the band: the alignment nudge, degrees.
    pub align_turn_deg: f64,
    /// Heading steering: approach angle per mm of error, degrees.
    pub approach_gain_deg_per_mm: f64,
    /// Heading steering: the largest approach angle, degrees.
    pub max_approach_deg: f64,
    /// Heading steering: no wall if the echo line is more than this off the heading, deg.
    pub max_yaw_deg: f64,
    /// Echoes older than this are not used, s.
    pub reading_max_age_s: f64,
    /// Speed = this × front distance, per second (thesis: 0.22).
    pub speed_gain: f64,
    /// Top speed, mm/s (thesis: 200).
    pub max_speed_mm_s: f64,
    /// Front sector for the speed, degrees (thesis: −10..10).
    pub front_sector_deg: [f64; 2],
    /// Right sector for the thesis's turn amount, degrees (thesis: −100..−80).
    pub right_sector_deg: [f64; 2],
    /// The right-side transducer pair: front, rear (P3-DX: 7, 8).
    pub transducers: [u8; 2],
}

impl ParallelParams {
    /// The thesis code: `ActionParallel(350, 450, 2, 200)` at priority 85 (its turn amount,
    /// 2, is never used by `fire`).
    pub fn thesis() -> Self {
        Self {
            enabled: true,
            priority: 85,
            band_low_mm: 350.0,
            band_high_mm: 450.0,
            target_mm: 400.0,
            wall_range_mm: 1000.0,
            measure: Measure::Sonar,
            steering: Steering::Thesis,
            turn_gain_deg_per_mm: 0.01,
            align_deadband_mm: 5.0,
            align_turn_deg: 1.0,
            approach_gain_deg_per_mm: 0.15,
            max_approach_deg: 20.0,
            max_yaw_deg: 45.0,
            reading_max_age_s: 1.0,
            speed_gain: 0.22,
            max_speed_mm_s: 200.0,
            front_sector_deg: [-10.0, 10.0],
            right_sector_deg: [-100.0, -80.0],
            transducers: [7, 8],
        }
    }
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct Parallel {
    p: ParallelParams,
    phase: Option<&'static str>,
}

impl Parallel {
    /// Parallel with these parameters.
    pub fn new(p: ParallelParams) -> Self {
        Self { p, phase: None }
    }

    fn speed(&self, input: &Perception) -> f64 {
        (input.sector_body(self.p.front_sector_deg) * self.p.speed_gain).min(self.p.max_speed_mm_s)
    }

    /// The thesis's band logic on the distance `right`.
    fn thesis(&mut self, input: &Perception, right: f64, d: &mut Desired) {
        let p = &self.p;
        let [front_t, rear_t] = p.transducers;
        let (s1, s2) = (input.sonar(front_t), input.sonar(rear_t));
        let right_range = input.sector_body(p.right_sector_deg);
        let turn = (p.target_mm - right_range) * p.turn_gain_deg_per_mm;
        let speed = self.speed(input);
        let (low, high) = (p.band_low_mm, p.band_high_mm);
        if right <= low {
            self.phase = Some("too-close");
            d.set_delta_heading(turn).set_vel(speed);
        } else if right > high && right < p.wall_range_mm {
            self.phase = Some("too-far");
            d.set_delta_heading(turn).set_vel(speed);
        } else if right > low && right < high {
            // int((s7 − s8)/2), as the thesis.
            let diff = ((s1 - s2) / 2.0).trunc();
            self.phase = Some("band");
            let dh = if diff.abs() <= p.align_deadband_mm {
                0.0
            } else if s1 > s2 {
                -p.align_turn_deg
            } else {
                p.align_turn_deg
            };
            d.set_delta_heading(dh).set_vel(speed);
        }
    }

    fn heading(&mut self, input: &Perception, d: &mut Desired) {
        let p = &self.p;
        let [front_t, rear_t] = p.transducers;
        let Some(w) = right_wall(input, front_t, rear_t, p.reading_max_age_s) else {
            return;
        };
        let dist = match p.measure {
            Measure::Body => w.centre_mm - input.radius_mm,
            Measure::Sonar => (input.sonar(front_t) + input.sonar(rear_t)) / 2.0,
        };
        if dist >= p.wall_range_mm || w.yaw_deg.abs() > p.max_yaw_deg {
            return;
        }
        let lim = p.max_approach_deg.abs();
        let approach = ((p.target_mm - dist) * p.approach_gain_deg_per_mm).clamp(-lim, lim);
        self.phase = Some(if dist < p.band_low_mm {
            "too-close"
        } else if dist > p.band_high_mm {
            "too-far"
        } else {
            "band"
        });
        let speed = self.speed(input);
        d.set_heading(w.dir_deg + approach, MAX_STRENGTH)
            .set_vel(speed);
    }
}

impl Behaviour for Parallel {
    fn name(&self) -> &'static str {
        "parallel"
    }

    fn phase(&self) -> Option<&'static str> {
        self.phase
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, _now: f64) -> Desired {
        let mut d = Desired::new();
        self.phase = None;
        if !self.p.enabled {
            return d;
        }
        match self.p.steering {
            Steering::Thesis => {
                let [f, r] = self.p.transducers;
                let right = match self.p.measure {
                    Measure::Sonar => ((input.sonar(f) + input.sonar(r)) / 2.0).trunc(),
                    Measure::Body => match right_wall(input, f, r, self.p.reading_max_age_s) {
                        Some(w) => w.centre_mm - input.radius_mm,
                        None => return d,
                    },
                };
                self.thesis(input, right, &mut d);
            }
            Steering::Heading => self.heading(input, &mut d),
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::desired::ChannelKind;
    use crate::controller::perception::Scripted;

    /// A robot facing +x with the right pair reading `s7`, `s8` and the front clear.
    fn at(s7: f64, s8: f64) -> Perception {
        Scripted::at(0.0, 0.0, 0.0, 0.0)
            .sonar(7, s7)
            .sonar(8, s8)
            .sonar(3, 3000.0)
            .build()
    }

    fn fire(b: &mut Parallel, p: &Perception) -> Desired {
        let mut d = b.fire(p, &Desired::new(), 0.0);
        d.account_for_heading(p.pose.th_deg);
        d
    }

    #[test]
    fn thesis_band_logic() {
        let mut b = Parallel::new(ParallelParams::thesis());
        // Inside the band, parallel: straight on at top speed.
        let d = fire(&mut b, &at(400.0, 400.0));
        assert_eq!(d.value(ChannelKind::DeltaHeading), Some(0.0));
        assert_eq!(d.value(ChannelKind::Vel), Some(200.0));
        // Front farther from the wall than the rear: turn toward it, −1°.
        assert_eq!(
            fire(&mut b, &at(420.0, 400.0)).value(ChannelKind::DeltaHeading),
            Some(-1.0)
        );
        assert_eq!(
            fire(&mut b, &at(380.0, 400.0)).value(ChannelKind::DeltaHeading),
            Some(1.0)
        );
        // Too close (mean 300): away by (400 − rightRange)/100, rightRange = polar(−100, −80)
        // − 250 = distance of transducer 7's echo point (69, −436) from the centre − 250.
        let d = fire(&mut b, &at(300.0, 300.0));
        let rr = 69f64.hypot(436.0) - 250.0;
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - (400.0 - rr) / 100.0).abs() < 1e-9);
        // Too far (mean 600): toward the wall.
        assert!(
            fire(&mut b, &at(600.0, 600.0))
                .value(ChannelKind::DeltaHeading)
                .unwrap()
                < 0.0
        );
        // Exactly 450, and beyond 1000: the thesis code does nothing.
        assert!(fire(&mut b, &at(450.0, 450.0)).is_empty());
        assert!(fire(&mut b, &at(1000.0, 1100.0)).is_empty());
    }

    #[test]
    fn thesis_speed_follows_the_front() {
        let mut b = Parallel::new(ParallelParams::thesis());
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .sonar(7, 400.0)
            .sonar(8, 400.0)
            .point(0.0, 750.0)
            .build();
        let d = fire(&mut b, &p);
        assert!((d.value(ChannelKind::Vel).unwrap() - 0.22 * 500.0).abs() < 1e-9);
    }

    fn fixed() -> ParallelParams {
        ParallelParams {
            measure: Measure::Body,
            steering: Steering::Heading,
            ..ParallelParams::thesis()
        }
    }

    #[test]
    fn heading_steering_aims_by_the_distance_error() {
        let mut b = Parallel::new(fixed());
        // 400 mm readings: the wall is 536 from the centre, 286 from the body: 114 too close,
        // so aim 0.15 · 114 = 17.1° away from the wall direction (clamped at 20).
        let d = fire(&mut b, &at(400.0, 400.0));
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() - 17.1).abs() < 1e-6);
        // On target (body 400 = readings 514): straight along the wall.
        let d = fire(&mut b, &at(514.0, 514.0));
        assert!(d.value(ChannelKind::DeltaHeading).unwrap().abs() < 1e-6);
        // Far: toward it, clamped at 20°.
        let d = fire(&mut b, &at(800.0, 800.0));
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() + 20.0).abs() < 1e-6);
    }

    #[test]
    fn heading_steering_keeps_an_absolute_target_while_turning() {
        let mut b = Parallel::new(fixed());
        // Echoes taken at heading 0 on a wall along +x; then the robot has turned to 10°
        // before new echoes arrive: the target is still the wall direction, so −10 relative.
        let mut p = at(514.0, 514.0);
        p.pose.th_deg = 10.0;
        let d = fire(&mut b, &p);
        assert!((d.value(ChannelKind::DeltaHeading).unwrap() + 10.0).abs() < 1e-6);
    }

    #[test]
    fn heading_steering_stays_out_when_the_echoes_are_not_a_wall() {
        let mut b = Parallel::new(fixed());
        // The front transducer sees past the end of the wall.
        assert!(fire(&mut b, &at(2500.0, 514.0)).is_empty());
        // No wall within range.
        assert!(fire(&mut b, &at(1500.0, 1500.0)).is_empty());
    }
}
