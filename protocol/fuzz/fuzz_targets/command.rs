//! Command parsing on any frame: strict parse re-encodes to the same bytes, lenient parse
//! never panics and keeps the command number.
#![no_main]

use libfuzzer_sys::fuzz_target;
use p3d_protocol::{Command, FrameRef};

fuzz_target!(|data: &[u8]| {
    let Some((&id, payload)) = data.split_first() else { return };
    if payload.len() > 200 {
        return;
    }
    let frame = FrameRef { id, payload };
    let strict = Command::parse(frame);
    let mut wire = bytes::BytesMut::new();
    p3d_protocol::frame::encode_frame(id, payload, &mut wire).expect("fits");
    assert_eq!(strict.to_bytes().expect("re-encodes"), wire.freeze());
    let lenient = Command::parse_lenient(frame);
    assert_eq!(lenient.id(), id);
    let _ = lenient.to_bytes();
});
