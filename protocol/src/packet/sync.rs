//! Handshake replies: SYNC0/SYNC1 echoes and the SYNC2 identification (protocol.md §2.2).
//!
//! The SYNC2 reply's payload is three NUL-terminated strings: robot name, class, subclass.
//! `FA FB 1A 02 "MobileSim\0" "Pioneer\0" "p3dx\0" 93 45` is MobileSim's for a p3dx.

use crate::error::ParseError;
use crate::wire::{FrameWriter, Reader};

/// The robot's identification from the SYNC2 reply.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct RobotId {
    /// Robot name (user-settable in FLASH; "MobileSim" from the simulator).
    pub name: String,
    /// Robot class, e.g. "Pioneer".
    pub class: String,
    /// Subclass as sent, e.g. "p3dx"; ARIA lower-cases it before looking up parameters.
    pub subclass: String,
}

impl RobotId {
    /// Parses the payload of an ID-2 packet.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(2, "SYNC2 reply", payload);
        Ok(Self {
            name: r.cstr("name")?,
            class: r.cstr("class")?,
            subclass: r.cstr("subclass")?,
        })
    }

    /// Appends the SYNC2 reply frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, 2);
        w.cstr(&self.name).cstr(&self.class).cstr(&self.subclass);
        w.finish()
    }

    /// Whether ARIA would treat this robot as a simulator (name "MobileSim", any case).
    pub fn is_mobilesim(&self) -> bool {
        self.name.eq_ignore_ascii_case("MobileSim")
    }
}
