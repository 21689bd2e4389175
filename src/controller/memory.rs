//! A short memory of where the sonar and the bumpers found something, for the safety layer
//! and the wall follower.
//!
//! A sonar reading is one echo every 40 ms per array, and the realistic sonar (like a real
//! one) misses a smooth wall met at a glancing angle: a wall that returned no echo this cycle
//! is still there. So every echo is kept, as a point in the odometric frame, for
//! [`MemoryParams::keep_s`] (odometry drifts little in that time), and handed to the
//! behaviours each cycle in the robot frame. Points farther than
//! [`MemoryParams::radius_mm`] from the robot are dropped, and at most
//! [`MemoryParams::capacity`] are kept (the oldest go first), so the memory is bounded
//! however long the robot runs. A pressed bumper segment leaves a contact point at that
//! segment of the body outline.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::perception::{Perception, SONAR_MAX_MM};

/// The robot's outline as the safety layer uses it: a rectangle around the centre of
/// rotation (a P3-DX: 210 mm ahead, 301 mm behind, 212.5 mm either side).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Front edge, mm ahead of the centre.
    pub front_mm: f64,
    /// Rear edge, mm behind the centre (positive).
    pub rear_mm: f64,
    /// Half the width, mm.
    pub half_width_mm: f64,
}

impl Default for Body {
    fn default() -> Self {
        Self {
            front_mm: 210.0,
            rear_mm: 301.0,
            half_width_mm: 212.5,
        }
    }
}

impl Body {
    /// From a parameter file's RobotLengthFront, RobotLengthRear and RobotWidth.
    pub fn from_params(p: &p3d_protocol::params::RobotParams) -> Self {
        let ok = |v: f64, d: f64| if v.is_finite() && v > 0.0 { v } else { d };
        let d = Self::default();
        Self {
            front_mm: ok(p.robot_length_front, d.front_mm),
            rear_mm: ok(p.robot_length_rear, d.rear_mm),
            half_width_mm: ok(p.robot_width / 2.0, d.half_width_mm),
        }
    }

    /// Distance from a robot-frame point to the outline (0 inside it), mm.
    pub fn distance(&self, x: f64, y: f64) -> f64 {
        self.distance_sq(x, y).sqrt()
    }

    /// The square of [`Body::distance`], mm² (no square root: for comparisons).
    pub fn distance_sq(&self, x: f64, y: f64) -> f64 {
        let dx = (x - self.front_mm).max(-self.rear_mm - x).max(0.0);
        let dy = (y.abs() - self.half_width_mm).max(0.0);
        dx * dx + dy * dy
    }

    /// The largest distance of an outline corner from the centre, mm.
    pub fn reach_mm(&self) -> f64 {
        self.front_mm.max(self.rear_mm).hypot(self.half_width_mm)
    }
}

/// One remembered point, in the robot frame of the current cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RecentEcho {
    /// Ahead of the centre, mm.
    pub x_mm: f64,
    /// Left of the centre, mm.
    pub y_mm: f64,
    /// How long ago it was found, s.
    pub age_s: f64,
    /// From a bumper, not the sonar.
    pub contact: bool,
}

impl RecentEcho {
    /// Distance from the robot centre, mm.
    pub fn range_mm(&self) -> f64 {
        self.x_mm.hypot(self.y_mm)
    }

    /// Whether [`RecentEcho::range_mm`] is at most `r`, exactly as that comparison would say,
    /// without its square root where the answer is plain from the squares.
    pub fn within(&self, r: f64) -> bool {
        if r.is_nan() || r < 0.0 {
            return false;
        }
        let q = self.x_mm * self.x_mm + self.y_mm * self.y_mm;
        let r2 = r * r;
        if q < r2 * (1.0 - 1e-9) {
            return true;
        }
        if q > r2 * (1.0 + 1e-9) {
            return false;
        }
        self.range_mm() <= r
    }

    /// Whether the echo is plainly (by more than rounding) farther than `r` from the centre.
    pub fn plainly_beyond(&self, r: f64) -> bool {
        r >= 0.0 && self.x_mm * self.x_mm + self.y_mm * self.y_mm > r * r * (1.0 + 1e-9)
    }

    /// Bearing from the robot's heading, degrees (+ = left).
    pub fn bearing_deg(&self) -> f64 {
        self.y_mm.atan2(self.x_mm).to_degrees()
    }
}

/// Parameters of the memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemoryParams {
    /// Keep an echo this long, s.
    pub keep_s: f64,
    /// Forget echoes farther than this from the robot centre, mm.
    pub radius_mm: f64,
    /// Keep at most this many.
    pub capacity: usize,
}

impl Default for MemoryParams {
    fn default() -> Self {
        Self {
            keep_s: 3.0,
            radius_mm: 2500.0,
            capacity: 512,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Stored {
    x: f64,
    y: f64,
    t: f64,
    contact: bool,
}

/// The memory.
#[derive(Debug, Clone, Default)]
pub struct EchoMemory {
    params: MemoryParams,
    points: VecDeque<Stored>,
    /// Time of the last reading taken from each transducer.
    seen: Vec<(u8, f64)>,
}

impl EchoMemory {
    /// An empty memory.
    pub fn new(params: MemoryParams) -> Self {
        Self {
            params,
            points: VecDeque::new(),
            seen: Vec::new(),
        }
    }

    /// Takes this cycle's new echoes and bumper contacts, forgets old and far points, and
    /// returns the remembered points in the robot frame.
    pub fn update(&mut self, p: &Perception) -> Vec<RecentEcho> {
        let now = p.t_s;
        for s in &p.sonar {
            let last = self.seen.iter_mut().find(|(n, _)| *n == s.number);
            let new = match &last {
                Some((_, t)) => s.t_s > *t,
                None => true,
            };
            if !new {
                continue;
            }
            match last {
                Some(slot) => slot.1 = s.t_s,
                None => self.seen.push((s.number, s.t_s)),
            }
            if let (Some(r), Some((x, y))) = (s.range_mm, s.world_mm) {
                if r < SONAR_MAX_MM && x.is_finite() && y.is_finite() {
                    self.push(x, y, s.t_s, false);
                }
            }
        }
        for (x, y) in bumper_points(p) {
            let (wx, wy) = to_world(p, x, y);
            self.push(wx, wy, now, true);
        }
        let keep = self.params.keep_s;
        let r2 = self.params.radius_mm * self.params.radius_mm;
        let (px, py) = (p.pose.x_mm, p.pose.y_mm);
        self.points.retain(|s| {
            now - s.t <= keep && (s.x - px).powi(2) + (s.y - py).powi(2) <= r2 && s.t <= now + 1.0
        });
        let (sin, cos) = p.pose.th_deg.to_radians().sin_cos();
        self.points
            .iter()
            .map(|s| {
                let (dx, dy) = (s.x - px, s.y - py);
                RecentEcho {
                    x_mm: dx * cos + dy * sin,
                    y_mm: -dx * sin + dy * cos,
                    age_s: (now - s.t).max(0.0),
                    contact: s.contact,
                }
            })
            .collect()
    }

    fn push(&mut self, x: f64, y: f64, t: f64, contact: bool) {
        if self.points.len() >= self.params.capacity.max(1) {
            self.points.pop_front();
        }
        self.points.push_back(Stored { x, y, t, contact });
    }

    /// How many points are remembered.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

fn to_world(p: &Perception, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = p.pose.th_deg.to_radians().sin_cos();
    (p.pose.x_mm + x * c - y * s, p.pose.y_mm + x * s + y * c)
}

/// Robot-frame contact points of the pressed bumper segments: segment i of an n-segment
/// ring lies on the front (rear) edge, segment 0 on the left.
fn bumper_points(p: &Perception) -> Vec<(f64, f64)> {
    let b = &p.body;
    let mut out = Vec::new();
    for (bits, n, x) in [
        (p.bumpers.front, p.bumpers.front_segments, b.front_mm + 10.0),
        (p.bumpers.rear, p.bumpers.rear_segments, -b.rear_mm - 10.0),
    ] {
        let n = n.clamp(1, 8);
        for i in 0..n {
            if bits & (1 << i) != 0 {
                let w = 2.0 * b.half_width_mm / f64::from(n);
                out.push((x, b.half_width_mm - w * (f64::from(i) + 0.5)));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::perception::Scripted;

    #[test]
    fn echoes_are_kept_a_while_in_the_robot_frame() {
        let mut m = EchoMemory::new(MemoryParams::default());
        // Sonar 3 (10° left of the axis, 116 mm ahead) sees something 800 mm out.
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0).sonar(3, 800.0).build();
        let r = m.update(&p);
        assert_eq!(r.len(), 1);
        assert!((r[0].bearing_deg() - 9.0).abs() < 2.0, "{:?}", r[0]);
        // The same reading again (no new SIP reading): not added twice.
        assert_eq!(m.update(&p).len(), 1);
        // The robot turned 90° left: the point is now on its right.
        let mut q = Scripted::at(0.0, 0.0, 90.0, 2.0).build();
        q.sonar = p.sonar.clone();
        let r = m.update(&q);
        assert_eq!(r.len(), 1);
        assert!(r[0].y_mm < -800.0 && r[0].age_s > 0.9, "{:?}", r[0]);
        // After keep_s it is gone.
        let mut q = Scripted::at(0.0, 0.0, 90.0, 4.5).build();
        q.sonar = p.sonar.clone();
        assert!(m.update(&q).is_empty());
        // No-echo readings leave nothing.
        let mut m = EchoMemory::new(MemoryParams::default());
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0)
            .sonar(3, SONAR_MAX_MM)
            .build();
        assert!(m.update(&p).is_empty());
    }

    #[test]
    fn bounded_by_capacity_and_distance_and_bumpers_leave_contacts() {
        let mut m = EchoMemory::new(MemoryParams {
            capacity: 10,
            ..MemoryParams::default()
        });
        for k in 0..100 {
            let p = Scripted::at(0.0, 0.0, 0.0, 1.0 + 0.01 * f64::from(k))
                .sonar(3, 500.0)
                .build();
            m.update(&p);
        }
        assert_eq!(m.len(), 10);
        // Driving away 3 m forgets them.
        let p = Scripted::at(-3000.0, 0.0, 0.0, 2.1).build();
        assert!(m.update(&p).is_empty());
        // A front bump on the rightmost of five segments.
        let p = Scripted::at(0.0, 0.0, 0.0, 3.0).bumped(0b10000, 0).build();
        let r = m.update(&p);
        assert_eq!(r.len(), 1);
        assert!(
            r[0].contact && r[0].x_mm > 210.0 && r[0].y_mm < -100.0,
            "{:?}",
            r[0]
        );
    }

    #[test]
    fn body_distance() {
        let b = Body::default();
        assert_eq!(b.distance(0.0, 0.0), 0.0);
        assert!((b.distance(310.0, 0.0) - 100.0).abs() < 1e-9);
        assert!((b.distance(0.0, -312.5) - 100.0).abs() < 1e-9);
        assert!((b.distance(-401.0, 0.0) - 100.0).abs() < 1e-9);
        assert!((b.distance(213.0, 215.5) - 3f64.hypot(3.0)).abs() < 1e-9);
        assert!((b.reach_mm() - 301f64.hypot(212.5)).abs() < 1e-9);
    }
}
