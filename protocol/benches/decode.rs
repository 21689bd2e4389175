//! Decode + parse throughput on a real SIP stream: the s2c side of `amrisim_b_driveSonar`
//! (AMRISim, 16 sonar readings per SIP), repeated to at least 10 MB.
//!
//! Run: `cargo bench -p p3d-protocol --bench decode`. Criterion reports bytes/s for the
//! stream; SIPs/s = bytes/s ÷ the average SIP size printed at start.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use p3d_protocol::capture::{Capture, Direction};
use p3d_protocol::frame::decode_all;
use p3d_protocol::packet::{ServerPacket, Sip};
use p3d_protocol::FrameDecoder;

fn sip_stream() -> (Vec<u8>, usize) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/amrisim_b_driveSonar.jsonl"
    );
    let text = std::fs::read_to_string(path).expect("fixture");
    let cap = Capture::parse_jsonl(&text);
    let (frames, _) = decode_all(&cap.stream(Direction::S2c, None));
    // Only the SIPs, re-encoded back to back: the steady-state stream of a connected robot.
    let mut one = Vec::new();
    let mut sips = 0;
    for f in frames.iter().filter(|f| f.id == 0x32) {
        one.extend_from_slice(&f.to_bytes().expect("encode"));
        sips += 1;
    }
    let reps = (10 * 1024 * 1024) / one.len() + 1;
    let stream = one.repeat(reps);
    (stream, sips * reps)
}

fn bench(c: &mut Criterion) {
    let (stream, sips) = sip_stream();
    eprintln!(
        "stream: {} bytes, {} SIPs, {:.1} bytes/SIP",
        stream.len(),
        sips,
        stream.len() as f64 / sips as f64
    );
    let mut g = c.benchmark_group("sip_stream");
    g.throughput(Throughput::Bytes(stream.len() as u64));
    g.sample_size(20);

    // The client's path: socket-sized reads into the streaming decoder, every frame parsed
    // into a typed packet.
    g.bench_function("decode+parse, 4 KiB reads", |b| {
        b.iter(|| {
            let mut d = FrameDecoder::new();
            let mut n = 0u64;
            for chunk in stream.chunks(4096) {
                d.push(chunk);
                while let Some(f) = d.next_frame() {
                    if let Ok(ServerPacket::Sip(s)) = ServerPacket::parse(f) {
                        n += u64::from(s.x_raw) + s.sonar.len() as u64;
                    }
                }
            }
            black_box(n)
        })
    });

    g.bench_function("decode only, 4 KiB reads", |b| {
        b.iter(|| {
            let mut d = FrameDecoder::new();
            let mut n = 0u64;
            for chunk in stream.chunks(4096) {
                d.push(chunk);
                while let Some(f) = d.next_frame() {
                    n += u64::from(f.id);
                }
            }
            black_box(n)
        })
    });

    let frames: Vec<_> = decode_all(&stream).0;
    g.bench_function("parse only (pre-split frames)", |b| {
        b.iter(|| {
            let mut n = 0u64;
            for f in &frames {
                if let Ok(s) = Sip::parse(f.id, &f.payload) {
                    n += s.sonar.len() as u64;
                }
            }
            black_box(n)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
