//! The async controller loop against the in-process simulator under paused time: it
//! enables the motors of a robot that starts with them off, drives, and when its stop
//! future fires stops the wheels and disables the motors; when the link goes it ends at once.

use std::time::Duration;

use p3d::client::{ClientConfig, Robot};
use p3d::controller::{task, Controller, EndReason, Params};
use p3d::transport::FnConnector;
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};

async fn setup(kind: SessionKind) -> (Simulator, usize, Robot) {
    let world = World::from_map(&MapFile::parse(bundled("world1").unwrap()).unwrap());
    let sim = Simulator::start(
        SimConfig {
            keep_trajectory: true,
            ..SimConfig::default()
        },
        world,
    );
    let index = sim.add_robot(kind);
    let link = sim.clone();
    let connector = FnConnector::new("sim", None, move || {
        let s = link.clone();
        async move { Ok(s.connect_in_process(Some(index))) }
    });
    let robot = Robot::connect_with(connector, ClientConfig::default(), None)
        .await
        .unwrap();
    (sim, index, robot)
}

#[tokio::test(start_paused = true)]
async fn enables_drives_then_stops_and_disables() {
    let (sim, index, robot) = setup(SessionKind::Firmware).await;
    assert!(
        !robot.snapshot().motors_enabled,
        "a firmware robot starts with motors off"
    );
    let mut c = Controller::from_params(&Params::fixed());
    let mut enabled_seen = false;
    let stats = task::run(
        &robot,
        &mut c,
        None,
        &mut |st| enabled_seen |= st.motors_enabled,
        tokio::time::sleep(Duration::from_secs(10)),
    )
    .await
    .unwrap();
    assert_eq!(stats.ended, EndReason::Stopped);
    assert!(stats.stopped_cleanly && enabled_seen);
    assert!((95..=101).contains(&stats.cycles), "{}", stats.cycles);
    assert_eq!(stats.skipped_sips, 0);
    assert!(
        stats.won.get("follow").copied().unwrap_or(0) > 50,
        "{:?}",
        stats.won
    );
    // Let the last commands arrive, then look at the simulated robot.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (moved, motors, still) = sim.with_core(|core| {
        let t = core.trajectory(index);
        let (a, b) = (t.first().unwrap(), t.last().unwrap());
        let r = core.robot(index).unwrap();
        let (v, w) = r.drive.velocities();
        (
            (b.x_mm - a.x_mm).hypot(b.y_mm - a.y_mm),
            r.drive.motors_enabled(),
            v.abs() < 1.0 && w.abs() < 1.0,
        )
    });
    assert!(moved > 1000.0, "{moved}");
    assert!(!motors && still);
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn a_lost_link_ends_the_loop() {
    let (sim, _, robot) = setup(SessionKind::MobileSim).await;
    let mut c = Controller::from_params(&Params::fixed());
    let killer = sim.clone();
    tokio::spawn(async move {
        tokio::time::sleep(Duration::from_secs(5)).await;
        killer.shutdown().await;
    });
    let stats = task::run(&robot, &mut c, None, &mut |_| {}, std::future::pending())
        .await
        .unwrap();
    assert!(
        matches!(stats.ended, EndReason::LinkLost(_)),
        "{:?}",
        stats.ended
    );
    assert!(!stats.stopped_cleanly, "nothing to send the stop to");
    assert!(stats.cycles > 40, "{}", stats.cycles);
}

/// Drives forward, then panics after a few cycles (a bug in a behaviour).
#[derive(Debug)]
struct Faulty {
    cycles: i32,
}

impl p3d::controller::Behaviour for Faulty {
    fn name(&self) -> &'static str {
        "faulty"
    }

    fn fire(
        &mut self,
        _: &p3d::controller::Perception,
        _: &p3d::controller::Desired,
        _: f64,
    ) -> p3d::controller::Desired {
        self.cycles += 1;
        assert!(self.cycles < 20, "a behaviour bug");
        let mut d = p3d::controller::Desired::new();
        d.set(p3d::controller::ChannelKind::Vel, 300.0, 1.0);
        d
    }
}

fn driving(sim: &Simulator, index: usize) -> (bool, f64) {
    sim.with_core(|core| {
        let r = core.robot(index).unwrap();
        (r.drive.motors_enabled(), r.drive.velocities().0)
    })
}

#[tokio::test(start_paused = true)]
async fn a_panicking_behaviour_stops_the_robot_and_disables_the_motors() {
    let (sim, index, robot) = setup(SessionKind::MobileSim).await;
    let mut c = Controller::new([0.0; 6]);
    c.add(50, Box::new(Faulty { cycles: 0 }));
    let stats = task::run(&robot, &mut c, None, &mut |_| {}, std::future::pending())
        .await
        .unwrap();
    match &stats.ended {
        EndReason::Panicked(why) => assert!(why.contains("a behaviour bug"), "{why}"),
        other => panic!("{other:?}"),
    }
    assert!(stats.stopped_cleanly && stats.cycles >= 19, "{stats:?}");
    tokio::time::sleep(Duration::from_millis(500)).await;
    let (motors, v) = driving(&sim, index);
    assert!(!motors && v.abs() < 1.0, "motors {motors}, v {v}");
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn dropping_the_controller_loop_stops_the_robot() {
    let (sim, index, robot) = setup(SessionKind::MobileSim).await;
    let mut c = Controller::new([0.0; 6]);
    c.add(50, Box::new(Faulty { cycles: -1000 }));
    // The loop is abandoned mid-run (its caller went away): the robot must not keep driving.
    let _ = tokio::time::timeout(
        Duration::from_secs(3),
        task::run(&robot, &mut c, None, &mut |_| {}, std::future::pending()),
    )
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let (motors, v) = driving(&sim, index);
    assert!(!motors && v.abs() < 1.0, "motors {motors}, v {v}");
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn the_controller_waits_through_a_reconnect_and_resumes() {
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::sync::Arc;
    let world = World::from_map(&MapFile::parse(bundled("world1").unwrap()).unwrap());
    let sim = Simulator::start(SimConfig::default(), world);
    let index = sim.add_robot(SessionKind::MobileSim);
    // The first link is cut 5 s in (a cable pulled); later ones stay up.
    let links = Arc::new(AtomicU32::new(0));
    let (s, n) = (sim.clone(), links.clone());
    let connector = FnConnector::new("sim behind a flaky cable", None, move || {
        let (s, n) = (s.clone(), n.clone());
        async move {
            let robot_side = s.connect_in_process(Some(index));
            let (client, mut ours) = tokio::io::duplex(4096);
            let first = n.fetch_add(1, Ordering::SeqCst) == 0;
            tokio::spawn(async move {
                let mut robot_side = robot_side;
                let copy = tokio::io::copy_bidirectional(&mut ours, &mut robot_side);
                if first {
                    let _ = tokio::time::timeout(Duration::from_secs(5), copy).await;
                } else {
                    let _ = copy.await;
                }
            });
            Ok(client)
        }
    });
    let cfg = ClientConfig {
        reconnect: Some(p3d::client::config::ReconnectPolicy::default()),
        link_timeout: Duration::from_secs(2),
        ..ClientConfig::default()
    };
    let robot = Robot::connect_with(connector, cfg, None).await.unwrap();
    let mut c = Controller::from_params(&Params::fixed());
    let mut seen_after = 0u32;
    let l = links.clone();
    let stats = task::run(
        &robot,
        &mut c,
        None,
        &mut |st| {
            if l.load(Ordering::SeqCst) >= 2 && st.motors_enabled {
                seen_after += 1;
            }
        },
        tokio::time::sleep(Duration::from_secs(40)),
    )
    .await
    .unwrap();
    assert_eq!(
        stats.ended,
        EndReason::Stopped,
        "it waited instead of ending"
    );
    assert!(links.load(Ordering::SeqCst) >= 2, "the client reconnected");
    assert!(seen_after > 100, "cycles after the reconnect: {seen_after}");
    assert!(stats.stopped_cleanly);
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
}
