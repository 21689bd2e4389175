//! Transports: a serial port or a TCP socket, both just bytes (STYLE.md).
//!
//! [`Target`] parses what the user typed: a path (`/dev/ttyS0`, `./pty-link`) is a serial
//! port, anything else `host[:port]` over TCP with MobileSim's default port 8101.
//! [`Link`] is what the connection task needs from a byte stream: read, write, and (serial
//! only) change the baud rate. [`Connect`] opens a link, again on every reconnect.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod serial;
mod target;
mod tcp;

use std::future::Future;
use std::io;
use std::pin::Pin;
use std::task::{Context, Poll};

use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

pub use serial::open_serial;
pub use target::{Target, TargetError, DEFAULT_BAUD, DEFAULT_PORT};
pub use tcp::open_tcp;

/// A byte stream to a robot.
pub trait Link: AsyncRead + AsyncWrite + Unpin + Send + 'static {
    /// Changes the local baud rate (serial links). Write and flush first.
    fn set_baud(&mut self, baud: u32) -> io::Result<()> {
        let _ = baud;
        Err(io::Error::new(
            io::ErrorKind::Unsupported,
            "not a serial link",
        ))
    }
}

impl Link for tokio::net::TcpStream {}
impl Link for tokio::io::DuplexStream {}

impl Link for tokio_serial::SerialStream {
    fn set_baud(&mut self, baud: u32) -> io::Result<()> {
        tokio_serial::SerialPort::set_baud_rate(self, baud).map_err(io::Error::from)
    }
}

/// Opens links: once for the first connection and again for every reconnect.
pub trait Connect: Send + 'static {
    /// The link type.
    type Link: Link;
    /// Opens a link.
    fn connect(&mut self) -> impl Future<Output = io::Result<Self::Link>> + Send;
    /// What is connected to, for messages ("/dev/ttyUSB0", "localhost:8101").
    fn describe(&self) -> String;
    /// The serial rate the link opens at, `None` for TCP.
    fn serial_baud(&self) -> Option<u32> {
        None
    }
}

/// A link to a [`Target`]: TCP or serial.
#[derive(Debug)]
pub enum AnyLink {
    /// TCP.
    Tcp(tokio::net::TcpStream),
    /// Serial port.
    Serial(tokio_serial::SerialStream),
}

impl Link for AnyLink {
    fn set_baud(&mut self, baud: u32) -> io::Result<()> {
        match self {
            Self::Tcp(t) => t.set_baud(baud),
            Self::Serial(s) => s.set_baud(baud),
        }
    }
}

impl AsyncRead for AnyLink {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        match self.get_mut() {
            Self::Tcp(t) => Pin::new(t).poll_read(cx, buf),
            Self::Serial(s) => Pin::new(s).poll_read(cx, buf),
        }
    }
}

impl AsyncWrite for AnyLink {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        match self.get_mut() {
            Self::Tcp(t) => Pin::new(t).poll_write(cx, buf),
            Self::Serial(s) => Pin::new(s).poll_write(cx, buf),
        }
    }
    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        match self.get_mut() {
            Self::Tcp(t) => Pin::new(t).poll_flush(cx),
            Self::Serial(s) => Pin::new(s).poll_flush(cx),
        }
    }
    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        match self.get_mut() {
            Self::Tcp(t) => Pin::new(t).poll_shutdown(cx),
            Self::Serial(s) => Pin::new(s).poll_shutdown(cx),
        }
    }
}

/// Opens a [`Target`].
#[derive(Debug, Clone)]
pub struct TargetConnector {
    /// Where.
    pub target: Target,
    /// Serial rate (ignored for TCP).
    pub baud: u32,
}

impl Connect for TargetConnector {
    type Link = AnyLink;

    async fn connect(&mut self) -> io::Result<AnyLink> {
        match &self.target {
            Target::Tcp { host, port } => open_tcp(host, *port).await.map(AnyLink::Tcp),
            Target::Serial { path } => open_serial(path, self.baud).map(AnyLink::Serial),
        }
    }

    fn describe(&self) -> String {
        self.target.to_string()
    }

    fn serial_baud(&self) -> Option<u32> {
        matches!(self.target, Target::Serial { .. }).then_some(self.baud)
    }
}

/// A connector from a closure, for tests and embedding (e.g. `tokio::io::duplex` pairs).
pub struct FnConnector<F> {
    f: F,
    name: String,
    baud: Option<u32>,
}

impl<F> FnConnector<F> {
    /// Wraps `f`; `name` is used in messages, `baud` is `Some` for a serial-like link.
    pub fn new(name: impl Into<String>, baud: Option<u32>, f: F) -> Self {
        Self {
            f,
            name: name.into(),
            baud,
        }
    }
}

impl<F, Fut, L> Connect for FnConnector<F>
where
    F: FnMut() -> Fut + Send + 'static,
    Fut: Future<Output = io::Result<L>> + Send,
    L: Link,
{
    type Link = L;

    fn connect(&mut self) -> impl Future<Output = io::Result<L>> + Send {
        (self.f)()
    }

    fn describe(&self) -> String {
        self.name.clone()
    }

    fn serial_baud(&self) -> Option<u32> {
        self.baud
    }
}
