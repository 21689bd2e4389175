//! `p3d calibrate-compass`: turn in place through a full circle and fit the compass.

use std::time::Duration;

use p3d_protocol::units::fix_angle_deg;

use super::compass::{CalibrationError, CompassCalibration};
use crate::client::Robot;

/// How to run a calibration turn.
#[derive(Debug, Clone, Copy)]
pub struct CalibrateOptions {
    /// Sectors of the fit (the thesis used 4).
    pub sectors: usize,
    /// Turning speed, deg/s (slow: the compass lags and the heading must be sampled densely).
    pub rot_vel_deg_s: f64,
    /// Degrees turned beyond the full circle, so the last knot is seen twice.
    pub overlap_deg: f64,
    /// Give up after this long.
    pub timeout: Duration,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        Self {
            sectors: 4,
            rot_vel_deg_s: 20.0,
            overlap_deg: 20.0,
            timeout: Duration::from_secs(60),
        }
    }
}

/// Turns the robot and fits a calibration. Returns it with the samples
/// `(raw compass deg, odometric heading deg)`. The robot is stopped afterwards, motors still
/// enabled (the caller decides what comes next).
pub async fn calibrate(
    robot: &Robot,
    opts: CalibrateOptions,
) -> Result<(CompassCalibration, Vec<(f64, f64)>), CalibrationError> {
    let fail = |e: crate::client::ClientError| CalibrationError::NotEnoughData(e.to_string());
    let mut rx = robot.state();
    robot.enable_motors().await.map_err(fail)?;
    robot
        .set_rot_vel(opts.rot_vel_deg_s.abs())
        .await
        .map_err(fail)?;
    let mut samples = Vec::new();
    let mut turned = 0.0;
    let mut last_sips = 0;
    let mut last_th: Option<f64> = None;
    let deadline = tokio::time::Instant::now() + opts.timeout;
    let result = loop {
        let changed = tokio::time::timeout_at(deadline, rx.changed()).await;
        match changed {
            Err(_) => {
                break Err(CalibrationError::NotEnoughData(format!(
                    "turned only {turned:.0}° in {:.0} s",
                    opts.timeout.as_secs_f64()
                )))
            }
            Ok(Err(_)) => break Err(CalibrationError::NotEnoughData("the link closed".into())),
            Ok(Ok(())) => {}
        }
        let st = rx.borrow_and_update().clone();
        if st.link.sips == last_sips {
            continue;
        }
        last_sips = st.link.sips;
        if let Some(l) = last_th {
            turned += fix_angle_deg(st.pose.th_deg - l);
        }
        last_th = Some(st.pose.th_deg);
        if !st.implausible.compass {
            samples.push((st.compass_deg, st.pose.th_deg));
        }
        if turned.abs() >= 360.0 + opts.overlap_deg {
            break Ok(());
        }
    };
    let _ = robot.stop().await;
    result?;
    if samples.iter().all(|(c, _)| *c == 0.0) {
        return Err(CalibrationError::NotEnoughData(
            "the robot reports no compass (the compass byte stayed 0)".into(),
        ));
    }
    let cal = CompassCalibration::fit(&samples, opts.sectors)?;
    Ok((cal, samples))
}
