//! `p3d calibrate-compass TARGET`: turn in place, fit the compass, save the calibration.

use std::path::PathBuf;

use clap::Args;

use super::connect::{runtime, stage, LinkArgs, Staged};
use super::CliError;
use crate::map_pipeline::calibrate::{calibrate, CalibrateOptions};

/// Arguments of `p3d calibrate-compass`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub link: LinkArgs,
    /// Sectors of the piecewise-linear fit (the thesis used 4).
    #[arg(long, default_value_t = 4)]
    pub sectors: usize,
    /// Turning speed, deg/s.
    #[arg(long, default_value_t = 20.0)]
    pub rot_vel: f64,
    /// Where to save the calibration.
    #[arg(long, default_value = "compass-calibration.json")]
    pub out: PathBuf,
}

/// Runs `p3d calibrate-compass`.
pub(super) fn run(a: CalibrateArgs) -> Result<(), CliError> {
    if !(1..=36).contains(&a.sectors) {
        return Err(CliError::Other(format!(
            "--sectors must be between 1 and 36, got {}",
            a.sectors
        )));
    }
    super::validate::Bound::positive("--rot-vel", 90.0, " deg/s").check(a.rot_vel)?;
    let (target, cfg) = a.link.config()?;
    let rt = runtime()?;
    // The calibration's file is made before the 20 s turn, so an unwritable --out fails
    // first; it replaces an earlier calibration only once the new one is complete.
    let (out, out_file) = stage(&a.out)?;
    drop(out_file);
    let mut staged = Staged::default();
    let record = match a.link.stage_record() {
        Ok(r) => r.map(|(f, file)| {
            staged.add(Some(f));
            file
        }),
        Err(e) => {
            out.discard();
            return Err(e);
        }
    };
    let mut connected = false;
    let r = rt.block_on(async {
        let mut interrupts = super::signals::Interrupts::new()?;
        let robot = a.link.connect(cfg, &target, record).await?;
        connected = true;
        note!(
            "p3d: turning in place at {} deg/s through a full circle; keep 1 m clear around the robot",
            a.rot_vel
        );
        let opts = CalibrateOptions {
            sectors: a.sectors,
            rot_vel_deg_s: a.rot_vel,
            ..CalibrateOptions::default()
        };
        let result = tokio::select! {
            r = calibrate(&robot, opts) => Some(r),
            _ = interrupts.recv() => None,
        };
        // Stop first, whatever happened.
        let _ = robot.stop().await;
        let _ = robot.disable_motors().await;
        let _ = robot.disconnect().await;
        let (cal, samples) = match result {
            Some(r) => r.map_err(CliError::from)?,
            None => return Err(CliError::Interrupted("before the calibration was made; nothing saved")),
        };
        Ok((cal, samples))
    });
    let kept = staged.finish(connected);
    let (cal, samples) = match r.and_then(|v| kept.map(|_| v)) {
        Ok(v) => v,
        Err(e) => {
            out.discard();
            return Err(e);
        }
    };
    let saved = cal
        .save(out.temp_path())
        .and_then(|_| out.commit())
        .map_err(|source| CliError::Write {
            what: a.out.display().to_string(),
            source,
        });
    saved?;
    say!(
            "compass calibration: {} sectors from {} readings, fit residual max {:.1}° mean {:.1}° -> {}",
            cal.sectors,
            samples.len(),
            cal.residual_max_deg,
            cal.residual_mean_deg,
            a.out.display()
        );
    for k in &cal.knots {
        say!(
            "  raw {:6.1}° -> {:6.1}°",
            k.raw_deg.rem_euclid(360.0),
            k.calibrated_deg.rem_euclid(360.0)
        );
    }
    Ok(())
}
