//! Robot bags in and out: RosAria recordings (ROS 1 bags, ROS 2 MCAP bags) become p3d
//! captures, and p3d captures become ROS 2 MCAP bags.
//!
//! Import reads the bag once, streaming (ROS 1 bags are memory-mapped by `rosbag`; MCAP is
//! read through `mcap`'s sans-IO linear reader from the file in 1 MiB pieces), keeps only
//! the RosAria topics as small typed [`BagMessage`]s, orders them by log time, and
//! [`synth::synthesise`] turns them into the robot's side of a capture (SYNC2 RobotId,
//! CONFIG, one SIP per pose message) encoded with the protocol crate's own encoders, so
//! `p3d map` reads an imported bag exactly as it reads a recording.
//!
//! Time: a message's *log* time (when the recorder received it; `rosbag record` and
//! `ros2 bag record` both write it), relative to the first RosAria message of the bag.
//! Header stamps are ignored: RosAria stamps with the robot's clock, which is not always
//! the recorder's, and the log time is what orders a bag.

pub mod export;
mod mcap_in;
mod ros1;
mod ros1_msgs;
pub mod synth;

use std::path::{Path, PathBuf};

/// RosAria's topic names under one prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    /// `nav_msgs/Odometry`.
    pub pose: String,
    /// `sensor_msgs/PointCloud`.
    pub sonar: String,
    /// `rosaria/BumperState`.
    pub bumpers: String,
}

impl Topics {
    /// The topics under `prefix` (`/RosAria` gives `/RosAria/pose`, …); a missing leading
    /// slash is added and a trailing one dropped.
    pub fn with_prefix(prefix: &str) -> Self {
        let p = prefix.trim_end_matches('/');
        let p = if p.starts_with('/') || p.is_empty() {
            p.to_owned()
        } else {
            format!("/{p}")
        };
        Self {
            pose: format!("{p}/pose"),
            sonar: format!("{p}/sonar"),
            bumpers: format!("{p}/bumper_state"),
        }
    }

    fn which(&self, topic: &str) -> Option<TopicKind> {
        // ROS 2 bags may name topics without the leading slash of ROS 1.
        let eq = |want: &str| topic == want || topic == want.trim_start_matches('/');
        if eq(&self.pose) {
            Some(TopicKind::Pose)
        } else if eq(&self.sonar) {
            Some(TopicKind::Sonar)
        } else if eq(&self.bumpers) {
            Some(TopicKind::Bumpers)
        } else {
            None
        }
    }
}

impl Default for Topics {
    fn default() -> Self {
        Self::with_prefix("/RosAria")
    }
}

/// Which RosAria topic a message came on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TopicKind {
    Pose,
    Sonar,
    Bumpers,
}

impl TopicKind {
    /// The ROS 1 and ROS 2 type names a topic must have.
    fn types(self) -> (&'static str, &'static str) {
        match self {
            Self::Pose => ("nav_msgs/Odometry", "nav_msgs/msg/Odometry"),
            Self::Sonar => ("sensor_msgs/PointCloud", "sensor_msgs/msg/PointCloud"),
            Self::Bumpers => ("rosaria/BumperState", "rosaria/msg/BumperState"),
        }
    }
}

/// What one RosAria message says, in the bag's units (m, rad).
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// Odometry: position in the odometry frame (m) and heading (rad).
    Pose {
        /// x, m.
        x_m: f64,
        /// y, m.
        y_m: f64,
        /// Heading, rad.
        yaw: f64,
    },
    /// Every transducer's latest echo point in the robot's frame, m (index = transducer).
    Sonar(Vec<[f32; 3]>),
    /// Bumper segments, pressed = true.
    Bumpers {
        /// Front segments.
        front: Vec<bool>,
        /// Rear segments.
        rear: Vec<bool>,
    },
}

/// One message of a RosAria topic.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    /// Log time, ns since the epoch.
    pub log_time_ns: u64,
    /// Contents.
    pub payload: Payload,
}

/// What reading a bag skipped, counted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Messages on other topics.
    pub other_topics: u64,
    /// RosAria messages whose bytes did not decode as their type.
    pub undecodable: u64,
    /// Messages that came earlier in log time than one before them in the file (reordered).
    pub out_of_order: u64,
}

/// Why a bag could not be read.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The bag.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Neither a ROS 1 bag nor an MCAP file.
    #[error("{path}: not a ROS bag (neither \"#ROSBAG V2.0\" nor MCAP magic at the start)")]
    NotABag {
        /// The bag.
        path: PathBuf,
    },
    /// A rosbag2 sqlite3 file.
    #[error(
        "{path}: a rosbag2 sqlite3 (.db3) bag, which p3d does not read; convert it to MCAP \
         first: `ros2 bag convert -i BAG -o out.yaml` with `storage_id: mcap` in out.yaml"
    )]
    Sqlite3 {
        /// The bag.
        path: PathBuf,
    },
    /// A ROS 1 bag of an older format.
    #[error("{path}: ROS bag format {version}; only 2.0 is read (`rosbag fix` upgrades old bags)")]
    OldRos1 {
        /// The bag.
        path: PathBuf,
        /// The version line.
        version: String,
    },
    /// The file ends early or its structure is broken.
    #[error("{path}: {reason}")]
    Malformed {
        /// The bag.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// A RosAria topic of another type than RosAria publishes.
    #[error("{path}: topic {topic} has type {found}, expected {expected}")]
    WrongType {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its type in the bag.
        found: String,
        /// The type RosAria publishes.
        expected: String,
    },
    /// No pose messages: nothing to build SIPs from.
    #[error("{path}: no {topic} messages (topics in the bag: {seen}); set --topic-prefix if RosAria ran under another name")]
    NoPose {
        /// The bag.
        path: PathBuf,
        /// The pose topic looked for.
        topic: String,
        /// The topics that were there.
        seen: String,
    },
}

/// The bag formats p3d reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagFormat {
    /// ROS 1 bag, format 2.0.
    Ros1,
    /// MCAP (ROS 2).
    Mcap,
}

const ROS1_MAGIC: &[u8] = b"#ROSBAG V2.0\n";
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// Whether the file at `path` looks like a bag (by its first bytes); `Ok(None)` for
/// anything else (a capture).
pub fn sniff(path: &Path) -> Result<Option<BagFormat>, BagError> {
    use std::io::Read as _;
    let io = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut head = Vec::with_capacity(16);
    std::fs::File::open(path)
        .map_err(io)?
        .take(16)
        .read_to_end(&mut head)
        .map_err(io)?;
    if head.starts_with(ROS1_MAGIC) {
        Ok(Some(BagFormat::Ros1))
    } else if head.starts_with(MCAP_MAGIC) {
        Ok(Some(BagFormat::Mcap))
    } else if head.starts_with(SQLITE_MAGIC) {
        Err(BagError::Sqlite3 {
            path: path.to_path_buf(),
        })
    } else if head.starts_with(b"#ROSBAG V") {
        let version = String::from_utf8_lossy(&head[..head.len().min(13)])
            .trim()
            .to_owned();
        Err(BagError::OldRos1 {
            path: path.to_path_buf(),
            version,
        })
    } else {
        Ok(None)
    }
}

/// Reads the RosAria messages of a bag, in log-time order.
pub fn read(path: &Path, topics: &Topics) -> Result<(Vec<BagMessage>, ReadStats), BagError> {
    let format = sniff(path)?.ok_or_else(|| BagError::NotABag {
        path: path.to_path_buf(),
    })?;
    let mut c = Collector::new(path, topics);
    match format {
        BagFormat::Ros1 => ros1::read(path, &mut c)?,
        BagFormat::Mcap => mcap_in::read(path, &mut c)?,
    }
    c.finish()
}

/// Gathers the RosAria messages as a reader finds them.
pub(crate) struct Collector<'a> {
    path: &'a Path,
    topics: &'a Topics,
    msgs: Vec<BagMessage>,
    stats: ReadStats,
    seen: std::collections::BTreeSet<String>,
    last_t: u64,
}

impl<'a> Collector<'a> {
    fn new(path: &'a Path, topics: &'a Topics) -> Self {
        Self {
            path,
            topics,
            msgs: Vec::new(),
            stats: ReadStats::default(),
            seen: Default::default(),
            last_t: 0,
        }
    }

    /// A topic and its type (from a ROS 1 connection or an MCAP channel and schema):
    /// whether its messages are wanted. A RosAria topic of another type is an error.
    pub(crate) fn on_topic(
        &mut self,
        topic: &str,
        type_name: &str,
    ) -> Result<Option<TopicKind>, BagError> {
        self.seen.insert(topic.to_owned());
        let Some(kind) = self.topics.which(topic) else {
            return Ok(None);
        };
        let (ros1, ros2) = kind.types();
        if type_name != ros1 && type_name != ros2 {
            return Err(BagError::WrongType {
                path: self.path.to_path_buf(),
                topic: topic.to_owned(),
                found: type_name.to_owned(),
                expected: ros1.to_owned(),
            });
        }
        Ok(Some(kind))
    }

    pub(crate) fn other(&mut self) {
        self.stats.other_topics += 1;
    }

    pub(crate) fn on_message(&mut self, log_time_ns: u64, payload: Option<Payload>) {
        let Some(payload) = payload else {
            self.stats.undecodable += 1;
            return;
        };
        if log_time_ns < self.last_t {
            self.stats.out_of_order += 1;
        }
        self.last_t = self.last_t.max(log_time_ns);
        self.msgs.push(BagMessage {
            log_time_ns,
            payload,
        });
    }

    pub(crate) fn malformed(&self, reason: impl std::fmt::Display) -> BagError {
        BagError::Malformed {
            path: self.path.to_path_buf(),
            reason: reason.to_string(),
        }
    }

    fn finish(mut self) -> Result<(Vec<BagMessage>, ReadStats), BagError> {
        if !self
            .msgs
            .iter()
            .any(|m| matches!(m.payload, Payload::Pose { .. }))
        {
            let seen: Vec<&str> = self.seen.iter().map(String::as_str).collect();
            return Err(BagError::NoPose {
                path: self.path.to_path_buf(),
                topic: self.topics.pose.clone(),
                seen: if seen.is_empty() {
                    "none".into()
                } else {
                    seen.join(", ")
                },
            });
        }
        // Stable: messages of one log time keep their order in the file (RosAria publishes
        // the pose before the sonar of the same cycle).
        self.msgs.sort_by_key(|m| m.log_time_ns);
        Ok((self.msgs, self.stats))
    }
}

#[cfg(test)]
mod tests;
