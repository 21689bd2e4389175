//! Histogramic in-motion mapping (Borenstein & Koren 1991; thesis 3.2.3).
//!
//! Integer certainty values 0..=15 per cell. A reading touches only the cells on its acoustic
//! axis, the 8-connected digital line (Bresenham) from the transducer's cell to the cell of the
//! measured range: that last cell gains `increment` (+3), every cell before it loses
//! `decrement` (-1), both saturating. That is what makes HIMM cheap
//! enough to run at full sonar rate while moving; the sharp map comes from the robot's motion
//! sweeping the axis across obstacles. Borenstein & Koren's optional 3 x 3 "growth rate
//! operator" is **not** implemented: plain HIMM as the thesis describes it.
//!
//! An untouched cell is stored as [`HIMM_UNKNOWN`] (not a certainty value) so that
//! "never seen" and "seen empty" stay distinct; the first update starts from 0.

use serde::Serialize;

use super::{beam_map_updater, grid_backed_map, BeamUpdater, Method, UpdateStats};
use crate::mapping::grid::{GridGeometry, OccupancyGrid};
use crate::mapping::sensor_model::{NoEcho, SonarObservation};

/// Stored value of a cell HIMM has never touched.
pub(super) const HIMM_UNKNOWN: u8 = u8::MAX;

/// Configuration of [`HimmUpdater`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HimmConfig {
    /// Added to the cell at the measured range (I+ = 3).
    pub increment: u8,
    /// Subtracted from the cells before it (I- = 1).
    pub decrement: u8,
    /// Largest certainty value (15); values saturate at 0 and here.
    pub max_value: u8,
    /// Readings at or beyond this are no-echo readings (5000 mm).
    pub max_range_mm: f64,
    /// No-echo readings: decrement along the axis up to 2000 mm by default.
    pub no_echo: NoEcho,
}

impl Default for HimmConfig {
    fn default() -> Self {
        Self {
            increment: 3,
            decrement: 1,
            max_value: 15,
            max_range_mm: 5000.0,
            no_echo: NoEcho::FreeUpTo { range_mm: 2000.0 },
        }
    }
}

/// HIMM grid; occupancy is certainty / `max_value`.
#[derive(Clone, Debug)]
pub struct HimmUpdater {
    grid: OccupancyGrid<u8>,
    config: HimmConfig,
    stats: UpdateStats,
}

impl HimmUpdater {
    /// An empty grid (every cell `HIMM_UNKNOWN`, 255); `max_value` is clamped to 1..=254 so
    /// no certainty value can equal that sentinel.
    pub fn new(geometry: GridGeometry, config: HimmConfig) -> Self {
        // The sentinel must stay out of the value range.
        let config = HimmConfig {
            max_value: config.max_value.clamp(1, HIMM_UNKNOWN - 1),
            ..config
        };
        Self {
            grid: OccupancyGrid::new(geometry, HIMM_UNKNOWN),
            config,
            stats: UpdateStats::default(),
        }
    }

    /// The grid of certainty values (0..=`max_value`, or 255 if never touched).
    pub fn grid(&self) -> &OccupancyGrid<u8> {
        &self.grid
    }

    /// The configuration in use, with `max_value` as clamped by [`HimmUpdater::new`].
    pub fn config(&self) -> &HimmConfig {
        &self.config
    }

    fn occupancy_of(&self, v: u8) -> f32 {
        f32::from(v) / f32::from(self.config.max_value)
    }
}

impl BeamUpdater for HimmUpdater {
    fn integrate(&mut self, obs: &SonarObservation) {
        let c = self.config;
        let echo = obs.has_echo() && obs.range_mm < c.max_range_mm;
        let length = match (echo, c.no_echo) {
            (true, _) => obs.range_mm,
            (false, NoEcho::FreeUpTo { range_mm }) => range_mm.min(c.max_range_mm),
            (false, NoEcho::Ignore) => -1.0,
        };
        if !obs.is_valid() || length.is_nan() || length < 0.0 {
            self.stats.count(false);
            return;
        }
        let geom = *self.grid.geometry();
        let end = obs.sensor_pose_world * nalgebra::Point2::new(length, 0.0);
        let (Some(a), Some(b)) = (geom.world_to_cell(obs.origin()), geom.world_to_cell(end)) else {
            self.stats.count(false);
            return;
        };
        self.grid.update_line(a, b, |v, last| {
            let base = if *v == HIMM_UNKNOWN { 0 } else { *v };
            *v = if last && echo {
                base.saturating_add(c.increment).min(c.max_value)
            } else {
                base.saturating_sub(c.decrement)
            };
        });
        self.stats.count(true);
    }
}

grid_backed_map!(HimmUpdater);
beam_map_updater!(HimmUpdater, Method::Himm);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::update::{MapUpdater, OccupancyMap};
    use nalgebra::{Isometry2, Point2, Vector2};

    fn obs(range: f64) -> SonarObservation {
        SonarObservation::new(
            Isometry2::new(Vector2::new(-510.0, 75.0), -2.0),
            range,
            5000.0,
        )
    }

    #[test]
    fn only_axis_cells_change_plus_three_at_range_minus_one_before() {
        let mut u = HimmUpdater::new(GridGeometry::default(), HimmConfig::default());
        let o = obs(1000.0);
        u.integrate(&o);
        let g = *u.grid().geometry();
        let hit = g.world_to_cell(o.axis_point()).unwrap();
        assert_eq!(u.grid().known(hit), Some(3));
        let known: Vec<_> = u.grid().known_cells().collect();
        // A 1000 mm axis at 50 mm is a line of about 20 cells, all of them 0 except the hit.
        assert!((19..=22).contains(&known.len()), "{}", known.len());
        assert!(known
            .iter()
            .all(|(c, v)| (*c == hit && *v == 3) || (*c != hit && *v == 0)));
        // Off-axis cells of the cone are untouched.
        let side = g
            .world_to_cell(o.sensor_pose_world * Point2::new(800.0, 150.0))
            .unwrap();
        assert_eq!(u.occupancy(side), None);
    }

    #[test]
    fn certainty_saturates_at_both_ends() {
        let mut u = HimmUpdater::new(GridGeometry::default(), HimmConfig::default());
        let o = obs(1500.0);
        let g = *u.grid().geometry();
        let hit = g.world_to_cell(o.axis_point()).unwrap();
        let mid = g
            .world_to_cell(o.sensor_pose_world * Point2::new(700.0, 0.0))
            .unwrap();
        let mut seen = Vec::new();
        for _ in 0..7 {
            u.integrate(&o);
            seen.push(u.grid().known(hit).unwrap());
        }
        assert_eq!(seen, vec![3, 6, 9, 12, 15, 15, 15]);
        assert_eq!(u.occupancy(hit), Some(1.0));
        assert_eq!(u.grid().known(mid), Some(0));
        // The obstacle goes away: 15 decrements later the cell is back at 0, and stays there.
        for _ in 0..20 {
            u.integrate(&obs(3000.0));
        }
        assert_eq!(u.grid().known(hit), Some(0));
    }

    #[test]
    fn no_echo_readings_only_decrement() {
        let mut u = HimmUpdater::new(GridGeometry::default(), HimmConfig::default());
        u.integrate(&obs(5000.0));
        assert!(u.grid().known_cells().all(|(_, v)| v == 0));
        let far = u
            .grid()
            .geometry()
            .world_to_cell(obs(0.0).sensor_pose_world * Point2::new(2500.0, 0.0));
        assert_eq!(u.occupancy(far.unwrap()), None);
        let mut ignore = HimmUpdater::new(
            GridGeometry::default(),
            HimmConfig {
                no_echo: NoEcho::Ignore,
                ..Default::default()
            },
        );
        ignore.integrate(&obs(5000.0));
        assert_eq!(ignore.known_bounds(), None);
        assert_eq!(ignore.stats().ignored, 1);
    }
}
