//! Find wall (thesis `ActionFindWall`; digest §3.1): the lowest-priority wish, which moves
//! the robot whenever nothing above it has an opinion.
//!
//! A state machine; the thesis code keeps its state in one `myTurning` flag and its printed
//! listing has lost some braces, so this follows the digest's description of its intent:
//! 1. **search**: no wall within `wall_range_mm` on the right: rotate counter-clockwise
//!    `step_deg` per cycle, in place, until the front (−10..10) is the nearest reading
//!    anywhere (1..0);
//! 2. **approach**: drive straight at it at `speed_gain` × front (capped at `max_speed_mm_s`)
//!    until it is `stop_mm` from the body;
//! 3. **align**: rotate counter-clockwise in place until the right (−100..−80) is the nearest
//!    reading: the wall is on the right, parallel, and wall following (higher priority)
//!    takes over;
//! 4. then **cruise**: straight on at the same speed law, so the robot keeps moving when the
//!    wall followers are silent (a gap, a convex corner); a wall ahead closer than `stop_mm`
//!    starts another align.
//!
//! "Is the nearest" is `range ≤ nearest + equal_tolerance_mm` (thesis: `<=`, tolerance 0).
//! The robot starts in search only when there is no wall on its right; otherwise it cruises.
//! That is decided after `settle_s` of holding still (thesis: 0, deciding on the very first
//! SIP, when the sonar buffer is still empty and every direction looks open).

use serde::{Deserialize, Serialize};

use super::Behaviour;
use crate::controller::desired::Desired;
use crate::controller::perception::Perception;

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FindWallParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority (thesis: 70).
    pub priority: i32,
    /// Top speed, mm/s (thesis: 200).
    pub max_speed_mm_s: f64,
    /// Speed = this × front distance, per second (thesis: 0.22).
    pub speed_gain: f64,
    /// Stop this far from the wall ahead, body distance, mm (thesis: 400).
    pub stop_mm: f64,
    /// Rotation per cycle while searching and aligning, degrees (thesis: 5).
    pub step_deg: f64,
    /// A wall this close on the right means no search is needed, mm (thesis: 1000).
    pub wall_range_mm: f64,
    /// "Equal to the nearest" tolerance, mm (thesis: 0).
    pub equal_tolerance_mm: f64,
    /// Front sector, degrees (thesis: −10..10).
    pub front_sector_deg: [f64; 2],
    /// Right sector, degrees (thesis: −100..−80).
    pub right_sector_deg: [f64; 2],
    /// "Anywhere", degrees (thesis: 1..0, ARIA's all-around idiom).
    pub all_sector_deg: [f64; 2],
    /// Hold still this long before deciding whether to search, s (thesis: 0).
    pub settle_s: f64,
}

impl FindWallParams {
    /// The thesis code: `ActionFindWall(200, 400)` at priority 70.
    pub fn thesis() -> Self {
        Self {
            enabled: true,
            priority: 70,
            max_speed_mm_s: 200.0,
            speed_gain: 0.22,
            stop_mm: 400.0,
            step_deg: 5.0,
            wall_range_mm: 1000.0,
            equal_tolerance_mm: 0.0,
            front_sector_deg: [-10.0, 10.0],
            right_sector_deg: [-100.0, -80.0],
            all_sector_deg: [1.0, 0.0],
            settle_s: 0.0,
        }
    }
}

/// Where the search is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Not started: decided at the first cycle.
    Start,
    /// Rotating until the front is the nearest.
    Search,
    /// Driving at the wall.
    Approach,
    /// Rotating until the right is the nearest.
    Align,
    /// Straight on.
    Cruise,
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct FindWall {
    p: FindWallParams,
    state: Phase,
    since: Option<f64>,
}

impl FindWall {
    /// Find wall with these parameters.
    pub fn new(p: FindWallParams) -> Self {
        Self {
            p,
            state: Phase::Start,
            since: None,
        }
    }

    /// The current phase.
    pub fn state(&self) -> Phase {
        self.state
    }
}

impl Behaviour for FindWall {
    fn name(&self) -> &'static str {
        "find_wall"
    }

    fn phase(&self) -> Option<&'static str> {
        Some(match self.state {
            Phase::Start => "start",
            Phase::Search => "search",
            Phase::Approach => "approach",
            Phase::Align => "align",
            Phase::Cruise => "cruise",
        })
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, now: f64) -> Desired {
        let mut d = Desired::new();
        if !self.p.enabled {
            return d;
        }
        let since = *self.since.get_or_insert(now);
        let p = &self.p;
        let nearest = input.sector_body(p.all_sector_deg) + p.equal_tolerance_mm;
        let front = input.sector_body(p.front_sector_deg);
        let right = input.sector_body(p.right_sector_deg);
        let speed = (front * p.speed_gain).min(p.max_speed_mm_s);
        if self.state == Phase::Start {
            if now - since < p.settle_s {
                d.set_vel(0.0).set_delta_heading(0.0);
                return d;
            }
            self.state = if right < p.wall_range_mm {
                Phase::Cruise
            } else {
                Phase::Search
            };
        }
        if self.state == Phase::Search && front <= nearest {
            self.state = Phase::Approach;
        }
        if matches!(self.state, Phase::Approach | Phase::Cruise) && front <= p.stop_mm {
            self.state = Phase::Align;
        }
        if self.state == Phase::Align && right <= nearest {
            self.state = Phase::Cruise;
        }
        match self.state {
            Phase::Search | Phase::Align => {
                d.set_vel(0.0).set_delta_heading(p.step_deg);
            }
            Phase::Approach | Phase::Cruise => {
                d.set_vel(speed).set_delta_heading(0.0);
            }
            Phase::Start => {}
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::desired::ChannelKind;
    use crate::controller::perception::Scripted;

    fn step(b: &mut FindWall, p: &Perception) -> (Phase, Option<f64>, Option<f64>) {
        let d = b.fire(p, &Desired::new(), 0.0);
        (
            b.state(),
            d.value(ChannelKind::Vel),
            d.value(ChannelKind::DeltaHeading),
        )
    }

    // Points "ahead" sit at −2°: ARIA's all-around idiom (1, 0) leaves out bearings in
    // [0°, 1°], so a reading exactly ahead would not count as "anywhere".
    #[test]
    fn search_approach_align_cruise() {
        let mut b = FindWall::new(FindWallParams::thesis());
        // Open room, the nearest wall on the left: rotate CCW in place.
        let left = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .point(90.0, 2000.0)
            .point(-2.0, 3000.0)
            .build();
        assert_eq!(step(&mut b, &left), (Phase::Search, Some(0.0), Some(5.0)));
        // Now facing it: approach at 0.22 × 1750, capped at 200.
        let facing = Scripted::at(0.0, 0.0, 90.0, 1.0)
            .point(-2.0, 2000.0)
            .build();
        assert_eq!(
            step(&mut b, &facing),
            (Phase::Approach, Some(200.0), Some(0.0))
        );
        let near = Scripted::at(0.0, 0.0, 90.0, 2.0).point(-2.0, 900.0).build();
        let (_, v, _) = step(&mut b, &near);
        assert!((v.unwrap() - 0.22 * 650.0).abs() < 1e-9);
        // 400 from the body: stop and rotate until the wall is on the right.
        let stop = Scripted::at(0.0, 0.0, 90.0, 3.0).point(-2.0, 640.0).build();
        assert_eq!(step(&mut b, &stop), (Phase::Align, Some(0.0), Some(5.0)));
        let half = Scripted::at(0.0, 0.0, 135.0, 4.0)
            .point(-45.0, 640.0)
            .build();
        assert_eq!(step(&mut b, &half).0, Phase::Align);
        let aligned = Scripted::at(0.0, 0.0, 180.0, 5.0)
            .point(-90.0, 640.0)
            .point(-2.0, 3000.0)
            .build();
        assert_eq!(
            step(&mut b, &aligned),
            (Phase::Cruise, Some(200.0), Some(0.0))
        );
    }

    #[test]
    fn settling_holds_still_before_deciding() {
        let mut b = FindWall::new(FindWallParams {
            settle_s: 1.0,
            ..FindWallParams::thesis()
        });
        let empty = |t: f64| Scripted::at(0.0, 0.0, 0.0, t).build();
        let d = b.fire(&empty(0.0), &Desired::new(), 0.0);
        assert_eq!(b.state(), Phase::Start);
        assert_eq!(d.value(ChannelKind::Vel), Some(0.0));
        b.fire(&empty(0.9), &Desired::new(), 0.9);
        assert_eq!(b.state(), Phase::Start);
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .point(-90.0, 650.0)
            .point(-2.0, 3000.0)
            .build();
        b.fire(&p, &Desired::new(), 1.0);
        assert_eq!(b.state(), Phase::Cruise);
    }

    #[test]
    fn a_wall_on_the_right_at_the_start_means_no_search() {
        let mut b = FindWall::new(FindWallParams::thesis());
        let p = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .point(-90.0, 650.0)
            .point(-2.0, 3000.0)
            .build();
        assert_eq!(step(&mut b, &p).0, Phase::Cruise);
        // Cruising into a wall: align again.
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0).point(-2.0, 600.0).build();
        assert_eq!(step(&mut b, &p).0, Phase::Align);
    }
}
