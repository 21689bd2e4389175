//! Not a test: the scripted fake robot as a TCP server, for measuring a real `p3d connect`
//! process (CPU, RSS) without the simulator. Ignored by default; run it with
//!
//! ```text
//! P3D_FAKE_PORT=8111 P3D_FAKE_SECS=75 cargo test --test client_fake_server -- --ignored
//! ```
//!
//! and connect with `p3d connect 127.0.0.1:8111`. One connection at a time, SIPs at 10 Hz
//! with all 16 sonar, like MobileSim.

mod client_support;

use std::time::Duration;

use client_support::{model, serve, FakeConfig};

#[tokio::test]
#[ignore = "a server for manual measurements, not a test"]
async fn fake_robot_tcp_server() {
    let port: u16 = std::env::var("P3D_FAKE_PORT")
        .ok()
        .and_then(|p| p.parse().ok())
        .unwrap_or(8111);
    let secs: u64 = std::env::var("P3D_FAKE_SECS")
        .ok()
        .and_then(|p| p.parse().ok())
        .unwrap_or(75);
    let listener = tokio::net::TcpListener::bind(("127.0.0.1", port))
        .await
        .expect("bind");
    let m = model();
    let _ = tokio::time::timeout(Duration::from_secs(secs), async {
        while let Ok((s, _)) = listener.accept().await {
            serve(s, FakeConfig::default(), m.clone()).await;
        }
    })
    .await;
}
