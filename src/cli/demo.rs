//! `p3d demo`: wall following and mapping on the bundled simulator, in fast simulated time.

use std::path::PathBuf;

use clap::Args;

use super::map::{parse_method, MethodArg};
use super::validate::Bound;
use super::CliError;
use crate::controller::{Params, Preset};
use crate::demo::{run_demo, DemoOptions};
use crate::map_pipeline::builder::{PoseSource, SonarModelChoice};
use crate::map_pipeline::HeadingSource;
use crate::mapping::Method;
use crate::scenario::SonarChoice;

/// Arguments of `p3d demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// World: a bundled world (world1, world2, world3, mapping-room, box10m, warehouse), random:SEED (a
    /// generated office world) or an ARIA .map file.
    #[arg(long, default_value = "mapping-room")]
    pub world: String,
    /// Simulated minutes of wall following.
    #[arg(long, default_value_t = 10.0)]
    pub minutes: f64,
    /// Mapping method: log-odds, bayes, dempster-shafer, himm, thesis, or all (one map each).
    #[arg(long, default_value = "log-odds", value_parser = parse_method)]
    pub method: MethodArg,
    /// Output folder.
    #[arg(long, default_value = "p3d-out/demo")]
    pub out: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Simulated sonar.
    #[arg(long, value_enum, default_value_t = SonarChoice::Realistic)]
    pub sonar: SonarChoice,
    /// Behaviour preset.
    #[arg(long, value_enum, default_value_t = Preset::Fixed)]
    pub preset: Preset,
    /// Simulate odometry error (drift) as MobileSim does.
    #[arg(long)]
    pub odometry_error: bool,
    /// Heading source of the mapper.
    #[arg(long, value_enum, default_value_t = HeadingSource::Odometry)]
    pub heading: HeadingSource,
    /// Simulator seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Cell size, mm.
    #[arg(long, default_value_t = 50.0)]
    pub resolution: f64,
    /// Sensor model the mapper reads the sonar with (auto: the one the simulator announces).
    #[arg(long, value_enum, default_value_t = SonarModelChoice::Auto)]
    pub sonar_model: SonarModelChoice,
    /// Pose the mapper uses: odometry, or the simulator's true pose.
    #[arg(long, value_enum, default_value_t = PoseSource::Odometry)]
    pub pose: PoseSource,
    /// The simulated robot has its front sonar array only.
    #[arg(long)]
    pub no_rear_sonar: bool,
    /// Watch the run in a browser: the world, the robot, its sonar and the map as it grows
    /// (default address 127.0.0.1:8080). The run is paced by --speed; the page stays up with
    /// the final map until Ctrl-C.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "", value_parser = crate::view::parse_arg)]
    pub view: Option<std::net::SocketAddr>,
    /// Keep circling the first free-standing obstacle found instead of leaving it after one
    /// circuit to map the rest of the room (exploring is the `fixed` preset's default in the
    /// demo; the thesis preset never explores).
    #[arg(long)]
    pub no_explore: bool,
    /// With --view: simulated seconds per real second (1 = real time).
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    pub speed: f64,
}

/// Runs `p3d demo`.
pub(super) fn run(a: DemoArgs) -> Result<(), CliError> {
    Bound::positive("--minutes", 1440.0, "").check(a.minutes)?;
    let methods = match a.method {
        MethodArg::One(m) => vec![m],
        // The reported method first, then the others.
        MethodArg::All => {
            let mut v = vec![Method::LogOdds];
            v.extend(
                Method::ALL
                    .iter()
                    .copied()
                    .filter(|m| *m != Method::LogOdds),
            );
            v
        }
    };
    if !(a.resolution.is_finite() && (5.0..=1000.0).contains(&a.resolution)) {
        return Err(CliError::Other(format!(
            "--resolution must be between 5 and 1000 mm, got {}",
            a.resolution
        )));
    }
    Bound::closed("--speed", 0.1, 10_000.0, "").check(a.speed)?;
    if a.view.is_none() && a.speed != 1.0 {
        return Err(CliError::Other(
            "--speed paces a watched run: it needs --view".into(),
        ));
    }
    // The view's server runs on its own threads: the demo's own runtime has paused time.
    let view = match a.view {
        Some(addr) => Some(start_view(addr)?),
        None => None,
    };
    let opts = DemoOptions {
        world: a.world.clone(),
        minutes: a.minutes,
        methods,
        out: a.out.clone(),
        sonar: a.sonar,
        params: Params::preset(a.preset),
        seed: a.seed,
        odometry_error: a.odometry_error,
        heading: a.heading,
        sonar_model: a.sonar_model,
        pose: a.pose,
        rear_sonar: !a.no_rear_sonar,
        explore: !a.no_explore,
        resolution_mm: a.resolution,
        view: view.as_ref().map(|v| crate::demo::DemoView {
            hub: v.hub.clone(),
            speed: a.speed,
        }),
    };
    crate::demo::load_world(&a.world).map_err(CliError::from)?;
    if !a.json {
        note!(
            "p3d demo: {} simulated minutes of right-wall following in {} ({} sonar, {} preset), mapping with {}…",
            a.minutes,
            a.world,
            opts.sonar.name(),
            opts.params.preset,
            opts.methods
                .iter()
                .map(|m| m.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let r = run_demo(&opts).map_err(CliError::from);
    let r = match view {
        Some(v) => {
            let r = r?;
            report(&a, &r);
            note!("p3d demo: the run is over; the page shows its final map until Ctrl-C");
            v.hold();
            return Ok(());
        }
        None => r?,
    };
    report(&a, &r);
    Ok(())
}

/// The live view of a demo: its own runtime and server, and a page that cannot drive.
struct DemoPage {
    rt: tokio::runtime::Runtime,
    hub: std::sync::Arc<crate::view::ViewHub>,
}

fn start_view(addr: std::net::SocketAddr) -> Result<DemoPage, CliError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| CliError::Setup {
            what: "the view's runtime",
            source: e,
        })?;
    let b = rt
        .block_on(crate::view::bind(addr))
        .map_err(CliError::from)?;
    note!("p3d demo: live view at {}", b.url);
    let hub = b.hub.clone();
    rt.spawn(crate::view::server::run(
        b.listener,
        b.hub.clone(),
        std::future::pending(),
    ));
    let mut controls = b.controls;
    let answer = b.hub.clone();
    rt.spawn(async move {
        while let Some(c) = controls.recv().await {
            answer.info(&format!(
                "the demo drives itself: it cannot {} (p3d sim --view and p3d connect --view can)",
                crate::view::server::describe(&c)
            ));
        }
    });
    Ok(DemoPage { rt, hub })
}

impl DemoPage {
    /// Serves the final state until Ctrl-C (or SIGTERM).
    fn hold(self) {
        self.rt.block_on(async {
            if let Ok(mut i) = super::signals::Interrupts::new() {
                i.recv().await;
            }
        });
    }
}

fn report(a: &DemoArgs, r: &crate::demo::DemoReport) {
    if a.json {
        let v = serde_json::json!({
            "world": r.world,
            "method": r.method,
            "sim_minutes": r.sim_minutes,
            "wall_seconds": r.wall_seconds,
            "collisions": r.collisions,
            "band_fraction": r.band_fraction,
            "precision": r.precision,
            "recall": r.recall,
            "free_space_error": r.free_space_error,
            "out": r.out,
            "sonar": r.sonar,
            "preset": r.preset,
            "seed": r.seed,
            "odometry_error": r.odometry_error,
            "circuits": r.circuits,
            "min_clearance_mm": r.min_clearance_mm,
            "travelled_m": r.travelled_m,
            "methods": r.methods.iter().map(|m| serde_json::json!({
                "method": m.method,
                "precision": m.score.precision,
                "recall": m.score.recall,
                "free_space_error": m.score.free_space_error,
                "sonar_model": m.stats.sonar_model,
                "artefacts": m.stats.artefacts,
                "multipath": m.stats.contradicted,
                "png": m.files.png,
            })).collect::<Vec<_>>(),
        });
        say!("{v}");
        return;
    }
    say!(
        "ran {:.0} simulated minutes in {:.1} s: {:.1} m travelled, {} circuits, {} collisions, \
         {:.0}% of wall following in the 350-450 mm band, closest approach {:.0} mm",
        r.sim_minutes,
        r.wall_seconds,
        r.travelled_m,
        r.circuits,
        r.collisions,
        100.0 * r.band_fraction,
        r.min_clearance_mm
    );
    for m in &r.methods {
        say!(
            "{:>15}: precision {:.3}, recall {:.3}, free-space error {:.3}  -> {}",
            m.method.to_string(),
            m.score.precision,
            m.score.recall,
            m.score.free_space_error,
            m.files.png.display()
        );
    }
    say!(
        "files in {}: map.png, map.pgm + map.yaml (ROS), map.map (ARIA), trajectory.csv, \
         true_trajectory.csv, session.jsonl (re-map with `p3d map`), summary.json",
        r.out.display()
    );
}
