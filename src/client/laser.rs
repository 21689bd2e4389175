//! Reassembly of MobileSim's laser scans from their 0x60 / 0x61 packets (protocol.md §4.9).
//!
//! A scan is split over several packets sent back to back after a SIP; each carries the scan
//! length and the index of its first reading. A scan is complete when readings
//! `0..total` arrived in order; a packet that does not continue the scan in progress drops
//! it (the next packet with index 0 starts a new one), so a lost packet costs one scan,
//! never a scan stitched from two.

use std::sync::Arc;

use p3d_protocol::packet::{LaserExtPacket, LaserPacket};

/// Scans longer than this are refused (MobileSim sends 181 or 361).
pub const MAX_READINGS: u16 = 4096;

/// A complete laser scan.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LaserScan {
    /// Ranges in scan order (start angle to end angle), mm.
    pub ranges_mm: Vec<u16>,
    /// Reflectance per reading (extended packets only).
    pub reflectance: Option<Vec<u8>>,
    /// The simulator's odometric pose when the scan was taken: x mm, y mm, θ degrees
    /// (normal packets only).
    pub odometry: Option<(i16, i16, i16)>,
    /// The robot was moved by SIM_SET_POSE since the previous scan (extended packets only).
    pub moved: bool,
    /// Seconds since the session started, when the last packet arrived.
    pub t_s: f64,
}

/// Collects packets into scans.
#[derive(Debug, Default, Clone)]
pub struct LaserAssembler {
    total: u16,
    ranges: Vec<u16>,
    reflectance: Vec<u8>,
    odometry: Option<(i16, i16, i16)>,
    moved: bool,
    active: bool,
    /// Scans dropped because a packet was missing or out of order.
    pub dropped: u64,
}

impl LaserAssembler {
    /// A normal (0x60) packet; returns a scan when this packet completed one.
    pub fn on_normal(&mut self, p: &LaserPacket, t_s: f64) -> Option<Arc<LaserScan>> {
        if !self.accept(p.total, p.first) {
            return None;
        }
        if p.first == 0 {
            self.odometry = Some((p.x_mm, p.y_mm, p.th_deg));
        }
        self.ranges.extend_from_slice(&p.ranges_mm);
        self.complete(false, t_s)
    }

    /// An extended (0x61) packet.
    pub fn on_extended(&mut self, p: &LaserExtPacket, t_s: f64) -> Option<Arc<LaserScan>> {
        if !self.accept(p.total, p.first) {
            return None;
        }
        self.moved |= p.flags & 1 != 0;
        for r in &p.readings {
            self.ranges.push(r.range_mm);
            self.reflectance.push(r.reflectance);
        }
        self.complete(true, t_s)
    }

    fn accept(&mut self, total: u16, first: u16) -> bool {
        if total == 0 || total > MAX_READINGS {
            return false;
        }
        if first == 0 {
            if self.active {
                self.dropped += 1;
            }
            self.total = total;
            self.ranges.clear();
            self.reflectance.clear();
            self.odometry = None;
            self.moved = false;
            self.active = true;
            return true;
        }
        let continues =
            self.active && total == self.total && usize::from(first) == self.ranges.len();
        if !continues && self.active {
            self.dropped += 1;
            self.active = false;
        }
        continues
    }

    fn complete(&mut self, extended: bool, t_s: f64) -> Option<Arc<LaserScan>> {
        let total = usize::from(self.total);
        if self.ranges.len() < total {
            return None;
        }
        self.active = false;
        self.ranges.truncate(total);
        self.reflectance.truncate(total);
        Some(Arc::new(LaserScan {
            ranges_mm: std::mem::take(&mut self.ranges),
            reflectance: extended.then(|| std::mem::take(&mut self.reflectance)),
            odometry: self.odometry.take(),
            moved: std::mem::take(&mut self.moved),
            t_s,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use p3d_protocol::packet::LaserReading;

    fn normal(total: u16, first: u16, n: u16) -> LaserPacket {
        LaserPacket {
            x_mm: 10,
            y_mm: -20,
            th_deg: 45,
            total,
            first,
            ranges_mm: (first..first + n).collect(),
        }
    }

    #[test]
    fn assembles_a_181_reading_scan_from_six_packets() {
        let mut a = LaserAssembler::default();
        let mut scan = None;
        for first in (0..181).step_by(32) {
            let n = (181 - first).min(32);
            assert!(scan.is_none());
            scan = a.on_normal(&normal(181, first, n), 1.5);
        }
        let s = scan.unwrap();
        assert_eq!(s.ranges_mm, (0..181).collect::<Vec<u16>>());
        assert_eq!(s.odometry, Some((10, -20, 45)));
        assert_eq!(s.t_s, 1.5);
        assert_eq!(a.dropped, 0);
    }

    #[test]
    fn a_missing_packet_drops_the_scan_and_the_next_one_still_arrives() {
        let mut a = LaserAssembler::default();
        a.on_normal(&normal(100, 0, 32), 0.0);
        // 32..64 lost.
        assert!(a.on_normal(&normal(100, 64, 32), 0.0).is_none());
        assert!(a.on_normal(&normal(100, 96, 4), 0.0).is_none());
        assert_eq!(a.dropped, 1);
        a.on_normal(&normal(100, 0, 50), 0.1);
        let s = a.on_normal(&normal(100, 50, 50), 0.1).unwrap();
        assert_eq!(s.ranges_mm.len(), 100);
    }

    #[test]
    fn extended_packets_carry_reflectance_and_moved_flag() {
        let mut a = LaserAssembler::default();
        let p = |first: u16, n: u16, flags: u8| LaserExtPacket {
            total: 4,
            first,
            readings: (0..n)
                .map(|i| LaserReading {
                    range_mm: 1000 + i,
                    reflectance: i as u8,
                })
                .collect(),
            laser_index: 0,
            flags,
        };
        assert!(a.on_extended(&p(0, 2, 1), 0.0).is_none());
        let s = a.on_extended(&p(2, 2, 0), 0.0).unwrap();
        assert_eq!(s.ranges_mm, vec![1000, 1001, 1000, 1001]);
        assert_eq!(s.reflectance, Some(vec![0, 1, 0, 1]));
        assert!(s.moved);
    }

    #[test]
    fn absurd_totals_are_ignored() {
        let mut a = LaserAssembler::default();
        assert!(a.on_normal(&normal(0, 0, 0), 0.0).is_none());
        assert!(a.on_normal(&normal(60000, 0, 32), 0.0).is_none());
        // A continuation with no scan in progress.
        assert!(a.on_normal(&normal(100, 32, 32), 0.0).is_none());
    }
}
