//! What the handshake hands back: the actions it wants done, the connection it made, and
//! what it tried when it failed.

use std::fmt;
use std::time::Duration;

use p3d_protocol::packet::{ConfigPacket, RobotId};
use p3d_protocol::params::RobotParams;
use p3d_protocol::Command;

/// Something the handshake wants done on the link.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Action {
    /// Encode and send a command.
    Send(Command),
    /// Send raw bytes (the serial modem preamble).
    SendRaw(&'static [u8]),
    /// Flush what was written, then change the local baud rate (serial only). Bytes still
    /// buffered from before are garbage afterwards.
    SetBaud(u32),
}

/// What the robot told us during a successful handshake.
#[derive(Debug, Clone, PartialEq)]
pub struct Connected {
    /// SYNC2 identification.
    pub robot: RobotId,
    /// The CONFIG packet, if it arrived within the wait.
    pub config: Option<ConfigPacket>,
    /// Parameters chosen by the subclass (or given in the configuration).
    pub params: RobotParams,
    /// ARIA's simulator test: name "MobileSim" or CONFIG serial number "SIM".
    pub simulator: bool,
    /// Serial rate the link ended at.
    pub baud: Option<u32>,
    /// CONFIG was requested again at the end because it had not arrived.
    pub config_pending: bool,
    /// SYNC steps it took.
    pub tries: u32,
    /// From start to connected.
    pub elapsed: Duration,
}

/// What one handshake attempt (at one baud rate) did, for error messages.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Attempt {
    /// Serial rate, `None` on TCP.
    pub baud: Option<u32>,
    /// SYNC packets sent.
    pub syncs: u32,
    /// SYNC waits that ended without a packet.
    pub silent: u32,
    /// OPENs sent to dislodge a robot that may be connected but not open.
    pub dislodge_opens: u32,
    /// CLOSE sweeps over the five rates.
    pub close_sweeps: u32,
    /// CLOSEs sent to a robot that was still sending SIPs.
    pub closes: u32,
    /// Valid packets received.
    pub packets: u64,
    /// Bytes received.
    pub bytes: u64,
    /// Frames with a bad checksum.
    pub bad_checksums: u64,
    /// The robot answered the CLOSE sweep at this rate, so the attempt moved there.
    pub heard_at: Option<u32>,
    /// How long the attempt took.
    pub elapsed: Duration,
}

fn times(n: u32) -> String {
    match n {
        1 => "once".into(),
        2 => "twice".into(),
        n => format!("{n} times"),
    }
}

impl fmt::Display for Attempt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(b) = self.baud {
            write!(f, "at {b} baud ")?;
        }
        write!(
            f,
            "sent SYNC {} in {:.1} s",
            times(self.syncs),
            self.elapsed.as_secs_f64()
        )?;
        if self.dislodge_opens > 0 {
            write!(
                f,
                ", OPEN {} to dislodge a robot left connected",
                times(self.dislodge_opens)
            )?;
        }
        if self.close_sweeps > 0 {
            write!(
                f,
                ", CLOSE at all five baud rates {}",
                times(self.close_sweeps)
            )?;
        }
        if self.closes > 0 {
            write!(
                f,
                ", CLOSE {} to a robot still open from an earlier session",
                times(self.closes)
            )?;
        }
        if let Some(r) = self.heard_at {
            return write!(f, "; the robot answered the CLOSE sweep at {r} baud");
        }
        match (self.bytes, self.packets) {
            (0, _) => write!(f, "; nothing came back"),
            (b, 0) => write!(
                f,
                "; {b} bytes came back but no valid packet ({} bad checksums): wrong baud rate?",
                self.bad_checksums
            ),
            (b, p) => write!(f, "; {p} packets ({b} bytes) came back"),
        }
    }
}

/// Why the handshake failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HandshakeError {
    /// Nothing (or nothing valid) answered.
    #[error("no robot answered: {}", join(.attempts))]
    NoResponse {
        /// What was tried, one entry per baud rate.
        attempts: Vec<Attempt>,
    },
    /// The peer answered, but never completed SYNC0/SYNC1/SYNC2.
    #[error("the robot answered but never completed the SYNC handshake: {}", join(.attempts))]
    NoSync {
        /// What was tried.
        attempts: Vec<Attempt>,
    },
}

fn join(a: &[Attempt]) -> String {
    a.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; then ")
}

impl HandshakeError {
    /// What was tried.
    pub fn attempts(&self) -> &[Attempt] {
        match self {
            Self::NoResponse { attempts } | Self::NoSync { attempts } => attempts,
        }
    }
}
