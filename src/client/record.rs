//! `--record FILE`: a byte-exact capture in the shared JSON-lines format, one line per read
//! or write, flushed as it goes so a crash leaves a readable prefix.

use std::fs::File;
use std::io::{self, Write};
use std::path::Path;
use std::time::Instant;

use p3d_protocol::capture::{data_line, event_line, Direction};

/// Writes capture lines. A write error stops the recording (with one warning), never the
/// robot link.
pub struct Recorder {
    out: Option<Box<dyn Write + Send>>,
    start: Instant,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("active", &self.out.is_some())
            .finish()
    }
}

impl Recorder {
    /// Creates (truncates) `path`; times count from `start`.
    pub fn create(path: &Path, start: Instant) -> io::Result<Self> {
        Ok(Self::new(Box::new(File::create(path)?), start))
    }

    /// Records into any writer.
    pub fn new(out: Box<dyn Write + Send>, start: Instant) -> Self {
        Self {
            out: Some(out),
            start,
        }
    }

    fn line(&mut self, line: String) {
        let Some(out) = self.out.as_mut() else { return };
        let r = out
            .write_all(line.as_bytes())
            .and_then(|_| out.write_all(b"\n"))
            .and_then(|_| out.flush());
        if let Err(e) = r {
            tracing::warn!(error = %e, "recording stopped: cannot write the capture file");
            self.out = None;
        }
    }

    fn t(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.start).as_secs_f64()
    }

    /// Bytes that went one way.
    pub fn data(&mut self, now: Instant, dir: Direction, conn: u32, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        let l = data_line(self.t(now), dir, conn, bytes);
        self.line(l);
    }

    /// A connection event ("connected", "s2c_eof", "closed").
    pub fn event(&mut self, now: Instant, ev: &str, conn: u32) {
        let l = event_line(self.t(now), ev, conn);
        self.line(l);
    }
}
