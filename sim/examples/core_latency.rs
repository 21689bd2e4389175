//! How long a cache line takes to go from one core to another and back, for reading the
//! two-core figures of `profile_step` (`INSTALL=1`): a fleet stepping flat out on two
//! cores hands work and poses between them every step, tens of µs apart, so its speed
//! follows this round trip. On this project's 2-core virtual machine it was 58-124 ns in
//! some spells and 382-491 ns in others (2026-12-25), as the host placed the two virtual
//! CPUs.
//!
//! `cargo run --release -p p3d-sim --example core_latency [ROUND_TRIPS]` (200,000 by
//! default). It needs two CPUs to run on, and says so otherwise: on one, the two threads
//! would take turns by the scheduler's time slice, milliseconds a round trip, and the
//! figure would say nothing about the cores.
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
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cpus < 2 {
        eprintln!("core_latency: this process may run on {cpus} CPU; it needs two");
        std::process::exit(2);
    }
    // One counter, written in turn: odd by this thread, even by the other.
    let line = Arc::new(AtomicU64::new(0));
    let other = {
        let line = Arc::clone(&line);
        std::thread::spawn(move || {
            for k in 0..n {
                wait_for(&line, 2 * k + 1);
                line.store(2 * k + 2, Ordering::Release);
            }
        })
    };
    let t = Instant::now();
    for k in 0..n {
        line.store(2 * k + 1, Ordering::Release);
        wait_for(&line, 2 * k + 2);
    }
    let ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
    if other.join().is_err() {
        eprintln!("core_latency: the other thread failed");
        std::process::exit(1);
    }
    println!("{n} round trips of a cache line between two threads: {ns:.0} ns each");
}

/// Spins until `line` holds `value`. A long wait (the other thread descheduled, the CPUs
/// busy with something else) gives the CPU away now and then, so it cannot spin away a
/// time slice the other thread needs.
fn wait_for(line: &AtomicU64, value: u64) {
    let mut spins = 0u32;
    while line.load(Ordering::Acquire) != value {
        spins += 1;
        if spins.is_multiple_of(100_000) {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}
