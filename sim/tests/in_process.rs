//! The simulator in-process under paused tokio time: deterministic and fast.

mod support;

use std::time::Duration;

use p3d_protocol::odometry::Odometry;
use p3d_protocol::params::RobotParams;
use p3d_protocol::Command;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};
use support::Client;

fn world(name: &str) -> World {
    World::from_map(&MapFile::parse(bundled(name).unwrap()).unwrap())
}

async fn drive_run(seed: u64) -> (Vec<(u16, u16, i16)>, Vec<u16>) {
    let sim = Simulator::start(
        SimConfig {
            seed,
            keep_trajectory: true,
            ..SimConfig::default()
        },
        world("box10m"),
    );
    let mut c = Client::new(sim.connect_in_process(None));
    c.handshake().await;
    c.send(Command::Enable(true)).await;
    c.send(Command::Vel(300)).await;
    for _ in 0..20 {
        c.pump(Duration::from_millis(500)).await;
        c.send(Command::Pulse).await;
    }
    let poses = c
        .sips()
        .iter()
        .map(|s| (s.x_raw, s.y_raw, s.th_raw))
        .collect();
    let sonar = c
        .sips()
        .iter()
        .flat_map(|s| s.sonar.iter().map(|r| r.range_raw))
        .collect();
    sim.shutdown().await;
    (poses, sonar)
}

#[tokio::test(start_paused = true)]
async fn drives_toward_the_block_and_stalls() {
    let sim = Simulator::start(
        SimConfig {
            keep_trajectory: true,
            odometry_error: p3d_sim::odometry_error::OdometryErrorMode::None,
            ..SimConfig::default()
        },
        world("box10m"),
    );
    let mut c = Client::new(sim.connect_in_process(None));
    c.handshake().await;
    c.send(Command::Enable(true)).await;
    c.send(Command::Vel(400)).await;
    for _ in 0..16 {
        c.pump(Duration::from_millis(500)).await;
        c.send(Command::Vel(400)).await;
    }
    let sips = c.sips();
    assert!(sips.len() >= 75, "{}", sips.len());
    let mut odo = Odometry::new(RobotParams::p3dx().conversions());
    for s in &sips {
        odo.on_sip(s.x_raw, s.y_raw, s.th_raw);
    }
    // The block's face is at x = 2000 mm; the robot's front is 210 mm ahead of its centre.
    let x = odo.pose().x_mm;
    assert!((1700.0..1792.0).contains(&x), "{x}");
    let last = c.last_sip().unwrap();
    assert!(last.left_stalled() && last.right_stalled());
    assert_ne!(last.front_bumpers(), 0);
    // The front sonar see the block closing in, and only ~5 readings come per SIP.
    let per_sip: Vec<usize> = sips.iter().map(|s| s.sonar.len()).collect();
    assert!(
        per_sip.iter().skip(2).all(|n| (4..=6).contains(n)),
        "{per_sip:?}"
    );
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn same_seed_gives_the_same_session() {
    let a = drive_run(11).await;
    let b = drive_run(11).await;
    assert_eq!(a, b);
    let c = drive_run(12).await;
    assert_ne!(a.1, c.1, "a different seed changes the sonar noise");
}

#[tokio::test(start_paused = true)]
async fn ten_simulated_minutes_take_little_real_time() {
    let sim = Simulator::start(SimConfig::default(), world("world1"));
    let mut c = Client::new(sim.connect_in_process(None));
    c.handshake().await;
    let started = std::time::Instant::now();
    for _ in 0..1200 {
        c.pump(Duration::from_millis(500)).await;
        c.send(Command::Pulse).await;
        c.packets.clear();
    }
    let sim_time = sim.with_core(|core| core.time());
    assert!(sim_time >= 600.0, "{sim_time}");
    // Not a timing assertion: just record how fast paused time ran.
    eprintln!(
        "600 simulated seconds in {:.2} s of wall time",
        started.elapsed().as_secs_f64()
    );
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn a_client_that_stops_reading_is_dropped_and_its_robot_freed() {
    // A client that completes the handshake and then never reads: its pipe (4 KiB here, a
    // TCP socket's buffers on a network) fills, the SIPs pile up in the simulator, and at
    // 256 KiB the session drops it, even though the task serving it is stuck in a write
    // nobody will take. Its robot is free for the next client.
    let sim = Simulator::start(SimConfig::mobilesim(), world("box10m"));
    let robot = sim.add_robot(p3d_sim::session::SessionKind::MobileSim);
    let (client, server) = tokio::io::duplex(4096);
    let serving = sim.clone();
    let served = tokio::spawn(async move { serving.serve(server, Some(robot)).await });
    let mut stuck = Client::new(client);
    stuck.handshake().await;
    stuck.send(Command::Enable(true)).await;
    // Ten SIPs a second of about a hundred bytes: 256 KiB in well under an hour.
    let t0 = tokio::time::Instant::now();
    let done = tokio::time::timeout(Duration::from_secs(3 * 3600), served).await;
    assert!(
        matches!(done, Ok(Ok(Ok(())))),
        "the client that stopped reading is still served: {done:?}"
    );
    // Dropped for what piled up, not for anything sooner.
    let after = t0.elapsed();
    eprintln!("dropped after {after:?}");
    assert!(after > Duration::from_secs(120), "dropped after {after:?}");
    let mut next = Client::new(sim.connect_in_process(Some(robot)));
    next.handshake().await;
    assert!(
        next.wait_for(Duration::from_secs(1), |p| p.id() == 0x32)
            .await,
        "the robot is served again"
    );
    drop(stuck);
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn with_mobilesims_timing_a_client_is_answered_and_sent_sips() {
    // MobileSim's timing reads the clients' commands inside the step: their replies are that
    // step's output, and the client's task must be woken for them as for its SIPs.
    let sim = Simulator::start(SimConfig::mobilesim(), world("box10m"));
    let mut c = Client::new(sim.connect_in_process(None));
    c.handshake().await;
    c.pump(Duration::from_secs(1)).await;
    let sips = c.sips().len();
    assert!((9..=11).contains(&sips), "{sips} SIPs in a second");
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn with_mobilesims_timing_a_flooding_client_is_dropped_though_it_then_only_reads() {
    // MobileSim's timing reads the flood inside the step: the close it decides there is that
    // step's news for the client's task, as a reply would be, though no output comes with it.
    let sim = Simulator::start(SimConfig::mobilesim(), world("box10m"));
    let mut c = Client::new(sim.connect_in_process(None));
    c.handshake().await;
    c.send_raw(&support::pulse_flood(5000)).await;
    c.pump(Duration::from_secs(2)).await;
    assert!(c.eof, "the flooding client is still connected");
    sim.shutdown().await;
}
