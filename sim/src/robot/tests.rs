use super::*;
use crate::compass::CompassModel;
use crate::sonar::RealisticSonar;
use crate::world::{MapFile, Segment, Surface, World};
use nalgebra::Vector2;
use p3d_protocol::odometry::Odometry;

fn config(sonar: SonarModel, odo: OdometryErrorMode) -> RobotConfig {
    RobotConfig {
        model: RobotModel::for_subclass("p3dx"),
        sonar,
        compass: Compass {
            model: CompassModel::Ideal,
            noise_deg: 0.0,
        },
        odometry_error: odo,
        bumpers: true,
        motors_at_start: true,
        battery_dv: 130,
        seed: 1,
        mobilesim_timing: false,
    }
}

fn box_world() -> World {
    let text = include_str!("../../worlds/box10m.map");
    World::from_map(&MapFile::parse(text).unwrap())
}

fn run(r: &mut SimRobot, w: &World, seconds: f64) {
    let steps = (seconds / 0.01).round() as usize;
    for _ in 0..steps {
        r.step(0.01, w);
    }
}

#[test]
fn drives_into_the_block_and_stalls_with_front_bumpers() {
    let w = box_world();
    let mut r = SimRobot::new(
        config(SonarModel::MobileSim, OdometryErrorMode::None),
        w.start_pose(),
    );
    r.drive.set_vel(400.0);
    run(&mut r, &w, 10.0);
    // The block's face is at x = 2000, the body's front 210 mm ahead of the centre.
    let x = r.true_pose.translation.x;
    assert!(x < 1790.0 + 1.0 && x > 1750.0, "{x}");
    assert!(r.stalled());
    let (front, rear) = r.bumpers();
    assert_ne!(front, 0);
    assert_eq!(rear, 0);
    // Square hit: the middle segments.
    assert!(front & 0b00100 != 0, "{front:05b}");
    let sip = r.sip(&w);
    assert!(sip.left_stalled() && sip.right_stalled());
    assert_eq!(sip.front_bumpers(), front);
    assert_eq!(r.collisions, 1);
    // Backing away clears it.
    r.drive.set_vel(-200.0);
    run(&mut r, &w, 1.0);
    assert!(!r.stalled());
    assert_eq!(r.bumpers(), (0, 0));
}

#[test]
fn reversing_into_a_wall_presses_the_rear_ring() {
    let w = box_world();
    let mut r = SimRobot::new(
        config(SonarModel::MobileSim, OdometryErrorMode::None),
        Isometry2::new(Vector2::new(-4000.0, 0.0), 0.0),
    );
    r.drive.set_vel(-300.0);
    run(&mut r, &w, 8.0);
    assert!(r.stalled());
    assert_eq!(r.bumpers().0, 0);
    assert_ne!(r.bumpers().1, 0);
}

#[test]
fn no_bumper_option_matches_mobilesim() {
    let w = box_world();
    let mut c = config(SonarModel::MobileSim, OdometryErrorMode::None);
    c.bumpers = false;
    let mut r = SimRobot::new(c, w.start_pose());
    r.drive.set_vel(400.0);
    run(&mut r, &w, 10.0);
    let sip = r.sip(&w);
    assert_eq!(sip.stall_bumpers, 0x0101);
}

#[test]
fn rotation_is_allowed_while_touching_a_wall() {
    // A wall right at the robot's front: turning in place must still work.
    let w = World::from_segments(
        vec![Segment {
            a: Point2::new(215.0, -3000.0),
            b: Point2::new(215.0, 3000.0),
            surface: Surface::Smooth,
        }],
        Isometry2::identity(),
    );
    let mut r = SimRobot::new(
        config(SonarModel::MobileSim, OdometryErrorMode::None),
        Isometry2::identity(),
    );
    r.drive.set_rot_vel(-60.0);
    run(&mut r, &w, 0.5);
    // The body's corners swing toward the wall; turning a little is possible.
    assert!(r.true_pose.rotation.angle() < 0.0);
}

#[test]
fn odometry_decodes_to_the_true_motion_without_error() {
    let w = box_world();
    let mut r = SimRobot::new(
        config(SonarModel::MobileSim, OdometryErrorMode::None),
        w.start_pose(),
    );
    let mut odo = Odometry::new(r.config.model.conversions());
    let feed = |r: &mut SimRobot, odo: &mut Odometry| {
        let s = r.sip(&w);
        odo.on_sip(s.x_raw, s.y_raw, s.th_raw);
    };
    feed(&mut r, &mut odo);
    r.drive.set_vel(300.0);
    r.drive.set_rot_vel(20.0);
    for _ in 0..60 {
        run(&mut r, &w, 0.1);
        feed(&mut r, &mut odo);
    }
    let p = odo.pose();
    let t = r.true_pose;
    assert!((p.x_mm - t.translation.x).abs() < 3.0, "{p:?} {t:?}");
    assert!((p.y_mm - t.translation.y).abs() < 3.0, "{p:?} {t:?}");
    // The client decodes with AngleConvFactor 0.00153, not 2π/4096: 0.26% off.
    let th = t.rotation.angle().to_degrees();
    assert!(
        (p.th_deg - th).abs() < 0.003 * th.abs() + 0.1,
        "{} vs {th}",
        p.th_deg
    );
}

#[test]
fn odometry_error_modes_drift_differently() {
    let drift = |mode| {
        let w = World::empty();
        let mut r = SimRobot::new(config(SonarModel::MobileSim, mode), Isometry2::identity());
        r.drive.set_vel(500.0);
        run(&mut r, &w, 20.0);
        let t = r.true_pose.translation;
        ((r.odo.x - t.x).powi(2) + (r.odo.y - t.y).powi(2)).sqrt()
    };
    assert!(drift(OdometryErrorMode::None) < 1e-6);
    // ~9.85 m at 0.75 %: 74 mm.
    let c = drift(OdometryErrorMode::Constant);
    assert!((c - 9850.0 * 0.0075).abs() < 5.0, "{c}");
    let rnd = drift(OdometryErrorMode::RandomEachUpdate);
    assert!(rnd > 0.0 && rnd < c, "{rnd}");
}

#[test]
fn same_seed_same_run() {
    let go = |seed| {
        let w = box_world();
        let mut c = config(
            SonarModel::Realistic(RealisticSonar::default()),
            OdometryErrorMode::RandomEachUpdate,
        );
        c.seed = seed;
        let mut r = SimRobot::new(c, w.start_pose());
        r.drive.set_vel(300.0);
        r.drive.set_rot_vel(10.0);
        let mut sips = Vec::new();
        for _ in 0..50 {
            run(&mut r, &w, 0.1);
            sips.push(r.sip(&w));
        }
        sips
    };
    assert_eq!(go(5), go(5));
    assert_ne!(go(5), go(6));
}

/// A robot with the realistic sonar and exact odometry at `w`'s start.
fn realistic_robot(w: &World) -> SimRobot {
    SimRobot::new(
        config(
            SonarModel::Realistic(RealisticSonar::default()),
            OdometryErrorMode::None,
        ),
        w.start_pose(),
    )
}

#[test]
fn realistic_sips_carry_about_five_readings() {
    let w = box_world();
    let mut r = realistic_robot(&w);
    r.set_sonar(true);
    let mut counts = Vec::new();
    for _ in 0..20 {
        run(&mut r, &w, 0.1);
        counts.push(r.sip(&w).sonar.len());
    }
    assert!(counts.iter().all(|n| (4..=6).contains(n)), "{counts:?}");
    r.set_sonar(false);
    run(&mut r, &w, 0.1);
    let s = r.sip(&w);
    assert!(s.sonar.is_empty() && !s.sonar_enabled());
}

#[test]
fn a_robot_started_late_fires_from_its_start() {
    let w = box_world();
    let mut r = realistic_robot(&w);
    r.start_clock(60.0);
    run(&mut r, &w, 0.1);
    // 0.1 s of firing: two or three rounds of both banks, not every transducer (as if it had
    // fired since 0).
    let n = r.sip(&w).sonar.len();
    assert!((4..=6).contains(&n), "{n} readings");
}

#[test]
fn simstat_reports_truth() {
    let w = box_world();
    let mut r = SimRobot::new(
        config(SonarModel::MobileSim, OdometryErrorMode::None),
        w.start_pose(),
    );
    r.teleport(Isometry2::new(
        Vector2::new(1000.0, -500.0),
        45f64.to_radians(),
    ));
    let s = r.simstat(100, 100, 100);
    assert_eq!((s.true_x_mm, s.true_y_mm, s.true_th_deg), (1000, -500, 45));
    assert!(r.laser.moved);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// The odometric heading's kept sine and cosine stay the library's, to far below a
    /// millimetre's worth over a kilometre, through small turns, jumps and the wrap at pi.
    #[test]
    fn the_kept_sine_and_cosine_are_the_librarys(
        start in -3.2..3.2f64,
        turns in proptest::collection::vec((-0.03..0.03f64, proptest::bool::weighted(0.01)), 1..5000),
    ) {
        let mut kept = motion::OdoTrig::default();
        let mut a = start;
        for (turn, jump) in turns {
            a = if jump { -a * 0.7 } else { p3d_protocol::units::fix_angle_rad(a + turn) };
            let (s, c) = kept.sin_cos(a);
            let (ws, wc) = a.sin_cos();
            proptest::prop_assert!((s - ws).abs() < 1e-13 && (c - wc).abs() < 1e-13,
                "{a}: ({s}, {c}) against ({ws}, {wc})");
        }
    }
}
