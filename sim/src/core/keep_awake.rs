//! Keeping a rayon pool's other threads awake while a fleet steps flat out.
//!
//! A flat-out step of a crowd hands its sensing to every core, and is short (tens of µs).
//! Between two such steps rayon's idle threads go to sleep, so every hand-over pays the
//! wake-up of a sleeping thread (on a virtual machine, as long as the work handed over).
//! While steps keep coming, each other thread of the pool instead runs a job that takes any
//! pending work ([`rayon::yield_now`]) and otherwise spins; it ends when the simulation is
//! dropped or has not stepped for [`IDLE`].

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A keeper without a step for this long ends (the simulation paused, finished or slowed
/// to real time).
const IDLE: Duration = Duration::from_millis(2);

#[derive(Debug, Default)]
struct Shared {
    stop: AtomicBool,
    /// Keepers spawned and not ended.
    live: AtomicUsize,
    /// Keepers spinning on a thread other than the stepping one.
    running: AtomicUsize,
    steps: AtomicU64,
}

/// The keepers of one simulation.
#[derive(Debug, Default)]
pub(super) struct KeepAwake {
    shared: Arc<Shared>,
}

impl KeepAwake {
    /// A step is under way on this rayon thread: the pool's other threads are kept awake.
    pub(super) fn step(&self) {
        let s = &self.shared;
        s.steps.fetch_add(1, Ordering::Relaxed);
        let (Some(me), wanted) = (rayon::current_thread_index(), rayon::current_num_threads())
        else {
            return;
        };
        let wanted = wanted.saturating_sub(1);
        while s.live.load(Ordering::Relaxed) < wanted {
            s.live.fetch_add(1, Ordering::Relaxed);
            let shared = Arc::clone(s);
            rayon::spawn(move || keep(&shared, me));
        }
    }
}

impl Drop for KeepAwake {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
    }
}

fn keep(s: &Shared, stepper: usize) {
    // Taken up by the stepping thread itself (it waited in a join): nothing to keep awake.
    if rayon::current_thread_index() != Some(stepper) {
        s.running.fetch_add(1, Ordering::Relaxed);
        let mut seen = s.steps.load(Ordering::Relaxed);
        let mut since = Instant::now();
        while !s.stop.load(Ordering::Relaxed) {
            match rayon::yield_now() {
                Some(rayon::Yield::Executed) => {}
                Some(rayon::Yield::Idle) => std::hint::spin_loop(),
                None => break,
            }
            let now = s.steps.load(Ordering::Relaxed);
            if now != seen {
                seen = now;
                since = Instant::now();
            } else if since.elapsed() > IDLE {
                break;
            }
        }
        s.running.fetch_sub(1, Ordering::Relaxed);
    }
    s.live.fetch_sub(1, Ordering::Relaxed);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Polls `cond` for up to 10 s (the keepers are other threads); whether it came true.
    fn eventually(cond: impl Fn() -> bool) -> bool {
        for _ in 0..10_000 {
            if cond() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        false
    }

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool")
    }

    #[test]
    fn a_keeper_spins_on_the_other_thread_while_steps_come() {
        let pool = pool(2);
        let keep = KeepAwake::default();
        let shared = Arc::clone(&keep.shared);
        let running = || shared.running.load(Ordering::Relaxed);
        pool.install(|| {
            // The stepping thread stays busy, stepping.
            assert!(eventually(|| {
                keep.step();
                running() == 1
            }));
            // One keeper for the one other thread, however many steps ask.
            for _ in 0..1000 {
                keep.step();
            }
            assert!(shared.live.load(Ordering::Relaxed) <= 1);
            assert_eq!(running(), 1);
            // The pool still does work meanwhile: the keeper takes its share.
            let (a, b) = rayon::join(rayon::current_thread_index, rayon::current_thread_index);
            assert!(a.is_some() && b.is_some());
        });
        // Dropped with its simulation, the keeper ends.
        drop(keep);
        assert!(eventually(|| shared.live.load(Ordering::Relaxed) == 0));
        assert_eq!(running(), 0);
    }

    #[test]
    fn a_keeper_ends_when_the_steps_stop() {
        let pool = pool(2);
        let keep = KeepAwake::default();
        pool.install(|| {
            assert!(eventually(|| {
                keep.step();
                keep.shared.running.load(Ordering::Relaxed) == 1
            }));
            // Not dropped: no step for IDLE is enough.
            assert!(eventually(|| keep.shared.live.load(Ordering::Relaxed) == 0));
        });
    }

    #[test]
    fn outside_a_pool_or_alone_in_one_nothing_is_kept() {
        let keep = KeepAwake::default();
        keep.step();
        assert_eq!(keep.shared.live.load(Ordering::Relaxed), 0);
        let pool = pool(1);
        pool.install(|| keep.step());
        assert_eq!(keep.shared.live.load(Ordering::Relaxed), 0);
    }
}
