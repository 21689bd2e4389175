//! The resolved desired turned into robot commands the way ARIA's `ArRobot` does
//! (protocol.md §2.5, §6.2), sending only what changed.
//!
//! * vel set: `VEL`, clipped by the desired maxVel / maxNegVel; not set: `VEL 0`.
//! * deltaHeading set: an absolute `HEAD` to heading + delta, in the robot's raw odometric
//!   frame (ARIA never sends DHEAD); `RVEL 0` instead when the delta rounds to 0.
//!   Else rotVel set: `RVEL`, clipped by maxRotVel and the per-direction maxima. Neither:
//!   `RVEL 0`.
//! * maxVel → `SETV`, maxRotVel → `SETRV`, accelerations → `SETA`/`SETRA` (decelerations
//!   negative), per-direction rotation maxima → `SETRVDIR` (+ then −). A channel that is not
//!   set asks for the value the robot had when the controller started.
//!
//! Only changes become [`Order`]s: the client's state reflector resends the motion setpoints
//! every 500 ms by itself, so asking it again every cycle would only load the command channel.
//! Values are compared as they go on the wire (ARIA's rounding), so a heading that drifts by
//! a tenth of a degree does not produce a new HEAD.

use p3d_protocol::units::{fix_angle_deg, round_aria, round_short};
use serde::Serialize;

use super::desired::{ChannelKind, Desired};
use crate::client::reflector::Limit;

/// One thing to ask the client for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Order {
    /// VEL, mm/s.
    Vel(i16),
    /// RVEL, deg/s.
    RotVel(i16),
    /// HEAD: the global heading (what the client is given) and the raw odometric heading
    /// that goes on the wire, degrees.
    Head {
        /// Global heading, degrees.
        global_deg: f64,
        /// The HEAD argument, degrees in the raw odometric frame.
        raw_deg: i16,
    },
    /// SETV / SETA / SETRV / SETRA.
    Limit {
        /// Which.
        #[serde(serialize_with = "limit_name")]
        limit: Limit,
        /// Value (positive; decelerations go out negated).
        value: i16,
    },
    /// SETRVDIR twice: the counter-clockwise, then the clockwise maximum, deg/s.
    RotVelDir {
        /// CCW maximum.
        pos: i16,
        /// CW maximum (a positive magnitude; sent negated).
        neg: i16,
    },
}

fn limit_name<S: serde::Serializer>(l: &Limit, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match l {
        Limit::TransVelMax => "SETV",
        Limit::TransAccel => "SETA",
        Limit::TransDecel => "SETA-",
        Limit::RotVelMax => "SETRV",
        Limit::RotAccel => "SETRA",
        Limit::RotDecel => "SETRA-",
    })
}

/// The robot's own maxima and accelerations when the controller started, in [`Limit`]
/// order (SETV, SETA, SETA−, SETRV, SETRA, SETRA−); what an unset channel falls back to.
pub type Defaults = [f64; 6];

/// The channel of each limit, in [`Limit`] order.
const LIMIT_CHANNELS: [(Limit, ChannelKind); 6] = [
    (Limit::TransVelMax, ChannelKind::MaxVel),
    (Limit::TransAccel, ChannelKind::TransAccel),
    (Limit::TransDecel, ChannelKind::TransDecel),
    (Limit::RotVelMax, ChannelKind::MaxRotVel),
    (Limit::RotAccel, ChannelKind::RotAccel),
    (Limit::RotDecel, ChannelKind::RotDecel),
];

#[derive(Debug, Clone, Copy, PartialEq)]
enum Rot {
    RVel(i16),
    Head(i16),
}

/// Turns resolved desires into orders, remembering what was last asked.
#[derive(Debug, Clone)]
pub struct OrderTranslator {
    defaults: Defaults,
    vel: Option<i16>,
    rot: Option<Rot>,
    limits: [i16; 6],
    rot_dir: Option<(i16, i16)>,
}

impl OrderTranslator {
    /// A converter for a robot whose current limits are `defaults` (0 = unknown: left alone).
    pub fn new(defaults: Defaults) -> Self {
        Self {
            defaults,
            vel: None,
            rot: None,
            limits: defaults.map(round_short),
            rot_dir: None,
        }
    }

    /// Forget what was sent: the next cycle sends everything again.
    pub fn reset(&mut self) {
        self.vel = None;
        self.rot = None;
        self.rot_dir = None;
    }

    /// The orders for one cycle. `th_deg` is the global heading, `encoder_th_deg` the raw
    /// odometric one (HEAD goes out in that frame).
    pub fn convert(&mut self, total: &Desired, th_deg: f64, encoder_th_deg: f64) -> Vec<Order> {
        let mut out = Vec::new();
        // Limits first, as ARIA sends them before the motion commands.
        for (i, (limit, kind)) in LIMIT_CHANNELS.iter().enumerate() {
            let default = self.defaults.get(i).copied().unwrap_or(0.0);
            let want = match total.value(*kind) {
                Some(v) if default > 0.0 => v.abs().min(default),
                Some(v) => v.abs(),
                None => default,
            };
            let want = round_short(want);
            if let Some(last) = self.limits.get_mut(i) {
                if want > 0 && (i32::from(want) - i32::from(*last)).abs() >= 1 {
                    *last = want;
                    out.push(Order::Limit {
                        limit: *limit,
                        value: want,
                    });
                }
            }
        }
        let rot_max = total.value(ChannelKind::MaxRotVel).map(f64::abs);
        let pos = total.value(ChannelKind::MaxRotVelPos).map(f64::abs);
        let neg = total.value(ChannelKind::MaxRotVelNeg).map(f64::abs);
        let dir = match (pos, neg) {
            (None, None) => None,
            (p, n) => {
                let top = rot_max.unwrap_or(self.defaults[3]);
                Some((round_short(p.unwrap_or(top)), round_short(n.unwrap_or(top))))
            }
        };
        if dir != self.rot_dir {
            // Back to symmetric: both directions at the maximum again.
            let (p, n) = dir.unwrap_or_else(|| {
                let top = round_short(rot_max.unwrap_or(self.defaults[3]));
                (top, top)
            });
            if self.rot_dir.is_some() || dir.is_some() {
                out.push(Order::RotVelDir { pos: p, neg: n });
            }
            self.rot_dir = dir;
        }

        let vel = match total.value(ChannelKind::Vel) {
            Some(mut v) => {
                if let Some(m) = total.value(ChannelKind::MaxVel) {
                    v = v.min(m.abs());
                }
                if let Some(m) = total.value(ChannelKind::MaxNegVel) {
                    v = v.max(-m.abs());
                }
                round_short(v)
            }
            None => 0,
        };
        if self.vel != Some(vel) {
            self.vel = Some(vel);
            out.push(Order::Vel(vel));
        }

        let rot = match (
            total.value(ChannelKind::DeltaHeading),
            total.value(ChannelKind::RotVel),
        ) {
            (Some(d), _) if round_aria(d) != 0 => {
                let raw = round_short(fix_angle_deg(encoder_th_deg + d));
                let global = fix_angle_deg(th_deg + d);
                (
                    Rot::Head(raw),
                    Order::Head {
                        global_deg: global,
                        raw_deg: raw,
                    },
                )
            }
            (Some(_), _) => (Rot::RVel(0), Order::RotVel(0)),
            (None, Some(mut w)) => {
                if let Some(m) = rot_max {
                    w = w.clamp(-m, m);
                }
                if let Some(p) = pos {
                    w = w.min(p);
                }
                if let Some(n) = neg {
                    w = w.max(-n);
                }
                let w = round_short(w);
                (Rot::RVel(w), Order::RotVel(w))
            }
            (None, None) => (Rot::RVel(0), Order::RotVel(0)),
        };
        if self.rot != Some(rot.0) {
            self.rot = Some(rot.0);
            out.push(rot.1);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEFAULTS: Defaults = [1500.0, 300.0, 300.0, 150.0, 100.0, 100.0];

    fn desired(chans: &[(ChannelKind, f64)]) -> Desired {
        let mut d = Desired::new();
        for (k, v) in chans {
            d.set(*k, *v, 1.0);
        }
        d
    }

    #[test]
    fn delta_heading_becomes_an_absolute_head_in_the_raw_frame() {
        let mut c = OrderTranslator::new(DEFAULTS);
        // Global heading 100°, raw odometric heading 40° (after a moveTo): +10° is HEAD 50.
        let o = c.convert(&desired(&[(ChannelKind::DeltaHeading, 10.0)]), 100.0, 40.0);
        assert_eq!(
            o,
            vec![
                Order::Vel(0),
                Order::Head {
                    global_deg: 110.0,
                    raw_deg: 50
                }
            ]
        );
        // Wraps into (−180, 180].
        let o = c.convert(&desired(&[(ChannelKind::DeltaHeading, 30.0)]), 170.0, 170.0);
        assert!(
            matches!(o.as_slice(), [Order::Head { raw_deg: -160, .. }]),
            "{o:?}"
        );
    }

    #[test]
    fn a_delta_that_rounds_to_zero_is_rvel_0() {
        let mut c = OrderTranslator::new(DEFAULTS);
        let o = c.convert(&desired(&[(ChannelKind::DeltaHeading, 0.4)]), 0.0, 0.0);
        assert_eq!(o, vec![Order::Vel(0), Order::RotVel(0)]);
        // ARIA's rounding: −0.5 rounds to −1 (add 0.49, floor), so that is a HEAD.
        let o = c.convert(&desired(&[(ChannelKind::DeltaHeading, -0.52)]), 0.0, 0.0);
        assert!(
            matches!(o.as_slice(), [Order::Head { raw_deg: -1, .. }]),
            "{o:?}"
        );
    }

    #[test]
    fn only_changes_are_sent() {
        let mut c = OrderTranslator::new(DEFAULTS);
        let d = desired(&[(ChannelKind::Vel, 200.0), (ChannelKind::DeltaHeading, 5.0)]);
        assert_eq!(c.convert(&d, 0.0, 0.0).len(), 2);
        assert!(c.convert(&d, 0.0, 0.0).is_empty(), "same VEL, same HEAD");
        // The robot turned 0.3° on the way: the absolute target is the same on the wire.
        let d2 = desired(&[(ChannelKind::Vel, 200.2), (ChannelKind::DeltaHeading, 4.7)]);
        assert!(c.convert(&d2, 0.3, 0.3).is_empty());
        // Nothing asked: stop both.
        assert_eq!(
            c.convert(&Desired::new(), 0.0, 0.0),
            vec![Order::Vel(0), Order::RotVel(0)]
        );
        c.reset();
        assert_eq!(c.convert(&Desired::new(), 0.0, 0.0).len(), 2);
    }

    #[test]
    fn max_vel_clips_vel_and_goes_out_as_setv_on_change() {
        let mut c = OrderTranslator::new(DEFAULTS);
        let d = desired(&[(ChannelKind::Vel, 400.0), (ChannelKind::MaxVel, 250.0)]);
        let o = c.convert(&d, 0.0, 0.0);
        assert_eq!(
            o,
            vec![
                Order::Limit {
                    limit: Limit::TransVelMax,
                    value: 250
                },
                Order::Vel(250),
                Order::RotVel(0)
            ]
        );
        assert!(c.convert(&d, 0.0, 0.0).is_empty());
        // The channel no longer set: back to the robot's own maximum.
        let o = c.convert(&desired(&[(ChannelKind::Vel, 400.0)]), 0.0, 0.0);
        assert_eq!(
            o,
            vec![
                Order::Limit {
                    limit: Limit::TransVelMax,
                    value: 1500
                },
                Order::Vel(400)
            ]
        );
        // Never above the robot's own maximum; maxNegVel clips reversing.
        let d = desired(&[(ChannelKind::Vel, -300.0), (ChannelKind::MaxNegVel, -100.0)]);
        assert_eq!(c.convert(&d, 0.0, 0.0), vec![Order::Vel(-100)]);
    }

    #[test]
    fn rot_vel_is_clipped_by_the_maxima_and_sets_srv_and_setrvdir() {
        let mut c = OrderTranslator::new(DEFAULTS);
        let d = desired(&[(ChannelKind::RotVel, -80.0), (ChannelKind::MaxRotVel, 60.0)]);
        let o = c.convert(&d, 0.0, 0.0);
        assert!(o.contains(&Order::RotVel(-60)), "{o:?}");
        assert!(o.contains(&Order::Limit {
            limit: Limit::RotVelMax,
            value: 60
        }));
        let d = desired(&[
            (ChannelKind::RotVel, -80.0),
            (ChannelKind::MaxRotVelNeg, 20.0),
        ]);
        let o = c.convert(&d, 0.0, 0.0);
        assert!(o.contains(&Order::RotVelDir { pos: 150, neg: 20 }), "{o:?}");
        assert!(o.contains(&Order::RotVel(-20)), "{o:?}");
        // Unset again: both directions back to the maximum.
        let o = c.convert(&Desired::new(), 0.0, 0.0);
        assert!(
            o.contains(&Order::RotVelDir { pos: 150, neg: 150 }),
            "{o:?}"
        );
        // Delta heading wins over rotVel when both are set.
        let d = desired(&[
            (ChannelKind::RotVel, 30.0),
            (ChannelKind::DeltaHeading, 20.0),
        ]);
        let o = c.convert(&d, 0.0, 0.0);
        assert!(
            matches!(o.last(), Some(Order::Head { raw_deg: 20, .. })),
            "{o:?}"
        );
    }
}
