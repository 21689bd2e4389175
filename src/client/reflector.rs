//! Keep-alive as ARIA's state reflector (protocol.md §2.5), sans-IO.
//!
//! Motion setpoints are cached and go out once per robot cycle (after each SIP), when they
//! change or when the refresh time (500 ms) has passed since that channel was last sent, so a
//! robot whose watchdog misses one packet keeps its speed. Translation and rotation have
//! separate timers. Maxima (SETV, SETA, SETRV, SETRA; decelerations as negative SETA/SETRA)
//! go out whenever they differ by at least 1 from what was last sent, all of them on the
//! first cycle. When no motion command and no PULSE has gone out for the refresh time, a
//! PULSE does. `stop` and `e_stop` are sent at once, without waiting for the cycle, and
//! leave the cache saying "VEL 0, RVEL 0", exactly as ARIA's `stop()` does (so the next
//! cycle re-sends whatever differs from what the reflector itself last sent).

use std::collections::VecDeque;
use std::time::Instant;

use p3d_protocol::units::{fix_angle_deg, round_short, Conversions};
use p3d_protocol::Command;

use super::config::ReflectorConfig;

/// The translation channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Translation {
    /// Nothing commanded.
    #[default]
    None,
    /// VEL, mm/s.
    Vel(i16),
    /// VEL2 in Vel2Divisor units (replaces rotation).
    Vel2 {
        /// Left wheel.
        left: i8,
        /// Right wheel.
        right: i8,
    },
    /// MOVE by mm, sent once.
    Move {
        /// Distance, mm.
        mm: i16,
        /// Already sent.
        sent: bool,
    },
}

/// The rotation channel.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub enum Rotation {
    /// Nothing commanded.
    #[default]
    None,
    /// RVEL, deg/s.
    Vel(i16),
    /// HEAD to this heading in the global frame, degrees; sent in the raw odometric frame.
    Heading(f64),
}

/// Which maximum or acceleration; the order is the order ARIA sends them in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// SETV, mm/s.
    TransVelMax = 0,
    /// SETA (+), mm/s².
    TransAccel = 1,
    /// SETA (−), mm/s².
    TransDecel = 2,
    /// SETRV, deg/s.
    RotVelMax = 3,
    /// SETRA (+), deg/s².
    RotAccel = 4,
    /// SETRA (−), deg/s².
    RotDecel = 5,
}

const LIMITS: [Limit; 6] = [
    Limit::TransVelMax,
    Limit::TransAccel,
    Limit::TransDecel,
    Limit::RotVelMax,
    Limit::RotAccel,
    Limit::RotDecel,
];

impl Limit {
    fn command(self, v: i16) -> Command {
        match self {
            Self::TransVelMax => Command::SetV(v),
            Self::TransAccel => Command::SetA(v),
            Self::TransDecel => Command::SetA(v.saturating_neg()),
            Self::RotVelMax => Command::SetRv(v),
            Self::RotAccel => Command::SetRa(v),
            Self::RotDecel => Command::SetRa(v.saturating_neg()),
        }
    }

    fn is_velocity(self) -> bool {
        matches!(self, Self::TransVelMax | Self::RotVelMax)
    }
}

/// Values the reflector starts from after connecting.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// Current desired values, in [`Limit`] order (0 = leave the firmware's value).
    pub desired: [f64; 6],
    /// Absolute maxima the desired values are clamped to, in [`Limit`] order.
    pub top: [f64; 6],
    /// SETV/SETRV may be sent.
    pub settable_vel: bool,
    /// SETA/SETRA may be sent.
    pub settable_acc: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Sent {
    Vel(i16),
    Vel2(i8, i8),
    Move(i16),
    RVel(i16),
    Head(i16),
}

/// The state reflector.
#[derive(Debug, Clone)]
pub struct Reflector {
    cfg: ReflectorConfig,
    conv: Conversions,
    trans: Translation,
    rot: Rotation,
    last_trans: Option<(Sent, Instant)>,
    last_rot: Option<(Sent, Instant)>,
    last_keepalive: Option<Instant>,
    limits: Limits,
    limits_sent: [Option<i16>; 6],
}

impl Reflector {
    /// A reflector for a freshly connected robot.
    pub fn new(cfg: ReflectorConfig, conv: Conversions, limits: Limits) -> Self {
        let mut r = Self {
            cfg,
            conv,
            trans: Translation::None,
            rot: Rotation::None,
            last_trans: None,
            last_rot: None,
            last_keepalive: None,
            limits,
            limits_sent: [None; 6],
        };
        for l in LIMITS {
            let v = r.limits.desired[l as usize];
            r.set_limit(l, v);
        }
        r
    }

    /// Forget what was sent (after a reconnect) but keep the setpoints.
    pub fn resend_all(&mut self) {
        self.last_trans = None;
        self.last_rot = None;
        self.last_keepalive = None;
        self.limits_sent = [None; 6];
        // A move interrupted by a reconnect is not repeated.
        if matches!(self.trans, Translation::Move { .. }) {
            self.trans = Translation::None;
        }
    }

    /// Replay verification: pretend the keep-alive command `c` went out at `at` (the time
    /// the recorded client sent it), so later refresh decisions start from the same point.
    pub fn reanchor(&mut self, c: &Command, at: Instant) {
        match c {
            Command::Pulse => self.last_keepalive = Some(at),
            Command::Vel(_) | Command::Vel2 { .. } => {
                if let Some((_, t)) = self.last_trans.as_mut() {
                    *t = at;
                }
                self.last_keepalive = Some(at);
            }
            Command::RVel(_) | Command::Head(_) => {
                if let Some((_, t)) = self.last_rot.as_mut() {
                    *t = at;
                }
                self.last_keepalive = Some(at);
            }
            _ => {}
        }
    }

    /// The translation setpoint.
    pub fn translation(&self) -> Translation {
        self.trans
    }

    /// The rotation setpoint.
    pub fn rotation(&self) -> Rotation {
        self.rot
    }

    /// The desired value of a limit (after clamping).
    pub fn limit(&self, l: Limit) -> f64 {
        self.limits.desired[l as usize]
    }

    /// VEL, mm/s.
    pub fn set_vel(&mut self, mm_s: f64) {
        self.trans = Translation::Vel(round_short(mm_s));
    }

    /// RVEL, deg/s.
    pub fn set_rot_vel(&mut self, deg_s: f64) {
        if matches!(self.trans, Translation::Vel2 { .. }) {
            self.trans = Translation::None;
        }
        self.rot = Rotation::Vel(round_short(deg_s));
    }

    /// VEL2: wheel speeds in mm/s, rounded to Vel2Divisor units. Replaces rotation.
    pub fn set_vel2(&mut self, left_mm_s: f64, right_mm_s: f64) {
        self.trans = Translation::Vel2 {
            left: self.conv.vel2_units(left_mm_s),
            right: self.conv.vel2_units(right_mm_s),
        };
        self.rot = Rotation::None;
    }

    /// HEAD to a global heading, degrees.
    pub fn set_heading(&mut self, global_deg: f64) {
        if matches!(self.trans, Translation::Vel2 { .. }) {
            self.trans = Translation::None;
        }
        self.rot = Rotation::Heading(fix_angle_deg(global_deg));
    }

    /// MOVE by mm (sent once, at the next cycle).
    pub fn move_by(&mut self, mm: f64) {
        self.trans = Translation::Move {
            mm: round_short(mm),
            sent: false,
        };
        if matches!(self.rot, Rotation::Vel(_)) {
            self.rot = Rotation::None;
        }
    }

    /// Stop: the commands to send now; the cache then says VEL 0, RVEL 0.
    pub fn stop(&mut self) -> [Command; 2] {
        self.trans = Translation::Vel(0);
        self.rot = Rotation::Vel(0);
        [Command::Vel(0), Command::RVel(0)]
    }

    /// Emergency stop: ESTOP now, then hold VEL 0, RVEL 0.
    pub fn e_stop(&mut self) -> Command {
        self.trans = Translation::Vel(0);
        self.rot = Rotation::Vel(0);
        Command::EStop
    }

    /// Stop commanding motion (PULSE keeps the link alive instead).
    pub fn release(&mut self) {
        self.trans = Translation::None;
        self.rot = Rotation::None;
    }

    /// Sets a maximum or acceleration (clamped to the absolute maximum; 0 = leave it).
    pub fn set_limit(&mut self, l: Limit, v: f64) {
        let top = self.limits.top[l as usize];
        let v = if !v.is_finite() || v < 0.0 {
            0.0
        } else if top > 0.0 {
            v.min(top)
        } else {
            v
        };
        self.limits.desired[l as usize] = v;
    }

    fn vel_limit(&self, l: Limit, top_i: usize) -> f64 {
        match self.limits.desired[l as usize] {
            v if v > 0.0 => v,
            _ => self.limits.top[top_i],
        }
    }

    /// One robot cycle (after a SIP). `raw_offset_deg` is global heading minus raw odometric
    /// heading, for HEAD. Commands to send are appended to `out`.
    pub fn on_cycle(&mut self, now: Instant, raw_offset_deg: f64, out: &mut VecDeque<Command>) {
        let refresh = self.cfg.refresh;
        for l in LIMITS {
            let allowed = if l.is_velocity() {
                self.limits.settable_vel
            } else {
                self.limits.settable_acc
            };
            let want = round_short(self.limits.desired[l as usize]);
            let differs = self.limits_sent[l as usize].is_none_or(|s| (want - s).abs() >= 1);
            if allowed && want > 0 && differs {
                out.push_back(l.command(want));
                self.limits_sent[l as usize] = Some(want);
            }
        }
        let due = |last: Option<(Sent, Instant)>, s: Sent| match last {
            None => true,
            Some((prev, t)) => prev != s || now.duration_since(t) >= refresh,
        };
        let mut motion = false;
        let trans = match self.trans {
            Translation::None | Translation::Move { sent: true, .. } => None,
            Translation::Vel(v) => {
                let lim = round_short(self.vel_limit(Limit::TransVelMax, 0));
                let v = if lim > 0 { v.clamp(-lim, lim) } else { v };
                Some((Sent::Vel(v), Command::Vel(v)))
            }
            Translation::Vel2 { left, right } => {
                Some((Sent::Vel2(left, right), Command::Vel2 { left, right }))
            }
            Translation::Move { mm, sent: false } => {
                self.trans = Translation::Move { mm, sent: true };
                // A MOVE always goes out, even if the same distance was sent before.
                self.last_trans = None;
                Some((Sent::Move(mm), Command::Move(mm)))
            }
        };
        if let Some((s, c)) = trans {
            if due(self.last_trans, s) {
                out.push_back(c);
                self.last_trans = Some((s, now));
                motion = true;
            }
        }
        let rot = match self.rot {
            Rotation::None => None,
            Rotation::Vel(v) => {
                let lim = round_short(self.vel_limit(Limit::RotVelMax, 3));
                let v = if lim > 0 { v.clamp(-lim, lim) } else { v };
                Some((Sent::RVel(v), Command::RVel(v)))
            }
            Rotation::Heading(h) => {
                let raw = round_short(fix_angle_deg(h - raw_offset_deg));
                Some((Sent::Head(raw), Command::Head(raw)))
            }
        };
        if let Some((s, c)) = rot {
            if due(self.last_rot, s) {
                out.push_back(c);
                self.last_rot = Some((s, now));
                motion = true;
            }
        }
        if motion {
            self.last_keepalive = Some(now);
        } else if self
            .last_keepalive
            .is_none_or(|t| now.duration_since(t) >= refresh)
        {
            out.push_back(Command::Pulse);
            self.last_keepalive = Some(now);
        }
    }
}

#[cfg(test)]
#[path = "reflector_tests.rs"]
mod tests;
