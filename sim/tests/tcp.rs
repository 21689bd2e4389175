//! The simulator over real TCP loopback sockets: ports bound to 0, sequential and concurrent
//! clients, a misbehaving client beside a good one. Runs at 5x speed to keep wall time short;
//! assertions are about packets, never about wall-clock durations.

mod support;

use std::time::Duration;

use p3d_protocol::Command;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{Listeners, SimConfig};
use support::Client;
use tokio::net::{TcpListener, TcpStream};

fn world() -> World {
    World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap())
}

async fn start(listeners: Listeners) -> tokio_util::sync::CancellationToken {
    let stop = tokio_util::sync::CancellationToken::new();
    let s = stop.clone();
    let cfg = SimConfig {
        speed: 5.0,
        ..SimConfig::default()
    };
    tokio::spawn(async move {
        p3d_sim::run(listeners, cfg, world(), s.cancelled_owned()).await;
    });
    stop
}

#[tokio::test]
async fn sequential_clients_on_one_robot_port() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let stop = start(Listeners::Robots(vec![l])).await;
    for round in 0..3 {
        let mut c = Client::new(TcpStream::connect(addr).await.unwrap());
        c.handshake().await;
        assert!(
            c.wait_for(Duration::from_secs(2), |p| p.id() == 0x32).await,
            "round {round}: no SIP"
        );
        c.send(Command::Close).await;
        c.pump(Duration::from_millis(300)).await;
        assert!(c.eof, "round {round}: CLOSE ends the connection");
    }
    stop.cancel();
}

#[tokio::test]
async fn second_client_on_a_busy_robot_is_refused() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let stop = start(Listeners::Robots(vec![l])).await;
    let mut a = Client::new(TcpStream::connect(addr).await.unwrap());
    a.handshake().await;
    let mut b = Client::new(TcpStream::connect(addr).await.unwrap());
    b.pump(Duration::from_millis(500)).await;
    assert!(b.eof, "a busy robot closes a second client");
    assert!(a.wait_for(Duration::from_secs(1), |p| p.id() == 0x32).await);
    stop.cancel();
}

#[tokio::test]
async fn factory_serves_concurrent_clients_and_garbage_does_not_hurt_the_others() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let stop = start(Listeners::Factory(l)).await;
    let mut good = Client::new(TcpStream::connect(addr).await.unwrap());
    good.handshake().await;
    let mut other = Client::new(TcpStream::connect(addr).await.unwrap());
    other.handshake().await;
    // A third client sends noise, truncated packets and bad checksums, then floods.
    let mut bad = Client::new(TcpStream::connect(addr).await.unwrap());
    let noise: Vec<u8> = (0..20_000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    bad.send_raw(&noise).await;
    bad.send_raw(&[0xFA, 0xFB, 0x06, 0x0B, 0x3B]).await; // truncated VEL
    bad.send_raw(&[0xFA, 0xFB, 0x03, 0x00, 0x12, 0x34]).await; // bad checksum
    let pulse = Command::Pulse.to_bytes().unwrap();
    let flood: Vec<u8> = pulse
        .iter()
        .copied()
        .cycle()
        .take(pulse.len() * 5000)
        .collect();
    bad.send_raw(&flood).await;
    good.packets.clear();
    other.packets.clear();
    // 2 simulated seconds at 5x: the good clients keep getting ~20 SIPs.
    for _ in 0..8 {
        good.pump(Duration::from_millis(50)).await;
        other.pump(Duration::from_millis(50)).await;
        good.send(Command::Pulse).await;
        other.send(Command::Pulse).await;
    }
    let n_good = good.sips().len();
    let n_other = other.sips().len();
    assert!(n_good >= 12, "good client got {n_good} SIPs");
    assert!(n_other >= 12, "other client got {n_other} SIPs");
    bad.pump(Duration::from_millis(200)).await;
    assert!(bad.eof, "the flooding client was dropped");
    stop.cancel();
}

#[tokio::test]
async fn robots_on_consecutive_ports_are_independent() {
    let a = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let b = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let (aa, ba) = (a.local_addr().unwrap(), b.local_addr().unwrap());
    let stop = start(Listeners::Robots(vec![a, b])).await;
    let mut ca = Client::new(TcpStream::connect(aa).await.unwrap());
    let mut cb = Client::new(TcpStream::connect(ba).await.unwrap());
    ca.handshake().await;
    cb.handshake().await;
    ca.send(Command::Enable(true)).await;
    ca.send(Command::Vel(500)).await;
    for _ in 0..10 {
        ca.pump(Duration::from_millis(60)).await;
        cb.pump(Duration::from_millis(60)).await;
        ca.send(Command::Vel(500)).await;
        cb.send(Command::Pulse).await;
    }
    let xa = ca.last_sip().unwrap().x_raw;
    let xb = cb.last_sip().unwrap().x_raw;
    assert!(xa > 100, "robot A moved: {xa}");
    assert_eq!(xb, 0, "robot B did not");
    stop.cancel();
}
