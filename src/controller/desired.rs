//! What a behaviour asks for: ARIA's `ArActionDesired` (protocol.md §6.2).
//!
//! A [`Desired`] has independent [`ChannelKind`] channels, each a value with a strength in
//! [0, 1]. A strength below [`MIN_STRENGTH`] means "not set"; above [`MAX_STRENGTH`] it is
//! clipped. An absolute heading request ([`Desired::set_heading`]) is kept apart and turned
//! into a relative one by [`Desired::account_for_heading`] before the resolver merges it, as
//! ARIA does, so a behaviour can hold a fixed target heading (stall recovery, bumpers) while
//! the robot turns toward it.
//!
//! Lateral channels are left out: the P3-DX is a differential drive.

use p3d_protocol::units::fix_angle_deg;
use serde::Serialize;

/// Below this a channel counts as not set (ARIA's `MIN_STRENGTH`).
pub const MIN_STRENGTH: f64 = 1e-6;
/// Strengths are clipped to this (ARIA's `MAX_STRENGTH`).
pub const MAX_STRENGTH: f64 = 1.0;

/// One channel: a desired value and how strongly it is wanted.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Channel {
    /// The value, in the channel's unit (see [`ChannelKind`]).
    pub value: f64,
    /// Strength in [0, 1]; 0 = not set.
    pub strength: f64,
}

impl Channel {
    /// A channel with ARIA's clipping: strength above 1 becomes 1, below [`MIN_STRENGTH`]
    /// (or NaN) becomes 0; a non-finite value leaves the channel unset, because no command
    /// can carry it.
    pub fn new(value: f64, strength: f64) -> Self {
        if !value.is_finite() || strength.is_nan() || strength < MIN_STRENGTH {
            return Self::default();
        }
        Self {
            value,
            strength: strength.min(MAX_STRENGTH),
        }
    }

    /// Whether the channel is set.
    pub fn is_set(&self) -> bool {
        self.strength >= MIN_STRENGTH
    }

    /// The value, when set.
    pub fn get(&self) -> Option<f64> {
        self.is_set().then_some(self.value)
    }
}

/// How the resolver combines a channel among actions of equal priority.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    /// Strength-weighted average (vel, deltaHeading, rotVel).
    Average,
    /// "useSlowest": the smallest value wins (maxima, accelerations).
    Min,
    /// "useSlowest" for values where larger is more conservative (decelerations, and the
    /// maximum backwards speed, which is a negative number).
    Max,
}

/// The channels, in ARIA's order. Units: mm/s, mm/s², deg, deg/s, deg/s².
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChannelKind {
    /// Translational velocity, mm/s.
    Vel,
    /// Heading change relative to the robot's heading, degrees (+ = left).
    DeltaHeading,
    /// Rotational velocity, deg/s (+ = left).
    RotVel,
    /// Maximum forward velocity, mm/s.
    MaxVel,
    /// Maximum backward velocity, mm/s (negative).
    MaxNegVel,
    /// Translational acceleration, mm/s².
    TransAccel,
    /// Translational deceleration, mm/s².
    TransDecel,
    /// Maximum rotational velocity, deg/s.
    MaxRotVel,
    /// Maximum counter-clockwise rotational velocity, deg/s.
    MaxRotVelPos,
    /// Maximum clockwise rotational velocity, deg/s (a positive magnitude).
    MaxRotVelNeg,
    /// Rotational acceleration, deg/s².
    RotAccel,
    /// Rotational deceleration, deg/s².
    RotDecel,
}

/// Number of channels.
pub const CHANNELS: usize = 12;

impl ChannelKind {
    /// Every channel, in order.
    pub const ALL: [ChannelKind; CHANNELS] = [
        Self::Vel,
        Self::DeltaHeading,
        Self::RotVel,
        Self::MaxVel,
        Self::MaxNegVel,
        Self::TransAccel,
        Self::TransDecel,
        Self::MaxRotVel,
        Self::MaxRotVelPos,
        Self::MaxRotVelNeg,
        Self::RotAccel,
        Self::RotDecel,
    ];

    /// The name used in traces.
    pub fn name(self) -> &'static str {
        match self {
            Self::Vel => "vel",
            Self::DeltaHeading => "delta_heading",
            Self::RotVel => "rot_vel",
            Self::MaxVel => "max_vel",
            Self::MaxNegVel => "max_neg_vel",
            Self::TransAccel => "trans_accel",
            Self::TransDecel => "trans_decel",
            Self::MaxRotVel => "max_rot_vel",
            Self::MaxRotVelPos => "max_rot_vel_pos",
            Self::MaxRotVelNeg => "max_rot_vel_neg",
            Self::RotAccel => "rot_accel",
            Self::RotDecel => "rot_decel",
        }
    }

    /// How equal priorities combine this channel (protocol.md §6.2).
    pub fn combine(self) -> Combine {
        match self {
            Self::Vel | Self::DeltaHeading | Self::RotVel => Combine::Average,
            Self::MaxNegVel | Self::TransDecel | Self::RotDecel => Combine::Max,
            _ => Combine::Min,
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// An action's request for one cycle: ARIA's `ArActionDesired`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Desired {
    channels: [Channel; CHANNELS],
    /// An absolute heading (global frame, degrees), until [`Desired::account_for_heading`].
    heading: Channel,
}

impl Desired {
    /// Nothing asked.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether nothing is set (no channel, no heading).
    pub fn is_empty(&self) -> bool {
        !self.heading.is_set() && self.channels.iter().all(|c| !c.is_set())
    }

    /// A channel.
    pub fn get(&self, kind: ChannelKind) -> Channel {
        self.channels.get(kind.index()).copied().unwrap_or_default()
    }

    /// The value of a channel, when set.
    pub fn value(&self, kind: ChannelKind) -> Option<f64> {
        self.get(kind).get()
    }

    /// Sets a channel (ARIA's clipping applies; see [`Channel::new`]).
    pub fn set(&mut self, kind: ChannelKind, value: f64, strength: f64) -> &mut Self {
        if let Some(c) = self.channels.get_mut(kind.index()) {
            *c = Channel::new(value, strength);
        }
        self
    }

    /// Sets a channel to an already-built [`Channel`].
    pub(crate) fn put(&mut self, kind: ChannelKind, c: Channel) {
        if let Some(slot) = self.channels.get_mut(kind.index()) {
            *slot = c;
        }
    }

    /// `setVel(v)` at full strength, mm/s.
    pub fn set_vel(&mut self, mm_s: f64) -> &mut Self {
        self.set(ChannelKind::Vel, mm_s, MAX_STRENGTH)
    }

    /// `setDeltaHeading(d)` at full strength, degrees (+ = left).
    pub fn set_delta_heading(&mut self, deg: f64) -> &mut Self {
        self.set(ChannelKind::DeltaHeading, deg, MAX_STRENGTH)
    }

    /// `setRotVel(w)` at full strength, deg/s.
    pub fn set_rot_vel(&mut self, deg_s: f64) -> &mut Self {
        self.set(ChannelKind::RotVel, deg_s, MAX_STRENGTH)
    }

    /// `setMaxVel(v)` at full strength, mm/s.
    pub fn set_max_vel(&mut self, mm_s: f64) -> &mut Self {
        self.set(ChannelKind::MaxVel, mm_s, MAX_STRENGTH)
    }

    /// `setMaxRotVel(w)` at full strength, deg/s.
    pub fn set_max_rot_vel(&mut self, deg_s: f64) -> &mut Self {
        self.set(ChannelKind::MaxRotVel, deg_s, MAX_STRENGTH)
    }

    /// `setHeading(h)`: an absolute heading in the global (odometric) frame, degrees.
    pub fn set_heading(&mut self, deg: f64, strength: f64) -> &mut Self {
        self.heading = Channel::new(fix_angle_deg(deg), strength);
        self
    }

    /// The absolute heading request, if one is pending conversion.
    pub fn heading(&self) -> Option<f64> {
        self.heading.get()
    }

    /// ARIA's `accountForRobotHeading`: an absolute heading becomes a delta heading from the
    /// robot's current heading (normalised to (−180, 180]), with the same strength. It
    /// replaces any delta heading set directly.
    pub fn account_for_heading(&mut self, robot_th_deg: f64) {
        if self.heading.is_set() {
            let d = fix_angle_deg(self.heading.value - robot_th_deg);
            let s = self.heading.strength;
            self.set(ChannelKind::DeltaHeading, d, s);
            self.heading = Channel::default();
        }
    }

    /// The set channels, in order.
    pub fn set_channels(&self) -> impl Iterator<Item = (ChannelKind, Channel)> + '_ {
        ChannelKind::ALL
            .iter()
            .map(|k| (*k, self.get(*k)))
            .filter(|(_, c)| c.is_set())
    }
}

impl Serialize for Desired {
    /// `{"vel": [value, strength], …}` with only the set channels (and a pending `heading`).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        for (k, c) in self.set_channels() {
            m.serialize_entry(k.name(), &[round3(c.value), round3(c.strength)])?;
        }
        if self.heading.is_set() {
            m.serialize_entry(
                "heading",
                &[round3(self.heading.value), round3(self.heading.strength)],
            )?;
        }
        m.end()
    }
}

/// Three decimals are plenty in a trace and keep the lines short.
pub(crate) fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strength_is_clipped_and_tiny_strength_is_unset() {
        let mut d = Desired::new();
        d.set(ChannelKind::Vel, 100.0, 3.0);
        assert_eq!(d.get(ChannelKind::Vel).strength, 1.0);
        d.set(ChannelKind::Vel, 100.0, 1e-7);
        assert!(!d.get(ChannelKind::Vel).is_set());
        d.set(ChannelKind::Vel, f64::NAN, 1.0);
        assert!(d.is_empty());
        d.set(ChannelKind::Vel, 5.0, f64::NAN);
        assert!(d.is_empty());
    }

    #[test]
    fn absolute_heading_becomes_a_normalised_delta() {
        let mut d = Desired::new();
        d.set_heading(170.0, 0.5);
        assert!(!d.is_empty());
        d.account_for_heading(-170.0);
        let c = d.get(ChannelKind::DeltaHeading);
        assert!((c.value - (-20.0)).abs() < 1e-9, "{c:?}");
        assert_eq!(c.strength, 0.5);
        assert_eq!(d.heading(), None);
        // No heading pending: the delta stays as set.
        let mut d = Desired::new();
        d.set_delta_heading(7.0);
        d.account_for_heading(90.0);
        assert_eq!(d.value(ChannelKind::DeltaHeading), Some(7.0));
    }

    #[test]
    fn trace_form_lists_only_set_channels() {
        let mut d = Desired::new();
        d.set_vel(200.0).set_delta_heading(-1.23456);
        let j = serde_json::to_string(&d).unwrap();
        assert_eq!(j, r#"{"vel":[200.0,1.0],"delta_heading":[-1.235,1.0]}"#);
    }
}
