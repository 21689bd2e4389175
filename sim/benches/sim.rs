//! Simulator throughput: simulated seconds per wall second (the "× real time" figure).
//!
//! `cargo bench -p p3d-sim --bench sim`. Each iteration advances the simulation by one
//! simulated second (100 physics steps of 10 ms, 10 SIP cycles) with clients attached and
//! driving: every robot's session produces and encodes its SIPs and the output is drained,
//! as the server would send it. × real time = 1 s ÷ the time per iteration. The 100-robot
//! fleets run twice: their steps called from the bench's thread (one core), and from a rayon
//! pool's (the sensing on every core).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Isometry2, Vector2};
use p3d_protocol::Command;
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, generate, MapFile, World};
use p3d_sim::{SimConfig, SimCore};

fn world(name: &str) -> World {
    World::from_map(&MapFile::parse(bundled(name).unwrap()).unwrap())
}

/// A simulation with `n` robots, each driven by a client: handshake, OPEN, motors on, and a
/// circle (`vel` mm/s, `rvel` deg/s) that stays clear of the walls, so sonar, the collision
/// broad phase and odometry all work as they do while wall following.
/// The robots on a 1.5 m grid, or (`spawn`) where `p3d sim --robots n` puts them:
/// side by side on the free floor around the start, 0.62 m apart, every one an obstacle to
/// its neighbours' sonar and bodies.
fn setup_placed(world: World, n: usize, vel: i16, rvel: i16, spawn: bool) -> (SimCore, Vec<usize>) {
    let mut core = SimCore::new(
        SimConfig {
            step: 0.010,
            // Flat out: a fleet's sensing on every core.
            speed: 0.0,
            ..SimConfig::default()
        },
        world,
    );
    let start = core.world().start_pose();
    let robots: Vec<usize> = (0..n)
        .map(|k| {
            // Robots side by side on a 1.5 m grid (one per maze cell), all inside the world.
            let offset = Vector2::new(1500.0 * (k % 7) as f64, 1500.0 * (k / 7) as f64);
            let pose = Isometry2::new(start.translation.vector + offset, 0.0);
            let r = if spawn {
                core.add_robot(SessionKind::MobileSim, false)
            } else {
                core.add_robot_at(SessionKind::MobileSim, false, pose)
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
    (core, robots)
}

fn one_second(core: &mut SimCore, robots: &[usize], pulse: &[u8]) -> usize {
    let mut bytes = 0;
    for step in 0..100 {
        core.step();
        if step % 10 == 9 {
            for &r in robots {
                bytes += core.take_output(r).len();
                if step == 49 || step == 99 {
                    // The client's keep-alive, so the watchdog never trips.
                    core.feed(r, pulse);
                }
            }
        }
    }
    bytes
}

fn bench(c: &mut Criterion) {
    let pulse = Command::Pulse.to_bytes().unwrap();
    let maze = World::from_map(&generate::maze(1, 100, 100, 1500.0));
    eprintln!("maze: {} segments", maze.segments().len());
    let mut g = c.benchmark_group("simulated_second");
    g.throughput(Throughput::Elements(1));
    // In the maze the robot starts in the middle of a 1.5 m cell: a tight circle keeps it
    // there, ~380 mm from the walls at its closest.
    for (name, w, n, vel, rvel, spawn) in [
        (
            "1 robot, mapping-room",
            world("mapping-room"),
            1,
            300,
            30,
            false,
        ),
        ("1 robot, world3", world("world3"), 1, 300, 30, false),
        (
            "1 robot, maze 10k segments",
            maze.clone(),
            1,
            100,
            45,
            false,
        ),
        (
            "50 robots, box10m (most outside it)",
            world("box10m"),
            50,
            300,
            30,
            false,
        ),
        (
            "50 robots, maze 10k segments",
            maze.clone(),
            50,
            100,
            45,
            false,
        ),
        (
            "100 robots, maze 10k segments",
            maze.clone(),
            100,
            100,
            45,
            false,
        ),
        (
            "100 robots side by side, warehouse",
            world("warehouse"),
            100,
            100,
            45,
            true,
        ),
    ] {
        let (mut core, robots) = setup_placed(w, n, vel, rvel, spawn);
        g.bench_function(name, |b| {
            b.iter(|| black_box(one_second(&mut core, &robots, &pulse)))
        });
        // A fleet's step shares its sensing out over the cores (rayon) when it is called from
        // a thread of a rayon pool, as a program that runs a simulation flat out in one does.
        if n >= 100 {
            let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
            g.bench_function(format!("{name}, in a rayon pool"), |b| {
                b.iter(|| pool.install(|| black_box(one_second(&mut core, &robots, &pulse))))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
