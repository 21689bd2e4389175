//! The statistical scenario suite: wall following (the `fixed` preset) for 20 simulated
//! minutes in generated office worlds (`random:SEED`: rooms, corridors, doorways, islands,
//! pillars, angled walls), with both sonar models, scored from the simulator's true
//! trajectory. The distribution is printed (median, 10th percentile, worst world and its
//! seed) so a regression names its world:
//!
//! ```text
//! cargo test --test controller_suite -- --nocapture
//! P3D_SUITE_WORLDS=200 cargo test --release --test controller_suite -- --nocapture
//! ```
//!
//! What it holds the controller to, measured when this was written (50 worlds, the
//! follower's target 370 mm; see `FollowParams::target_mm` for how it was chosen on other
//! worlds, random:100-119):
//! * MobileSim's one-ray sonar: no collision in any world, closest approach at least 50 mm,
//!   time in the 350-450 mm band at least 85% at the median and 75% at the 10th percentile
//!   (measured 87.4% / 83.8%, worst 78.7% in random:46, closest approach 118 mm).
//! * The realistic sonar (30° cones, specular surfaces, multipath, artefacts, echoing
//!   edges): the same bounds (measured 85.5% / 81.2%, worst 72.4% in random:44, no
//!   collision, closest approach 148 mm; measured again on 2026-12-25 at eefa9e7, after
//!   later changes not traced one by one: 85.0% / 80.5%, worst 71.9% in random:44, closest
//!   approach 129 mm in random:18, so the median is at its bound with no margin). Before the sonar model let edges and corners echo
//!   (a smooth wall's end met obliquely was silent up to contact) the robot touched door
//!   jambs and pillar corners in 32 of the 50 worlds; before the target moved from 400 to
//!   370 mm the band was 73.1% / 66.2%.
//! * Bundled worlds, seeds 0-9 (`bundled_worlds_ten_seeds_no_collision`): no collision in
//!   the 100 runs and at least 80% in band in every run; measured with the realistic sonar
//!   world1 91%, world2 93%, world3 91-92%, mapping-room 83-84%, box10m 81-84% (orbiting
//!   the block); with MobileSim's 86-100%.

use p3d::controller::Params;
use p3d::scenario::metrics::quantile;
use p3d::scenario::{run_scenario, ScenarioConfig, SonarChoice};
use rayon::prelude::*;

#[derive(Debug, Clone)]
struct Run {
    seed: u64,
    band: f64,
    clearance_mm: f64,
    collisions: u32,
    followed: f64,
}

fn run_world(seed: u64, sonar: SonarChoice) -> Run {
    let world = format!("random:{seed}");
    let cfg = ScenarioConfig::new(&world, sonar, Params::fixed());
    let r = run_scenario(&cfg, &mut |_| {}).unwrap_or_else(|e| panic!("{world}: {e}"));
    Run {
        seed,
        band: r.metrics.band_share,
        clearance_mm: r.metrics.min_clearance_mm,
        collisions: r.metrics.collisions,
        followed: r.metrics.wall_followed_share,
    }
}

fn suite(sonar: SonarChoice) -> Vec<Run> {
    let n: u64 = std::env::var("P3D_SUITE_WORLDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(50);
    let mut runs: Vec<Run> = (0..n)
        .into_par_iter()
        .map(|k| run_world(k, sonar))
        .collect();
    runs.sort_by_key(|r| r.seed);
    assert_eq!(runs.len() as u64, n, "every world ran");
    runs
}

struct Summary {
    median_band: f64,
    p10_band: f64,
    collided: usize,
    min_clearance: f64,
}

fn report(sonar: SonarChoice, runs: &[Run]) -> Summary {
    let band: Vec<f64> = runs.iter().map(|r| r.band).collect();
    let followed: Vec<f64> = runs.iter().map(|r| r.followed).collect();
    let worst = runs.iter().min_by(|a, b| a.band.total_cmp(&b.band));
    let closest = runs
        .iter()
        .min_by(|a, b| a.clearance_mm.total_cmp(&b.clearance_mm));
    let collided: Vec<u64> = runs
        .iter()
        .filter(|r| r.collisions > 0)
        .map(|r| r.seed)
        .collect();
    let s = Summary {
        median_band: quantile(&band, 0.5),
        p10_band: quantile(&band, 0.1),
        collided: collided.len(),
        min_clearance: closest.map_or(f64::NAN, |r| r.clearance_mm),
    };
    eprintln!(
        "{:9} {} worlds: band median {:.1}% p10 {:.1}% worst {:.1}% (random:{}); \
         collisions in {} worlds {:?}; closest approach {:.0} mm (random:{}); \
         wall followed median {:.0}% p10 {:.0}%",
        sonar.name(),
        runs.len(),
        100.0 * s.median_band,
        100.0 * s.p10_band,
        100.0 * worst.map_or(f64::NAN, |r| r.band),
        worst.map_or(0, |r| r.seed),
        s.collided,
        collided,
        s.min_clearance,
        closest.map_or(0, |r| r.seed),
        100.0 * quantile(&followed, 0.5),
        100.0 * quantile(&followed, 0.1),
    );
    s
}

#[test]
fn generated_worlds_with_mobilesims_sonar() {
    let runs = suite(SonarChoice::MobileSim);
    let s = report(SonarChoice::MobileSim, &runs);
    assert_eq!(s.collided, 0, "collisions");
    assert!(
        s.min_clearance >= 50.0,
        "closest approach {}",
        s.min_clearance
    );
    assert!(s.median_band >= 0.85, "median band {}", s.median_band);
    assert!(s.p10_band >= 0.75, "p10 band {}", s.p10_band);
}

#[test]
fn generated_worlds_with_the_realistic_sonar() {
    let runs = suite(SonarChoice::Realistic);
    let s = report(SonarChoice::Realistic, &runs);
    assert_eq!(s.collided, 0, "collisions");
    assert!(
        s.min_clearance >= 50.0,
        "closest approach {}",
        s.min_clearance
    );
    assert!(s.median_band >= 0.85, "median band {}", s.median_band);
    assert!(s.p10_band >= 0.75, "p10 band {}", s.p10_band);
}

/// Every bundled world, seeds 0-9, both sonar models: no collision and at least 80% in
/// band. Prints each world's band range per sonar (see the module doc for the figures).
#[test]
fn bundled_worlds_ten_seeds_no_collision() {
    let worlds = ["world1", "world2", "world3", "mapping-room", "box10m"];
    let jobs: Vec<(&str, SonarChoice, u64)> = worlds
        .iter()
        .flat_map(|w| {
            [SonarChoice::Realistic, SonarChoice::MobileSim]
                .into_iter()
                .flat_map(move |s| (0..10).map(move |seed| (*w, s, seed)))
        })
        .collect();
    let runs: Vec<(&str, SonarChoice, f64, Option<String>)> = jobs
        .par_iter()
        .map(|(w, s, seed)| {
            let mut cfg = ScenarioConfig::new(w, *s, Params::fixed());
            cfg.seed = *seed;
            match run_scenario(&cfg, &mut |_| {}) {
                Ok(r) => (
                    *w,
                    *s,
                    r.metrics.band_share,
                    (r.metrics.collisions > 0).then(|| r.summary()),
                ),
                Err(e) => (*w, *s, f64::NAN, Some(format!("{w} seed {seed}: {e}"))),
            }
        })
        .collect();
    assert_eq!(runs.len(), jobs.len(), "every run ran");
    for w in worlds {
        for s in [SonarChoice::Realistic, SonarChoice::MobileSim] {
            let band: Vec<f64> = runs
                .iter()
                .filter(|r| r.0 == w && r.1 == s)
                .map(|r| r.2)
                .collect();
            let lo = band.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = band.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            eprintln!(
                "{w:>12} {:9} seeds 0-9: band {:.0}-{:.0}%",
                s.name(),
                100.0 * lo,
                100.0 * hi
            );
        }
    }
    let failures: Vec<&String> = runs.iter().filter_map(|r| r.3.as_ref()).collect();
    assert!(failures.is_empty(), "{failures:#?}");
    let low: Vec<String> = runs
        .iter()
        .filter(|r| r.2.is_nan() || r.2 < 0.80)
        .map(|r| format!("{} {}: band {:.3}", r.0, r.1.name(), r.2))
        .collect();
    assert!(low.is_empty(), "below 80% in band: {low:#?}");
}
