//! Framing: `FA FB COUNT ID payload… CK_HI CK_LO` (protocol.md §1.1–1.4, §1.8).
//!
//! [`FrameDecoder`] is a streaming decoder that never fails. It hunts for `FA FB`, waits for
//! split frames, verifies the checksum and, on a mismatch, drops one byte and hunts again, so
//! a frame hidden behind a corrupted one is still found. It counts what it did instead of
//! returning errors: an `Err` from a `tokio_util` decoder ends the stream, and a robot link
//! must survive line noise. A resync is logged once when it starts and once when it ends,
//! never per byte.

use bytes::{Bytes, BytesMut};

use crate::checksum::checksum;
use crate::error::EncodeError;

/// First header byte.
pub const SYNC_1: u8 = 0xFA;
/// Second header byte.
pub const SYNC_2: u8 = 0xFB;
/// The largest frame a decoder can meet: COUNT is one byte, so 255 + 3.
pub const MAX_FRAME_LEN: usize = 258;
/// The largest frame the encoders produce (MobileSim rejects longer ones, protocol.md §1.3).
pub const MAX_ENCODED_LEN: usize = 207;
/// The smallest frame: header, count, ID and checksum.
pub const MIN_FRAME_LEN: usize = 6;

/// A verified frame with an owned payload.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Frame {
    /// Packet type (robot to client) or command number (client to robot).
    pub id: u8,
    /// The bytes between the ID and the checksum.
    pub payload: Bytes,
}

/// A verified frame borrowed from a decoder's buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameRef<'a> {
    /// Packet type or command number.
    pub id: u8,
    /// The bytes between the ID and the checksum.
    pub payload: &'a [u8],
}

impl FrameRef<'_> {
    /// Copies the payload out.
    pub fn to_owned(&self) -> Frame {
        Frame {
            id: self.id,
            payload: Bytes::copy_from_slice(self.payload),
        }
    }
}

impl Frame {
    /// Borrows this frame.
    pub fn as_ref(&self) -> FrameRef<'_> {
        FrameRef {
            id: self.id,
            payload: &self.payload,
        }
    }

    /// The frame's bytes as they go on the wire.
    pub fn to_bytes(&self) -> Result<Bytes, EncodeError> {
        let mut b = BytesMut::with_capacity(self.payload.len() + MIN_FRAME_LEN);
        encode_frame(self.id, &self.payload, &mut b)?;
        Ok(b.freeze())
    }
}

/// Appends one frame with the given ID and payload to `dst`.
pub fn encode_frame(id: u8, payload: &[u8], dst: &mut BytesMut) -> Result<(), EncodeError> {
    let mut w = crate::wire::FrameWriter::new(dst, id);
    w.bytes(payload);
    w.finish()
}

/// What a decoder did with the bytes it was given.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DecoderStats {
    /// Frames that passed the checksum.
    pub frames: u64,
    /// Complete candidate frames whose checksum did not match.
    pub bad_checksum: u64,
    /// Bytes discarded while hunting for a frame (garbage, and the bytes of bad frames).
    pub bytes_skipped: u64,
    /// Times the decoder lost sync and had to hunt (one per run of skipped bytes).
    pub resyncs: u64,
}

/// Result of scanning a buffer for the next frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scan {
    /// A verified frame occupies `start..start + len`; everything before `start` is garbage.
    Frame { start: usize, len: usize },
    /// No complete frame yet; the first `discard` bytes can never start one.
    NeedMore { discard: usize },
}

/// Finds the next verified frame in `buf`. Pure: counts bad checksums into `bad`.
#[inline]
fn scan(buf: &[u8], bad: &mut u64) -> Scan {
    let mut pos = 0;
    loop {
        let Some(off) = buf.get(pos..).and_then(|b| memchr::memchr(SYNC_1, b)) else {
            return Scan::NeedMore { discard: buf.len() };
        };
        let i = pos + off;
        let rest = buf.get(i..).unwrap_or_default();
        match rest {
            [_] => return Scan::NeedMore { discard: i },
            [_, second, ..] if *second != SYNC_2 => {
                // Unlike ARIA we re-examine the second byte: `FA FA FB` starts a frame.
                pos = i + 1;
                continue;
            }
            [_, _] => return Scan::NeedMore { discard: i },
            [_, _, count, ..] => {
                let count = usize::from(*count);
                if count < 3 {
                    // COUNT must cover at least the ID and the checksum.
                    pos = i + 1;
                    continue;
                }
                let len = count + 3;
                let Some(frame) = rest.get(..len) else {
                    return Scan::NeedMore { discard: i };
                };
                if let Some((data, ck)) = frame.get(3..).and_then(|d| d.split_last_chunk::<2>()) {
                    if checksum(data) == u16::from_be_bytes(*ck) {
                        return Scan::Frame { start: i, len };
                    }
                }
                *bad += 1;
                pos = i + 1;
            }
            [] => return Scan::NeedMore { discard: i },
        }
    }
}

/// Tracks whether the decoder is hunting, so resyncs are counted and logged once per run.
#[derive(Debug, Default, Clone)]
struct SyncTracker {
    stats: DecoderStats,
    skipping: u64,
}

impl SyncTracker {
    fn skipped(&mut self, n: usize) {
        if n == 0 {
            return;
        }
        if self.skipping == 0 {
            self.stats.resyncs += 1;
            tracing::debug!("frame decoder lost sync, hunting for FA FB");
        }
        self.skipping += n as u64;
        self.stats.bytes_skipped += n as u64;
    }

    fn framed(&mut self) {
        if self.skipping > 0 {
            tracing::debug!(skipped = self.skipping, "frame decoder back in sync");
            self.skipping = 0;
        }
        self.stats.frames += 1;
    }
}

/// A streaming frame decoder over its own buffer.
///
/// Feed bytes with [`FrameDecoder::push`] as they arrive, in chunks of any size, then take
/// frames with [`FrameDecoder::next_frame`] until it returns `None`. After that the buffer
/// holds less than one frame ([`MAX_FRAME_LEN`]), however much garbage was pushed.
#[derive(Debug, Default, Clone)]
pub struct FrameDecoder {
    buf: Vec<u8>,
    start: usize,
    sync: SyncTracker,
}

impl FrameDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 {
            // What is left is less than a frame once the caller has drained us, so this
            // move is short.
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// The next verified frame, borrowed from the buffer, or `None` when more bytes are
    /// needed.
    pub fn next_frame(&mut self) -> Option<FrameRef<'_>> {
        let pending = self.buf.get(self.start..).unwrap_or_default();
        match scan(pending, &mut self.sync.stats.bad_checksum) {
            Scan::Frame { start, len } => {
                self.sync.skipped(start);
                self.sync.framed();
                let begin = self.start + start;
                self.start = begin + len;
                let frame = self.buf.get(begin..begin + len)?;
                Some(FrameRef {
                    id: *frame.get(3)?,
                    payload: frame.get(4..len - 2)?,
                })
            }
            Scan::NeedMore { discard } => {
                self.sync.skipped(discard);
                self.start += discard;
                None
            }
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.sync.stats
    }

    /// Bytes held that are not yet a frame.
    pub fn buffered(&self) -> usize {
        self.buf.len() - self.start
    }

    /// Drops buffered bytes (after a baud change, say), counting them as skipped.
    pub fn clear(&mut self) {
        let n = self.buffered();
        self.sync.skipped(n);
        self.buf.clear();
        self.start = 0;
    }
}

/// A `tokio_util` codec over [`Frame`]s with the same never-failing decoder.
#[derive(Debug, Default, Clone)]
pub struct FrameCodec {
    sync: SyncTracker,
}

impl FrameCodec {
    /// A new codec.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.sync.stats
    }
}

impl tokio_util::codec::Decoder for FrameCodec {
    type Item = Frame;
    type Error = std::io::Error;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<Frame>, std::io::Error> {
        match scan(src, &mut self.sync.stats.bad_checksum) {
            Scan::Frame { start, len } => {
                self.sync.skipped(start);
                self.sync.framed();
                let _ = src.split_to(start);
                let mut frame = src.split_to(len);
                let _ = frame.split_off(len - 2);
                let head = frame.split_to(4);
                Ok(Some(Frame {
                    id: head.get(3).copied().unwrap_or_default(),
                    payload: frame.freeze(),
                }))
            }
            Scan::NeedMore { discard } => {
                self.sync.skipped(discard);
                let _ = src.split_to(discard);
                Ok(None)
            }
        }
    }
}

impl tokio_util::codec::Encoder<Frame> for FrameCodec {
    type Error = std::io::Error;

    fn encode(&mut self, item: Frame, dst: &mut BytesMut) -> Result<(), std::io::Error> {
        encode_frame(item.id, &item.payload, dst)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    }
}

/// Decodes a whole byte stream at once (captures, tests): every frame plus the counters.
pub fn decode_all(bytes: &[u8]) -> (Vec<Frame>, DecoderStats) {
    let mut d = FrameDecoder::new();
    d.push(bytes);
    let mut frames = Vec::new();
    while let Some(f) = d.next_frame() {
        frames.push(f.to_owned());
    }
    // A truncated frame at the very end is garbage of the stream as a whole.
    d.clear();
    (frames, d.stats())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames_of(dec: &mut FrameDecoder) -> Vec<(u8, Vec<u8>)> {
        let mut v = Vec::new();
        while let Some(f) = dec.next_frame() {
            v.push((f.id, f.payload.to_vec()));
        }
        v
    }

    #[test]
    fn encodes_worked_examples() {
        let mut b = BytesMut::new();
        encode_frame(0x0B, &[0x3B, 0xC8, 0x00], &mut b).unwrap();
        assert_eq!(
            &b[..],
            &[0xFA, 0xFB, 0x06, 0x0B, 0x3B, 0xC8, 0x00, 0xD3, 0x3B]
        );
        b.clear();
        encode_frame(0x00, &[], &mut b).unwrap();
        assert_eq!(&b[..], &[0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00]);
    }

    #[test]
    fn refuses_overlong_frames_and_leaves_buffer_intact() {
        let mut b = BytesMut::from(&b"xy"[..]);
        let err = encode_frame(0x20, &[0; 250], &mut b).unwrap_err();
        assert!(matches!(
            err,
            EncodeError::TooLong {
                id: 0x20,
                len: 256,
                ..
            }
        ));
        assert_eq!(&b[..], b"xy");
    }

    #[test]
    fn skips_aria_serial_preamble_and_garbage() {
        let mut d = FrameDecoder::new();
        // "WMS2\r" then SYNC0, then noise, then VEL 200.
        d.push(b"WMS2\r\xFA\xFB\x03\x00\x00\x00\x01\x02\xFA");
        d.push(&[0xFB, 0x06, 0x0B, 0x3B, 0xC8, 0x00, 0xD3, 0x3B]);
        let got = frames_of(&mut d);
        assert_eq!(got, vec![(0, vec![]), (0x0B, vec![0x3B, 0xC8, 0x00])]);
        let s = d.stats();
        assert_eq!(
            (s.frames, s.bad_checksum, s.bytes_skipped, s.resyncs),
            (2, 0, 7, 2)
        );
    }

    #[test]
    fn bad_checksum_drops_one_byte_and_finds_hidden_frame() {
        // A corrupt frame whose COUNT swallows a real frame: FA FB 09 ... then SYNC1 inside.
        let mut stream = vec![0xFA, 0xFB, 0x09, 0x55];
        stream.extend_from_slice(&[0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01]); // SYNC1
        stream.extend_from_slice(&[0x00, 0x00]); // wrong checksum of the outer frame
        let mut d = FrameDecoder::new();
        d.push(&stream);
        assert_eq!(frames_of(&mut d), vec![(1, vec![])]);
        assert_eq!(d.stats().bad_checksum, 1);
    }

    #[test]
    fn fa_fa_fb_starts_a_frame_at_the_second_fa() {
        let mut d = FrameDecoder::new();
        d.push(&[0xFA, 0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02]);
        assert_eq!(frames_of(&mut d), vec![(2, vec![])]);
        assert_eq!(d.stats().bytes_skipped, 1);
    }

    #[test]
    fn split_frames_are_waited_for() {
        let bytes = [0xFA, 0xFB, 0x06, 0x15, 0x1B, 0x0F, 0x00, 0x24, 0x1B];
        let mut d = FrameDecoder::new();
        for b in &bytes[..8] {
            d.push(std::slice::from_ref(b));
            assert!(d.next_frame().is_none());
        }
        d.push(&bytes[8..]);
        assert_eq!(frames_of(&mut d), vec![(0x15, vec![0x1B, 0x0F, 0x00])]);
        assert_eq!(d.stats().bytes_skipped, 0);
    }

    #[test]
    fn impossible_count_is_skipped() {
        let mut d = FrameDecoder::new();
        d.push(&[0xFA, 0xFB, 0x02, 0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00]);
        assert_eq!(frames_of(&mut d), vec![(0, vec![])]);
        assert_eq!(d.stats().bytes_skipped, 3);
    }

    #[test]
    fn buffer_stays_bounded_on_garbage() {
        let mut d = FrameDecoder::new();
        for i in 0..10_000u32 {
            d.push(&[0xFA, 0xFB, 0xFF, (i % 251) as u8, 0xFA]);
            while d.next_frame().is_some() {}
            assert!(d.buffered() < MAX_FRAME_LEN);
        }
    }

    #[test]
    fn codec_matches_decoder() {
        use tokio_util::codec::Decoder;
        let stream = b"\x00\xFA\xFB\x06\x0B\x3B\xC8\x00\xD3\x3B\xFA\xFB\x03\x00\x00\x00\xFA";
        let mut codec = FrameCodec::new();
        let mut src = BytesMut::from(&stream[..]);
        let mut got = Vec::new();
        while let Some(f) = codec.decode(&mut src).unwrap() {
            got.push(f);
        }
        let (expected, stats) = decode_all(stream);
        assert_eq!(got, expected);
        assert_eq!(codec.stats().frames, stats.frames);
        assert_eq!(src.len(), 1);
    }
}
