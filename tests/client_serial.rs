//! The client over a pseudo-terminal pair, the fake robot on the master side: the real
//! serial open path, baud changes and the baud sweep, without hardware.

#![cfg(unix)]

mod client_support;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use client_support::{model, serve, wait_closes, FakeConfig, Shared};
use p3d::client::config::HandshakeTiming;
use p3d::client::{ClientConfig, Robot};
use p3d::transport::{open_serial, FnConnector};
use p3d_protocol::Command;
use tokio_serial::{SerialPort, SerialStream};

/// A pty whose slave path the client opens itself; the fake robot serves the master as
/// soon as the client has the slave open.
fn pty_connector(
    cfg: FakeConfig,
    m: Shared,
    baud: u32,
) -> FnConnector<impl FnMut() -> std::future::Ready<std::io::Result<SerialStream>> + Send + 'static>
{
    let (master, slave) = SerialStream::pair().expect("pty pair");
    let path = PathBuf::from(slave.name().expect("slave name"));
    drop(slave);
    let master = Arc::new(Mutex::new(Some(master)));
    FnConnector::new(path.display().to_string(), Some(baud), move || {
        let r = open_serial(&path, baud);
        if let (Ok(_), Some(master)) = (&r, master.lock().unwrap().take()) {
            tokio::spawn(serve(master, cfg.clone(), m.clone()));
        }
        std::future::ready(r)
    })
}

/// ARIA's handshake timing divided by ten, so sweeps over several rates take seconds.
fn fast() -> ClientConfig {
    let mut c = ClientConfig::default();
    let t = HandshakeTiming::default();
    let d = |x: Duration| x / 10;
    c.handshake.timing = HandshakeTiming {
        sync_wait: d(t.sync_wait),
        step_gap: d(t.step_gap),
        open_delay: d(t.open_delay),
        close_window: d(t.close_window),
        config_wait: d(t.config_wait),
        config_resend: d(t.config_resend),
        ..t
    };
    c
}

#[tokio::test]
async fn pty_connect_drive_read_sonar_disconnect() {
    let m = model();
    let robot = Robot::connect_with(
        pty_connector(FakeConfig::default(), m.clone(), 9600),
        ClientConfig::default(),
        None,
    )
    .await
    .unwrap();
    // CONFIG says AUTOBAUD 2 and p3dx.p says SwitchToBaudRate 38400: ARIA switches.
    assert_eq!(robot.info().baud, Some(38400));
    robot.set_vel(200.0).await.unwrap();
    let mut rx = robot.state();
    rx.wait_for(|s| s.link.sips >= 6).await.unwrap();
    assert_eq!(rx.borrow().sonar_range(7), Some(1700.0));
    robot.disconnect().await.unwrap();
    wait_closes(&m, 1).await;
    let g = m.lock().unwrap();
    assert!(g.commands[0].contains(&Command::Vel(200)));
    assert!(g.commands[0].ends_with(&[Command::Enable(false), Command::Close]));
}

#[tokio::test]
async fn baud_sweep_finds_robot_at_38400() {
    let m = model();
    let cfg = FakeConfig {
        baud: Some(38400),
        ..FakeConfig::default()
    };
    let mut c = fast();
    // Only the sweep is under test here, not the HOSTBAUD switch.
    c.handshake.switch_baud = Some(0);
    let robot = Robot::connect_with(pty_connector(cfg, m.clone(), 9600), c, None)
        .await
        .unwrap();
    assert_eq!(robot.info().baud, Some(38400));
    let mut rx = robot.state();
    rx.wait_for(|s| s.link.sips >= 3).await.unwrap();
    assert_eq!(rx.borrow().baud, Some(38400));
    robot.disconnect().await.unwrap();
    wait_closes(&m, 1).await;
    assert!(!m.lock().unwrap().open, "CLOSE arrived at the robot's rate");
}

#[tokio::test]
async fn hostbaud_switch_is_kept_when_the_robot_follows_and_reverted_when_not() {
    for follows in [true, false] {
        let m = model();
        let cfg = FakeConfig {
            baud: Some(9600),
            follows_hostbaud: follows,
            ..FakeConfig::default()
        };
        let mut c = fast();
        c.handshake.switch_baud = Some(38400);
        let robot = Robot::connect_with(pty_connector(cfg, m.clone(), 9600), c, None)
            .await
            .unwrap();
        let cmds = m.lock().unwrap().commands[0].clone();
        assert!(cmds.contains(&Command::HostBaud(2)), "{cmds:?}");
        let want = if follows { 38400 } else { 9600 };
        assert_eq!(robot.info().baud, Some(want), "follows: {follows}");
        let mut rx = robot.state();
        let sips = rx.borrow().link.sips;
        rx.wait_for(|s| s.link.sips >= sips + 3).await.unwrap();
        robot.disconnect().await.unwrap();
        wait_closes(&m, 1).await;
        assert!(!m.lock().unwrap().open);
    }
}
