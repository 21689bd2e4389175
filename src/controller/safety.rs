//! The safety layer below every behaviour: whatever the behaviours ask, the body does not
//! go closer than `clearance_mm` to anything the sonar or the bumpers found (ARIA's limiter
//! actions do this for forward and backward speed; this one also covers turning, where the
//! corners of the body sweep an arc even when the robot turns in place).
//!
//! After the resolver has merged the behaviours' wishes, the layer predicts the motion the
//! robot would make: the asked translation for `latency_s` (the command reaches the wheels a
//! SIP later) and then braking at `decel_mm_s2` to a stop, and the asked turn likewise
//! (braking at `rot_decel_deg_s2`, or up to the asked heading change). It samples that
//! motion and measures, at every sample, the distance from the body outline to every echo the
//! memory holds ([`crate::controller::memory`]: recent echoes stay while the sonar misses a
//! wall). If the motion would bring the body inside the clearance, the speed is cut to the
//! largest fraction of it that does not (so the robot slows down as it nears something: a
//! slower robot stops in less room), and if even standing still the turn would sweep a corner
//! into something, the turn is cut too. A motion that only moves the body away from
//! something already inside the clearance is allowed, so the robot can always back off.

use serde::{Deserialize, Serialize};

use super::desired::{ChannelKind, Desired};
use super::memory::{Body, RecentEcho};
use super::perception::Perception;
use p3d_protocol::units::fix_angle_deg;

/// Parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyParams {
    /// Run the layer.
    pub enabled: bool,
    /// The body never goes closer than this to anything seen, mm.
    pub clearance_mm: f64,
    /// Time from a command to its effect, s.
    pub latency_s: f64,
    /// Braking deceleration assumed, mm/s² (the P3-DX's default TRANSDECEL is 300).
    pub decel_mm_s2: f64,
    /// Rotational braking assumed, deg/s² (ROTDECEL 100).
    pub rot_decel_deg_s2: f64,
    /// Rotational speed a HEAD command turns at, deg/s (what MobileSim and ARCOS use when
    /// no limit is set is faster; the controller's turns ask for less).
    pub head_rate_deg_s: f64,
    /// Echoes older than this are not used, s.
    pub max_age_s: f64,
    /// When the behaviours' wish has been held to a standstill this long with something
    /// inside the clearance, the layer moves the robot clear itself for `escape_s`: it backs
    /// off along the path it came by, or if that is not safe turns in place away from the
    /// nearest echo. Without it a follower that keeps asking to turn into what the layer
    /// forbids holds the robot still for ever. Not while a bumper or a stall is reported (the
    /// bumper and stall behaviours handle contact). 0 turns it off, s.
    pub escape_after_s: f64,
    /// How long one escape move lasts, s.
    pub escape_s: f64,
    /// Escape turn rate, deg/s.
    pub escape_rot_vel_deg_s: f64,
    /// Escape backing speed, mm/s.
    pub escape_back_mm_s: f64,
}

impl Default for SafetyParams {
    fn default() -> Self {
        Self {
            enabled: true,
            clearance_mm: 100.0,
            latency_s: 0.25,
            decel_mm_s2: 300.0,
            rot_decel_deg_s2: 100.0,
            head_rate_deg_s: 60.0,
            max_age_s: 3.0,
            escape_after_s: 1.5,
            escape_s: 1.0,
            escape_rot_vel_deg_s: 30.0,
            escape_back_mm_s: 100.0,
        }
    }
}

/// What the layer did in a cycle (for the trace).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limited {
    /// The speed was multiplied by this.
    pub vel_scale: f64,
    /// The turn was multiplied by this.
    pub rot_scale: f64,
    /// Nearest echo to the body now, mm.
    pub nearest_mm: f64,
    /// The layer is moving the robot clear itself.
    pub escaping: bool,
}

/// Fractions of the asked speed tried, largest first.
const SCALES: [f64; 7] = [1.0, 0.75, 0.5, 0.35, 0.2, 0.1, 0.0];
/// Samples along the predicted motion.
const STEPS: usize = 8;

/// The layer.
#[derive(Debug, Clone)]
pub struct Safety {
    p: SafetyParams,
    /// Since when the wish has been held to a standstill.
    blocked_since: Option<f64>,
    /// An escape move in progress: until when, speed, rotational velocity.
    escape: Option<(f64, f64, f64)>,
}

impl Safety {
    /// Not blocked, no escape in progress.
    pub fn new(p: SafetyParams) -> Self {
        Self {
            p,
            blocked_since: None,
            escape: None,
        }
    }

    /// Limits `total` (the resolved wishes) so the predicted motion keeps the clearance;
    /// `None` when nothing had to change.
    pub fn limit(&mut self, total: &mut Desired, input: &Perception) -> Option<Limited> {
        if !self.p.enabled {
            return None;
        }
        let now_s = input.t_s;
        let contact = input.stalled() || input.bumpers.front != 0 || input.bumpers.rear != 0;
        let body = input.body;
        let v = total.value(ChannelKind::Vel).unwrap_or(0.0);
        let v = match total.value(ChannelKind::MaxVel) {
            Some(m) => v.min(m.abs()),
            None => v,
        };
        let v = match total.value(ChannelKind::MaxNegVel) {
            Some(m) => v.max(-m.abs()),
            None => v,
        };
        let (turn, is_head) = match (
            total.value(ChannelKind::DeltaHeading),
            total.value(ChannelKind::RotVel),
        ) {
            (Some(d), _) => (d, true),
            (None, Some(w)) => (w, false),
            (None, None) => (0.0, false),
        };
        // Only echoes the predicted motion could reach matter.
        let stop = v.abs() * self.p.latency_s + v * v / (2.0 * self.p.decel_mm_s2.max(1.0));
        let reach = body.reach_mm() + stop + self.p.clearance_mm + 50.0;
        let pts: Vec<&RecentEcho> = input
            .recent
            .iter()
            .filter(|e| e.age_s <= self.p.max_age_s && e.within(reach))
            .collect();
        if pts.is_empty() {
            self.blocked_since = None;
            self.escape = None;
            return None;
        }
        let now = nearest(&body, &pts, 0.0, 0.0, 0.0);
        let p = self.p.clone();
        // Whether a motion of `vv` mm/s and a turn of `rot` degrees over the prediction keeps
        // the clearance (or at least brings nothing nearer).
        let motion_ok = |vv: f64, rot: f64| {
            let dist = vv * p.latency_s + vv * vv.abs() / (2.0 * p.decel_mm_s2.max(1.0));
            sweep_clear(&body, &pts, dist, rot, p.clearance_mm.min(now - 1.0))
        };
        let rot_of = |w: f64| w * p.latency_s + w * w.abs() / (2.0 * p.rot_decel_deg_s2.max(1.0));
        let escape = |total: &mut Desired, ev: f64, ew: f64| {
            total.set(ChannelKind::Vel, ev, 1.0);
            total.set(ChannelKind::DeltaHeading, 0.0, 0.0);
            total.set(ChannelKind::RotVel, ew, 1.0);
        };
        if let Some((until, ev, ew)) = self.escape {
            if now_s < until && !contact && motion_ok(ev, rot_of(ew)) {
                escape(total, ev, ew);
                return Some(Limited {
                    vel_scale: 0.0,
                    rot_scale: 0.0,
                    nearest_mm: now,
                    escaping: true,
                });
            }
            self.escape = None;
            self.blocked_since = None;
        }
        let turn_deg = |scale: f64| {
            if is_head {
                // HEAD turns by the asked change (at most what turning for the prediction's
                // time allows).
                let t = self.p.latency_s + (v.abs() / self.p.decel_mm_s2.max(1.0));
                let most = self.p.head_rate_deg_s * t.max(0.5);
                (turn * scale).clamp(-most, most)
            } else {
                let w = turn * scale;
                w * self.p.latency_s + w * w.abs() / (2.0 * self.p.rot_decel_deg_s2.max(1.0))
            }
        };
        let safe = |vs: f64, rs: f64| motion_ok(v * vs, turn_deg(rs));
        if safe(1.0, 1.0) {
            self.blocked_since = None;
            return None;
        }
        let (vel_scale, rot_scale) = SCALES
            .iter()
            .find(|s| safe(**s, 1.0))
            .map(|s| (*s, 1.0))
            .or_else(|| {
                [0.5, 0.25, 0.0]
                    .iter()
                    .find(|r| safe(0.0, **r))
                    .map(|r| (0.0, *r))
            })
            .unwrap_or((0.0, 0.0));
        total.set(
            ChannelKind::Vel,
            v * vel_scale,
            total.get(ChannelKind::Vel).strength.max(1.0),
        );
        if rot_scale < 1.0 {
            let kind = if is_head {
                ChannelKind::DeltaHeading
            } else {
                ChannelKind::RotVel
            };
            total.set(kind, fix_angle_deg(turn * rot_scale), 1.0);
        }
        let asked_motion = v.abs() > 20.0 || turn.abs() > 2.0;
        let left_motion = (v * vel_scale).abs() > 20.0 || (turn * rot_scale).abs() > 2.0;
        if asked_motion && !left_motion && !contact && now < p.clearance_mm {
            let since = *self.blocked_since.get_or_insert(now_s);
            if p.escape_after_s > 0.0 && now_s - since >= p.escape_after_s {
                let near = pts.iter().min_by(|a, b| {
                    body.distance(a.x_mm, a.y_mm)
                        .total_cmp(&body.distance(b.x_mm, b.y_mm))
                });
                let right = near.is_some_and(|e| e.y_mm < 0.0);
                let w = p.escape_rot_vel_deg_s.abs();
                let away = if right { w } else { -w };
                let back = -p.escape_back_mm_s.abs();
                // Back along the path just driven first (it was free); turning blind sweeps the
                // body into walls the sonar missed.
                let order = [(back, 0.0), (0.0, away), (0.0, -away)];
                if let Some((ev, ew)) = order
                    .into_iter()
                    .find(|(ev, ew)| motion_ok(*ev, rot_of(*ew)))
                {
                    self.escape = Some((now_s + p.escape_s, ev, ew));
                    escape(total, ev, ew);
                    return Some(Limited {
                        vel_scale,
                        rot_scale,
                        nearest_mm: now,
                        escaping: true,
                    });
                }
            }
        } else {
            self.blocked_since = None;
        }
        Some(Limited {
            vel_scale,
            rot_scale,
            nearest_mm: now,
            escaping: false,
        })
    }
}

/// Whether the body stays at least `clearance` mm from every point along a motion from the
/// robot's pose that covers `dist` mm while turning `rot_deg` degrees evenly (an arc). Stops
/// at the first point too near; compares squared distances.
fn sweep_clear(body: &Body, pts: &[&RecentEcho], dist: f64, rot_deg: f64, clearance: f64) -> bool {
    if clearance <= 0.0 {
        return true;
    }
    let limit = clearance * clearance;
    (1..=STEPS).all(|k| {
        let f = k as f64 / STEPS as f64;
        let th = (rot_deg * f).to_radians();
        let (x, y) = if th.abs() < 1e-6 {
            (dist * f, 0.0)
        } else {
            let r = dist * f / th;
            (r * th.sin(), r * (1.0 - th.cos()))
        };
        let (s, c) = th.sin_cos();
        pts.iter().all(|e| {
            let (dx, dy) = (e.x_mm - x, e.y_mm - y);
            body.distance_sq(dx * c + dy * s, -dx * s + dy * c) >= limit
        })
    })
}

/// Smallest distance from the body at robot-frame pose (x, y, th) to the points, mm.
fn nearest(body: &Body, pts: &[&RecentEcho], x: f64, y: f64, th: f64) -> f64 {
    let (s, c) = th.sin_cos();
    pts.iter()
        .map(|e| {
            let (dx, dy) = (e.x_mm - x, e.y_mm - y);
            body.distance_sq(dx * c + dy * s, -dx * s + dy * c)
        })
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::perception::Scripted;

    fn ask(v: f64, w: f64) -> Desired {
        let mut d = Desired::new();
        d.set_vel(v).set_rot_vel(w);
        d
    }

    #[test]
    fn slows_before_a_wall_and_stops_at_the_clearance() {
        let mut s = Safety::new(SafetyParams::default());
        let mut speed_at = |gap: f64| {
            // A wall ahead, `gap` mm from the front edge.
            let x = 210.0 + gap;
            let p = Scripted::at(0.0, 0.0, 0.0, 1.0)
                .recent(x, 0.0)
                .recent(x, 150.0)
                .recent(x, -150.0)
                .build();
            let mut d = ask(500.0, 0.0);
            s.limit(&mut d, &p);
            d.value(ChannelKind::Vel).unwrap()
        };
        assert_eq!(speed_at(3000.0), 500.0);
        let (far, mid, near) = (speed_at(700.0), speed_at(400.0), speed_at(150.0));
        assert!(far > mid && mid > near, "{far} {mid} {near}");
        assert_eq!(speed_at(90.0), 0.0);
        // Backing away from it is fine.
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0).recent(260.0, 0.0).build();
        let mut d = ask(-200.0, 0.0);
        assert!(s.limit(&mut d, &p).is_none());
    }

    #[test]
    fn turning_in_place_does_not_sweep_a_corner_into_a_wall() {
        let mut s = Safety::new(SafetyParams::default());
        // Something just beside the right rear corner (-301, -212): turning left swings the
        // rear right corner into it; turning right swings it away.
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .recent(-250.0, -340.0)
            .build();
        let mut left = ask(0.0, 40.0);
        let l = s.limit(&mut left, &p).expect("limited");
        assert!(l.rot_scale < 1.0, "{l:?}");
        let mut right = ask(0.0, -40.0);
        assert!(s.limit(&mut right, &p).is_none());
        // Off: never limits.
        let mut off = Safety::new(SafetyParams {
            enabled: false,
            ..SafetyParams::default()
        });
        let mut d = ask(500.0, 0.0);
        assert!(off
            .limit(
                &mut d,
                &Scripted::at(0.0, 0.0, 0.0, 1.0).recent(250.0, 0.0).build()
            )
            .is_none());
    }
}
