//! A minimal scripted client for simulator tests: sends commands, collects packets.

#![allow(dead_code)]

use std::time::Duration;

use p3d_protocol::packet::{ServerPacket, Sip};
use p3d_protocol::{Command, FrameDecoder};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};

/// `n` PULSE commands back to back: more than a client may send in a second.
pub fn pulse_flood(n: usize) -> Vec<u8> {
    let pulse = Command::Pulse.to_bytes().unwrap();
    pulse
        .iter()
        .copied()
        .cycle()
        .take(pulse.len() * n)
        .collect()
}

pub struct Client<S> {
    pub stream: S,
    decoder: FrameDecoder,
    pub packets: Vec<ServerPacket>,
    pub parse_errors: usize,
    pub eof: bool,
}

impl<S: AsyncRead + AsyncWrite + Unpin> Client<S> {
    pub fn new(stream: S) -> Self {
        Self {
            stream,
            decoder: FrameDecoder::new(),
            packets: Vec::new(),
            parse_errors: 0,
            eof: false,
        }
    }

    pub async fn send(&mut self, cmd: Command) {
        let b = cmd.to_bytes().unwrap();
        self.stream.write_all(&b).await.unwrap();
    }

    pub async fn send_raw(&mut self, bytes: &[u8]) {
        self.stream.write_all(bytes).await.unwrap();
    }

    /// Reads whatever arrives within `d` (tokio time).
    pub async fn pump(&mut self, d: Duration) {
        let deadline = tokio::time::Instant::now() + d;
        let mut buf = [0u8; 4096];
        loop {
            match tokio::time::timeout_at(deadline, self.stream.read(&mut buf)).await {
                Err(_) => return,
                Ok(Ok(0)) | Ok(Err(_)) => {
                    self.eof = true;
                    return;
                }
                Ok(Ok(n)) => {
                    self.decoder.push(&buf[..n]);
                    while let Some(f) = self.decoder.next_frame() {
                        match ServerPacket::parse(f) {
                            Ok(p) => self.packets.push(p),
                            Err(_) => self.parse_errors += 1,
                        }
                    }
                }
            }
        }
    }

    /// Waits up to `d` for a packet matching `f`, keeping everything read.
    pub async fn wait_for(&mut self, d: Duration, f: impl Fn(&ServerPacket) -> bool) -> bool {
        let deadline = tokio::time::Instant::now() + d;
        let start = self.packets.len();
        while tokio::time::Instant::now() < deadline {
            if self.packets[start..].iter().any(&f) {
                return true;
            }
            self.pump(Duration::from_millis(20)).await;
            if self.eof {
                break;
            }
        }
        self.packets[start..].iter().any(&f)
    }

    pub async fn handshake(&mut self) {
        for (cmd, id) in [
            (Command::Pulse, 0u8),
            (Command::Sync1, 1),
            (Command::Sync2, 2),
        ] {
            self.send(cmd).await;
            assert!(
                self.wait_for(Duration::from_secs(1), |p| p.id() == id)
                    .await,
                "no reply to SYNC{id}"
            );
        }
        self.send(Command::Open).await;
    }

    pub fn sips(&self) -> Vec<&Sip> {
        self.packets
            .iter()
            .filter_map(|p| match p {
                ServerPacket::Sip(s) => Some(s),
                _ => None,
            })
            .collect()
    }

    pub fn last_sip(&self) -> Option<&Sip> {
        self.sips().last().copied()
    }
}
