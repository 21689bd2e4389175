//! Runs one controller scenario on the bundled simulator and prints its figures.
//!
//! `cargo run --release --example scenario -- WORLD SONAR PRESET [SECONDS] [name=value …]
//! [--trace FILE] [--json FILE]`, e.g. `… -- world3 realistic fixed 1200`.

use std::process::ExitCode;

use p3d::controller::{Params, Preset};
use p3d::scenario::{run_scenario, ScenarioConfig, SonarChoice};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: scenario WORLD realistic|mobilesim thesis|fixed [SECONDS] [name=value …] [--trace FILE] [--json FILE] [--seed N]";
    let (Some(world), Some(sonar), Some(preset)) = (args.first(), args.get(1), args.get(2)) else {
        eprintln!("{usage}");
        return ExitCode::FAILURE;
    };
    let Ok(sonar) = <SonarChoice as clap::ValueEnum>::from_str(sonar, false) else {
        eprintln!("{usage}");
        return ExitCode::FAILURE;
    };
    let preset = match Preset::parse(preset) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let mut cfg = ScenarioConfig::new(world, sonar, Params::preset(preset));
    let mut json = None;
    let mut rest = args.iter().skip(3);
    while let Some(a) = rest.next() {
        if a == "--trace" {
            cfg.trace = rest.next().map(Into::into);
        } else if a == "--json" {
            json = rest.next().cloned();
        } else if a == "--seed" {
            cfg.seed = rest.next().and_then(|s| s.parse().ok()).unwrap_or(0);
        } else if let Ok(s) = a.parse::<f64>() {
            cfg.duration_s = s;
        } else if let Err(e) = cfg.params.set(a) {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    }
    let started = std::time::Instant::now();
    match run_scenario(&cfg, &mut |_| {}) {
        Ok(r) => {
            println!("{}", r.summary());
            eprintln!(
                "{:.0} simulated s in {:.1} s",
                cfg.duration_s,
                started.elapsed().as_secs_f64()
            );
            if let Some(path) = json {
                let mut r = r;
                r.trajectory.clear();
                let text = serde_json::to_string(&r.metrics.samples).unwrap_or_default();
                if let Err(e) = std::fs::write(&path, text) {
                    eprintln!("cannot write {path}: {e}");
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
