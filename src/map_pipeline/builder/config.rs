//! What a map build is asked to do ([`MapBuildConfig`]) and why one can fail.

use serde::Serialize;

use super::artefact::ArtefactConfig;
use super::source::SonarModelChoice;
use crate::map_pipeline::compass::{CompassCalibration, HeadingSource};
use p3d_protocol::params::RobotParams;

use crate::mapping::{Method, ThesisConfig, UpdaterConfigs};

/// Where the robot's pose comes from (`--pose`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// The robot's odometry (and the heading source), as a real robot knows it.
    #[default]
    Odometry,
    /// A simulator's ground truth from SIMSTAT packets (record with `--true-pose`), to tell
    /// sensor-model error from odometry error.
    True,
}

/// The multipath test; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContradictionConfig {
    /// Test on (the default); never applied to the thesis method or HIMM.
    pub enabled: bool,
    /// A cell with occupancy above this is certain; `None`: 0.9, or 0.99 for
    /// Dempster-Shafer, whose pignistic occupancy passes 0.9 after a single strong echo.
    pub confirmed_above: Option<f32>,
    /// How far before the echo the certain cell must be, mm (pose error and cell size).
    pub margin_mm: f64,
    /// Beam readings are tested along the axis and along two lines this far off it on
    /// either side, degrees (an echo's surface may be anywhere in the cone).
    pub spread_deg: f64,
}

impl Default for ContradictionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            confirmed_above: None,
            margin_mm: 200.0,
            spread_deg: 10.0,
        }
    }
}

/// How a map is built.
#[derive(Debug, Clone)]
pub struct MapBuildConfig {
    /// Update rule.
    pub method: Method,
    /// Cell size, mm.
    pub resolution_mm: f64,
    /// Heading source (odometry poses only).
    pub heading: HeadingSource,
    /// Compass calibration (identity when absent).
    pub calibration: CompassCalibration,
    /// Range a sonar reports for "no echo", mm.
    pub sonar_max_range_mm: f64,
    /// Beam echoes from farther than this are used as "no echo" (free space only, up to each
    /// rule's free-space limit): at 2 m a 30° beam is 1.1 m wide, so a far echo says little
    /// about where the obstacle is, and marking its whole arc occupied costs more precision
    /// than it gains recall; and the realistic sonar's multipath echoes (a glancing
    /// reflection that came back off something farther away) are long ones. The thesis used
    /// only echoes below 1.5 m.
    ///
    /// How the beam defaults were chosen (2000 mm here, log-odds logit 0.57 with falloff
    /// 0.75 and guard 0.75/0.1, Bayes guard 0.8/0.1, Dempster-Shafer MaxOccupied 0.3 and
    /// guard 0.9/0.1, the multipath test at +-10°): `examples/map_tuning.rs` on `p3d demo`
    /// recordings of the five bundled worlds, seeds 0 and 1, odometry error on, with the
    /// realistic and the textbook sonar; then checked, unchanged, on four generated mazes
    /// the tuning never saw (log-odds precision/recall worst 0.946/0.912 realistic and
    /// 0.952/0.988 textbook there; Bayes 0.973/0.917 and 0.970/0.990).
    pub max_trusted_range_mm: f64,
    /// The same for beam echoes read by HIMM, which uses only the acoustic axis of a beam
    /// (so no arc to be wrong about; 3000 mm, its limit before the beam limit fell to 2 m).
    pub max_trusted_axis_range_mm: f64,
    /// The same for ray echoes. A ray's echo is a point, but a heading error of one degree
    /// moves a point 4 m away by 70 mm.
    pub max_trusted_ray_range_mm: f64,
    /// Use "no echo" readings as evidence of free space. Off by default: a sonar that hears
    /// nothing has usually met a smooth wall at a glancing angle and had its pulse reflected
    /// away (specular reflection), so its silence says nothing about the space in its cone,
    /// and treating it as free erases walls the other readings found.
    pub use_no_echo: bool,
    /// Time between two firings of one sonar bank, s.
    pub fire_period_s: f64,
    /// The thesis method's acceptance threshold on the fused P. The thesis text says 0.5;
    /// its code says 0.95, which with the code's bugs fixed accepts nothing (see
    /// [`crate::mapping::thesis`]).
    pub thesis_accept_above: f64,
    /// Which sensor model reads the sonar.
    pub sonar_model: SonarModelChoice,
    /// Where poses come from.
    pub pose: PoseSource,
    /// Fixed-range artefact detection.
    pub artefacts: ArtefactConfig,
    /// The multipath test.
    pub contradiction: ContradictionConfig,
    /// The update rules' own parameters.
    pub updaters: UpdaterConfigs,
    /// The robot's parameters (`--params FILE`, as the client's handshake uses them);
    /// `None`: from the subclass the robot names in its SYNC2 reply, as the handshake does
    /// without a file.
    pub params: Option<RobotParams>,
}

impl Default for MapBuildConfig {
    fn default() -> Self {
        Self {
            method: Method::LogOdds,
            resolution_mm: 50.0,
            heading: HeadingSource::Odometry,
            calibration: CompassCalibration::identity(),
            sonar_max_range_mm: 5000.0,
            max_trusted_range_mm: 2000.0,
            max_trusted_axis_range_mm: 3000.0,
            max_trusted_ray_range_mm: 4000.0,
            use_no_echo: false,
            fire_period_s: 0.040,
            thesis_accept_above: ThesisConfig::as_written().accept_above,
            sonar_model: SonarModelChoice::Auto,
            pose: PoseSource::Odometry,
            artefacts: ArtefactConfig::default(),
            contradiction: ContradictionConfig::default(),
            updaters: UpdaterConfigs::default(),
            params: None,
        }
    }
}

/// Why a finished build gives no usable map.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapBuildError {
    /// No SIP was fed: nothing to map.
    #[error("the stream holds no SIPs (no robot data to map)")]
    NoSips,
    /// `--pose true`, but no SIMSTAT packet was seen (a real robot, or recorded without
    /// `--true-pose`).
    #[error(
        "--pose true needs the simulator's SIMSTAT packets, and the stream has none \
         (record with `p3d connect --true-pose`, or map with --pose odometry)"
    )]
    NoTruePose,
    /// The method needs a sonar the stream lacks (the thesis method: 7 and 8).
    #[error(
        "the {method} method needs sonar {sonar}, which this robot {why}; use another method \
         (log-odds, bayes, dempster-shafer or himm)"
    )]
    MissingSonar {
        /// The method that needs it.
        method: Method,
        /// The sonar number.
        sonar: u8,
        /// Completes "which this robot ...": does not have, or never reported.
        why: &'static str,
    },
    /// No reading marked any cell; the counts are [`super::BuildStats`]'s, to say why.
    #[error(
        "no sonar reading marked the map ({readings} readings, {no_echo} without echo, \
         {artefacts} artefacts, {contradicted} multipath): nothing to write"
    )]
    EmptyMap {
        /// Sonar readings integrated.
        readings: u64,
        /// Readings without an echo (maximum range).
        no_echo: u64,
        /// Readings dropped as fixed-range artefacts.
        artefacts: u64,
        /// Echoes dropped as multipath.
        contradicted: u64,
    },
}
