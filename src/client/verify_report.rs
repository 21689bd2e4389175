//! What `p3d replay --verify` reports: per connection, what matched, what differed and why.

use std::fmt;

/// Where in a session a command belongs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Section {
    /// SYNC, OPEN, CONFIG, BATTERYINFO, dislodge OPENs, CLOSEs of a robot left open.
    Handshake,
    /// Limits, PULSE and motion refresh.
    KeepAlive,
    /// Injected from the recorded application.
    Application,
    /// The clean close.
    Disconnect,
}

/// One difference between the client and the recording.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Difference {
    /// Seconds since the connection started.
    pub t_s: f64,
    /// "missing" (recorded, not sent by the client) or "extra" (sent, not recorded), or
    /// "end" (the session ended at a different time).
    pub kind: &'static str,
    /// The command, as text.
    pub command: String,
    /// Section.
    pub section: Section,
    /// A deliberate p3d behaviour, not a defect.
    pub intended: Option<&'static str>,
}

/// The result for one connection of the capture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConnectionReport {
    /// Connection number.
    pub conn: u32,
    /// Recorded client commands.
    pub recorded: usize,
    /// Commands the client sent in the replay.
    pub sent: usize,
    /// Recorded commands matched by the client's.
    pub matched: usize,
    /// The handshake commands are identical, byte for byte and in order.
    pub handshake_identical: bool,
    /// Handshake commands compared.
    pub handshake_commands: usize,
    /// Largest time offset of a matched handshake command, ms.
    pub handshake_max_offset_ms: f64,
    /// Largest time offset of a matched later command, ms.
    pub max_offset_ms: f64,
    /// Keep-alive commands sent one SIP earlier or later than recorded (matched within the
    /// tolerance; ARIA's 500 ms test on a SIP boundary is decided by jitter).
    pub shifted: usize,
    /// The tolerance after the handshake the commands were matched within
    /// ([`VerifyOptions::tolerance`](super::VerifyOptions::tolerance)), ms.
    pub tolerance_ms: f64,
    /// How the replayed session ended.
    pub outcome: String,
    /// The differences.
    pub differences: Vec<Difference>,
}

impl ConnectionReport {
    /// Differences that are not deliberate.
    pub fn unexpected(&self) -> impl Iterator<Item = &Difference> {
        self.differences.iter().filter(|d| d.intended.is_none())
    }
}

/// The result for a capture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct VerifyReport {
    /// Per connection.
    pub connections: Vec<ConnectionReport>,
}

impl VerifyReport {
    /// True when every handshake is identical and no difference is unexpected.
    pub fn passed(&self) -> bool {
        self.connections
            .iter()
            .all(|c| c.handshake_identical && c.unexpected().next().is_none())
    }
}

impl fmt::Display for VerifyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in &self.connections {
            writeln!(f, "connection {}: {}", c.conn, c.outcome)?;
            writeln!(
                f,
                "  handshake: {} ({} commands, max offset {:.1} ms)",
                if c.handshake_identical {
                    "identical byte for byte"
                } else {
                    "DIFFERS"
                },
                c.handshake_commands,
                c.handshake_max_offset_ms
            )?;
            writeln!(
                f,
                "  matched {} of {} recorded commands ({} sent), max offset after the handshake {:.1} ms",
                c.matched, c.recorded, c.sent, c.max_offset_ms
            )?;
            if c.shifted > 0 {
                writeln!(
                    f,
                    "  {} keep-alive command(s) one SIP off the recorded one (within the {} ms tolerance)",
                    c.shifted, c.tolerance_ms
                )?;
            }
            for d in &c.differences {
                write!(
                    f,
                    "  {:>9.3} s  {:7}  {:<28} {:?}",
                    d.t_s, d.kind, d.command, d.section
                )?;
                match d.intended {
                    Some(why) => writeln!(f, "  (intended: {why})")?,
                    None => writeln!(f)?,
                }
            }
        }
        write!(
            f,
            "verify: {}",
            if self.passed() {
                "PASS"
            } else {
                "differences found"
            }
        )
    }
}
