//! `p3d demo`: the bundled simulator in-process on fast deterministic time, right-wall
//! following, and sonar mapping, with the map scored against the world's walls.
//!
//! The robot's session goes through the client exactly as a real robot's would, and is
//! recorded byte for byte (`session.jsonl`); the maps are built from those very records, so
//! `p3d map OUT/session.jsonl` rebuilds them.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

use std::path::PathBuf;
use std::time::Instant;

use nalgebra::Point2;
use serde::Serialize;

use crate::client::stream::SUBSCRIPTION_QUEUE;
use crate::client::{subscription, Recorder, Taps};
use crate::controller::Params;
use crate::fsutil::StagingDir;
use crate::map_pipeline::builder::{PoseSource, SonarModelChoice};
use crate::map_pipeline::output::{write_outputs, OutputFiles};
use crate::map_pipeline::scoring::{pose_deg, score_against_world};
use crate::map_pipeline::{BuildStats, HeadingSource, MapBuildConfig, MapBuilder};
use crate::mapping::{MapScore, Method};
use crate::scenario::{run_scenario_recorded, ScenarioConfig, ScenarioError, SonarChoice};

/// What to run.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Bundled world name or ARIA .map path.
    pub world: String,
    /// Simulated minutes.
    pub minutes: f64,
    /// Methods to map with; the first is the one the summary reports.
    pub methods: Vec<Method>,
    /// Output folder.
    pub out: PathBuf,
    /// Sonar model.
    pub sonar: SonarChoice,
    /// Behaviour parameters.
    pub params: Params,
    /// Simulator seed.
    pub seed: u64,
    /// Simulated odometry error.
    pub odometry_error: bool,
    /// Heading source of the mapper.
    pub heading: HeadingSource,
    /// Cell size, mm.
    pub resolution_mm: f64,
    /// Sensor model of the mapper.
    pub sonar_model: SonarModelChoice,
    /// Pose source of the mapper.
    pub pose: PoseSource,
    /// The simulated robot has its rear sonar array.
    pub rear_sonar: bool,
    /// Show the run in a browser, paced to be watched.
    pub view: Option<DemoView>,
    /// Explore: with the `fixed` preset, leave a free-standing obstacle after one circuit
    /// round it (`leave_island`), so the whole room is mapped, not only the first thing the
    /// follower found.
    pub explore: bool,
}

/// A demo watched in the browser (`p3d demo --view`): the robot, its sonar and the map as it
/// grows, at `speed` simulated seconds per second (the run is paced by sleeping between
/// SIPs; the results are those of an unwatched run).
#[derive(Debug, Clone)]
pub struct DemoView {
    /// Where the page is fed.
    pub hub: std::sync::Arc<crate::view::ViewHub>,
    /// Simulated seconds per real second.
    pub speed: f64,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            world: "mapping-room".into(),
            minutes: 10.0,
            methods: vec![Method::LogOdds],
            out: PathBuf::from("p3d-out/demo"),
            sonar: SonarChoice::Realistic,
            params: Params::fixed(),
            seed: 0,
            odometry_error: false,
            heading: HeadingSource::Odometry,
            resolution_mm: 50.0,
            sonar_model: SonarModelChoice::Auto,
            pose: PoseSource::Odometry,
            rear_sonar: true,
            view: None,
            explore: true,
        }
    }
}

/// Why the demo could not run.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// Bad options.
    #[error("{0}")]
    Options(String),
    /// The scenario failed.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Writing output failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// Where.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A map could not be written.
    #[error(transparent)]
    Map(#[from] crate::mapping::MapIoError),
}

/// One method's result.
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// Its score.
    pub score: MapScore,
    /// Its files.
    pub files: OutputFiles,
    /// What the map builder counted (sensor model used, artefacts and multipath dropped).
    pub stats: BuildStats,
}

/// The demo's summary (`--json` prints it; `summary.json` keeps it).
#[derive(Debug, Clone, Serialize)]
pub struct DemoReport {
    /// World.
    pub world: String,
    /// The reported method.
    pub method: Method,
    /// Simulated minutes.
    pub sim_minutes: f64,
    /// Real seconds the run took.
    pub wall_seconds: f64,
    /// Stall or bumper events.
    pub collisions: u64,
    /// Share of wall-following time in the 350–450 mm band (distance from the body).
    pub band_fraction: f64,
    /// Precision of the reported method's map.
    pub precision: f64,
    /// Recall of the reported method's map.
    pub recall: f64,
    /// Free-space error of the reported method's map.
    pub free_space_error: f64,
    /// Output folder.
    pub out: PathBuf,
    /// Sonar model.
    pub sonar: SonarChoice,
    /// Behaviour preset.
    pub preset: String,
    /// Seed.
    pub seed: u64,
    /// Odometry error simulated.
    pub odometry_error: bool,
    /// Full circuits of the room.
    pub circuits: usize,
    /// Smallest distance between the body and a wall, mm.
    pub min_clearance_mm: f64,
    /// Distance travelled, m.
    pub travelled_m: f64,
    /// Every method's result.
    pub methods: Vec<MethodResult>,
    /// The recorded session.
    pub session: PathBuf,
}

/// Reads the world a demo would run in, with the error the demo would give.
pub fn load_world(spec: &str) -> Result<p3d_sim::world::World, DemoError> {
    let (map, _) = p3d_sim::world::resolve(spec).map_err(|source| ScenarioError::World {
        world: spec.to_string(),
        source,
    })?;
    Ok(p3d_sim::world::World::from_map(&map))
}

/// Runs the demo. Every option and the world are checked before anything is written; the
/// files go into a staging folder inside `out` and replace the previous run's only when
/// everything is written (see [`StagingDir`]), so a failed run leaves `out` as it was.
pub fn run_demo(o: &DemoOptions) -> Result<DemoReport, DemoError> {
    if !(o.minutes.is_finite() && o.minutes > 0.0 && o.minutes <= 24.0 * 60.0) {
        return Err(DemoError::Options(format!(
            "--minutes must be more than 0 and at most 1440, got {}",
            o.minutes
        )));
    }
    let primary = *o
        .methods
        .first()
        .ok_or_else(|| DemoError::Options("no mapping method".into()))?;
    let mut builders = o
        .methods
        .iter()
        .map(|m| {
            MapBuilder::new(MapBuildConfig {
                method: *m,
                resolution_mm: o.resolution_mm,
                heading: o.heading,
                sonar_model: o.sonar_model,
                pose: o.pose,
                ..MapBuildConfig::default()
            })
            .map_err(|e| DemoError::Options(e.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let world = load_world(&o.world)?;
    let werr = |path: &PathBuf| {
        let path = path.clone();
        move |source| DemoError::Write { path, source }
    };
    let staging = StagingDir::create(&o.out).map_err(werr(&o.out))?;
    let stage = staging.path().to_path_buf();
    let session_tmp = stage.join("session.jsonl");
    let file = std::fs::File::create(&session_tmp).map_err(werr(&session_tmp))?;
    // On the scenario's own thread: paused time, nothing real to wait for, every line kept;
    // the map is built from the link's decoded stream at every SIP.
    let recorder = Recorder::inline(Box::new(file), Instant::now());
    let (subscriber, mut packets) = subscription(SUBSCRIPTION_QUEUE);
    let taps = Taps {
        recorder: Some(recorder),
        subscribers: vec![subscriber],
    };
    let mut params = o.params.clone();
    if o.explore && params.preset == crate::controller::Preset::Fixed {
        params.leave_island.enabled = true;
    }
    let mut cfg = ScenarioConfig::new(&o.world, o.sonar, params);
    cfg.duration_s = o.minutes * 60.0;
    cfg.seed = o.seed;
    cfg.odometry_error = o.odometry_error;
    cfg.true_pose = o.pose == PoseSource::True;
    cfg.rear_sonar = o.rear_sonar;
    let started = Instant::now();
    let mut drain = |builders: &mut [MapBuilder]| {
        while let Some(item) = packets.try_recv() {
            for b in builders.iter_mut() {
                b.on_timed(&item);
            }
        }
    };
    let report = match &o.view {
        None => run_scenario_recorded(&cfg, &mut |_| drain(&mut builders), taps)?,
        Some(v) => {
            let params = p3d_protocol::params::RobotParams::for_subclass(&cfg.sim_config().model);
            let mut shown = Shown::new(v, &world, &o.world, o.sonar);
            let mut hook = |st: &crate::client::RobotState| {
                drain(&mut builders);
                shown.sip(st, &params, builders.first());
            };
            run_scenario_recorded(&cfg, &mut hook, taps)?
        }
    };
    // The session is over: everything it published is queued.
    drain(&mut builders);
    if packets.dropped() > 0 {
        return Err(DemoError::Options(format!(
            "the mapper missed {} of the robot's packets; the map would not be the recording's",
            packets.dropped()
        )));
    }
    let start = report
        .trajectory
        .first()
        .map(|p| pose_deg(p.x_mm, p.y_mm, p.th_rad.to_degrees()))
        .unwrap_or_else(|| world.start_pose());
    let mut methods = Vec::new();
    for b in &mut builders {
        // A method the run cannot serve (the thesis method without sonar 8) is said and left
        // out; the summary reports the first one that could be made.
        if let Err(e) = b.finish() {
            eprintln!("p3d demo: {}: no map written: {e}", b.method());
            continue;
        }
        let dir = if o.methods.len() > 1 {
            stage.join(b.method().to_string())
        } else {
            stage.clone()
        };
        let files = rebase(write_outputs(&dir, b)?, &staging);
        let path: Vec<Point2<f64>> = b
            .path()
            .iter()
            .map(|p| Point2::new(p.x_mm, p.y_mm))
            .collect();
        let score = score_against_world(b.map(), &world, &start, &path);
        methods.push(MethodResult {
            stats: b.stats(),
            method: b.method(),
            score,
            files,
        });
    }
    if let (Some(v), Some(b)) = (&o.view, builders.first()) {
        v.hub.map(
            b.map(),
            crate::view::feed::Frame::at(world.start_pose()).origin(),
        );
    }
    // The simulator's true path, in world coordinates, for comparison with the map's.
    let mut truth = String::from("t_s,x_mm,y_mm,th_deg,stalled,bumped\n");
    for p in &report.trajectory {
        truth.push_str(&format!(
            "{:.3},{:.1},{:.1},{:.2},{},{}\n",
            p.t - report.started_at_s,
            p.x_mm,
            p.y_mm,
            p.th_rad.to_degrees(),
            u8::from(p.stalled),
            u8::from(p.bumped)
        ));
    }
    let truth_path = stage.join("true_trajectory.csv");
    crate::fsutil::write_atomic(&truth_path, truth.as_bytes()).map_err(werr(&truth_path))?;
    let main = methods
        .first()
        .map(|m| m.score)
        .ok_or_else(|| DemoError::Options("no map could be made (see above)".into()))?;
    let m = &report.metrics;
    let collisions = (m.collisions as u64)
        .max(u64::from(report.client_stalls) + u64::from(report.client_bumps))
        .max(report.sim_collisions);
    let out = DemoReport {
        world: o.world.clone(),
        method: methods.first().map_or(primary, |m| m.method),
        sim_minutes: o.minutes,
        wall_seconds: started.elapsed().as_secs_f64(),
        collisions,
        band_fraction: m.band_share,
        precision: main.precision,
        recall: main.recall,
        free_space_error: main.free_space_error,
        out: o.out.clone(),
        sonar: o.sonar,
        preset: report.preset.to_string(),
        seed: o.seed,
        odometry_error: o.odometry_error,
        circuits: m.circuits_s.len(),
        min_clearance_mm: m.min_clearance_mm,
        travelled_m: m.travelled_mm / 1000.0,
        methods,
        session: staging.final_path(&session_tmp),
    };
    let summary = stage.join("summary.json");
    let text = serde_json::to_string_pretty(&out).map_err(|e| DemoError::Options(e.to_string()))?;
    crate::fsutil::write_atomic(&summary, text.as_bytes()).map_err(werr(&summary))?;
    staging.commit("p3d demo").map_err(werr(&o.out))?;
    Ok(out)
}

/// What `--view` needs while the demo runs.
struct Shown<'a> {
    view: &'a DemoView,
    frame: crate::view::feed::Frame,
    ray: bool,
    wall: Instant,
    t0: Option<f64>,
    last_map: Option<Instant>,
}

impl<'a> Shown<'a> {
    fn new(
        view: &'a DemoView,
        world: &p3d_sim::world::World,
        name: &str,
        sonar: SonarChoice,
    ) -> Self {
        view.hub.scene(
            &format!("p3d demo: {name} ({} sonar)", sonar.name()),
            &crate::view::feed::walls(world),
            None,
        );
        Self {
            view,
            frame: crate::view::feed::Frame::at(world.start_pose()),
            ray: sonar == SonarChoice::MobileSim,
            wall: Instant::now(),
            t0: None,
            last_map: None,
        }
    }

    /// One SIP: the robot's state, the map once a second, then a sleep to keep the pace.
    fn sip(
        &mut self,
        st: &crate::client::RobotState,
        params: &p3d_protocol::params::RobotParams,
        map: Option<&MapBuilder>,
    ) {
        let hub = &self.view.hub;
        hub.state(&crate::view::feed::robot_view(
            0,
            st,
            params,
            &self.frame,
            false,
            self.ray,
            None,
        ));
        if let Some(b) = map {
            if self
                .last_map
                .is_none_or(|t| t.elapsed() >= std::time::Duration::from_secs(1))
            {
                self.last_map = Some(Instant::now());
                hub.map(b.map(), self.frame.origin());
            }
        }
        let t0 = *self.t0.get_or_insert(st.t_s);
        let due = std::time::Duration::try_from_secs_f64((st.t_s - t0) / self.view.speed)
            .unwrap_or_default();
        if let Some(wait) = due.checked_sub(self.wall.elapsed()) {
            std::thread::sleep(wait);
        }
    }
}

/// The files' names once the staging folder is committed.
fn rebase(f: OutputFiles, staging: &StagingDir) -> OutputFiles {
    OutputFiles {
        png: staging.final_path(&f.png),
        yaml: staging.final_path(&f.yaml),
        pgm: staging.final_path(&f.pgm),
        aria: staging.final_path(&f.aria),
        trajectory: staging.final_path(&f.trajectory),
        thesis_log: f.thesis_log.map(|p| staging.final_path(&p)),
    }
}
