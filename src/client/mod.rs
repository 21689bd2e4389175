//! The robot client: connect to a Pioneer (or MobileSim) and keep the link alive, the way
//! ARIA's `ArRobot` does.
//!
//! The protocol logic is sans-IO (STYLE.md): [`handshake::Handshake`],
//! [`reflector::Reflector`] and [`session::Session`] take the current time as an argument and
//! say what to send; [`connection`] is the one task that owns the transport and runs them;
//! [`Robot`] is the handle applications hold.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod config;
pub mod connection;
pub mod error;
pub mod handshake;
pub mod laser;
pub mod record;
pub mod reflector;
pub mod robot;
pub mod session;
pub mod sonar;
pub mod state;
pub mod verify;

pub use config::ClientConfig;
pub use error::{ClientError, ConnectError};
pub use handshake::{Connected, HandshakeError};
pub use record::Recorder;
pub use robot::Robot;
pub use session::{Request, Session};
pub use sonar::Closest;
pub use state::{RobotEvent, RobotState};
