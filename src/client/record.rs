//! `--record FILE`: a byte-exact capture in the shared JSON-lines format, one line per read
//! or write.
//!
//! The link task only formats a line and queues it; a thread of the recorder's own writes
//! and flushes it (whenever its queue runs empty, so a crash leaves a readable prefix). A
//! slow or stuck disk therefore never delays the robot link: the queue holds
//! [`QUEUE_LINES`] lines (about two hours of a 10 Hz session), and beyond that lines are
//! dropped and counted, with a warning, rather than the link waiting. [`Recorder::inline`]
//! writes on the caller's thread instead, for in-process runs on paused time where nothing
//! real waits and every line must be kept (`p3d demo`).

use std::fs::File;
use std::io::{self, Write};
use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use p3d_protocol::capture::{data_line, event_line, Direction};

/// Lines queued for the writer thread before new ones are dropped.
pub const QUEUE_LINES: usize = 65_536;
/// How long the end of a session waits for the writer thread to write what is queued.
pub const FINISH_TIMEOUT: Duration = Duration::from_secs(5);

enum Sink {
    /// Written on the caller's thread.
    Inline(Box<dyn Write + Send>),
    /// Queued for the writer thread.
    Thread {
        tx: mpsc::SyncSender<String>,
        done: mpsc::Receiver<()>,
    },
    /// Stopped (a write failed).
    Off,
}

/// Writes capture lines. A write error stops the recording (with one warning), never the
/// robot link.
pub struct Recorder {
    sink: Sink,
    start: Instant,
    dropped: u64,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("active", &!matches!(self.sink, Sink::Off))
            .field("dropped", &self.dropped)
            .finish()
    }
}

/// Writes one line and its newline.
fn write_line(out: &mut dyn Write, line: &str) -> io::Result<()> {
    out.write_all(line.as_bytes())?;
    out.write_all(b"\n")
}

impl Recorder {
    /// Creates (truncates) `path`; times count from `start`.
    pub fn create(path: &Path, start: Instant) -> io::Result<Self> {
        Ok(Self::new(Box::new(File::create(path)?), start))
    }

    /// Records into any writer, from a thread of its own (see the module doc).
    pub fn new(mut out: Box<dyn Write + Send>, start: Instant) -> Self {
        let (tx, rx) = mpsc::sync_channel::<String>(QUEUE_LINES);
        let (done_tx, done) = mpsc::sync_channel(1);
        let spawned = std::thread::Builder::new()
            .name("p3d-recorder".into())
            .spawn(move || {
                let mut failed = false;
                while let Ok(first) = rx.recv() {
                    if failed {
                        continue;
                    }
                    // Write what is queued, then flush once.
                    let mut r = write_line(out.as_mut(), &first);
                    while r.is_ok() {
                        match rx.try_recv() {
                            Ok(l) => r = write_line(out.as_mut(), &l),
                            Err(_) => break,
                        }
                    }
                    if let Err(e) = r.and_then(|_| out.flush()) {
                        tracing::warn!(error = %e, "recording stopped: cannot write the capture file");
                        failed = true;
                    }
                }
                drop(out);
                let _ = done_tx.send(());
            });
        let sink = match spawned {
            Ok(_) => Sink::Thread { tx, done },
            Err(e) => {
                tracing::warn!(error = %e, "recording on the link's thread: no thread for it");
                // The thread never started; `out` went with its closure.
                Sink::Off
            }
        };
        Self {
            sink,
            start,
            dropped: 0,
        }
    }

    /// Records into `out` on the caller's thread, flushing every line: for in-process runs
    /// on paused time, where the link has nothing to wait for and no line may be dropped.
    pub fn inline(out: Box<dyn Write + Send>, start: Instant) -> Self {
        Self {
            sink: Sink::Inline(out),
            start,
            dropped: 0,
        }
    }

    fn line(&mut self, line: String) {
        match &mut self.sink {
            Sink::Inline(out) => {
                if let Err(e) = write_line(out.as_mut(), &line).and_then(|_| out.flush()) {
                    tracing::warn!(error = %e, "recording stopped: cannot write the capture file");
                    self.sink = Sink::Off;
                }
            }
            Sink::Thread { tx, .. } => match tx.try_send(line) {
                Ok(()) => {}
                Err(mpsc::TrySendError::Full(_)) => {
                    if self.dropped == 0 {
                        tracing::warn!(
                            "the capture file is not keeping up: recording lines dropped"
                        );
                    }
                    self.dropped += 1;
                }
                Err(mpsc::TrySendError::Disconnected(_)) => self.sink = Sink::Off,
            },
            Sink::Off => {}
        }
    }

    fn t(&self, now: Instant) -> f64 {
        p3d_protocol::capture::seconds(now.saturating_duration_since(self.start))
    }

    /// Where the recording's clock starts.
    pub fn start(&self) -> Instant {
        self.start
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

    /// Lines dropped because the writer fell behind.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Ends the recording: waits up to [`FINISH_TIMEOUT`] for the queued lines to be
    /// written. Returns whether everything recorded was written.
    pub fn finish(mut self) -> bool {
        self.close()
    }

    fn close(&mut self) -> bool {
        let complete = match std::mem::replace(&mut self.sink, Sink::Off) {
            Sink::Thread { tx, done } => {
                drop(tx);
                match done.recv_timeout(FINISH_TIMEOUT) {
                    Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => true,
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        tracing::warn!(
                            "the capture file did not take the session's last lines in {} s",
                            FINISH_TIMEOUT.as_secs()
                        );
                        false
                    }
                }
            }
            Sink::Inline(mut out) => out.flush().is_ok(),
            Sink::Off => true,
        };
        if self.dropped > 0 {
            tracing::warn!(
                dropped = self.dropped,
                "the recording is incomplete: lines were dropped while the disk was slow"
            );
        }
        complete && self.dropped == 0
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.close();
    }
}
