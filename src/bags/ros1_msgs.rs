//! RosAria's messages in ROS 1 serialization (little-endian, packed, no alignment; strings
//! and variable arrays are a u32 length then the elements), decoded with checked reads.
//!
//! | type | layout read |
//! |---|---|
//! | `std_msgs/Header` | seq u32, stamp (sec u32, nsec u32), frame_id string |
//! | `nav_msgs/Odometry` | header, child_frame_id string, pose (position 3×f64, orientation 4×f64, covariance 36×f64), twist (skipped) |
//! | `sensor_msgs/PointCloud` | header, points (u32 n, n × 3×f32), channels (ignored) |
//! | `rosaria/BumperState` | header, front_bumpers (u32 n, n × u8 bool), rear_bumpers (same) |

use super::Payload;

struct Reader<'a> {
    buf: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.buf.len() < n {
            return None;
        }
        let (a, b) = self.buf.split_at(n);
        self.buf = b;
        Some(a)
    }
    fn u32(&mut self) -> Option<u32> {
        self.take(4)?.try_into().ok().map(u32::from_le_bytes)
    }
    fn f32(&mut self) -> Option<f32> {
        self.take(4)?.try_into().ok().map(f32::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.take(8)?.try_into().ok().map(f64::from_le_bytes)
    }
    /// A length that the rest of the buffer can hold at `elem` bytes each.
    fn len(&mut self, elem: usize) -> Option<usize> {
        let n = usize::try_from(self.u32()?).ok()?;
        (n.checked_mul(elem)? <= self.buf.len()).then_some(n)
    }
    fn skip_string(&mut self) -> Option<()> {
        let n = self.len(1)?;
        self.take(n).map(|_| ())
    }
    fn skip_header(&mut self) -> Option<()> {
        self.take(12)?;
        self.skip_string()
    }
    fn bools(&mut self) -> Option<Vec<bool>> {
        let n = self.len(1)?;
        Some(self.take(n)?.iter().map(|b| *b != 0).collect())
    }
}

/// `nav_msgs/Odometry` to a pose.
pub(crate) fn odometry(b: &[u8]) -> Option<Payload> {
    let mut r = Reader { buf: b };
    r.skip_header()?;
    r.skip_string()?;
    let x_m = r.f64()?;
    let y_m = r.f64()?;
    let _z = r.f64()?;
    let q = [r.f64()?, r.f64()?, r.f64()?, r.f64()?];
    Some(Payload::Pose {
        x_m,
        y_m,
        yaw: yaw_of(q),
    })
}

/// Heading of a quaternion (x, y, z, w), rad.
pub(crate) fn yaw_of([x, y, z, w]: [f64; 4]) -> f64 {
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// `sensor_msgs/PointCloud` to its points.
pub(crate) fn point_cloud(b: &[u8]) -> Option<Payload> {
    let mut r = Reader { buf: b };
    r.skip_header()?;
    let n = r.len(12)?;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        points.push([r.f32()?, r.f32()?, r.f32()?]);
    }
    Some(Payload::Sonar(points))
}

/// `rosaria/BumperState` to its segments.
pub(crate) fn bumper_state(b: &[u8]) -> Option<Payload> {
    let mut r = Reader { buf: b };
    r.skip_header()?;
    let front = r.bools()?;
    let rear = r.bools()?;
    Some(Payload::Bumpers { front, rear })
}

#[cfg(test)]
pub(crate) mod encode {
    //! ROS 1 serialization of the same messages, for tests.

    fn header(out: &mut Vec<u8>, frame: &str) {
        out.extend_from_slice(&[0; 12]);
        out.extend_from_slice(&(frame.len() as u32).to_le_bytes());
        out.extend_from_slice(frame.as_bytes());
    }

    pub(crate) fn odometry(x: f64, y: f64, yaw: f64) -> Vec<u8> {
        let mut o = Vec::new();
        header(&mut o, "odom");
        o.extend_from_slice(&9u32.to_le_bytes());
        o.extend_from_slice(b"base_link");
        let (s, c) = (yaw / 2.0).sin_cos();
        for v in [x, y, 0.0, 0.0, 0.0, s, c] {
            o.extend_from_slice(&v.to_le_bytes());
        }
        o.extend(std::iter::repeat_n(0u8, 8 * (36 + 6 + 36)));
        o
    }

    pub(crate) fn point_cloud(points: &[[f32; 3]]) -> Vec<u8> {
        let mut o = Vec::new();
        header(&mut o, "sonar_frame");
        o.extend_from_slice(&(points.len() as u32).to_le_bytes());
        for p in points {
            for v in p {
                o.extend_from_slice(&v.to_le_bytes());
            }
        }
        o.extend_from_slice(&0u32.to_le_bytes());
        o
    }
}
