//! Simulator configuration: everything `p3d sim` takes on its command line.

use nalgebra::Isometry2;

use crate::compass::{Compass, CompassModel};
use crate::model::RobotModel;
use crate::odometry_error::OdometryErrorMode;
use crate::robot::RobotConfig;
use crate::sonar::{RealisticSonar, SonarModel};

/// Simulator settings.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Robot model (subclass): "p3dx", "p3dx-sh", "p3at", "p3at-sh".
    pub model: String,
    /// Name in the SYNC2 reply and CONFIG ("MobileSim", so ARIA knows it is a simulator).
    pub name: String,
    /// Sonar model.
    pub sonar: SonarModel,
    /// Compass.
    pub compass: Compass,
    /// Odometry error.
    pub odometry_error: OdometryErrorMode,
    /// Simulate bumpers (MobileSim does not).
    pub bumpers: bool,
    /// Random seed.
    pub seed: u64,
    /// Physics step, s.
    pub step: f64,
    /// SIP period, s.
    pub sip_cycle: f64,
    /// Watchdog, s.
    pub watchdog: f64,
    /// Time factor: 1 real time, K times faster; 0 as fast as possible.
    pub speed: f64,
    /// Override of the start pose (MobileSim's `--start`).
    pub start: Option<Isometry2<f64>>,
    /// Start poses of the second, third, … robot (`--start` given more than once); robots
    /// beyond the list go to free places around the start.
    pub more_starts: Vec<Isometry2<f64>>,
    /// Record each robot's true trajectory (one point per SIP).
    pub keep_trajectory: bool,
    /// Battery voltage, decivolts.
    pub battery_dv: u16,
    /// MobileSim's timing quirks, for parity runs (see [`SimConfig::mobilesim`]).
    pub mobilesim_timing: bool,
    /// The robot has its rear sonar array (transducers 8-15). Many P3-DX robots have the
    /// front array only: then CONFIG says REAR_SONAR 0 and one transducer fires every 40 ms.
    pub rear_sonar: bool,
    /// Folders SIM_CTRL may load maps from (`--map-dir`); empty: none.
    pub map_dirs: Vec<std::path::PathBuf>,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            model: "p3dx".into(),
            name: "MobileSim".into(),
            sonar: SonarModel::Realistic(RealisticSonar::default()),
            compass: Compass {
                model: CompassModel::Ideal,
                noise_deg: 0.0,
            },
            odometry_error: OdometryErrorMode::RandomEachUpdate,
            bumpers: true,
            seed: 0,
            step: 0.010,
            sip_cycle: 0.100,
            watchdog: 2.0,
            speed: 1.0,
            start: None,
            more_starts: Vec::new(),
            keep_trajectory: false,
            battery_dv: 130,
            mobilesim_timing: false,
            rear_sonar: true,
            map_dirs: Vec::new(),
        }
    }
}

impl SimConfig {
    /// What MobileSim 0.9.8 / AMRISim do, for parity runs (`p3d sim --compat mobilesim`):
    /// its one-ray sonar, no compass, no bumpers, and its timing: 100 ms updates, commands
    /// read at the end of an update and acted on in the next one, reversals without a ramp,
    /// and odometry reported in whole millimetres and whole degrees (protocol.md §4.5).
    pub fn mobilesim() -> Self {
        Self {
            sonar: SonarModel::MobileSim,
            compass: Compass {
                model: CompassModel::Off,
                noise_deg: 0.0,
            },
            bumpers: false,
            step: 0.100,
            mobilesim_timing: true,
            ..Self::default()
        }
    }

    /// The per-robot part.
    pub fn robot_config(&self) -> RobotConfig {
        RobotConfig {
            model: {
                let m = RobotModel::for_subclass(&self.model);
                if self.rear_sonar {
                    m
                } else {
                    m.without_rear_sonar()
                }
            },
            sonar: self.sonar,
            compass: self.compass,
            odometry_error: self.odometry_error,
            bumpers: self.bumpers,
            motors_at_start: true,
            battery_dv: self.battery_dv,
            seed: self.seed,
            mobilesim_timing: self.mobilesim_timing,
        }
    }
}
