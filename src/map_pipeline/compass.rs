//! Compass calibration and the heading sources of the mapper.
//!
//! A Pioneer's compass reports a heading in 2-degree steps, clockwise. An uncalibrated one is
//! far from linear: the thesis lab measured 84°, 176°, 258° and 354° facing north, east, south
//! and west (sectors of 92°, 82°, 96° and 90°), and its maps drifted for it. Calibration turns
//! the robot in place through a full circle, pairs each raw reading with the odometric heading,
//! and fits a piecewise-linear map of `N` sectors from raw to calibrated compass degrees (the
//! thesis used 4). The knots sit at the raw readings seen at `N` equally spaced odometric
//! headings, so with 4 sectors and a robot that starts square to the walls they fall on the
//! distortion's own corners.
//!
//! Calibrated compass degrees keep the compass's sense (clockwise) and its reading at the
//! first knot; only differences matter to the mapper, which aligns the compass with the
//! odometric frame at the first reading.

use std::path::Path;

use serde::{Deserialize, Serialize};

use p3d_protocol::units::fix_angle_deg;

/// Why a calibration could not be made or loaded.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// Too few samples, or the robot did not turn a full circle.
    #[error("calibration needs a full turn in place with compass readings: {0}")]
    NotEnoughData(String),
    /// The file could not be read.
    #[error("cannot read compass calibration {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a calibration.
    #[error("{path} is not a p3d compass calibration: {reason}")]
    Bad {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

/// One knot of the piecewise-linear map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Knot {
    /// Raw compass reading, degrees.
    pub raw_deg: f64,
    /// Calibrated compass, degrees (clockwise, same zero as the first knot's raw reading).
    pub calibrated_deg: f64,
}

/// A fitted compass calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompassCalibration {
    /// Format marker.
    pub kind: String,
    /// Number of sectors.
    pub sectors: usize,
    /// Knots in increasing raw order (unwrapped: may exceed 360).
    pub knots: Vec<Knot>,
    /// Largest residual of the fit over the calibration turn, degrees.
    pub residual_max_deg: f64,
    /// Mean absolute residual, degrees.
    pub residual_mean_deg: f64,
    /// Samples used.
    pub samples: usize,
}

const KIND: &str = "p3d-compass-calibration";

impl CompassCalibration {
    /// No correction: calibrated = raw.
    pub fn identity() -> Self {
        Self {
            kind: KIND.into(),
            sectors: 1,
            knots: vec![
                Knot {
                    raw_deg: 0.0,
                    calibrated_deg: 0.0,
                },
                Knot {
                    raw_deg: 360.0,
                    calibrated_deg: 360.0,
                },
            ],
            residual_max_deg: 0.0,
            residual_mean_deg: 0.0,
            samples: 0,
        }
    }

    /// Fits `sectors` sectors to samples of (raw compass degrees, odometric heading degrees,
    /// CCW) taken while turning in place through at least a full circle.
    pub fn fit(samples: &[(f64, f64)], sectors: usize) -> Result<Self, CalibrationError> {
        let sectors = sectors.clamp(1, 36);
        if samples.len() < 4 * sectors {
            return Err(CalibrationError::NotEnoughData(format!(
                "{} samples for {sectors} sectors",
                samples.len()
            )));
        }
        // Unwrap both angles along the turn. A compass reads clockwise, so a robot that has
        // turned `cw` degrees clockwise since the first sample should read r0 + cw: that is
        // the calibrated value every raw reading is paired with, whichever way it turned.
        let r0 = samples[0].0;
        let mut raw = Vec::with_capacity(samples.len());
        let mut cw = Vec::with_capacity(samples.len());
        let (mut r_acc, mut c_acc) = (r0, 0.0);
        let (mut r_prev, mut o_prev) = (samples[0].0, samples[0].1);
        for &(r, o) in samples {
            r_acc += fix_angle_deg(r - r_prev);
            c_acc += -fix_angle_deg(o - o_prev);
            r_prev = r;
            o_prev = o;
            raw.push(r_acc);
            cw.push(c_acc);
        }
        let turned = cw.last().copied().unwrap_or(0.0);
        if turned.abs() < 360.0 {
            return Err(CalibrationError::NotEnoughData(format!(
                "the robot turned {:.0}°, not a full circle",
                turned.abs()
            )));
        }
        let sign = turned.signum();
        // Knots at the raw reading seen at each 360/N of turn (averaged over the samples
        // within a degree of it).
        let step = 360.0 / sectors as f64;
        let mut knots = Vec::with_capacity(sectors + 1);
        for k in 0..=sectors {
            let target = sign * k as f64 * step;
            let near: Vec<f64> = cw
                .iter()
                .zip(&raw)
                .filter(|(c, _)| (**c - target).abs() <= 1.0)
                .map(|(_, r)| *r)
                .collect();
            let raw_k = if near.is_empty() {
                interpolate(&cw, &raw, target).ok_or_else(|| {
                    CalibrationError::NotEnoughData(format!("no reading near {target:.0}° of turn"))
                })?
            } else {
                near.iter().sum::<f64>() / near.len() as f64
            };
            knots.push(Knot {
                raw_deg: raw_k,
                calibrated_deg: r0 + target,
            });
        }
        // One turn of raw readings is one turn: close the circle exactly.
        if let (Some(first), Some(last)) = (knots.first().copied(), knots.last_mut()) {
            last.raw_deg = first.raw_deg + sign * 360.0;
            last.calibrated_deg = first.calibrated_deg + sign * 360.0;
        }
        knots.sort_by(|a, b| a.raw_deg.total_cmp(&b.raw_deg));
        if knots
            .windows(2)
            .any(|w| w[1].raw_deg <= w[0].raw_deg || w[1].calibrated_deg <= w[0].calibrated_deg)
        {
            return Err(CalibrationError::NotEnoughData(
                "the compass readings did not follow the turn monotonically".into(),
            ));
        }
        let mut cal = Self {
            kind: KIND.into(),
            sectors,
            knots,
            residual_max_deg: 0.0,
            residual_mean_deg: 0.0,
            samples: samples.len(),
        };
        let residuals: Vec<f64> = raw
            .iter()
            .zip(&cw)
            .filter(|(_, c)| c.abs() <= 360.0)
            .map(|(r, c)| fix_angle_deg(cal.apply(*r) - (r0 + c)).abs())
            .collect();
        cal.residual_max_deg = residuals.iter().copied().fold(0.0, f64::max);
        cal.residual_mean_deg = residuals.iter().sum::<f64>() / residuals.len().max(1) as f64;
        Ok(cal)
    }

    /// Calibrated compass degrees in [0, 360) for a raw reading.
    pub fn apply(&self, raw_deg: f64) -> f64 {
        let (Some(first), Some(last)) = (self.knots.first(), self.knots.last()) else {
            return raw_deg.rem_euclid(360.0);
        };
        // Bring the reading into the knots' unwrapped span.
        let span = last.raw_deg - first.raw_deg;
        let mut r = raw_deg;
        if span > 0.0 {
            while r < first.raw_deg {
                r += 360.0;
            }
            while r >= last.raw_deg {
                r -= 360.0;
            }
        }
        for w in self.knots.windows(2) {
            let (a, b) = (w[0], w[1]);
            if r >= a.raw_deg && r <= b.raw_deg {
                let f = (r - a.raw_deg) / (b.raw_deg - a.raw_deg);
                return (a.calibrated_deg + f * (b.calibrated_deg - a.calibrated_deg))
                    .rem_euclid(360.0);
            }
        }
        raw_deg.rem_euclid(360.0)
    }

    /// Saves as JSON (atomically).
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        crate::fsutil::write_atomic(path, text.as_bytes())
    }

    /// Loads a saved calibration.
    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let p = path.display().to_string();
        let text =
            crate::fsutil::read_text_io(path, crate::fsutil::MAX_TEXT_BYTES).map_err(|source| {
                CalibrationError::Read {
                    path: p.clone(),
                    source,
                }
            })?;
        let cal: Self = serde_json::from_str(&text).map_err(|e| CalibrationError::Bad {
            path: p.clone(),
            reason: e.to_string(),
        })?;
        if cal.kind != KIND
            || cal.knots.len() < 2
            || cal.knots.windows(2).any(|w| w[1].raw_deg <= w[0].raw_deg)
            || cal
                .knots
                .iter()
                .any(|k| !(k.raw_deg.is_finite() && k.calibrated_deg.is_finite()))
        {
            return Err(CalibrationError::Bad {
                path: p,
                reason: "knots missing, out of order or not numbers".into(),
            });
        }
        Ok(cal)
    }
}

/// Linear interpolation of y at x over a path whose x is not necessarily sorted.
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    xs.windows(2).zip(ys.windows(2)).find_map(|(xw, yw)| {
        let (x0, x1) = (xw[0], xw[1]);
        if (x0 - x) * (x1 - x) <= 0.0 && x1 != x0 {
            Some(yw[0] + (x - x0) / (x1 - x0) * (yw[1] - yw[0]))
        } else {
            None
        }
    })
}

/// Where the mapper takes the robot's heading from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum HeadingSource {
    /// Odometry (the default, as ARIA).
    Odometry,
    /// The (calibrated) compass, aligned with odometry at the first reading.
    Compass,
    /// A complementary filter: odometry for fast changes, the compass against drift.
    Fused,
}

/// Turns odometric headings and compass readings into the heading the mapper uses, in the
/// odometric frame (degrees, CCW).
#[derive(Debug, Clone)]
pub struct HeadingEstimator {
    source: HeadingSource,
    calibration: CompassCalibration,
    /// Calibrated compass at alignment minus the odometric heading then, so that
    /// odometric = offset − compass.
    offset: Option<f64>,
    fused: Option<f64>,
    last_odo: Option<f64>,
    /// Weight of the compass per SIP in the fused filter (time constant ≈ 0.1 s / gain).
    pub gain: f64,
}

impl HeadingEstimator {
    /// An estimator.
    pub fn new(source: HeadingSource, calibration: CompassCalibration) -> Self {
        Self {
            source,
            calibration,
            offset: None,
            fused: None,
            last_odo: None,
            gain: 0.02,
        }
    }

    /// The heading for a SIP with odometric heading `odo_deg` and compass byte `compass_raw`
    /// (2-degree units; a robot without a compass sends 0 forever, which the compass
    /// sources then cannot use: they fall back to odometry).
    pub fn heading(&mut self, odo_deg: f64, compass_raw: u8) -> f64 {
        if self.source == HeadingSource::Odometry {
            return odo_deg;
        }
        let cal = self
            .calibration
            .apply(p3d_protocol::units::compass_deg(compass_raw));
        if compass_raw == 0 && self.offset.is_none() {
            return odo_deg;
        }
        let offset = *self.offset.get_or_insert(fix_angle_deg(odo_deg + cal));
        let from_compass = fix_angle_deg(offset - cal);
        match self.source {
            HeadingSource::Odometry => odo_deg,
            HeadingSource::Compass => from_compass,
            HeadingSource::Fused => {
                let prev = self.fused.unwrap_or(from_compass);
                let d_odo = self.last_odo.map_or(0.0, |l| fix_angle_deg(odo_deg - l));
                self.last_odo = Some(odo_deg);
                let predicted = fix_angle_deg(prev + d_odo);
                let f =
                    fix_angle_deg(predicted + self.gain * fix_angle_deg(from_compass - predicted));
                self.fused = Some(f);
                f
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thesis lab's distortion (as the simulator models it): true compass → raw.
    fn lab(true_deg: f64) -> f64 {
        let raw = [84.0, 176.0, 258.0, 354.0, 444.0];
        let t = true_deg.rem_euclid(360.0);
        let s = ((t / 90.0).floor() as usize).min(3);
        let f = (t - 90.0 * s as f64) / 90.0;
        (raw[s] + f * (raw[s + 1] - raw[s])).rem_euclid(360.0)
    }

    fn turn(start_true: f64, quantise: bool) -> Vec<(f64, f64)> {
        // Turning CCW 370° in 1° steps: odometry goes up, the true compass goes down.
        (0..=370)
            .map(|k| {
                let odo = k as f64;
                let c = lab(start_true - odo);
                let c = if quantise { (c / 2.0).round() * 2.0 } else { c };
                (c, fix_angle_deg(odo))
            })
            .collect()
    }

    /// Worst error of `cal` on the lab compass over every true heading, after removing the
    /// constant offset (the median error) between compass zero and map axes.
    fn worst_error(cal: &CompassCalibration) -> f64 {
        let errs: Vec<f64> = (0..360)
            .map(|t| fix_angle_deg(cal.apply(lab(t as f64)) - t as f64))
            .collect();
        let mut sorted = errs.clone();
        sorted.sort_by(f64::total_cmp);
        let mid = sorted[sorted.len() / 2];
        errs.iter()
            .map(|e| fix_angle_deg(e - mid).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn four_sectors_undo_the_thesis_lab_distortion() {
        for start in [0.0, 37.0, 90.0, 200.0] {
            let cal = CompassCalibration::fit(&turn(start, true), 4).unwrap();
            let worst = worst_error(&cal);
            assert!(worst <= 5.0, "start {start}: worst error {worst:.2}°");
            // Square to the walls the knots sit on the distortion's corners.
            if start == 0.0 || start == 90.0 {
                assert!(worst <= 1.5, "start {start}: {worst}");
            }
        }
        // Uncalibrated, the same compass is off by up to ±4° around its mean offset.
        let worst_raw = worst_error(&CompassCalibration::identity());
        assert!(worst_raw > 3.5, "{worst_raw}");
    }

    #[test]
    fn rejects_partial_turns_and_round_trips_through_json() {
        let half: Vec<(f64, f64)> = turn(0.0, false).into_iter().take(180).collect();
        assert!(matches!(
            CompassCalibration::fit(&half, 4),
            Err(CalibrationError::NotEnoughData(_))
        ));
        let cal = CompassCalibration::fit(&turn(10.0, false), 8).unwrap();
        let dir = std::env::temp_dir().join(format!("p3d-cal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("cal.json");
        cal.save(&p).unwrap();
        let back = CompassCalibration::load(&p).unwrap();
        assert_eq!(back.knots.len(), cal.knots.len());
        for r in [0.0, 33.3, 181.0, 359.0] {
            assert!((back.apply(r) - cal.apply(r)).abs() < 1e-9);
        }
        std::fs::write(&p, "{\"kind\": \"something else\"}").unwrap();
        assert!(CompassCalibration::load(&p).is_err());
        std::fs::write(&p, "not json").unwrap();
        assert!(matches!(
            CompassCalibration::load(&p),
            Err(CalibrationError::Bad { .. })
        ));
    }

    #[test]
    fn heading_sources() {
        let mut odo =
            HeadingEstimator::new(HeadingSource::Odometry, CompassCalibration::identity());
        assert_eq!(odo.heading(12.0, 40), 12.0);
        // An ideal compass: raw 2×b clockwise. Aligned at the first reading, then it follows.
        let mut c = HeadingEstimator::new(HeadingSource::Compass, CompassCalibration::identity());
        assert_eq!(c.heading(0.0, 45), 0.0);
        assert!((c.heading(5.0, 40) - 10.0).abs() < 1e-9);
        // Fused: odometry drifts by 0.05° per SIP while the compass says the robot stands
        // still; odometry alone ends 20° off, the filter within 0.05 / gain = 2.5°.
        let mut f = HeadingEstimator::new(HeadingSource::Fused, CompassCalibration::identity());
        let mut h = 0.0;
        for k in 0..400 {
            h = f.heading(k as f64 * 0.05, 45);
        }
        assert!(fix_angle_deg(h).abs() < 3.0, "{h}");
        // No compass at all (always 0): the compass sources fall back to odometry.
        let mut none =
            HeadingEstimator::new(HeadingSource::Compass, CompassCalibration::identity());
        assert_eq!(none.heading(33.0, 0), 33.0);
    }
}
