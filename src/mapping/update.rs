//! Map update rules behind one interface.
//!
//! [`OccupancyMap`] is the read side every method shares (outputs and scoring need nothing
//! else); [`MapUpdater`] adds "integrate one sonar sweep", which every method implements;
//! [`BeamUpdater`] adds "integrate one reading" for the methods that treat beams independently
//! (all but the thesis's two-sonar fusion, which needs sonars 7 and 8 of the same sweep).
//! [`new_updater`] builds any method by [`Method`], so the rest of the program can run whichever
//! the user picks. Every rule is deterministic: same readings in, same map out.

mod bayes;
mod dempster_shafer;
mod himm;
mod log_odds;
mod murphy_kernel;

use std::fmt;
use std::str::FromStr;

use nalgebra::Isometry2;
use serde::{Deserialize, Serialize};

pub use bayes::{BayesConfig, BayesUpdater};
pub use dempster_shafer::{Combination, DempsterShaferConfig, DempsterShaferUpdater, Masses};
pub use himm::{HimmConfig, HimmUpdater};
pub use log_odds::{LogOddsConfig, LogOddsUpdater};

use super::grid::{CellIndex, CellRect, GridGeometry, OccupancyGrid};
use super::raster::Sector;
use super::sensor_model::SonarObservation;
use super::thesis::{ThesisConfig, ThesisUpdater};

/// How much free-space evidence a cell that is already held occupied takes: with `factor`
/// 0.1, ten contrary readings count as one. A beam passes a surface it meets at a glancing
/// angle without an echo (specular reflection), or comes back late by a mirrored path
/// (multipath), so one echo's free cone crossing a wall that many earlier echoes marked says
/// little about that wall; without this, such readings carve walls away (log-odds recall
/// 0.68-0.74 in the bundled worlds with the realistic sonar's multipath, 0.90-0.93 with it).
/// A cell that really became free (a door opened) still clears, only more slowly.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeGuard {
    /// Occupancy (probability) above which a cell is guarded; 1 or more turns the guard off.
    pub above: f32,
    /// Weight of free evidence on a guarded cell.
    pub factor: f32,
}

impl FreeGuard {
    /// No guard.
    pub const OFF: FreeGuard = FreeGuard {
        above: 1.0,
        factor: 1.0,
    };
}

/// A cell after thresholding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum CellState {
    /// Occupancy below [`Thresholds::free_below`].
    Free,
    /// Occupancy above [`Thresholds::occupied_above`].
    Occupied,
    /// In between, or never observed.
    Unknown,
}

/// Probability thresholds for [`CellState`]. The defaults are ROS map_server's
/// (`occupied_thresh` 0.65, `free_thresh` 0.196), so a classified map and a written PGM agree.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Occupancy strictly above this is [`CellState::Occupied`].
    pub occupied_above: f32,
    /// Occupancy strictly below this is [`CellState::Free`].
    pub free_below: f32,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            occupied_above: 0.65,
            free_below: 0.196,
        }
    }
}

impl Thresholds {
    /// The state of a cell with occupancy `p` (`None` = no information).
    pub fn classify(&self, p: Option<f32>) -> CellState {
        match p {
            Some(p) if p > self.occupied_above => CellState::Occupied,
            Some(p) if p < self.free_below => CellState::Free,
            _ => CellState::Unknown,
        }
    }
}

/// The read side of a map.
pub trait OccupancyMap {
    /// Cell size and origin: how cells map to world millimetres.
    fn geometry(&self) -> GridGeometry;

    /// Probability in [0, 1] that `cell` is occupied, or `None` if nothing is known about it.
    fn occupancy(&self, cell: CellIndex) -> Option<f32>;

    /// The smallest rectangle holding every known cell.
    fn known_bounds(&self) -> Option<CellRect>;

    /// Every known cell with its occupancy, in a deterministic order.
    fn known_occupancy(&self) -> Box<dyn Iterator<Item = (CellIndex, f32)> + '_>;

    /// The state of `cell` under `thresholds` (unknown if nothing is known about it).
    fn classify(&self, cell: CellIndex, thresholds: &Thresholds) -> CellState {
        thresholds.classify(self.occupancy(cell))
    }
}

/// Counters kept by every updater.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct UpdateStats {
    /// Readings that updated the map.
    pub integrated: u64,
    /// Readings that said nothing: invalid (non-finite, negative), or outside what the model
    /// uses (e.g. no-echo readings with [`NoEcho::Ignore`](super::NoEcho::Ignore)).
    pub ignored: u64,
}

impl UpdateStats {
    pub(crate) fn count(&mut self, used: bool) {
        if used {
            self.integrated += 1;
        } else {
            self.ignored += 1;
        }
    }
}

/// One reading of a sweep, with the index of the sonar that took it (0..16 on a P3-DX).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanReading {
    /// Sonar number, 0..16 on a P3-DX (0-7 front ring, 8-15 rear).
    pub sonar: usize,
    /// The reading placed in the world.
    pub obs: SonarObservation,
}

/// The readings of one robot cycle.
#[derive(Clone, Copy, Debug)]
pub struct SonarScan<'a> {
    /// Robot centre and heading, world frame.
    pub robot_pose: Isometry2<f64>,
    /// Calibrated compass heading in degrees, if valid (only the thesis log uses it).
    pub compass_deg: Option<f64>,
    /// The sonar readings of this cycle, any order.
    pub readings: &'a [ScanReading],
}

/// A mapping method.
pub trait MapUpdater: OccupancyMap {
    /// Which method this is.
    fn method(&self) -> Method;

    /// Fold one sweep into the map.
    fn integrate_scan(&mut self, scan: &SonarScan<'_>);

    /// Readings integrated and ignored so far.
    fn stats(&self) -> UpdateStats;
}

/// A method that folds each reading in independently of the others.
pub trait BeamUpdater: MapUpdater {
    /// Fold one reading into the map; readings that say nothing only count as ignored.
    fn integrate(&mut self, obs: &SonarObservation);
}

/// The mapping methods, by the names the CLI uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Recursive Bayes update (thesis eq. 3.13) with the thesis's sonar model.
    Bayes,
    /// Dempster-Shafer evidence grid (thesis 3.2.2).
    DempsterShafer,
    /// Histogramic in-motion mapping (Borenstein & Koren; thesis 3.2.3).
    Himm,
    /// Log-odds grid with Thrun's inverse sensor model.
    LogOdds,
    /// The thesis program's own two-sonar fusion (thesis 4.8).
    Thesis,
}

impl Method {
    /// Every method, in CLI-name order.
    pub const ALL: [Method; 5] = [
        Method::Bayes,
        Method::DempsterShafer,
        Method::Himm,
        Method::LogOdds,
        Method::Thesis,
    ];

    /// The CLI name (`bayes`, `dempster-shafer`, `himm`, `log-odds`, `thesis`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Bayes => "bayes",
            Method::DempsterShafer => "dempster-shafer",
            Method::Himm => "himm",
            Method::LogOdds => "log-odds",
            Method::Thesis => "thesis",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`Method`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown mapping method {0:?} (expected bayes, dempster-shafer, himm, log-odds or thesis)")]
pub struct UnknownMethod(pub String);

impl FromStr for Method {
    type Err = UnknownMethod;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "bayes" => Ok(Method::Bayes),
            "dempster-shafer" | "ds" => Ok(Method::DempsterShafer),
            "himm" => Ok(Method::Himm),
            "log-odds" | "logodds" => Ok(Method::LogOdds),
            "thesis" => Ok(Method::Thesis),
            _ => Err(UnknownMethod(s.to_owned())),
        }
    }
}

/// The configuration of every beam method, for [`new_updater_with`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct UpdaterConfigs {
    /// For [`Method::LogOdds`].
    pub log_odds: LogOddsConfig,
    /// For [`Method::Bayes`].
    pub bayes: BayesConfig,
    /// For [`Method::DempsterShafer`].
    pub dempster_shafer: DempsterShaferConfig,
    /// For [`Method::Himm`].
    pub himm: HimmConfig,
}

/// An updater for `method` with its default configuration.
pub fn new_updater(method: Method, geometry: GridGeometry) -> Box<dyn MapUpdater + Send> {
    new_updater_with(method, geometry, &UpdaterConfigs::default())
}

/// An updater for `method` configured by `c` (the thesis method by its defaults).
pub fn new_updater_with(
    method: Method,
    geometry: GridGeometry,
    c: &UpdaterConfigs,
) -> Box<dyn MapUpdater + Send> {
    match method {
        Method::Bayes => Box::new(BayesUpdater::new(geometry, c.bayes)),
        Method::DempsterShafer => Box::new(DempsterShaferUpdater::new(geometry, c.dempster_shafer)),
        Method::Himm => Box::new(HimmUpdater::new(geometry, c.himm)),
        Method::LogOdds => Box::new(LogOddsUpdater::new(geometry, c.log_odds)),
        Method::Thesis => Box::new(ThesisUpdater::new(geometry, ThesisConfig::default())),
    }
}

/// SIMD width the row slices are padded to on baseline x86-64 (SSE2: four f32).
const LANES: usize = 4;

/// Run `kernel` over every row slice of `sector`. The kernel gets the slice (padded to a
/// multiple of the SIMD width, see [`OccupancyGrid::update_row_padded`]), the x offset of its
/// first cell centre from the apex and the row's y offset (mm, f32 so the per-cell work
/// vectorises), and the range of cells it must update; it must leave the others unchanged.
///
/// Kernels are `#[inline(always)]` functions taking their constants by value and looping over
/// the whole slice with an `i32` lane counter, computing every lane and selecting the old
/// value outside the active range. In that shape LLVM vectorises them; constants read through
/// a reference inside the walk (which may alias the cells as far as it knows), or a `usize`
/// counter (no SSE2 conversion to f32), keep the loop scalar and about three times slower.
///
/// On x86-64 CPUs with AVX2 (detected at run time, so the binary stays portable) the same
/// code is compiled a second time for eight lanes. Rust never fuses multiplies and adds on its
/// own and square root and division are exact in both, so the two agree to f32 rounding; they
/// are not bit-identical only because the wider padding can start a row slice (from whose
/// first cell the offsets are stepped) a few cells earlier. Deterministic either way.
pub(crate) fn sweep<C: Copy + PartialEq>(
    grid: &mut OccupancyGrid<C>,
    sector: &Sector,
    kernel: impl FnMut(&mut [C], f32, f32, (i32, i32)),
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && !portable_only() {
            // SAFETY: the CPU supports AVX2, checked just above.
            #[allow(unsafe_code)]
            unsafe {
                sweep_avx2(grid, sector, kernel)
            };
            return;
        }
    }
    sweep_lanes::<C, LANES>(grid, sector, kernel);
}

#[cfg(test)]
thread_local! {
    /// Tests set this to run the baseline (four-lane) code on an AVX2 machine.
    pub(crate) static PORTABLE_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[cfg(target_arch = "x86_64")]
fn portable_only() -> bool {
    #[cfg(test)]
    return PORTABLE_ONLY.get();
    #[cfg(not(test))]
    false
}

/// [`sweep`] compiled with AVX2 enabled (eight f32 lanes).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(unsafe_code)]
unsafe fn sweep_avx2<C: Copy + PartialEq>(
    grid: &mut OccupancyGrid<C>,
    sector: &Sector,
    kernel: impl FnMut(&mut [C], f32, f32, (i32, i32)),
) {
    sweep_lanes::<C, 8>(grid, sector, kernel);
}

#[inline(always)]
fn sweep_lanes<C: Copy + PartialEq, const L: usize>(
    grid: &mut OccupancyGrid<C>,
    sector: &Sector,
    mut kernel: impl FnMut(&mut [C], f32, f32, (i32, i32)),
) {
    let geom = *grid.geometry();
    for row in sector.rows(&geom) {
        let dy = row.dy as f32;
        grid.update_row_padded(row.y, row.x0, row.x1, L, |x, chunk, active| {
            let active = (active.start as i32, active.end as i32);
            kernel(chunk, (geom.center_x(x) - sector.apex_x) as f32, dy, active);
        });
    }
}

/// Implements [`OccupancyMap`] for an updater with a `grid` field and an `occupancy_of(cell
/// value) -> f32` method.
macro_rules! grid_backed_map {
    ($t:ty) => {
        impl $crate::mapping::update::OccupancyMap for $t {
            fn geometry(&self) -> $crate::mapping::grid::GridGeometry {
                *self.grid.geometry()
            }

            fn occupancy(&self, cell: $crate::mapping::grid::CellIndex) -> Option<f32> {
                self.grid.known(cell).map(|v| self.occupancy_of(v))
            }

            fn known_bounds(&self) -> Option<$crate::mapping::grid::CellRect> {
                self.grid.known_bounds()
            }

            fn known_occupancy(
                &self,
            ) -> Box<dyn Iterator<Item = ($crate::mapping::grid::CellIndex, f32)> + '_> {
                Box::new(
                    self.grid
                        .known_cells()
                        .map(|(c, v)| (c, self.occupancy_of(v))),
                )
            }
        }
    };
}
pub(crate) use grid_backed_map;

/// Implements [`MapUpdater`] for a [`BeamUpdater`] by integrating each reading in turn.
macro_rules! beam_map_updater {
    ($t:ty, $method:expr) => {
        impl $crate::mapping::update::MapUpdater for $t {
            fn method(&self) -> $crate::mapping::update::Method {
                $method
            }

            fn integrate_scan(&mut self, scan: &$crate::mapping::update::SonarScan<'_>) {
                for r in scan.readings {
                    $crate::mapping::update::BeamUpdater::integrate(self, &r.obs);
                }
            }

            fn stats(&self) -> $crate::mapping::update::UpdateStats {
                self.stats
            }
        }
    };
}
pub(crate) use beam_map_updater;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_classify() {
        let t = Thresholds::default();
        assert_eq!(t.classify(None), CellState::Unknown);
        assert_eq!(t.classify(Some(0.9)), CellState::Occupied);
        assert_eq!(t.classify(Some(0.65)), CellState::Unknown);
        assert_eq!(t.classify(Some(0.5)), CellState::Unknown);
        assert_eq!(t.classify(Some(0.1)), CellState::Free);
    }

    /// The AVX2 build of the kernels gives the same maps as the baseline one, to f32 rounding
    /// (on a CPU without AVX2 both runs take the baseline path and this compares it with itself).
    #[test]
    fn avx2_kernels_match_the_baseline() {
        use nalgebra::{Isometry2, Vector2};
        #[cfg(target_arch = "x86_64")]
        let wide = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let wide = false;
        eprintln!("AVX2 path exercised: {wide}");
        // A fixed pseudo-random walk of readings: poses, headings and ranges all over.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let readings: Vec<SonarObservation> = (0..400)
            .map(|_| {
                let pose = Isometry2::new(
                    Vector2::new(next() * 4000.0 - 2000.0, next() * 4000.0 - 2000.0),
                    next() * std::f64::consts::TAU,
                );
                SonarObservation::new(pose, 150.0 + next() * 5000.0, 5000.0)
            })
            .collect();
        for method in [Method::Bayes, Method::DempsterShafer, Method::LogOdds] {
            let run = |portable: bool| {
                PORTABLE_ONLY.set(portable);
                let mut u = new_updater(method, GridGeometry::default());
                let readings: Vec<ScanReading> = readings
                    .iter()
                    .enumerate()
                    .map(|(i, &obs)| ScanReading { sonar: i % 16, obs })
                    .collect();
                let scan = SonarScan {
                    robot_pose: Isometry2::identity(),
                    compass_deg: None,
                    readings: &readings,
                };
                u.integrate_scan(&scan);
                PORTABLE_ONLY.set(false);
                u.known_occupancy()
                    .map(|(c, p)| (c, p.to_bits()))
                    .collect::<Vec<_>>()
            };
            let (baseline, dispatched) = (run(true), run(false));
            assert!(
                baseline.len() > 10_000,
                "{method}: {} cells",
                baseline.len()
            );
            // Same cells, same values up to f32 rounding: a slice's offsets are stepped from
            // its first cell, and the wider padding can start a slice a few cells earlier.
            assert_eq!(
                baseline.len(),
                dispatched.len(),
                "{method}: known cells differ"
            );
            let mut worst = 0.0f32;
            for ((c0, p0), (c1, p1)) in baseline.iter().zip(&dispatched) {
                assert_eq!(c0, c1, "{method}");
                worst = worst.max((f32::from_bits(*p0) - f32::from_bits(*p1)).abs());
            }
            eprintln!(
                "{method}: {} cells, largest difference {worst:e}",
                baseline.len()
            );
            assert!(worst <= 1e-5, "{method}: maps differ by {worst}");
        }
    }

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
            assert_eq!(serde_json::to_string(&m).ok(), Some(format!("\"{m}\"")));
            assert_eq!(new_updater(m, GridGeometry::default()).method(), m);
        }
        assert!("voodoo".parse::<Method>().is_err());
    }
}
