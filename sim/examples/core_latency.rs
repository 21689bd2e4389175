//! How long a cache line takes to go from one core to another and back, for reading the
//! two-core figures of `profile_step` (`INSTALL=1`): a fleet stepping flat out on two
//! cores hands work and poses between them every step, tens of µs apart, so its speed
//! follows this round trip. On this project's 2-core virtual machine it was 70-125 ns in
//! some spells and about 450 ns in others, as the host placed the two virtual CPUs.
//!
//! `cargo run --release -p p3d-sim --example core_latency [ROUND_TRIPS]`
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

fn main() {
    let n: u64 = match std::env::args().nth(1) {
        None => 200_000,
        Some(s) => match s.parse() {
            Ok(n) if n > 0 => n,
            _ => {
                eprintln!("core_latency: {s:?} is not a positive count of round trips");
                std::process::exit(2);
            }
        },
    };
    // One counter, written in turn: odd by this thread, even by the other.
    let line = Arc::new(AtomicU64::new(0));
    let other = {
        let line = Arc::clone(&line);
        std::thread::spawn(move || {
            for k in 0..n {
                while line.load(Ordering::Acquire) != 2 * k + 1 {
                    std::hint::spin_loop();
                }
                line.store(2 * k + 2, Ordering::Release);
            }
        })
    };
    let t = Instant::now();
    for k in 0..n {
        line.store(2 * k + 1, Ordering::Release);
        while line.load(Ordering::Acquire) != 2 * k + 2 {
            std::hint::spin_loop();
        }
    }
    let ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
    if other.join().is_err() {
        eprintln!("core_latency: the other thread failed");
        std::process::exit(1);
    }
    println!("{n} round trips of a cache line between two threads: {ns:.0} ns each");
}
