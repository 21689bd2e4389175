//! What one sonar reading says about the cells in its cone.
//!
//! Two inverse sensor models:
//!
//! * [`MurphyModel`], the thesis's model (chapter 3.1, after Murphy's textbook): region I at the
//!   measured range is "probably occupied", region II between the transducer and region I is
//!   "probably empty", region III beyond is unknown, with a strength that falls with distance
//!   and with the angle off the acoustic axis. Feeds the Bayes and Dempster-Shafer updates.
//! * [`LogOddsModel`], Thrun et al.'s inverse range sensor model (Probabilistic Robotics,
//!   table 9.2) widened to a cone: constant `l_occ` in an obstacle band at the range, `l_free`
//!   before it, nothing beyond.
//!
//! Each comes in two footprints, chosen per reading by [`SonarModelKind`]: the *beam* (a
//! cone of +-15 degrees: a real sonar's echo is the nearest surface anywhere in it) and the
//! *ray* (the cells within half a cell of the acoustic axis: what a simulator that traces one
//! ray per transducer, as MobileSim and AMRISim do, measures). A model whose `half_beam_rad` is
//! 0 is a ray model.
//!
//! Distances `d` are from the transducer to the cell centre; `alpha` is the cell's angle off the
//! acoustic axis. Following Murphy, the `(R - r)/R` term uses the *cell's* distance (the thesis
//! text calls `r` "the range the sonar read"; the two agree in region I, and the cell distance
//! is what makes region II more certain close to the transducer).
//!
//! Why one file: the beam and ray inverse sensor models share `SonarObservation` and its sector
//! geometry; each model is a few functions, and the tests are at the end.

use nalgebra::{Isometry2, Point2, Vector2};
use serde::Serialize;

use super::raster::Sector;

/// What kind of sensor took a reading, and so which footprint its evidence has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SonarModelKind {
    /// A real ultrasonic transducer: the echo is the nearest surface anywhere in a cone.
    #[default]
    Beam,
    /// A simulator's single ray along the acoustic axis (MobileSim, AMRISim).
    Ray,
}

impl SonarModelKind {
    /// `beam` or `ray`, as the CLI and reports spell it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Beam => "beam",
            Self::Ray => "ray",
        }
    }
}

/// One sonar reading placed in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SonarObservation {
    /// Transducer position and acoustic-axis heading (the pose's x axis), world frame, mm.
    pub sensor_pose_world: Isometry2<f64>,
    /// Measured range from the transducer, mm.
    pub range_mm: f64,
    /// The range the sensor reports when it hears no echo; readings at or above it are
    /// "no echo" readings.
    pub max_range_mm: f64,
    /// Beam or ray: which of an updater's two models reads it.
    pub kind: SonarModelKind,
}

impl SonarObservation {
    /// A beam reading.
    pub fn new(sensor_pose_world: Isometry2<f64>, range_mm: f64, max_range_mm: f64) -> Self {
        Self {
            sensor_pose_world,
            range_mm,
            max_range_mm,
            kind: SonarModelKind::Beam,
        }
    }

    /// The same reading taken by a sensor of `kind`.
    pub fn with_kind(self, kind: SonarModelKind) -> Self {
        Self { kind, ..self }
    }

    /// A reading of the transducer mounted at `sensor_in_robot` (robot frame) on a robot at
    /// `robot_pose` (world frame).
    pub fn from_robot(
        robot_pose: &Isometry2<f64>,
        sensor_in_robot: &Isometry2<f64>,
        range_mm: f64,
        max_range_mm: f64,
    ) -> Self {
        Self::new(robot_pose * sensor_in_robot, range_mm, max_range_mm)
    }

    /// Finite pose and range, range >= 0, max range > 0. Updaters ignore anything else.
    pub fn is_valid(&self) -> bool {
        let t = self.sensor_pose_world.translation.vector;
        // The rotation's cos/sin pair, not `angle()`: that would be an atan2 per reading.
        let r = self.sensor_pose_world.rotation;
        t.x.is_finite()
            && t.y.is_finite()
            && r.re.is_finite()
            && r.im.is_finite()
            && self.range_mm.is_finite()
            && self.range_mm >= 0.0
            && self.max_range_mm.is_finite()
            && self.max_range_mm > 0.0
    }

    /// Whether the sonar heard an echo (the range is below the sensor's max range).
    pub fn has_echo(&self) -> bool {
        self.range_mm < self.max_range_mm
    }

    /// World position of the transducer.
    pub fn origin(&self) -> Point2<f64> {
        Point2::from(self.sensor_pose_world.translation.vector)
    }

    /// World point on the acoustic axis at the measured range.
    pub fn axis_point(&self) -> Point2<f64> {
        self.sensor_pose_world * Point2::new(self.range_mm, 0.0)
    }

    /// Distance of `p` from the transducer and its angle off the acoustic axis (>= 0).
    pub fn polar_of(&self, p: Point2<f64>) -> (f64, f64) {
        let local: Vector2<f64> = self.sensor_pose_world.inverse_transform_point(&p).coords;
        (local.norm(), local.y.abs().atan2(local.x))
    }

    /// The cone of half angle `half_angle` and radius `radius` along this reading's axis;
    /// with `half_angle` 0, the ray of half-width `half_width` instead.
    pub(crate) fn sector(&self, half_angle: f64, radius: f64, half_width: f64) -> Sector {
        let t = self.sensor_pose_world.translation.vector;
        let r = self.sensor_pose_world.rotation;
        let ray = half_angle <= 0.0;
        Sector {
            apex_x: t.x,
            apex_y: t.y,
            cos: r.cos_angle(),
            sin: r.sin_angle(),
            half_angle: if ray { 0.0 } else { half_angle },
            radius,
            half_width: if ray { half_width } else { 0.0 },
        }
    }

    /// Whether `(d, alpha)` (distance, off-axis angle) lies in the footprint of half angle
    /// `half_angle` (or, at 0, the ray of half-width `half_width`) out to `radius`.
    fn covers(d: f64, alpha: f64, half_angle: f64, half_width: f64, radius: f64) -> bool {
        let inside = if half_angle <= 0.0 {
            alpha <= std::f64::consts::FRAC_PI_2 && d * alpha.sin() <= half_width
        } else {
            alpha <= half_angle
        };
        inside && d <= radius
    }
}

/// Default half-width of a ray footprint: half the default 50 mm cell.
pub const RAY_HALF_WIDTH_MM: f64 = 25.0;

/// What to do with a reading that heard no echo (at/above max range). Sonar misses echoes both
/// when nothing is there and when a wall is hit at a grazing angle (specular reflection), so
/// carving free space all the way to the max range erases real walls; the usual compromise is
/// free space up to a shorter distance and no occupied arc at all.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum NoEcho {
    /// Leave the map alone.
    Ignore,
    /// Mark the cone as free (region II) up to `range_mm` from the transducer.
    FreeUpTo {
        /// Distance from the transducer, mm.
        range_mm: f64,
    },
}

/// How [`MurphyModel`] splits the beam into regions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Regions {
    /// Region I = cells with |d - r| <= `half_thickness_mm`; region II = closer; region III =
    /// farther.
    Band {
        /// Half the thickness of region I, mm, around the measured range.
        half_thickness_mm: f64,
    },
    /// The thesis implementation (section 4.8.1 and appendix 1 `ActionDraw`): "0-200 mm region
    /// II, 200-1500 mm region I, 1500-5000 mm region III". Its code applies these bounds to the
    /// *reading*, not to cells: it only uses ranges with 200 < s < 1500 (as obstacle readings),
    /// treats longer ones as region III (no information) and never uses shorter ones. So here a
    /// reading with `region2_end_mm < r < region1_end_mm` updates region I (|d - r| <=
    /// `half_thickness_mm`, the thesis's point widened to a band) and region II before it;
    /// every other reading, no-echo ones included, updates nothing. (The thesis program never
    /// wrote free space at all; region II is the model of its chapter 3.)
    ThesisFixed {
        /// Shortest reading used, exclusive, mm (the thesis's 200).
        region2_end_mm: f64,
        /// Longest reading used, exclusive, mm (the thesis's 1500).
        region1_end_mm: f64,
        /// Half the thickness of region I around the reading, mm.
        half_thickness_mm: f64,
    },
}

/// A region of the thesis/Murphy sonar model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Region {
    /// At the measured range: probably occupied.
    I,
    /// Between the transducer and region I: probably empty.
    II,
    /// Beyond the reading or outside the beam: unknown, not updated.
    III,
}

/// The model's statement about one cell.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Evidence {
    /// Region I: P(occupied) (eq. 3.1), also the Dempster-Shafer m(occupied).
    Occupied(f64),
    /// Region II: P(empty) (eq. 3.4), also m(empty).
    Empty(f64),
    /// Region III: no statement.
    Nothing,
}

/// The thesis (Murphy) sonar model; see the module doc and [`Regions`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MurphyModel {
    /// R, the range beyond which nothing is trusted (5000 mm, measured in the simulator).
    pub max_range_mm: f64,
    /// beta, half the beam width (15 degrees); 0 for a ray model, whose angle term is then
    /// always 1 (every cell of a ray is on the axis).
    pub half_beam_rad: f64,
    /// Half-width of a ray model's footprint, mm (updaters raise it to half a cell, so a ray
    /// has no gaps); unused by beam models.
    pub ray_half_width_mm: f64,
    /// Scales region-I probabilities so one reading never claims certainty (0.98; the thesis
    /// code itself used 1.0).
    pub max_occupied: f64,
    /// How the beam is split into regions I, II and III.
    pub regions: Regions,
    /// What a reading without an echo does to the map.
    pub no_echo: NoEcho,
}

/// The cells a Murphy reading touches.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MurphyPlan {
    pub sector: Sector,
    /// Cells with d >= this are region I (infinite for a free-only reading).
    pub region1_start_mm: f64,
}

impl MurphyModel {
    /// Region I as a band of +-50 mm around the reading; no-echo readings free up to 2000 mm.
    pub fn standard() -> Self {
        Self::with_band(50.0)
    }

    /// [`standard`](Self::standard) with a region-I band of +-`half_thickness_mm`.
    pub fn with_band(half_thickness_mm: f64) -> Self {
        Self {
            max_range_mm: 5000.0,
            half_beam_rad: 15f64.to_radians(),
            ray_half_width_mm: RAY_HALF_WIDTH_MM,
            max_occupied: 0.98,
            regions: Regions::Band { half_thickness_mm },
            no_echo: NoEcho::FreeUpTo { range_mm: 2000.0 },
        }
    }

    /// The ray counterpart of this model: the same regions and strengths on the acoustic
    /// axis only.
    pub fn as_ray(self) -> Self {
        Self {
            half_beam_rad: 0.0,
            ..self
        }
    }

    /// Whether this is a ray model.
    pub fn is_ray(&self) -> bool {
        self.half_beam_rad <= 0.0
    }

    /// The thesis implementation's fixed bounds (see [`Regions::ThesisFixed`]), R = 5000 mm,
    /// beta = 15 degrees, MaxOccupied = 0.98, no-echo readings ignored (region III).
    pub fn thesis_regions() -> Self {
        Self {
            regions: Regions::ThesisFixed {
                region2_end_mm: 200.0,
                region1_end_mm: 1500.0,
                half_thickness_mm: 50.0,
            },
            no_echo: NoEcho::Ignore,
            ..Self::standard()
        }
    }

    /// ((R - d)/R + (beta - alpha)/beta) / 2, each term clamped to [0, 1]: the common factor
    /// of eqs. 3.1 and 3.4.
    pub fn strength(&self, d_mm: f64, alpha_rad: f64) -> f64 {
        let range_term = ((self.max_range_mm - d_mm) / self.max_range_mm).clamp(0.0, 1.0);
        let angle_term = if self.is_ray() {
            1.0
        } else {
            ((self.half_beam_rad - alpha_rad) / self.half_beam_rad).clamp(0.0, 1.0)
        };
        0.5 * (range_term + angle_term)
    }

    /// Which cells `obs` updates, or `None` if it updates nothing.
    pub(crate) fn plan(&self, obs: &SonarObservation) -> Option<MurphyPlan> {
        if !obs.is_valid() {
            return None;
        }
        let echo = obs.has_echo() && obs.range_mm < self.max_range_mm;
        let r = obs.range_mm;
        let (region1_start_mm, radius) = match self.regions {
            Regions::Band {
                half_thickness_mm: t,
            } if echo => ((r - t).max(0.0), r + t),
            Regions::Band { .. } => match self.no_echo {
                NoEcho::Ignore => return None,
                NoEcho::FreeUpTo { range_mm } => (f64::INFINITY, range_mm.min(self.max_range_mm)),
            },
            Regions::ThesisFixed {
                region2_end_mm,
                region1_end_mm,
                half_thickness_mm: t,
            } => {
                if !(echo && r > region2_end_mm && r < region1_end_mm) {
                    return None;
                }
                ((r - t).max(0.0), r + t)
            }
        };
        Some(MurphyPlan {
            sector: obs.sector(self.half_beam_rad, radius, self.ray_half_width_mm),
            region1_start_mm,
        })
    }

    /// The region of a cell at distance `d_mm` and off-axis angle `alpha_rad` for `obs`.
    pub fn region(&self, obs: &SonarObservation, d_mm: f64, alpha_rad: f64) -> Region {
        match self.plan(obs) {
            Some(p)
                if SonarObservation::covers(
                    d_mm,
                    alpha_rad,
                    self.half_beam_rad,
                    self.ray_half_width_mm,
                    p.sector.radius,
                ) =>
            {
                if d_mm >= p.region1_start_mm {
                    Region::I
                } else {
                    Region::II
                }
            }
            _ => Region::III,
        }
    }

    /// What `obs` says about the cell centred at `cell` (exact reference; the update kernels
    /// compute the same with a fast arctangent).
    pub fn evidence(&self, obs: &SonarObservation, cell: Point2<f64>) -> Evidence {
        let (d, alpha) = obs.polar_of(cell);
        match self.region(obs, d, alpha) {
            Region::I => Evidence::Occupied(self.strength(d, alpha) * self.max_occupied),
            Region::II => Evidence::Empty(self.strength(d, alpha)),
            Region::III => Evidence::Nothing,
        }
    }
}

/// Log-odds of probability `p`.
pub fn log_odds(p: f32) -> f32 {
    (p / (1.0 - p)).ln()
}

/// Probability of log-odds `l`.
pub fn probability(l: f32) -> f32 {
    1.0 - 1.0 / (1.0 + l.exp())
}

/// Thrun's inverse range sensor model over a sonar cone; see the module doc.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LogOddsModel {
    /// Half opening angle of the cone (15 degrees); 0 for a ray model.
    pub half_beam_rad: f64,
    /// Half-width of a ray model's footprint, mm (see [`MurphyModel::ray_half_width_mm`]).
    pub ray_half_width_mm: f64,
    /// Thickness of the occupied band centred on the measured range (50 mm: one default
    /// cell; the sonar's range noise is a few mm at wall-following distances, and a thicker
    /// band paints walls behind the real one: 100 mm gave log-odds precision 0.87–0.93 in
    /// the bundled worlds, 50 mm 0.95–0.99, recall unchanged at ~1.0).
    pub obstacle_thickness_mm: f64,
    /// Readings at or beyond this are treated as no-echo readings (5000 mm).
    pub max_range_mm: f64,
    /// Log-odds for the occupied band on the axis (logit 0.57). Weak on purpose: the echo
    /// came from somewhere on a 30-degree arc, so any one arc cell is only a little more
    /// likely to be the obstacle, and arc cells that are really free get this much wrong
    /// evidence. (Logit 0.6 before the realistic sonar learnt multipath; with it, 0.6 kept
    /// too many arcs: see `MapBuildConfig::max_trusted_range_mm` for how the defaults were
    /// chosen.)
    pub l_occ: f32,
    /// Log-odds for free cells (logit 0.3): nothing echoed from anywhere before the first
    /// echo, which is stronger evidence per cell. With these two values a cell wrongly on an
    /// arc is cleared by a single later beam passing through it, while wall cells, which
    /// beams never pass through, keep accumulating; in the synthetic room test (see
    /// `end_to_end_tests.rs`) logit 0.7 / 0.4 gave precision 0.76, 0.6 / 0.3 gives 0.96.
    pub l_free: f32,
    /// Prior log-odds (0 = probability 0.5).
    pub l0: f32,
    /// How the occupied band's evidence falls off across the beam: `l_occ` on the axis,
    /// times 1 - falloff (tan(alpha) / tan(beta))^2 off it (0: flat). An echo comes from the
    /// nearest surface in the cone, most often near the axis where the sound is loudest;
    /// the band's far corners are the cells a cone model marks wrongly most often.
    pub occupied_falloff: f64,
    /// No-echo readings: free up to 2000 mm by default, never an occupied band.
    pub no_echo: NoEcho,
}

impl Default for LogOddsModel {
    fn default() -> Self {
        Self {
            half_beam_rad: 15f64.to_radians(),
            ray_half_width_mm: RAY_HALF_WIDTH_MM,
            obstacle_thickness_mm: 50.0,
            max_range_mm: 5000.0,
            l_occ: log_odds(0.57),
            l_free: log_odds(0.3),
            l0: 0.0,
            occupied_falloff: 0.75,
            no_echo: NoEcho::FreeUpTo { range_mm: 2000.0 },
        }
    }
}

/// The cells a log-odds reading touches.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LogOddsPlan {
    pub sector: Sector,
    /// Cells with d < this are free, the rest of the sector occupied.
    pub free_end_mm: f64,
}

impl LogOddsModel {
    pub(crate) fn plan(&self, obs: &SonarObservation) -> Option<LogOddsPlan> {
        if !obs.is_valid() {
            return None;
        }
        let half = 0.5 * self.obstacle_thickness_mm;
        let (free_end_mm, radius) = if obs.has_echo() && obs.range_mm < self.max_range_mm {
            ((obs.range_mm - half).max(0.0), obs.range_mm + half)
        } else {
            match self.no_echo {
                NoEcho::Ignore => return None,
                NoEcho::FreeUpTo { range_mm } => (f64::INFINITY, range_mm.min(self.max_range_mm)),
            }
        };
        Some(LogOddsPlan {
            sector: obs.sector(self.half_beam_rad, radius, self.ray_half_width_mm),
            free_end_mm,
        })
    }

    /// Whether this is a ray model.
    pub fn is_ray(&self) -> bool {
        self.half_beam_rad <= 0.0
    }

    /// The ray counterpart of this model (same log-odds, the acoustic axis only).
    pub fn as_ray(self) -> Self {
        Self {
            half_beam_rad: 0.0,
            ..self
        }
    }

    /// The model for ray readings: a ray's echo is where the ray met the surface, not
    /// anywhere on an arc, so it is stronger evidence than a beam's (logit 0.7 against 0.6),
    /// and a ray passing by a cell clears it less (logit 0.4 against 0.3: its cell-wide
    /// strip includes cells the ray only grazed). Chosen on `p3d demo --sonar mobilesim` in
    /// the bundled worlds; checked on the real MobileSim recordings (`mapping_mobilesim`).
    pub fn ray() -> Self {
        Self {
            l_occ: log_odds(0.7),
            l_free: log_odds(0.4),
            occupied_falloff: 0.0,
            // A band a cell and a half thick: with a strip one cell wide, a thinner band can
            // fall between cell centres and mark nothing.
            obstacle_thickness_mm: 75.0,
            ..Self::default().as_ray()
        }
    }

    /// The model's log-odds for the cell centred at `cell`: `l_occ`, `l_free`, or `l0` when the
    /// reading says nothing about it (outside the cone or beyond the band).
    pub fn inverse(&self, obs: &SonarObservation, cell: Point2<f64>) -> f32 {
        let Some(plan) = self.plan(obs) else {
            return self.l0;
        };
        let (d, alpha) = obs.polar_of(cell);
        if !SonarObservation::covers(
            d,
            alpha,
            self.half_beam_rad,
            self.ray_half_width_mm,
            plan.sector.radius,
        ) {
            self.l0
        } else if d < plan.free_end_mm {
            self.l_free
        } else {
            self.l0 + (self.l_occ - self.l0) * self.occupied_weight(alpha) as f32
        }
    }

    /// The occupied band's weight at `alpha` off the axis (see
    /// [`occupied_falloff`](Self::occupied_falloff)); 1 for a ray.
    pub fn occupied_weight(&self, alpha: f64) -> f64 {
        if self.is_ray() {
            return 1.0;
        }
        let t = alpha.tan() / self.half_beam_rad.tan();
        (1.0 - self.occupied_falloff * t * t).max(0.0)
    }
}

#[cfg(test)]
mod tests;
