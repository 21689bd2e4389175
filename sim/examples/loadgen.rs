//! Load generator: N clients on a simulator's TCP port (factory mode), each doing what an
//! ARIA client does: handshake, OPEN, ENABLE, then VEL/RVEL every 500 ms while reading SIPs.
//!
//! `cargo run --release -p p3d-sim --example loadgen -- 127.0.0.1:8200 100 70`
//! (address, clients, seconds): every client on that port (`p3d sim --factory`). With a
//! fourth argument `ports`, client k connects to port + k (`p3d sim --robots N`). Prints the
//! SIPs received per client per second: the mean, and the lowest and highest client's.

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
    let ports = args.next().is_some_and(|a| a == "ports");
    let addr_of = |k: usize| -> String {
        if !ports {
            return addr.clone();
        }
        let (host, port) = addr.rsplit_once(':').unwrap_or((&addr, "8101"));
        let port: usize = port.parse().unwrap_or(8101);
        format!("{host}:{}", port + k)
    };
    let tasks: Vec<_> = (0..n)
        .map(|k| tokio::spawn(client(addr_of(k), seconds)))
        .collect();
    let mut each = Vec::with_capacity(n);
    for t in tasks {
        each.push(t.await.unwrap_or(0));
    }
    let rate = |s: u64| s as f64 / seconds as f64;
    let total: u64 = each.iter().sum();
    println!(
        "{n} clients, {seconds} s: {:.2} SIPs per client per second (lowest {:.2}, highest {:.2})",
        total as f64 / n as f64 / seconds as f64,
        rate(each.iter().copied().min().unwrap_or(0)),
        rate(each.iter().copied().max().unwrap_or(0)),
    );
}
