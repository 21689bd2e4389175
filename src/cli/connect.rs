//! `p3d connect TARGET`: connect, keep the link alive, and show the robot's state.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Duration;

use crate::client::config::{ReconnectPolicy, SerialHandshake};
use crate::client::{ClientConfig, Recorder, Robot, RobotState};
use crate::transport::{Target, DEFAULT_BAUD};
use clap::Args;
use p3d_protocol::params::RobotParams;

use super::CliError;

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
}

impl LinkArgs {
    /// The parsed target and the client configuration these options describe.
    pub fn config(&self) -> Result<(Target, ClientConfig), CliError> {
        let target: Target = self
            .target
            .parse()
            .map_err(|e: crate::transport::TargetError| CliError::Other(e.to_string()))?;
        let mut cfg = ClientConfig::default();
        if let Target::Serial { .. } = target {
            cfg.handshake.serial = Some(SerialHandshake::new(self.baud));
        }
        cfg.handshake.switch_baud = self.switch_baud;
        if self.reconnect {
            cfg.reconnect = Some(ReconnectPolicy::default());
        }
        if !(self.link_timeout.is_finite() && self.link_timeout > 0.0) {
            return Err(CliError::Other(
                "--link-timeout must be a positive number of seconds".into(),
            ));
        }
        cfg.link_timeout = Duration::from_secs_f64(self.link_timeout);
        if let Some(p) = &self.params {
            let text = std::fs::read_to_string(p).map_err(|source| CliError::Read {
                path: p.clone(),
                source,
            })?;
            let params = RobotParams::parse(&text).map_err(|e| CliError::BadFile {
                path: p.clone(),
                reason: e.to_string(),
            })?;
            cfg.handshake.params = Some(params);
        }
        Ok((target, cfg))
    }

    /// Connects, with the recorder if asked for.
    pub async fn connect(&self, cfg: ClientConfig, target: &Target) -> Result<Robot, CliError> {
        let recorder = match &self.record {
            Some(path) => Some(
                Recorder::create(path, tokio::time::Instant::now().into_std()).map_err(
                    |source| CliError::Write {
                        what: path.display().to_string(),
                        source,
                    },
                )?,
            ),
            None => None,
        };
        Robot::connect(target, self.baud, cfg, recorder)
            .await
            .map_err(|e| CliError::Other(e.to_string()))
    }
}

/// A runtime for one command: one thread is plenty for one robot.
pub fn runtime() -> Result<tokio::runtime::Runtime, CliError> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Other(format!("cannot start the runtime: {e}")))
}

/// Runs `p3d connect`.
pub fn run(a: ConnectArgs) -> Result<(), CliError> {
    let (target, mut cfg) = a.link.config()?;
    cfg.laser = a.laser;
    cfg.true_pose = a.true_pose;
    cfg.encoders = a.encoders;
    if let Some(d) = a.duration {
        if !(d.is_finite() && d >= 0.0) {
            return Err(CliError::Other(
                "--duration must be a number of seconds".into(),
            ));
        }
    }
    runtime()?.block_on(session(a, target, cfg))
}

async fn session(a: ConnectArgs, target: Target, cfg: ClientConfig) -> Result<(), CliError> {
    let mut interrupts = super::signals::Interrupts::new()?;
    let mut robot = tokio::select! {
        r = a.link.connect(cfg, &target) => r?,
        _ = interrupts.recv() => return Err(CliError::Other("interrupted while connecting".into())),
    };
    let info = robot.info();
    eprintln!(
        "p3d: connected to {} ({} {} \"{}\"{}{}) in {:.2} s",
        target,
        info.robot.class,
        info.robot.subclass,
        info.robot.name,
        if info.simulator { ", simulator" } else { "" },
        info.baud.map(|b| format!(", {b} baud")).unwrap_or_default(),
        info.elapsed.as_secs_f64(),
    );
    let mut out = std::io::stdout();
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
        writeln!(out, "{head}").map_err(write_err)?;
    }
    let mut rx = robot.state();
    let deadline = a.duration.map(Duration::from_secs_f64);
    let sleep = async {
        match deadline {
            Some(d) => tokio::time::sleep(d).await,
            None => std::future::pending().await,
        }
    };
    tokio::pin!(sleep);
    let tty = std::io::stdout().is_terminal();
    let mut last_sips = 0;
    let mut last_line = tokio::time::Instant::now();
    let mut ended: Option<Result<(), CliError>> = None;
    loop {
        tokio::select! {
            _ = interrupts.recv() => break,
            _ = &mut sleep => break,
            r = rx.changed() => {
                if r.is_err() {
                    break;
                }
                let st = rx.borrow_and_update().clone();
                let new_sip = st.link.sips != last_sips;
                last_sips = st.link.sips;
                let w = if a.json && !new_sip {
                    Ok(())
                } else if a.json {
                    serde_json::to_string(&st)
                        .map_err(|e| CliError::Other(e.to_string()))
                        .and_then(|l| writeln!(out, "{l}").map_err(write_err))
                } else if tty {
                    write!(out, "\r\x1b[2K{}", status_line(&st)).and_then(|_| out.flush()).map_err(write_err)
                } else if last_line.elapsed() >= Duration::from_secs(1) {
                    last_line = tokio::time::Instant::now();
                    writeln!(out, "{}", status_line(&st)).map_err(write_err)
                } else {
                    Ok(())
                };
                if let Err(e) = w {
                    ended = Some(Err(e));
                    break;
                }
            }
            r = robot.wait() => {
                ended = Some(r.map_err(|e| CliError::Other(e.to_string())));
                break;
            }
        }
    }
    if tty && !a.json {
        let _ = writeln!(out);
    }
    if let Some(r) = ended {
        return match r {
            Err(CliError::Write { source, .. })
                if source.kind() == std::io::ErrorKind::BrokenPipe =>
            {
                robot
                    .disconnect()
                    .await
                    .map_err(|e| CliError::Other(e.to_string()))
            }
            Err(e) => {
                let _ = robot.disconnect().await;
                Err(e)
            }
            Ok(()) => Ok(()),
        };
    }
    robot
        .disconnect()
        .await
        .map_err(|e| CliError::Other(e.to_string()))?;
    eprintln!("p3d: disconnected (motors disabled, robot closed)");
    Ok(())
}

fn write_err(source: std::io::Error) -> CliError {
    CliError::Write {
        what: "to standard output".into(),
        source,
    }
}

/// One character per transducer: fuller = closer (█ at 250 mm or less, space at 5 m).
pub fn sonar_bar(st: &RobotState) -> String {
    const LEVELS: [char; 9] = [' ', '▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    st.sonar
        .iter()
        .map(|s| match s.range_mm {
            None => '·',
            Some(r) => {
                let closeness = ((5000.0 - r.clamp(250.0, 5000.0)) / 4750.0 * 8.0).round();
                LEVELS.get(closeness as usize).copied().unwrap_or('?')
            }
        })
        .collect()
}

fn segments(mask: u8, n: u8) -> String {
    if n == 0 {
        return "none".into();
    }
    (0..n)
        .map(|i| if mask & (1 << i) != 0 { 'X' } else { '-' })
        .collect()
}

/// The live status line.
pub fn status_line(st: &RobotState) -> String {
    let link = if st.link.stale {
        "LINK DOWN".to_string()
    } else {
        format!(
            "{:.1} Hz, {} bad ck, {} resync",
            st.link.sip_rate_hz, st.link.bad_checksums, st.link.resyncs
        )
    };
    format!(
        "x {:7.0} y {:7.0} th {:6.1}° | v {:5.0} mm/s w {:5.1}°/s | {:4.1} V | M{} S{}{} | sonar [{}] | bump F {} R {} | stall {}{} | {}",
        st.pose.x_mm,
        st.pose.y_mm,
        st.pose.th_deg,
        st.vel_mm_s,
        st.rot_vel_deg_s,
        st.battery_v,
        u8::from(st.motors_enabled),
        u8::from(st.sonar_enabled),
        if st.estop_pressed { " ESTOP" } else { "" },
        sonar_bar(st),
        segments(st.bumpers.front, st.bumpers.front_segments),
        segments(st.bumpers.rear, st.bumpers.rear_segments),
        if st.stall_left { 'L' } else { '-' },
        if st.stall_right { 'R' } else { '-' },
        link
    )
}
