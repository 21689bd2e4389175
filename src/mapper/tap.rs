//! Giving a live session's bytes to a [`super::MapBuilder`] exactly as they are recorded.
//!
//! The client's [`crate::client::Recorder`] writes capture lines to any writer. [`TapWriter`]
//! is such a writer: it passes every line on to a channel (and to a file, when recording),
//! so the mapper consumes the very records a later `p3d map RECORDING` will read.

use std::io::{self, Write};

use p3d_protocol::capture::{Capture, Record};
use tokio::sync::mpsc::UnboundedSender;

/// A writer that splits capture lines off to a channel, optionally also writing them on.
pub struct TapWriter {
    inner: Option<Box<dyn Write + Send>>,
    tx: UnboundedSender<Record>,
    pending: Vec<u8>,
}

impl TapWriter {
    /// Sends every complete line's record to `tx`; writes everything to `inner` as well.
    pub fn new(tx: UnboundedSender<Record>, inner: Option<Box<dyn Write + Send>>) -> Self {
        Self {
            inner,
            tx,
            pending: Vec::new(),
        }
    }
}

impl Write for TapWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if let Some(w) = self.inner.as_mut() {
            w.write_all(buf)?;
        }
        self.pending.extend_from_slice(buf);
        while let Some(nl) = self.pending.iter().position(|b| *b == b'\n') {
            let line: Vec<u8> = self.pending.drain(..=nl).collect();
            if let Ok(text) = std::str::from_utf8(&line) {
                for r in Capture::parse_jsonl(text).records {
                    // A closed receiver means nobody maps any more: keep recording.
                    let _ = self.tx.send(r);
                }
            }
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        match self.inner.as_mut() {
            Some(w) => w.flush(),
            None => Ok(()),
        }
    }
}

/// Feeds every record from `rx` into `builder` until the sender side is gone (the session
/// ended and the recorder was dropped), then returns the builder.
pub async fn feed_until_closed(
    mut rx: tokio::sync::mpsc::UnboundedReceiver<Record>,
    mut builder: super::MapBuilder,
) -> super::MapBuilder {
    while let Some(r) = rx.recv().await {
        if let Record::Data(d) = r {
            builder.on_record(&d);
        }
    }
    builder
}
