//! The HTTP and WebSocket server of the live view (axum on the caller's tokio runtime).
//!
//! * `GET /` is the page (HTML, CSS and JavaScript embedded in the binary; nothing is
//!   fetched from anywhere else).
//! * `GET /ws[?token=T]` upgrades to a WebSocket: the server sends the present (scene,
//!   every robot, the whole map) and then every frame the hub publishes; the page sends
//!   [`Control`] messages as JSON text. A command (drive, stop, motors, wall following)
//!   counts only with the right token when the hub has one; a message that is not valid,
//!   is binary or is over [`MAX_MESSAGE`] bytes is refused and counted, and the
//!   connection stays open.
//! * `GET /stats` is the hub's counters as JSON (for tests and scripts).
//!
//! `run(listener, hub, shutdown)` serves on an already-bound listener, so tests bind port 0.

use std::future::Future;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde::Deserialize;
use tokio::net::TcpListener;
use tokio::sync::broadcast::error::RecvError;

use super::hub::{Control, ViewHub};

/// The page.
const PAGE: &str = include_str!("page.html");
/// The largest message a viewer may send, bytes.
pub const MAX_MESSAGE: usize = 4096;

#[derive(Debug, Deserialize)]
struct WsQuery {
    token: Option<String>,
}

/// Serves until `shutdown` completes.
pub async fn run(
    listener: TcpListener,
    hub: Arc<ViewHub>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let app = Router::new()
        .route("/", get(page))
        .route("/ws", get(ws))
        .route("/stats", get(stats))
        .with_state(hub);
    axum::serve(listener, app)
        .with_graceful_shutdown(shutdown)
        .await
}

async fn page() -> Html<&'static str> {
    Html(PAGE)
}

async fn stats(State(hub): State<Arc<ViewHub>>) -> Response {
    let s = &hub.stats;
    axum::Json(serde_json::json!({
        "viewers": s.viewers.load(Ordering::Relaxed),
        "skipped_frames": s.skipped_frames.load(Ordering::Relaxed),
        "refused": s.refused.load(Ordering::Relaxed),
        "dropped_controls": s.dropped_controls.load(Ordering::Relaxed),
        "frames": s.frames.load(Ordering::Relaxed),
        "controls_need_token": hub.token().is_some(),
    }))
    .into_response()
}

async fn ws(
    upgrade: WebSocketUpgrade,
    Query(q): Query<WsQuery>,
    State(hub): State<Arc<ViewHub>>,
) -> Response {
    let authorised = match hub.token() {
        None => true,
        Some(t) => q.token.as_deref() == Some(t),
    };
    // The protocol limit is generous, so an oversized message is refused by the check
    // below and counted, and the viewer stays connected.
    upgrade
        .max_message_size(16 * MAX_MESSAGE)
        .max_frame_size(16 * MAX_MESSAGE)
        .on_failed_upgrade(|_| {})
        .on_upgrade(move |socket| viewer(socket, hub, authorised))
}

/// One viewer: the present, then the stream, while reading its messages.
async fn viewer(mut socket: WebSocket, hub: Arc<ViewHub>, authorised: bool) {
    hub.stats.viewers.fetch_add(1, Ordering::Relaxed);
    let mut rx = hub.frames();
    let hello = serde_json::json!({"type": "hello", "controls": authorised}).to_string();
    let mut ok = socket.send(Message::Text(hello.into())).await.is_ok();
    for frame in hub.snapshot() {
        if !ok {
            break;
        }
        ok = socket
            .send(Message::Text(frame.as_ref().into()))
            .await
            .is_ok();
    }
    while ok {
        tokio::select! {
            frame = rx.recv() => match frame {
                Ok(f) => ok = socket.send(Message::Text(f.as_ref().into())).await.is_ok(),
                Err(RecvError::Lagged(n)) => {
                    hub.stats.skipped_frames.fetch_add(n, Ordering::Relaxed);
                }
                Err(RecvError::Closed) => ok = false,
            },
            msg = socket.recv() => match msg {
                Some(Ok(Message::Text(t))) => {
                    match serde_json::from_str::<Control>(t.as_str()) {
                        Ok(c) if t.len() <= MAX_MESSAGE => {
                            // Counted inside when refused (no token) or dropped.
                            hub.control(c, authorised);
                        }
                        _ => {
                            hub.stats.refused.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
                Some(Ok(Message::Binary(_))) => {
                    hub.stats.refused.fetch_add(1, Ordering::Relaxed);
                }
                Some(Ok(_)) => {}
                // A protocol error (an oversized frame) or the viewer left.
                Some(Err(_)) => {
                    hub.stats.refused.fetch_add(1, Ordering::Relaxed);
                    ok = false;
                }
                None => ok = false,
            },
        }
    }
    hub.stats.viewers.fetch_sub(1, Ordering::Relaxed);
}

/// The address a user opens: `http://ADDR/`, with `?token=T` when commands need one.
pub fn url(addr: std::net::SocketAddr, token: Option<&str>) -> String {
    match token {
        Some(t) => format!("http://{addr}/?token={t}"),
        None => format!("http://{addr}/"),
    }
}

/// Whether an address is a loopback one (then no token is needed).
pub fn is_loopback(addr: &std::net::SocketAddr) -> bool {
    addr.ip().is_loopback()
}

/// A fresh control token: 128 bits from the operating system's randomness.
pub fn new_token() -> Result<String, getrandom::Error> {
    let mut b = [0u8; 16];
    getrandom::fill(&mut b)?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Why a control could not be carried out (for the owner's log).
pub fn describe(c: &Control) -> String {
    match c {
        Control::Drive { robot, vel, rot } => {
            format!("robot {robot}: drive {vel} mm/s, {rot} deg/s")
        }
        Control::Stop { robot } => format!("robot {robot}: stop"),
        Control::Motors { robot, on } => format!("robot {robot}: motors {on}"),
        Control::WallFollow { robot, on } => format!("robot {robot}: wall following {on}"),
        Control::Seek { t } => format!("seek {t} s"),
    }
}
