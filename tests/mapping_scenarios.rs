//! Mapping the thesis worlds while the robot follows their walls, in the bundled simulator,
//! scored against the worlds' walls (`p3d demo` underneath), with each sonar model: the
//! realistic one (cones, specular loss, multipath echoes, the fixed-range artefact) read with
//! the beam model, and MobileSim's one ray per transducer read with the ray model; `auto`
//! must pick each from what the simulator announces.
//!
//! Without odometry error, log-odds and Bayes reach precision ≥ 0.9 and recall ≥ 0.8 in
//! every world; every method's figures are printed, and the same with odometry error on.
//! `cargo test --test mapping_scenarios -- --nocapture` shows the table.

use p3d::demo::{run_demo, DemoOptions, DemoReport};
use p3d::mapping::{Method, SonarModelKind};
use p3d::scenario::SonarChoice;

fn run(world: &str, sonar: SonarChoice, odometry_error: bool) -> DemoReport {
    let out = std::env::temp_dir().join(format!(
        "p3d-mapscen-{}-{world}-{}-{odometry_error}",
        std::process::id(),
        sonar.name()
    ));
    let report = run_demo(&DemoOptions {
        world: world.into(),
        minutes: 10.0,
        methods: Method::ALL.to_vec(),
        out: out.clone(),
        odometry_error,
        sonar,
        ..DemoOptions::default()
    })
    .unwrap_or_else(|e| panic!("{world}: {e}"));
    let _ = std::fs::remove_dir_all(&out);
    let want = match sonar {
        SonarChoice::MobileSim => SonarModelKind::Ray,
        _ => SonarModelKind::Beam,
    };
    for m in &report.methods {
        assert_eq!(m.stats.sonar_model, Some(want), "{world} {}", m.method);
    }
    report
}

fn table(r: &DemoReport) {
    let cells: Vec<String> = r
        .methods
        .iter()
        .map(|m| {
            format!(
                "{} {:.3}/{:.3}",
                m.method, m.score.precision, m.score.recall
            )
        })
        .collect();
    eprintln!(
        "{:13} {:9} odometry error {:5}: band {:.2}, collisions {} | precision/recall: {}",
        r.world,
        r.sonar.name(),
        r.odometry_error,
        r.band_fraction,
        r.collisions,
        cells.join(", ")
    );
}

fn score(r: &DemoReport, m: Method) -> (f64, f64) {
    let s = r
        .methods
        .iter()
        .find(|x| x.method == m)
        .map(|x| x.score)
        .unwrap();
    (s.precision, s.recall)
}

fn check(world: &str) {
    for sonar in [SonarChoice::Realistic, SonarChoice::MobileSim] {
        check_with(world, sonar);
    }
}

fn check_with(world: &str, sonar: SonarChoice) {
    let r = run(world, sonar, false);
    table(&r);
    assert_eq!(r.collisions, 0, "{world}: collisions");
    for m in [Method::LogOdds, Method::Bayes] {
        let (p, rc) = score(&r, m);
        assert!(p >= 0.9, "{world} {sonar:?} {m}: precision {p:.3}");
        assert!(rc >= 0.8, "{world} {sonar:?} {m}: recall {rc:.3}");
    }
    // Every other method still draws the room (no collapsed or empty map).
    // (The thesis method marks only what its two right-side sonars both see.)
    for m in [Method::DempsterShafer, Method::Himm, Method::Thesis] {
        let (p, rc) = score(&r, m);
        let rmin = if m == Method::Thesis { 0.6 } else { 0.7 };
        assert!(
            p >= 0.8 && rc >= rmin,
            "{world} {sonar:?} {m}: {p:.3}/{rc:.3}"
        );
    }
    // With odometry drifting the maps degrade a little; log-odds and Bayes stay usable.
    let d = run(world, sonar, true);
    table(&d);
    for m in [Method::LogOdds, Method::Bayes] {
        let (p, rc) = score(&d, m);
        assert!(
            p >= 0.85 && rc >= 0.8,
            "{world} {sonar:?} {m} with odometry error: {p:.3}/{rc:.3}"
        );
    }
}

#[test]
fn world1() {
    check("world1");
}

#[test]
fn world2() {
    check("world2");
}

#[test]
fn world3() {
    check("world3");
}

#[test]
fn mapping_room() {
    check("mapping-room");
}

/// A 10 x 10 m box with a free-standing block at the start: the follower circles the block
/// once, leaves it and follows the box's walls (`leave_island`), so the whole room is mapped.
#[test]
fn box10m() {
    check("box10m");
}

/// The 40 x 30 m warehouse (racks and pillars, no room walls near the start): the follower
/// explores from rack to pillar to the outer wall. Log-odds and Bayes hold the demo's bounds;
/// HIMM does not here (printed: on the realistic sonar the racks' smooth faces give too few
/// echoes per cell in one pass for its +3/-1 counts).
#[test]
fn warehouse_log_odds_and_bayes() {
    for sonar in [SonarChoice::Realistic, SonarChoice::MobileSim] {
        let r = run("warehouse", sonar, false);
        table(&r);
        assert_eq!(r.collisions, 0, "warehouse: collisions");
        for m in [Method::LogOdds, Method::Bayes] {
            let (p, rc) = score(&r, m);
            assert!(p >= 0.9, "warehouse {sonar:?} {m}: precision {p:.3}");
            assert!(rc >= 0.8, "warehouse {sonar:?} {m}: recall {rc:.3}");
        }
    }
}
