//! p3d-sim: a MobileSim-compatible Pioneer robot simulator.
//!
//! Unmodified ARIA programs connect to it over TCP (port 8101 by default) or a
//! pseudo-terminal and drive as they do against MobileSim; it simulates what MobileSim does
//! not (sonar firing timing and beam physics, compass, bumpers, a firmware-like watchdog) and
//! runs on tokio time, so under `tokio::time::pause()` it is deterministic and as fast as the
//! CPU allows.
//!
//! Layers, inside out: [`world`] (geometry), [`robot`] (one robot's physics and sensors),
//! [`session`] (the protocol for one client, sans-IO), [`core`] (all robots and clients, one
//! physics step at a time), [`server`] (sockets, pseudo-terminals and the clock).

#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![warn(unreachable_pub)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod compass;
pub mod config;
pub mod core;
pub mod drive;
pub mod fleet;
pub mod laser;
pub mod limits;
pub mod maps;
pub mod model;
pub mod odometry_error;
pub mod robot;
pub mod serial;
pub mod server;
pub mod session;
pub mod sonar;
pub mod spawn;
pub mod world;

pub use config::SimConfig;
pub use core::SimCore;
pub use server::{run, Listeners, Simulator};
