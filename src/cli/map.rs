//! `p3d map RECORDING --method M --out DIR`: build a map from a recorded session, and
//! `p3d map-score`: compare a map with a world's walls.

use std::path::{Path, PathBuf};

use clap::Args;
use nalgebra::Point2;
use p3d_protocol::capture::Record;

use super::replay::{load_capture, RawDir};
use super::CliError;
use crate::map_pipeline::builder::{PoseSource, SonarModelChoice};
use crate::map_pipeline::output::write_outputs;
use crate::map_pipeline::scoring::{pose_deg, score_against_world};
use crate::map_pipeline::{CompassCalibration, HeadingSource, MapBuildConfig, MapBuilder};
use crate::mapping::Method;

/// A method name, or `all`.
#[derive(Debug, Clone, Copy)]
pub enum MethodArg {
    /// One method.
    One(Method),
    /// Every method, one folder each.
    All,
}

/// Parses `--method`.
pub(super) fn parse_method(s: &str) -> Result<MethodArg, String> {
    if s.eq_ignore_ascii_case("all") {
        return Ok(MethodArg::All);
    }
    s.parse::<Method>().map(MethodArg::One).map_err(|_| {
        format!("unknown method {s:?}: use log-odds, bayes, dempster-shafer, himm, thesis or all")
    })
}

/// Options shared by every command that builds maps.
#[derive(Debug, Args, Clone)]
pub struct MapOptions {
    /// Update rule: log-odds, bayes, dempster-shafer, himm, thesis (or all, for `p3d map`).
    #[arg(long, default_value = "log-odds", value_parser = parse_method)]
    pub method: MethodArg,
    /// Cell size, mm.
    #[arg(long, default_value_t = 50.0)]
    pub resolution: f64,
    /// Heading source.
    #[arg(long, value_enum, default_value_t = HeadingSource::Odometry)]
    pub heading: HeadingSource,
    /// Compass calibration from `p3d calibrate-compass`.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
    /// The thesis method's acceptance threshold on P (the thesis text: 0.5; its code: 0.95).
    #[arg(long, default_value_t = 0.5)]
    pub thesis_threshold: f64,
    /// Sensor model: ray (simulators that trace one ray per transducer: MobileSim, AMRISim),
    /// beam (real sonar, p3d sim's realistic sonar), or auto (from the robot's identity).
    #[arg(long, value_enum, default_value_t = SonarModelChoice::Auto)]
    pub sonar_model: SonarModelChoice,
    /// Pose source: odometry, or true (a simulator's SIMSTAT ground truth, recorded with
    /// `p3d connect --true-pose`).
    #[arg(long, value_enum, default_value_t = PoseSource::Odometry)]
    pub pose: PoseSource,
}

impl MapOptions {
    /// The build configuration for one method.
    pub fn build_config(&self, method: Method) -> Result<MapBuildConfig, CliError> {
        if !(self.resolution.is_finite() && self.resolution >= 5.0 && self.resolution <= 1000.0) {
            return Err(CliError::Other(format!(
                "--resolution must be between 5 and 1000 mm, got {}",
                self.resolution
            )));
        }
        super::validate::Bound {
            max_inclusive: false,
            ..super::validate::Bound::positive("--thesis-threshold", 1.0, "")
        }
        .check(self.thesis_threshold)?;
        let calibration = match &self.calibration {
            Some(p) => CompassCalibration::load(p).map_err(CliError::from)?,
            None => CompassCalibration::identity(),
        };
        Ok(MapBuildConfig {
            method,
            resolution_mm: self.resolution,
            heading: self.heading,
            calibration,
            thesis_accept_above: self.thesis_threshold,
            sonar_model: self.sonar_model,
            pose: self.pose,
            ..MapBuildConfig::default()
        })
    }

    /// The methods asked for.
    pub fn methods(&self) -> Vec<Method> {
        match self.method {
            MethodArg::One(m) => vec![m],
            MethodArg::All => Method::ALL.to_vec(),
        }
    }
}

/// Arguments of `p3d map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// A recording (`p3d connect --record`, or any capture in the shared JSON-lines format).
    pub recording: PathBuf,
    #[command(flatten)]
    pub map: MapOptions,
    /// Output folder (with `--method all`, one subfolder per method).
    #[arg(long, default_value = "p3d-out/map")]
    pub out: PathBuf,
    /// Also score the map against this world (bundled name, random:SEED or .map file).
    #[arg(long)]
    pub world: Option<String>,
    /// Where the recording started in the world: X,Y,TH (mm, mm, degrees); default the
    /// world's RobotHome.
    #[arg(long, value_parser = super::sim::parse_pose, allow_hyphen_values = true)]
    pub start: Option<(f64, f64, f64)>,
    /// How to read RECORDING when it is a RosAria bag (see `p3d import`).
    #[command(flatten)]
    pub bag: super::bags::BagOptions,
}

/// Runs `p3d map`. Everything is checked before anything is written, and the maps replace
/// the previous run's in `--out` as a whole (see [`crate::fsutil::StagingDir`]).
pub(super) fn run(a: MapArgs) -> Result<(), CliError> {
    let cap = if super::bags::is_bag(&a.recording)? {
        let (cap, summary) = super::bags::import(&a.recording, &a.bag)?;
        note!("{summary}");
        cap
    } else {
        load_capture(&a.recording, RawDir::S2c)?
    };
    let methods = a.map.methods();
    let world = match &a.world {
        Some(w) => Some(super::sim::load_world(w)?),
        None => None,
    };
    let params = a
        .bag
        .params
        .as_deref()
        .map(super::connect::load_params)
        .transpose()?;
    let mut builders = methods
        .iter()
        .map(|m| {
            let mut bc = a.map.build_config(*m)?;
            bc.params = params.clone();
            MapBuilder::new(bc).map_err(CliError::from)
        })
        .collect::<Result<Vec<_>, _>>()?;
    // A map that would be empty, or a method the robot cannot serve (the thesis method on a
    // robot without sonar 8), is said and not written.
    let mut failed = Vec::new();
    for b in &mut builders {
        for r in &cap.records {
            if let Record::Data(d) = r {
                b.on_record(d);
            }
        }
        if let Err(e) = b.finish() {
            eprintln!("{}: no map written: {e}", b.method());
            failed.push((b.method(), e));
        }
    }
    // With several methods the others stand; when nothing could be made, fail before any
    // file is touched (earlier output stays as it was).
    if let Some((m, e)) = failed.first().filter(|_| failed.len() == methods.len()) {
        return Err(CliError::MapBuild {
            method: *m,
            source: e.clone(),
        });
    }
    let werr = |source| CliError::Write {
        what: a.out.display().to_string(),
        source,
    };
    let staging = crate::fsutil::StagingDir::create(&a.out).map_err(werr)?;
    let mut lines = Vec::new();
    for b in builders.iter().filter(|b| b.check().is_ok()) {
        let method = b.method();
        let dir = if methods.len() > 1 {
            staging.path().join(method.to_string())
        } else {
            staging.path().to_path_buf()
        };
        let files = write_outputs(&dir, b).map_err(CliError::from)?;
        let st = b.stats();
        lines.push(format!(
            "{method}: {} SIPs, {} sonar readings ({} model{}{}) -> {}",
            st.sips,
            st.readings,
            st.sonar_model.map_or("no", |k| k.name()),
            if st.artefacts > 0 {
                format!(
                    ", {} artefact readings at {:?} dropped",
                    st.artefacts,
                    b.artefact_ranges()
                )
            } else {
                String::new()
            },
            if st.contradicted > 0 {
                format!(", {} multipath echoes dropped", st.contradicted)
            } else {
                String::new()
            },
            staging.final_path(&files.png).display()
        ));
        if let Some(world) = &world {
            let start = match a.start {
                Some((x, y, th)) => pose_deg(x, y, th),
                None => world.start_pose(),
            };
            let path: Vec<Point2<f64>> = b
                .path()
                .iter()
                .map(|p| Point2::new(p.x_mm, p.y_mm))
                .collect();
            let score = score_against_world(b.map(), world, &start, &path);
            lines.push(format!("  {score}"));
        }
    }
    staging.commit("p3d map").map_err(werr)?;
    for l in lines {
        say!("{l}");
    }
    Ok(())
}

/// Arguments of `p3d map-score`.
#[derive(Debug, Args)]
pub struct MapScoreArgs {
    /// The map's ROS YAML file (as `p3d map` / `p3d demo` write it).
    #[arg(long)]
    pub map: PathBuf,
    /// The world: a bundled world's name, random:SEED or an ARIA .map file.
    #[arg(long)]
    pub world: String,
    /// The map's origin in the world: X,Y,TH (mm, mm, degrees); default the world's RobotHome.
    #[arg(long, value_parser = super::sim::parse_pose, allow_hyphen_values = true)]
    pub start: Option<(f64, f64, f64)>,
    /// The robot's path for recall's "within reach" (default: trajectory.csv beside the map,
    /// if present; without one every wall counts as within reach).
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Print the score as one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn read_trajectory(path: &Path) -> Result<Vec<Point2<f64>>, CliError> {
    let text = crate::fsutil::read_text_io(path, crate::fsutil::MAX_TRAJECTORY_BYTES).map_err(
        |source| CliError::Read {
            path: path.to_path_buf(),
            source,
        },
    )?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        let num = |k: usize| v.get(k).and_then(|s| s.trim().parse::<f64>().ok());
        match (num(1), num(2)) {
            (Some(x), Some(y)) if x.is_finite() && y.is_finite() => out.push(Point2::new(x, y)),
            _ => {
                return Err(CliError::BadFile {
                    path: path.to_path_buf(),
                    reason: format!("line {}: expected t,x_mm,y_mm,...", i + 1),
                })
            }
        }
    }
    Ok(out)
}

/// Runs `p3d map-score`.
pub(super) fn run_score(a: MapScoreArgs) -> Result<(), CliError> {
    // The reader's errors name the file already.
    let map = crate::mapping::output::read_ros_map(&a.map).map_err(CliError::from)?;
    let world = super::sim::load_world(&a.world)?;
    let start = match a.start {
        Some((x, y, th)) => pose_deg(x, y, th),
        None => world.start_pose(),
    };
    let traj_path = a.trajectory.clone().or_else(|| {
        let p = a.map.with_file_name("trajectory.csv");
        p.exists().then_some(p)
    });
    let traj = match &traj_path {
        Some(p) => read_trajectory(p)?,
        None => Vec::new(),
    };
    let score = score_against_world(&map, &world, &start, &traj);
    if a.json {
        say!("{}", serde_json::to_string(&score).map_err(CliError::from)?);
    } else {
        say!("map {} against world {}:", a.map.display(), a.world);
        say!("{score}");
    }
    Ok(())
}
