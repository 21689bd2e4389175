//! The simulated SICK LMS200 MobileSim offers to ARIA programs (protocol.md §3.3, §4.9).
//!
//! ARIA's simulated-laser driver configures it with the old commands 36 (start angle, deg),
//! 37 (end angle, deg), 38 (increment, 1/100 deg) and enables it with 35 = 2 (extended 0x61
//! packets); newer clients use SIM_LRF_* (230–233). A scan is ray-cast from the laser's pose
//! right after each SIP and split into packets of at most 32 readings.

use nalgebra::{Isometry2, Point2, UnitComplex};
use p3d_protocol::packet::{LaserExtPacket, LaserPacket, LaserReading, ServerPacket};
use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::fleet::Obstacles;

/// LMS200 range limit in its default mode, mm.
pub const LMS200_MAX_RANGE_MM: f64 = 32_000.0;
/// Range noise σ of an LMS200, mm (its datasheet gives ±15 mm systematic, 5 mm σ).
pub const LMS200_NOISE_MM: f64 = 5.0;

/// Packet flavour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaserMode {
    /// Not sending.
    Off,
    /// 0x60 packets.
    Normal,
    /// 0x61 packets.
    Extended,
}

/// The laser's configuration and scan state.
#[derive(Debug, Clone)]
pub struct Laser {
    /// Mode.
    pub mode: LaserMode,
    /// First beam, degrees (robot frame).
    pub start_deg: f64,
    /// Last beam, degrees.
    pub end_deg: f64,
    /// Beam spacing, degrees.
    pub increment_deg: f64,
    /// Mounting offset forward, mm.
    pub x_mm: f64,
    /// The robot was moved by SIM_SET_POSE since the last packet.
    pub moved: bool,
}

impl Laser {
    /// The default configuration (-90..90 at 1°), off.
    pub fn new(x_mm: f64) -> Self {
        Self {
            mode: LaserMode::Off,
            start_deg: -90.0,
            end_deg: 90.0,
            increment_deg: 1.0,
            x_mm,
            moved: false,
        }
    }

    /// Enable command value: 0 off, 1 normal, 2 extended.
    pub fn enable(&mut self, v: i16) {
        self.mode = match v {
            0 => LaserMode::Off,
            1 => LaserMode::Normal,
            _ => LaserMode::Extended,
        };
    }

    /// Sets the increment from hundredths of a degree (ignoring nonsense values).
    pub fn set_increment_hundredths(&mut self, v: i32) {
        if v > 0 && v <= 9000 {
            self.increment_deg = f64::from(v) / 100.0;
        }
    }

    /// Number of readings per scan.
    pub fn readings(&self) -> usize {
        let span = (self.end_deg - self.start_deg).abs();
        if self.increment_deg <= 0.0 {
            return 1;
        }
        ((span / self.increment_deg).round() as usize + 1).min(2000)
    }

    /// One scan's packets, or none when off. `true_pose` places the rays; `odo` (mm, mm,
    /// deg) goes into 0x60 packets.
    pub fn scan_packets<R: Rng, O: Obstacles + ?Sized>(
        &mut self,
        true_pose: &Isometry2<f64>,
        odo: (f64, f64, f64),
        world: &O,
        clear: f64,
        rng: &mut R,
    ) -> Vec<ServerPacket> {
        if self.mode == LaserMode::Off {
            return Vec::new();
        }
        let origin = true_pose * Point2::new(self.x_mm, 0.0);
        let n = self.readings();
        let step = if self.end_deg >= self.start_deg {
            self.increment_deg
        } else {
            -self.increment_deg
        };
        let noise = Normal::new(0.0, LMS200_NOISE_MM).ok();
        let headings: Vec<UnitComplex<f64>> = (0..n)
            .map(|i| {
                let a = (self.start_deg + step * i as f64).to_radians();
                true_pose.rotation * UnitComplex::new(a)
            })
            .collect();
        let ranges: Vec<u16> = world
            .see_rays(origin, &headings, LMS200_MAX_RANGE_MM, clear)
            .into_iter()
            .map(|hit| match hit {
                Some(h) => {
                    let e = noise.map(|d| d.sample(rng)).unwrap_or(0.0);
                    (h.distance + e).clamp(0.0, LMS200_MAX_RANGE_MM).round() as u16
                }
                None => LMS200_MAX_RANGE_MM as u16,
            })
            .collect();
        let total = n as u16;
        let moved = std::mem::take(&mut self.moved);
        let clamp16 = |v: f64| v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
        ranges
            .chunks(p3d_protocol::packet::laser::READINGS_PER_PACKET)
            .enumerate()
            .map(|(k, chunk)| {
                let first = (k * p3d_protocol::packet::laser::READINGS_PER_PACKET) as u16;
                match self.mode {
                    LaserMode::Normal => ServerPacket::Laser(LaserPacket {
                        x_mm: clamp16(odo.0),
                        y_mm: clamp16(odo.1),
                        th_deg: clamp16(odo.2),
                        total,
                        first,
                        ranges_mm: chunk.to_vec(),
                    }),
                    _ => ServerPacket::LaserExt(LaserExtPacket {
                        total,
                        first,
                        readings: chunk
                            .iter()
                            .map(|&range_mm| LaserReading {
                                range_mm,
                                reflectance: 0,
                            })
                            .collect(),
                        laser_index: 0,
                        flags: u8::from(moved),
                    }),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Segment, Surface, World};
    use rand::SeedableRng;

    #[test]
    fn default_scan_is_181_readings_in_six_packets() {
        let w = World::from_segments(
            vec![Segment {
                a: Point2::new(2000.0, -10_000.0),
                b: Point2::new(2000.0, 10_000.0),
                surface: Surface::Smooth,
            }],
            Isometry2::identity(),
        );
        let mut l = Laser::new(0.0);
        let mut g = rand_pcg::Pcg64::seed_from_u64(3);
        assert!(l
            .scan_packets(&Isometry2::identity(), (0.0, 0.0, 0.0), &w, 0.0, &mut g)
            .is_empty());
        l.enable(2);
        let pk = l.scan_packets(&Isometry2::identity(), (0.0, 0.0, 0.0), &w, 0.0, &mut g);
        assert_eq!(pk.len(), 6);
        let mut all = Vec::new();
        for p in &pk {
            let ServerPacket::LaserExt(e) = p else {
                panic!()
            };
            assert_eq!(e.total, 181);
            assert_eq!(usize::from(e.first), all.len());
            all.extend(e.readings.iter().map(|r| r.range_mm));
            // Fits in a MobileSim-sized frame.
            assert!(p.to_bytes().unwrap().len() <= 207);
        }
        assert_eq!(all.len(), 181);
        // Straight ahead (index 90) the wall is 2 m away; at ±90° nothing.
        assert!((f64::from(all[90]) - 2000.0).abs() < 30.0);
        assert_eq!(all[0], 32000);
        l.set_increment_hundredths(50);
        assert_eq!(l.readings(), 361);
    }
}
