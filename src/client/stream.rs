//! The link's one decoded stream: what the robot sent, decoded once by the task that owns
//! the link, for every consumer.
//!
//! The connection task ([`super::connection`]) decodes each chunk it reads once (in the
//! [`super::Session`]) and publishes through its `Publisher`:
//!
//! * the bytes, both ways, to the [`Recorder`] (the one consumer that needs them raw: a
//!   byte-exact capture), which writes them from a thread of its own;
//! * every decoded [`ServerPacket`], and the link's events (connected, end of input,
//!   closed), as [`Timed`] items to each [`Subscription`] (the live mapper, the browser view,
//!   a bridge): a bounded queue per subscriber, filled with `try_send`, so a subscriber that
//!   stops reading (a map snapshot on a slow disk) loses items, counted, and never delays the
//!   link;
//! * the latest [`super::RobotState`] on a `watch` (samples: the controller, the status
//!   line), and discrete robot events on a small bounded channel; see [`super::Robot`].
//!
//! Times are seconds on the recording's clock ([`p3d_protocol::capture::seconds`]): a
//! subscriber is given exactly the `t` that `p3d map` later reads from the recording, and
//! [`p3d_protocol::capture::for_each_frame`] reads a recording back into the same packets,
//! so live and offline consumers see the same stream.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use p3d_protocol::capture::{self, Direction};
use p3d_protocol::ServerPacket;
use tokio::sync::mpsc;

use super::record::Recorder;

/// Items a subscriber's queue holds before new ones are dropped (about ten minutes of a
/// 10 Hz robot's packets).
pub const SUBSCRIPTION_QUEUE: usize = 8192;

/// Something that happened to the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkEvent {
    /// A connection (number `conn`) was opened.
    Connected,
    /// The robot closed its side.
    Eof,
    /// The connection was closed (cleanly or lost).
    Closed,
}

impl LinkEvent {
    /// The event's name in a recording.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Connected => "connected",
            Self::Eof => "s2c_eof",
            Self::Closed => "closed",
        }
    }
}

/// One item of the stream.
// Nearly every item is a packet: boxing it would cost an allocation per item and save no
// memory.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum StreamItem {
    /// A link event.
    Link(LinkEvent),
    /// A packet the robot sent.
    Packet(ServerPacket),
}

/// An item with its time and connection.
#[derive(Debug, Clone, PartialEq)]
pub struct Timed {
    /// Seconds on the recording's clock.
    pub t: f64,
    /// Connection number (1 for the first; a reconnect counts up).
    pub conn: u32,
    /// What happened.
    pub item: StreamItem,
}

/// The publishing end of a subscription, given to the connection.
#[derive(Debug, Clone)]
pub struct Subscriber {
    tx: mpsc::Sender<Timed>,
    dropped: Arc<AtomicU64>,
}

/// The receiving end: a consumer of the stream.
#[derive(Debug)]
pub struct Subscription {
    rx: mpsc::Receiver<Timed>,
    dropped: Arc<AtomicU64>,
}

/// A subscription holding up to `capacity` items.
pub fn subscription(capacity: usize) -> (Subscriber, Subscription) {
    let (tx, rx) = mpsc::channel(capacity.max(1));
    let dropped = Arc::new(AtomicU64::new(0));
    (
        Subscriber {
            tx,
            dropped: dropped.clone(),
        },
        Subscription { rx, dropped },
    )
}

impl Subscription {
    /// The next item; `None` once the connection has ended for good and everything
    /// published was taken.
    pub async fn recv(&mut self) -> Option<Timed> {
        self.rx.recv().await
    }

    /// The next item if one is queued.
    pub fn try_recv(&mut self) -> Option<Timed> {
        self.rx.try_recv().ok()
    }

    /// Items this subscriber missed because its queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// Where a connection sends what it reads and writes.
#[derive(Debug, Default)]
pub struct Taps {
    /// The byte-exact capture.
    pub recorder: Option<Recorder>,
    /// Consumers of the decoded stream.
    pub subscribers: Vec<Subscriber>,
}

impl Taps {
    /// Only a recorder (or nothing).
    pub fn recorder(recorder: Option<Recorder>) -> Self {
        Self {
            recorder,
            subscribers: Vec::new(),
        }
    }
}

/// The connection task's publishing side (see the module doc).
#[derive(Debug)]
pub(crate) struct Publisher {
    start: Instant,
    recorder: Option<Recorder>,
    subscribers: Vec<Subscriber>,
    warned: bool,
}

impl Publisher {
    /// Times count from the recorder's start, or from `now` without one.
    pub(crate) fn new(taps: Taps, now: Instant) -> Self {
        Self {
            start: taps.recorder.as_ref().map_or(now, Recorder::start),
            recorder: taps.recorder,
            subscribers: taps.subscribers,
            warned: false,
        }
    }

    /// Whether anyone takes decoded packets.
    pub(crate) fn wants_packets(&self) -> bool {
        !self.subscribers.is_empty()
    }

    /// Bytes that went one way.
    pub(crate) fn bytes(&mut self, now: Instant, dir: Direction, conn: u32, bytes: &[u8]) {
        if let Some(r) = self.recorder.as_mut() {
            r.data(now, dir, conn, bytes);
        }
    }

    /// A packet decoded from bytes read at `now`.
    pub(crate) fn packet(&mut self, now: Instant, conn: u32, p: ServerPacket) {
        self.send(now, conn, StreamItem::Packet(p));
    }

    /// A link event.
    pub(crate) fn link(&mut self, now: Instant, conn: u32, ev: LinkEvent) {
        if let Some(r) = self.recorder.as_mut() {
            r.event(now, ev.as_str(), conn);
        }
        self.send(now, conn, StreamItem::Link(ev));
    }

    fn send(&mut self, now: Instant, conn: u32, item: StreamItem) {
        if self.subscribers.is_empty() {
            return;
        }
        let timed = Timed {
            t: capture::seconds(now.saturating_duration_since(self.start)),
            conn,
            item,
        };
        // A subscriber that went away is forgotten; one that is behind loses this item.
        self.subscribers
            .retain(|s| match s.tx.try_send(timed.clone()) {
                Ok(()) => true,
                Err(mpsc::error::TrySendError::Full(_)) => {
                    s.dropped.fetch_add(1, Ordering::Relaxed);
                    true
                }
                Err(mpsc::error::TrySendError::Closed(_)) => false,
            });
        if !self.warned
            && self
                .subscribers
                .iter()
                .any(|s| s.dropped.load(Ordering::Relaxed) > 0)
        {
            self.warned = true;
            tracing::warn!(
                "a consumer of the robot's packets is not keeping up: packets dropped for it"
            );
        }
    }

    /// Ends the recording (everything queued is written, up to the recorder's timeout).
    pub(crate) fn finish_recording(&mut self) {
        if let Some(r) = self.recorder.take() {
            r.finish();
        }
    }
}
