//! Writing a built map: PNG, ROS map_server PGM + YAML, ARIA `.map`, the robot's path, and
//! the thesis log. Every file is written atomically.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Point2;

use super::builder::MapBuilder;
use crate::mapping::output::PngOptions;
use crate::mapping::{MapIoError, Thresholds};

/// Files written by [`write_outputs`].
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct OutputFiles {
    /// map.png
    pub png: PathBuf,
    /// map.yaml (ROS)
    pub yaml: PathBuf,
    /// map.pgm (ROS)
    pub pgm: PathBuf,
    /// map.map (ARIA)
    pub aria: PathBuf,
    /// trajectory.csv
    pub trajectory: PathBuf,
    /// thesis.log, for `--method thesis`
    pub thesis_log: Option<PathBuf>,
}

/// Writes every output of `b` into `dir` (created if needed).
pub fn write_outputs(dir: &Path, b: &MapBuilder) -> Result<OutputFiles, MapIoError> {
    std::fs::create_dir_all(dir).map_err(|source| MapIoError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let thresholds = Thresholds::default();
    let map = b.map();
    let path: Vec<Point2<f64>> = b
        .path()
        .iter()
        .map(|p| Point2::new(p.x_mm, p.y_mm))
        .collect();
    let png = dir.join("map.png");
    crate::mapping::output::write_png(
        &png,
        map,
        &path,
        &PngOptions {
            pixels_per_cell: 2,
            ..PngOptions::default()
        },
    )?;
    let yaml = dir.join("map.yaml");
    let ros = crate::mapping::output::write_ros_map(&yaml, map, &thresholds)?;
    // The ARIA map, with the start of the run as RobotHome so that loading it into the
    // simulator puts the robot where the map's frame begins.
    let aria = dir.join("map.map");
    let mut text = crate::mapping::output::encode_aria_map(map, &thresholds);
    if let Some(i) = text.find("\nDATA") {
        text.insert_str(
            i + 1,
            "Cairn: RobotHome 0 0 0 \"\" ICON \"Start of the run\"\n",
        );
    }
    crate::mapping::write_atomic(&aria, text.as_bytes())?;
    let trajectory = dir.join("trajectory.csv");
    let mut csv = String::from("t_s,x_mm,y_mm,th_deg,compass_deg\n");
    for p in b.path() {
        let _ = writeln!(
            csv,
            "{:.3},{:.1},{:.1},{:.2},{:.0}",
            p.t, p.x_mm, p.y_mm, p.th_deg, p.compass_deg
        );
    }
    crate::mapping::write_atomic(&trajectory, csv.as_bytes())?;
    let thesis_log = if b.method() == crate::mapping::Method::Thesis {
        let p = dir.join("thesis.log");
        let mut log = String::new();
        for l in b.thesis_log() {
            let _ = writeln!(log, "{l}");
        }
        crate::mapping::write_atomic(&p, log.as_bytes())?;
        Some(p)
    } else {
        None
    };
    Ok(OutputFiles {
        png,
        yaml: ros.yaml,
        pgm: ros.pgm,
        aria,
        trajectory,
        thesis_log,
    })
}
