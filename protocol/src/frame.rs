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
    /// Incomplete candidates given up: a complete frame followed them (their COUNT was
    /// corrupt), the stream ended, or the link went idle ([`FrameDecoder::abandon_partial`]).
    pub abandoned: u64,
}

impl DecoderStats {
    /// Adds another decoder's counters (a stream decoded in parts).
    pub fn add(&mut self, o: &DecoderStats) {
        self.frames += o.frames;
        self.bad_checksum += o.bad_checksum;
        self.bytes_skipped += o.bytes_skipped;
        self.resyncs += o.resyncs;
        self.abandoned += o.abandoned;
    }
}

/// Result of scanning a buffer for the next frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scan {
    /// A verified frame occupies `start..start + len`; everything before `start` is garbage.
    Frame { start: usize, len: usize },
    /// No complete frame yet; the first `discard` bytes can never start one.
    NeedMore { discard: usize },
}

/// Counters the scan itself updates.
#[derive(Debug, Default, Clone, Copy)]
struct ScanCounts {
    bad_checksum: u64,
    abandoned: u64,
}

/// Where a frame candidate starting at `i` stands.
enum Candidate {
    /// Not a frame start; move on by one byte.
    No,
    /// Could be a frame once more bytes arrive.
    Incomplete,
    /// A complete frame of this length whose checksum matches.
    Verified(usize),
    /// A complete frame whose checksum does not match.
    BadChecksum,
}

#[inline]
fn candidate(rest: &[u8]) -> Candidate {
    match rest {
        [] | [_] => Candidate::Incomplete,
        // Unlike ARIA we re-examine the second byte, so `FA FA FB` starts a frame.
        [_, second, ..] if *second != SYNC_2 => Candidate::No,
        [_, _] => Candidate::Incomplete,
        // COUNT must cover at least the ID and the checksum.
        [_, _, count, ..] if *count < 3 => Candidate::No,
        [_, _, count, ..] => {
            let len = usize::from(*count) + 3;
            let Some(frame) = rest.get(..len) else {
                return Candidate::Incomplete;
            };
            match frame.get(3..).and_then(|d| d.split_last_chunk::<2>()) {
                Some((data, ck)) if checksum(data) == u16::from_be_bytes(*ck) => {
                    Candidate::Verified(len)
                }
                _ => Candidate::BadChecksum,
            }
        }
    }
}

/// Finds the next verified frame in `buf`.
///
/// A candidate that is still incomplete is normally waited for. But when a complete,
/// verified frame already starts after it, the candidate's COUNT byte must have been
/// corrupted (a real frame cannot be followed by bytes that belong to it), so it is
/// abandoned and the later frame taken: otherwise one bad COUNT would hold up every frame
/// behind it until up to 258 bytes had arrived, which on a quiet command link is many
/// seconds.
#[inline]
fn scan(buf: &[u8], counts: &mut ScanCounts) -> Scan {
    let mut pos = 0;
    let mut waiting: Option<usize> = None;
    loop {
        let Some(off) = buf.get(pos..).and_then(|b| memchr::memchr(SYNC_1, b)) else {
            return Scan::NeedMore {
                discard: waiting.unwrap_or(buf.len()),
            };
        };
        let i = pos + off;
        match candidate(buf.get(i..).unwrap_or_default()) {
            Candidate::Verified(len) => {
                if waiting.is_some() {
                    counts.abandoned += 1;
                }
                return Scan::Frame { start: i, len };
            }
            Candidate::Incomplete => {
                // Keep the earliest incomplete candidate, but look further for a complete
                // frame behind it.
                waiting.get_or_insert(i);
            }
            Candidate::BadChecksum => {
                if waiting.is_none() {
                    counts.bad_checksum += 1;
                }
            }
            Candidate::No => {}
        }
        pos = i + 1;
    }
}

/// Tracks whether the decoder is hunting, so resyncs are counted and logged once per run.
#[derive(Debug, Default, Clone)]
struct SyncTracker {
    stats: DecoderStats,
    skipping: u64,
}

impl SyncTracker {
    fn scan(&mut self, buf: &[u8]) -> Scan {
        let mut c = ScanCounts::default();
        let r = scan(buf, &mut c);
        self.stats.bad_checksum += c.bad_checksum;
        self.stats.abandoned += c.abandoned;
        r
    }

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
        match self.sync.scan(pending) {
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

    /// Gives up the incomplete frame candidate at the head of the buffer, if any, so the
    /// bytes after its `FA` are scanned again. Call it when the link has been idle for a
    /// while in the middle of a frame (ARIA abandons a packet after 100 ms without a byte)
    /// and at the end of a finite stream. Returns whether there was one.
    pub fn abandon_partial(&mut self) -> bool {
        if self.buffered() == 0 {
            return false;
        }
        self.sync.stats.abandoned += 1;
        self.sync.skipped(1);
        self.start += 1;
        true
    }

    /// Ends a finite stream (a recording, a closed link): hands `f` every frame still in the
    /// buffer, giving up each incomplete candidate in turn (it will never complete) so the
    /// bytes behind it are scanned again. The buffer is empty afterwards.
    pub fn finish(&mut self, mut f: impl FnMut(FrameRef<'_>)) {
        loop {
            while let Some(frame) = self.next_frame() {
                f(frame);
            }
            if !self.abandon_partial() {
                break;
            }
        }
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
        match self.sync.scan(src) {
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
    d.finish(|f| frames.push(f.to_owned()));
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
    fn corrupt_count_does_not_hold_up_later_frames() {
        // PULSE with its COUNT corrupted to 0xFC, then a good SYNC1: the decoder must not
        // wait for 252 more bytes before delivering SYNC1.
        let mut d = FrameDecoder::new();
        d.push(&[0xFA, 0xFB, 0xFC, 0x00, 0x00, 0x00]);
        assert!(d.next_frame().is_none());
        d.push(&[0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01]);
        assert_eq!(frames_of(&mut d), vec![(1, vec![])]);
        assert_eq!(d.stats().abandoned, 1);
        assert_eq!(d.stats().bytes_skipped, 6);
    }

    #[test]
    fn idle_abandon_rescans_behind_the_candidate() {
        let mut d = FrameDecoder::new();
        // A bogus long candidate that hides a complete frame inside its would-be payload
        // is resolved by the look-ahead; one with nothing behind it by abandon_partial.
        d.push(&[0xFA, 0xFB, 0x40, 0x01]);
        assert!(d.next_frame().is_none());
        assert!(d.abandon_partial());
        assert!(d.next_frame().is_none());
        assert!(d.buffered() < 4);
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
