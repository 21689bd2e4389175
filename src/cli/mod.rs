//! The `p3d` command line: argument types and dispatch. Each subcommand lives in its own
//! module; `main.rs` only installs logging and turns errors into a message and exit code.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

/// `eprintln!` that cannot panic: after a hangup the terminal is gone, and a failed write to
/// it must not turn a clean shutdown into a crash.
macro_rules! note {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// `println!` that cannot panic (`p3d … | head` closes the pipe early).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `eprint!` that cannot panic.
macro_rules! note_inline {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($t)*);
    }};
}

mod bags;
mod calibrate;
mod connect;
mod demo;
mod map;
mod replay;
pub mod ros2;
mod signals;
mod sim;
mod status;
mod teleop;
pub mod validate;
mod view;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Errors a command reports to the user: one clear sentence each.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file is not what the command needs.
    #[error("{path}: {reason}")]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Writing output failed.
    #[error("cannot write {what}: {source}")]
    Write {
        /// What was being written.
        what: String,
        /// Why.
        source: std::io::Error,
    },
    /// Connecting to the robot failed.
    #[error(transparent)]
    Connect(#[from] crate::client::ConnectError),
    /// The robot link failed or refused a command.
    #[error(transparent)]
    Client(#[from] crate::client::ClientError),
    /// A target (serial port or host:port) that does not parse.
    #[error(transparent)]
    Target(#[from] crate::transport::TargetError),
    /// The behaviour controller stopped with an error.
    #[error(transparent)]
    Controller(#[from] crate::controller::task::ControllerError),
    /// Controller parameters that do not hold.
    #[error(transparent)]
    Params(#[from] crate::controller::presets::ParamsError),
    /// The demo failed.
    #[error(transparent)]
    Demo(#[from] crate::demo::DemoError),
    /// A map grid that cannot be made (cell size).
    #[error(transparent)]
    Geometry(#[from] crate::mapping::GeometryError),
    /// A map file that cannot be read or written.
    #[error(transparent)]
    MapIo(#[from] crate::mapping::output::MapIoError),
    /// A compass calibration that cannot be loaded or saved.
    #[error(transparent)]
    Calibration(#[from] crate::map_pipeline::CalibrationError),
    /// The browser view could not start.
    #[error(transparent)]
    View(#[from] crate::view::ViewError),
    /// The simulator's serial pseudo-terminal could not be made.
    #[error(transparent)]
    Serial(#[from] p3d_sim::serial::SerialError),
    /// Output that could not be serialised.
    #[error("cannot format the output as JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The async runtime (or another OS resource a command needs) could not be set up.
    #[error("cannot start {what}: {source}")]
    Setup {
        /// What was being set up.
        what: &'static str,
        /// Why.
        source: std::io::Error,
    },
    /// A map could not be made from the stream.
    #[error("{method}: {source}")]
    MapBuild {
        /// The method.
        method: crate::mapping::Method,
        /// Why.
        source: crate::map_pipeline::builder::MapBuildError,
    },
    /// A task of the command's failed (it panicked).
    #[error("{what} failed: {source}")]
    Task {
        /// Which task.
        what: &'static str,
        /// Why.
        source: tokio::task::JoinError,
    },
    /// A signal stopped the command before it had anything to keep.
    #[error("interrupted {0}")]
    Interrupted(&'static str),
    /// Arguments that do not hold together, or anything else already phrased for the user.
    #[error("{0}")]
    Other(String),
}

/// p3d: driver, simulator and control stack for Pioneer P3-DX robots.
#[derive(Debug, Parser)]
#[command(name = "p3d", version, about, long_about = None)]
pub struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace); RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// The command.
    #[command(subcommand)]
    pub command: Commands,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Commands {
    /// Wall following and mapping on the bundled simulator, in fast simulated time.
    Demo(demo::DemoArgs),
    /// Decode a recorded session (JSON-lines capture or raw .bin) and summarise it, or
    /// verify the client against it (--verify).
    Replay(replay::ReplayArgs),
    /// Connect to a robot (a serial port path, or a TCP host with an optional :port) and show its state.
    Connect(connect::ConnectArgs),
    /// Drive a robot with the arrow keys.
    Teleop(teleop::TeleopArgs),
    /// Run the bundled MobileSim-compatible simulator (TCP 8101, or a pty with --serial).
    Sim(sim::SimArgs),
    /// Build occupancy maps from a recorded session (every method with --method all).
    Map(map::MapArgs),
    /// Score a map (ROS YAML + PGM) against a world's walls.
    MapScore(map::MapScoreArgs),
    /// Turn the robot in place and calibrate its compass.
    CalibrateCompass(calibrate::CalibrateArgs),
    /// Show a recorded session in the browser, with a time slider.
    View(view::ViewArgs),
    /// A RosAria bag (ROS 1 .bag or ROS 2 .mcap) as a p3d capture.
    Import(bags::ImportArgs),
    /// A recording as a ROS 2 bag (MCAP) with the ROS 2 bridge's topics.
    Export(bags::ExportArgs),
}

impl Cli {
    /// Runs the chosen command.
    pub fn run(self) -> Result<(), CliError> {
        match self.command {
            Commands::Demo(a) => demo::run(a),
            Commands::Replay(a) => replay::run(a),
            Commands::Connect(a) => connect::run(a),
            Commands::Teleop(a) => teleop::run(a),
            Commands::Sim(a) => sim::run(a),
            Commands::Map(a) => map::run(a),
            Commands::MapScore(a) => map::run_score(a),
            Commands::CalibrateCompass(a) => calibrate::run(a),
            Commands::View(a) => view::run(a),
            Commands::Import(a) => bags::run_import(a),
            Commands::Export(a) => bags::run_export(a),
        }
    }
}
