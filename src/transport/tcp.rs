//! TCP: MobileSim and serial-to-Ethernet bridges (protocol.md §2.1). No delay, as ARIA.

use std::io;

use tokio::net::TcpStream;

/// Connects to `host:port` with TCP_NODELAY.
pub async fn open_tcp(host: &str, port: u16) -> io::Result<TcpStream> {
    let s = TcpStream::connect((host, port)).await?;
    s.set_nodelay(true)?;
    Ok(s)
}
