//! The one task that owns the transport (STYLE.md): it `select!`s over incoming bytes, the
//! session's timer and the bounded command channel, writes what the [`Session`] outputs,
//! publishes the latest [`RobotState`] on a `watch` after every SIP, and forwards discrete
//! events on a small channel. On a lost link it reconnects with backoff when asked to,
//! resuming the session (pose, setpoints); on disconnect, on drop of the last handle and on
//! errors it closes the robot cleanly (stop, ENABLE 0, CLOSE, flush).

use std::io;
use std::time::{Duration, Instant};

use bytes::BytesMut;
use p3d_protocol::capture::Direction;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::{mpsc, oneshot, watch};

use super::config::ClientConfig;
use super::error::{ClientError, ConnectError};
use super::handshake::Connected;
use super::session::{Output, Request, Resume, Session};
use super::state::{RobotEvent, RobotState};
use super::stream::{LinkEvent, Publisher, Taps};
use crate::transport::{Connect, Link};

/// A message to the connection task.
#[derive(Debug)]
pub(crate) enum Cmd {
    /// An application command, with the answer.
    Request(Request, oneshot::Sender<Result<(), ClientError>>),
    /// Close cleanly and end; answered when the link is closed.
    Disconnect(oneshot::Sender<()>),
}

/// The task's ends of the channels.
pub(crate) struct Channels {
    pub cmd_rx: mpsc::Receiver<Cmd>,
    pub state_tx: watch::Sender<RobotState>,
    pub event_tx: mpsc::Sender<RobotEvent>,
    pub ready: Option<oneshot::Sender<Result<Connected, ConnectError>>>,
}

enum End {
    Closed,
    Failed(super::handshake::HandshakeError),
    Lost(String),
    /// The link failed before the handshake finished.
    LinkError(io::Error),
}

fn now() -> Instant {
    tokio::time::Instant::now().into_std()
}

/// Runs a connection until it is closed or lost for good.
pub(crate) async fn run<C: Connect>(
    mut connector: C,
    mut cfg: ClientConfig,
    mut ch: Channels,
    taps: Taps,
) -> Result<(), ClientError> {
    let mut publ = Publisher::new(taps, now());
    let target = connector.describe();
    if let Some(b) = connector.serial_baud() {
        let mut serial = cfg
            .handshake
            .serial
            .clone()
            .unwrap_or_else(|| super::config::SerialHandshake::new(b));
        serial.baud = b;
        cfg.handshake.serial = Some(serial);
    }
    let mut resume: Option<Resume> = None;
    let mut conn = 0u32;
    let mut failures = 0u32;
    let mut disconnect_ack: Option<oneshot::Sender<()>> = None;
    loop {
        let link = match connector.connect().await {
            Ok(l) => l,
            Err(e) => {
                if let Some(r) = ch.ready.take() {
                    let _ = r.send(Err(ConnectError::Open {
                        target: target.clone(),
                        source: e,
                    }));
                    return Err(ClientError::Closed);
                }
                let reason = format!("cannot open {target}: {e}");
                match backoff(&cfg, &mut failures, &reason, &mut ch, &mut disconnect_ack).await {
                    Wait::Retry => continue,
                    Wait::Stop => return Ok(()),
                    Wait::GiveUp => return Err(ClientError::Reconnect(reason)),
                }
            }
        };
        conn += 1;
        let t = now();
        publ.link(t, conn, LinkEvent::Connected);
        let mut session = match resume.take() {
            Some(r) => Session::resume(cfg.clone(), t, r),
            None => Session::new(cfg.clone(), t),
        };
        if publ.wants_packets() {
            session.publish();
        }
        let end = drive(
            link,
            &mut session,
            &mut ch,
            &mut publ,
            conn,
            &mut disconnect_ack,
            cfg.write_timeout,
        )
        .await;
        // What the last bytes complete once the stream is known to be over is stamped
        // with their time, as a recording's reader stamps it.
        session.end_stream();
        let t = now();
        let last = session.last_input().unwrap_or(t);
        while let Some(p) = session.poll_packet() {
            publ.packet(last, conn, p);
        }
        publ.link(t, conn, LinkEvent::Closed);
        let state = session.state().clone();
        ch.state_tx.send_replace(state);
        // Before the handshake finished, the caller of `connect` hears why.
        let early = |e: ConnectError, ch: &mut Channels| match ch.ready.take() {
            Some(r) => {
                let _ = r.send(Err(e));
                true
            }
            None => false,
        };
        let reason = match end {
            End::Closed => {
                // Everything recorded is written before the caller hears the link closed.
                publ.finish_recording();
                if let Some(a) = disconnect_ack.take() {
                    let _ = a.send(());
                }
                return Ok(());
            }
            End::Failed(e) => {
                let reason = e.to_string();
                let err = ConnectError::Handshake {
                    target: target.clone(),
                    source: e,
                };
                if early(err, &mut ch) {
                    return Err(ClientError::Closed);
                }
                reason
            }
            End::LinkError(e) => {
                let reason = e.to_string();
                let err = if e.kind() == io::ErrorKind::UnexpectedEof {
                    ConnectError::Closed {
                        target: target.clone(),
                    }
                } else {
                    ConnectError::Io {
                        target: target.clone(),
                        source: e,
                    }
                };
                if early(err, &mut ch) {
                    return Err(ClientError::Closed);
                }
                reason
            }
            End::Lost(reason) => {
                if cfg.reconnect.is_none() {
                    return Err(ClientError::LinkLost(reason));
                }
                // The link worked: the next attempt starts the backoff afresh.
                failures = 0;
                reason
            }
        };
        resume = Some(session.into_resume());
        match backoff(&cfg, &mut failures, &reason, &mut ch, &mut disconnect_ack).await {
            Wait::Retry => {}
            Wait::Stop => return Ok(()),
            Wait::GiveUp => return Err(ClientError::Reconnect(reason)),
        }
    }
}

enum Wait {
    Retry,
    GiveUp,
    Stop,
}

/// Waits before the next reconnect attempt, answering commands with "not connected".
/// Says whether to retry, give up (no policy, too many attempts) or stop (disconnect).
async fn backoff(
    cfg: &ClientConfig,
    failures: &mut u32,
    reason: &str,
    ch: &mut Channels,
    disconnect_ack: &mut Option<oneshot::Sender<()>>,
) -> Wait {
    let Some(p) = cfg.reconnect else {
        return Wait::GiveUp;
    };
    if p.max_attempts.is_some_and(|m| *failures >= m) {
        return Wait::GiveUp;
    }
    let exp = (*failures).min(16);
    let wait = p
        .initial_backoff
        .saturating_mul(1u32 << exp)
        .min(p.max_backoff);
    *failures += 1;
    tracing::info!(reason, wait_ms = wait.as_millis() as u64, "reconnecting");
    let until = tokio::time::Instant::now() + wait;
    loop {
        tokio::select! {
            _ = tokio::time::sleep_until(until) => return Wait::Retry,
            c = ch.cmd_rx.recv() => match c {
                Some(Cmd::Request(_, ack)) => { let _ = ack.send(Err(ClientError::NotConnected)); }
                Some(Cmd::Disconnect(ack)) => { let _ = ack.send(()); *disconnect_ack = None; return Wait::Stop; }
                None => return Wait::Stop,
            },
        }
    }
}

async fn drive<L: Link>(
    mut link: L,
    s: &mut Session,
    ch: &mut Channels,
    publ: &mut Publisher,
    conn: u32,
    disconnect_ack: &mut Option<oneshot::Sender<()>>,
    write_timeout: Duration,
) -> End {
    let mut rbuf = vec![0u8; 4096];
    let mut wbuf = BytesMut::with_capacity(256);
    let limit = write_timeout;
    let mut commands_open = true;
    let mut was_running = false;
    loop {
        // Do everything the session asked for.
        while let Some(o) = s.poll_output() {
            match o {
                Output::Send(c) => {
                    if let Err(e) = c.encode(&mut wbuf) {
                        tracing::warn!(error = %e, "command not sent");
                    }
                }
                Output::SendRaw(b) => wbuf.extend_from_slice(b),
                Output::SetBaud(b) => {
                    if let Err(e) = write_out(&mut link, &mut wbuf, publ, conn, limit).await {
                        s.on_link_error(now(), &e.to_string());
                        continue;
                    }
                    if let Err(e) = link.set_baud(b) {
                        tracing::warn!(baud = b, error = %e, "cannot change the baud rate");
                    }
                }
                Output::Event(e) => {
                    if ch.event_tx.try_send(e).is_err() {
                        s.note_dropped_event();
                    }
                }
                Output::Failed(e) => {
                    let _ = write_out(&mut link, &mut wbuf, publ, conn, limit).await;
                    return End::Failed(e);
                }
                Output::LinkLost(r) => {
                    let _ = write_out(&mut link, &mut wbuf, publ, conn, limit).await;
                    return End::Lost(r);
                }
                Output::Closed => {
                    let _ = write_out(&mut link, &mut wbuf, publ, conn, limit).await;
                    let _ = link.shutdown().await;
                    return End::Closed;
                }
            }
        }
        if let Err(e) = write_out(&mut link, &mut wbuf, publ, conn, limit).await {
            if !s.is_running() {
                return End::LinkError(e);
            }
            s.on_link_error(now(), &format!("cannot write to the robot: {e}"));
            continue;
        }
        if s.take_dirty() {
            let st = s.state();
            ch.state_tx.send_modify(|v| v.clone_from(st));
        }
        if s.is_running() && !was_running {
            was_running = true;
            if let (Some(r), Some(c)) = (ch.ready.take(), s.connected()) {
                let _ = r.send(Ok(c.clone()));
            }
        }
        let deadline = s.poll_timeout().map(tokio::time::Instant::from_std);
        tokio::select! {
            r = link.read(&mut rbuf) => {
                let t = now();
                match r {
                    Ok(0) => {
                        publ.link(t, conn, LinkEvent::Eof);
                        if !s.is_running() {
                            return End::LinkError(io::ErrorKind::UnexpectedEof.into());
                        }
                        s.on_link_error(t, "the robot closed the connection");
                    }
                    Ok(n) => {
                        let bytes = rbuf.get(..n).unwrap_or_default();
                        publ.bytes(t, Direction::S2c, conn, bytes);
                        s.on_bytes(t, bytes);
                        while let Some(p) = s.poll_packet() {
                            publ.packet(t, conn, p);
                        }
                    }
                    Err(e) => {
                        if !s.is_running() {
                            return End::LinkError(e);
                        }
                        s.on_link_error(t, &format!("cannot read from the robot: {e}"));
                    }
                }
            }
            _ = sleep_opt(deadline) => s.on_timeout(now()),
            c = ch.cmd_rx.recv(), if commands_open => match c {
                Some(Cmd::Request(req, ack)) => {
                    let r = s.request(now(), req).map_err(|_| ClientError::NotConnected);
                    let _ = ack.send(r);
                }
                Some(Cmd::Disconnect(ack)) => {
                    *disconnect_ack = Some(ack);
                    s.close(now());
                }
                None => {
                    commands_open = false;
                    s.close(now());
                }
            },
        }
    }
}

async fn sleep_opt(t: Option<tokio::time::Instant>) {
    match t {
        Some(t) => tokio::time::sleep_until(t).await,
        None => std::future::pending().await,
    }
}

async fn write_out<L: Link>(
    link: &mut L,
    wbuf: &mut BytesMut,
    publ: &mut Publisher,
    conn: u32,
    limit: Duration,
) -> io::Result<()> {
    if wbuf.is_empty() {
        return Ok(());
    }
    let r = tokio::time::timeout(limit, async {
        link.write_all(wbuf).await?;
        link.flush().await
    })
    .await
    .unwrap_or_else(|_| {
        Err(io::Error::new(
            io::ErrorKind::TimedOut,
            format!(
                "the write did not finish within {:.1} s (the robot is not taking bytes)",
                limit.as_secs_f64()
            ),
        ))
    });
    publ.bytes(now(), Direction::C2s, conn, wbuf);
    wbuf.clear();
    r
}

/// How long `Robot::disconnect` waits for the clean close before giving up.
pub(crate) const CLOSE_TIMEOUT: Duration = Duration::from_secs(3);
