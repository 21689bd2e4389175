//! `p3d sim`: the bundled MobileSim-compatible simulator.

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use nalgebra::{Isometry2, Vector2};
use p3d_sim::compass::{Compass, CompassModel};
use p3d_sim::odometry_error::OdometryErrorMode;

use p3d_sim::world::{resolve, World};
use p3d_sim::{Listeners, SimConfig};
use tokio::net::TcpListener;

use super::validate::{Bound, MAX_SECONDS};
use super::CliError;
use crate::scenario::SonarChoice;

/// Arguments of `p3d sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// World: a bundled world (world1, world2, world3, mapping-room, box10m, warehouse), random:SEED (a
    /// generated office world) or an ARIA .map file.
    #[arg(long, short = 'm', default_value = "box10m")]
    pub map: String,
    /// TCP port of the first robot (MobileSim's default 8101); 0: any free port for each.
    #[arg(long, short = 'p', default_value_t = 8101)]
    pub port: u16,
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// Number of robots, one per port: port, port+1, … Each starts on a free place: its own
    /// --start if given, else the start pose and the free places around it.
    #[arg(long, default_value_t = 1, conflicts_with = "factory")]
    pub robots: u16,
    /// One port, any number of clients, a robot each (MobileSim's -R).
    #[arg(long)]
    pub factory: bool,
    /// Robot model: p3dx, p3dx-sh, p3at, p3at-sh.
    #[arg(long, default_value = "p3dx")]
    pub model: String,
    /// Robot name in the SYNC2 reply ("MobileSim" makes ARIA treat it as a simulator).
    #[arg(long, default_value = "MobileSim")]
    pub name: String,
    /// Sonar model.
    #[arg(long, value_enum, default_value_t = SonarChoice::Realistic)]
    pub sonar: SonarChoice,
    /// Compass model.
    #[arg(long, value_enum, default_value_t = CompassArg::Ideal)]
    pub compass: CompassArg,
    /// Compass noise, degrees (σ).
    #[arg(long, default_value_t = 0.0)]
    pub compass_noise: f64,
    /// Odometry error model.
    #[arg(long, value_enum, default_value_t = OdoArg::RandomEachUpdate)]
    pub odometry_error: OdoArg,
    /// Same as --odometry-error none.
    #[arg(long)]
    pub no_odometry_error: bool,
    /// Do not simulate bumpers (as MobileSim: CONFIG reports 0 segments, bits never set).
    #[arg(long)]
    pub no_bumpers: bool,
    /// The robot has its front sonar array only (CONFIG REAR_SONAR 0; one transducer fires
    /// every 40 ms), as many P3-DX robots.
    #[arg(long)]
    pub no_rear_sonar: bool,
    /// Show the simulator in a browser: every robot, its sonar and the world (default
    /// address 127.0.0.1:8080; on another address the controls need the printed token).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "", value_parser = parse_view_addr)]
    pub view: Option<SocketAddr>,
    /// Behave like MobileSim 0.9.8 where it differs (for parity checks): one-ray sonar, no
    /// compass or bumpers, 100 ms updates with its command latency and rounding.
    #[arg(long, value_enum)]
    pub compat: Option<CompatArg>,
    /// Random seed (noise, odometry error).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Time factor: 1 real time, K times faster, 0 as fast as possible.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Physics step, ms.
    #[arg(long, default_value_t = 10)]
    pub step_ms: u32,
    /// Watchdog: the robot stops after this long without a packet, ms.
    #[arg(long, default_value_t = 2000)]
    pub watchdog_ms: u32,
    /// Start pose x,y,th (mm, mm, degrees) instead of the map's RobotHome. Repeat it for a
    /// fleet: the k-th --start is the k-th robot's (robots beyond the list go to free places
    /// around the first).
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true, action = clap::ArgAction::Append)]
    pub start: Vec<(f64, f64, f64)>,
    /// Serial mode: create a pseudo-terminal and link it at PATH (a robot on a serial port).
    #[arg(long)]
    pub serial: Option<PathBuf>,
    /// Line speed of the serial robot.
    #[arg(long, default_value_t = 9600)]
    pub baud: u32,
    /// Stop after this many simulated seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Write each robot's true trajectory (JSON lines) here at exit.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    #[command(flatten)]
    pub ros2: super::ros2::Ros2Args,
    /// A folder clients may load maps from with SIM_CTRL (repeatable). Default: the folder
    /// of the --map file; none for a bundled world. Any TCP client can send SIM_CTRL.
    #[arg(long, value_name = "DIR")]
    pub map_dir: Vec<PathBuf>,
}

/// Compass model names.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum CompassArg {
    /// True heading.
    Ideal,
    /// No compass (0), as MobileSim.
    Off,
    /// The thesis lab's distorted compass.
    ThesisLab,
}

/// Odometry error model names.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum OdoArg {
    /// Perfect odometry.
    None,
    /// New random factors every update (MobileSim's default).
    RandomEachUpdate,
    /// Fixed factors: systematic drift.
    Constant,
}

/// Compatibility profiles.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum CompatArg {
    /// MobileSim 0.9.8 / AMRISim.
    Mobilesim,
}

pub(crate) fn parse_pose(s: &str) -> Result<(f64, f64, f64), String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("expected X,Y,TH in mm, mm, degrees, got {s:?}"))?;
    match v.as_slice() {
        [x, y, th] if v.iter().all(|x| x.is_finite()) => Ok((*x, *y, *th)),
        _ => Err(format!("expected X,Y,TH in mm, mm, degrees, got {s:?}")),
    }
}

impl SimArgs {
    /// The simulator configuration these arguments describe.
    pub fn config(&self) -> Result<SimConfig, CliError> {
        if self.speed != 0.0 {
            Bound::closed("--speed", 0.001, 10_000.0, " (or 0: flat out)").check(self.speed)?;
        }
        if let Some(d) = self.duration {
            Bound::positive("--duration", MAX_SECONDS, " s").check(d)?;
        }
        Bound::closed("--compass-noise", 0.0, 180.0, " degrees").check(self.compass_noise)?;
        Bound::closed("--watchdog-ms", 1.0, 600_000.0, " ms").check(f64::from(self.watchdog_ms))?;
        if !self.factory {
            Bound::closed("--robots", 1.0, f64::from(MAX_ROBOTS), "")
                .check(f64::from(self.robots))?;
        }
        if self.step_ms == 0 || self.step_ms > 1000 {
            return Err(CliError::Other(format!(
                "--step-ms must be between 1 and 1000, got {}",
                self.step_ms
            )));
        }
        if p3d_protocol::params::RobotParams::embedded(&self.model).is_none() {
            let known: Vec<_> = p3d_protocol::params::RobotParams::embedded_names().collect();
            return Err(CliError::Other(format!(
                "unknown robot model {:?}; known models: {}",
                self.model,
                known.join(", ")
            )));
        }
        let mut cfg = match self.compat {
            Some(CompatArg::Mobilesim) => SimConfig::mobilesim(),
            None => SimConfig {
                step: f64::from(self.step_ms) / 1000.0,
                sonar: self.sonar.model(),
                compass: Compass {
                    model: match self.compass {
                        CompassArg::Ideal => CompassModel::Ideal,
                        CompassArg::Off => CompassModel::Off,
                        CompassArg::ThesisLab => CompassModel::ThesisLab,
                    },
                    noise_deg: self.compass_noise,
                },
                bumpers: !self.no_bumpers,
                ..SimConfig::default()
            },
        };
        cfg.model = self.model.to_ascii_lowercase();
        cfg.rear_sonar = !self.no_rear_sonar;
        cfg.name = self.name.clone();
        cfg.seed = self.seed;
        cfg.speed = self.speed;
        cfg.watchdog = f64::from(self.watchdog_ms) / 1000.0;
        cfg.odometry_error = if self.no_odometry_error {
            OdometryErrorMode::None
        } else {
            match self.odometry_error {
                OdoArg::None => OdometryErrorMode::None,
                OdoArg::RandomEachUpdate => OdometryErrorMode::RandomEachUpdate,
                OdoArg::Constant => OdometryErrorMode::Constant,
            }
        };
        let pose =
            |&(x, y, th): &(f64, f64, f64)| Isometry2::new(Vector2::new(x, y), th.to_radians());
        cfg.start = self.start.first().map(pose);
        cfg.more_starts = self.start.iter().skip(1).map(pose).collect();
        cfg.keep_trajectory = self.trajectory.is_some();
        cfg.map_dirs = if !self.map_dir.is_empty() {
            self.map_dir.clone()
        } else if p3d_sim::world::is_built_in(&self.map) {
            Vec::new()
        } else {
            let p = PathBuf::from(&self.map);
            let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
            vec![dir.map_or_else(|| PathBuf::from("."), PathBuf::from)]
        };
        if cfg.map_dirs.is_empty() {
            tracing::info!("SIM_CTRL map loads are refused (no --map-dir)");
        } else {
            tracing::info!(dirs = ?cfg.map_dirs, "SIM_CTRL may load maps from these folders");
        }
        Ok(cfg)
    }
}

fn parse_view_addr(s: &str) -> Result<SocketAddr, String> {
    crate::view::parse_addr(s).map_err(|e| e.to_string())
}

/// Most robots of one `p3d sim` (one TCP port each).
pub(crate) const MAX_ROBOTS: u16 = 2000;

/// A fleet needs two descriptors a robot (its port and its client), more than the 1,024 a
/// Linux session allows by default: the soft limit goes up to the hard one.
fn raise_open_files_limit() {
    use nix::sys::resource::{getrlimit, setrlimit, Resource};
    match getrlimit(Resource::RLIMIT_NOFILE) {
        Ok((soft, hard)) if soft < hard => {
            if let Err(e) = setrlimit(Resource::RLIMIT_NOFILE, hard, hard) {
                tracing::warn!(soft, hard, error = %e, "could not raise the open-files limit");
            }
        }
        Ok(_) => {}
        Err(e) => tracing::warn!(error = %e, "could not read the open-files limit"),
    }
}

/// Places the fleet, or refuses one that does not fit: robots placed on top of each other
/// would be stuck together (each is an obstacle to the others). The places found become the
/// robots' start poses, so the simulator does not search for them again.
fn place_fleet(a: &SimArgs, cfg: &mut SimConfig, world: &World) -> Result<(), CliError> {
    let n = usize::from(a.robots.max(1));
    match p3d_sim::SimCore::fleet_poses(cfg, world, n) {
        Ok(poses) => {
            cfg.start = poses.first().copied();
            cfg.more_starts = poses.into_iter().skip(1).collect();
            Ok(())
        }
        Err(fits) => Err(CliError::Other(format!(
            "--robots {n}: only {fits} of {n} robots fit in {} without touching a wall or each \
             other (reachable from the start); use a larger --map or fewer robots",
            a.map
        ))),
    }
}

/// Binds and starts the live view of a simulator (the URL is printed).
async fn start_view(
    sim: &p3d_sim::Simulator,
    addr: SocketAddr,
    title: String,
) -> Result<(), CliError> {
    let b = crate::view::bind(addr).await.map_err(CliError::from)?;
    say!("p3d sim: live view at {}", b.url);
    let cancel = sim.cancelled();
    tokio::spawn(crate::view::server::run(
        b.listener,
        b.hub.clone(),
        async move { cancel.cancelled().await },
    ));
    tokio::spawn(crate::view::sim_feed::run(
        sim.clone(),
        b.hub,
        b.controls,
        title,
        std::time::Duration::from_millis(100),
    ));
    Ok(())
}

pub(crate) fn load_world(spec: &str) -> Result<World, CliError> {
    let (map, _) = resolve(spec).map_err(|e| CliError::BadFile {
        path: PathBuf::from(spec),
        reason: e.to_string(),
    })?;
    Ok(World::from_map(&map))
}

/// Runs `p3d sim`.
pub(super) fn run(a: SimArgs) -> Result<(), CliError> {
    let mut cfg = a.config()?;
    let world = load_world(&a.map)?;
    if !a.factory && a.serial.is_none() {
        place_fleet(&a, &mut cfg, &world)?;
    }
    raise_open_files_limit();
    // Zenoh (--ros2) refuses tokio's current-thread scheduler; one worker is the same cost.
    let mut builder = if a.ros2.ros2 {
        let mut b = tokio::runtime::Builder::new_multi_thread();
        b.worker_threads(1);
        b
    } else {
        tokio::runtime::Builder::new_current_thread()
    };
    let rt = builder.enable_all().build().map_err(|e| CliError::Setup {
        what: "the runtime",
        source: e,
    })?;
    let code = rt.block_on(serve(a, cfg, world))?;
    match code {
        Some(c) if c != 0 => std::process::exit(c),
        _ => Ok(()),
    }
}

async fn serve(a: SimArgs, cfg: SimConfig, world: World) -> Result<Option<i32>, CliError> {
    let mut interrupts = super::signals::Interrupts::new()?;
    let duration = a.duration;
    let sim_duration = async move {
        match duration {
            Some(s) if s.is_finite() && s > 0.0 => {
                let real = if a.speed > 0.0 {
                    s / a.speed
                } else {
                    s / 1000.0
                };
                tokio::time::sleep(std::time::Duration::from_secs_f64(real)).await
            }
            _ => std::future::pending().await,
        }
    };
    let stop = async {
        tokio::select! {
            _ = interrupts.recv() => note!("p3d sim: interrupted, shutting down"),
            _ = sim_duration => {}
        }
    };
    if let Some(path) = &a.serial {
        let sim = p3d_sim::Simulator::start(cfg, world);
        let robot =
            p3d_sim::serial::SerialRobot::open(&sim, path, a.baud).map_err(CliError::from)?;
        say!(
            "p3d sim: robot ({}) on serial link {} -> {} at {} baud, map {}",
            a.model,
            path.display(),
            robot.device(),
            a.baud,
            a.map
        );
        let task = tokio::spawn(robot.run(sim.clone()));
        if let Some(addr) = a.view {
            start_view(&sim, addr, format!("p3d sim: {}", a.map)).await?;
        }
        let cancel = sim.cancelled();
        tokio::select! {
            _ = stop => {}
            _ = cancel.cancelled() => {}
        }
        let code = sim.exit_requested();
        report_exit(&sim);
        write_trajectory(&a.trajectory, &sim)?;
        sim.shutdown().await;
        let _ = task.await;
        return Ok(code);
    }
    let listeners = bind(&a).await?;
    let cfg2 = cfg.clone();
    let traj = a.trajectory.clone();
    // Keep a handle on the simulation for the trajectory: run it here rather than in
    // p3d_sim::run so the core is reachable at exit.
    let sim = p3d_sim::Simulator::start(cfg2, world);
    let accepts = p3d_sim::server::spawn_listeners(&sim, listeners);
    if let Some(addr) = a.view {
        start_view(&sim, addr, format!("p3d sim: {}", a.map)).await?;
    }
    let ros2 = match a.ros2.ros2 {
        true => Some(super::ros2::SimBridges::start(&a.ros2, &sim).await?),
        false => None,
    };
    let cancel = sim.cancelled();
    tokio::select! {
        _ = stop => {}
        _ = cancel.cancelled() => {}
    }
    if let Some(r) = ros2 {
        // Its errors are noted by stop().
        let _ = r.stop().await;
    }
    let code = sim.exit_requested();
    report_exit(&sim);
    write_trajectory(&traj, &sim)?;
    sim.shutdown().await;
    for t in accepts {
        t.abort();
    }
    Ok(code)
}

async fn bind(a: &SimArgs) -> Result<Listeners, CliError> {
    let bind_one = |port: u16| async move {
        let addr = SocketAddr::new(a.bind, port);
        TcpListener::bind(addr).await.map_err(|e| {
            CliError::Other(format!(
                "cannot listen on {addr}: {e} (is another simulator running? try --port)"
            ))
        })
    };
    if a.factory {
        let l = bind_one(a.port).await?;
        say!(
            "p3d sim: robot factory ({}) listening on {}, map {}",
            a.model,
            l.local_addr().map(|x| x.to_string()).unwrap_or_default(),
            a.map
        );
        return Ok(Listeners::Factory(l));
    }
    let mut ls = Vec::new();
    for k in 0..a.robots.max(1) {
        // --port 0: every robot on a port of the system's choosing (printed below).
        let port = if a.port == 0 {
            Some(0)
        } else {
            a.port.checked_add(k)
        };
        let port = port.ok_or_else(|| {
            CliError::Other(format!("--port {} + {} robots overflows", a.port, a.robots))
        })?;
        let l = bind_one(port).await?;
        say!(
            "p3d sim: robot {} ({}) listening on {}, map {}",
            k + 1,
            a.model,
            l.local_addr().map(|x| x.to_string()).unwrap_or_default(),
            a.map
        );
        ls.push(l);
    }
    Ok(Listeners::Robots(ls))
}

/// Says that a client ended the simulator, and which (any TCP client may send SIM_EXIT).
fn report_exit(sim: &p3d_sim::Simulator) {
    let (code, by) = sim.with_core(|c| (c.exit_requested(), c.exit_requested_by()));
    if let Some(code) = code {
        let who = by.map_or_else(String::new, |r| format!(" of robot {}", r + 1));
        note!("p3d sim: the client{who} sent SIM_EXIT {code}; exiting with code {code}");
    }
}

fn write_trajectory(path: &Option<PathBuf>, sim: &p3d_sim::Simulator) -> Result<(), CliError> {
    let Some(path) = path else { return Ok(()) };
    let lines = sim.with_core(|c| {
        let mut out = String::new();
        for r in c.robots() {
            for p in c.trajectory(r) {
                let v = serde_json::json!({
                    "robot": r, "t": p.t, "x_mm": p.x_mm, "y_mm": p.y_mm,
                    "th_deg": p.th_rad.to_degrees(), "stalled": p.stalled, "bumped": p.bumped,
                });
                out.push_str(&v.to_string());
                out.push('\n');
            }
        }
        out
    });
    crate::fsutil::write_atomic(path, lines.as_bytes()).map_err(|source| CliError::Write {
        what: path.display().to_string(),
        source,
    })
}
