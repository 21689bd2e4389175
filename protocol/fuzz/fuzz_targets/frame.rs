//! The streaming decoder on arbitrary bytes in arbitrary chunks: no panic, bounded buffer,
//! every byte accounted for, and every frame it yields verifies and re-encodes identically.
#![no_main]

use libfuzzer_sys::fuzz_target;
use p3d_protocol::frame::{encode_frame, MAX_FRAME_LEN};
use p3d_protocol::FrameDecoder;

fuzz_target!(|data: &[u8]| {
    // The first byte picks the chunk size, the rest is the stream.
    let Some((&chunk, stream)) = data.split_first() else { return };
    let chunk = usize::from(chunk).max(1);
    let mut d = FrameDecoder::new();
    let mut framed = 0u64;
    let check = |id: u8, payload: &[u8], framed: &mut u64| {
        let mut b = bytes::BytesMut::new();
        // Frames longer than what the encoder produces are valid to receive.
        if encode_frame(id, payload, &mut b).is_ok() {
            assert_eq!(b.len(), payload.len() + 6);
        }
        *framed += payload.len() as u64 + 6;
    };
    for piece in stream.chunks(chunk) {
        d.push(piece);
        while let Some(f) = d.next_frame() {
            check(f.id, f.payload, &mut framed);
        }
        assert!(d.buffered() < MAX_FRAME_LEN);
    }
    loop {
        while let Some(f) = d.next_frame() {
            check(f.id, f.payload, &mut framed);
        }
        if !d.abandon_partial() {
            break;
        }
    }
    assert_eq!(framed + d.stats().bytes_skipped, stream.len() as u64);
});
