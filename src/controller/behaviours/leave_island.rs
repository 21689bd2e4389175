//! Leave island: after one full circuit round a free-standing obstacle, head away from it
//! to find another wall: exploring, for mapping runs (off in both presets; `p3d demo` turns it
//! on for `fixed`).
//!
//! A right-wall follower keeps whatever it follows on its right. Round the room's outer wall
//! that makes it turn counter-clockwise, +360° a circuit; round anything free-standing (a
//! block, a pillar, a stretch of inner wall between two doorways) it turns clockwise, −360°
//! a circuit, and it would circle that obstacle for ever: a mapping run in a room with a
//! block in the middle maps the block and only glimpses the room. This behaviour adds up
//! the heading changes of the odometric pose. Once the robot has turned `loop_deg`
//! clockwise since the most counter-clockwise point of its path so far (a closed clockwise
//! circuit: only an island gives one, whatever its shape, since the robot's own turning
//! round a closed boundary kept on the right is −360° exactly for an island and +360° for
//! the room), it
//! 1. **turns**: `turn_deg` to the left in place, away from the island;
//! 2. **leaves**: straight on at `speed_mm_s` until something in its path is within
//!    `stop_mm` of the front edge (the wall it was looking for: the follower takes it from
//!    there) or it has gone `max_leave_mm`, or a wheel stalls or a bumper is pressed;
//! 3. then stays out, and starts counting again.
//!
//! While it turns and leaves it asks for the heading and the speed at full strength, so the
//! follower below it does not steer back onto the island; the bumpers, stall recovery and
//! the safety layer still act first.

use p3d_protocol::units::fix_angle_deg;
use serde::{Deserialize, Serialize};

use super::Behaviour;
use crate::controller::desired::Desired;
use crate::controller::perception::Perception;

/// A heading change between two cycles larger than this is a jump of the odometry, not a
/// turn (a P3-DX turns at most 300°/s: 30° in a 100 ms SIP cycle).
const MAX_TURN_PER_CYCLE_DEG: f64 = 90.0;

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeaveIslandParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority: above the follower (90), below the avoidance actions (95-100).
    pub priority: i32,
    /// Clockwise turning since the most counter-clockwise heading that marks a circuit round
    /// an island, degrees.
    pub loop_deg: f64,
    /// Turn this far left before leaving, degrees.
    pub turn_deg: f64,
    /// The turn is done within this many degrees of its heading.
    pub turn_tolerance_deg: f64,
    /// Largest rotational velocity while turning and leaving, deg/s.
    pub max_rot_vel_deg_s: f64,
    /// Speed while leaving, mm/s.
    pub speed_mm_s: f64,
    /// Leaving ends when something in the path is this close to the front edge, mm.
    pub stop_mm: f64,
    /// Half-width of the path ahead, beyond the body's half-width, mm.
    pub path_margin_mm: f64,
    /// Leaving ends after this distance, mm.
    pub max_leave_mm: f64,
    /// Echoes older than this are not looked at, s.
    pub max_age_s: f64,
}

impl Default for LeaveIslandParams {
    fn default() -> Self {
        Self {
            enabled: true,
            priority: 92,
            loop_deg: 360.0,
            turn_deg: 90.0,
            turn_tolerance_deg: 10.0,
            max_rot_vel_deg_s: 50.0,
            speed_mm_s: 200.0,
            stop_mm: 500.0,
            path_margin_mm: 100.0,
            max_leave_mm: 10_000.0,
            max_age_s: 2.0,
        }
    }
}

impl LeaveIslandParams {
    /// Off (the thesis has no such behaviour).
    pub fn off() -> Self {
        Self {
            enabled: false,
            ..Self::default()
        }
    }
}

/// Where it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Counting the turning.
    Watch,
    /// Turning away to this absolute heading, degrees.
    Turn(f64),
    /// Straight on.
    Leave {
        /// Along this absolute heading, degrees.
        heading_deg: f64,
        /// From this point, mm.
        from: (f64, f64),
    },
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct LeaveIsland {
    p: LeaveIslandParams,
    phase: Phase,
    /// Heading of the last cycle, degrees.
    last_th: Option<f64>,
    /// Turning summed since counting started (+ = counter-clockwise), degrees.
    turned: f64,
    /// The largest `turned` so far.
    peak: f64,
    /// Circuits left so far.
    left: u32,
}

impl LeaveIsland {
    /// Counting from the first cycle.
    pub fn new(p: LeaveIslandParams) -> Self {
        Self {
            p,
            phase: Phase::Watch,
            last_th: None,
            turned: 0.0,
            peak: 0.0,
            left: 0,
        }
    }

    /// The current phase.
    pub fn state(&self) -> Phase {
        self.phase
    }

    /// Islands left so far.
    pub fn islands_left(&self) -> u32 {
        self.left
    }

    fn restart(&mut self) {
        self.phase = Phase::Watch;
        self.turned = 0.0;
        self.peak = 0.0;
    }
}

impl Behaviour for LeaveIsland {
    fn name(&self) -> &'static str {
        "leave_island"
    }

    fn phase(&self) -> Option<&'static str> {
        match self.phase {
            Phase::Watch => None,
            Phase::Turn(_) => Some("turn"),
            Phase::Leave { .. } => Some("leave"),
        }
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, _now: f64) -> Desired {
        let mut d = Desired::new();
        if !self.p.enabled {
            return d;
        }
        let th = input.pose.th_deg;
        if !th.is_finite() {
            return d;
        }
        let dth = self.last_th.map_or(0.0, |last| fix_angle_deg(th - last));
        self.last_th = Some(th);
        // More than a robot turns between two SIPs: the odometry was set (SETO, a reset), so
        // what was counted is about another frame.
        if dth.abs() > MAX_TURN_PER_CYCLE_DEG {
            self.restart();
            return d;
        }
        let contact = input.stall_left
            || input.stall_right
            || input.bumpers.front_bumped()
            || input.bumpers.rear_bumped();
        match self.phase {
            Phase::Watch => {
                self.turned += dth;
                self.peak = self.peak.max(self.turned);
                if self.peak - self.turned >= self.p.loop_deg {
                    self.left += 1;
                    self.phase = Phase::Turn(fix_angle_deg(th + self.p.turn_deg));
                } else {
                    return d;
                }
            }
            Phase::Turn(_) | Phase::Leave { .. } if contact => {
                self.restart();
                return d;
            }
            _ => {}
        }
        let top = self.p.max_rot_vel_deg_s.abs();
        if let Phase::Turn(target) = self.phase {
            if fix_angle_deg(target - th).abs() > self.p.turn_tolerance_deg {
                d.set_heading(target, 1.0).set_vel(0.0).set_max_rot_vel(top);
                return d;
            }
            self.phase = Phase::Leave {
                heading_deg: target,
                from: (input.pose.x_mm, input.pose.y_mm),
            };
        }
        if let Phase::Leave { heading_deg, from } = self.phase {
            let gone = (input.pose.x_mm - from.0).hypot(input.pose.y_mm - from.1);
            if input.path_clearance(self.p.max_age_s, self.p.path_margin_mm) <= self.p.stop_mm
                || gone >= self.p.max_leave_mm
            {
                self.restart();
                return d;
            }
            d.set_heading(heading_deg, 1.0)
                .set_vel(self.p.speed_mm_s)
                .set_max_rot_vel(top);
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::desired::ChannelKind;
    use crate::controller::perception::Scripted;

    /// Drives the behaviour through headings `ths` (one cycle each, 0.1 s apart, from the
    /// origin) and gives what it asked last.
    fn run(b: &mut LeaveIsland, ths: impl IntoIterator<Item = f64>) -> Desired {
        let mut d = Desired::new();
        for (i, th) in ths.into_iter().enumerate() {
            let p = Scripted::at(0.0, 0.0, th, i as f64 * 0.1).build();
            d = b.fire(&p, &Desired::new(), p.t_s);
        }
        d
    }

    /// A circuit in 5° steps: `sign` −1 clockwise, +1 counter-clockwise, `deg` in all.
    fn circuit(from: f64, sign: f64, deg: f64) -> impl Iterator<Item = f64> {
        (0..=(deg / 5.0) as i32).map(move |k| fix_angle_deg(from + sign * 5.0 * k as f64))
    }

    #[test]
    fn a_clockwise_circuit_turns_it_left_then_away() {
        let mut b = LeaveIsland::new(LeaveIslandParams::default());
        // Almost a circuit round an island: nothing yet.
        assert!(run(&mut b, circuit(30.0, -1.0, 355.0)).is_empty());
        assert_eq!(b.state(), Phase::Watch);
        // The circuit closes: turn to 90° left of the heading, in place.
        let d = run(&mut b, [fix_angle_deg(30.0 - 360.0)]);
        assert_eq!(b.state(), Phase::Turn(120.0));
        assert_eq!(d.value(ChannelKind::Vel), Some(0.0));
        assert_eq!(b.islands_left(), 1);
        // Facing away: straight on along it.
        let p = Scripted::at(0.0, 0.0, 118.0, 100.0).build();
        let d = b.fire(&p, &Desired::new(), 100.0);
        assert_eq!(d.value(ChannelKind::Vel), Some(200.0));
        assert!(matches!(b.state(), Phase::Leave { .. }));
        // A wall ahead within 500 mm of the front edge: done, the follower takes over.
        let p = Scripted::at(500.0, 0.0, 120.0, 110.0)
            .recent(600.0, 0.0)
            .build();
        assert!(b.fire(&p, &Desired::new(), 110.0).is_empty());
        assert_eq!(b.state(), Phase::Watch);
    }

    #[test]
    fn the_rooms_outer_wall_never_triggers_it() {
        // Counter-clockwise circuits (the room kept on the right), with the clockwise dips
        // of convex corners (a pillar along the wall: −90 then back) on the way.
        let mut b = LeaveIsland::new(LeaveIslandParams::default());
        let mut ths: Vec<f64> = Vec::new();
        for lap in 0..5 {
            let start = lap as f64 * 360.0;
            ths.extend(circuit(start, 1.0, 180.0));
            ths.extend(circuit(start + 180.0, -1.0, 90.0));
            ths.extend(circuit(start + 90.0, 1.0, 270.0));
        }
        for th in ths {
            let p = Scripted::at(0.0, 0.0, fix_angle_deg(th), 0.0).build();
            assert!(b.fire(&p, &Desired::new(), 0.0).is_empty());
        }
        assert_eq!(b.islands_left(), 0);
    }

    #[test]
    fn a_jump_of_the_odometry_starts_the_count_again() {
        let mut b = LeaveIsland::new(LeaveIslandParams::default());
        // 300° clockwise, then the odometry is set back by 120° (SETO): not a circuit.
        run(&mut b, circuit(0.0, -1.0, 300.0));
        run(&mut b, [180.0]);
        assert!(run(&mut b, circuit(180.0, -1.0, 100.0)).is_empty());
        assert_eq!(b.islands_left(), 0);
        // A whole clockwise circuit after the jump does count.
        run(&mut b, circuit(80.0, -1.0, 270.0));
        assert_eq!(b.islands_left(), 1);
    }

    #[test]
    fn it_ends_after_its_distance_or_on_contact_and_can_be_off() {
        let mut b = LeaveIsland::new(LeaveIslandParams::default());
        run(&mut b, circuit(0.0, -1.0, 360.0));
        let p = Scripted::at(0.0, 0.0, 90.0, 50.0).build();
        b.fire(&p, &Desired::new(), 50.0);
        assert!(matches!(b.state(), Phase::Leave { .. }));
        let far = Scripted::at(0.0, 10_000.0, 90.0, 100.0).build();
        assert!(b.fire(&far, &Desired::new(), 100.0).is_empty());
        assert_eq!(b.state(), Phase::Watch);
        // Another circuit, then a bumper while turning: stays out.
        run(&mut b, circuit(90.0, -1.0, 360.0));
        assert!(matches!(b.state(), Phase::Turn(_)));
        let mut p = Scripted::at(0.0, 0.0, 90.0, 200.0).build();
        p.stall_left = true;
        assert!(b.fire(&p, &Desired::new(), 200.0).is_empty());
        assert_eq!(b.state(), Phase::Watch);
        let mut off = LeaveIsland::new(LeaveIslandParams::off());
        assert!(run(&mut off, circuit(0.0, -1.0, 720.0)).is_empty());
    }
}
