//! p3d: a driver, simulator and control stack for Pioneer P3-DX robots.
//!
//! The protocol lives in [`p3d_protocol`], the simulator in [`p3d_sim`]; this crate holds
//! what runs on the robot's computer: replay of recorded sessions, the robot client, the
//! behaviour controller, mapping, and the command line.

#![deny(unsafe_code)]
#![warn(missing_docs)]
#![warn(unreachable_pub)]

pub mod bags;
pub mod cli;
pub mod client;
pub mod controller;
pub mod demo;
pub mod fsutil;
pub mod map_pipeline;
pub mod mapping;
pub mod replay;
pub mod ros2;
pub mod scenario;
pub mod transport;
pub mod view;
