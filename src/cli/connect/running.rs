//! What runs while `p3d connect` is connected: the state monitor (a status line or JSON
//! per SIP) alone, or with the behaviour controller (`--behave wallfollow`).

use std::io::{IsTerminal, Write};
use std::sync::Arc;
use std::time::Duration;

use crate::client::{Robot, RobotState};
use crate::controller::{task, Controller, EndReason, Params, TraceWriter};
use crate::view::live::{Notes, WallFollowSwitch};

use super::super::status::status_line;
use super::super::CliError;

/// Monitor only: print the state until Ctrl-C, the duration, or the link ends. `Ok(Some)`
/// is how the connection ended by itself.
pub(super) async fn watch(
    robot: &mut Robot,
    monitor: &mut Monitor,
    ends: Ends<'_>,
    sleep: impl std::future::Future<Output = ()>,
) -> Result<Option<CliError>, CliError> {
    let Ends {
        interrupts,
        mut page,
    } = ends;
    let mut rx = robot.state();
    tokio::pin!(sleep);
    loop {
        let control = tokio::select! {
            _ = interrupts.recv() => return Ok(None),
            _ = &mut sleep => return Ok(None),
            r = rx.changed() => {
                if r.is_err() {
                    return Ok(None);
                }
                let st = rx.borrow_and_update().clone();
                monitor.state(&st)?;
                continue;
            }
            c = next_control(&mut page) => c,
            r = robot.wait() => {
                return Ok(r.err().map(CliError::from));
            }
        };
        if let Some(p) = page.as_deref() {
            p.carry_out(robot, None, &control).await;
        }
    }
}

/// What ends a session besides its duration, and the page's controls.
pub(super) struct Ends<'a> {
    pub(super) interrupts: &'a mut super::super::signals::Interrupts,
    pub(super) page: Option<&'a mut Page>,
}

/// The live view of a connected robot.
pub(super) struct Page {
    pub(super) hub: Arc<crate::view::ViewHub>,
    pub(super) controls: tokio::sync::mpsc::Receiver<crate::view::Control>,
    pub(super) notes: Arc<Notes>,
    /// Dropped with the page: the server stops.
    pub(super) _stop: tokio::sync::oneshot::Sender<()>,
}

impl Page {
    /// Carries out a control and says on the page what came of it.
    async fn carry_out(
        &self,
        robot: &Robot,
        switch: Option<&WallFollowSwitch>,
        c: &crate::view::Control,
    ) {
        match crate::view::live::apply(robot, switch, c).await {
            Ok(Some(text)) => self.hub.info(&text),
            Ok(None) => {}
            Err(e) => self.hub.info(&format!("the robot did not take it: {e}")),
        }
    }
}

/// The next control from the page; never, without one.
pub(super) async fn next_control(page: &mut Option<&mut Page>) -> crate::view::Control {
    match page {
        Some(p) => match p.controls.recv().await {
            Some(c) => c,
            None => std::future::pending().await,
        },
        None => std::future::pending().await,
    }
}

/// Run the behaviours until Ctrl-C, the duration, the link lost, or output failing; the
/// controller stops the robot (VEL 0, RVEL 0) and disables the motors before it returns.
pub(super) async fn behave(
    robot: &Robot,
    params: Params,
    mut trace: Option<TraceWriter>,
    monitor: &mut Monitor,
    ends: Ends<'_>,
    sleep: impl std::future::Future<Output = ()>,
) -> Result<Option<CliError>, CliError> {
    let Ends {
        interrupts,
        mut page,
    } = ends;
    let mut controller = Controller::from_params(&params);
    note!(
        "p3d: running wallfollow ({} preset): {}",
        params.preset,
        controller.names().join(", ")
    );
    let failed = std::cell::Cell::new(false);
    let mut out_err = None;
    let mut hook = |st: &RobotState| {
        if out_err.is_none() {
            if let Err(e) = monitor.state(st) {
                out_err = Some(e);
                failed.set(true);
            }
        }
    };
    let stop = async {
        tokio::pin!(sleep);
        let broken = async {
            while !failed.get() {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        };
        tokio::select! {
            _ = interrupts.recv() => {}
            _ = &mut sleep => {}
            _ = broken => {}
        }
    };
    let notes = page.as_deref().map(|p| p.notes.clone());
    let (switch, paused) = WallFollowSwitch::new(notes.clone());
    let mut on_cycle = |c: &crate::controller::Cycle| {
        if let Some(n) = &notes {
            n.set_behaviour(c.winner());
        }
    };
    let observers = task::Observers {
        trace: trace.as_mut(),
        hook: &mut hook,
        cycle: Some(&mut on_cycle),
        paused: Some(paused),
    };
    let run = task::run_observed(robot, &mut controller, observers, stop);
    let controls = async {
        loop {
            let c = next_control(&mut page).await;
            if let Some(p) = page.as_deref() {
                p.carry_out(robot, Some(&switch), &c).await;
            }
        }
    };
    let stats = tokio::select! {
        s = run => s,
        never = controls => never,
    }
    .map_err(CliError::from)?;
    if let Some(e) = out_err {
        return Err(e);
    }
    let fired: Vec<String> = stats.won.iter().map(|(k, v)| format!("{k} {v}")).collect();
    note!(
        "p3d: robot stopped{} after {} cycles (moved the robot: {})",
        if stats.stopped_cleanly {
            ", motors disabled"
        } else {
            " (the stop may not have reached it)"
        },
        stats.cycles,
        if fired.is_empty() {
            "nobody".to_string()
        } else {
            fired.join(", ")
        }
    );
    Ok(match stats.ended {
        EndReason::Stopped => None,
        EndReason::LinkLost(why) => Some(CliError::Other(why)),
        EndReason::Panicked(why) => Some(CliError::Other(format!(
            "the controller failed ({why}); the robot was stopped"
        ))),
    })
}

/// The state output: a status line (a terminal: redrawn in place; otherwise once a
/// second) or one JSON object per SIP.
pub(super) struct Monitor {
    pub(super) out: std::io::Stdout,
    pub(super) json: bool,
    pub(super) tty: bool,
    pub(super) last_sips: u64,
    pub(super) last_line: Option<tokio::time::Instant>,
}

impl Monitor {
    pub(super) fn new(json: bool) -> Self {
        let out = std::io::stdout();
        let tty = out.is_terminal();
        Self {
            out,
            json,
            tty,
            last_sips: 0,
            last_line: None,
        }
    }

    pub(super) fn line(&mut self, l: &str) -> Result<(), CliError> {
        writeln!(self.out, "{l}").map_err(write_err)
    }

    pub(super) fn state(&mut self, st: &RobotState) -> Result<(), CliError> {
        let new_sip = st.link.sips != self.last_sips;
        self.last_sips = st.link.sips;
        if self.json {
            if !new_sip {
                return Ok(());
            }
            let l = serde_json::to_string(st).map_err(CliError::from)?;
            return self.line(&l);
        }
        if self.tty {
            let line = status_line(st, Some(super::super::status::terminal_width()));
            return write!(self.out, "\r\x1b[2K{line}")
                .and_then(|_| self.out.flush())
                .map_err(write_err);
        }
        let due = self
            .last_line
            .is_none_or(|t| t.elapsed() >= Duration::from_secs(1));
        if due {
            self.last_line = Some(tokio::time::Instant::now());
            return self.line(&status_line(st, None));
        }
        Ok(())
    }

    pub(super) fn finish(&mut self) {
        if self.tty && !self.json {
            let _ = writeln!(self.out);
        }
    }
}

pub(super) fn write_err(source: std::io::Error) -> CliError {
    CliError::Write {
        what: "to standard output".into(),
        source,
    }
}
