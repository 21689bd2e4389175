//! The simulator over real TCP loopback sockets: ports bound to 0, sequential and concurrent
//! clients, a misbehaving client beside a good one. Paused tokio time: the runtime polls the
//! sockets before it lets the clock jump, so loopback data is never overtaken by the clock,
//! and simulated seconds cost no wall time.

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
    let cfg = SimConfig::default();
    tokio::spawn(async move {
        p3d_sim::run(listeners, cfg, world(), s.cancelled_owned()).await;
    });
    stop
}

#[tokio::test(start_paused = true)]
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

#[tokio::test(start_paused = true)]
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

#[tokio::test(start_paused = true)]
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
    bad.send_raw(&support::pulse_flood(5000)).await;
    good.packets.clear();
    other.packets.clear();
    // 2 simulated seconds: the good clients keep getting their 20 SIPs.
    for _ in 0..8 {
        good.pump(Duration::from_millis(250)).await;
        other.pump(Duration::from_millis(250)).await;
        good.send(Command::Pulse).await;
        other.send(Command::Pulse).await;
    }
    let n_good = good.sips().len();
    let n_other = other.sips().len();
    assert!(n_good >= 18, "good client got {n_good} SIPs");
    assert!(n_other >= 18, "other client got {n_other} SIPs");
    bad.pump(Duration::from_millis(200)).await;
    assert!(bad.eof, "the flooding client was dropped");
    stop.cancel();
}

#[tokio::test(start_paused = true)]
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
        ca.pump(Duration::from_millis(300)).await;
        cb.pump(Duration::from_millis(300)).await;
        ca.send(Command::Vel(500)).await;
        cb.send(Command::Pulse).await;
    }
    let xa = ca.last_sip().unwrap().x_raw;
    let xb = cb.last_sip().unwrap().x_raw;
    assert!(xa > 100, "robot A moved: {xa}");
    assert_eq!(xb, 0, "robot B did not");
    stop.cancel();
}

#[tokio::test(start_paused = true)]
async fn full_session_config_motion_watchdog_close() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let stop = start(Listeners::Robots(vec![l])).await;
    let mut c = Client::new(TcpStream::connect(addr).await.unwrap());
    c.handshake().await;
    c.send(Command::Config).await;
    assert!(
        c.wait_for(
            Duration::from_secs(1),
            |p| matches!(p, p3d_protocol::ServerPacket::Config(cfg) if cfg.serial_number == "SIM")
        )
        .await
    );
    // SIP cadence: 10 per simulated second.
    c.packets.clear();
    c.pump(Duration::from_secs(2)).await;
    let n = c.sips().len();
    assert!((19..=21).contains(&n), "{n} SIPs in 2 s");
    // Motion.
    c.send(Command::Enable(true)).await;
    c.send(Command::Vel(400)).await;
    c.pump(Duration::from_millis(1500)).await;
    let moving = c.last_sip().unwrap();
    assert!(
        moving.left_vel_raw > 300 && moving.right_vel_raw > 300,
        "{moving:?}"
    );
    // Silence for 3 s: the watchdog stops the robot.
    c.pump(Duration::from_secs(3)).await;
    let held = c.last_sip().unwrap();
    assert_eq!((held.left_vel_raw, held.right_vel_raw), (0, 0));
    // A PULSE revives it toward the commanded 400 mm/s.
    c.send(Command::Pulse).await;
    c.pump(Duration::from_millis(1800)).await;
    let revived = c.last_sip().unwrap();
    assert!(revived.left_vel_raw > 300, "{revived:?}");
    c.send(Command::Close).await;
    c.pump(Duration::from_millis(300)).await;
    assert!(c.eof);
    stop.cancel();
}

/// The robots of a factory, by true position.
fn positions(sim: &p3d_sim::Simulator) -> Vec<(f64, f64)> {
    sim.with_core(|c| {
        c.robots()
            .into_iter()
            .filter_map(|i| c.robot(i))
            .map(|r| (r.true_pose.translation.x, r.true_pose.translation.y))
            .collect()
    })
}

#[tokio::test(start_paused = true)]
async fn factory_robots_spawn_in_free_space_inside_the_walls_and_reuse_places() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let sim = p3d_sim::Simulator::start(SimConfig::default(), world());
    let _accept = p3d_sim::server::spawn_listeners(&sim, Listeners::Factory(l));
    // One at a time: each new robot takes the start again, since the last one left.
    for round in 0..8 {
        let mut c = Client::new(TcpStream::connect(addr).await.unwrap());
        c.handshake().await;
        assert_eq!(positions(&sim), vec![(0.0, 0.0)], "round {round}");
        c.send(Command::Close).await;
        c.pump(Duration::from_millis(300)).await;
    }
    // Twelve at once in the 10 m box: inside, clear of the walls and of each other.
    let mut clients = Vec::new();
    for _ in 0..12 {
        let mut c = Client::new(TcpStream::connect(addr).await.unwrap());
        c.handshake().await;
        clients.push(c);
    }
    let ps = positions(&sim);
    assert_eq!(ps.len(), 12);
    let w = world();
    for (i, &(x, y)) in ps.iter().enumerate() {
        assert!(
            x.abs() < 4700.0 && y.abs() < 4700.0,
            "robot {i} at ({x}, {y})"
        );
        assert!(
            w.nearest_surface(nalgebra::Point2::new(x, y), 300.0)
                .is_none(),
            "robot {i} at ({x}, {y}) touches a wall"
        );
        for &(u, v) in &ps[i + 1..] {
            assert!((x - u).hypot(y - v) >= 600.0, "({x}, {y}) and ({u}, {v})");
        }
    }
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn sim_ctrl_loads_only_allowed_maps_and_the_others_keep_running() {
    let dir = std::env::temp_dir().join(format!("p3d-tcp-maps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let room = dir.join("room.map");
    std::fs::write(
        &room,
        "2D-Map\nCairn: RobotHome 1000 1000 0 \"\" ICON \"h\"\nLINES\n0 0 3000 0\n",
    )
    .unwrap();
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let cfg = SimConfig {
        map_dirs: vec![dir.clone()],
        ..SimConfig::default()
    };
    let sim = p3d_sim::Simulator::start(cfg, world());
    let _accept = p3d_sim::server::spawn_listeners(&sim, Listeners::Factory(l));
    let mut other = Client::new(TcpStream::connect(addr).await.unwrap());
    other.handshake().await;
    let mut asker = Client::new(TcpStream::connect(addr).await.unwrap());
    asker.handshake().await;
    let changed = |loaded: i8| move |p: &p3d_protocol::ServerPacket| matches!(p, p3d_protocol::ServerPacket::SimMapChanged(m) if m.loaded == loaded);
    for refused in ["/etc/passwd", "/dev/zero", "relative/../../x.map"] {
        asker
            .send(Command::SimCtrl(p3d_protocol::SimCtrl::LoadMap {
                path: refused.into(),
            }))
            .await;
        assert!(
            asker.wait_for(Duration::from_secs(2), changed(0)).await,
            "{refused}"
        );
    }
    assert_eq!(
        sim.with_core(|c| c.world().segments().len()),
        world().segments().len()
    );
    asker
        .send(Command::SimCtrl(p3d_protocol::SimCtrl::LoadMap {
            path: room.to_str().unwrap().into(),
        }))
        .await;
    assert!(asker.wait_for(Duration::from_secs(2), changed(1)).await);
    assert_eq!(sim.with_core(|c| c.world().segments().len()), 1);
    other.packets.clear();
    assert!(
        other
            .wait_for(Duration::from_secs(1), |p| p.id() == 0x32)
            .await
    );
    assert!(!other.eof);
    sim.shutdown().await;
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(start_paused = true)]
async fn a_silent_connection_does_not_hold_a_robot_port() {
    let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let stop = start(Listeners::Robots(vec![l])).await;
    // Connects and says nothing (a port scanner, a stuck client).
    let mut silent = Client::new(TcpStream::connect(addr).await.unwrap());
    silent.pump(Duration::from_millis(100)).await;
    // A real client right after it gets the robot at once, not 10 s later.
    let mut c = Client::new(TcpStream::connect(addr).await.unwrap());
    c.handshake().await;
    assert!(
        c.wait_for(Duration::from_secs(1), |p| p.id() == 0x32).await,
        "the robot is served"
    );
    silent.pump(Duration::from_millis(300)).await;
    assert!(silent.eof, "the silent connection is closed");
    // A client that has completed the handshake is not displaced.
    let mut late = Client::new(TcpStream::connect(addr).await.unwrap());
    late.pump(Duration::from_millis(300)).await;
    assert!(late.eof, "a busy robot closes a new client");
    assert!(c.wait_for(Duration::from_secs(1), |p| p.id() == 0x32).await);
    stop.cancel();
}
