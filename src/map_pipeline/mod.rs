//! The mapping pipeline: from a robot's stream (live or recorded) to map files. The
//! algorithms it drives (grids, sensor models, update rules, scoring, file formats) are in
//! [`crate::mapping`], which knows nothing of robots.
//!
//! [`builder::MapBuilder`] turns SIPs into sonar observations and feeds an update rule of
//! [`crate::mapping`]; [`compass`] calibrates the compass and picks the heading source;
//! [`output`] writes the map files; [`feed`] gives a live client's decoded stream to a builder,
//! with the times its recording holds, so a map built live equals one built later from the
//! recording.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod builder;
pub mod calibrate;
pub mod compass;
pub mod feed;
pub mod output;
pub mod scoring;

pub use builder::{BuildStats, MapBuildConfig, MapBuilder, PathPoint};
pub use compass::{CalibrationError, CompassCalibration, HeadingEstimator, HeadingSource};
