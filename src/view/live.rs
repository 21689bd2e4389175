//! `p3d connect --view`: one connected robot in the browser. Its state is drawn at every
//! SIP from the client's state watch (the same state the status line shows), the map from
//! the live mapper, the controller's winning behaviour from each cycle; what the page asks
//! for (drive, stop, motors, wall following) goes to the robot through the client.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use p3d_protocol::params::RobotParams;
use tokio::sync::watch;

use super::feed::{robot_view, Frame};
use super::hub::{Control, ViewHub};
use crate::client::{ClientError, Robot, RobotState};

/// What the controller and the mapper add to the robot's state.
#[derive(Debug, Default)]
pub struct Notes {
    behaviour: Mutex<Option<String>>,
    ray: AtomicBool,
}

impl Notes {
    /// The behaviour that moved the robot in the latest cycle (`None`: no controller, or
    /// resting).
    pub fn set_behaviour(&self, b: Option<String>) {
        if let Ok(mut g) = self.behaviour.lock() {
            *g = b;
        }
    }

    /// The mapper reads the sonar as one ray per transducer.
    pub fn set_ray(&self, ray: bool) {
        self.ray.store(ray, Ordering::Relaxed);
    }

    fn behaviour(&self) -> Option<String> {
        self.behaviour.lock().ok().and_then(|g| g.clone())
    }
}

/// Publishes the robot's state at every new SIP until the client's state watch closes.
pub async fn feed(
    hub: Arc<ViewHub>,
    mut rx: watch::Receiver<RobotState>,
    params: RobotParams,
    notes: Arc<Notes>,
) {
    let frame = Frame::identity();
    let mut last_sip = u64::MAX;
    while rx.changed().await.is_ok() {
        let view = {
            let st = rx.borrow_and_update();
            if st.link.sips == last_sip {
                continue;
            }
            last_sip = st.link.sips;
            robot_view(
                0,
                &st,
                &params,
                &frame,
                false,
                notes.ray.load(Ordering::Relaxed),
                notes.behaviour(),
            )
        };
        hub.state(&view);
    }
}

/// The wall-following switch the page flips; `None` when no controller runs. Pausing shows
/// "paused" as the behaviour until the controller's next cycle names its winner again.
#[derive(Debug)]
pub struct WallFollowSwitch {
    paused: watch::Sender<bool>,
    notes: Option<Arc<Notes>>,
}

impl WallFollowSwitch {
    /// A switch, on (not paused), and the receiver the controller watches.
    pub fn new(notes: Option<Arc<Notes>>) -> (Self, watch::Receiver<bool>) {
        let (tx, rx) = watch::channel(false);
        (Self { paused: tx, notes }, rx)
    }

    /// Switches; returns whether it was on.
    fn set(&self, on: bool) -> bool {
        let was_on = !*self.paused.borrow();
        let _ = self.paused.send(!on);
        if !on {
            if let Some(n) = &self.notes {
                n.set_behaviour(Some("paused".into()));
            }
        }
        was_on
    }
}

/// Limits on what the page may ask: mm/s and deg/s (the robot's own maxima apply too).
const MAX_VEL: f64 = 2000.0;
const MAX_ROT: f64 = 300.0;

/// Carries out one control from the page on the robot. Driving or stopping by hand pauses
/// wall following (as a joystick overrides ARIA's actions) until the page switches it on
/// again. Returns the text the page shows about it, if any.
pub async fn apply(
    robot: &Robot,
    switch: Option<&WallFollowSwitch>,
    c: &Control,
) -> Result<Option<String>, ClientError> {
    let pause = |why: &str| -> Option<String> {
        let sw = switch?;
        sw.set(false)
            .then(|| format!("wall following paused ({why}); switch it on to resume"))
    };
    match *c {
        Control::Drive { robot: 0, vel, rot } if vel.is_finite() && rot.is_finite() => {
            let said = pause("driven from the page");
            robot.set_vel(vel.clamp(-MAX_VEL, MAX_VEL)).await?;
            robot.set_rot_vel(rot.clamp(-MAX_ROT, MAX_ROT)).await?;
            Ok(said)
        }
        Control::Stop { robot: 0 } => {
            let said = pause("stopped from the page");
            robot.stop().await?;
            Ok(said)
        }
        Control::Motors { robot: 0, on } => {
            if on {
                robot.enable_motors().await?;
            } else {
                robot.disable_motors().await?;
            }
            Ok(None)
        }
        Control::WallFollow { robot: 0, on } => Ok(Some(match switch {
            Some(sw) => {
                sw.set(on);
                format!("wall following {}", if on { "on" } else { "paused" })
            }
            None => "wall following needs `p3d connect … --behave wallfollow`".to_string(),
        })),
        Control::Seek { .. } => Ok(Some("a live session cannot seek".into())),
        _ => Ok(Some(format!(
            "ignored: {} (this session has one robot, number 0)",
            super::server::describe(c)
        ))),
    }
}
