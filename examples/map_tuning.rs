//! Maps recorded sessions with chosen mapper parameters and scores them against their worlds:
//! the tool behind the defaults in `src/mapping` and `src/map_pipeline/builder.rs`.
//!
//! ```text
//! cargo run --release --example map_tuning -- [--pose true] [--method M]... \
//!     [--set key=value]... SESSION.jsonl=WORLD...
//! ```
//!
//! WORLD is a bundled name or a `.map` file; the session's start is the world's RobotHome
//! unless written `SESSION=WORLD@X,Y,TH`. Keys: `lo.occ`, `lo.free`, `lo.falloff`,
//! `lo.guard`, `lo.guard_factor`, `lo.ray_occ`, `lo.ray_free`, `bayes.guard`,
//! `bayes.guard_factor`, `bayes.max_occ`, `ds.guard`, `ds.guard_factor`, `contra` (0/1),
//! `contra.spread`, `contra.confirm`, `contra.margin`, `trusted`, `trusted_ray`,
//! `artefacts` (0/1). Prints one line per session and method, then each method's worst and
//! median precision and recall.

use std::process::ExitCode;

use nalgebra::Point2;
use p3d::map_pipeline::builder::PoseSource;
use p3d::map_pipeline::scoring::{pose_deg, score_against_world};
use p3d::map_pipeline::{MapBuildConfig, MapBuilder};
use p3d::mapping::sensor_model::log_odds;
use p3d::mapping::Method;
use p3d_protocol::capture::{Capture, Record};

fn set(cfg: &mut MapBuildConfig, key: &str, v: f64) -> Result<(), String> {
    let u = &mut cfg.updaters;
    let f = v as f32;
    match key {
        "lo.occ" => u.log_odds.model.l_occ = log_odds(f),
        "lo.free" => u.log_odds.model.l_free = log_odds(f),
        "lo.falloff" => u.log_odds.model.occupied_falloff = v,
        "lo.guard" => u.log_odds.guard.above = f,
        "lo.guard_factor" => u.log_odds.guard.factor = f,
        "lo.ray_occ" => u.log_odds.ray_model.l_occ = log_odds(f),
        "lo.ray_free" => u.log_odds.ray_model.l_free = log_odds(f),
        "bayes.guard" => u.bayes.guard.above = f,
        "bayes.guard_factor" => u.bayes.guard.factor = f,
        "bayes.max_occ" => u.bayes.model.max_occupied = v,
        "ds.guard" => u.dempster_shafer.guard.above = f,
        "ds.guard_factor" => u.dempster_shafer.guard.factor = f,
        "ds.max_occ" => u.dempster_shafer.model.max_occupied = v,
        "contra" => cfg.contradiction.enabled = v != 0.0,
        "contra.spread" => cfg.contradiction.spread_deg = v,
        "contra.confirm" => cfg.contradiction.confirmed_above = Some(f),
        "contra.margin" => cfg.contradiction.margin_mm = v,
        "trusted" => cfg.max_trusted_range_mm = v,
        "trusted_ray" => cfg.max_trusted_ray_range_mm = v,
        "artefacts" => cfg.artefacts.enabled = v != 0.0,
        _ => return Err(format!("unknown key {key}")),
    }
    Ok(())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() -> ExitCode {
    let mut cfg = MapBuildConfig::default();
    let mut methods = Vec::new();
    let mut runs = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let r: Result<(), String> = match a.as_str() {
            "--set" => args
                .next()
                .ok_or("--set needs key=value".to_string())
                .and_then(|kv| {
                    let (k, v) = kv
                        .split_once('=')
                        .ok_or(format!("{kv}: expected key=value"))?;
                    let v = v.parse::<f64>().map_err(|e| format!("{kv}: {e}"))?;
                    set(&mut cfg, k, v)
                }),
            "--pose" => match args.next().as_deref() {
                Some("true") => {
                    cfg.pose = PoseSource::True;
                    Ok(())
                }
                Some("odometry") => Ok(()),
                _ => Err("--pose true|odometry".into()),
            },
            "--method" => args
                .next()
                .ok_or("--method needs a name".to_string())
                .and_then(|m| m.parse::<Method>().map_err(|e| e.to_string()))
                .map(|m| methods.push(m)),
            _ => match a.split_once('=') {
                Some((s, w)) => {
                    runs.push((s.to_string(), w.to_string()));
                    Ok(())
                }
                None => Err(format!("{a}: expected SESSION=WORLD")),
            },
        };
        if let Err(e) = r {
            eprintln!("map_tuning: {e}");
            return ExitCode::FAILURE;
        }
    }
    if methods.is_empty() {
        methods = vec![Method::LogOdds, Method::Bayes];
    }
    let mut scores: Vec<(Method, Vec<(f64, f64)>)> =
        methods.iter().map(|m| (*m, Vec::new())).collect();
    for (session, world_arg) in &runs {
        let (world_name, start) = match world_arg.split_once('@') {
            Some((w, s)) => {
                let v: Vec<f64> = s.split(',').filter_map(|x| x.parse().ok()).collect();
                match v.as_slice() {
                    [x, y, th] => (w, Some(pose_deg(*x, *y, *th))),
                    _ => {
                        eprintln!("map_tuning: {world_arg}: bad start");
                        return ExitCode::FAILURE;
                    }
                }
            }
            None => (world_arg.as_str(), None),
        };
        let world = match p3d_sim::world::resolve(world_name) {
            Ok((map, _)) => p3d_sim::world::World::from_map(&map),
            Err(e) => {
                eprintln!("map_tuning: {world_name}: {e}");
                return ExitCode::FAILURE;
            }
        };
        let start = start.unwrap_or_else(|| world.start_pose());
        let text = match std::fs::read_to_string(session) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("map_tuning: {session}: {e}");
                return ExitCode::FAILURE;
            }
        };
        let cap = Capture::parse_jsonl(&text);
        let mut line = format!("{session}:");
        for (m, acc) in &mut scores {
            let Ok(mut b) = MapBuilder::new(MapBuildConfig {
                method: *m,
                ..cfg.clone()
            }) else {
                return ExitCode::FAILURE;
            };
            for r in &cap.records {
                if let Record::Data(d) = r {
                    b.on_record(d);
                }
            }
            if let Err(e) = b.finish() {
                line.push_str(&format!(" {m}=({e})"));
                continue;
            }
            let path: Vec<Point2<f64>> = b
                .path()
                .iter()
                .map(|p| Point2::new(p.x_mm, p.y_mm))
                .collect();
            let s = score_against_world(b.map(), &world, &start, &path);
            acc.push((s.precision, s.recall));
            line.push_str(&format!(" {m}={:.3}/{:.3}", s.precision, s.recall));
        }
        println!("{line}");
    }
    for (m, acc) in &scores {
        let mut p: Vec<f64> = acc.iter().map(|s| s.0).collect();
        let mut r: Vec<f64> = acc.iter().map(|s| s.1).collect();
        let (pmin, rmin) = (
            p.iter().copied().fold(f64::INFINITY, f64::min),
            r.iter().copied().fold(f64::INFINITY, f64::min),
        );
        println!(
            "{m}: precision worst {pmin:.3} median {:.3}; recall worst {rmin:.3} median {:.3} ({} runs)",
            median(&mut p),
            median(&mut r),
            acc.len()
        );
    }
    ExitCode::SUCCESS
}
