//! Shared by the ROS 2 bridge tests: a free loopback port, rmw_zenoh key expressions, and
//! waiting for liveliness tokens.
#![allow(dead_code)]

use std::time::Duration;

/// A TCP port free on 127.0.0.1 now.
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// rmw_zenoh's key expression for `topic` of type `ty` under namespace `ns`, domain 0.
pub fn key(ns: &str, topic: &str, ty: &str) -> String {
    let dds = p3d::ros2::names::dds_type_name(ty).unwrap();
    let hash = p3d::ros2::type_hash::type_hash(ty).unwrap();
    format!("0/{ns}/{topic}/{dds}/{hash}")
}

/// The liveliness tokens under `@ros2_lv/0/**`, once there are at least `want` (or after
/// `patience`), sorted.
pub async fn tokens(peer: &zenoh::Session, want: usize, patience: Duration) -> Vec<String> {
    let deadline = tokio::time::Instant::now() + patience;
    loop {
        let replies = peer.liveliness().get("@ros2_lv/0/**").await.unwrap();
        let mut keys = Vec::new();
        while let Ok(r) = replies.recv_async().await {
            if let Ok(s) = r.result() {
                keys.push(s.key_expr().as_str().to_owned());
            }
        }
        if keys.len() >= want || tokio::time::Instant::now() > deadline {
            keys.sort();
            return keys;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}
