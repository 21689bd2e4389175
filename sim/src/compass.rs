//! Simulated compass (MobileSim sends 0 in the SIP's compass byte; real P3-DX robots with a
//! TCM2 send the heading in 2-degree units).
//!
//! Convention: the map's +y axis is magnetic north and the compass reads clockwise, so a
//! robot heading θ (CCW from +x) reads (90° − θ) mod 360 on an ideal compass.
//!
//! * `ideal`: the true heading, plus optional Gaussian noise.
//! * `off`: always 0, as MobileSim.
//! * `thesis-lab`: the distortion measured in the thesis lab: facing north, east, south and
//!   west the compass read 84°, 176°, 258° and 354° (unequal 92°, 82°, 96° and 90° sectors);
//!   in between it is linear. Optional noise on top.

use rand::Rng;
use rand_distr::{Distribution, Normal};

/// The compass model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CompassModel {
    /// True heading.
    Ideal,
    /// No compass (byte 0).
    Off,
    /// The thesis lab's distorted compass.
    ThesisLab,
}

/// The raw readings at true compass 0, 90, 180 and 270 in the thesis lab.
pub const THESIS_LAB_RAW: [f64; 4] = [84.0, 176.0, 258.0, 354.0];

/// A compass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compass {
    /// The model.
    pub model: CompassModel,
    /// Noise σ, degrees (0 for none).
    pub noise_deg: f64,
}

/// True compass heading (degrees clockwise from +y, in [0, 360)) of a robot heading θ rad.
pub fn true_compass_deg(theta_rad: f64) -> f64 {
    (90.0 - theta_rad.to_degrees()).rem_euclid(360.0)
}

/// The thesis-lab distortion: true compass degrees to the raw reading in degrees.
pub fn thesis_lab_distort(true_deg: f64) -> f64 {
    let t = true_deg.rem_euclid(360.0);
    let sector = ((t / 90.0).floor() as usize).min(3);
    let lo = THESIS_LAB_RAW.get(sector).copied().unwrap_or(0.0);
    let hi = THESIS_LAB_RAW
        .get(sector + 1)
        .copied()
        .unwrap_or(THESIS_LAB_RAW[0] + 360.0);
    let f = (t - sector as f64 * 90.0) / 90.0;
    (lo + f * (hi - lo)).rem_euclid(360.0)
}

impl Compass {
    /// The SIP compass byte for a robot with true heading `theta_rad`.
    pub fn reading<R: Rng>(&self, theta_rad: f64, rng: &mut R) -> u8 {
        let deg = match self.model {
            CompassModel::Off => return 0,
            CompassModel::Ideal => true_compass_deg(theta_rad),
            CompassModel::ThesisLab => thesis_lab_distort(true_compass_deg(theta_rad)),
        };
        let noise = if self.noise_deg > 0.0 {
            Normal::new(0.0, self.noise_deg)
                .map(|n| n.sample(rng))
                .unwrap_or(0.0)
        } else {
            0.0
        };
        p3d_protocol::units::compass_raw(deg + noise)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn conventions_and_models() {
        let mut g = rand_pcg::Pcg64::seed_from_u64(1);
        let ideal = Compass {
            model: CompassModel::Ideal,
            noise_deg: 0.0,
        };
        // Facing +y (θ = 90°) is north.
        assert_eq!(ideal.reading(90f64.to_radians(), &mut g), 0);
        // Facing +x is east: 90°, byte 45.
        assert_eq!(ideal.reading(0.0, &mut g), 45);
        let off = Compass {
            model: CompassModel::Off,
            noise_deg: 3.0,
        };
        assert_eq!(off.reading(1.0, &mut g), 0);
        let lab = Compass {
            model: CompassModel::ThesisLab,
            noise_deg: 0.0,
        };
        // North, east, south, west read 84, 176, 258, 354 (bytes 42, 88, 129, 177).
        let raw: Vec<u8> = [90.0, 0.0, -90.0, 180.0]
            .iter()
            .map(|d: &f64| lab.reading(d.to_radians(), &mut g))
            .collect();
        assert_eq!(raw, vec![42, 88, 129, 177]);
        // Halfway between north and east: (84 + 176) / 2 = 130.
        assert!((thesis_lab_distort(45.0) - 130.0).abs() < 1e-9);
        // Between west and north it wraps: 354 → 444 (84).
        assert!((thesis_lab_distort(315.0) - 39.0).abs() < 1e-9);
    }

    #[test]
    fn noise_is_applied() {
        let mut g = rand_pcg::Pcg64::seed_from_u64(2);
        let noisy = Compass {
            model: CompassModel::Ideal,
            noise_deg: 5.0,
        };
        let vals: std::collections::BTreeSet<u8> =
            (0..200).map(|_| noisy.reading(0.3, &mut g)).collect();
        assert!(vals.len() > 3);
    }
}
