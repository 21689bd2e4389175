//! [`RobotHandle`]: a cloneable side handle on a [`super::Robot`], for a task that runs beside
//! the robot's owner (the ROS 2 bridge): it reads the state and sends requests through the
//! same bounded command queue, and owns nothing else. The robot stays open while a handle
//! lives; the owner still closes it ([`super::Robot::disconnect`]).

use tokio::sync::{mpsc, oneshot, watch};

use super::connection::Cmd;
use super::error::ClientError;
use super::session::Request;
use super::state::RobotState;

/// Reads the state of a robot and sends it requests.
#[derive(Debug, Clone)]
pub struct RobotHandle {
    cmd: mpsc::Sender<Cmd>,
    state: watch::Receiver<RobotState>,
}

impl RobotHandle {
    pub(crate) fn new(cmd: mpsc::Sender<Cmd>, state: watch::Receiver<RobotState>) -> Self {
        Self { cmd, state }
    }

    /// A receiver of the latest state, updated after every SIP.
    pub fn state(&self) -> watch::Receiver<RobotState> {
        self.state.clone()
    }

    /// Sends a request and waits until the connection task took it.
    pub async fn request(&self, req: Request) -> Result<(), ClientError> {
        send_request(&self.cmd, req).await
    }
}

/// Sends a request on a connection's command queue and waits until the task took it (for
/// [`RobotHandle`] and [`super::Robot`] alike).
pub(crate) async fn send_request(cmd: &mpsc::Sender<Cmd>, req: Request) -> Result<(), ClientError> {
    let (tx, rx) = oneshot::channel();
    cmd.send(Cmd::Request(req, tx))
        .await
        .map_err(|_| ClientError::Closed)?;
    rx.await.map_err(|_| ClientError::Closed)?
}
