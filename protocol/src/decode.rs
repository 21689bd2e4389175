//! Bytes from a robot to typed server packets: the one loop over [`FrameDecoder`] and
//! [`ServerPacket::parse`] that the client's session and the map builder share, so each sees
//! exactly the packets the other sees.

use crate::error::ParseError;
use crate::frame::{DecoderStats, FrameDecoder};
use crate::packet::ServerPacket;

/// A streaming decoder from robot bytes to [`ServerPacket`]s (never fails; see
/// [`FrameDecoder`]). A payload that does not parse is handed on as its `Err`.
#[derive(Debug, Default, Clone)]
pub struct PacketDecoder {
    frames: FrameDecoder,
}

impl PacketDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes bytes as they arrive and hands `f` every packet they complete, in order.
    pub fn push(&mut self, bytes: &[u8], mut f: impl FnMut(Result<ServerPacket, ParseError>)) {
        self.frames.push(bytes);
        while let Some(frame) = self.frames.next_frame() {
            f(ServerPacket::parse(frame));
        }
    }

    /// Ends the stream (see [`FrameDecoder::finish`]): the packets behind incomplete
    /// candidates.
    pub fn finish(&mut self, mut f: impl FnMut(Result<ServerPacket, ParseError>)) {
        self.frames.finish(|frame| f(ServerPacket::parse(frame)));
    }

    /// The frame layer's counters.
    pub fn stats(&self) -> DecoderStats {
        self.frames.stats()
    }

    /// The frame layer (to drop bytes after a baud change, say).
    pub fn frames_mut(&mut self) -> &mut FrameDecoder {
        &mut self.frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packet::RobotId;

    #[test]
    fn packets_across_chunks_and_a_dangling_candidate_ended() {
        let id = ServerPacket::RobotId(RobotId {
            name: "MobileSim".into(),
            class: "Pioneer".into(),
            subclass: "p3dx".into(),
        });
        let mut bytes = bytes::BytesMut::new();
        id.encode(&mut bytes).unwrap();
        // A packet, then a header whose COUNT promises more than the stream will ever hold.
        let mut stream = bytes.to_vec();
        stream.extend_from_slice(&[0xFA, 0xFB, 0xF0, 0x01, 0x02]);
        let mut d = PacketDecoder::new();
        let mut got = Vec::new();
        for b in stream.chunks(3) {
            d.push(b, |p| got.push(p));
        }
        assert_eq!(got, vec![Ok(id)]);
        got.clear();
        assert_eq!(d.stats().abandoned, 0);
        d.finish(|p| got.push(p));
        assert!(got.is_empty(), "{got:?}");
        assert_eq!(d.stats().abandoned, 1, "the dangling candidate is given up");
        assert!(d.stats().bytes_skipped >= 5);
    }
}
