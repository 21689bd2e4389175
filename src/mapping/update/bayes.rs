//! Recursive Bayes update (thesis eq. 3.13) with the thesis's sonar model.

use serde::Serialize;

use super::murphy_kernel::MurphyKernel;
use super::{
    beam_map_updater, grid_backed_map, sweep, BeamUpdater, FreeGuard, Method, UpdateStats,
};
use crate::mapping::grid::{GridGeometry, OccupancyGrid};
use crate::mapping::raster::{fast_max, fast_min};
use crate::mapping::sensor_model::{MurphyModel, SonarModelKind, SonarObservation};

/// Configuration of [`BayesUpdater`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BayesConfig {
    /// The model for beam readings (real sonar).
    pub model: MurphyModel,
    /// The model for ray readings (simulators that trace one ray per transducer).
    pub ray_model: MurphyModel,
    /// Cell probabilities are kept in `[min_probability, max_probability]`. The thesis notes
    /// that plain Bayes cells reaching 0 or 1 can never change again; clamping keeps every cell
    /// revisable (a cell at 0.98 needs a few contrary readings, not infinitely many).
    pub min_probability: f32,
    /// Upper clamp of cell probabilities (see `min_probability`).
    pub max_probability: f32,
    /// Murphy's region-I P(occupied) falls below 0.5 far out and at the beam edge, and region
    /// II's P(empty) likewise, so taken literally a long reading votes "empty" at its own echo
    /// and "occupied" in the free space before it. With this set, region I never argues below
    /// 0.5 and region II never above, i.e. weak evidence is neutral rather than contrary.
    pub neutral_floor: bool,
    /// Free evidence on cells already held occupied, beam readings.
    pub guard: FreeGuard,
    /// The same for ray readings.
    pub ray_guard: FreeGuard,
}

impl Default for BayesConfig {
    /// [`MurphyModel::standard`] with MaxOccupied 0.7, cells clamped to [0.02, 0.98],
    /// neutral floor on.
    ///
    /// Why MaxOccupied 0.7 rather than the thesis's 0.98: a sonar echo comes from somewhere on
    /// a 30-degree arc, yet eq. 3.1 gives every arc cell near the axis P(occ) of about 0.9, a
    /// log-odds of +2.3 per reading, far more than the free-space evidence that has to clear
    /// the arc cells that are not the obstacle. MaxOccupied is the model's own knob for "how
    /// much to trust one reading". In the synthetic room test (`end_to_end_tests.rs`)
    /// precision goes from 0.67 at 0.98 to 0.96 at 0.7 with unchanged recall (0.97).
    /// [`BayesConfig::thesis`] keeps 0.98.
    fn default() -> Self {
        let model = MurphyModel {
            max_occupied: 0.7,
            ..MurphyModel::standard()
        };
        Self {
            model,
            ray_model: model.as_ray(),
            min_probability: 0.02,
            max_probability: 0.98,
            neutral_floor: true,
            guard: FreeGuard {
                above: 0.8,
                factor: 0.1,
            },
            ray_guard: FreeGuard::OFF,
        }
    }
}

impl BayesConfig {
    /// The model for readings of `kind`.
    pub fn model_for(&self, kind: SonarModelKind) -> MurphyModel {
        match kind {
            SonarModelKind::Beam => self.model,
            SonarModelKind::Ray => self.ray_model,
        }
    }

    /// The thesis's own parameter set: its fixed regions, the model taken literally.
    pub fn thesis() -> Self {
        Self {
            model: MurphyModel::thesis_regions(),
            ray_model: MurphyModel::thesis_regions().as_ray(),
            neutral_floor: false,
            guard: FreeGuard::OFF,
            ray_guard: FreeGuard::OFF,
            ..Self::default()
        }
    }
}

/// Bayes occupancy grid of `f32` probabilities, prior 0.5.
#[derive(Clone, Debug)]
pub struct BayesUpdater {
    grid: OccupancyGrid<f32>,
    config: BayesConfig,
    lo: f32,
    hi: f32,
    stats: UpdateStats,
}

/// Eq. 3.13 for one cell: prior `p` = P(H | s_n-1), sensor `s` = P(s_n | H), with
/// P(s_n | not H) = 1 - s.
#[inline(always)]
pub(super) fn bayes_update(p: f32, s: f32) -> f32 {
    let num = s * p;
    num / (num + (1.0 - s) * (1.0 - p))
}

impl BayesUpdater {
    /// An empty grid (every cell 0.5). The ray model's half-width is widened to at least half a
    /// cell, and the probability clamp is kept strictly inside (0, 1) so the update never
    /// divides by zero.
    pub fn new(geometry: GridGeometry, config: BayesConfig) -> Self {
        let mut config = config;
        config.ray_model.ray_half_width_mm = config
            .ray_model
            .ray_half_width_mm
            .max(0.5 * geometry.resolution_mm());
        // Keep the clamp inside (0, 1) so the update's denominator never vanishes.
        let a = config.min_probability.clamp(1e-6, 1.0 - 1e-6);
        let b = config.max_probability.clamp(1e-6, 1.0 - 1e-6);
        Self {
            grid: OccupancyGrid::new(geometry, 0.5),
            config,
            lo: a.min(b),
            hi: a.max(b),
            stats: UpdateStats::default(),
        }
    }

    /// The grid of occupancy probabilities.
    pub fn grid(&self) -> &OccupancyGrid<f32> {
        &self.grid
    }

    /// The configuration in use, as adjusted by [`BayesUpdater::new`].
    pub fn config(&self) -> &BayesConfig {
        &self.config
    }

    fn occupancy_of(&self, p: f32) -> f32 {
        p
    }
}

impl BeamUpdater for BayesUpdater {
    fn integrate(&mut self, obs: &SonarObservation) {
        let model = self.config.model_for(obs.kind);
        let Some(plan) = model.plan(obs) else {
            self.stats.count(false);
            return;
        };
        self.stats.count(true);
        let (occ_floor, free_ceiling) = if self.config.neutral_floor {
            (0.5, 0.5)
        } else {
            (0.0, 1.0)
        };
        let guard = match obs.kind {
            SonarModelKind::Beam => self.config.guard,
            SonarModelKind::Ray => self.config.ray_guard,
        };
        let k = BayesKernel {
            guard_above: guard.above,
            guard_factor: guard.factor,
            murphy: MurphyKernel::new(&model, &plan, self.grid.geometry().resolution_mm()),
            max_occ: model.max_occupied as f32,
            occ_floor,
            free_ceiling,
            lo: self.lo,
            hi: self.hi,
        };
        if k.murphy.narrow {
            sweep(&mut self.grid, &plan.sector, |cells, dx0, dy, active| {
                bayes_row::<true>(cells, dx0, dy, active, k)
            });
        } else {
            sweep(&mut self.grid, &plan.sector, |cells, dx0, dy, active| {
                bayes_row::<false>(cells, dx0, dy, active, k)
            });
        }
    }
}

/// Constants of one reading for [`bayes_row`].
#[derive(Clone, Copy, Debug)]
struct BayesKernel {
    guard_above: f32,
    guard_factor: f32,
    murphy: MurphyKernel,
    max_occ: f32,
    occ_floor: f32,
    free_ceiling: f32,
    lo: f32,
    hi: f32,
}

/// One row slice of a reading (see [`sweep`] for the shape that vectorises).
#[inline(always)]
fn bayes_row<const NARROW: bool>(
    cells: &mut [f32],
    dx0: f32,
    dy: f32,
    (a, b): (i32, i32),
    k: BayesKernel,
) {
    let (f0, l0) = k.murphy.start(dx0, dy);
    for (c, i) in cells.iter_mut().zip(0i32..) {
        let (region1, strength) = k.murphy.cell::<NARROW>(f0, l0, i);
        let s = if region1 {
            fast_max(strength * k.max_occ, k.occ_floor)
        } else {
            let free = fast_min(1.0 - strength, k.free_ceiling);
            // A guarded cell takes the evidence's distance from 0.5 scaled down.
            if *c > k.guard_above {
                0.5 + (free - 0.5) * k.guard_factor
            } else {
                free
            }
        };
        let new = fast_min(fast_max(bayes_update(*c, s), k.lo), k.hi);
        *c = if (i >= a) & (i < b) { new } else { *c };
    }
}

grid_backed_map!(BayesUpdater);
beam_map_updater!(BayesUpdater, Method::Bayes);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::sensor_model::Evidence;
    use crate::mapping::update::{MapUpdater, OccupancyMap};
    use crate::mapping::CellIndex;
    use nalgebra::{Isometry2, Point2, Vector2};

    fn obs(range: f64) -> SonarObservation {
        SonarObservation::new(Isometry2::new(Vector2::new(30.0, 20.0), 0.4), range, 5000.0)
    }

    #[test]
    fn one_reading_sets_cells_to_the_model_probability() {
        // From the 0.5 prior, eq. 3.13 returns the sensor probability itself, so one reading
        // checks the kernel (fast atan, f32) against the exact model.
        let config = BayesConfig {
            neutral_floor: false,
            min_probability: 1e-6,
            max_probability: 1.0,
            ..Default::default()
        };
        let mut u = BayesUpdater::new(GridGeometry::default(), config);
        let o = obs(1500.0);
        u.integrate(&o);
        let mut n = 0;
        for (c, p) in u.known_occupancy() {
            let centre = u.geometry().cell_center(c);
            let expected = match config.model.evidence(&o, centre) {
                Evidence::Occupied(p) => p,
                Evidence::Empty(e) => 1.0 - e,
                Evidence::Nothing => panic!("cell {c:?} outside the model was updated"),
            };
            assert!(
                (f64::from(p) - expected).abs() < 1e-4,
                "{c:?}: {p} vs {expected}"
            );
            n += 1;
        }
        assert!(n > 200, "only {n} cells");
        assert_eq!(
            u.stats(),
            UpdateStats {
                integrated: 1,
                ignored: 0
            }
        );
    }

    #[test]
    fn wide_beams_take_the_general_arctangent_and_agree_too() {
        let mut config = BayesConfig {
            neutral_floor: false,
            min_probability: 1e-6,
            max_probability: 1.0,
            ..Default::default()
        };
        config.model.half_beam_rad = 35f64.to_radians();
        let mut u = BayesUpdater::new(GridGeometry::default(), config);
        let o = obs(2500.0);
        u.integrate(&o);
        let mut n = 0;
        for (c, p) in u.known_occupancy() {
            let expected = match config.model.evidence(&o, u.geometry().cell_center(c)) {
                Evidence::Occupied(p) => p,
                Evidence::Empty(e) => 1.0 - e,
                Evidence::Nothing => panic!("cell {c:?} outside the model was updated"),
            };
            assert!(
                (f64::from(p) - expected).abs() < 1e-4,
                "{c:?}: {p} vs {expected}"
            );
            n += 1;
        }
        assert!(n > 1400, "only {n} cells"); // 0.61 rad * 2550^2 mm^2 = 1590 cells
    }

    #[test]
    fn update_rule_is_eq_3_13() {
        assert!((bayes_update(0.5, 0.1) - 0.1).abs() < 1e-7); // the thesis's "one wrong reading"
        assert!((bayes_update(0.6, 0.7) - 0.42 / (0.42 + 0.12)).abs() < 1e-6);
        assert_eq!(bayes_update(0.3, 0.5), 0.3);
    }

    #[test]
    fn cells_are_clamped_and_stay_revisable() {
        let unguarded = BayesConfig {
            guard: FreeGuard::OFF,
            ..BayesConfig::default()
        };
        let mut u = BayesUpdater::new(GridGeometry::default(), unguarded);
        let o = obs(800.0);
        let hit = u.geometry().world_to_cell(o.axis_point()).unwrap();
        let near = u
            .geometry()
            .world_to_cell(o.sensor_pose_world * Point2::new(300.0, 0.0))
            .unwrap();
        for _ in 0..200 {
            u.integrate(&o);
        }
        assert_eq!(u.occupancy(hit), Some(0.98));
        assert_eq!(u.occupancy(near), Some(0.02));
        // A few contrary readings (the obstacle moved away) bring the cell back below 0.5.
        let far = obs(3000.0);
        for _ in 0..3 {
            u.integrate(&far);
        }
        assert!(u.occupancy(hit).unwrap() < 0.5);
    }

    #[test]
    fn a_guarded_wall_gives_way_ten_times_slower() {
        // The same as above with the default guard: three contrary readings leave the
        // cell occupied, thirty clear it.
        let mut u = BayesUpdater::new(GridGeometry::default(), BayesConfig::default());
        let o = obs(800.0);
        let hit = u.geometry().world_to_cell(o.axis_point()).unwrap();
        for _ in 0..200 {
            u.integrate(&o);
        }
        let far = obs(3000.0);
        for _ in 0..3 {
            u.integrate(&far);
        }
        assert!(u.occupancy(hit).unwrap() > 0.8, "{:?}", u.occupancy(hit));
        for _ in 0..30 {
            u.integrate(&far);
        }
        assert!(u.occupancy(hit).unwrap() < 0.5, "{:?}", u.occupancy(hit));
        // Ray readings are not guarded by default.
        let mut u = BayesUpdater::new(GridGeometry::default(), BayesConfig::default());
        let ray = |r| obs(r).with_kind(SonarModelKind::Ray);
        for _ in 0..200 {
            u.integrate(&ray(800.0));
        }
        for _ in 0..3 {
            u.integrate(&ray(3000.0));
        }
        assert!(u.occupancy(hit).unwrap() < 0.5);
    }

    #[test]
    fn repeated_evidence_is_monotone() {
        let mut u = BayesUpdater::new(GridGeometry::default(), BayesConfig::default());
        let o = obs(1200.0);
        let hit = u.geometry().world_to_cell(o.axis_point()).unwrap();
        let mut last = 0.5;
        for _ in 0..5 {
            u.integrate(&o);
            let p = u.occupancy(hit).unwrap();
            assert!(p > last || p == 0.98);
            last = p;
        }
        assert_eq!(u.occupancy(CellIndex::new(10_000, 0)), None);
    }

    #[test]
    fn invalid_readings_are_counted_not_integrated() {
        let mut u = BayesUpdater::new(GridGeometry::default(), BayesConfig::default());
        u.integrate(&obs(f64::NAN));
        u.integrate(&obs(-3.0));
        assert_eq!(u.stats().ignored, 2);
        assert_eq!(u.known_bounds(), None);
    }
}
