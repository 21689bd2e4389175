//! Avoid side (thesis `ActionAvoidSide`; digest §3.4): nudge away from something close on
//! either side. Left closer than `start_mm` to the body: turn `−turn_deg`; right: `+turn_deg`
//! (the right wins when both are close, as the thesis code checks it last). Both presets use
//! the thesis's parameters: with the wall kept 400 mm away this only acts when something
//! intrudes.

use serde::{Deserialize, Serialize};

use super::Behaviour;
use crate::controller::desired::Desired;
use crate::controller::perception::Perception;

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AvoidSideParams {
    /// Run this behaviour.
    pub enabled: bool,
    /// Priority (thesis: 88).
    pub priority: i32,
    /// Turn when a side is closer than this to the body, mm (thesis: 200).
    pub start_mm: f64,
    /// Heading change per cycle, degrees (thesis: 5).
    pub turn_deg: f64,
    /// Left sector, degrees (thesis: 0..100).
    pub left_sector_deg: [f64; 2],
    /// Right sector, degrees (thesis: −100..0).
    pub right_sector_deg: [f64; 2],
}

impl AvoidSideParams {
    /// The thesis code: `ActionAvoidSide(200, 5)` at priority 88.
    pub fn thesis() -> Self {
        Self {
            enabled: true,
            priority: 88,
            start_mm: 200.0,
            turn_deg: 5.0,
            left_sector_deg: [0.0, 100.0],
            right_sector_deg: [-100.0, 0.0],
        }
    }
}

/// The behaviour.
#[derive(Debug, Clone)]
pub struct AvoidSide {
    p: AvoidSideParams,
}

impl AvoidSide {
    /// Avoid side with these parameters.
    pub fn new(p: AvoidSideParams) -> Self {
        Self { p }
    }
}

impl Behaviour for AvoidSide {
    fn name(&self) -> &'static str {
        "avoid_side"
    }

    fn fire(&mut self, input: &Perception, _current: &Desired, _now: f64) -> Desired {
        let mut d = Desired::new();
        if !self.p.enabled {
            return d;
        }
        if input.sector_body(self.p.left_sector_deg) < self.p.start_mm {
            d.set_delta_heading(-self.p.turn_deg);
        }
        if input.sector_body(self.p.right_sector_deg) < self.p.start_mm {
            d.set_delta_heading(self.p.turn_deg);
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
    fn turns_away_from_the_close_side_right_winning() {
        let mut b = AvoidSide::new(AvoidSideParams::thesis());
        let dh = |p: &Perception, b: &mut AvoidSide| {
            b.fire(p, &Desired::new(), 0.0)
                .value(ChannelKind::DeltaHeading)
        };
        let left = Scripted::at(0.0, 0.0, 0.0, 0.0).point(60.0, 400.0).build();
        assert_eq!(dh(&left, &mut b), Some(-5.0));
        let right = Scripted::at(0.0, 0.0, 0.0, 0.0).point(-60.0, 400.0).build();
        assert_eq!(dh(&right, &mut b), Some(5.0));
        let both = Scripted::at(0.0, 0.0, 0.0, 0.0)
            .point(60.0, 400.0)
            .point(-60.0, 400.0)
            .build();
        assert_eq!(dh(&both, &mut b), Some(5.0));
        let far = Scripted::at(0.0, 0.0, 0.0, 0.0).point(-60.0, 460.0).build();
        assert_eq!(dh(&far, &mut b), None);
    }
}
