//! Log-odds occupancy grid with Thrun's inverse sensor model.
//!
//! l(cell) += inverse_model(cell) - l0 for every cell in the reading's cone, clamped to
//! `[min_log_odds, max_log_odds]` so a cell seen a thousand times can still change its mind
//! after a few contrary readings. This is the modern form of the Bayes update: adding log-odds
//! is eq. 3.13 without the divisions.

use serde::Serialize;

use super::FreeGuard;
use super::{beam_map_updater, grid_backed_map, sweep, BeamUpdater, Method, UpdateStats};
use crate::mapping::grid::{GridGeometry, OccupancyGrid};
use crate::mapping::raster::{fast_max, fast_min};
use crate::mapping::sensor_model::{
    log_odds, probability, LogOddsModel, SonarModelKind, SonarObservation,
};

/// Configuration of [`LogOddsUpdater`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LogOddsConfig {
    /// The model for beam readings (real sonar).
    pub model: LogOddsModel,
    /// The model for ray readings (simulators that trace one ray per transducer).
    pub ray_model: LogOddsModel,
    /// Lower clamp (-3.5, probability 0.03).
    pub min_log_odds: f32,
    /// Upper clamp (3.5, probability 0.97).
    pub max_log_odds: f32,
    /// Free evidence on cells already held occupied, beam readings.
    pub guard: FreeGuard,
    /// The same for ray readings.
    pub ray_guard: FreeGuard,
}

impl Default for LogOddsConfig {
    fn default() -> Self {
        Self {
            model: LogOddsModel::default(),
            ray_model: LogOddsModel::ray(),
            min_log_odds: -3.5,
            max_log_odds: 3.5,
            guard: FreeGuard {
                above: 0.75,
                factor: 0.1,
            },
            ray_guard: FreeGuard::OFF,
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
    /// An empty grid (every cell at the prior `model.l0`). The ray model's half-width is widened
    /// to at least half a cell and its obstacle thickness to at least 1.5 cells.
    pub fn new(geometry: GridGeometry, config: LogOddsConfig) -> Self {
        let mut config = config;
        config.ray_model.ray_half_width_mm = config
            .ray_model
            .ray_half_width_mm
            .max(0.5 * geometry.resolution_mm());
        config.ray_model.obstacle_thickness_mm = config
            .ray_model
            .obstacle_thickness_mm
            .max(1.5 * geometry.resolution_mm());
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

    /// The configuration in use, as adjusted by [`LogOddsUpdater::new`].
    pub fn config(&self) -> &LogOddsConfig {
        &self.config
    }

    fn occupancy_of(&self, l: f32) -> f32 {
        probability(l)
    }
}

impl BeamUpdater for LogOddsUpdater {
    fn integrate(&mut self, obs: &SonarObservation) {
        let m = match obs.kind {
            SonarModelKind::Beam => self.config.model,
            SonarModelKind::Ray => self.config.ray_model,
        };
        let Some(plan) = m.plan(obs) else {
            self.stats.count(false);
            return;
        };
        self.stats.count(true);
        // Squared distances: the kernel needs no square root.
        let free_end = plan.free_end_mm.min(f64::from(f32::MAX).sqrt()) as f32;
        let guard = match obs.kind {
            SonarModelKind::Beam => self.config.guard,
            SonarModelKind::Ray => self.config.ray_guard,
        };
        // The occupied band's evidence falls off with the angle off the axis as
        // 1 - falloff (tan(alpha) / tan(beta))^2.
        let inv_tan2 = if m.is_ray() {
            0.0
        } else {
            m.occupied_falloff / m.half_beam_rad.tan().powi(2)
        };
        let k = LogOddsKernel {
            cos: plan.sector.cos as f32,
            sin: plan.sector.sin as f32,
            inv_tan2: inv_tan2 as f32,
            res: self.grid.geometry().resolution_mm() as f32,
            free_end2: free_end * free_end,
            guard: if guard.above >= 1.0 {
                f32::MAX
            } else {
                log_odds(guard.above.max(1e-6))
            },
            d_free_guarded: (m.l_free - m.l0) * guard.factor,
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
    cos: f32,
    sin: f32,
    inv_tan2: f32,
    res: f32,
    free_end2: f32,
    guard: f32,
    d_free_guarded: f32,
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
        let forward = dx * k.cos + dy * k.sin;
        let lateral = dy * k.cos - dx * k.sin;
        let w = fast_max(
            1.0 - lateral * lateral * k.inv_tan2 / fast_max(forward * forward, 1.0),
            0.0,
        );
        let delta = if dx * dx + dy2 < k.free_end2 {
            if *c > k.guard {
                k.d_free_guarded
            } else {
                k.d_free
            }
        } else {
            k.d_occ * w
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
            // The kernel computes the falloff from tan(alpha) in f32.
            assert!((l - expected).abs() < 1e-5, "{c:?}: {l} vs {expected}");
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
    fn guard_slows_free_evidence_on_occupied_cells() {
        let mut u = LogOddsUpdater::new(GridGeometry::default(), LogOddsConfig::default());
        let o = obs(1000.0);
        let hit = u.geometry().world_to_cell(o.axis_point()).unwrap();
        for _ in 0..50 {
            u.integrate(&o);
        }
        let free = u.config().model.l_free;
        let factor = u.config().guard.factor;
        u.integrate(&obs(3000.0));
        let after = u.grid().known(hit).unwrap();
        assert!((after - (3.5 + free * factor)).abs() < 1e-5, "{after}");
        // An unguarded cell takes the whole free evidence.
        let near = u
            .geometry()
            .world_to_cell(o.sensor_pose_world * Point2::new(500.0, 0.0))
            .unwrap();
        assert_eq!(u.grid().known(near), Some(-3.5));
        // Off: one contrary reading takes l_free.
        let mut u = LogOddsUpdater::new(
            GridGeometry::default(),
            LogOddsConfig {
                guard: FreeGuard::OFF,
                ..LogOddsConfig::default()
            },
        );
        for _ in 0..50 {
            u.integrate(&o);
        }
        u.integrate(&obs(3000.0));
        assert!((u.grid().known(hit).unwrap() - (3.5 + free)).abs() < 1e-5);
    }

    #[test]
    fn log_odds_sum_equals_bayes_product() {
        // Adding l_occ twice from the prior equals two Bayes updates with P = 0.57 (on the
        // axis; no falloff, as the cell centre is a little off it).
        let mut cfg = LogOddsConfig::default();
        cfg.model.occupied_falloff = 0.0;
        let mut u = LogOddsUpdater::new(GridGeometry::default(), cfg);
        let o = obs(1800.0);
        u.integrate(&o);
        u.integrate(&o);
        let hit = u.geometry().world_to_cell(o.axis_point()).unwrap();
        let bayes = crate::mapping::update::bayes::bayes_update(
            crate::mapping::update::bayes::bayes_update(0.5, 0.57),
            0.57,
        );
        assert!((u.occupancy(hit).unwrap() - bayes).abs() < 1e-5);
    }
}
