//! Runs the `fixed` preset over many worlds and prints each run and the distribution, for
//! tuning on worlds the test suite does not score (`tests/controller_suite.rs` uses
//! `random:0`–`random:49`).
//!
//! `cargo run --profile test --example suite -- SONAR WORLDS [name=value …] [--threads N]`
//!
//! * SONAR: `realistic`, `mobilesim` or `textbook`;
//! * WORLDS: `random:A..B` (generated worlds A to B−1, seed 0), or `bundled` (every bundled
//!   world, seeds 0–9), or one world name with `--seed N`.
//!
//! Each run prints its band, collisions and the time and true pose of each collision.

use std::process::ExitCode;

use p3d::controller::Params;
use p3d::scenario::metrics::quantile;
use p3d::scenario::{run_scenario, ScenarioConfig, SonarChoice};
use rayon::prelude::*;

#[derive(Debug, Clone)]
struct Run {
    name: String,
    band: f64,
    collisions: u32,
    clearance: f64,
    line: String,
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: suite realistic|mobilesim|textbook random:A..B|bundled|WORLD [name=value …] [--threads N] [--seed N] [--trace FILE] [--minutes M]";
    let (Some(sonar), Some(worlds)) = (args.first(), args.get(1)) else {
        eprintln!("{usage}");
        return ExitCode::FAILURE;
    };
    let Ok(sonar) = <SonarChoice as clap::ValueEnum>::from_str(sonar, false) else {
        eprintln!("{usage}");
        return ExitCode::FAILURE;
    };
    let mut params = Params::fixed();
    let mut threads = 2usize;
    let mut seed = 0u64;
    let mut trace = None;
    let mut minutes = 20.0;
    let mut near = None;
    let mut rest = args.iter().skip(2);
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--threads" => threads = rest.next().and_then(|s| s.parse().ok()).unwrap_or(2),
            "--seed" => seed = rest.next().and_then(|s| s.parse().ok()).unwrap_or(0),
            "--trace" => trace = rest.next().cloned(),
            "--near" => {
                let v: Vec<f64> = rest
                    .next()
                    .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
                    .unwrap_or_default();
                if let (Some(x), Some(y), Some(r)) = (v.first(), v.get(1), v.get(2)) {
                    near = Some((*x, *y, *r));
                }
            }
            "--minutes" => minutes = rest.next().and_then(|s| s.parse().ok()).unwrap_or(20.0),
            _ => {
                if let Err(e) = params.set(a) {
                    eprintln!("{e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    }
    let jobs: Vec<(String, u64)> = if let Some(range) = worlds.strip_prefix("random:") {
        let (a, b) = range.split_once("..").unwrap_or((range, range));
        let a: u64 = a.parse().unwrap_or(0);
        let b: u64 = b.parse().unwrap_or(a + 1).max(a + 1);
        (a..b).map(|k| (format!("random:{k}"), 0)).collect()
    } else if worlds == "bundled" {
        ["world1", "world2", "world3", "mapping-room", "box10m"]
            .iter()
            .flat_map(|w| (0..10).map(move |s| (w.to_string(), s)))
            .collect()
    } else {
        vec![(worlds.clone(), seed)]
    };
    if let Some((x, y, r)) = near {
        // The walls near a point of the first world (to see what the robot met).
        if let Some((w, _)) = jobs.first() {
            if let Ok((map, _)) = p3d_sim::world::resolve(w) {
                let world = p3d_sim::world::World::from_map(&map);
                let p = nalgebra::Point2::new(x, y);
                for s in world.segments() {
                    let d = s.b - s.a;
                    let t = ((p - s.a).dot(&d) / d.norm_squared().max(1e-9)).clamp(0.0, 1.0);
                    if (s.a + d * t - p).norm() <= r {
                        println!(
                            "segment ({:.0},{:.0})-({:.0},{:.0}) {:?}",
                            s.a.x, s.a.y, s.b.x, s.b.y, s.surface
                        );
                    }
                }
            }
        }
    }
    let run_one = |(world, seed): &(String, u64)| {
        let mut cfg = ScenarioConfig::new(world, sonar, params.clone());
        cfg.seed = *seed;
        cfg.duration_s = minutes * 60.0;
        cfg.trace = trace.clone().map(Into::into);
        let name = format!("{world}/{seed}");
        match run_scenario(&cfg, &mut |_| {}) {
            Ok(r) => {
                let m = &r.metrics;
                let mut hits = Vec::new();
                let mut was = false;
                for s in &m.samples {
                    if s.contact && !was {
                        hits.push(format!(
                            "t={:.1} ({:.0},{:.0},{:.0}°)",
                            s.t, s.pose[0], s.pose[1], s.pose[2]
                        ));
                    }
                    was = s.contact;
                }
                // Share of the time spent within 150 mm of where the robot was 30 s earlier.
                let lag = 300;
                let stuck = m
                    .samples
                    .iter()
                    .zip(m.samples.iter().skip(lag))
                    .filter(|(a, b)| (a.pose[0] - b.pose[0]).hypot(a.pose[1] - b.pose[1]) < 150.0)
                    .count() as f64
                    / m.samples.len().max(1) as f64;
                let line = format!(
                    "{name}: stuck {:.0}% band {:.1}% coll {} clear {:.0} (t={:.1}) followed {:.0}% {}",
                    100.0 * stuck,
                    100.0 * m.band_share,
                    m.collisions,
                    m.min_clearance_mm,
                    m.min_clearance_t_s,
                    100.0 * m.wall_followed_share,
                    hits.join(" ")
                );
                eprintln!("{line}");
                Run {
                    name,
                    band: m.band_share,
                    collisions: m.collisions,
                    clearance: m.min_clearance_mm,
                    line,
                }
            }
            Err(e) => {
                eprintln!("{name}: {e}");
                Run {
                    name,
                    band: 0.0,
                    collisions: 99,
                    clearance: 0.0,
                    line: e.to_string(),
                }
            }
        }
    };
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("cannot start {threads} threads: {e}");
            return ExitCode::FAILURE;
        }
    };
    let runs: Vec<Run> = pool.install(|| jobs.par_iter().map(run_one).collect());
    let band: Vec<f64> = runs.iter().map(|r| r.band).collect();
    let collided: Vec<&str> = runs
        .iter()
        .filter(|r| r.collisions > 0)
        .map(|r| r.name.as_str())
        .collect();
    let total: u32 = runs.iter().map(|r| r.collisions).sum();
    let worst = runs.iter().min_by(|a, b| a.band.total_cmp(&b.band));
    let closest = runs
        .iter()
        .map(|r| r.clearance)
        .fold(f64::INFINITY, f64::min);
    if worlds == "bundled" {
        for w in ["world1", "world2", "world3", "mapping-room", "box10m"] {
            let b: Vec<f64> = runs
                .iter()
                .filter(|r| r.name.starts_with(&format!("{w}/")))
                .map(|r| r.band)
                .collect();
            println!(
                "{w}: band {:.1}-{:.1}%",
                100.0 * b.iter().copied().fold(f64::INFINITY, f64::min),
                100.0 * b.iter().copied().fold(0.0, f64::max)
            );
        }
    }
    println!(
        "{} {} runs: band median {:.1}% p10 {:.1}% worst {:.1}% ({}); collisions {} in {} runs {:?}; closest {:.0} mm",
        sonar.name(),
        runs.len(),
        100.0 * quantile(&band, 0.5),
        100.0 * quantile(&band, 0.1),
        100.0 * worst.map_or(f64::NAN, |r| r.band),
        worst.map_or("", |r| r.name.as_str()),
        total,
        collided.len(),
        collided,
        closest
    );
    if runs.len() == 1 {
        if let Some(r) = runs.first() {
            println!("{}", r.line);
        }
    }
    ExitCode::SUCCESS
}
