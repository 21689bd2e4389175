//! Runs driven robots for many simulated seconds, for profilers:
//! `cargo build --release -p p3d-sim --example profile_step && perf record target/release/examples/profile_step [SECONDS]`.
//!
//! `ROBOTS=N` drives a fleet of N placed as `p3d sim --robots N` places them (in `warehouse`
//! unless `WORLD` names another world); `MAZE=1` one robot in a 10k-segment maze; else one
//! robot in world3. `GRID=1` puts the fleet on a 1.5 m grid instead (the `sim` bench's maze
//! layout, with `MAZE=1`). The simulation runs flat out; `INSTALL=1` runs the steps on a rayon
//! pool's thread (a fleet's sensing then goes on every core), `SPEED=1` as at real time (one
//! core); `COMPAT=mobilesim` as `p3d sim --compat mobilesim`. It prints a hash of every byte the clients were sent, to compare two builds.
use p3d_protocol::Command;
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, SimCore};

fn main() {
    let seconds: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let fleet: usize = match std::env::var("ROBOTS") {
        Ok(s) => s
            .parse()
            .unwrap_or_else(|_| refuse(&format!("ROBOTS={s}: not a count"))),
        Err(_) => 1,
    };
    let maze = std::env::var_os("MAZE").is_some();
    let name = std::env::var("WORLD").unwrap_or_else(|_| {
        if fleet > 1 {
            "warehouse".into()
        } else {
            "world3".into()
        }
    });
    let w = if maze {
        World::from_map(&p3d_sim::world::generate::maze(1, 100, 100, 1500.0))
    } else {
        let text = bundled(&name)
            .unwrap_or_else(|| refuse(&format!("WORLD={name}: no such bundled world")));
        World::from_map(
            &MapFile::parse(text).unwrap_or_else(|e| refuse(&format!("WORLD={name}: {e}"))),
        )
    };
    // Flat out (a fleet's sensing on every core); SPEED=1: as at real time, on one.
    let speed: f64 = match std::env::var("SPEED") {
        Ok(s) => s
            .parse()
            .unwrap_or_else(|_| refuse(&format!("SPEED={s}: not a number"))),
        Err(_) => 0.0,
    };
    // COMPAT=mobilesim: as `p3d sim --compat mobilesim` (MobileSim's one-ray sonar and
    // 100 ms updates).
    let base = match std::env::var("COMPAT").as_deref() {
        Ok("mobilesim") => SimConfig::mobilesim(),
        Ok("") | Err(_) => SimConfig::default(),
        Ok(other) => refuse(&format!("COMPAT={other}: the only one is mobilesim")),
    };
    let steps_per_s = (1.0 / base.step).round().max(1.0) as usize;
    let mut core = SimCore::new(SimConfig { speed, ..base }, w);
    let (vel, rvel) = if maze || fleet > 1 {
        (100, 45)
    } else {
        (300, 30)
    };
    let grid = std::env::var_os("GRID").is_some();
    let start = core.world().start_pose();
    let robots: Vec<usize> = (0..fleet)
        .map(|k| {
            // GRID=1: on a 1.5 m grid, 7 a row, as the `sim` bench places them (one per
            // maze cell).
            let r = if grid {
                let offset =
                    nalgebra::Vector2::new(1500.0 * (k % 7) as f64, 1500.0 * (k / 7) as f64);
                let pose = nalgebra::Isometry2::new(start.translation.vector + offset, 0.0);
                core.add_robot_at(SessionKind::MobileSim, false, pose)
            } else {
                core.add_robot(SessionKind::MobileSim, false)
            };
            core.attach(r).unwrap();
            for c in [
                Command::Pulse,
                Command::Sync1,
                Command::Sync2,
                Command::Open,
                Command::Enable(true),
                Command::Vel(vel),
                Command::RVel(rvel),
            ] {
                core.feed(r, &c.to_bytes().unwrap());
            }
            r
        })
        .collect();
    let pulse = Command::Pulse.to_bytes().unwrap();
    let t = std::time::Instant::now();
    let mut bytes = 0;
    // FNV-1a of every byte sent, to compare two builds' output.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut run = || {
        // Output taken every 100 ms, a pulse every 500 ms.
        let (sip, pulse_every) = ((steps_per_s / 10).max(1), (steps_per_s / 2).max(1));
        for s in 0..seconds * steps_per_s {
            core.step();
            for &r in &robots {
                if s % sip == sip - 1 {
                    let out = core.take_output(r);
                    bytes += out.len();
                    for &b in out.iter() {
                        hash = (hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
                    }
                }
                if s % pulse_every == 0 {
                    core.feed(r, &pulse);
                }
            }
        }
    };
    if std::env::var_os("INSTALL").is_some() {
        rayon::ThreadPoolBuilder::new()
            .build()
            .unwrap()
            .install(run);
    } else {
        run();
    }
    let e = t.elapsed().as_secs_f64();
    let collisions: u64 = robots
        .iter()
        .map(|&r| core.robot(r).unwrap().collisions)
        .sum();
    let stalled = robots
        .iter()
        .filter(|&&r| core.robot(r).unwrap().stalled())
        .count();
    println!("{fleet} robots: {stalled} stalled now, {collisions} collisions");
    println!(
        "{seconds} simulated s in {e:.3} s: {:.0}x real time, {bytes} bytes, output hash {hash:016x}",
        seconds as f64 / e
    );
}

/// A clear message and exit status 2 for an environment variable it cannot use.
fn refuse(why: &str) -> ! {
    eprintln!("profile_step: {why}");
    std::process::exit(2)
}
