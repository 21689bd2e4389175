//! Sonar readings integrated per second, per mapping method, at 50 mm cells.
//!
//! The readings come from a robot doing a random walk over a 20 m x 20 m area with the P3-DX's
//! 16 sonars (ARIA `p3dx.p` geometry); ranges are uniform in 200..5000 mm with one reading in
//! ten at max range (no echo), a mix like a robot in a large room. The map persists across
//! iterations, so after warm-up the tiles exist and the numbers are steady-state update cost.
//!
//! Two groups run the same benchmarks: `integrate-cpu` measures the benchmark thread's on-CPU
//! time (Linux `/proc/thread-self/schedstat`; wall time elsewhere), which is what "readings
//! per second on one core" means on a shared machine; `integrate-wall` is criterion's usual
//! wall-clock time, lower whenever other processes compete for the cores.
//!
//! A third group, `builder-cpu`, measures the whole pipeline a live map runs: frame decoding,
//! SIP parsing, odometry, reading timing, the artefact detector, the multipath test and the
//! update, on a 10-minute `p3d demo` session with the realistic sonar (beam model) and on
//! the real MobileSim recording of world1 (ray model); throughput in readings integrated.
//!
//! Run: `cargo bench --bench mapping` (or `-- integrate-cpu` for one group).

use std::hint::black_box;

use std::time::Instant;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Isometry2, Vector2};
use p3d::mapping::{
    BayesConfig, BayesUpdater, BeamUpdater, DempsterShaferConfig, DempsterShaferUpdater,
    GridGeometry, HimmConfig, HimmUpdater, LogOddsConfig, LogOddsUpdater, MapUpdater, ScanReading,
    SonarObservation, SonarScan, ThesisConfig, ThesisUpdater,
};

/// The P3-DX sonar ring (x mm, y mm, heading deg), from the embedded parameter file.
fn sonars() -> Vec<(f64, f64, f64)> {
    p3d_protocol::params::RobotParams::p3dx()
        .sonar
        .iter()
        .map(|u| (u.x_mm, u.y_mm, u.heading_deg))
        .collect()
}
const MAX_RANGE: f64 = 5000.0;
const SWEEPS: usize = 256;

/// On-CPU time of the calling thread in nanoseconds, if the kernel reports it.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace()
        .next()?
        .parse()
        .ok()
        .filter(|&ns| ns > 0)
}

/// Criterion measurement of the benchmark thread's CPU time (falls back to wall time). The
/// kernel updates the counter at scheduler ticks, so each sample may be off by a few ms;
/// samples here last hundreds of ms.
struct ThreadCpuTime {
    wall: WallTime,
}

impl Measurement for ThreadCpuTime {
    type Intermediate = (Option<u64>, Instant);
    type Value = f64;

    fn start(&self) -> Self::Intermediate {
        (thread_cpu_ns(), Instant::now())
    }

    fn end(&self, (cpu0, t0): Self::Intermediate) -> f64 {
        match (cpu0, thread_cpu_ns()) {
            (Some(a), Some(b)) if b >= a => (b - a) as f64,
            _ => t0.elapsed().as_nanos() as f64,
        }
    }

    fn add(&self, a: &f64, b: &f64) -> f64 {
        a + b
    }

    fn zero(&self) -> f64 {
        0.0
    }

    fn to_f64(&self, v: &f64) -> f64 {
        *v
    }

    fn formatter(&self) -> &dyn ValueFormatter {
        // Same unit (ns) as wall time, so the same formatting.
        self.wall.formatter()
    }
}

/// xorshift64*: deterministic, dependency-free.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Robot poses and their 16 readings each.
fn sweeps() -> Vec<(Isometry2<f64>, Vec<ScanReading>)> {
    let ring = sonars();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    (0..SWEEPS)
        .map(|_| {
            th += (rng.next_f64() - 0.5) * 0.6;
            x = (x + 80.0 * th.cos()).clamp(-10_000.0, 10_000.0);
            y = (y + 80.0 * th.sin()).clamp(-10_000.0, 10_000.0);
            let pose = Isometry2::new(Vector2::new(x, y), th);
            let readings = ring
                .iter()
                .enumerate()
                .map(|(i, &(sx, sy, sth))| {
                    let range = if rng.next_f64() < 0.1 {
                        MAX_RANGE
                    } else {
                        200.0 + 4800.0 * rng.next_f64()
                    };
                    let sensor = Isometry2::new(Vector2::new(sx, sy), sth.to_radians());
                    ScanReading {
                        sonar: i,
                        obs: SonarObservation::from_robot(&pose, &sensor, range, MAX_RANGE),
                    }
                })
                .collect();
            (pose, readings)
        })
        .collect()
}

fn bench_beam<M: Measurement, U: BeamUpdater>(
    c: &mut Criterion<M>,
    group: &str,
    name: &str,
    mut updater: U,
    obs: &[SonarObservation],
) {
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(obs.len() as u64));
    g.bench_function(name, |b| {
        b.iter(|| {
            for o in obs {
                updater.integrate(black_box(o));
            }
        })
    });
    g.finish();
}

fn integrate<M: Measurement>(c: &mut Criterion<M>, group: &str) {
    let sweeps = sweeps();
    let obs: Vec<SonarObservation> = sweeps
        .iter()
        .flat_map(|(_, r)| r.iter().map(|r| r.obs))
        .collect();
    let g = GridGeometry::default();
    bench_beam(
        c,
        group,
        "log-odds",
        LogOddsUpdater::new(g, LogOddsConfig::default()),
        &obs,
    );
    bench_beam(
        c,
        group,
        "bayes",
        BayesUpdater::new(g, BayesConfig::default()),
        &obs,
    );
    bench_beam(
        c,
        group,
        "dempster-shafer",
        DempsterShaferUpdater::new(g, DempsterShaferConfig::default()),
        &obs,
    );
    bench_beam(
        c,
        group,
        "himm",
        HimmUpdater::new(g, HimmConfig::default()),
        &obs,
    );
    // The thesis method works on whole sweeps (it needs sonars 7 and 8 together); its
    // throughput is reported in readings too (16 per sweep) for comparison.
    let mut thesis = ThesisUpdater::new(g, ThesisConfig::as_written());
    let mut grp = c.benchmark_group(group);
    grp.throughput(Throughput::Elements(obs.len() as u64));
    grp.bench_function("thesis", |b| {
        b.iter(|| {
            for (pose, readings) in &sweeps {
                thesis.integrate_scan(black_box(&SonarScan {
                    robot_pose: *pose,
                    compass_deg: None,
                    readings,
                }));
            }
            thesis.take_log().len()
        })
    });
    grp.finish();
}

/// Data records of a capture.
fn records(text: &str) -> Vec<p3d_protocol::capture::DataRecord> {
    p3d_protocol::capture::Capture::parse_jsonl(text)
        .records
        .into_iter()
        .filter_map(|r| match r {
            p3d_protocol::capture::Record::Data(d) => Some(d),
            _ => None,
        })
        .collect()
}

fn builder_cpu(c: &mut Criterion<ThreadCpuTime>) {
    let dir = std::env::temp_dir().join(format!("p3d-bench-mapping-{}", std::process::id()));
    let demo = p3d::demo::run_demo(&p3d::demo::DemoOptions {
        world: "world1".into(),
        out: dir.clone(),
        ..p3d::demo::DemoOptions::default()
    })
    .expect("demo session");
    let beam = records(&std::fs::read_to_string(&demo.session).expect("session"));
    let _ = std::fs::remove_dir_all(&dir);
    let ray = records(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/mobilesim/mobilesim098_p3d_wallfollow_world1.jsonl"
        ))
        .expect("fixture"),
    );
    for (source, recs) in [("beam", &beam), ("ray", &ray)] {
        for method in [
            p3d::mapping::Method::LogOdds,
            p3d::mapping::Method::Bayes,
            p3d::mapping::Method::DempsterShafer,
            p3d::mapping::Method::Himm,
        ] {
            let cfg = p3d::map_pipeline::MapBuildConfig {
                method,
                ..p3d::map_pipeline::MapBuildConfig::default()
            };
            let run = || {
                let mut b = p3d::map_pipeline::MapBuilder::new(cfg.clone()).expect("builder");
                for r in recs.iter() {
                    b.on_record(r);
                }
                b
            };
            let n = run().stats().readings;
            let mut g = c.benchmark_group("builder-cpu");
            g.throughput(Throughput::Elements(n));
            g.bench_function(format!("{source}/{method}"), |bch| {
                bch.iter(|| black_box(run().stats()))
            });
            g.finish();
        }
    }
}

fn integrate_cpu(c: &mut Criterion<ThreadCpuTime>) {
    integrate(c, "integrate-cpu");
}

fn integrate_wall(c: &mut Criterion) {
    integrate(c, "integrate-wall");
}

fn config<M: Measurement>(m: M) -> Criterion<M> {
    Criterion::default()
        .with_measurement(m)
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(4))
        .sample_size(20)
}

criterion_group! {
    name = cpu;
    config = config(ThreadCpuTime { wall: WallTime });
    targets = integrate_cpu
}
criterion_group! {
    name = wall;
    config = config(WallTime);
    targets = integrate_wall
}
criterion_group! {
    name = builder;
    config = config(ThreadCpuTime { wall: WallTime });
    targets = builder_cpu
}
criterion_main!(cpu, wall, builder);
