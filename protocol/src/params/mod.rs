//! Robot parameters: ARIA `.p` files and the embedded defaults (protocol.md §5).
//!
//! A `.p` file is text: `Section <name>` lines, `Keyword value…` lines, `;` comments, and
//! one `SonarUnit <n> <x> <y> <heading>` line per transducer. Keywords are matched without
//! regard to case, as ARIA does. Unknown keywords are kept (in [`RobotParams::extra`]) so a
//! file from a newer ARIA still loads.
//!
//! [`RobotParams::for_subclass`] picks the embedded set by the SYNC2 subclass; an unknown
//! subclass falls back to p3dx with a warning instead of failing, because refusing to drive
//! a robot over a parameter file (ARIA's behaviour) helps no one.

mod parse;

use std::collections::BTreeMap;

pub use parse::ParamsError;

/// One sonar transducer's pose on the robot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SonarUnit {
    /// Transducer number as sent in SIPs.
    pub number: u8,
    /// Forward offset from the centre of rotation, mm.
    pub x_mm: f64,
    /// Leftward offset, mm.
    pub y_mm: f64,
    /// Heading of the acoustic axis, degrees CCW from forward.
    pub heading_deg: f64,
}

/// The parameters ARIA reads from a robot's `.p` file that matter to p3d.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotParams {
    /// Robot class ("Pioneer").
    pub class: String,
    /// Subclass ("p3dx").
    pub subclass: String,
    /// Radius, mm.
    pub robot_radius: f64,
    /// Half-height to diagonal of the octagon, mm.
    pub robot_diagonal: f64,
    /// Width, mm.
    pub robot_width: f64,
    /// Length, mm.
    pub robot_length: f64,
    /// Centre of rotation to the front, mm.
    pub robot_length_front: f64,
    /// Centre of rotation to the rear, mm.
    pub robot_length_rear: f64,
    /// Turns in place.
    pub holonomic: bool,
    /// Absolute maximum rotational velocity, deg/s (used without CONFIG).
    pub max_rot_vel: f64,
    /// Absolute maximum translational velocity, mm/s (used without CONFIG).
    pub max_vel: f64,
    /// Absolute maximum lateral velocity, mm/s.
    pub max_lat_vel: f64,
    /// The firmware has a MOVE command.
    pub has_move_command: bool,
    /// Ask for IO packets after connecting.
    pub request_io_packets: bool,
    /// Ask for encoder packets after connecting.
    pub request_encoder_packets: bool,
    /// Baud rate to switch to on serial links (0 = never).
    pub switch_to_baud_rate: u32,
    /// Radians per THPOS unit (the files say 0.00153, not 2π/4096).
    pub angle_conv_factor: f64,
    /// mm per XPOS/YPOS unit.
    pub dist_conv_factor: f64,
    /// mm/s per wheel velocity unit.
    pub vel_conv_factor: f64,
    /// mm per sonar range unit.
    pub range_conv_factor: f64,
    /// Ratio of angular to wheel velocity (used only without the ROTVEL tail field).
    pub diff_conv_factor: f64,
    /// mm/s per VEL2 unit.
    pub vel2_divisor: f64,
    /// Gyro scaling factor.
    pub gyro_scaler: f64,
    /// Front bump ring enabled in the file.
    pub front_bumpers: bool,
    /// Segments of the front ring.
    pub num_front_bumpers: u8,
    /// Rear bump ring enabled in the file.
    pub rear_bumpers: bool,
    /// Segments of the rear ring.
    pub num_rear_bumpers: u8,
    /// Number of IR sensors.
    pub ir_num: u8,
    /// SETV/SETRV may be sent.
    pub settable_vel_maxes: bool,
    /// SETA/SETRA may be sent.
    pub settable_accs_decs: bool,
    /// Desired max translational velocity (0 = firmware's).
    pub trans_vel_max: f64,
    /// Desired max rotational velocity (0 = firmware's).
    pub rot_vel_max: f64,
    /// Translational acceleration (0 = firmware's).
    pub trans_accel: f64,
    /// Translational deceleration (0 = firmware's).
    pub trans_decel: f64,
    /// Rotational acceleration (0 = firmware's).
    pub rot_accel: f64,
    /// Rotational deceleration (0 = firmware's).
    pub rot_decel: f64,
    /// Compass type ("robot" = heading in the SIP).
    pub compass_type: String,
    /// Sonar transducers, by number.
    pub sonar: Vec<SonarUnit>,
    /// Every keyword not listed above, lower-cased, with its raw value.
    pub extra: BTreeMap<String, String>,
}

const EMBEDDED: &[(&str, &str)] = &[
    ("p3dx", include_str!("../../params/p3dx.p")),
    ("p3dx-sh", include_str!("../../params/p3dx-sh.p")),
    ("p3at", include_str!("../../params/p3at.p")),
    ("p3at-sh", include_str!("../../params/p3at-sh.p")),
];

impl RobotParams {
    /// Parses a `.p` file's text.
    pub fn parse(text: &str) -> Result<Self, ParamsError> {
        parse::parse(text)
    }

    /// Parses `text` on top of these parameters, as ARIA loads `params/<name>.p` over the
    /// subclass file: keywords present in `text` replace ours, the rest stay.
    pub fn overlay(&self, text: &str) -> Result<Self, ParamsError> {
        parse::parse_onto(self.clone(), text)
    }

    /// The embedded parameter set for a subclass (compared in lower case), if there is one.
    pub fn embedded(subclass: &str) -> Option<Self> {
        let want = subclass.to_ascii_lowercase();
        EMBEDDED
            .iter()
            .find(|(name, _)| *name == want)
            .and_then(|(_, text)| Self::parse(text).ok())
    }

    /// Names of the embedded parameter sets.
    pub fn embedded_names() -> impl Iterator<Item = &'static str> {
        EMBEDDED.iter().map(|(n, _)| *n)
    }

    /// The parameters for a SYNC2 subclass; an unknown one gives p3dx and a warning.
    pub fn for_subclass(subclass: &str) -> Self {
        match Self::embedded(subclass) {
            Some(p) => p,
            None => {
                tracing::warn!(
                    subclass,
                    "no parameters for this robot subclass; using p3dx's"
                );
                Self::p3dx()
            }
        }
    }

    /// The Pioneer 3-DX defaults.
    pub fn p3dx() -> Self {
        Self::embedded("p3dx").unwrap_or_else(Self::builtin_p3dx)
    }

    /// The P3-DX values without any file, used only if the embedded file were unreadable
    /// (a test makes sure it is not).
    fn builtin_p3dx() -> Self {
        RobotParams {
            class: "Pioneer".into(),
            subclass: "p3dx".into(),
            robot_radius: 250.0,
            robot_diagonal: 120.0,
            robot_width: 425.0,
            robot_length: 511.0,
            robot_length_front: 210.0,
            robot_length_rear: 301.0,
            holonomic: true,
            max_rot_vel: 500.0,
            max_vel: 2200.0,
            max_lat_vel: 0.0,
            has_move_command: true,
            request_io_packets: false,
            request_encoder_packets: false,
            switch_to_baud_rate: 38400,
            angle_conv_factor: 0.00153,
            dist_conv_factor: 0.485,
            vel_conv_factor: 1.0,
            range_conv_factor: 1.0,
            diff_conv_factor: 0.0056,
            vel2_divisor: 20.0,
            gyro_scaler: 1.626,
            front_bumpers: false,
            num_front_bumpers: 5,
            rear_bumpers: false,
            num_rear_bumpers: 5,
            ir_num: 0,
            settable_vel_maxes: true,
            settable_accs_decs: true,
            trans_vel_max: 0.0,
            rot_vel_max: 0.0,
            trans_accel: 0.0,
            trans_decel: 0.0,
            rot_accel: 0.0,
            rot_decel: 0.0,
            compass_type: "robot".into(),
            sonar: Vec::new(),
            extra: BTreeMap::new(),
        }
    }

    /// The sonar unit with this number.
    pub fn sonar_unit(&self, number: u8) -> Option<&SonarUnit> {
        self.sonar.iter().find(|s| s.number == number)
    }

    /// Unit conversions for this robot.
    pub fn conversions(&self) -> crate::units::Conversions {
        crate::units::Conversions::from_params(self)
    }
}

#[cfg(test)]
mod tests;
