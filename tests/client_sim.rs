//! The client against the bundled simulator (p3d-sim), in real time: over TCP loopback
//! (port 0) and over a pty serial link with the robot at 38400 baud while the client starts
//! at 9600; drive, read sonar, disconnect; a killed client, then a new connect.

use std::time::Duration;

use p3d::client::{ClientConfig, Robot};
use p3d::transport::Target;
use p3d_sim::serial::SerialRobot;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{Listeners, SimConfig, Simulator};

fn world() -> World {
    World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap())
}

async fn sips(robot: &Robot, n: u64) {
    let mut rx = robot.state();
    let base = rx.borrow().link.sips;
    tokio::time::timeout(
        Duration::from_secs(20),
        rx.wait_for(|s| s.link.sips >= base + n),
    )
    .await
    .expect("SIPs stopped")
    .unwrap();
}

#[tokio::test]
async fn tcp_loopback_connect_drive_read_sonar_disconnect() {
    let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let port = l.local_addr().unwrap().port();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(p3d_sim::run(
        Listeners::Robots(vec![l]),
        SimConfig::default(),
        world(),
        async {
            let _ = stop_rx.await;
        },
    ));
    let target: Target = format!("127.0.0.1:{port}").parse().unwrap();
    for round in 0..2 {
        let robot = Robot::connect(&target, 9600, ClientConfig::default(), None)
            .await
            .unwrap_or_else(|e| panic!("round {round}: {e}"));
        assert!(robot.info().simulator);
        assert!(robot.info().config.is_some());
        robot.enable_motors().await.unwrap();
        robot.set_vel(300.0).await.unwrap();
        sips(&robot, 20).await;
        let s = robot.snapshot();
        assert!(s.motors_enabled);
        assert!(s.vel_mm_s > 100.0, "{}", s.vel_mm_s);
        assert!(s.pose.x_mm > 100.0, "{:?}", s.pose);
        // The box10m block is 2 m ahead: the front sonar see it.
        let front = s.polar(-30.0, 30.0);
        assert!(
            front.angle_deg.is_some() && front.range_mm < 2500.0,
            "{front:?}"
        );
        assert_eq!(
            s.bumpers.front_segments, 5,
            "the simulator reports its bump ring in CONFIG"
        );
        robot.disconnect().await.unwrap();
    }
    let _ = stop_tx.send(());
    let _ = server.await;
}

#[tokio::test]
async fn pty_serial_sweep_finds_38400_and_killed_client_reconnects_first_try() {
    let sim = Simulator::start(SimConfig::default(), world());
    let path = std::env::temp_dir().join(format!("p3d-client-sim-{}", std::process::id()));
    let serial = SerialRobot::open(&sim, &path, 38400).unwrap();
    tokio::spawn(serial.run(sim.clone()));
    let target = Target::Serial { path: path.clone() };

    let robot = Robot::connect(&target, 9600, ClientConfig::default(), None)
        .await
        .unwrap();
    assert_eq!(robot.info().baud, Some(38400));
    robot.enable_motors().await.unwrap();
    robot.set_rot_vel(20.0).await.unwrap();
    sips(&robot, 10).await;
    assert!(robot.snapshot().rot_vel_deg_s > 5.0);
    // Killed without CLOSE: the firmware-flavoured robot stays open and keeps sending SIPs.
    robot.kill();

    let robot = Robot::connect(&target, 38400, ClientConfig::default(), None)
        .await
        .expect("the next connect succeeds on its first try");
    sips(&robot, 5).await;
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
    let _ = std::fs::remove_file(&path);
}

/// 1000 connect / disconnect cycles against the bundled simulator (in-process, paused time):
/// every one connects on the first attempt and closes cleanly, and the simulator ends each
/// session (no robot left open).
#[tokio::test(start_paused = true)]
async fn a_thousand_connect_disconnect_cycles_against_the_simulator() {
    use p3d_sim::session::SessionKind;
    let sim = Simulator::start(SimConfig::default(), world());
    let idx = sim.add_robot(SessionKind::MobileSim);
    for cycle in 0..1000 {
        let s = sim.clone();
        let connector = p3d::transport::FnConnector::new("in-process simulator", None, move || {
            let link = s.connect_in_process(Some(idx));
            async move { Ok(link) }
        });
        let robot = Robot::connect_with(connector, ClientConfig::default(), None)
            .await
            .unwrap_or_else(|e| panic!("cycle {cycle}: {e}"));
        assert!(robot.info().simulator, "cycle {cycle}");
        robot
            .disconnect()
            .await
            .unwrap_or_else(|e| panic!("cycle {cycle}: {e}"));
        // Let the simulator notice the CLOSE before the next client.
        tokio::time::sleep(Duration::from_millis(20)).await;
        assert!(
            !sim.with_core(|c| c.sending(idx)),
            "cycle {cycle}: robot left open"
        );
    }
    sim.shutdown().await;
}
