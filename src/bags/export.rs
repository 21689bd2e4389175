//! A p3d capture as a ROS 2 bag (MCAP, CDR, `ros2msg` schemas) with the ROS 2 bridge's
//! topics, as `ros2 bag record` would have recorded the bridge: at every SIP `pose`,
//! `sonar`, `sonar_pointcloud2`, `bumper_state`, `battery_voltage` and `/tf`, and
//! `motors_state` when it changes.
//!
//! The capture is replayed through the client's own state tracker (as `p3d view` does),
//! and each state becomes messages with the bridge's converters ([`crate::ros2::convert`]).
//! Log times and header stamps are the SIP's capture time since the first SIP (a capture
//! holds no wall-clock time), so the bag starts at t = 0.

use std::collections::{BTreeMap, VecDeque};
use std::io::{BufWriter, Seek, Write};

use p3d_protocol::capture::{DataRecord, Direction};
use p3d_protocol::params::RobotParams;
use p3d_protocol::{FrameDecoder, ServerPacket};

use crate::client::config::SonarConfig;
use crate::client::state::Tracker;
use crate::client::RobotState;
use crate::ros2::convert::{self, Frames};
use crate::ros2::msgs::{self, PointCloud2Xyz, Time};
use crate::ros2::type_hash::{self, field_type as ft};

/// Why a bag could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The MCAP writer failed (usually the disk).
    #[error("cannot write the MCAP bag: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A type the bridge publishes has no description (a bug).
    #[error("no message definition for {0}")]
    NoDefinition(String),
    /// The capture has no SIP.
    #[error("the recording has no SIP: nothing to export")]
    NoSips,
}

/// What was written.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExportStats {
    /// SIPs turned into messages.
    pub sips: u64,
    /// Messages written.
    pub messages: u64,
}

const TOPICS: &[(&str, &str)] = &[
    ("pose", msgs::Odometry::TYPE),
    ("sonar", msgs::PointCloud::TYPE),
    ("sonar_pointcloud2", PointCloud2Xyz::TYPE),
    ("bumper_state", msgs::BumperState::TYPE),
    ("battery_voltage", "std_msgs/msg/Float64"),
    ("motors_state", "std_msgs/msg/Bool"),
    ("/tf", msgs::TfMessage::TYPE),
];

/// Writes the robot's side of `records` to `out` as an MCAP ROS 2 bag whose topics are
/// under `/namespace` (RosAria's node name by default).
pub fn export<W: Write + Seek>(
    records: &[DataRecord],
    namespace: &str,
    out: W,
) -> Result<ExportStats, ExportError> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .create(BufWriter::new(out))?;
    let ns = namespace.trim_matches('/');
    let mut channels = Vec::new();
    for (topic, ty) in TOPICS {
        let text = ros2msg(ty).ok_or_else(|| ExportError::NoDefinition((*ty).to_owned()))?;
        let schema = w.add_schema(ty, "ros2msg", text.as_bytes())?;
        let name = if topic.starts_with('/') {
            (*topic).to_owned()
        } else {
            format!("/{ns}/{topic}")
        };
        channels.push(w.add_channel(schema, &name, "cdr", &BTreeMap::new())?);
    }
    let frames = Frames::for_namespace(ns);
    let sonar_cfg = SonarConfig::default();
    let mut params = RobotParams::p3dx();
    let mut state = RobotState::new(&sonar_cfg);
    let mut tracker = Tracker::new(&params, None, sonar_cfg, &mut state);
    let mut events = VecDeque::new();
    let mut decoder = FrameDecoder::new();
    let mut stats = ExportStats::default();
    let mut t0: Option<f64> = None;
    let mut motors: Option<bool> = None;
    for r in records.iter().filter(|r| r.dir == Direction::S2c) {
        decoder.push(&r.bytes);
        while let Some(f) = decoder.next_frame() {
            let Ok(p) = ServerPacket::parse(f) else {
                continue;
            };
            if let ServerPacket::RobotId(id) = &p {
                params = RobotParams::for_subclass(&id.subclass);
                state = RobotState::new(&sonar_cfg);
                tracker = Tracker::new(&params, None, sonar_cfg, &mut state);
            }
            let sip = tracker.on_packet(r.t, &p, &mut state, &mut events);
            events.clear();
            if !sip {
                continue;
            }
            let start = *t0.get_or_insert(r.t);
            let ns_since = ((r.t - start).max(0.0) * 1e9).round() as u64;
            let stamp = Time {
                sec: i32::try_from(ns_since / 1_000_000_000).unwrap_or(i32::MAX),
                nanosec: (ns_since % 1_000_000_000) as u32,
            };
            let cloud = convert::sonar(&state, &params.sonar, &frames, stamp);
            let cloud2 = PointCloud2Xyz {
                header: cloud.header.clone(),
                points: cloud.points.clone(),
            };
            let mut payloads = vec![
                (0, convert::odometry(&state, &frames, stamp).encode()),
                (1, cloud.encode()),
                (2, cloud2.encode()),
                (3, convert::bumpers(&state, &frames, stamp).encode()),
                (4, msgs::encode_float64(state.battery_v)),
            ];
            if motors != Some(state.motors_enabled) {
                motors = Some(state.motors_enabled);
                payloads.push((5, msgs::encode_bool(state.motors_enabled)));
            }
            payloads.push((6, convert::tf(&state, &frames, stamp).encode()));
            for (i, data) in payloads {
                let Some(&channel_id) = channels.get(i) else {
                    continue;
                };
                let header = mcap::records::MessageHeader {
                    channel_id,
                    sequence: u32::try_from(stats.sips).unwrap_or(u32::MAX),
                    log_time: ns_since,
                    publish_time: ns_since,
                };
                w.write_to_known_channel(&header, &data)?;
                stats.messages += 1;
            }
            stats.sips += 1;
        }
    }
    w.finish()?;
    if stats.sips == 0 {
        return Err(ExportError::NoSips);
    }
    Ok(stats)
}

/// The `ros2msg` text of a type: its fields, then each type it uses after a line of `=`
/// and `MSG: pkg/Name`, as rosbag2 stores it.
pub(crate) fn ros2msg(type_name: &str) -> Option<String> {
    let mut out = String::new();
    let mut done = Vec::new();
    let mut todo = vec![type_name.to_owned()];
    while let Some(name) = todo.pop() {
        if done.contains(&name) {
            continue;
        }
        let d = type_hash::description(&name)?;
        if !done.is_empty() {
            out.push_str("================================================================================\n");
            out.push_str(&format!("MSG: {}\n", short(&name)));
        }
        for field in d.fields {
            let base = field.type_id % ft::ARRAY;
            let ty = match base {
                ft::NESTED => {
                    todo.push(field.nested_type_name.to_owned());
                    short(field.nested_type_name)
                }
                ft::INT8 => "int8".into(),
                ft::UINT8 => "uint8".into(),
                ft::INT32 => "int32".into(),
                ft::UINT32 => "uint32".into(),
                ft::INT64 => "int64".into(),
                ft::FLOAT => "float32".into(),
                ft::DOUBLE => "float64".into(),
                ft::BOOLEAN => "bool".into(),
                ft::STRING => "string".into(),
                _ => return None,
            };
            let suffix = match field.type_id / ft::ARRAY {
                0 => String::new(),
                1 => format!("[{}]", field.capacity),
                2 => format!("[<={}]", field.capacity),
                _ => "[]".into(),
            };
            out.push_str(&format!("{ty}{suffix} {}\n", field.name));
        }
        done.push(name);
    }
    Some(out)
}

/// `pkg/msg/Name` as `.msg` files write it: `pkg/Name`.
fn short(name: &str) -> String {
    name.replacen("/msg/", "/", 1)
}
