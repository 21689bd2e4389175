//! The async controller loop: one cycle per SIP against a connected [`Robot`].
//!
//! It enables the motors, then waits for each new SIP on the state watch (SIPs are samples:
//! when two arrive before a cycle has run, only the latest counts, and the skipped one is
//! counted), builds the [`Perception`], runs [`Controller::cycle`], sends the orders, and
//! writes the trace line. However it ends — the `stop` future (Ctrl-C, a duration, a test),
//! the link lost, a command refused — it stops the robot first (`VEL 0`, `RVEL 0`, sent at
//! once) and then disables the motors, before anything else. Closing the connection is the
//! caller's (`Robot::disconnect`).
//!
//! When the link goes down and the client reconnects (`--reconnect`), the loop waits, then
//! resumes with the fresh session's state: motors enabled again, every order sent again.
//! When the client does not reconnect, the loop ends with the reason.
//!
//! A panic in a behaviour (or in the hook) is caught and ends the loop the same way, so a
//! bug cannot leave the robot driving; and if the loop itself is dropped before it ends (its
//! caller gave up on it), a guard queues the stop and motors off from its `Drop`.

use std::collections::BTreeMap;
use std::future::Future;
use std::panic::{catch_unwind, AssertUnwindSafe};

use p3d_protocol::Command;

use super::memory;
use super::perception::Perception;
use super::trace::TraceWriter;
use super::{Controller, Order};
use crate::client::session::{limits, Request};
use crate::client::{ClientError, Robot, RobotState};

/// Why the controller could not run.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The motors could not be enabled (the link is not up).
    #[error("cannot start the controller: {0}")]
    Start(#[source] ClientError),
    /// The trace file could not be written.
    #[error("cannot write the trace: {0}")]
    Trace(#[source] std::io::Error),
}

/// Why the loop ended.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub enum EndReason {
    /// The `stop` future completed.
    Stopped,
    /// The link went down or the client refused a command.
    LinkLost(String),
    /// A behaviour (or the hook) panicked: a bug, reported with its message; the robot was
    /// stopped as for any other end.
    Panicked(String),
}

/// Queues the stop if the loop is dropped before its own stop ran.
struct StopGuard<'a> {
    robot: &'a Robot,
    armed: bool,
}

impl Drop for StopGuard<'_> {
    fn drop(&mut self) {
        if self.armed && !self.robot.stop_now() {
            tracing::error!("controller abandoned and the stop could not be queued");
        }
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a behaviour panicked".to_owned())
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunStats {
    /// Cycles run (one per SIP seen).
    pub cycles: u64,
    /// SIPs that arrived while a cycle was still running and were not acted on.
    pub skipped_sips: u64,
    /// Orders sent.
    pub orders: u64,
    /// Per behaviour: cycles in which it asked for something.
    pub fired: BTreeMap<String, u64>,
    /// Per behaviour: cycles in which it set the resolved speed or rotation.
    pub won: BTreeMap<String, u64>,
    /// How the loop ended.
    pub ended: EndReason,
    /// The final stop (and motors off) reached the robot.
    pub stopped_cleanly: bool,
}

/// Runs `controller` on `robot` until `stop` completes or the link is lost; `hook` sees
/// every state the controller acts on (before the cycle), e.g. to feed a mapper.
pub async fn run(
    robot: &Robot,
    controller: &mut Controller,
    trace: Option<&mut TraceWriter>,
    hook: &mut dyn FnMut(&RobotState),
    stop: impl Future<Output = ()>,
) -> Result<RunStats, ControllerError> {
    run_observed(
        robot,
        controller,
        Observers {
            trace,
            hook,
            cycle: None,
            paused: None,
        },
        stop,
    )
    .await
}

/// Who watches a [`run_observed`] loop besides the robot.
pub struct Observers<'a> {
    /// One JSON line per cycle.
    pub trace: Option<&'a mut TraceWriter>,
    /// Every state the controller acts on (before the cycle), and every SIP while paused.
    pub hook: &'a mut dyn FnMut(&RobotState),
    /// Every cycle's record once its orders are sent (a live view's behaviour name).
    pub cycle: Option<&'a mut dyn FnMut(&super::Cycle)>,
    /// While this reads `true` the behaviours rest: the robot is stopped once when the pause
    /// begins, nothing is sent while it lasts (someone else may drive), and every order is
    /// sent again when it ends.
    pub paused: Option<tokio::sync::watch::Receiver<bool>>,
}

/// [`run`] with a cycle observer and a pause switch.
pub async fn run_observed(
    robot: &Robot,
    controller: &mut Controller,
    observers: Observers<'_>,
    stop: impl Future<Output = ()>,
) -> Result<RunStats, ControllerError> {
    let Observers {
        mut trace,
        hook,
        cycle: mut on_cycle,
        paused,
    } = observers;
    let mut resting = false;
    let mut down: Option<String> = None;
    let info = robot.info();
    controller.set_defaults(limits(&info.params, info.config.as_ref()).desired);
    let radius = info.params.robot_radius;
    let body = memory::Body::from_params(&info.params);
    let mut rx = robot.state();
    let mut last_sip = rx.borrow_and_update().link.sips;
    let mut stats = RunStats {
        cycles: 0,
        skipped_sips: 0,
        orders: 0,
        fired: BTreeMap::new(),
        won: BTreeMap::new(),
        ended: EndReason::Stopped,
        stopped_cleanly: false,
    };
    let mut guard = StopGuard { robot, armed: true };
    robot
        .enable_motors()
        .await
        .map_err(ControllerError::Start)?;
    tokio::pin!(stop);
    let outcome: Result<EndReason, ControllerError> = loop {
        tokio::select! {
            biased;
            _ = &mut stop => break Ok(EndReason::Stopped),
            changed = rx.changed() => {
                if changed.is_err() {
                    let why = down.take().unwrap_or_else(|| "the connection ended".into());
                    break Ok(EndReason::LinkLost(why));
                }
                let st = rx.borrow_and_update().clone();
                if st.link.stale {
                    // Down. A client that reconnects brings it back with a fresh session
                    // (then the loop resumes below); one that does not ends the connection,
                    // which ends the loop above with this reason.
                    if down.is_none() {
                        tracing::warn!("the link to the robot is down; the controller waits");
                        down = Some("the link to the robot is down".into());
                    }
                    continue;
                }
                if down.take().is_some() {
                    tracing::info!("the link is back; the controller resumes");
                    controller.resend();
                    if let Err(e) = robot.enable_motors().await {
                        break Ok(EndReason::LinkLost(format!("the robot did not take a command: {e}")));
                    }
                }
                if st.link.sips == last_sip {
                    continue;
                }
                if st.link.sips > last_sip {
                    stats.skipped_sips += st.link.sips - last_sip - 1;
                } else {
                    // A new session (reconnected): send everything again.
                    controller.resend();
                }
                last_sip = st.link.sips;
                if paused.as_ref().is_some_and(|p| *p.borrow()) {
                    if !resting {
                        resting = true;
                        if let Err(e) = robot.stop().await {
                            break Ok(EndReason::LinkLost(format!("the robot did not take a command: {e}")));
                        }
                    }
                    if catch_unwind(AssertUnwindSafe(|| hook(&st))).is_err() {
                        break Ok(EndReason::Panicked("the state hook panicked".into()));
                    }
                    continue;
                }
                if resting {
                    resting = false;
                    controller.resend();
                }
                let ran = catch_unwind(AssertUnwindSafe(|| {
                    hook(&st);
                    controller.cycle(&Perception::from_state(&st, radius).with_body(body))
                }));
                let cycle = match ran {
                    Ok(c) => c,
                    Err(p) => {
                        let why = panic_message(p.as_ref());
                        tracing::error!(why, "the controller panicked; stopping the robot");
                        break Ok(EndReason::Panicked(why));
                    }
                };
                stats.cycles += 1;
                for f in &cycle.fired {
                    *stats.fired.entry(f.name.to_string()).or_default() += 1;
                }
                let mut movers: Vec<&str> = cycle
                    .resolved
                    .iter()
                    .filter(|w| {
                        use super::ChannelKind::*;
                        matches!(w.channel, Vel | DeltaHeading | RotVel)
                    })
                    .flat_map(|w| w.by.iter().copied())
                    .collect();
                movers.sort_unstable();
                movers.dedup();
                for m in movers {
                    *stats.won.entry(m.to_string()).or_default() += 1;
                }
                let mut refused = None;
                for o in &cycle.orders {
                    if let Err(e) = apply(robot, o).await {
                        refused = Some(e);
                        break;
                    }
                    stats.orders += 1;
                }
                if let Some(e) = refused {
                    break Ok(EndReason::LinkLost(format!("the robot did not take a command: {e}")));
                }
                if let Some(t) = trace.as_deref_mut() {
                    if let Err(e) = t.write(&cycle) {
                        break Err(ControllerError::Trace(e));
                    }
                }
                if let Some(f) = on_cycle.as_deref_mut() {
                    if catch_unwind(AssertUnwindSafe(|| f(&cycle))).is_err() {
                        break Ok(EndReason::Panicked("the cycle observer panicked".into()));
                    }
                }
            }
        }
    };
    // Stop first, then motors off, whatever ended the loop.
    let stopped = robot.stop().await;
    let off = robot.disable_motors().await;
    guard.armed = false;
    stats.stopped_cleanly = stopped.is_ok() && off.is_ok();
    if let Some(t) = trace {
        if let Err(e) = t.flush() {
            tracing::warn!(error = %e, "trace not flushed");
        }
    }
    stats.ended = outcome?;
    Ok(stats)
}

/// Sends one order through the client (its state reflector sends it at the next cycle and
/// refreshes it).
async fn apply(robot: &Robot, o: &Order) -> Result<(), ClientError> {
    match *o {
        Order::Vel(v) => robot.set_vel(f64::from(v)).await,
        Order::RotVel(w) => robot.set_rot_vel(f64::from(w)).await,
        Order::Head { global_deg, .. } => robot.set_heading(global_deg).await,
        Order::Limit { limit, value } => {
            robot
                .request(Request::SetLimit(limit, f64::from(value)))
                .await
        }
        Order::RotVelDir { pos, neg } => {
            robot.send_raw(Command::SetRvDir(pos)).await?;
            robot
                .send_raw(Command::SetRvDir(neg.saturating_neg()))
                .await
        }
    }
}
