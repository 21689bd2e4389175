//! The robot client: connect to a Pioneer (or MobileSim) and keep the link alive, the way
//! ARIA's `ArRobot` does.
//!
//! The protocol logic is sans-IO (STYLE.md): [`handshake::Handshake`],
//! [`reflector::Reflector`] and [`session::Session`] take the current time as an argument and
//! say what to send; [`connection`] is the one task that owns the transport and runs them;
//! [`Robot`] is the handle applications hold.
//!
//! ```no_run
//! # async fn demo() -> Result<(), Box<dyn std::error::Error>> {
//! use p3d::client::{ClientConfig, Robot};
//! let target = "localhost:8101".parse()?;
//! let robot = Robot::connect(&target, 9600, ClientConfig::default(), None).await?;
//! robot.enable_motors().await?;
//! robot.set_vel(200.0).await?;
//! let mut state = robot.state();
//! state.changed().await?;
//! let ahead = state.borrow().polar(-45.0, 45.0); // ARIA currentReadingPolar
//! if ahead.range_mm < 500.0 {
//!     robot.stop().await?;
//! }
//! robot.disconnect().await?; // VEL 0, RVEL 0, ENABLE 0, CLOSE
//! # Ok(()) }
//! ```
//!
//! ARIA's defaults mirrored here are listed in [`config`]: cycle 100 ms, connection timeout
//! 8000 ms, state-reflection refresh 500 ms, sonar current buffer 24 readings / 5 s, cumulative
//! 64 / 15 s / 3000 mm / 50 mm.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod config;
pub mod connection;
pub mod error;
pub mod handle;
pub mod handshake;
pub mod laser;
pub mod record;
pub mod reflector;
pub mod robot;
pub mod session;
pub mod sonar;
pub mod state;
pub mod stream;
pub mod verify;

pub use config::ClientConfig;
pub use error::{ClientError, ConnectError};
pub use handle::RobotHandle;
pub use handshake::{Connected, HandshakeError};
pub use record::Recorder;
pub use robot::Robot;
pub use session::{Request, Session};
pub use sonar::Closest;
pub use state::{Implausible, RobotEvent, RobotState};
pub use stream::{subscription, LinkEvent, StreamItem, Subscriber, Subscription, Taps, Timed};
