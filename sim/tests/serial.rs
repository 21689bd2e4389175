//! Serial mode over a pseudo-terminal: a client opens the link like a serial port.

mod support;

use std::time::Duration;

use p3d_protocol::Command;
use p3d_sim::serial::SerialRobot;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};
use support::Client;
use tokio_serial::SerialPortBuilderExt;

fn world() -> World {
    World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap())
}

fn link(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("p3d-sim-{name}-{}", std::process::id()))
}

fn open(path: &std::path::Path, baud: u32) -> tokio_serial::SerialStream {
    tokio_serial::new(path.to_string_lossy(), baud)
        .open_native_async()
        .expect("open the pty link")
}

#[tokio::test]
async fn firmware_on_a_pty_stays_open_for_the_next_client() {
    let sim = Simulator::start(
        SimConfig {
            speed: 4.0,
            ..SimConfig::default()
        },
        world(),
    );
    let path = link("open");
    let robot = SerialRobot::open(&sim, &path, 9600).unwrap();
    assert!(
        robot.device().starts_with("/dev/pts/"),
        "{}",
        robot.device()
    );
    tokio::spawn(robot.run(sim.clone()));

    let mut c = Client::new(open(&path, 9600));
    c.handshake().await;
    assert!(c.wait_for(Duration::from_secs(2), |p| p.id() == 0x32).await);
    let s = c.last_sip().unwrap();
    assert!(
        !s.motors_enabled(),
        "real firmware starts with the motors off"
    );
    // The client vanishes without CLOSE.
    drop(c);
    tokio::time::sleep(Duration::from_millis(300)).await;
    let mut c = Client::new(open(&path, 9600));
    // SIPs arrive before any handshake: the robot was left open.
    assert!(c.wait_for(Duration::from_secs(2), |p| p.id() == 0x32).await);
    c.send(Command::Close).await;
    c.pump(Duration::from_millis(300)).await;
    c.packets.clear();
    c.pump(Duration::from_millis(300)).await;
    assert!(c.sips().is_empty(), "CLOSE stops the SIPs");
    c.handshake().await;
    assert!(c.wait_for(Duration::from_secs(2), |p| p.id() == 0x32).await);
    sim.shutdown().await;
    assert!(!path.exists(), "the link is removed at shutdown");
}

#[tokio::test]
async fn wrong_baud_is_noise_until_the_rates_match() {
    let sim = Simulator::start(
        SimConfig {
            speed: 4.0,
            ..SimConfig::default()
        },
        world(),
    );
    let path = link("baud");
    let robot = SerialRobot::open(&sim, &path, 38400).unwrap();
    tokio::spawn(robot.run(sim.clone()));
    let mut c = Client::new(open(&path, 9600));
    c.send(Command::Pulse).await;
    c.pump(Duration::from_millis(400)).await;
    assert!(
        c.packets.is_empty(),
        "at 9600 against 38400 nothing decodes"
    );
    drop(c);
    let mut c = Client::new(open(&path, 38400));
    c.handshake().await;
    assert!(c.wait_for(Duration::from_secs(2), |p| p.id() == 0x32).await);
    // HOSTBAUD 4 (115200): the robot switches; the client follows.
    c.send(Command::HostBaud(4)).await;
    c.pump(Duration::from_millis(200)).await;
    tokio_serial::SerialPort::set_baud_rate(&mut c.stream, 115_200).unwrap();
    c.packets.clear();
    c.send(Command::Pulse).await;
    assert!(c.wait_for(Duration::from_secs(2), |p| p.id() == 0x32).await);
    sim.shutdown().await;
}
