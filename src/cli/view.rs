//! `p3d view RECORDING`: a recorded session in the browser, with a time slider.

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::Args;
use p3d_protocol::capture::Record;

use super::map::MapOptions;
use super::replay::{load_capture, RawDir};
use super::CliError;
use crate::view::feed::{walls, Frame};
use crate::view::recording::Timeline;
use crate::view::Control;

/// Arguments of `p3d view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// A recording (`p3d connect --record`, `p3d demo`'s session.jsonl, any capture).
    pub recording: PathBuf,
    /// Address of the page (on another address than loopback the page is read-only unless
    /// opened with the printed token).
    #[arg(long, default_value = crate::view::DEFAULT_ADDR, value_parser = parse_addr)]
    pub view: SocketAddr,
    /// Draw this world's walls (bundled name or .map file).
    #[arg(long)]
    pub world: Option<String>,
    /// Where the recording started in the world: X,Y,TH (mm, mm, degrees); default the
    /// world's RobotHome.
    #[arg(long, value_parser = super::sim::parse_pose, allow_hyphen_values = true)]
    pub start: Option<(f64, f64, f64)>,
    #[command(flatten)]
    pub map: MapOptions,
    /// Stop serving after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
}

fn parse_addr(s: &str) -> Result<SocketAddr, String> {
    crate::view::parse_addr(s).map_err(|e| e.to_string())
}

/// Runs `p3d view`.
pub(super) fn run(a: ViewArgs) -> Result<(), CliError> {
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0 && d <= 365.0 * 86400.0) {
            return Err(CliError::Other(format!(
                "--duration must be more than 0 and at most a year, got {d}"
            )));
        }
    }
    let cap = load_capture(&a.recording, RawDir::S2c)?;
    let records: Vec<_> = cap
        .records
        .into_iter()
        .filter_map(|r| match r {
            Record::Data(d) => Some(d),
            _ => None,
        })
        .collect();
    let world = match &a.world {
        Some(w) => Some(super::sim::load_world(w)?),
        None => None,
    };
    let frame = match (&world, a.start) {
        (_, Some((x, y, th))) => Frame::at(crate::map_pipeline::scoring::pose_deg(x, y, th)),
        (Some(w), None) => Frame::at(w.start_pose()),
        (None, None) => Frame::identity(),
    };
    let method = a
        .map
        .methods()
        .first()
        .copied()
        .unwrap_or(crate::mapping::Method::LogOdds);
    let timeline = Timeline::new(records, a.map.build_config(method)?, frame);
    let Some(span) = timeline.span() else {
        return Err(CliError::Other(format!(
            "{}: the recording holds no SIPs, nothing to show",
            a.recording.display()
        )));
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| CliError::Setup {
            what: "the runtime",
            source: e,
        })?;
    rt.block_on(async move {
        let b = crate::view::bind(a.view).await.map_err(CliError::from)?;
        say!(
            "p3d view: {} ({} SIPs, {:.1} s) at {}",
            a.recording.display(),
            timeline.len(),
            span.1 - span.0,
            b.url
        );
        let hub = b.hub.clone();
        let walls = world.as_ref().map(walls).unwrap_or_default();
        hub.scene(
            &format!("p3d view: {}", a.recording.display()),
            &walls,
            Some(span),
        );
        timeline.show(&hub, span.1);
        let mut interrupts = super::signals::Interrupts::new()?;
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let server = tokio::spawn(crate::view::server::run(
            b.listener,
            hub.clone(),
            async move {
                let _ = stop_rx.await;
            },
        ));
        let mut controls = b.controls;
        let until = async move {
            match a.duration {
                Some(d) => tokio::time::sleep(std::time::Duration::from_secs_f64(d)).await,
                None => std::future::pending().await,
            }
        };
        tokio::pin!(until);
        loop {
            tokio::select! {
                _ = interrupts.recv() => break,
                _ = &mut until => break,
                Some(c) = controls.recv() => match c {
                    Control::Seek { t } if t.is_finite() => {
                        // The map is rebuilt up to `t`: off the runtime's own threads.
                        let h = hub.clone();
                        let tl = &timeline;
                        tokio::task::block_in_place(|| tl.show(&h, t.clamp(span.0, span.1)));
                    }
                    other => {
                        hub.info(&format!(
                            "a recording cannot {}",
                            crate::view::server::describe(&other)
                        ));
                    }
                },
            }
        }
        let _ = stop_tx.send(());
        let _ = server.await;
        Ok(())
    })
}
