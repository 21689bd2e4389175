//! The per-cell part of the Murphy model, in f32 and without `atan2`, for the update kernels.

use crate::mapping::raster::{atan2_first_quadrant, fast_max};
use crate::mapping::sensor_model::{MurphyModel, MurphyPlan};

/// Beams at most this wide (half angle) use the short arctangent series.
const NARROW_HALF_BEAM_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// Constants of one reading, precomputed so that the per-cell work is a few multiplies and
/// adds, one square root and one division.
#[derive(Clone, Copy, Debug)]
pub(super) struct MurphyKernel {
    cos: f32,
    sin: f32,
    /// Change of the forward / lateral offsets from one cell of a row to the next.
    step_forward: f32,
    step_lateral: f32,
    half_inv_beta: f32,
    half_inv_r_max: f32,
    region1_start: f32,
    /// Half beam <= 20 degrees: [`Self::cell::<true>`] may be used.
    pub narrow: bool,
}

impl MurphyKernel {
    pub(super) fn new(model: &MurphyModel, plan: &MurphyPlan, res_mm: f64) -> Self {
        let (cos, sin) = (plan.sector.cos, plan.sector.sin);
        Self {
            cos: cos as f32,
            sin: sin as f32,
            step_forward: (res_mm * cos) as f32,
            step_lateral: (-res_mm * sin) as f32,
            // A ray model's angle term is always 1: (0.5 - alpha * 0) per the formula below.
            half_inv_beta: if model.is_ray() {
                0.0
            } else {
                (0.5 / model.half_beam_rad) as f32
            },
            half_inv_r_max: (0.5 / model.max_range_mm) as f32,
            // f32::MAX stands in for "no region I" (infinite start).
            region1_start: plan.region1_start_mm.min(f64::from(f32::MAX)) as f32,
            narrow: model.half_beam_rad <= NARROW_HALF_BEAM_RAD,
        }
    }

    /// Forward and lateral offsets (along / across the acoustic axis) of a row slice's first
    /// cell at (dx0, dy) from the transducer.
    #[inline(always)]
    pub(super) fn start(&self, dx0: f32, dy: f32) -> (f32, f32) {
        (
            dx0 * self.cos + dy * self.sin,
            dy * self.cos - dx0 * self.sin,
        )
    }

    /// For cell `i` of a row slice starting at (`forward0`, `lateral0`): whether it is in
    /// region I, and ((R - d)/R + (beta - alpha)/beta) / 2. The range term is clamped at 0
    /// (the band can reach past R); the angle term needs no clamp because the rasteriser
    /// hands over only cells inside the cone (alpha <= beta, up to the arctangent's error).
    /// Offsets step linearly along the row, and d comes from them (rotation keeps lengths),
    /// which saves a few operations per cell over working from dx.
    ///
    /// `NARROW` (only when `self.narrow`): alpha <= 20 degrees, so tan(alpha) <= 0.364 and
    /// three terms of the arctangent series are accurate to 1.2e-4 rad (1.4e-5 at 15 degrees),
    /// without the general version's range reduction.
    #[inline(always)]
    pub(super) fn cell<const NARROW: bool>(
        &self,
        forward0: f32,
        lateral0: f32,
        i: i32,
    ) -> (bool, f32) {
        let fi = i as f32;
        let forward = forward0 + fi * self.step_forward;
        let lateral = (lateral0 + fi * self.step_lateral).abs();
        let d = (forward * forward + lateral * lateral).sqrt();
        let alpha = if NARROW {
            let t = lateral / fast_max(forward, f32::MIN_POSITIVE);
            let t2 = t * t;
            t * (1.0 + t2 * (-1.0 / 3.0 + t2 * 0.2))
        } else {
            atan2_first_quadrant(lateral, fast_max(forward, 0.0))
        };
        let strength =
            (0.5 - alpha * self.half_inv_beta) + fast_max(0.5 - d * self.half_inv_r_max, 0.0);
        (d >= self.region1_start, strength)
    }
}
