//! Odometry as ARIA integrates it (protocol.md §4.4), so a p3d pose equals ARIA's.
//!
//! * The first SIP only defines the reference: its raw pose becomes the encoder pose and the
//!   encoder-to-global transform is set so the global pose stays what it was (0,0,0 for a
//!   fresh client). ARIA never uses absolute odometry, only differences.
//! * Later SIPs: 15-bit XPOS/YPOS differences unwrapped at ±0x1000 (so more than 0x1000 units
//!   between two SIPs, about 1986 mm on a p3dx, is misread, exactly as ARIA misreads it),
//!   THPOS differences converted with the parameter file's AngleConvFactor and added with
//!   angle normalisation (so a ±4096 jump is harmless).
//!
//! Headings are kept in degrees, as ARIA's `ArPose` does, because ARIA's printed values
//! (19.9°, not 19.95°, at the end of `amrisim_b_driveSonar`) follow from that arithmetic.

use nalgebra::{Isometry2, Vector2};

use crate::units::{fix_angle_deg, Conversions};

/// A planar pose in ARIA's units: mm, mm, degrees in (−180, 180].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct PoseMm {
    /// x, mm.
    pub x_mm: f64,
    /// y, mm.
    pub y_mm: f64,
    /// Heading, degrees.
    pub th_deg: f64,
}

impl PoseMm {
    /// A pose.
    pub fn new(x_mm: f64, y_mm: f64, th_deg: f64) -> Self {
        Self { x_mm, y_mm, th_deg }
    }

    /// As a nalgebra isometry (mm, radians).
    pub fn to_isometry(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x_mm, self.y_mm), self.th_deg.to_radians())
    }

    /// From a nalgebra isometry (mm, radians).
    pub fn from_isometry(iso: &Isometry2<f64>) -> Self {
        Self {
            x_mm: iso.translation.x,
            y_mm: iso.translation.y,
            th_deg: fix_angle_deg(iso.rotation.angle().to_degrees()),
        }
    }
}

/// A rigid 2D transform taking one frame's poses to another's.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transform {
    dth_deg: f64,
    cos: f64,
    sin: f64,
    from: PoseMm,
    to: PoseMm,
}

impl Transform {
    /// The transform that maps `from` onto `to`.
    fn mapping(from: PoseMm, to: PoseMm) -> Self {
        let dth_deg = to.th_deg - from.th_deg;
        let (sin, cos) = dth_deg.to_radians().sin_cos();
        Self {
            dth_deg,
            cos,
            sin,
            from,
            to,
        }
    }

    fn apply(&self, p: PoseMm) -> PoseMm {
        let dx = p.x_mm - self.from.x_mm;
        let dy = p.y_mm - self.from.y_mm;
        PoseMm {
            x_mm: self.to.x_mm + self.cos * dx - self.sin * dy,
            y_mm: self.to.y_mm + self.sin * dx + self.cos * dy,
            th_deg: fix_angle_deg(p.th_deg + self.dth_deg),
        }
    }
}

/// What one SIP changed.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct OdometryDelta {
    /// Change of x in the encoder frame, mm.
    pub dx_mm: f64,
    /// Change of y in the encoder frame, mm.
    pub dy_mm: f64,
    /// Change of heading, degrees.
    pub dth_deg: f64,
}

/// ARIA's odometry integrator.
#[derive(Debug, Clone)]
pub struct Odometry {
    conv: Conversions,
    last: Option<(i32, i32, i16)>,
    encoder: PoseMm,
    transform: Transform,
    global: PoseMm,
}

impl Odometry {
    /// A fresh integrator: the first SIP will define the global pose (0,0,0).
    pub fn new(conv: Conversions) -> Self {
        Self {
            conv,
            last: None,
            encoder: PoseMm::default(),
            transform: Transform::mapping(PoseMm::default(), PoseMm::default()),
            global: PoseMm::default(),
        }
    }

    /// Feeds one SIP's XPOS, YPOS and THPOS.
    pub fn on_sip(&mut self, x_raw: u16, y_raw: u16, th_raw: i16) -> OdometryDelta {
        let x = i32::from(x_raw & 0x7FFF);
        let y = i32::from(y_raw & 0x7FFF);
        let Some((lx, ly, lth)) = self.last.replace((x, y, th_raw)) else {
            self.encoder = PoseMm {
                x_mm: self.conv.dist_mm(f64::from(x)),
                y_mm: self.conv.dist_mm(f64::from(y)),
                th_deg: fix_angle_deg(self.conv.angle_deg(f64::from(th_raw))),
            };
            self.transform = Transform::mapping(self.encoder, self.global);
            return OdometryDelta::default();
        };
        let unwrap = |d: i32| {
            if d > 0x1000 {
                d - 0x8000
            } else if d < -0x1000 {
                d + 0x8000
            } else {
                d
            }
        };
        let qx = unwrap(x - lx);
        let qy = unwrap(y - ly);
        let qth = i32::from(th_raw) - i32::from(lth);
        let delta = OdometryDelta {
            dx_mm: self.conv.dist_mm(f64::from(qx)),
            dy_mm: self.conv.dist_mm(f64::from(qy)),
            dth_deg: self.conv.angle_deg(f64::from(qth)),
        };
        self.encoder.x_mm += delta.dx_mm;
        self.encoder.y_mm += delta.dy_mm;
        self.encoder.th_deg = fix_angle_deg(self.encoder.th_deg + delta.dth_deg);
        self.global = self.transform.apply(self.encoder);
        delta
    }

    /// The global pose (ARIA's `getPose`).
    pub fn pose(&self) -> PoseMm {
        self.global
    }

    /// The raw encoder pose (ARIA's `getRawEncoderPose`).
    pub fn encoder_pose(&self) -> PoseMm {
        self.encoder
    }

    /// Moves the global frame so the current pose becomes `pose` (ARIA's `moveTo`).
    pub fn move_to(&mut self, pose: PoseMm) {
        self.global = pose;
        self.transform = Transform::mapping(self.encoder, pose);
    }

    /// Whether a SIP has defined the reference yet.
    pub fn started(&self) -> bool {
        self.last.is_some()
    }

    /// Forget the reference, e.g. after a reconnect: the next SIP defines it again while
    /// the global pose is kept.
    pub fn restart(&mut self) {
        self.last = None;
    }

    /// The factors in use.
    pub fn conversions(&self) -> Conversions {
        self.conv
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_sip_defines_origin() {
        let mut o = Odometry::new(Conversions::default());
        o.on_sip(2061, 1030, 1023);
        assert_eq!(o.pose(), PoseMm::default());
        // 100 units forward in x of the encoder frame, which is rotated by ~90°: the robot
        // moved along its own heading, so the global pose moves along +x.
        o.on_sip(2161, 1030, 1023);
        let p = o.pose();
        assert!((p.y_mm + 48.5).abs() < 0.1, "{p:?}");
    }

    #[test]
    fn wraps_15_bits_both_ways() {
        let mut o = Odometry::new(Conversions::default());
        o.on_sip(0x7FF0, 0x0005, 0);
        o.on_sip(0x0010, 0x7FFB, 0);
        let p = o.pose();
        assert!((p.x_mm - 32.0 * 0.485).abs() < 1e-9);
        assert!((p.y_mm + 10.0 * 0.485).abs() < 1e-9);
        // The top bit of XPOS is not part of the counter.
        o.on_sip(0x8010, 0xFFFB, 0);
        assert!((o.pose().x_mm - 32.0 * 0.485).abs() < 1e-9);
    }

    #[test]
    fn heading_jump_is_normalised() {
        let mut o = Odometry::new(Conversions::default());
        o.on_sip(0, 0, 2040);
        o.on_sip(0, 0, -2040);
        // −4080 units is 16 units CCW modulo a turn; with the file's AngleConvFactor the
        // turn is not exactly 4096 units, so ARIA ends up at +2.34°, not +1.41°.
        let th = o.pose().th_deg;
        let expected = (-4080.0 * 0.00153f64).to_degrees() + 360.0;
        assert!((th - expected).abs() < 1e-9, "{th}");
        assert!((th - 2.3368).abs() < 1e-3);
    }

    #[test]
    fn move_to_keeps_later_deltas_consistent() {
        let mut o = Odometry::new(Conversions {
            dist_conv: 1.0,
            ..Conversions::default()
        });
        o.on_sip(0, 0, 0);
        o.move_to(PoseMm::new(1000.0, 0.0, 90.0));
        o.on_sip(100, 0, 0);
        let p = o.pose();
        assert!(
            (p.x_mm - 1000.0).abs() < 1e-9 && (p.y_mm - 100.0).abs() < 1e-9,
            "{p:?}"
        );
        assert_eq!(p.th_deg, 90.0);
    }
}
