//! RosAria's `cmd_vel` watchdog as a sans-IO state machine: when no command has come for
//! the timeout (0.6 s in RosAria), stop the robot, once per lapse.

use std::time::{Duration, Instant};

/// RosAria's `cmd_vel_timeout` default.
pub const CMD_VEL_TIMEOUT: Duration = Duration::from_millis(600);

/// Stops the robot when velocity commands stop coming.
#[derive(Debug, Clone)]
pub struct CmdVelWatchdog {
    timeout: Duration,
    deadline: Option<Instant>,
}

impl CmdVelWatchdog {
    /// A watchdog with nothing to watch yet.
    pub fn new(timeout: Duration) -> Self {
        Self {
            timeout,
            deadline: None,
        }
    }
    /// A command came at `now`.
    pub fn on_command(&mut self, now: Instant) {
        self.deadline = Some(now + self.timeout);
    }
    /// When [`Self::on_timeout`] should be called, if a command is being watched.
    pub fn poll_timeout(&self) -> Option<Instant> {
        self.deadline
    }
    /// Time passed; true when the robot must be stopped now.
    pub fn on_timeout(&mut self, now: Instant) -> bool {
        match self.deadline {
            Some(d) if now >= d => {
                self.deadline = None;
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stops_once_after_the_last_command() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut w = CmdVelWatchdog::new(CMD_VEL_TIMEOUT);
        assert_eq!(w.poll_timeout(), None);
        assert!(!w.on_timeout(ms(10_000)));
        w.on_command(ms(0));
        w.on_command(ms(500));
        assert_eq!(w.poll_timeout(), Some(ms(1100)));
        assert!(!w.on_timeout(ms(1099)));
        assert!(w.on_timeout(ms(1100)));
        assert!(!w.on_timeout(ms(1200)));
        assert_eq!(w.poll_timeout(), None);
    }
}
