//! [`Robot`]: the handle applications (the CLI, the behaviour controller) hold.
//!
//! It talks to the connection task over a bounded channel; every command method sends what
//! ARIA's `ArRobot` would send for the same call and returns once the task has taken it
//! (motion setpoints go out at the next robot cycle, as in ARIA). The latest state is on a
//! `watch`; discrete events on a small channel. Dropping the handle closes the robot cleanly
//! in the background; [`Robot::disconnect`] does it and waits.

use p3d_protocol::odometry::PoseMm;
use p3d_protocol::Command;
use tokio::sync::{mpsc, oneshot, watch};
use tokio::task::JoinHandle;

use super::config::ClientConfig;
use super::connection::{self, Channels, Cmd, CLOSE_TIMEOUT};
use super::error::{ClientError, ConnectError};
use super::handshake::Connected;
use super::record::Recorder;
use super::reflector::Limit;
use super::session::Request;
use super::state::{RobotEvent, RobotState};
use super::stream::Taps;
use crate::transport::{Connect, Target, TargetConnector};

/// A connected robot.
#[derive(Debug)]
pub struct Robot {
    cmd: mpsc::Sender<Cmd>,
    state: watch::Receiver<RobotState>,
    events: Option<mpsc::Receiver<RobotEvent>>,
    info: Connected,
    task: Option<JoinHandle<Result<(), ClientError>>>,
}

impl Robot {
    /// Connects to a serial port or TCP target (`baud` is used for serial ports).
    pub async fn connect(
        target: &Target,
        baud: u32,
        cfg: ClientConfig,
        recorder: Option<Recorder>,
    ) -> Result<Robot, ConnectError> {
        let connector = TargetConnector {
            target: target.clone(),
            baud,
        };
        Self::connect_with(connector, cfg, recorder).await
    }

    /// Connects to a serial port or TCP target, publishing to `taps` (a recorder,
    /// subscribers of the decoded stream: see [`super::stream`]).
    pub async fn connect_tapped(
        target: &Target,
        baud: u32,
        cfg: ClientConfig,
        taps: Taps,
    ) -> Result<Robot, ConnectError> {
        let connector = TargetConnector {
            target: target.clone(),
            baud,
        };
        Self::connect_with_taps(connector, cfg, taps).await
    }

    /// Connects through any [`Connect`] (tests use `tokio::io::duplex` pairs).
    pub async fn connect_with<C: Connect>(
        connector: C,
        cfg: ClientConfig,
        recorder: Option<Recorder>,
    ) -> Result<Robot, ConnectError> {
        Self::connect_with_taps(connector, cfg, Taps::recorder(recorder)).await
    }

    /// Connects through any [`Connect`], publishing to `taps`.
    pub async fn connect_with_taps<C: Connect>(
        connector: C,
        cfg: ClientConfig,
        taps: Taps,
    ) -> Result<Robot, ConnectError> {
        let (cmd_tx, cmd_rx) = mpsc::channel(cfg.command_queue.max(1));
        let (event_tx, event_rx) = mpsc::channel(cfg.event_queue.max(1));
        let (state_tx, state_rx) = watch::channel(RobotState::new(&cfg.sonar));
        let (ready_tx, ready_rx) = oneshot::channel();
        let ch = Channels {
            cmd_rx,
            state_tx,
            event_tx,
            ready: Some(ready_tx),
        };
        let task = tokio::spawn(connection::run(connector, cfg, ch, taps));
        match ready_rx.await {
            Ok(Ok(info)) => Ok(Robot {
                cmd: cmd_tx,
                state: state_rx,
                events: Some(event_rx),
                info,
                task: Some(task),
            }),
            Ok(Err(e)) => {
                let _ = task.await;
                Err(e)
            }
            Err(_) => Err(ConnectError::Task),
        }
    }

    /// What the handshake found out (identification, CONFIG, parameters).
    pub fn info(&self) -> &Connected {
        &self.info
    }

    /// A receiver of the latest state, updated after every SIP.
    pub fn state(&self) -> watch::Receiver<RobotState> {
        self.state.clone()
    }

    /// A cloneable side handle (state and requests) for a task beside this one.
    pub fn handle(&self) -> super::handle::RobotHandle {
        super::handle::RobotHandle::new(self.cmd.clone(), self.state.clone())
    }

    /// A copy of the latest state.
    pub fn snapshot(&self) -> RobotState {
        self.state.borrow().clone()
    }

    /// The event channel (bumped, stalled, link lost/restored …). Can be taken once.
    pub fn take_events(&mut self) -> Option<mpsc::Receiver<RobotEvent>> {
        self.events.take()
    }

    /// Whether the connection task has ended (closed, or lost for good).
    pub fn is_finished(&self) -> bool {
        self.task.as_ref().is_none_or(|t| t.is_finished())
    }

    /// Sends any request to the connection task.
    pub async fn request(&self, req: Request) -> Result<(), ClientError> {
        super::handle::send_request(&self.cmd, req).await
    }

    /// Queues VEL 0, RVEL 0 and ENABLE 0 without waiting, for code that cannot await (a
    /// drop guard): the connection task sends them as soon as it runs. Returns whether both
    /// requests fit in the command queue.
    pub fn stop_now(&self) -> bool {
        let mut queued = true;
        for req in [Request::Stop, Request::EnableMotors(false)] {
            let (tx, _rx) = oneshot::channel();
            queued &= self.cmd.try_send(Cmd::Request(req, tx)).is_ok();
        }
        queued
    }

    /// ENABLE 1.
    pub async fn enable_motors(&self) -> Result<(), ClientError> {
        self.request(Request::EnableMotors(true)).await
    }
    /// ENABLE 0.
    pub async fn disable_motors(&self) -> Result<(), ClientError> {
        self.request(Request::EnableMotors(false)).await
    }
    /// SONAR 1.
    pub async fn enable_sonar(&self) -> Result<(), ClientError> {
        self.request(Request::EnableSonar(true)).await
    }
    /// SONAR 0.
    pub async fn disable_sonar(&self) -> Result<(), ClientError> {
        self.request(Request::EnableSonar(false)).await
    }
    /// Translational velocity, mm/s (VEL, refreshed every 500 ms).
    pub async fn set_vel(&self, mm_s: f64) -> Result<(), ClientError> {
        self.request(Request::SetVel(mm_s)).await
    }
    /// Rotational velocity, deg/s (RVEL).
    pub async fn set_rot_vel(&self, deg_s: f64) -> Result<(), ClientError> {
        self.request(Request::SetRotVel(deg_s)).await
    }
    /// Wheel velocities, mm/s (VEL2).
    pub async fn set_vel2(&self, left_mm_s: f64, right_mm_s: f64) -> Result<(), ClientError> {
        self.request(Request::SetVel2 {
            left: left_mm_s,
            right: right_mm_s,
        })
        .await
    }
    /// Turn to a global heading, degrees (HEAD in the raw odometric frame).
    pub async fn set_heading(&self, deg: f64) -> Result<(), ClientError> {
        self.request(Request::SetHeading(deg)).await
    }
    /// Turn by `deg` from the current heading (sent as an absolute HEAD, as ARIA does).
    pub async fn set_delta_heading(&self, deg: f64) -> Result<(), ClientError> {
        self.request(Request::SetDeltaHeading(deg)).await
    }
    /// Drive `mm` forward (negative: back) at the SETV speed (MOVE).
    pub async fn move_by(&self, mm: f64) -> Result<(), ClientError> {
        self.request(Request::MoveBy(mm)).await
    }
    /// VEL 0 and RVEL 0 at once.
    pub async fn stop(&self) -> Result<(), ClientError> {
        self.request(Request::Stop).await
    }
    /// ESTOP at once, then hold still.
    pub async fn e_stop(&self) -> Result<(), ClientError> {
        self.request(Request::EStop).await
    }
    /// Stop commanding motion (the firmware keeps its last setpoint; PULSE keeps the link).
    pub async fn release(&self) -> Result<(), ClientError> {
        self.request(Request::Release).await
    }
    /// Maximum translational velocity, mm/s (SETV).
    pub async fn set_trans_vel_max(&self, v: f64) -> Result<(), ClientError> {
        self.request(Request::SetLimit(Limit::TransVelMax, v)).await
    }
    /// Translational acceleration, mm/s² (SETA).
    pub async fn set_trans_accel(&self, v: f64) -> Result<(), ClientError> {
        self.request(Request::SetLimit(Limit::TransAccel, v)).await
    }
    /// Translational deceleration, mm/s² (a negative SETA).
    pub async fn set_trans_decel(&self, v: f64) -> Result<(), ClientError> {
        self.request(Request::SetLimit(Limit::TransDecel, v)).await
    }
    /// Maximum rotational velocity, deg/s (SETRV).
    pub async fn set_rot_vel_max(&self, v: f64) -> Result<(), ClientError> {
        self.request(Request::SetLimit(Limit::RotVelMax, v)).await
    }
    /// Rotational acceleration, deg/s² (SETRA).
    pub async fn set_rot_accel(&self, v: f64) -> Result<(), ClientError> {
        self.request(Request::SetLimit(Limit::RotAccel, v)).await
    }
    /// Rotational deceleration, deg/s² (a negative SETRA).
    pub async fn set_rot_decel(&self, v: f64) -> Result<(), ClientError> {
        self.request(Request::SetLimit(Limit::RotDecel, v)).await
    }
    /// Ask for a CONFIG packet.
    pub async fn request_config(&self) -> Result<(), ClientError> {
        self.request(Request::RequestConfig).await
    }
    /// Encoder packets on (ENCODER 2) or off.
    pub async fn request_encoders(&self, on: bool) -> Result<(), ClientError> {
        self.request(Request::RequestEncoders(on)).await
    }
    /// IO packets on (IOREQUEST 2) or off.
    pub async fn request_io(&self, on: bool) -> Result<(), ClientError> {
        self.request(Request::RequestIo(on)).await
    }
    /// Simulator: teleport the true pose (SIM_SET_POSE), mm, mm, degrees.
    pub async fn sim_set_pose(&self, x_mm: i32, y_mm: i32, th_deg: i32) -> Result<(), ClientError> {
        self.request(Request::SimSetPose {
            x: x_mm,
            y: y_mm,
            th: th_deg,
        })
        .await
    }
    /// Simulator: SIMSTAT 0 stop, 1 once, 2 before every SIP.
    pub async fn sim_stat(&self, mode: i16) -> Result<(), ClientError> {
        self.request(Request::SimStat(mode)).await
    }
    /// Simulator: laser scans on or off.
    pub async fn laser(&self, on: bool) -> Result<(), ClientError> {
        self.request(Request::Laser(on)).await
    }
    /// ARIA `moveTo`: declare the current pose to be `pose`.
    pub async fn move_to(&self, pose: PoseMm) -> Result<(), ClientError> {
        self.request(Request::MoveTo(pose)).await
    }
    /// Any command, as is.
    pub async fn send_raw(&self, c: Command) -> Result<(), ClientError> {
        self.request(Request::Raw(c)).await
    }

    /// Closes the robot cleanly (VEL 0, RVEL 0, ENABLE 0, CLOSE, flush) and waits for the
    /// connection task to end; returns how the connection ended.
    pub async fn disconnect(mut self) -> Result<(), ClientError> {
        self.disconnect_in_place().await
    }

    /// [`Robot::disconnect`] without giving up the handle (later calls return at once).
    pub async fn disconnect_in_place(&mut self) -> Result<(), ClientError> {
        if self.task.is_none() {
            return Ok(());
        }
        let (tx, rx) = oneshot::channel();
        let sent = self.cmd.send(Cmd::Disconnect(tx)).await.is_ok();
        if sent {
            let _ = tokio::time::timeout(CLOSE_TIMEOUT, rx).await;
        }
        match self.task.take() {
            Some(t) => match tokio::time::timeout(CLOSE_TIMEOUT, t).await {
                Ok(Ok(r)) => r,
                _ => Err(ClientError::Closed),
            },
            None => Ok(()),
        }
    }

    /// Ends the connection task at once, without stopping or CLOSEing the robot, as a
    /// crashed process would. For tests of robots left open; use [`Robot::disconnect`].
    pub fn kill(mut self) {
        if let Some(t) = self.task.take() {
            t.abort();
        }
    }

    /// Waits until the connection ends by itself (link lost without `--reconnect`).
    pub async fn wait(&mut self) -> Result<(), ClientError> {
        match self.task.as_mut() {
            Some(t) => {
                let r = t.await.unwrap_or(Err(ClientError::Closed));
                self.task = None;
                r
            }
            None => Ok(()),
        }
    }
}
