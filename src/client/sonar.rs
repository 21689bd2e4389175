//! Sonar range buffers with ARIA's `currentReadingPolar` semantics (protocol.md §6.1).
//!
//! A [`RangeBuffer`] holds global (x, y) points with the time they were read, oldest first,
//! with a fixed capacity (the oldest is overwritten) and a maximum age. The *current* buffer
//! takes every new sonar reading whose point is within 5000 mm of the robot centre (24
//! readings, 5 s); the *cumulative* one those within 3000 mm (64 readings, 15 s), where a
//! reading within 50 mm of a buffered point replaces that point.
//!
//! [`RangeBuffer::closest_polar`] is `currentReadingPolar`: bearings are measured from the
//! robot's *current* pose, normalised to (−180, 180]; both bounds are exclusive; start > end
//! sweeps CCW through ±180; start == end (after normalisation, so also (−180, 180) and
//! (0, 360)) matches nothing; the result is the smallest distance from the robot centre,
//! clamped to the maximum range, or the maximum range with no angle when nothing qualifies.

use std::collections::VecDeque;

use p3d_protocol::odometry::PoseMm;
use p3d_protocol::units::fix_angle_deg;

/// One buffered reading: a global point and when it was read.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RangePoint {
    /// Global x, mm.
    pub x_mm: f64,
    /// Global y, mm.
    pub y_mm: f64,
    /// Seconds since the session started.
    pub t_s: f64,
}

/// The answer of a polar query.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Closest {
    /// Distance from the robot centre to the closest qualifying point, mm; the maximum
    /// range when nothing qualifies (ARIA returns 5000 for sonar).
    pub range_mm: f64,
    /// Bearing of that point from the robot's heading, degrees (+ = left); `None` when
    /// nothing qualified (ARIA leaves its angle argument untouched).
    pub angle_deg: Option<f64>,
}

/// ARIA's `angleBetween`: whether `angle` lies strictly between `start` and `end`, going CCW.
pub fn angle_between(angle: f64, start: f64, end: f64) -> bool {
    let (a, s, e) = (
        fix_angle_deg(angle),
        fix_angle_deg(start),
        fix_angle_deg(end),
    );
    (s < e && a > s && a < e) || (s > e && (a > s || a < e))
}

/// Bearing of a global point from a pose, normalised to (−180, 180].
pub fn bearing_deg(from: &PoseMm, x_mm: f64, y_mm: f64) -> f64 {
    let dy = y_mm - from.y_mm;
    let dx = x_mm - from.x_mm;
    fix_angle_deg(dy.atan2(dx).to_degrees() - from.th_deg)
}

/// A bounded, time-limited buffer of global points.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RangeBuffer {
    points: VecDeque<RangePoint>,
    capacity: usize,
    max_age_s: f64,
    max_range_mm: f64,
}

impl RangeBuffer {
    /// An empty buffer.
    pub fn new(capacity: usize, max_age_s: f64, max_range_mm: f64) -> Self {
        Self {
            points: VecDeque::with_capacity(capacity),
            capacity,
            max_age_s,
            max_range_mm,
        }
    }

    /// Points, oldest first.
    pub fn points(&self) -> impl ExactSizeIterator<Item = &RangePoint> + '_ {
        self.points.iter()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The range returned when nothing qualifies, mm.
    pub fn max_range_mm(&self) -> f64 {
        self.max_range_mm
    }

    /// Drops everything.
    pub fn clear(&mut self) {
        self.points.clear();
    }

    /// Adds a point, overwriting the oldest when full.
    pub fn push(&mut self, p: RangePoint) {
        if self.capacity == 0 {
            return;
        }
        if self.points.len() >= self.capacity {
            self.points.pop_front();
        }
        self.points.push_back(p);
    }

    /// Adds a point unless one lies within `spacing_mm`: then that point is replaced by the
    /// new one (which becomes the newest). Returns whether a new slot was taken.
    pub fn push_spaced(&mut self, p: RangePoint, spacing_mm: f64) -> bool {
        let d2 = spacing_mm * spacing_mm;
        let near = self.points.iter().position(|q| {
            let (dx, dy) = (q.x_mm - p.x_mm, q.y_mm - p.y_mm);
            dx * dx + dy * dy < d2
        });
        match near {
            Some(i) => {
                self.points.remove(i);
                self.points.push_back(p);
                false
            }
            None => {
                self.push(p);
                true
            }
        }
    }

    /// Removes points older than the maximum age at time `now_s`.
    pub fn expire(&mut self, now_s: f64) {
        while self
            .points
            .front()
            .is_some_and(|p| now_s - p.t_s > self.max_age_s)
        {
            self.points.pop_front();
        }
    }

    /// `currentReadingPolar(start, end)` from `pose` (see the module docs).
    pub fn closest_polar(&self, pose: &PoseMm, start_deg: f64, end_deg: f64) -> Closest {
        let mut best: Option<(f64, f64)> = None;
        for p in &self.points {
            let b = bearing_deg(pose, p.x_mm, p.y_mm);
            if !angle_between(b, start_deg, end_deg) {
                continue;
            }
            let d = (p.x_mm - pose.x_mm).hypot(p.y_mm - pose.y_mm);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, b));
            }
        }
        match best {
            Some((d, b)) => Closest {
                range_mm: d.min(self.max_range_mm),
                angle_deg: Some(b),
            },
            None => Closest {
                range_mm: self.max_range_mm,
                angle_deg: None,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn buf_with(points: &[(f64, f64)]) -> RangeBuffer {
        let mut b = RangeBuffer::new(24, 5.0, 5000.0);
        for (x, y) in points {
            b.push(RangePoint {
                x_mm: *x,
                y_mm: *y,
                t_s: 0.0,
            });
        }
        b
    }

    const ORIGIN: PoseMm = PoseMm {
        x_mm: 0.0,
        y_mm: 0.0,
        th_deg: 0.0,
    };

    #[test]
    fn front_half_and_bearing_sign() {
        // Ahead-left at 1000 mm, behind at 500 mm.
        let b = buf_with(&[(707.1, 707.1), (-500.0, 0.0)]);
        let c = b.closest_polar(&ORIGIN, -90.0, 90.0);
        assert!((c.range_mm - 1000.0).abs() < 0.1);
        assert!((c.angle_deg.unwrap() - 45.0).abs() < 0.01);
        // Behind is bearing 180 (not −180): it is in (170, −170).
        let c = b.closest_polar(&ORIGIN, 170.0, -170.0);
        assert_eq!(c.angle_deg, Some(180.0));
        assert!((c.range_mm - 500.0).abs() < 1e-9);
    }

    #[test]
    fn bounds_are_exclusive() {
        let b = buf_with(&[(1000.0, 0.0)]); // bearing exactly 0
        assert_eq!(b.closest_polar(&ORIGIN, 0.0, 90.0).angle_deg, None);
        assert_eq!(b.closest_polar(&ORIGIN, -90.0, 0.0).angle_deg, None);
        assert_eq!(b.closest_polar(&ORIGIN, -0.001, 0.001).angle_deg, Some(0.0));
    }

    #[test]
    fn wrapping_ranges_exclude_their_gap() {
        // (10, 0): everything except [0, 10]; (1, 0): ARIA's "all around" idiom.
        let at = |deg: f64| {
            let r = deg.to_radians();
            (1000.0 * r.cos(), 1000.0 * r.sin())
        };
        for (deg, in_10_0, in_1_0) in [
            (5.0, false, true),
            (0.5, false, false),
            (9.99, false, true),
            (10.01, true, true),
            (0.0, false, false),
            (-5.0, true, true),
            (90.0, true, true),
            (180.0, true, true),
            (11.0, true, true),
        ] {
            let b = buf_with(&[at(deg)]);
            assert_eq!(
                b.closest_polar(&ORIGIN, 10.0, 0.0).angle_deg.is_some(),
                in_10_0,
                "(10, 0) at {deg}"
            );
            assert_eq!(
                b.closest_polar(&ORIGIN, 1.0, 0.0).angle_deg.is_some(),
                in_1_0,
                "(1, 0) at {deg}"
            );
        }
    }

    #[test]
    fn degenerate_ranges_match_nothing() {
        let b = buf_with(&[(1000.0, 0.0), (0.0, 1000.0), (-1000.0, 0.0), (0.0, -800.0)]);
        for (s, e) in [(-180.0, 180.0), (0.0, 360.0), (45.0, 45.0), (90.0, 450.0)] {
            let c = b.closest_polar(&ORIGIN, s, e);
            assert_eq!(
                c,
                Closest {
                    range_mm: 5000.0,
                    angle_deg: None
                },
                "({s}, {e})"
            );
        }
        // Out-of-range bounds are normalised: (350, 10) is (−10, 10).
        assert_eq!(b.closest_polar(&ORIGIN, 350.0, 10.0).angle_deg, Some(0.0));
    }

    #[test]
    fn empty_returns_max_range() {
        let b = RangeBuffer::new(24, 5.0, 5000.0);
        assert_eq!(b.closest_polar(&ORIGIN, -90.0, 90.0).range_mm, 5000.0);
    }

    #[test]
    fn distance_is_from_centre_and_clamped_with_angle() {
        // A point that was inside the range when read but is beyond it now.
        let b = buf_with(&[(6000.0, 0.0)]);
        let c = b.closest_polar(&ORIGIN, -10.0, 10.0);
        assert_eq!(c.range_mm, 5000.0);
        assert_eq!(c.angle_deg, Some(0.0));
    }

    #[test]
    fn bearing_follows_the_current_pose() {
        let b = buf_with(&[(1000.0, 1000.0)]);
        // Robot at (1000, 0) facing +y: the point is straight ahead, 1000 mm away.
        let pose = PoseMm::new(1000.0, 0.0, 90.0);
        let c = b.closest_polar(&pose, -5.0, 5.0);
        assert!((c.range_mm - 1000.0).abs() < 1e-9);
        assert!(c.angle_deg.unwrap().abs() < 1e-9);
        // Facing −y it is behind.
        let pose = PoseMm::new(1000.0, 0.0, -90.0);
        assert_eq!(b.closest_polar(&pose, -90.0, 90.0).angle_deg, None);
    }

    #[test]
    fn capacity_and_age() {
        let mut b = RangeBuffer::new(3, 5.0, 5000.0);
        for i in 0..5 {
            b.push(RangePoint {
                x_mm: f64::from(i),
                y_mm: 0.0,
                t_s: f64::from(i),
            });
        }
        let xs: Vec<f64> = b.points().map(|p| p.x_mm).collect();
        assert_eq!(xs, vec![2.0, 3.0, 4.0]);
        b.expire(8.0);
        assert_eq!(b.len(), 2, "the reading at t=2 is 6 s old");
        b.expire(9.0);
        assert_eq!(b.len(), 1, "age 5 s exactly stays");
    }

    #[test]
    fn spaced_push_replaces_near_points() {
        let mut b = RangeBuffer::new(64, 15.0, 3000.0);
        let p = |x: f64, t: f64| RangePoint {
            x_mm: x,
            y_mm: 0.0,
            t_s: t,
        };
        assert!(b.push_spaced(p(1000.0, 0.0), 50.0));
        assert!(b.push_spaced(p(2000.0, 0.0), 50.0));
        assert!(!b.push_spaced(p(1030.0, 1.0), 50.0));
        let pts: Vec<(f64, f64)> = b.points().map(|q| (q.x_mm, q.t_s)).collect();
        assert_eq!(pts, vec![(2000.0, 0.0), (1030.0, 1.0)]);
        assert!(b.push_spaced(p(1080.0, 2.0), 50.0));
    }

    #[test]
    fn ties_keep_the_oldest() {
        let b = buf_with(&[(0.0, 1000.0), (0.0, -1000.0)]);
        let c = b.closest_polar(&ORIGIN, 1.0, 0.0);
        assert_eq!(c.angle_deg, Some(90.0));
    }
}
