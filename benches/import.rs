//! A one-hour RosAria bag (36,000 pose and 36,000 sonar messages at 10 Hz, ROS 2 MCAP
//! with zstd chunks, made here from a robot driving loops in a 10 x 8 m room) imported
//! and mapped (log-odds): the issue asks for under 10 s.
//!
//! `cargo bench --bench import`

use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, Criterion};
use p3d::bags::{self, synth, Topics};
use p3d::map_pipeline::{MapBuildConfig, MapBuilder};
use p3d::ros2::msgs::{self, Header, Time};
use p3d_protocol::params::RobotParams;

const MESSAGES: u64 = 36_000;

/// Distance from (x, y) along heading `a` to the walls of the room [-5, 5] x [-4, 4], mm.
fn to_wall(x: f64, y: f64, a: f64) -> f64 {
    let (s, c) = a.sin_cos();
    let mut d = f64::INFINITY;
    for (p, v, lo, hi) in [(x, c, -5000.0, 5000.0), (y, s, -4000.0, 4000.0)] {
        if v > 1e-9 {
            d = d.min((hi - p) / v);
        } else if v < -1e-9 {
            d = d.min((lo - p) / v);
        }
    }
    d.min(5000.0)
}

fn make_bag(path: &Path) {
    let params = RobotParams::p3dx();
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(file)
        .unwrap();
    let s_pose = w.add_schema(msgs::Odometry::TYPE, "ros2msg", b"").unwrap();
    let s_sonar = w
        .add_schema(msgs::PointCloud::TYPE, "ros2msg", b"")
        .unwrap();
    let meta = Default::default();
    let c_pose = w
        .add_channel(s_pose, "/RosAria/pose", "cdr", &meta)
        .unwrap();
    let c_sonar = w
        .add_channel(s_sonar, "/RosAria/sonar", "cdr", &meta)
        .unwrap();
    let mut latest = [0.0f64; 16];
    let mut next = [0usize, 8];
    let mut fire_clock = 0.0;
    for k in 0..MESSAGES {
        let t = k as f64 * 0.1;
        // Loops of 3 m radius around the room's centre, 0.3 m/s.
        let a = t * 0.1;
        let (x, y, th) = (
            3000.0 * a.cos() - 3000.0,
            3000.0 * a.sin(),
            a + std::f64::consts::FRAC_PI_2,
        );
        while fire_clock <= t {
            for b in &mut next {
                let u = params.sonar[*b];
                let (s, c) = th.sin_cos();
                let (ux, uy) = (x + u.x_mm * c - u.y_mm * s, y + u.x_mm * s + u.y_mm * c);
                latest[*b] = to_wall(ux, uy, th + u.heading_deg.to_radians()).round();
                *b = if *b < 8 {
                    (*b + 1) % 8
                } else {
                    8 + (*b - 7) % 8
                };
            }
            fire_clock += 0.04;
        }
        let ns = 1_700_000_000_000_000_000 + k * 100_000_000;
        let stamp = Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        };
        let odom = msgs::Odometry {
            header: Header {
                stamp,
                frame_id: "odom".into(),
            },
            child_frame_id: "base_link".into(),
            pose: msgs::Pose::planar(x / 1000.0, y / 1000.0, th),
            ..Default::default()
        };
        let points = params
            .sonar
            .iter()
            .zip(latest)
            .map(|(u, r)| {
                let (s, c) = u.heading_deg.to_radians().sin_cos();
                [
                    ((u.x_mm + r * c) / 1000.0) as f32,
                    ((u.y_mm + r * s) / 1000.0) as f32,
                    0.0,
                ]
            })
            .collect();
        let cloud = msgs::PointCloud {
            header: Header {
                stamp,
                frame_id: "sonar_frame".into(),
            },
            points,
        };
        for (ch, data) in [(c_pose, odom.encode()), (c_sonar, cloud.encode())] {
            let h = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k as u32,
                log_time: ns,
                publish_time: ns,
            };
            w.write_to_known_channel(&h, &data).unwrap();
        }
    }
    w.finish().unwrap();
}

fn bag_path() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-bags");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("one-hour-rosaria.mcap");
    if !p.exists() {
        make_bag(&p);
    }
    p
}

fn import_and_map(path: &Path) -> u64 {
    let params = RobotParams::p3dx();
    let (msgs, _) = bags::read(path, &Topics::default()).unwrap();
    let (records, stats) = synth::synthesise(&msgs, &params, "p3dx");
    let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
    for r in &records {
        b.on_record(r);
    }
    b.finish().unwrap();
    assert_eq!(stats.sips, MESSAGES);
    b.stats().readings
}

fn bench(c: &mut Criterion) {
    let path = bag_path();
    let mut g = c.benchmark_group("import");
    g.sample_size(10);
    g.bench_function("one_hour_mcap_import_and_map", |b| {
        b.iter(|| import_and_map(&path))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
