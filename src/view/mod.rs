//! The live view: a page in the browser that shows the robot, its sonar, its path and the map
//! as it grows, and drives it (`--view [ADDR]` on `p3d sim`, and `p3d view RECORDING`).
//!
//! * [`hub`]: what producers publish and viewers receive; bounded per viewer, so a slow or
//!   vanished browser never delays the robot link.
//! * [`server`]: the HTTP and WebSocket server (axum), the page embedded in the binary.
//! * [`live`]: one robot connected by `p3d connect --view`.
//! * [`feed`]: a client [`crate::client::RobotState`] as the page draws it.
//! * [`recording`]: a recorded session as a timeline.
//! * [`sim_feed`]: every robot of a running simulator.
//!
//! Security: the server binds to loopback by default. Bound to any other address it makes
//! up a token and prints it in the URL; without it a page is read-only (commands are refused
//! and counted).

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod feed;
pub mod hub;
pub mod live;
pub mod recording;
pub mod server;
pub mod sim_feed;

use std::net::SocketAddr;
use std::sync::Arc;

pub use hub::{Control, RobotView, ViewHub};

/// The default address of `--view`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";

/// Why the view could not start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The address is not `host:port`.
    #[error("--view {0:?}: expected an address such as 127.0.0.1:8080")]
    BadAddress(String),
    /// The port is taken or not allowed.
    #[error("cannot listen on {addr} for the live view: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// What the OS said.
        source: std::io::Error,
    },
    /// No randomness for the control token.
    #[error("cannot make a control token: {0}")]
    Token(getrandom::Error),
}

/// A bound view: the hub, the control receiver, the listener and the URL to open.
#[derive(Debug)]
pub struct Bound {
    /// Where producers publish scenes, states and the map.
    pub hub: Arc<ViewHub>,
    /// What viewers ask of the robot, for its owner to carry out.
    pub controls: tokio::sync::mpsc::Receiver<Control>,
    /// The bound socket, for the server to accept on.
    pub listener: tokio::net::TcpListener,
    /// The page to open, with the control token if one is set.
    pub url: String,
}

/// Parses `--view [ADDR]` for clap.
pub fn parse_arg(s: &str) -> Result<SocketAddr, String> {
    parse_addr(s).map_err(|e| e.to_string())
}

/// Parses `--view [ADDR]`.
pub fn parse_addr(s: &str) -> Result<SocketAddr, ViewError> {
    let s = if s.is_empty() { DEFAULT_ADDR } else { s };
    s.parse().map_err(|_| ViewError::BadAddress(s.to_string()))
}

/// Binds the view's listener (inside a tokio runtime); a token for commands when the
/// address is not a loopback one.
pub async fn bind(addr: SocketAddr) -> Result<Bound, ViewError> {
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| ViewError::Bind { addr, source })?;
    let local = listener.local_addr().unwrap_or(addr);
    let token = if server::is_loopback(&local) {
        None
    } else {
        Some(server::new_token().map_err(ViewError::Token)?)
    };
    let url = server::url(local, token.as_deref());
    let (hub, controls) = ViewHub::new(token);
    Ok(Bound {
        hub,
        controls,
        listener,
        url,
    })
}
