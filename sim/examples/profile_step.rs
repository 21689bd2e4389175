//! Runs one driven robot for many simulated seconds, for profilers:
//! `cargo build --release -p p3d-sim --example profile_step && perf record target/release/examples/profile_step`.
use p3d_protocol::Command;
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, SimCore};

fn main() {
    let seconds: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let w = if std::env::var_os("MAZE").is_some() {
        World::from_map(&p3d_sim::world::generate::maze(1, 100, 100, 1500.0))
    } else {
        World::from_map(&MapFile::parse(bundled("world3").unwrap()).unwrap())
    };
    let mut core = SimCore::new(SimConfig::default(), w);
    let r = core.add_robot(SessionKind::MobileSim, false);
    core.attach(r).unwrap();
    for c in [
        Command::Pulse,
        Command::Sync1,
        Command::Sync2,
        Command::Open,
        Command::Enable(true),
        Command::Vel(if std::env::var_os("MAZE").is_some() {
            100
        } else {
            300
        }),
        Command::RVel(if std::env::var_os("MAZE").is_some() {
            45
        } else {
            30
        }),
    ] {
        core.feed(r, &c.to_bytes().unwrap());
    }
    let pulse = Command::Pulse.to_bytes().unwrap();
    let t = std::time::Instant::now();
    let mut bytes = 0;
    for s in 0..seconds * 100 {
        core.step();
        if s % 10 == 9 {
            bytes += core.take_output(r).len();
        }
        if s % 50 == 0 {
            core.feed(r, &pulse);
        }
    }
    let e = t.elapsed().as_secs_f64();
    let rb = core.robot(r).unwrap();
    println!(
        "stalled {} collisions {} pose {:?}",
        rb.stalled(),
        rb.collisions,
        rb.true_pose.translation.vector
    );
    println!(
        "{seconds} simulated s in {e:.3} s: {:.0}x real time, {bytes} bytes",
        seconds as f64 / e
    );
}
