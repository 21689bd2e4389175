//! `p3d connect TARGET`: connect, keep the link alive, and show the robot's state.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use crate::client::config::{ReconnectPolicy, SerialHandshake};
use crate::client::{ClientConfig, Recorder, Robot, Taps};
use crate::controller::{Params, Preset, TraceWriter};
use crate::fsutil::StagedFile;
use crate::transport::{Target, DEFAULT_BAUD};
use crate::view::live::Notes;
use clap::{Args, ValueEnum};
use p3d_protocol::params::RobotParams;

use super::validate::{Bound, MAX_SECONDS};
use super::CliError;

mod live_map;
mod running;
use live_map::{finish_map, live_map};
use running::{behave, watch, Ends, Monitor, Page};

/// Options shared by `connect` and `teleop`.
#[derive(Debug, Args, Clone)]
pub struct LinkArgs {
    /// A serial port path (/dev/ttyUSB0) or a TCP host[:port] (default port 8101).
    pub target: String,
    /// Serial rate to start at (the handshake also tries the other ARCOS rates).
    #[arg(long, default_value_t = DEFAULT_BAUD)]
    pub baud: u32,
    /// Serial: switch to this rate after connecting when CONFIG allows it (0 = never;
    /// default: the parameter file's SwitchToBaudRate).
    #[arg(long)]
    pub switch_baud: Option<u32>,
    /// Write a byte-exact capture (JSON lines) of the session to FILE.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Reconnect with backoff when the link is lost, instead of exiting.
    #[arg(long)]
    pub reconnect: bool,
    /// Declare the link lost after this many seconds without a SIP.
    #[arg(long, default_value_t = 8.0, value_name = "S")]
    pub link_timeout: f64,
    /// An ARIA parameter file (.p) to use instead of the one for the robot's subclass.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

/// Arguments of `p3d connect`.
#[derive(Debug, Args)]
pub struct ConnectArgs {
    #[command(flatten)]
    pub link: LinkArgs,
    /// Disconnect cleanly after this many seconds.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Print one JSON state object per SIP instead of the status line.
    #[arg(long)]
    pub json: bool,
    /// Simulator: request laser scans.
    #[arg(long)]
    pub laser: bool,
    /// Simulator: request the true pose (SIMSTAT before every SIP).
    #[arg(long)]
    pub true_pose: bool,
    /// Request encoder packets.
    #[arg(long)]
    pub encoders: bool,
    #[command(flatten)]
    pub behave: BehaveArgs,
    /// Build a map while connected and write it (map.png, map.pgm/.yaml, map.map,
    /// trajectory.csv) into DIR, refreshed every --map-every seconds and at the end.
    #[arg(long, value_name = "DIR")]
    pub map_out: Option<PathBuf>,
    /// Seconds between map snapshots.
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    pub map_every: f64,
    #[command(flatten)]
    pub map: super::map::MapOptions,
    /// Show the robot, its sonar, its path and the map as it grows in a browser, with drive,
    /// motor and wall-following controls (default address 127.0.0.1:8080; on another address
    /// the controls need the token printed in the URL).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "", value_parser = crate::view::parse_arg)]
    pub view: Option<std::net::SocketAddr>,
    #[command(flatten)]
    pub ros2: super::ros2::Ros2Args,
}

/// What to run on the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Behave {
    /// Only monitor; the motors stay as they are.
    None,
    /// Right-wall following: the thesis's behaviours through ARIA's priority arbiter.
    Wallfollow,
}

/// Behaviour options of `p3d connect`.
#[derive(Debug, Args, Clone)]
pub struct BehaveArgs {
    /// Run a behaviour (motors enabled only while it runs; Ctrl-C stops the robot first).
    #[arg(long, value_enum, default_value_t = Behave::None)]
    pub behave: Behave,
    /// Behaviour parameters to start from [default: fixed, or the --param-file's preset].
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// A TOML file of behaviour parameters (`preset = "…"`, then `[behaviour] name = value`).
    #[arg(long, value_name = "FILE")]
    pub param_file: Option<PathBuf>,
    /// Override one behaviour parameter, e.g. `parallel.target_mm=420` (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub param: Vec<String>,
    /// Write one JSON line per controller cycle (who fired, what won, what was sent).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Print the behaviour parameters as TOML and exit (no connection).
    #[arg(long)]
    pub print_params: bool,
}

impl BehaveArgs {
    /// The behaviour parameters these options describe.
    pub fn params(&self) -> Result<Params, CliError> {
        let preset = self.preset;
        let mut p = match &self.param_file {
            Some(path) => Params::from_file(path, preset.unwrap_or_default(), preset.is_some())
                .map_err(CliError::from)?,
            None => Params::preset(preset.unwrap_or_default()),
        };
        for a in &self.param {
            p.set(a).map_err(CliError::from)?;
        }
        Ok(p)
    }

    fn check(&self) -> Result<(), CliError> {
        let extras = self.preset.is_some()
            || self.param_file.is_some()
            || !self.param.is_empty()
            || self.trace.is_some();
        if self.behave == Behave::None && extras && !self.print_params {
            return Err(CliError::Other(
                "--preset, --param, --param-file and --trace need --behave wallfollow".into(),
            ));
        }
        Ok(())
    }
}

impl LinkArgs {
    /// The parsed target and the client configuration these options describe.
    pub fn config(&self) -> Result<(Target, ClientConfig), CliError> {
        let target: Target = self.target.parse().map_err(CliError::from)?;
        let mut cfg = ClientConfig::default();
        if let Target::Serial { .. } = target {
            cfg.handshake.serial = Some(SerialHandshake::new(self.baud));
        }
        cfg.handshake.switch_baud = self.switch_baud;
        if self.reconnect {
            cfg.reconnect = Some(ReconnectPolicy::default());
        }
        cfg.link_timeout =
            Bound::positive("--link-timeout", 3600.0, " s").seconds(self.link_timeout)?;
        if let Some(p) = &self.params {
            cfg.handshake.params = Some(load_params(p)?);
        }
        Ok((target, cfg))
    }

    /// Creates the `--record` file under a temporary name (so a session that never starts
    /// leaves an earlier recording alone); see [`Staged`].
    pub fn stage_record(&self) -> Result<Option<(StagedFile, std::fs::File)>, CliError> {
        self.record.as_deref().map(stage).transpose()
    }

    /// Connects, recording into `record` if given.
    pub async fn connect(
        &self,
        cfg: ClientConfig,
        target: &Target,
        record: Option<std::fs::File>,
    ) -> Result<Robot, CliError> {
        self.connect_tapped(cfg, target, record, None).await
    }

    /// Connects; the decoded stream also goes to `tap` (live mapping), whether or not the
    /// session is written to a file.
    pub async fn connect_tapped(
        &self,
        cfg: ClientConfig,
        target: &Target,
        record: Option<std::fs::File>,
        tap: Option<crate::client::Subscriber>,
    ) -> Result<Robot, CliError> {
        let start = tokio::time::Instant::now().into_std();
        let taps = Taps {
            recorder: record.map(|f| Recorder::new(Box::new(f), start)),
            subscribers: tap.into_iter().collect(),
        };
        Robot::connect_tapped(target, self.baud, cfg, taps)
            .await
            .map_err(CliError::from)
    }
}

/// An ARIA parameter file (`--params`).
pub(super) fn load_params(p: &std::path::Path) -> Result<RobotParams, CliError> {
    let text = crate::fsutil::read_text_io(p, crate::fsutil::MAX_TEXT_BYTES).map_err(|source| {
        CliError::Read {
            path: p.to_path_buf(),
            source,
        }
    })?;
    RobotParams::parse(&text).map_err(|e| CliError::BadFile {
        path: p.to_path_buf(),
        reason: e.to_string(),
    })
}

/// A file for `path` under a temporary name beside it, or the reason it cannot be written.
pub(super) fn stage(path: &std::path::Path) -> Result<(StagedFile, std::fs::File), CliError> {
    StagedFile::create(path).map_err(|source| CliError::Write {
        what: path.display().to_string(),
        source,
    })
}

/// Files a session writes as it goes (`--record`, `--trace`): renamed into place when a
/// session that connected ends, however it ends; removed if it never connected, so an
/// earlier file of the same name survives a run that failed to start.
#[derive(Debug, Default)]
pub(super) struct Staged(Vec<StagedFile>);

impl Staged {
    pub(super) fn add(&mut self, f: Option<StagedFile>) {
        self.0.extend(f);
    }

    /// Commits (the session connected) or discards every file.
    pub(super) fn finish(self, connected: bool) -> Result<(), CliError> {
        let mut first_err = None;
        for f in self.0 {
            if !connected {
                f.discard();
                continue;
            }
            let dest = f.dest().to_path_buf();
            if let Err(source) = f.commit() {
                first_err.get_or_insert(CliError::Write {
                    what: dest.display().to_string(),
                    source,
                });
            }
        }
        first_err.map_or(Ok(()), Err)
    }
}

/// A runtime for one command: two worker threads, so that blocking work on one (a map
/// snapshot's PNG and PGM files, a slow terminal) never holds up the link task on the other.
pub(super) fn runtime() -> Result<tokio::runtime::Runtime, CliError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| CliError::Setup {
            what: "the runtime",
            source: e,
        })
}

/// Runs `p3d connect`.
pub(super) fn run(a: ConnectArgs) -> Result<(), CliError> {
    a.behave.check()?;
    let params = match a.behave.behave {
        Behave::Wallfollow => Some(a.behave.params()?),
        Behave::None if a.behave.print_params => Some(a.behave.params()?),
        Behave::None => None,
    };
    if a.behave.print_params {
        let toml = params.map(|p| p.to_toml()).unwrap_or_default();
        let _ = std::io::Write::write_all(&mut std::io::stdout(), toml.as_bytes());
        return Ok(());
    }
    let (target, mut cfg) = a.link.config()?;
    cfg.laser = a.laser;
    // Mapping from the true pose needs the simulator's SIMSTAT.
    cfg.true_pose = a.true_pose
        || (a.map_out.is_some() && a.map.pose == crate::map_pipeline::builder::PoseSource::True);
    cfg.encoders = a.encoders;
    if let Some(d) = a.duration {
        Bound::positive("--duration", MAX_SECONDS, " s").check(d)?;
    }
    Bound::closed("--map-every", 1.0, 86_400.0, " s").check(a.map_every)?;
    // The map's options and folder are checked now, not after a whole session.
    let builders = match (&a.map_out, a.view) {
        (None, None) => None,
        (dir, _) => {
            let b = a
                .map
                .methods()
                .into_iter()
                .map(|m| {
                    // The robot's parameters as the handshake takes them (`--params`).
                    let mut bc = a.map.build_config(m)?;
                    bc.params = cfg.handshake.params.clone();
                    crate::map_pipeline::MapBuilder::new(bc).map_err(CliError::from)
                })
                .collect::<Result<Vec<_>, _>>()?;
            if let Some(dir) = dir {
                crate::fsutil::check_writable_dir(dir).map_err(|source| CliError::Write {
                    what: format!("maps into {}", dir.display()),
                    source,
                })?;
            }
            Some(b)
        }
    };
    let rt = runtime()?;
    let mut staged = Staged::default();
    let trace = match &a.behave.trace {
        Some(path) => {
            let (f, file) = stage(path)?;
            staged.add(Some(f));
            Some(TraceWriter::new(std::io::BufWriter::new(file)))
        }
        None => None,
    };
    let record = match a.link.stage_record() {
        Ok(r) => r,
        Err(e) => {
            staged.finish(false)?;
            return Err(e);
        }
    };
    let record = record.map(|(f, file)| {
        staged.add(Some(f));
        file
    });
    let mut connected = false;
    let outputs = Outputs {
        trace,
        record,
        builders,
    };
    let r = rt.block_on(session(a, target, cfg, params, outputs, &mut connected));
    let kept = staged.finish(connected);
    r.and(kept)
}

/// What a session writes, opened and checked before connecting.
struct Outputs {
    trace: Option<TraceWriter>,
    record: Option<std::fs::File>,
    builders: Option<Vec<crate::map_pipeline::MapBuilder>>,
}

async fn session(
    a: ConnectArgs,
    target: Target,
    cfg: ClientConfig,
    params: Option<Params>,
    outputs: Outputs,
    connected: &mut bool,
) -> Result<(), CliError> {
    let Outputs {
        trace,
        record,
        builders,
    } = outputs;
    let mut interrupts = super::signals::Interrupts::new()?;
    // The view's port is taken before connecting, so a busy port fails before the robot moves.
    let view = match a.view {
        Some(addr) => Some(crate::view::bind(addr).await.map_err(CliError::from)?),
        None => None,
    };
    let notes = Arc::new(Notes::default());
    let (ros_map, ros_map_rx) = super::ros2::map_channel(&a.ros2);
    let (tap, mapper) = match builders {
        Some(builders) => {
            let (tx, rx) = crate::client::subscription(crate::client::stream::SUBSCRIPTION_QUEUE);
            let every = Duration::from_secs_f64(a.map_every);
            let shown = view.as_ref().map(|v| (v.hub.clone(), notes.clone()));
            (
                Some(tx),
                Some(tokio::spawn(live_map(
                    rx,
                    builders,
                    a.map_out.clone(),
                    every,
                    shown,
                    ros_map,
                ))),
            )
        }
        None => (None, None),
    };
    let mut robot = tokio::select! {
        r = a.link.connect_tapped(cfg, &target, record, tap) => r?,
        _ = interrupts.recv() => return Err(CliError::Interrupted("while connecting")),
    };
    *connected = true;
    let info = robot.info();
    note!(
        "p3d: connected to {} ({} {} \"{}\"{}{}) in {:.2} s",
        target,
        info.robot.class,
        info.robot.subclass,
        info.robot.name,
        if info.simulator { ", simulator" } else { "" },
        info.baud.map(|b| format!(", {b} baud")).unwrap_or_default(),
        info.elapsed.as_secs_f64(),
    );
    let mut page = match view {
        Some(b) => {
            say!("p3d: live view at {}", b.url);
            b.hub.scene(&format!("p3d connect: {target}"), &[], None);
            let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
            tokio::spawn(crate::view::server::run(
                b.listener,
                b.hub.clone(),
                async move {
                    let _ = stop_rx.await;
                },
            ));
            tokio::spawn(crate::view::live::feed(
                b.hub.clone(),
                robot.state(),
                info.params.clone(),
                notes.clone(),
            ));
            Some(Page {
                hub: b.hub,
                controls: b.controls,
                notes: notes.clone(),
                _stop: stop_tx,
            })
        }
        None => None,
    };
    let ros2 = super::ros2::for_robot(&a.ros2, &robot, ros_map_rx).await?;
    let mut monitor = Monitor::new(a.json);
    if a.json {
        // The identification and CONFIG once; then one state object per SIP.
        let head = serde_json::json!({
            "connected": {
                "target": target.to_string(),
                "robot": &info.robot,
                "simulator": info.simulator,
                "baud": info.baud,
                "config": &info.config,
                "params": info.params.subclass,
            }
        });
        monitor.line(&head.to_string())?;
    }
    let deadline = a.duration.map(Duration::from_secs_f64);
    let sleep = async {
        match deadline {
            Some(d) => tokio::time::sleep(d).await,
            None => std::future::pending().await,
        }
    };
    let ended = match params {
        Some(p) => {
            let ends = Ends {
                interrupts: &mut interrupts,
                page: page.as_mut(),
            };
            behave(&robot, p, trace, &mut monitor, ends, sleep).await
        }
        None => {
            let ends = Ends {
                interrupts: &mut interrupts,
                page: page.as_mut(),
            };
            watch(&mut robot, &mut monitor, ends, sleep).await
        }
    };
    drop(page);
    if let Some(bridges) = ros2 {
        // Its errors are noted by stop(); the robot is closed below either way.
        let _ = bridges.stop().await;
    }
    monitor.finish();
    let ended = finish_map(ended, &mut robot, mapper, a.map_out.is_some()).await;
    match ended {
        Err(CliError::Write { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => {
            robot.disconnect().await.map_err(CliError::from)
        }
        Err(e) => {
            let _ = robot.disconnect().await;
            Err(e)
        }
        Ok(Some(e)) => Err(e),
        Ok(None) => {
            robot.disconnect().await.map_err(CliError::from)?;
            note!("p3d: disconnected (motors disabled, robot closed)");
            Ok(())
        }
    }
}
