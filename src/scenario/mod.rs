//! Scenarios: the controller on the bundled simulator, in-process and on paused tokio time,
//! scored from the simulator's true trajectory.
//!
//! [`run_scenario`] starts a [`Simulator`] on the chosen world and sonar model, connects the
//! client through an in-memory duplex (so paused time never races the data in flight), runs
//! the controller for the simulated duration, and returns a [`ScenarioReport`]: the true
//! trajectory, the [`metrics`] (band distance per sample, band share, clearance, collisions,
//! circuits, convex corners passed, time to find the wall), the controller's statistics and
//! the collisions the client itself reported. Every [`RobotState`] the controller acts on
//! also goes to a hook, so a caller can map while the robot drives (`p3d demo`).
//!
//! The same configuration and seed give the same report: the simulator draws all its noise
//! from the seed, and under paused time the clock only moves when every task waits.
//!
//! ```no_run
//! use p3d::controller::Params;
//! use p3d::scenario::{run_scenario, ScenarioConfig, SonarChoice};
//! let cfg = ScenarioConfig::new("world1", SonarChoice::Realistic, Params::fixed());
//! let mut states = 0;
//! let report = run_scenario(&cfg, &mut |_state| states += 1).unwrap();
//! println!("{}", report.summary());
//! ```

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod geometry;
pub mod metrics;

use std::path::PathBuf;
use std::time::Duration;

use nalgebra::{Isometry2, Vector2};
use p3d_sim::model::RobotModel;
use p3d_sim::odometry_error::OdometryErrorMode;
use p3d_sim::robot::TrajectoryPoint;
use p3d_sim::session::SessionKind;
use p3d_sim::sonar::{RealisticSonar, SonarModel};
use p3d_sim::world::{resolve, MapError, World};
use p3d_sim::{SimConfig, Simulator};
use serde::Serialize;

use crate::client::{ClientConfig, ConnectError, Robot, RobotEvent, RobotState, Taps};
use crate::controller::{task, Controller, ControllerError, Params, Preset, RunStats, TraceWriter};
use crate::transport::FnConnector;

pub use metrics::{Metrics, MetricsConfig, Sample};

/// Which simulated sonar (also the `--sonar` values of `p3d sim` and `p3d demo`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum SonarChoice {
    /// p3d's realistic model: 30° cones, specular walls, firing timing, noise, and a real
    /// P3-DX's multipath echoes and fixed-range artefact.
    Realistic,
    /// The realistic model without multipath and artefacts (p3d's sonar before it learnt
    /// them).
    Textbook,
    /// MobileSim's: one noiseless ray per transducer, all of them every SIP.
    #[value(name = "mobilesim")]
    MobileSim,
}

impl SonarChoice {
    /// The simulator's model for this choice.
    pub fn model(self) -> SonarModel {
        match self {
            Self::Realistic => SonarModel::Realistic(RealisticSonar::default()),
            Self::Textbook => SonarModel::Realistic(RealisticSonar::ideal()),
            Self::MobileSim => SonarModel::MobileSim,
        }
    }

    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Realistic => "realistic",
            Self::Textbook => "textbook",
            Self::MobileSim => "mobilesim",
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct ScenarioConfig {
    /// A bundled world (`world1`, `world2`, `world3`, `mapping-room`, `box10m`), a generated one
    /// (`random:SEED`) or a map path.
    pub world: String,
    /// Sonar model; everything else is the simulator's default (10 ms physics, bumpers,
    /// ideal compass).
    pub sonar: SonarChoice,
    /// Simulator seed.
    pub seed: u64,
    /// Odometry error on (the simulator's random-each-update model) or off.
    pub odometry_error: bool,
    /// Controller parameters.
    pub params: Params,
    /// Simulated seconds of control.
    pub duration_s: f64,
    /// Start pose (mm, mm, degrees) instead of the map's RobotHome.
    pub start: Option<[f64; 3]>,
    /// Write the controller trace here.
    pub trace: Option<PathBuf>,
    /// Ask the simulator for the true pose before every SIP, so each [`RobotState`] given to
    /// the hook carries it (`RobotState::true_pose`).
    pub true_pose: bool,
    /// The robot has its rear sonar array (false: front array only).
    pub rear_sonar: bool,
    /// How the run is scored.
    pub metrics: MetricsConfig,
}

impl ScenarioConfig {
    /// 20 simulated minutes, seed 0, odometry error on, no trace.
    pub fn new(world: &str, sonar: SonarChoice, params: Params) -> Self {
        Self {
            world: world.to_string(),
            sonar,
            seed: 0,
            odometry_error: true,
            params,
            duration_s: 1200.0,
            start: None,
            trace: None,
            true_pose: false,
            rear_sonar: true,
            metrics: MetricsConfig::default(),
        }
    }

    /// The simulator configuration this describes.
    pub fn sim_config(&self) -> SimConfig {
        SimConfig {
            sonar: self.sonar.model(),
            odometry_error: if self.odometry_error {
                OdometryErrorMode::RandomEachUpdate
            } else {
                OdometryErrorMode::None
            },
            seed: self.seed,
            keep_trajectory: true,
            rear_sonar: self.rear_sonar,
            start: self
                .start
                .map(|[x, y, th]| Isometry2::new(Vector2::new(x, y), th.to_radians())),
            ..SimConfig::default()
        }
    }
}

/// Why a scenario could not run.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The world is neither bundled nor a readable map.
    #[error("world {world:?}: {source}")]
    World {
        /// As given.
        world: String,
        /// Why.
        source: MapError,
    },
    /// The duration is not a positive number of seconds.
    #[error("the duration must be a positive number of seconds, not {0}")]
    Duration(f64),
    /// The client could not connect to the simulator.
    #[error("cannot connect to the simulator: {0}")]
    Connect(#[from] ConnectError),
    /// The controller failed.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The trace file could not be created.
    #[error("cannot create the trace {path}: {source}")]
    Trace {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// No runtime.
    #[error("cannot start the runtime: {0}")]
    Runtime(#[source] std::io::Error),
}

/// What happened.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioReport {
    /// World, as given.
    pub world: String,
    /// Sonar model.
    pub sonar: SonarChoice,
    /// Seed.
    pub seed: u64,
    /// The preset the parameters started from.
    pub preset: Preset,
    /// Simulated seconds of control.
    pub duration_s: f64,
    /// Simulator time when the controller started, s (trajectory times are simulator times).
    pub started_at_s: f64,
    /// The true trajectory from the controller's start, one point per SIP.
    pub trajectory: Vec<TrajectoryPoint>,
    /// The scores.
    pub metrics: Metrics,
    /// The controller's statistics.
    pub run: RunStats,
    /// Stall events the client reported.
    pub client_stalls: u32,
    /// Bump events the client reported.
    pub client_bumps: u32,
    /// Times the simulator blocked the robot's translation.
    pub sim_collisions: u64,
}

impl ScenarioReport {
    /// No stall and no bump, by the simulator's flags and by the client's events.
    pub fn collision_free(&self) -> bool {
        self.metrics.collisions == 0
            && self.client_stalls == 0
            && self.client_bumps == 0
            && self.sim_collisions == 0
    }

    /// One line of figures.
    pub fn summary(&self) -> String {
        let m = &self.metrics;
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
        let corners: Vec<String> = m
            .corners
            .iter()
            .map(|c| format!("{:.0}°x{}", c.corner.exterior_deg, c.passes))
            .collect();
        format!(
            "{} {} {}: acquired {} s, first circuit {} s ({} circuits), band {:.1}% \
             (median {} mm, lost {:.1}%), min clearance {:.0} mm, collisions {} \
             (client stalls {}, bumps {}), corners [{}], {:.0} m, wall followed {:.0}%",
            self.world,
            self.sonar.name(),
            self.preset,
            opt(m.acquired_s),
            opt(m.circuits_s.first().copied()),
            m.circuits_s.len(),
            100.0 * m.band_share,
            opt(m.band_median_mm),
            100.0 * m.lost_share,
            m.min_clearance_mm,
            m.collisions,
            self.client_stalls,
            self.client_bumps,
            corners.join(" "),
            m.travelled_mm / 1000.0,
            100.0 * m.wall_followed_share
        )
    }
}

/// Runs a scenario on its own single-threaded runtime with paused time (as fast as the CPU
/// allows, deterministic). Call from outside any runtime; inside one, use
/// [`run_scenario_async`].
pub fn run_scenario(
    cfg: &ScenarioConfig,
    hook: &mut dyn FnMut(&RobotState),
) -> Result<ScenarioReport, ScenarioError> {
    run_scenario_recorded(cfg, hook, Taps::default())
}

/// [`run_scenario`] with taps on the client's link: a byte-for-byte recording (see
/// [`crate::client::Recorder`]) and subscribers of its decoded stream (a live mapper gets
/// exactly what a later `p3d map` of the recording reads).
pub fn run_scenario_recorded(
    cfg: &ScenarioConfig,
    hook: &mut dyn FnMut(&RobotState),
    taps: Taps,
) -> Result<ScenarioReport, ScenarioError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .start_paused(true)
        .build()
        .map_err(ScenarioError::Runtime)?;
    rt.block_on(run_scenario_async_recorded(cfg, hook, taps))
}

/// [`run_scenario`] on the caller's runtime. For a deterministic run at CPU speed that
/// runtime's time must be paused (`#[tokio::test(start_paused = true)]`,
/// `Builder::start_paused`); otherwise the simulation runs in real time.
pub async fn run_scenario_async(
    cfg: &ScenarioConfig,
    hook: &mut dyn FnMut(&RobotState),
) -> Result<ScenarioReport, ScenarioError> {
    run_scenario_async_recorded(cfg, hook, Taps::default()).await
}

/// [`run_scenario_async`] with taps on the client's link.
pub async fn run_scenario_async_recorded(
    cfg: &ScenarioConfig,
    hook: &mut dyn FnMut(&RobotState),
    taps: Taps,
) -> Result<ScenarioReport, ScenarioError> {
    let duration = Duration::try_from_secs_f64(cfg.duration_s)
        .ok()
        .filter(|d| !d.is_zero())
        .ok_or(ScenarioError::Duration(cfg.duration_s))?;
    let (map, _) = resolve(&cfg.world).map_err(|source| ScenarioError::World {
        world: cfg.world.clone(),
        source,
    })?;
    let sim_cfg = cfg.sim_config();
    let body = RobotModel::for_subclass(&sim_cfg.model).body;
    let sim = Simulator::start(sim_cfg, World::from_map(&map));
    let index = sim.add_robot(SessionKind::MobileSim);
    let link = sim.clone();
    let connector = FnConnector::new("simulator (in-process)", None, move || {
        let s = link.clone();
        async move { Ok(s.connect_in_process(Some(index))) }
    });
    let client = ClientConfig {
        true_pose: cfg.true_pose,
        ..ClientConfig::default()
    };
    let result = drive(cfg, duration, &sim, connector, client, hook, taps).await;
    sim.shutdown().await;
    let (run, started_at_s, stalls, bumps) = result?;
    let (traj, world, sim_collisions) = sim.with_core(|c| {
        (
            c.trajectory(index),
            c.world(),
            c.robot(index).map_or(0, |r| r.collisions),
        )
    });
    let metrics = metrics::score(&traj, started_at_s, &world, &body, &cfg.metrics);
    Ok(ScenarioReport {
        world: cfg.world.clone(),
        sonar: cfg.sonar,
        seed: cfg.seed,
        preset: cfg.params.preset,
        duration_s: cfg.duration_s,
        started_at_s,
        trajectory: traj.into_iter().filter(|p| p.t >= started_at_s).collect(),
        metrics,
        run,
        client_stalls: stalls,
        client_bumps: bumps,
        sim_collisions,
    })
}

type Drive = (RunStats, f64, u32, u32);

async fn drive<F, Fut>(
    cfg: &ScenarioConfig,
    duration: Duration,
    sim: &Simulator,
    connector: FnConnector<F>,
    client: ClientConfig,
    hook: &mut dyn FnMut(&RobotState),
    taps: Taps,
) -> Result<Drive, ScenarioError>
where
    F: FnMut() -> Fut + Send + 'static,
    Fut: std::future::Future<Output = std::io::Result<tokio::io::DuplexStream>> + Send,
{
    // The trace file first: failing to create it must not leave a connected robot behind.
    let mut trace = match &cfg.trace {
        Some(path) => Some(
            TraceWriter::create(path).map_err(|source| ScenarioError::Trace {
                path: path.clone(),
                source,
            })?,
        ),
        None => None,
    };
    let mut robot = Robot::connect_with_taps(connector, client, taps).await?;
    let mut events = robot.take_events();
    let mut controller = Controller::from_params(&cfg.params);
    let started = sim.with_core(|c| c.time());
    let (mut stalls, mut bumps) = (0u32, 0u32);
    let mut count = |e: RobotEvent| match e {
        RobotEvent::Stalled { .. } => stalls += 1,
        RobotEvent::Bumped { .. } => bumps += 1,
        _ => {}
    };
    let mut watch = |st: &RobotState| {
        if let Some(rx) = events.as_mut() {
            while let Ok(e) = rx.try_recv() {
                count(e);
            }
        }
        hook(st);
    };
    let stop = tokio::time::sleep(duration);
    let run = task::run(&robot, &mut controller, trace.as_mut(), &mut watch, stop).await;
    if let Some(rx) = events.as_mut() {
        while let Ok(e) = rx.try_recv() {
            count(e);
        }
    }
    if let Err(e) = robot.disconnect().await {
        tracing::warn!(error = %e, "closing the simulated robot");
    }
    Ok((run?, started, stalls, bumps))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_out_of_range_are_errors_not_panics() {
        for d in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e30] {
            let mut cfg = ScenarioConfig::new("world1", SonarChoice::Realistic, Params::fixed());
            cfg.duration_s = d;
            let e = run_scenario(&cfg, &mut |_| {}).unwrap_err();
            assert!(matches!(e, ScenarioError::Duration(_)), "{d}: {e}");
        }
    }
}
