//! Server packet parsing on any frame: a value or a typed error, and any value re-encodes
//! to bytes that parse back to the same value.
#![no_main]

use libfuzzer_sys::fuzz_target;
use p3d_protocol::{decode_all, FrameRef, ServerPacket};

fuzz_target!(|data: &[u8]| {
    let Some((&id, payload)) = data.split_first() else { return };
    if let Ok(p) = ServerPacket::parse(FrameRef { id, payload }) {
        if let Ok(bytes) = p.to_bytes() {
            let (frames, stats) = decode_all(&bytes);
            assert_eq!(stats.frames, 1);
            let again = ServerPacket::parse(frames[0].as_ref()).expect("re-parses");
            assert_eq!(again, p);
        }
    }
});
