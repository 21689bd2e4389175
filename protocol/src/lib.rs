//! p3d-protocol: bytes to typed packets and back for the Pioneer client/server protocol
//! spoken by ARIA, ARCOS robot firmware and the MobileSim simulator.
//!
//! No I/O, no clock, no runtime: every function here is a pure transformation, so the same
//! code serves the robot client, the simulator, replay and tests. Section numbers in the docs
//! refer to the project's protocol reference, `protocol.md`.

#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]
#![warn(missing_docs)]

pub mod capture;
pub mod checksum;
pub mod command;
pub mod decode;
pub mod error;
pub mod frame;
pub mod odometry;
pub mod packet;
pub mod params;
pub mod units;
mod wire;

pub use command::{ByteString, Command, SimCtrl};
pub use decode::PacketDecoder;
pub use error::{EncodeError, ParseError};
pub use frame::{decode_all, DecoderStats, Frame, FrameCodec, FrameDecoder, FrameRef};
pub use packet::ServerPacket;
