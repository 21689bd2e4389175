//! ROS 2 over Zenoh: p3d as a RosAria-compatible node on rmw_zenoh (issue 14).
//!
//! What goes on the wire is what rmw_zenoh_cpp (Jazzy, 0.2.x; the same in Rolling as of
//! 2025) sends: data on `<domain>/<namespace>/<topic>/<type>/<hash>` ([`names`]), a
//! liveliness token per node and endpoint ([`names`]), a 33-byte attachment on each sample
//! ([`attachment`]), CDR payloads with the encapsulation header ([`cdr`], [`msgs`]), and
//! RIHS01 type hashes computed from type descriptions written here ([`type_hash`]).
//! [`convert`] turns a `RobotState` into RosAria's messages; [`bridge`] runs one robot;
//! [`session`] opens a session configured as rmw_zenoh's.

pub mod attachment;
pub mod bridge;
pub mod cdr;
pub mod convert;
pub mod grid;
pub mod msgs;
pub mod names;
pub mod session;
pub mod type_hash;
pub mod watchdog;
pub mod world_map;

pub use bridge::{run, BridgeConfig, BridgeStats, MapRx, MapTx};
pub use session::{Ros2Session, ZenohOptions};

use thiserror::Error;

/// What can go wrong in the bridge.
#[derive(Debug, Error)]
pub enum Ros2Error {
    /// A configuration that Zenoh or the bridge refuses.
    #[error("ROS 2 bridge configuration: {0}")]
    Config(String),
    /// Zenoh failed.
    #[error("Zenoh could not {what}: {why}")]
    Zenoh {
        /// What the bridge was doing.
        what: &'static str,
        /// Zenoh's message.
        why: String,
    },
    /// The robot's link closed under the bridge.
    #[error("the robot: {0}")]
    Robot(#[from] crate::client::ClientError),
}
