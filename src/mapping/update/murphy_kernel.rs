//! The per-cell part of the Murphy model, in f32 and without `atan2`, for the update kernels.

use crate::mapping::raster::atan2_first_quadrant;
use crate::mapping::sensor_model::{MurphyModel, MurphyPlan};

/// Constants of one reading, precomputed so that the per-cell work is a few multiplies, one
/// square root and one division.
#[derive(Clone, Copy, Debug)]
pub(super) struct MurphyKernel {
    pub res: f32,
    cos: f32,
    sin: f32,
    beta: f32,
    inv_beta: f32,
    r_max: f32,
    inv_r_max: f32,
    region1_start: f32,
}

impl MurphyKernel {
    pub fn new(model: &MurphyModel, plan: &MurphyPlan, res_mm: f64) -> Self {
        Self {
            res: res_mm as f32,
            cos: plan.sector.cos as f32,
            sin: plan.sector.sin as f32,
            beta: model.half_beam_rad as f32,
            inv_beta: (1.0 / model.half_beam_rad) as f32,
            r_max: model.max_range_mm as f32,
            inv_r_max: (1.0 / model.max_range_mm) as f32,
            // f32::MAX stands in for "no region I" (infinite start).
            region1_start: plan.region1_start_mm.min(f64::from(f32::MAX)) as f32,
        }
    }

    /// For the cell centre at (dx, dy) from the transducer: whether it is in region I, and
    /// ((R - d)/R + (beta - alpha)/beta) / 2 with both terms clamped at 0 (the rasteriser only
    /// hands over cells inside the cone, so neither exceeds 1).
    #[inline(always)]
    pub fn cell(&self, dx: f32, dy: f32) -> (bool, f32) {
        let d = (dx * dx + dy * dy).sqrt();
        let forward = (dx * self.cos + dy * self.sin).max(0.0);
        let lateral = (dy * self.cos - dx * self.sin).abs();
        let alpha = atan2_first_quadrant(lateral, forward);
        let angle_term = ((self.beta - alpha) * self.inv_beta).max(0.0);
        let range_term = ((self.r_max - d) * self.inv_r_max).max(0.0);
        (d >= self.region1_start, 0.5 * (angle_term + range_term))
    }
}
