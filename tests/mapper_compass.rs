//! Compass calibration against the simulator's `thesis-lab` compass (the thesis lab's
//! unequal sectors): after a calibration turn the calibrated heading is within 5° of the
//! truth all the way round; uncalibrated it is not.

use std::time::Duration;

use p3d::client::{ClientConfig, Robot};
use p3d::map_pipeline::calibrate::{calibrate, CalibrateOptions};
use p3d::map_pipeline::CompassCalibration;
use p3d::transport::FnConnector;
use p3d_protocol::units::fix_angle_deg;
use p3d_sim::compass::{Compass, CompassModel};
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};

async fn connect(noise_deg: f64, seed: u64) -> (Simulator, Robot) {
    let cfg = SimConfig {
        compass: Compass {
            model: CompassModel::ThesisLab,
            noise_deg,
        },
        seed,
        ..SimConfig::default()
    };
    let world = World::from_map(&MapFile::parse(bundled("world2").unwrap()).unwrap());
    let sim = Simulator::start(cfg, world);
    let robot = sim.add_robot(SessionKind::MobileSim);
    let s = sim.clone();
    let connector = FnConnector::new("in-process simulator", None, move || {
        let link = s.connect_in_process(Some(robot));
        async move { Ok(link) }
    });
    let client = ClientConfig {
        true_pose: true,
        ..ClientConfig::default()
    };
    let r = Robot::connect_with(connector, client, None).await.unwrap();
    (sim, r)
}

/// Worst error of `cal` over one more full turn, against the simulator's true heading (up to
/// the constant offset between compass zero and map axes).
async fn worst_error(robot: &Robot, cal: &CompassCalibration) -> f64 {
    robot.set_rot_vel(15.0).await.unwrap();
    let mut rx = robot.state();
    let mut errors = Vec::new();
    let mut last = 0;
    while errors.len() < 260 {
        rx.changed().await.unwrap();
        let st = rx.borrow_and_update().clone();
        if st.link.sips == last {
            continue;
        }
        last = st.link.sips;
        let Some(truth) = st.true_pose else { continue };
        // Ideal compass: clockwise from map +y.
        let true_compass = 90.0 - truth.th_deg;
        if std::env::var_os("P3D_DBG").is_some() {
            eprintln!(
                "raw {} cal {:.1} true {:.1} th {:.1}",
                st.compass_deg,
                cal.apply(st.compass_deg),
                true_compass,
                truth.th_deg
            );
        }
        errors.push(fix_angle_deg(cal.apply(st.compass_deg) - true_compass));
    }
    robot.stop().await.unwrap();
    let mut sorted = errors.clone();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted[sorted.len() / 2];
    errors
        .iter()
        .map(|e| fix_angle_deg(e - mid).abs())
        .fold(0.0, f64::max)
}

#[tokio::test(start_paused = true)]
async fn four_sector_calibration_brings_the_thesis_lab_compass_within_5_degrees() {
    let (sim, robot) = connect(0.0, 1).await;
    let (cal, samples) = calibrate(&robot, CalibrateOptions::default())
        .await
        .unwrap();
    assert!(samples.len() > 150, "{} samples", samples.len());
    assert_eq!(cal.sectors, 4);
    let calibrated = worst_error(&robot, &cal).await;
    let raw = worst_error(&robot, &CompassCalibration::identity()).await;
    eprintln!("thesis-lab compass: worst error {raw:.1}° raw, {calibrated:.1}° calibrated");
    assert!(calibrated <= 5.0, "calibrated error {calibrated:.1}°");
    assert!(
        raw > calibrated + 3.0,
        "raw {raw:.1}° vs calibrated {calibrated:.1}°"
    );
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn calibration_holds_with_a_noisy_compass() {
    let (sim, robot) = connect(1.0, 7).await;
    let opts = CalibrateOptions {
        sectors: 8,
        ..CalibrateOptions::default()
    };
    let (cal, _) = calibrate(&robot, opts).await.unwrap();
    let err = worst_error(&robot, &cal).await;
    eprintln!("thesis-lab compass, 1° noise, 8 sectors: worst error {err:.1}°");
    assert!(err <= 5.0, "{err:.1}°");
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
}

#[tokio::test(start_paused = true)]
async fn a_robot_without_a_compass_is_reported() {
    let cfg = SimConfig {
        compass: Compass {
            model: CompassModel::Off,
            noise_deg: 0.0,
        },
        ..SimConfig::default()
    };
    let world = World::from_map(&MapFile::parse(bundled("world2").unwrap()).unwrap());
    let sim = Simulator::start(cfg, world);
    let idx = sim.add_robot(SessionKind::MobileSim);
    let s = sim.clone();
    let connector = FnConnector::new("sim", None, move || {
        let link = s.connect_in_process(Some(idx));
        async move { Ok(link) }
    });
    let robot = Robot::connect_with(connector, ClientConfig::default(), None)
        .await
        .unwrap();
    let err = calibrate(
        &robot,
        CalibrateOptions {
            timeout: Duration::from_secs(40),
            ..CalibrateOptions::default()
        },
    )
    .await
    .unwrap_err();
    assert!(err.to_string().contains("no compass"), "{err}");
    robot.disconnect().await.unwrap();
    sim.shutdown().await;
}
