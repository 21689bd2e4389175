//! World query throughput: laser-like rays, sonar-like cones (30 deg, 5 m) and one robot physics
//! step (16 sonar cones + 181 laser rays + 1 body collision check), in the largest bundled world and
//! in a generated 10 201-segment maze.
//!
//! Run: `cargo bench -p p3d-sim --bench raycast`. Throughput is per query (elements/s) or per step.
//! `cone_cast` takes angles (two `sin_cos` per call); `beam_cast` takes a rotation and a prepared
//! [`Beam`], which is how the simulator should cast its fixed sonar ring (the robot step does so).

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};
use p3d_sim::world::{bundled, bundled_names, generate, Beam, MapFile, World};
use rand::{Rng, SeedableRng};
/// The P3-DX sonar ring (x mm, y mm, heading deg), from the embedded parameter file.
fn sonars() -> Vec<(f64, f64, f64)> {
    p3d_protocol::params::RobotParams::p3dx()
        .sonar
        .iter()
        .map(|u| (u.x_mm, u.y_mm, u.heading_deg))
        .collect()
}

const BODY: [(f64, f64); 8] = [
    (210.0, -130.0),
    (210.0, 130.0),
    (150.0, 212.5),
    (-240.0, 212.5),
    (-301.0, 130.0),
    (-301.0, -130.0),
    (-240.0, -212.5),
    (150.0, -212.5),
];

const SONAR_HALF_WIDTH: f64 = 15.0 * PI / 180.0;
const SONAR_RANGE: f64 = 5000.0;
const LASER_RANGE: f64 = 8000.0;

/// The largest bundled world by segment count, and the 10k maze.
fn worlds() -> Vec<(String, World)> {
    let largest = bundled_names()
        .filter_map(|n| Some((n, World::from_map(&MapFile::parse(bundled(n)?).ok()?))))
        .max_by_key(|(_, w)| w.segments().len())
        .map(|(n, w)| (n.to_owned(), w));
    let maze = World::from_map(&generate::maze(1, 100, 100, 1500.0));
    largest
        .into_iter()
        .chain([(format!("maze{}", maze.segments().len()), maze)])
        .collect()
}

/// Robot poses spread over the world, clear of walls (where a real robot could be).
fn poses(world: &World, n: usize) -> Vec<Isometry2<f64>> {
    let b = world.bounds();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let p = Point2::new(
            rng.random_range(b.min.x..b.max.x),
            rng.random_range(b.min.y..b.max.y),
        );
        let inside = (0..4).all(|k| {
            world
                .ray_cast(p, f64::from(k) * PI / 2.0, f64::INFINITY)
                .is_some()
        });
        if inside && world.nearest_surface(p, 350.0).is_none() {
            out.push(Isometry2::new(p.coords, rng.random_range(-PI..PI)));
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    for (name, world) in worlds() {
        let poses = poses(&world, 1024);
        let mut group = c.benchmark_group(format!("world/{name}"));
        group.throughput(Throughput::Elements(poses.len() as u64));
        group.bench_function("ray_cast_8m", |b| {
            b.iter(|| {
                for p in &poses {
                    let o: Point2<f64> = p.translation.vector.into();
                    black_box(world.ray_cast(o, p.rotation.angle(), LASER_RANGE));
                }
            });
        });
        group.bench_function("cone_cast_30deg_5m", |b| {
            b.iter(|| {
                for p in &poses {
                    let o: Point2<f64> = p.translation.vector.into();
                    black_box(world.cone_cast(
                        o,
                        p.rotation.angle(),
                        SONAR_HALF_WIDTH,
                        SONAR_RANGE,
                    ));
                }
            });
        });
        let beam = Beam::new(SONAR_HALF_WIDTH, SONAR_RANGE);
        group.bench_function("beam_cast_30deg_5m", |b| {
            b.iter(|| {
                for p in &poses {
                    black_box(world.beam_cast(p.translation.vector.into(), p.rotation, &beam));
                }
            });
        });
        group.finish();

        let mut group = c.benchmark_group(format!("robot_step/{name}"));
        group.throughput(Throughput::Elements(1));
        let rig = Rig::p3dx();
        let mut k = 0usize;
        group.bench_function("16_cones_181_rays_1_collision", |b| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                let pose = poses.get(k).copied().unwrap_or_else(Isometry2::identity);
                black_box(robot_step(&world, &rig, &pose))
            });
        });
        group.bench_function("16_cones", |b| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                let pose = poses.get(k).copied().unwrap_or_else(Isometry2::identity);
                black_box(sonar_ring(&world, &rig, &pose))
            });
        });
        group.finish();
    }
}

/// Sensor geometry in the robot frame, with the trigonometry done once as a simulator would.
struct Rig {
    beam: Beam,
    sonars: Vec<Isometry2<f64>>,
    laser: Vec<UnitComplex<f64>>,
}

impl Rig {
    fn p3dx() -> Rig {
        Rig {
            beam: Beam::new(SONAR_HALF_WIDTH, SONAR_RANGE),
            sonars: sonars()
                .iter()
                .map(|&(x, y, h)| Isometry2::new(Vector2::new(x, y), h.to_radians()))
                .collect(),
            laser: (0..181)
                .map(|k| UnitComplex::new((f64::from(k) - 90.0).to_radians()))
                .collect(),
        }
    }
}

fn sonar_ring(world: &World, rig: &Rig, pose: &Isometry2<f64>) -> f64 {
    rig.sonars
        .iter()
        .map(|s| {
            let at = pose * s;
            world
                .beam_cast(at.translation.vector.into(), at.rotation, &rig.beam)
                .map_or(SONAR_RANGE, |hit| hit.distance)
        })
        .sum()
}

fn robot_step(world: &World, rig: &Rig, pose: &Isometry2<f64>) -> (f64, f64, bool) {
    let sonar = sonar_ring(world, rig, pose);
    let o: Point2<f64> = pose.translation.vector.into();
    let laser: f64 = rig
        .laser
        .iter()
        .map(|d| {
            world
                .ray_cast_heading(o, pose.rotation * d, LASER_RANGE)
                .map_or(LASER_RANGE, |h| h.distance)
        })
        .sum();
    let th = pose.rotation.angle();
    let ahead = Isometry2::new(
        pose.translation.vector + Vector2::new(th.cos(), th.sin()) * 5.0,
        th,
    );
    let body: Vec<Point2<f64>> = BODY
        .iter()
        .map(|&(x, y)| ahead.transform_point(&Point2::new(x, y)))
        .collect();
    (sonar, laser, world.intersects_polygon(&body))
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
