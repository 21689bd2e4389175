//! The client against a scripted fake robot over in-memory links (paused time) and TCP
//! loopback: connect, drive, read sonar, disconnect; reconnects; bad links; odometry.

mod client_support;

use std::time::Duration;

use client_support::{connect_fake, model, serve, FakeConfig};
use p3d::client::{ClientConfig, ConnectError, HandshakeError, Robot, RobotEvent};
use p3d_protocol::Command;

async fn wait_sips(robot: &Robot, n: u64) {
    let mut rx = robot.state();
    let _ = tokio::time::timeout(Duration::from_secs(60), rx.wait_for(|s| s.link.sips >= n)).await;
}

#[tokio::test(start_paused = true)]
async fn connect_drive_read_sonar_disconnect() {
    let m = model();
    let robot = connect_fake(FakeConfig::default(), &m).await.unwrap();
    assert!(robot.info().simulator);
    assert_eq!(robot.info().robot.name, "MobileSim");
    robot.enable_motors().await.unwrap();
    robot.set_vel(300.0).await.unwrap();
    wait_sips(&robot, 21).await;
    let s = robot.snapshot();
    // 300 mm/s for about 2 s.
    assert!(s.pose.x_mm > 450.0 && s.pose.x_mm < 650.0, "{:?}", s.pose);
    assert_eq!(s.sonar_range(0), Some(1000.0));
    assert_eq!(s.sonar_range(15), Some(2500.0));
    assert!(s.link.connected && !s.link.stale);
    assert!((s.link.sip_rate_hz - 10.0).abs() < 0.5);
    // The closest reading ahead: transducer 3 or 4 at 1300/1400 mm from their mounts.
    let c = s.polar(-90.0, 90.0);
    assert!(c.angle_deg.is_some() && c.range_mm < 1500.0, "{c:?}");
    robot.disconnect().await.unwrap();
    let g = m.lock().unwrap();
    let cmds = &g.commands[0];
    let tail: Vec<&Command> = cmds.iter().rev().take(4).collect();
    assert_eq!(
        tail,
        vec![
            &Command::Close,
            &Command::Enable(false),
            &Command::RVel(0),
            &Command::Vel(0)
        ]
    );
    assert!(!g.open);
    // Keep-alive while driving: VEL re-sent about every 500 ms, no PULSE needed.
    let vels = cmds.iter().filter(|c| **c == Command::Vel(300)).count();
    assert!((4..=6).contains(&vels), "{vels}");
}

#[tokio::test(start_paused = true)]
async fn thousand_connect_disconnect_cycles() {
    let m = model();
    for i in 0..1000 {
        let robot = connect_fake(FakeConfig::default(), &m)
            .await
            .unwrap_or_else(|e| panic!("cycle {i}: {e}"));
        wait_sips(&robot, 1).await;
        robot
            .disconnect()
            .await
            .unwrap_or_else(|e| panic!("cycle {i}: {e}"));
    }
    let g = m.lock().unwrap();
    assert_eq!(g.connections, 1000);
    assert_eq!(g.closes, 1000);
    // Every connect took exactly SYNC0, SYNC1, SYNC2: no retry.
    assert!(g
        .commands
        .iter()
        .all(|c| c.iter().take(3).cloned().collect::<Vec<_>>()
            == vec![Command::Pulse, Command::Sync1, Command::Sync2]));
}

#[tokio::test(start_paused = true)]
async fn killed_client_then_new_connect_succeeds_first_try() {
    let m = model();
    let cfg = FakeConfig {
        stay_open: true,
        ..FakeConfig::default()
    };
    let robot = connect_fake(cfg.clone(), &m).await.unwrap();
    wait_sips(&robot, 3).await;
    robot.kill();
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert!(m.lock().unwrap().open, "no CLOSE: the robot is left open");
    let robot = connect_fake(cfg, &m).await.unwrap();
    // The SIPs of the open robot were met with CLOSE, then the handshake went through in
    // the same connect call.
    let cmds = m.lock().unwrap().commands[1].clone();
    assert_eq!(cmds[0], Command::Pulse);
    assert!(cmds.contains(&Command::Close));
    assert!(robot.info().tries <= 5, "{}", robot.info().tries);
    robot.disconnect().await.unwrap();
}

#[tokio::test(start_paused = true)]
async fn never_answering_server_fails_within_aria_limits() {
    let m = model();
    let cfg = FakeConfig {
        answer: false,
        ..FakeConfig::default()
    };
    let t0 = tokio::time::Instant::now();
    let err = connect_fake(cfg, &m).await.unwrap_err();
    let took = t0.elapsed();
    assert!(
        took >= Duration::from_millis(6400) && took <= Duration::from_millis(6500),
        "{took:?}"
    );
    let ConnectError::Handshake {
        source: HandshakeError::NoResponse { attempts },
        ..
    } = &err
    else {
        panic!("{err}")
    };
    assert_eq!(attempts[0].syncs, 6);
    let msg = err.to_string();
    assert!(msg.contains("fake robot: no robot answered"), "{msg}");
    assert!(
        msg.contains("SYNC 6 times") && msg.contains("OPEN twice"),
        "{msg}"
    );
    let sent = m.lock().unwrap().commands[0].clone();
    let opens = sent.iter().filter(|c| **c == Command::Open).count();
    assert_eq!(opens, 2);
}

#[tokio::test(start_paused = true)]
async fn garbage_and_corrupt_checksums_are_survived_and_counted() {
    let m = model();
    let cfg = FakeConfig {
        garbage: 7,
        corrupt_every: 3,
        ..FakeConfig::default()
    };
    let robot = connect_fake(cfg, &m).await.unwrap();
    robot.set_vel(200.0).await.unwrap();
    wait_sips(&robot, 40).await;
    let s = robot.snapshot();
    assert!(s.link.bad_checksums >= 15, "{:?}", s.link);
    assert!(s.link.resyncs >= 40, "{:?}", s.link);
    assert!(s.link.bytes_skipped >= 40 * 7);
    assert!(s.pose.x_mm > 500.0, "state keeps updating: {:?}", s.pose);
    robot.disconnect().await.unwrap();
}

#[tokio::test(start_paused = true)]
async fn odometry_above_one_metre_per_second_through_the_wrap() {
    let m = model();
    // Start just below the 15-bit wrap (0x7FFF × 0.485 mm ≈ 15.9 m).
    m.lock().unwrap().x_mm = 15_700.0;
    let cfg = FakeConfig {
        forced_speed: Some(1800.0),
        ..FakeConfig::default()
    };
    let robot = connect_fake(cfg, &m).await.unwrap();
    let mut rx = robot.state();
    rx.wait_for(|s| s.link.sips >= 2).await.unwrap();
    let x0 = rx.borrow().pose.x_mm;
    let sips0 = rx.borrow().link.sips;
    rx.wait_for(|s| s.link.sips >= sips0 + 30).await.unwrap();
    let dx = rx.borrow().pose.x_mm - x0;
    // 30 SIPs at 180 mm each, across the wrap: within a unit per SIP of truncation.
    assert!((dx - 30.0 * 180.0).abs() < 30.0, "{dx}");
    robot.disconnect().await.unwrap();
}

#[tokio::test(start_paused = true)]
async fn reconnect_resumes_after_link_loss() {
    let m = model();
    let cfg = ClientConfig {
        reconnect: Some(p3d::client::config::ReconnectPolicy::default()),
        ..ClientConfig::default()
    };
    let fake = FakeConfig::default();
    let m2 = m.clone();
    let mut n = 0;
    // The first link dies after 1 s; later ones work.
    let connector = p3d::transport::FnConnector::new("flaky robot", None, move || {
        n += 1;
        let (client, server) = tokio::io::duplex(4096);
        let (f, mm, first) = (fake.clone(), m2.clone(), n == 1);
        tokio::spawn(async move {
            if first {
                let _ = tokio::time::timeout(Duration::from_secs(1), serve(server, f, mm)).await;
            } else {
                serve(server, f, mm).await;
            }
        });
        std::future::ready(Ok(client))
    });
    let mut robot = Robot::connect_with(connector, cfg, None).await.unwrap();
    let mut events = robot.take_events().unwrap();
    robot.set_vel(100.0).await.unwrap();
    let mut seen = Vec::new();
    while let Ok(Some(e)) = tokio::time::timeout(Duration::from_secs(30), events.recv()).await {
        let restored = matches!(e, RobotEvent::LinkRestored { .. });
        seen.push(e);
        if restored {
            break;
        }
    }
    assert!(
        seen.iter()
            .any(|e| matches!(e, RobotEvent::LinkLost { .. })),
        "{seen:?}"
    );
    assert!(
        seen.iter()
            .any(|e| matches!(e, RobotEvent::LinkRestored { reconnects: 1 })),
        "{seen:?}"
    );
    wait_sips(&robot, 5).await;
    let s = robot.snapshot();
    assert!(s.link.connected && !s.link.stale && s.link.reconnects == 1);
    // The setpoint was restored on the new link.
    assert!(m
        .lock()
        .unwrap()
        .commands
        .last()
        .unwrap()
        .contains(&Command::Vel(100)));
    robot.disconnect().await.unwrap();
}

#[tokio::test]
async fn tcp_loopback_connect_drive_disconnect() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let m = model();
    let m2 = m.clone();
    let server = tokio::spawn(async move {
        let (s, _) = listener.accept().await.unwrap();
        serve(s, FakeConfig::default(), m2).await;
    });
    let target: p3d::transport::Target = format!("127.0.0.1:{}", addr.port()).parse().unwrap();
    let robot = Robot::connect(&target, 9600, ClientConfig::default(), None)
        .await
        .unwrap();
    robot.set_vel(100.0).await.unwrap();
    wait_sips(&robot, 5).await;
    assert_eq!(robot.snapshot().sonar_range(4), Some(1400.0));
    robot.disconnect().await.unwrap();
    // The fake robot ends its session on CLOSE.
    server.await.unwrap();
    let g = m.lock().unwrap();
    assert!(g.commands[0].contains(&Command::Vel(100)));
    assert_eq!(g.commands[0].last(), Some(&Command::Close));
}
