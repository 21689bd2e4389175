//! Occupancy-grid mapping from sonar readings.
//!
//! Pure computation (no clock, no tokio); the only I/O is in [`output`], whose writers are
//! atomic. The pieces:
//!
//! * [`grid`]: a tiled [`OccupancyGrid`] that grows without a size limit as the robot explores.
//! * [`sensor_model`]: what one sonar reading says about the cells in its cone — the thesis's
//!   (Murphy's) region model and Thrun's log-odds inverse sensor model.
//! * [`update`]: the update rules behind one trait ([`MapUpdater`]): Bayes, Dempster-Shafer,
//!   HIMM, log-odds, and the thesis program's own two-sonar fusion ([`thesis`]).
//! * [`output`]: PNG, ROS map_server PGM + YAML (writer and reader), ARIA `.map`.
//! * [`score`]: precision / recall / free-space error of a map against ground-truth walls.
//!
//! Frames and units: world frame in millimetres, x right, y up; headings in radians,
//! counter-clockwise, 0 = robot forward (ARIA convention). Poses are
//! [`nalgebra::Isometry2<f64>`]. A sensor pose's x axis is the transducer's acoustic axis.
//!
//! The maths follows `../shared/reference/thesis-digest.md` section 4 and the thesis chapters 3
//! and 4.8; deviations from the thesis code are documented where they are made.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod grid;
pub mod output;
mod raster;
pub mod score;
pub mod sensor_model;
pub mod thesis;
pub mod update;

#[cfg(test)]
mod end_to_end_tests;
#[cfg(test)]
mod test_support;

pub use grid::{CellIndex, CellRect, GeometryError, GridGeometry, OccupancyGrid};
pub use output::{write_atomic, MapIoError};
pub use score::{score_map, MapScore, ScoreConfig};
pub use sensor_model::{
    LogOddsModel, MurphyModel, NoEcho, Regions, SonarModelKind, SonarObservation,
};
pub use thesis::{ThesisConfig, ThesisFrame, ThesisLogLine, ThesisUpdater};
pub use update::{
    new_updater, new_updater_with, BayesConfig, BayesUpdater, BeamUpdater, CellState,
    DempsterShaferConfig, DempsterShaferUpdater, FreeGuard, HimmConfig, HimmUpdater, LogOddsConfig,
    LogOddsUpdater, MapUpdater, Masses, Method, OccupancyMap, ScanReading, SonarScan, Thresholds,
    UpdateStats, UpdaterConfigs,
};
