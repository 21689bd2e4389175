//! Load generator: N clients on a simulator's TCP port (factory mode), each doing what an
//! ARIA client does: handshake, OPEN, ENABLE, then VEL/RVEL every 500 ms while reading SIPs.
//!
//! `cargo run --release -p p3d-sim --example loadgen -- 127.0.0.1:8200 100 70`
//! (address, clients, seconds). Prints the SIPs received per client per second.

use std::time::Duration;

use p3d_protocol::{Command, FrameDecoder};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

async fn client(addr: String, seconds: u64) -> u64 {
    let Ok(mut s) = TcpStream::connect(&addr).await else {
        return 0;
    };
    let mut d = FrameDecoder::new();
    let mut buf = [0u8; 4096];
    let mut sips = 0u64;
    for c in [Command::Pulse, Command::Sync1, Command::Sync2] {
        let _ = s.write_all(&c.to_bytes().unwrap()).await;
        let _ = tokio::time::timeout(Duration::from_secs(1), s.read(&mut buf)).await;
    }
    for c in [Command::Open, Command::Enable(true)] {
        let _ = s.write_all(&c.to_bytes().unwrap()).await;
    }
    let end = tokio::time::Instant::now() + Duration::from_secs(seconds);
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    loop {
        tokio::select! {
            _ = tokio::time::sleep_until(end) => break,
            _ = tick.tick() => {
                let mut b = Command::Vel(100).to_bytes().unwrap().to_vec();
                b.extend_from_slice(&Command::RVel(45).to_bytes().unwrap());
                if s.write_all(&b).await.is_err() { break; }
            }
            n = s.read(&mut buf) => match n {
                Ok(0) | Err(_) => break,
                Ok(n) => {
                    d.push(&buf[..n]);
                    while let Some(f) = d.next_frame() {
                        if f.id == 0x32 { sips += 1; }
                    }
                }
            }
        }
    }
    let _ = s.write_all(&Command::Close.to_bytes().unwrap()).await;
    sips
}

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut args = std::env::args().skip(1);
    let addr = args.next().unwrap_or_else(|| "127.0.0.1:8101".into());
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100);
    let seconds: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(60);
    let tasks: Vec<_> = (0..n)
        .map(|_| tokio::spawn(client(addr.clone(), seconds)))
        .collect();
    let mut total = 0;
    for t in tasks {
        total += t.await.unwrap_or(0);
    }
    println!(
        "{n} clients, {seconds} s: {:.2} SIPs per client per second",
        total as f64 / n as f64 / seconds as f64
    );
}
