//! Ctrl-C (SIGINT), SIGTERM and SIGHUP for the long-running commands: all three mean "stop
//! cleanly" (robot stopped, motors off, CLOSE, recording and map finished). SIGHUP is what a
//! dropped ssh session sends; its default action would kill the process with the robot
//! still driving.
//!
//! The handlers are installed when [`Interrupts::new`] runs, at the start of a command, so a
//! signal that arrives at any later moment is seen: a `tokio::signal::ctrl_c()` future made
//! inside a loop only starts listening when first polled, and the process's default action
//! (exit at once, robot still moving) would win the race.

use tokio::signal::unix::{signal, Signal, SignalKind};

/// Pending interrupt and terminate signals.
pub(super) struct Interrupts {
    int: Signal,
    term: Signal,
    hup: Signal,
}

impl Interrupts {
    /// Installs the handlers.
    pub(super) fn new() -> Result<Self, super::CliError> {
        let install = |k| {
            signal(k).map_err(|e| super::CliError::Setup {
                what: "signal handlers",
                source: e,
            })
        };
        Ok(Self {
            int: install(SignalKind::interrupt())?,
            term: install(SignalKind::terminate())?,
            hup: install(SignalKind::hangup())?,
        })
    }

    /// Waits for the next SIGINT, SIGTERM or SIGHUP.
    pub(super) async fn recv(&mut self) {
        tokio::select! {
            _ = self.int.recv() => {}
            _ = self.term.recv() => {}
            _ = self.hup.recv() => {}
        }
    }
}
