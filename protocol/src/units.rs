//! Robot units to SI-ish units, in one place (protocol.md §4.2, §4.4, §5.1).
//!
//! Raw values come from the wire in robot units whose size depends on the robot's parameter
//! file: DistConvFactor mm per XPOS unit (0.485 on a p3dx, 1.0 on a p3dx-sh), AngleConvFactor
//! rad per THPOS unit (4096 per turn; ARIA's files say 0.00153), 2-degree compass steps,
//! decivolts, Vel2Divisor mm/s per VEL2 unit, RangeConvFactor mm per sonar unit.

use crate::params::RobotParams;

/// Conversion factors of one robot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Conversions {
    /// mm per XPOS/YPOS unit.
    pub dist_conv: f64,
    /// rad per THPOS unit.
    pub angle_conv: f64,
    /// mm/s per wheel velocity unit.
    pub vel_conv: f64,
    /// mm per sonar range unit.
    pub range_conv: f64,
    /// Angular to wheel velocity ratio (for robots without the ROTVEL field).
    pub diff_conv: f64,
    /// mm/s per VEL2 unit.
    pub vel2_divisor: f64,
}

impl Default for Conversions {
    /// The p3dx factors.
    fn default() -> Self {
        Self {
            dist_conv: 0.485,
            angle_conv: 0.00153,
            vel_conv: 1.0,
            range_conv: 1.0,
            diff_conv: 0.0056,
            vel2_divisor: 20.0,
        }
    }
}

/// 2π / 4096: the exact size of a THPOS unit, for encoders that must be exact.
pub const THPOS_RAD: f64 = std::f64::consts::TAU / 4096.0;

impl Conversions {
    /// The factors from a parameter set.
    pub fn from_params(p: &RobotParams) -> Self {
        Self {
            dist_conv: p.dist_conv_factor,
            angle_conv: p.angle_conv_factor,
            vel_conv: p.vel_conv_factor,
            range_conv: p.range_conv_factor,
            diff_conv: p.diff_conv_factor,
            vel2_divisor: p.vel2_divisor,
        }
    }

    /// Position units to mm.
    pub fn dist_mm(&self, units: f64) -> f64 {
        units * self.dist_conv
    }

    /// THPOS units to degrees, with this robot's AngleConvFactor.
    pub fn angle_deg(&self, units: f64) -> f64 {
        (units * self.angle_conv).to_degrees()
    }

    /// Wheel velocity units to mm/s.
    pub fn vel_mm_s(&self, raw: i16) -> f64 {
        f64::from(raw) * self.vel_conv
    }

    /// A sonar range to mm, rounded as ARIA does.
    pub fn range_mm(&self, raw: u16) -> f64 {
        (f64::from(raw) * self.range_conv).round()
    }

    /// Rotational velocity in deg/s: from the SIP's ROTVEL field (0.1 deg/s) when present,
    /// else from the wheel speeds as ARIA does.
    pub fn rot_vel_deg_s(&self, rot_vel_raw: Option<i16>, left_raw: i16, right_raw: i16) -> f64 {
        match rot_vel_raw {
            Some(v) => f64::from(v) / 10.0,
            None => ((self.vel_mm_s(right_raw) - self.vel_mm_s(left_raw)) / 2.0 * self.diff_conv)
                .to_degrees(),
        }
    }

    /// A wheel speed in mm/s to VEL2 units, rounded and clamped to an i8.
    pub fn vel2_units(&self, mm_s: f64) -> i8 {
        let v = round_aria(mm_s / self.vel2_divisor);
        v.clamp(i32::from(i8::MIN), i32::from(i8::MAX)) as i8
    }

    /// mm to position units as MobileSim computes XPOS: truncated toward zero, wrapped to
    /// 16 bits.
    pub fn mm_to_pos_units(&self, mm: f64) -> u16 {
        ((mm / self.dist_conv) as i64) as u16
    }
}

/// Compass byte (2-degree steps) to degrees, as ARIA reads it.
pub fn compass_deg(raw: u8) -> f64 {
    2.0 * f64::from(raw)
}

/// Degrees to the compass byte (rounded to the nearest 2-degree step, 0..=179).
pub fn compass_raw(deg: f64) -> u8 {
    let d = deg.rem_euclid(360.0);
    ((d / 2.0).round() as u32 % 180) as u8
}

/// Decivolts to volts.
pub fn volts(decivolts: f64) -> f64 {
    decivolts / 10.0
}

/// ARIA's rounding of doubles before they go on the wire (`roundInt`): add 0.49, floor.
/// So 2.5 → 2 and −2.5 → −3.
pub fn round_aria(v: f64) -> i32 {
    let r = (v + 0.49).floor();
    if r.is_nan() {
        0
    } else {
        r.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
}

/// [`round_aria`] clamped to an i16, as `roundShort` does for command arguments.
pub fn round_short(v: f64) -> i16 {
    round_aria(v).clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16
}

/// Normalises degrees into (−180, 180], ARIA's `fixAngle` range.
pub fn fix_angle_deg(a: f64) -> f64 {
    if !a.is_finite() {
        return 0.0;
    }
    let mut r = a.rem_euclid(360.0);
    if r > 180.0 {
        r -= 360.0;
    }
    r
}

/// Normalises radians into (−π, π].
pub fn fix_angle_rad(a: f64) -> f64 {
    fix_angle_deg(a.to_degrees()).to_radians()
}

/// HOSTBAUD code for a baud rate (0 = 9600 … 4 = 115200).
pub fn baud_code(baud: u32) -> Option<i16> {
    BAUD_RATES
        .iter()
        .position(|b| *b == baud)
        .and_then(|i| i16::try_from(i).ok())
}

/// Baud rate of a HOSTBAUD code.
pub fn baud_of_code(code: i16) -> Option<u32> {
    usize::try_from(code)
        .ok()
        .and_then(|i| BAUD_RATES.get(i).copied())
}

/// The rates ARCOS can use on its HOST port, in HOSTBAUD code order.
pub const BAUD_RATES: [u32; 5] = [9600, 19200, 38400, 57600, 115200];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_matches_aria() {
        assert_eq!(round_aria(2.5), 2);
        assert_eq!(round_aria(-2.5), -3);
        assert_eq!(round_aria(2.51), 3);
        assert_eq!(round_short(1e9), i16::MAX);
        assert_eq!(round_short(f64::NAN), 0);
    }

    #[test]
    fn angles() {
        assert_eq!(fix_angle_deg(180.0), 180.0);
        assert_eq!(fix_angle_deg(-180.0), 180.0);
        assert_eq!(fix_angle_deg(190.0), -170.0);
        assert_eq!(fix_angle_deg(-725.0), -5.0);
        assert_eq!(fix_angle_deg(f64::INFINITY), 0.0);
    }

    #[test]
    fn factors() {
        let c = Conversions::default();
        assert!((c.dist_mm(2061.0) - 999.585).abs() < 1e-9);
        assert!((c.angle_deg(1023.0) - 89.68).abs() < 0.01);
        assert_eq!(c.vel2_units(-100.0), -5);
        assert_eq!(c.vel2_units(1e6), 127);
        assert_eq!(compass_deg(45), 90.0);
        assert_eq!(compass_raw(90.0), 45);
        assert_eq!(compass_raw(359.5), 0);
        assert_eq!(c.mm_to_pos_units(1000.0), 2061);
        assert_eq!(c.rot_vel_deg_s(Some(300), 0, 0), 30.0);
        assert_eq!(baud_code(38400), Some(2));
        assert_eq!(baud_of_code(4), Some(115200));
        assert_eq!(baud_of_code(5), None);
    }
}
