//! Property tests of the frame decoder: garbage around frames, arbitrary chunking, bounded
//! buffers.

use bytes::BytesMut;
use p3d_protocol::frame::{encode_frame, MAX_FRAME_LEN};
use p3d_protocol::FrameDecoder;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn arb_frame() -> impl Strategy<Value = (u8, Vec<u8>)> {
    (any::<u8>(), proptest::collection::vec(any::<u8>(), 0..=120))
}

/// Garbage that may contain sync bytes and even half-headers, the worst case for a decoder.
fn arb_garbage() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(
        prop_oneof![
            8 => any::<u8>(),
            1 => Just(0xFA),
            1 => Just(0xFB),
        ],
        0..40,
    )
}

fn decode_chunked(stream: &[u8], chunks: &[usize]) -> (Vec<(u8, Vec<u8>)>, FrameDecoder) {
    let mut d = FrameDecoder::new();
    let mut out = Vec::new();
    let mut at = 0;
    let mut k = 0;
    while at < stream.len() {
        let n = chunks
            .get(k % chunks.len().max(1))
            .copied()
            .unwrap_or(7)
            .max(1);
        k += 1;
        let end = (at + n).min(stream.len());
        d.push(&stream[at..end]);
        at = end;
        while let Some(f) = d.next_frame() {
            out.push((f.id, f.payload.to_vec()));
        }
        assert!(
            d.buffered() < MAX_FRAME_LEN,
            "buffer {} after draining",
            d.buffered()
        );
    }
    loop {
        while let Some(f) = d.next_frame() {
            out.push((f.id, f.payload.to_vec()));
        }
        if !d.abandon_partial() {
            break;
        }
    }
    (out, d)
}

proptest! {
    // A fixed seed: a random seed could, once in tens of thousands of runs, draw garbage
    // that completes a frame with a matching checksum, which is not a decoder bug.
    #![proptest_config(Config { cases: 512, rng_seed: RngSeed::Fixed(0x0005_0d3d_u64), ..Config::default() })]

    /// Every valid frame surrounded by garbage comes out, in order, at any chunking.
    #[test]
    fn garbage_around_frames_recovers_every_frame(
        items in proptest::collection::vec((arb_garbage(), arb_frame()), 1..12),
        tail in arb_garbage(),
        chunks in proptest::collection::vec(1usize..80, 1..8),
    ) {
        let mut stream = Vec::new();
        let mut sent = Vec::new();
        for (garbage, (id, payload)) in &items {
            stream.extend_from_slice(garbage);
            let mut b = BytesMut::new();
            encode_frame(*id, payload, &mut b).unwrap();
            stream.extend_from_slice(&b);
            sent.push((*id, payload.clone()));
        }
        stream.extend_from_slice(&tail);
        let (got, d) = decode_chunked(&stream, &chunks);
        // Garbage may itself happen to be a valid frame; the sent frames must all be there,
        // in order.
        let mut it = got.iter();
        for s in &sent {
            prop_assert!(it.any(|g| g == s), "lost {:?}", s);
        }
        let st = d.stats();
        prop_assert_eq!(st.frames as usize, got.len());
        prop_assert!(st.bytes_skipped as usize <= stream.len());
    }

    /// Arbitrary bytes in arbitrary chunks: no panic, bounded buffer, consistent counters.
    #[test]
    fn arbitrary_bytes_never_panic(
        stream in proptest::collection::vec(any::<u8>(), 0..2000),
        chunks in proptest::collection::vec(1usize..300, 1..8),
    ) {
        let (got, d) = decode_chunked(&stream, &chunks);
        let st = d.stats();
        let framed: usize = got.iter().map(|(_, p)| p.len() + 6).sum();
        // Every byte is either part of a delivered frame or was skipped.
        prop_assert_eq!(framed as u64 + st.bytes_skipped, stream.len() as u64);
    }
}
