//! The behaviour controller on the bundled simulator: the thesis worlds, both sonar models,
//! both presets, 20 simulated minutes each on paused time, judged from the simulator's true
//! trajectory (`p3d::scenario`, whose module docs define every metric).
//!
//! One run per world × sonar model × preset; each test makes all its assertions on that
//! run's report. `fixed` must meet the criteria: world 1 a full circuit back near the
//! start, world 2 a wall found within 60 s, world 3 both convex corner kinds passed, no
//! stall or bump anywhere, at least 80 % of the following time 350–450 mm from the body.
//!
//! The `thesis` preset is run too and only what it really achieves is asserted (it runs the
//! whole time and finds a wall; in world 1 it also goes round). What it fails at, and why
//! (measured figures in the report of issue #5):
//! * the band: its out-of-band steering uses the polar right distance from the *body* (aims
//!   at 400 mm) while its band test uses the raw transducer ranges (350–450 mm from
//!   transducers 136 mm right of the centre, i.e. 236–336 mm from the body); between the two
//!   it keeps nudging by 1–2° a cycle and weaves through the band (5–36 % of the following
//!   time in band; with the `fixed` steering but the thesis's sonar measure the robot holds
//!   a steady 288 mm from the body, 114 mm inside the band: `parallel.measure = "sonar"`);
//! * concave corners: +90° asked every cycle while the front is blocked spins the robot at
//!   its top rotational speed, and it overshoots when the front clears;
//! * convex corners: −178° asked every cycle spins in place while the corner condition
//!   flickers; with the realistic sonar it never gets round the partition end in world 3;
//! * with the realistic sonar in world 2 it loses the wall most of the time and once drives
//!   into one (a stall and a bump).
//!
//! Run with `--nocapture` to see each run's figures.

use p3d::controller::{EndReason, Params, Preset};
use p3d::scenario::{run_scenario, ScenarioConfig, ScenarioReport, SonarChoice};

const TWENTY_MINUTES: f64 = 1200.0;

fn run(world: &str, sonar: SonarChoice, preset: Preset) -> ScenarioReport {
    let cfg = ScenarioConfig::new(world, sonar, Params::preset(preset));
    assert_eq!(cfg.duration_s, TWENTY_MINUTES);
    let mut states = 0u64;
    let r = run_scenario(&cfg, &mut |_| states += 1).expect("the scenario runs");
    eprintln!("{}", r.summary());
    // The whole 20 minutes ran, one cycle per SIP, and the robot was stopped at the end.
    assert_eq!(r.run.ended, EndReason::Stopped);
    assert!(r.run.stopped_cleanly);
    assert!(r.run.cycles >= 11_900, "{} cycles", r.run.cycles);
    assert_eq!(states, r.run.cycles, "the hook sees every state acted on");
    assert!(r.metrics.acquired_s.is_some(), "a wall is found");
    r
}

/// The criteria common to every world for the `fixed` preset.
fn assert_follows_without_collision(r: &ScenarioReport) {
    let m = &r.metrics;
    assert!(r.collision_free(), "{}", r.summary());
    assert!(m.min_clearance_mm >= 50.0, "{}", r.summary());
    assert!(m.band_share >= 0.80, "{}", r.summary());
    assert!(m.lost_share < 0.02, "{}", r.summary());
}

fn assert_world1(r: &ScenarioReport) {
    assert_follows_without_collision(r);
    let m = &r.metrics;
    let first = *m.circuits_s.first().expect("a full circuit");
    // Back near the start: within 1 m of where the controller started.
    let start = m.samples.first().unwrap().pose;
    let at = m.samples.iter().find(|s| s.t >= first).unwrap().pose;
    let d = (at[0] - start[0]).hypot(at[1] - start[1]);
    assert!(d < 1000.0, "circuit ended {d:.0} mm from the start");
    // 20 minutes keep going round.
    assert!(m.circuits_s.len() >= 10, "{}", r.summary());
}

fn assert_world2(r: &ScenarioReport) {
    assert_follows_without_collision(r);
    let found = r.metrics.acquired_s.unwrap();
    assert!(found <= 60.0, "wall found after {found:.1} s");
    assert!(
        !r.metrics.circuits_s.is_empty(),
        "then follows it round the room"
    );
}

fn assert_world3(r: &ScenarioReport) {
    assert_follows_without_collision(r);
    let corners = &r.metrics.corners;
    let partition: Vec<_> = corners
        .iter()
        .filter(|c| c.corner.exterior_deg == 180.0)
        .collect();
    let boxes: Vec<_> = corners
        .iter()
        .filter(|c| c.corner.exterior_deg == 90.0)
        .collect();
    assert_eq!((partition.len(), boxes.len()), (1, 2), "{corners:?}");
    for c in partition.iter().chain(&boxes) {
        assert!(
            c.passes >= 3,
            "{:?} passed {} times",
            c.corner.centre,
            c.passes
        );
    }
}

#[test]
fn world1_realistic_fixed() {
    assert_world1(&run("world1", SonarChoice::Realistic, Preset::Fixed));
}

#[test]
fn world1_mobilesim_fixed() {
    assert_world1(&run("world1", SonarChoice::MobileSim, Preset::Fixed));
}

#[test]
fn world2_realistic_fixed() {
    assert_world2(&run("world2", SonarChoice::Realistic, Preset::Fixed));
}

#[test]
fn world2_mobilesim_fixed() {
    assert_world2(&run("world2", SonarChoice::MobileSim, Preset::Fixed));
}

#[test]
fn world3_realistic_fixed() {
    assert_world3(&run("world3", SonarChoice::Realistic, Preset::Fixed));
}

#[test]
fn world3_mobilesim_fixed() {
    assert_world3(&run("world3", SonarChoice::MobileSim, Preset::Fixed));
}

#[test]
fn world1_realistic_thesis() {
    let r = run("world1", SonarChoice::Realistic, Preset::Thesis);
    assert!(!r.metrics.circuits_s.is_empty(), "it does go round");
}

#[test]
fn world1_mobilesim_thesis() {
    let r = run("world1", SonarChoice::MobileSim, Preset::Thesis);
    assert!(!r.metrics.circuits_s.is_empty(), "it does go round");
}

#[test]
fn world2_realistic_thesis() {
    run("world2", SonarChoice::Realistic, Preset::Thesis);
}

#[test]
fn world2_mobilesim_thesis() {
    run("world2", SonarChoice::MobileSim, Preset::Thesis);
}

#[test]
fn world3_realistic_thesis() {
    run("world3", SonarChoice::Realistic, Preset::Thesis);
}

#[test]
fn world3_mobilesim_thesis() {
    run("world3", SonarChoice::MobileSim, Preset::Thesis);
}

#[test]
fn the_same_seed_gives_the_same_run_and_another_seed_another() {
    let short = |seed: u64| {
        let mut cfg = ScenarioConfig::new("world1", SonarChoice::Realistic, Params::fixed());
        cfg.duration_s = 60.0;
        cfg.seed = seed;
        run_scenario(&cfg, &mut |_| {}).unwrap()
    };
    let (a, b, c) = (short(7), short(7), short(8));
    assert_eq!(a.trajectory, b.trajectory);
    assert_eq!(a.metrics, b.metrics);
    assert_ne!(a.trajectory, c.trajectory);
}
