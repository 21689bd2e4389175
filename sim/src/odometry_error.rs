//! Odometric error, as MobileSim models it (`--odom-error-mode`, protocol.md §5.3): the
//! odometric pose integrates the robot's true motion scaled by error factors, in x and y per
//! metre and in θ per radian.
//!
//! * `none`: odometry equals the true motion.
//! * `random-each-update` (default): new factors uniformly in ±max every physics step (about
//!   0.0075 m/m and 0.0075 rad/rad for a P3-DX, as MobileSim).
//! * `constant`: the factors are fixed at their maxima (a robot with a slightly wrong wheel
//!   diameter: the error accumulates systematically, the hardest case for mapping).

use rand::Rng;

/// The error mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OdometryErrorMode {
    /// Perfect odometry.
    None,
    /// Random factors every update.
    RandomEachUpdate,
    /// Fixed factors.
    Constant,
}

/// Error factors: relative error of x, y (per mm travelled) and θ (per rad turned).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorFactors {
    /// x
    pub x: f64,
    /// y
    pub y: f64,
    /// θ
    pub th: f64,
}

/// The odometry error model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryError {
    /// Mode.
    pub mode: OdometryErrorMode,
    /// Maximum factors.
    pub max: ErrorFactors,
    /// Factors of the last update (reported in SIMSTAT).
    pub last: ErrorFactors,
}

impl OdometryError {
    /// MobileSim's P3-DX values.
    pub fn new(mode: OdometryErrorMode) -> Self {
        let max = ErrorFactors {
            x: 0.0075,
            y: 0.0075,
            th: 0.0075,
        };
        let last = match mode {
            OdometryErrorMode::Constant => max,
            _ => ErrorFactors::default(),
        };
        Self { mode, max, last }
    }

    /// Factors for the next step.
    pub fn next<R: Rng>(&mut self, rng: &mut R) -> ErrorFactors {
        self.last = match self.mode {
            OdometryErrorMode::None => ErrorFactors::default(),
            OdometryErrorMode::Constant => self.max,
            OdometryErrorMode::RandomEachUpdate => ErrorFactors {
                x: rng.random_range(-1.0..=1.0) * self.max.x,
                y: rng.random_range(-1.0..=1.0) * self.max.y,
                th: rng.random_range(-1.0..=1.0) * self.max.th,
            },
        };
        self.last
    }
}
