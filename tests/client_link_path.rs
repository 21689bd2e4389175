//! The robot link is never held up by what consumes it: a capture file on a disk that stops
//! taking writes does not delay SIPs or the detection of a lost link; a robot that stops
//! taking bytes has the write cut off with a clear error instead of a hang.

mod client_support;

use std::io::Write;
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use client_support::{duplex_connector, model, FakeConfig};
use p3d::client::{ClientConfig, Recorder, Robot};

/// A writer that blocks (a stuck disk) until released.
#[derive(Clone, Default)]
struct Stuck(Arc<(Mutex<bool>, Condvar)>);

impl Stuck {
    fn release(&self) {
        let (m, c) = &*self.0;
        *m.lock().unwrap() = true;
        c.notify_all();
    }
}

impl Write for Stuck {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        let (m, c) = &*self.0;
        let mut free = m.lock().unwrap();
        while !*free {
            free = c.wait(free).unwrap();
        }
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stuck_capture_file_does_not_delay_sips_or_link_loss() {
    let m = model();
    let disk = Stuck::default();
    let rec = Recorder::new(Box::new(disk.clone()), std::time::Instant::now());
    let cfg = ClientConfig {
        link_timeout: Duration::from_secs(1),
        ..ClientConfig::default()
    };
    let connecting = Robot::connect_with(
        duplex_connector(FakeConfig::default(), m.clone()),
        cfg,
        Some(rec),
    );
    let mut robot = tokio::time::timeout(Duration::from_secs(30), connecting)
        .await
        .expect("the handshake is not held up by the recorder")
        .unwrap();
    // SIPs keep coming at the robot's rate while the disk is stuck (10 Hz: 30 SIPs in
    // about 3 s; the limit only keeps a broken build from hanging).
    let mut rx = robot.state();
    tokio::time::timeout(Duration::from_secs(30), rx.wait_for(|s| s.link.sips >= 30))
        .await
        .expect("SIPs are not held up by the recorder")
        .unwrap();
    // The robot goes silent: the link is declared lost on time, recorder or not.
    m.lock().unwrap().open = false;
    let lost = tokio::time::timeout(Duration::from_secs(30), robot.wait())
        .await
        .expect("link loss is not held up by the recorder");
    let e = lost.expect_err("the link was lost");
    assert!(e.to_string().contains("SIP"), "{e}");
    disk.release();
}

#[tokio::test(start_paused = true)]
async fn a_write_the_robot_never_takes_is_cut_off_with_a_clear_error() {
    let m = model();
    let fake = FakeConfig {
        deaf_after_open: true,
        duplex_capacity: 64,
        ..FakeConfig::default()
    };
    let mut robot = Robot::connect_with(
        duplex_connector(fake, m.clone()),
        ClientConfig::default(),
        None,
    )
    .await
    .unwrap();
    // Commands pile up in the link until it takes no more.
    for i in 0..200 {
        if robot.set_vel(f64::from(i % 50) * 10.0).await.is_err() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let ended = tokio::time::timeout(Duration::from_secs(60), robot.wait())
        .await
        .expect("the client does not hang on a write");
    let e = ended.expect_err("the link is broken");
    assert!(e.to_string().contains("did not finish"), "{e}");
}

/// A consumer of the decoded stream that stops reading (a map writer blocked on a full
/// disk) loses packets, counted, while SIPs reach the state on time and a lost link is
/// declared after the link timeout, as without it; a consumer that keeps reading gets every
/// packet.
#[tokio::test(start_paused = true)]
async fn a_stalled_stream_consumer_does_not_delay_sips_or_link_loss() {
    use p3d::client::{subscription, StreamItem, Taps};
    use p3d_protocol::ServerPacket;
    let m = model();
    let (stalled_tx, stalled) = subscription(8);
    let (reader_tx, mut reader) = subscription(4096);
    let cfg = ClientConfig {
        link_timeout: Duration::from_secs(1),
        ..ClientConfig::default()
    };
    let taps = Taps {
        recorder: None,
        subscribers: vec![stalled_tx, reader_tx],
    };
    let mut robot = Robot::connect_with_taps(
        duplex_connector(FakeConfig::default(), m.clone()),
        cfg,
        taps,
    )
    .await
    .unwrap();
    let mut rx = robot.state();
    let t0 = tokio::time::Instant::now();
    tokio::time::timeout(Duration::from_secs(60), rx.wait_for(|s| s.link.sips >= 100))
        .await
        .expect("SIPs are not held up by the stalled consumer")
        .unwrap();
    // 100 SIPs at 10 Hz: ten seconds of the robot's time, not a moment more.
    let took = t0.elapsed();
    assert!(took <= Duration::from_millis(10_200), "{took:?}");
    let sips_seen = robot.snapshot().link.sips;
    m.lock().unwrap().open = false;
    let silent = tokio::time::Instant::now();
    let e = tokio::time::timeout(Duration::from_secs(60), robot.wait())
        .await
        .expect("link loss is not held up by the stalled consumer")
        .expect_err("the link was lost");
    assert!(e.to_string().contains("SIP"), "{e}");
    let waited = silent.elapsed();
    assert!(
        waited >= Duration::from_secs(1) && waited <= Duration::from_millis(1_300),
        "link loss declared after {waited:?} (timeout 1 s)"
    );
    assert!(stalled.dropped() > 90, "dropped {}", stalled.dropped());
    // The reader got every SIP the state counted, in order, then the end of the stream.
    let mut sips = 0;
    let mut last_t = 0.0;
    let mut closed = false;
    while let Some(item) = reader.recv().await {
        assert!(item.t >= last_t, "{} after {last_t}", item.t);
        last_t = item.t;
        match item.item {
            StreamItem::Packet(ServerPacket::Sip(_)) => sips += 1,
            StreamItem::Link(p3d::client::LinkEvent::Closed) => closed = true,
            _ => {}
        }
    }
    assert_eq!(reader.dropped(), 0);
    assert!(
        sips >= sips_seen,
        "{sips} SIPs published, {sips_seen} counted"
    );
    assert!(closed, "the stream says the link closed");
}
