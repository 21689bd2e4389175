//! Per-SIP client cost: frame decode + parse + state update (odometry, 16 sonar world
//! points, current and cumulative buffers, bumpers, events) + the state-reflector cycle,
//! on the s2c stream of `amrisim_b_driveSonar` (real ARIA ↔ simulator traffic).
//!
//! `cargo bench -p p3d --bench client`. Target: at most 1 µs per SIP.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use p3d::client::config::{ClientConfig, SonarConfig};
use p3d::client::session::Session;
use p3d::client::state::{RobotState, Tracker};
use p3d_protocol::capture::{Capture, Direction};
use p3d_protocol::packet::ServerPacket;
use p3d_protocol::params::RobotParams;
use p3d_protocol::{FrameDecoder, FrameRef};

fn sip_stream() -> (Vec<u8>, usize) {
    let text = include_str!("../tests/fixtures/amrisim_b_driveSonar.jsonl");
    let cap = Capture::parse_jsonl(text);
    let s2c = cap.stream(Direction::S2c, None);
    // Only the SIPs (drop the handshake replies), as one stream.
    let (frames, _) = p3d_protocol::decode_all(&s2c);
    let mut out = Vec::new();
    let mut n = 0;
    for f in frames.iter().filter(|f| f.id == 0x32 || f.id == 0x33) {
        out.extend_from_slice(&f.to_bytes().unwrap());
        n += 1;
    }
    (out, n)
}

fn bench(c: &mut Criterion) {
    let (bytes, n) = sip_stream();
    let mut g = c.benchmark_group("client");
    g.throughput(Throughput::Elements(n as u64));

    // Decode + parse + tracker update only.
    g.bench_function("decode+state per stream", |b| {
        b.iter_batched(
            || {
                let cfg = SonarConfig::default();
                let mut state = RobotState::new(&cfg);
                let t = Tracker::new(&RobotParams::p3dx(), None, cfg, &mut state);
                (t, state, FrameDecoder::new(), VecDeque::new())
            },
            |(mut t, mut state, mut dec, mut ev)| {
                dec.push(&bytes);
                let mut i = 0.0;
                while let Some(f) = dec.next_frame() {
                    let FrameRef { id, payload } = f;
                    if let Ok(p) = ServerPacket::parse(FrameRef { id, payload }) {
                        t.on_packet(i, &p, &mut state, &mut ev);
                    }
                    i += 0.1;
                }
                ev.clear();
                state
            },
            BatchSize::SmallInput,
        )
    });

    // The whole sans-IO session in its connected phase: bytes in, keep-alive out.
    g.bench_function("session per stream", |b| {
        b.iter_batched(
            connected_session,
            |(mut s, t0)| {
                let mut now = t0;
                for chunk in bytes.chunks(bytes.len() / n) {
                    now += Duration::from_millis(100);
                    s.on_bytes(now, chunk);
                    while s.poll_output().is_some() {}
                }
                s
            },
            BatchSize::SmallInput,
        )
    });

    // The same with the decoded stream published (a subscriber attached): every packet is
    // kept for the link task to send on; measured side by side with the line above.
    g.bench_function("session per stream, publishing packets", |b| {
        b.iter_batched(
            || {
                let (mut s, t0) = connected_session();
                s.publish();
                (s, t0)
            },
            |(mut s, t0)| {
                let mut now = t0;
                let mut packets = 0usize;
                for chunk in bytes.chunks(bytes.len() / n) {
                    now += Duration::from_millis(100);
                    s.on_bytes(now, chunk);
                    while s.poll_output().is_some() {}
                    while s.poll_packet().is_some() {
                        packets += 1;
                    }
                }
                (s, packets)
            },
            BatchSize::SmallInput,
        )
    });

    // Publishing: the clone the connection task puts on the watch after every SIP.
    let (mut s, _) = connected_session();
    s.on_bytes(Instant::now(), &bytes);
    let st = s.state().clone();
    g.throughput(Throughput::Elements(1));
    g.bench_function("state clone (watch publish) per SIP", |b| {
        b.iter(|| st.clone())
    });
    g.finish();
}

/// A session that has done its handshake against MobileSim's replies.
fn connected_session() -> (Session, Instant) {
    let text = include_str!("../tests/fixtures/amrisim_a_simpleConnect.jsonl");
    let cap = Capture::parse_jsonl(text);
    let t0 = Instant::now();
    let mut s = Session::new(ClientConfig::default(), t0);
    let mut now = t0;
    let start = cap
        .data(Direction::S2c, None)
        .next()
        .map(|d| d.t)
        .unwrap_or(0.0);
    for d in cap.data(Direction::S2c, None).take(5) {
        let at = t0 + Duration::from_secs_f64((d.t - start).max(0.0) + 0.1);
        while let Some(t) = s.poll_timeout() {
            if t > at {
                break;
            }
            now = t;
            s.on_timeout(now);
        }
        now = now.max(at);
        s.on_bytes(now, &d.bytes);
    }
    for _ in 0..100 {
        if s.is_running() {
            break;
        }
        if let Some(t) = s.poll_timeout() {
            now = t;
            s.on_timeout(now);
        }
    }
    assert!(s.is_running(), "handshake did not complete");
    while s.poll_output().is_some() {}
    (s, now)
}

criterion_group!(benches, bench);
criterion_main!(benches);
