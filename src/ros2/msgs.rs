//! The ROS 2 messages p3d exchanges, with their CDR encoding and decoding (sans-IO).
//!
//! Layouts are those of the `.msg` files in ROS 2 Jazzy (`common_interfaces`,
//! `geometry2`, `rcl_interfaces`), field by field; [`super::type_hash`] holds the same
//! definitions for the hashes. Decoders exist for every type, for `cmd_vel` (a `Twist`) and
//! so that tests read back what the bridge publishes.

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Time {
    /// Seconds since the epoch.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// The system clock now (ROS time without a sim clock).
    pub fn now() -> Self {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Self {
            sec: i32::try_from(d.as_secs()).unwrap_or(i32::MAX),
            nanosec: d.subsec_nanos(),
        }
    }
    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            sec: r.i32("stamp.sec")?,
            nanosec: r.u32("stamp.nanosec")?,
        })
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Header {
    /// When.
    pub stamp: Time,
    /// Frame of the data.
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            stamp: Time::read(r)?,
            frame_id: r.string("header.frame_id")?,
        })
    }
}

/// `geometry_msgs/msg/Vector3` (also the layout of `Point`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Vector3 {
    fn write(&self, w: &mut CdrWriter) {
        w.f64(self.x);
        w.f64(self.y);
        w.f64(self.z);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            x: r.f64("x")?,
            y: r.f64("y")?,
            z: r.f64("z")?,
        })
    }
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::from_yaw(0.0)
    }
}

impl Quaternion {
    /// A rotation about z by `yaw` radians.
    pub fn from_yaw(yaw: f64) -> Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
    /// The rotation about z (for planar poses).
    pub fn yaw(&self) -> f64 {
        (2.0 * (self.w * self.z + self.x * self.y))
            .atan2(1.0 - 2.0 * (self.y * self.y + self.z * self.z))
    }
    fn write(&self, w: &mut CdrWriter) {
        w.f64(self.x);
        w.f64(self.y);
        w.f64(self.z);
        w.f64(self.w);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            x: r.f64("orientation.x")?,
            y: r.f64("orientation.y")?,
            z: r.f64("orientation.z")?,
            w: r.f64("orientation.w")?,
        })
    }
}

/// `geometry_msgs/msg/Pose` (position as a `Point`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pose {
    /// Position, m.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// A planar pose, m and radians.
    pub fn planar(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            position: Vector3 { x, y, z: 0.0 },
            orientation: Quaternion::from_yaw(yaw),
        }
    }
    fn write(&self, w: &mut CdrWriter) {
        self.position.write(w);
        self.orientation.write(w);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            position: Vector3::read(r)?,
            orientation: Quaternion::read(r)?,
        })
    }
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Twist {
    /// m/s.
    pub linear: Vector3,
    /// rad/s.
    pub angular: Vector3,
}

impl Twist {
    /// ROS 2 type name.
    pub const TYPE: &'static str = "geometry_msgs/msg/Twist";
    fn write(&self, w: &mut CdrWriter) {
        self.linear.write(w);
        self.angular.write(w);
    }
    /// CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(48);
        self.write(&mut w);
        w.finish()
    }
    /// From a CDR payload.
    pub fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        Ok(Self {
            linear: Vector3::read(&mut r)?,
            angular: Vector3::read(&mut r)?,
        })
    }
}

fn write_covariance(w: &mut CdrWriter, c: &[f64; 36]) {
    for v in c {
        w.f64(*v);
    }
}

fn read_covariance(r: &mut CdrReader<'_>) -> Result<[f64; 36], CdrError> {
    let mut c = [0.0; 36];
    for v in &mut c {
        *v = r.f64("covariance")?;
    }
    Ok(c)
}

/// `nav_msgs/msg/Odometry` (covariances are all zero, as RosAria sends them).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Odometry {
    /// `odom`.
    pub header: Header,
    /// `base_link`.
    pub child_frame_id: String,
    /// Pose in the odometry frame.
    pub pose: Pose,
    /// Velocity in the robot frame.
    pub twist: Twist,
}

impl Odometry {
    /// ROS 2 type name.
    pub const TYPE: &'static str = "nav_msgs/msg/Odometry";
    /// CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(720);
        self.header.write(&mut w);
        w.string(&self.child_frame_id);
        self.pose.write(&mut w);
        write_covariance(&mut w, &[0.0; 36]);
        self.twist.write(&mut w);
        write_covariance(&mut w, &[0.0; 36]);
        w.finish()
    }
    /// From a CDR payload (covariances are read and dropped).
    pub fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let header = Header::read(&mut r)?;
        let child_frame_id = r.string("child_frame_id")?;
        let pose = Pose::read(&mut r)?;
        read_covariance(&mut r)?;
        let twist = Twist {
            linear: Vector3::read(&mut r)?,
            angular: Vector3::read(&mut r)?,
        };
        read_covariance(&mut r)?;
        Ok(Self {
            header,
            child_frame_id,
            pose,
            twist,
        })
    }
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TransformStamped {
    /// Parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TfMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}

impl TfMessage {
    /// ROS 2 type name.
    pub const TYPE: &'static str = "tf2_msgs/msg/TFMessage";
    /// CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(128 * self.transforms.len());
        w.seq_len(self.transforms.len());
        for t in &self.transforms {
            t.header.write(&mut w);
            w.string(&t.child_frame_id);
            t.translation.write(&mut w);
            t.rotation.write(&mut w);
        }
        w.finish()
    }
    /// From a CDR payload.
    pub fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let n = r.seq_len("transforms", 64)?;
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            transforms.push(TransformStamped {
                header: Header::read(&mut r)?,
                child_frame_id: r.string("child_frame_id")?,
                translation: Vector3::read(&mut r)?,
                rotation: Quaternion::read(&mut r)?,
            });
        }
        Ok(Self { transforms })
    }
}

/// `sensor_msgs/msg/PointCloud` with no channels (RosAria's `sonar`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// `sonar_frame`.
    pub header: Header,
    /// Points (`geometry_msgs/msg/Point32`), m.
    pub points: Vec<[f32; 3]>,
}

impl PointCloud {
    /// ROS 2 type name.
    pub const TYPE: &'static str = "sensor_msgs/msg/PointCloud";
    /// CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(48 + 12 * self.points.len());
        self.header.write(&mut w);
        w.seq_len(self.points.len());
        for p in &self.points {
            for v in p {
                w.f32(*v);
            }
        }
        w.seq_len(0);
        w.finish()
    }
    /// From a CDR payload (channels must be empty: p3d sends none).
    pub fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let header = Header::read(&mut r)?;
        let n = r.seq_len("points", 12)?;
        let mut points = Vec::with_capacity(n);
        for _ in 0..n {
            points.push([r.f32("x")?, r.f32("y")?, r.f32("z")?]);
        }
        let channels = r.seq_len("channels", 8)?;
        if channels != 0 {
            return Err(CdrError::BadCount {
                field: "channels",
                count: u32::try_from(channels).unwrap_or(u32::MAX),
            });
        }
        Ok(Self { header, points })
    }
}

/// `sensor_msgs/msg/PointField` datatype FLOAT32.
pub const POINT_FIELD_FLOAT32: u8 = 7;

/// `sensor_msgs/msg/PointCloud2` of x, y, z float32 points (RosAria's `sonar_pointcloud2`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud2Xyz {
    /// `sonar_frame`.
    pub header: Header,
    /// Points, m.
    pub points: Vec<[f32; 3]>,
}

impl PointCloud2Xyz {
    /// ROS 2 type name.
    pub const TYPE: &'static str = "sensor_msgs/msg/PointCloud2";
    /// CDR payload: height 1, width n, fields x/y/z at offsets 0/4/8, point_step 12,
    /// little endian, dense.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(160 + 12 * self.points.len());
        self.header.write(&mut w);
        let n = u32::try_from(self.points.len()).unwrap_or(u32::MAX);
        w.u32(1);
        w.u32(n);
        w.seq_len(3);
        for (name, offset) in [("x", 0u32), ("y", 4), ("z", 8)] {
            w.string(name);
            w.u32(offset);
            w.u8(POINT_FIELD_FLOAT32);
            w.u32(1);
        }
        w.bool(false);
        w.u32(12);
        w.u32(12u32.saturating_mul(n));
        w.seq_len(12 * self.points.len());
        for p in &self.points {
            for v in p {
                w.bytes(&v.to_le_bytes());
            }
        }
        w.bool(true);
        w.finish()
    }
    /// From a CDR payload written by [`Self::encode`] (or any x/y/z float32 cloud with that
    /// field layout).
    pub fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let header = Header::read(&mut r)?;
        let _height = r.u32("height")?;
        let _width = r.u32("width")?;
        let nf = r.seq_len("fields", 16)?;
        for _ in 0..nf {
            r.string("fields.name")?;
            r.u32("fields.offset")?;
            r.u8("fields.datatype")?;
            r.u32("fields.count")?;
        }
        let _big = r.bool("is_bigendian")?;
        let step = r.u32("point_step")? as usize;
        let _row = r.u32("row_step")?;
        let n = r.seq_len("data", 1)?;
        let data = r.bytes(n, "data")?;
        let mut points = Vec::new();
        if step >= 12 {
            for chunk in data.chunks_exact(step) {
                let v = |i: usize| {
                    chunk
                        .get(i..i + 4)
                        .and_then(|s| s.try_into().ok())
                        .map_or(f32::NAN, f32::from_le_bytes)
                };
                points.push([v(0), v(4), v(8)]);
            }
        }
        r.bool("is_dense")?;
        Ok(Self { header, points })
    }
}

/// `rosaria/msg/BumperState`: RosAria's bumpers, one bool per segment.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BumperState {
    /// `bumpers_frame`.
    pub header: Header,
    /// Front segments, pressed = true.
    pub front_bumpers: Vec<bool>,
    /// Rear segments.
    pub rear_bumpers: Vec<bool>,
}

impl BumperState {
    /// ROS 2 type name (see [`super::type_hash`] for why this package name).
    pub const TYPE: &'static str = "rosaria/msg/BumperState";
    /// CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(64);
        self.header.write(&mut w);
        for seq in [&self.front_bumpers, &self.rear_bumpers] {
            w.seq_len(seq.len());
            for b in seq {
                w.bool(*b);
            }
        }
        w.finish()
    }
    /// From a CDR payload.
    pub fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let header = Header::read(&mut r)?;
        let mut seqs = [Vec::new(), Vec::new()];
        for s in &mut seqs {
            let n = r.seq_len("bumpers", 1)?;
            for _ in 0..n {
                s.push(r.bool("bumpers")?);
            }
        }
        let [front_bumpers, rear_bumpers] = seqs;
        Ok(Self {
            header,
            front_bumpers,
            rear_bumpers,
        })
    }
}

/// `std_msgs/msg/Float64`.
pub fn encode_float64(v: f64) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(8);
    w.f64(v);
    w.finish()
}

/// `std_msgs/msg/Float64` from CDR.
pub fn decode_float64(b: &[u8]) -> Result<f64, CdrError> {
    CdrReader::new(b)?.f64("data")
}

/// `std_msgs/msg/Bool`.
pub fn encode_bool(v: bool) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(1);
    w.bool(v);
    w.finish()
}

/// `std_msgs/msg/Bool` from CDR.
pub fn decode_bool(b: &[u8]) -> Result<bool, CdrError> {
    CdrReader::new(b)?.bool("data")
}

/// `std_srvs/srv/Empty` request or response: rosidl's one placeholder `uint8`.
pub fn encode_empty() -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(1);
    w.u8(0);
    w.finish()
}

/// `nav_msgs/msg/OccupancyGrid`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OccupancyGrid {
    /// `map`.
    pub header: Header,
    /// When the map was made.
    pub map_load_time: Time,
    /// m per cell.
    pub resolution: f32,
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Pose of cell (0, 0)'s corner in the map frame.
    pub origin: Pose,
    /// Row-major from the origin, -1 unknown, 0..=100 occupancy probability.
    pub data: Vec<i8>,
}

impl OccupancyGrid {
    /// ROS 2 type name.
    pub const TYPE: &'static str = "nav_msgs/msg/OccupancyGrid";
    /// CDR payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(128 + self.data.len());
        self.header.write(&mut w);
        self.map_load_time.write(&mut w);
        w.f32(self.resolution);
        w.u32(self.width);
        w.u32(self.height);
        self.origin.write(&mut w);
        w.seq_len(self.data.len());
        for v in &self.data {
            w.i8(*v);
        }
        w.finish()
    }
    /// From a CDR payload.
    pub fn decode(b: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(b)?;
        let header = Header::read(&mut r)?;
        let map_load_time = Time::read(&mut r)?;
        let resolution = r.f32("resolution")?;
        let width = r.u32("width")?;
        let height = r.u32("height")?;
        let origin = Pose::read(&mut r)?;
        let n = r.seq_len("data", 1)?;
        let data = r.bytes(n, "data")?.iter().map(|b| *b as i8).collect();
        Ok(Self {
            header,
            map_load_time,
            resolution,
            width,
            height,
            origin,
            data,
        })
    }
}

#[cfg(test)]
#[path = "msgs_tests.rs"]
mod tests;
