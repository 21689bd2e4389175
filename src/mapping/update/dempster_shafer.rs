//! Dempster-Shafer evidence grid (thesis 3.2.2) with the thesis's sonar model.
//!
//! Each cell holds masses on {occupied}, {empty} and the whole frame {occupied, empty}
//! ("unknown", the remainder). Region I of a reading gives m(occ) = eq. 3.1 and the rest to
//! unknown; region II gives m(empty) = eq. 3.4 and the rest to unknown. Readings combine by
//! Dempster's rule, normalising by 1 - conflict.

use serde::Serialize;

use super::murphy_kernel::MurphyKernel;
use super::{
    beam_map_updater, grid_backed_map, sweep, BeamUpdater, FreeGuard, Method, UpdateStats,
};
use crate::mapping::grid::{GridGeometry, OccupancyGrid};
use crate::mapping::raster::fast_min;
use crate::mapping::sensor_model::{MurphyModel, SonarModelKind, SonarObservation};

/// Belief masses of one cell; m(unknown) = 1 - occupied - empty.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Masses {
    /// m({occupied}), 0..=1.
    pub occupied: f32,
    /// m({empty}), 0..=1.
    pub empty: f32,
}

/// The result of Dempster's rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Combination {
    /// Normalised masses.
    pub masses: Masses,
    /// Mass the two sources put on contradictory hypotheses (occupied vs empty), removed by
    /// the normalisation.
    pub conflict: f32,
}

/// Normalisations by less than this are refused (total conflict: Dempster's rule undefined).
const MIN_AGREEMENT: f32 = 1e-6;

impl Masses {
    /// All mass on "unknown": the prior of every cell.
    pub const UNKNOWN: Masses = Masses {
        occupied: 0.0,
        empty: 0.0,
    };

    /// Masses as given (not checked; the two should sum to at most 1).
    pub fn new(occupied: f32, empty: f32) -> Self {
        Self { occupied, empty }
    }

    /// m({occupied, empty}): the mass committed to neither.
    pub fn unknown(&self) -> f32 {
        1.0 - self.occupied - self.empty
    }

    /// Dempster's rule: m(A) = sum over B n C = A of m1(B) m2(C), divided by 1 - K where K =
    /// m1(occ) m2(empty) + m1(empty) m2(occ). `None` when the sources contradict each other
    /// completely (K = 1).
    pub fn combine(self, other: Masses) -> Option<Combination> {
        combine_raw(self, other).map(|(masses, conflict)| Combination { masses, conflict })
    }

    /// Pignistic probability of "occupied": m(occ) + m(unknown)/2, so an untouched cell reads
    /// 0.5 like the other methods' priors.
    pub fn occupancy(&self) -> f32 {
        self.occupancy_unclamped().clamp(0.0, 1.0)
    }

    /// [`occupancy`](Self::occupancy) without the clamp (for the kernels: it vectorises).
    #[inline(always)]
    pub(crate) fn occupancy_unclamped(&self) -> f32 {
        0.5 + 0.5 * (self.occupied - self.empty)
    }
}

#[inline(always)]
fn combine_raw(a: Masses, b: Masses) -> Option<(Masses, f32)> {
    let (au, bu) = (a.unknown(), b.unknown());
    let conflict = a.occupied * b.empty + a.empty * b.occupied;
    let agreement = 1.0 - conflict;
    if agreement < MIN_AGREEMENT {
        return None;
    }
    let occupied = a.occupied * (b.occupied + bu) + au * b.occupied;
    let empty = a.empty * (b.empty + bu) + au * b.empty;
    let inv = 1.0 / agreement;
    Some((
        Masses {
            occupied: occupied * inv,
            empty: empty * inv,
        },
        conflict,
    ))
}

/// Largest mass one reading may put on a single hypothesis. Eq. 3.4 reaches 1 at the
/// transducer itself; capping it keeps every reading short of certainty, so Dempster's
/// normalisation 1 - K stays >= 1e-3 and the kernel needs no total-conflict branch.
const MAX_READING_MASS: f32 = 0.999;

/// Dempster's rule ([`combine_raw`]) for a sonar reading, which puts mass on at most one of
/// occupied / empty: with K = o be + e bo,
/// o' = (o (1 - be) + u bo) / (1 - K) and e' = (e (1 - bo) + u be) / (1 - K). Written so that
/// it vectorises: no branches, and the reading's zero mass costs nothing.
#[inline(always)]
fn combine_sonar(cell: Masses, bo: f32, be: f32) -> Masses {
    let (o, e) = (cell.occupied, cell.empty);
    let u = 1.0 - o - e;
    let inv = 1.0 / (1.0 - (o * be + e * bo));
    Masses {
        occupied: flush_tiny((o - o * be + u * bo) * inv),
        empty: flush_tiny((e - e * bo + u * be) * inv),
    }
}

/// Masses below this are set to zero.
const TINY_MASS: f32 = 1e-12;

/// A cell seen many times has its contrary mass shrink geometrically towards zero; once it
/// reaches subnormal floats every operation on it costs ~100 cycles (this made the benchmark
/// four times slower). Far below anything meaningful next to 1, so flushing is harmless.
#[inline(always)]
fn flush_tiny(m: f32) -> f32 {
    if m < TINY_MASS {
        0.0
    } else {
        m
    }
}

/// Configuration of [`DempsterShaferUpdater`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DempsterShaferConfig {
    /// The model for beam readings (real sonar).
    pub model: MurphyModel,
    /// The model for ray readings (simulators that trace one ray per transducer).
    pub ray_model: MurphyModel,
    /// Free evidence on cells already held occupied (pignistic occupancy), beam readings.
    pub guard: FreeGuard,
    /// The same for ray readings.
    pub ray_guard: FreeGuard,
}

impl Default for DempsterShaferConfig {
    /// [`MurphyModel::standard`] with MaxOccupied 0.3 for beams, the standard model (0.98)
    /// for rays.
    ///
    /// Why 0.3: Dempster's rule lets a cell's occupied mass grow with every echo and the
    /// pignistic occupancy passes the map's 0.65 threshold after one strong echo, so at the
    /// thesis's 0.98 every cell on every arc stayed occupied (precision 0.50-0.66 on the
    /// bundled worlds with the textbook sonar, 0.39-0.55 with the realistic one); at 0.3 a
    /// cell needs several agreeing echoes (0.79-0.99 textbook, 0.80-0.90 realistic, recall
    /// 0.75-1.0; `examples/map_tuning.rs`). A ray's echo is a point, so rays keep 0.98.
    fn default() -> Self {
        Self {
            model: MurphyModel {
                max_occupied: 0.3,
                ..MurphyModel::standard()
            },
            ray_model: MurphyModel::standard().as_ray(),
            guard: FreeGuard {
                above: 0.9,
                factor: 0.1,
            },
            ray_guard: FreeGuard::OFF,
        }
    }
}

impl DempsterShaferConfig {
    /// The model for readings of `kind`.
    pub fn model_for(&self, kind: SonarModelKind) -> MurphyModel {
        match kind {
            SonarModelKind::Beam => self.model,
            SonarModelKind::Ray => self.ray_model,
        }
    }
}

/// Dempster-Shafer occupancy grid; see the module doc. Reading masses are capped at
/// 0.999 (see `MAX_READING_MASS`), so a reading never contradicts a cell totally.
#[derive(Clone, Debug)]
pub struct DempsterShaferUpdater {
    grid: OccupancyGrid<Masses>,
    config: DempsterShaferConfig,
    stats: UpdateStats,
}

impl DempsterShaferUpdater {
    /// An empty grid (every cell all unknown). The ray model's half-width is widened to at least
    /// half a cell.
    pub fn new(geometry: GridGeometry, config: DempsterShaferConfig) -> Self {
        let mut config = config;
        config.ray_model.ray_half_width_mm = config
            .ray_model
            .ray_half_width_mm
            .max(0.5 * geometry.resolution_mm());
        Self {
            grid: OccupancyGrid::new(geometry, Masses::UNKNOWN),
            config,
            stats: UpdateStats::default(),
        }
    }

    /// The grid of belief masses.
    pub fn grid(&self) -> &OccupancyGrid<Masses> {
        &self.grid
    }

    /// The configuration in use, as adjusted by [`DempsterShaferUpdater::new`].
    pub fn config(&self) -> &DempsterShaferConfig {
        &self.config
    }

    fn occupancy_of(&self, m: Masses) -> f32 {
        m.occupancy()
    }
}

impl BeamUpdater for DempsterShaferUpdater {
    fn integrate(&mut self, obs: &SonarObservation) {
        let model = self.config.model_for(obs.kind);
        let Some(plan) = model.plan(obs) else {
            self.stats.count(false);
            return;
        };
        self.stats.count(true);
        let guard = match obs.kind {
            SonarModelKind::Beam => self.config.guard,
            SonarModelKind::Ray => self.config.ray_guard,
        };
        let k = DsKernel {
            guard_above: guard.above,
            guard_factor: guard.factor,
            murphy: MurphyKernel::new(&model, &plan, self.grid.geometry().resolution_mm()),
            max_occ: model.max_occupied as f32,
        };
        if k.murphy.narrow {
            sweep(&mut self.grid, &plan.sector, |c, dx0, dy, active| {
                ds_row::<true>(c, dx0, dy, active, k)
            });
        } else {
            sweep(&mut self.grid, &plan.sector, |c, dx0, dy, active| {
                ds_row::<false>(c, dx0, dy, active, k)
            });
        }
    }
}

/// Constants of one reading for [`ds_row`].
#[derive(Clone, Copy, Debug)]
struct DsKernel {
    guard_above: f32,
    guard_factor: f32,
    murphy: MurphyKernel,
    max_occ: f32,
}

/// One row slice of a reading (see [`sweep`](super::sweep) for the shape that vectorises).
#[inline(always)]
fn ds_row<const NARROW: bool>(
    cells: &mut [Masses],
    dx0: f32,
    dy: f32,
    (a, b): (i32, i32),
    k: DsKernel,
) {
    let (f0, l0) = k.murphy.start(dx0, dy);
    for (c, i) in cells.iter_mut().zip(0i32..) {
        let (region1, strength) = k.murphy.cell::<NARROW>(f0, l0, i);
        // Region I supports "occupied", region II "empty"; the rule is the same either way.
        // Region I puts mass on "occupied", region II on "empty".
        let m = fast_min(
            if region1 {
                strength * k.max_occ
            } else {
                strength
            },
            MAX_READING_MASS,
        );
        let bo = if region1 { m } else { 0.0 };
        let guarded = c.occupancy_unclamped() > k.guard_above;
        let be = if region1 {
            0.0
        } else if guarded {
            m * k.guard_factor
        } else {
            m
        };
        let new = combine_sonar(*c, bo, be);
        *c = if (i >= a) & (i < b) { new } else { *c };
    }
}

grid_backed_map!(DempsterShaferUpdater);
beam_map_updater!(DempsterShaferUpdater, Method::DempsterShafer);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::update::OccupancyMap;
    use nalgebra::{Isometry2, Vector2};

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn thesis_worked_example_agreeing_readings() {
        // Thesis 3.2.2.2: Bel1 = {occ .4, unk .6}, Bel2 = {occ .6, unk .4} -> occ .76, unk .24.
        let c = Masses::new(0.4, 0.0)
            .combine(Masses::new(0.6, 0.0))
            .unwrap();
        assert!(close(c.conflict, 0.0, 1e-7));
        assert!(close(c.masses.occupied, 0.76, 1e-6));
        assert!(close(c.masses.empty, 0.0, 1e-7));
        assert!(close(c.masses.unknown(), 0.24, 1e-6));
    }

    #[test]
    fn thesis_worked_example_conflicting_readings() {
        // Bel1 = {occ .4, unk .6}, Bel2 = {empty .6, unk .4}: conflict .24, then occ .16/.76,
        // empty .36/.76, unknown .24/.76 (the thesis rounds to .21, .47, .32).
        let c = Masses::new(0.4, 0.0)
            .combine(Masses::new(0.0, 0.6))
            .unwrap();
        assert!(close(c.conflict, 0.24, 1e-6));
        assert!(close(c.masses.occupied, 0.2105, 1e-4));
        assert!(close(c.masses.empty, 0.4737, 1e-4));
        assert!(close(c.masses.unknown(), 0.3158, 1e-4));
        assert!(close(c.masses.occupied, 0.21, 0.005));
        assert!(close(c.masses.empty, 0.47, 0.005));
        assert!(close(c.masses.unknown(), 0.32, 0.005));
    }

    #[test]
    fn kernel_rule_equals_the_general_rule() {
        for (o, e) in [(0.0, 0.0), (0.3, 0.2), (0.9, 0.05), (0.01, 0.97)] {
            for m in [0.0, 0.2, 0.6, 0.98] {
                let cell = Masses::new(o, e);
                for (bo, be) in [(m, 0.0), (0.0, m)] {
                    let general = cell.combine(Masses::new(bo, be)).unwrap().masses;
                    let kernel = combine_sonar(cell, bo, be);
                    assert!((general.occupied - kernel.occupied).abs() < 1e-6);
                    assert!((general.empty - kernel.empty).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn combination_is_commutative_and_unknown_is_neutral() {
        let a = Masses::new(0.3, 0.2);
        let b = Masses::new(0.1, 0.5);
        let ab = a.combine(b).unwrap();
        let ba = b.combine(a).unwrap();
        assert!(close(ab.masses.occupied, ba.masses.occupied, 1e-7));
        assert!(close(ab.masses.empty, ba.masses.empty, 1e-7));
        assert_eq!(a.combine(Masses::UNKNOWN).unwrap().masses, a);
        assert!(Masses::new(1.0, 0.0)
            .combine(Masses::new(0.0, 1.0))
            .is_none());
        assert_eq!(Masses::UNKNOWN.occupancy(), 0.5);
    }

    #[test]
    fn one_reading_puts_the_model_masses_on_unknown_cells() {
        // Unknown is neutral in Dempster's rule, so after one reading every cell holds the
        // reading's own masses: the kernel checked against the exact model.
        let mut u =
            DempsterShaferUpdater::new(GridGeometry::default(), DempsterShaferConfig::default());
        let o = SonarObservation::new(
            Isometry2::new(Vector2::new(-300.0, 80.0), -0.7),
            1800.0,
            5000.0,
        );
        u.integrate(&o);
        let model = u.config().model;
        let mut n = 0;
        for (c, m) in u.grid().known_cells() {
            let (eo, ee) = match model.evidence(&o, u.geometry().cell_center(c)) {
                crate::mapping::sensor_model::Evidence::Occupied(p) => (p.min(0.999), 0.0),
                crate::mapping::sensor_model::Evidence::Empty(p) => (0.0, p.min(0.999)),
                crate::mapping::sensor_model::Evidence::Nothing => panic!("{c:?} updated"),
            };
            assert!((f64::from(m.occupied) - eo).abs() < 1e-4, "{c:?}: {m:?}");
            assert!((f64::from(m.empty) - ee).abs() < 1e-4, "{c:?}: {m:?}");
            n += 1;
        }
        assert!(n > 300, "{n}");
    }

    #[test]
    fn readings_accumulate_occupied_and_empty_mass() {
        // The thesis's model (MaxOccupied 0.98), as the worked examples use it.
        let thesis = DempsterShaferConfig {
            model: MurphyModel::standard(),
            ..DempsterShaferConfig::default()
        };
        let mut u = DempsterShaferUpdater::new(GridGeometry::default(), thesis);
        let o = SonarObservation::new(Isometry2::new(Vector2::new(0.0, 0.0), 1.0), 1000.0, 5000.0);
        let g = *u.grid().geometry();
        let hit = g.world_to_cell(o.axis_point()).unwrap();
        let near = g
            .world_to_cell(o.sensor_pose_world * nalgebra::Point2::new(400.0, 0.0))
            .unwrap();
        u.integrate(&o);
        let m1 = *u.grid().get(hit).unwrap();
        u.integrate(&o);
        let m2 = *u.grid().get(hit).unwrap();
        assert!(m1.occupied > 0.5 && m2.occupied > m1.occupied && m2.empty == 0.0);
        let e = *u.grid().get(near).unwrap();
        assert!(e.empty > 0.8 && e.occupied == 0.0);
        assert!(u.occupancy(hit).unwrap() > 0.65 && u.occupancy(near).unwrap() < 0.196);
    }
}
