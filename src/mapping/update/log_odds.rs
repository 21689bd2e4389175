//! Log-odds occupancy grid with Thrun's inverse sensor model.
//!
//! l(cell) += inverse_model(cell) - l0 for every cell in the reading's cone, clamped to
//! `[min_log_odds, max_log_odds]` so a cell seen a thousand times can still change its mind
//! after a few contrary readings. This is the modern form of the Bayes update: adding log-odds
//! is eq. 3.13 without the divisions.

use serde::Serialize;

use super::{beam_map_updater, grid_backed_map, sweep, BeamUpdater, Method, UpdateStats};
use crate::mapping::grid::{GridGeometry, OccupancyGrid};
use crate::mapping::raster::{fast_max, fast_min};
use crate::mapping::sensor_model::{probability, LogOddsModel, SonarObservation};

/// Configuration of [`LogOddsUpdater`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LogOddsConfig {
    pub model: LogOddsModel,
    /// Lower clamp (-3.5, probability 0.03).
    pub min_log_odds: f32,
    /// Upper clamp (3.5, probability 0.97).
    pub max_log_odds: f32,
}

impl Default for LogOddsConfig {
    fn default() -> Self {
        Self {
            model: LogOddsModel::default(),
            min_log_odds: -3.5,
            max_log_odds: 3.5,
        }
    }
}

/// Log-odds grid of `f32`, prior `model.l0`.
#[derive(Clone, Debug)]
pub struct LogOddsUpdater {
    grid: OccupancyGrid<f32>,
    config: LogOddsConfig,
    stats: UpdateStats,
}

impl LogOddsUpdater {
    pub fn new(geometry: GridGeometry, config: LogOddsConfig) -> Self {
        Self {
            grid: OccupancyGrid::new(geometry, config.model.l0),
            config,
            stats: UpdateStats::default(),
        }
    }

    /// The grid of log-odds values.
    pub fn grid(&self) -> &OccupancyGrid<f32> {
        &self.grid
    }

    pub fn config(&self) -> &LogOddsConfig {
        &self.config
    }

    fn occupancy_of(&self, l: f32) -> f32 {
        probability(l)
    }
}

impl BeamUpdater for LogOddsUpdater {
    fn integrate(&mut self, obs: &SonarObservation) {
        let m = self.config.model;
        let Some(plan) = m.plan(obs) else {
            self.stats.count(false);
            return;
        };
        self.stats.count(true);
        // Squared distances: the kernel needs no square root.
        let free_end = plan.free_end_mm.min(f64::from(f32::MAX).sqrt()) as f32;
        let k = LogOddsKernel {
            res: self.grid.geometry().resolution_mm() as f32,
            free_end2: free_end * free_end,
            d_free: m.l_free - m.l0,
            d_occ: m.l_occ - m.l0,
            lo: self.config.min_log_odds.min(self.config.max_log_odds),
            hi: self.config.max_log_odds.max(self.config.min_log_odds),
        };
        sweep(&mut self.grid, &plan.sector, |c, dx0, dy, active| {
            log_odds_row(c, dx0, dy, active, k)
        });
    }
}

/// Constants of one reading for [`log_odds_row`].
#[derive(Clone, Copy, Debug)]
struct LogOddsKernel {
    res: f32,
    free_end2: f32,
    d_free: f32,
    d_occ: f32,
    lo: f32,
    hi: f32,
}

/// One row slice of a reading (see [`sweep`](super::sweep) for the shape that vectorises).
#[inline(always)]
fn log_odds_row(cells: &mut [f32], dx0: f32, dy: f32, (a, b): (i32, i32), k: LogOddsKernel) {
    let dy2 = dy * dy;
    for (c, i) in cells.iter_mut().zip(0i32..) {
        let dx = dx0 + k.res * i as f32;
        let delta = if dx * dx + dy2 < k.free_end2 {
            k.d_free
        } else {
            k.d_occ
        };
        let new = fast_min(fast_max(*c + delta, k.lo), k.hi);
        *c = if (i >= a) & (i < b) { new } else { *c };
    }
}

grid_backed_map!(LogOddsUpdater);
beam_map_updater!(LogOddsUpdater, Method::LogOdds);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::update::OccupancyMap;
    use nalgebra::{Isometry2, Point2, Vector2};

    fn obs(range: f64) -> SonarObservation {
        SonarObservation::new(
            Isometry2::new(Vector2::new(260.0, -40.0), 2.5),
            range,
            5000.0,
        )
    }

    #[test]
    fn one_reading_matches_the_inverse_model_cell_by_cell() {
        let mut u = LogOddsUpdater::new(GridGeometry::default(), LogOddsConfig::default());
        let o = obs(2200.0);
        u.integrate(&o);
        let model = u.config().model;
        let mut n = 0;
        for (c, l) in u.grid().known_cells() {
            let expected = model.inverse(&o, u.geometry().cell_center(c));
            assert_eq!(l, expected, "{c:?}");
            n += 1;
        }
        // Cone area at 2250 mm: 0.5 * 2250^2 * 30 deg / 2500 mm^2 = about 530 cells.
        assert!((480..=580).contains(&n), "{n}");
    }

    #[test]
    fn clamped_at_the_limits() {
        let mut u = LogOddsUpdater::new(GridGeometry::default(), LogOddsConfig::default());
        let o = obs(1000.0);
        let g = *u.grid().geometry();
        let hit = g.world_to_cell(o.axis_point()).unwrap();
        let near = g
            .world_to_cell(o.sensor_pose_world * Point2::new(500.0, 0.0))
            .unwrap();
        for _ in 0..50 {
            u.integrate(&o);
        }
        assert_eq!(u.grid().known(hit), Some(3.5));
        assert_eq!(u.grid().known(near), Some(-3.5));
        assert!((u.occupancy(hit).unwrap() - probability(3.5)).abs() < 1e-6);
    }

    #[test]
    fn log_odds_sum_equals_bayes_product() {
        // Adding l_occ twice from the prior equals two Bayes updates with P = 0.6.
        let mut u = LogOddsUpdater::new(GridGeometry::default(), LogOddsConfig::default());
        let o = obs(1800.0);
        u.integrate(&o);
        u.integrate(&o);
        let hit = u.geometry().world_to_cell(o.axis_point()).unwrap();
        let bayes = crate::mapping::update::bayes::bayes_update(
            crate::mapping::update::bayes::bayes_update(0.5, 0.6),
            0.6,
        );
        assert!((u.occupancy(hit).unwrap() - bayes).abs() < 1e-5);
    }
}
