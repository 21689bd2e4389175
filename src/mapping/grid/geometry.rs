//! Where the grid's cells are: their size and origin in the world, integer cell indices and
//! rectangles of them.

use nalgebra::Point2;
use serde::Serialize;

/// Largest |cell index| accepted. Leaves headroom so that `index ± a few` never overflows
/// `i32`; at 50 mm it is still ±53 000 km.
pub const MAX_CELL_INDEX: i32 = 1 << 30;

/// Integer cell coordinates; `x` grows with world x, `y` with world y.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct CellIndex {
    /// Column, growing with world x.
    pub x: i32,
    /// Row, growing with world y.
    pub y: i32,
}

impl CellIndex {
    /// The cell at column `x`, row `y`.
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }
}

/// An inclusive rectangle of cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct CellRect {
    /// Lower-left cell (smallest x and y), inside the rectangle.
    pub min: CellIndex,
    /// Upper-right cell (largest x and y), inside the rectangle.
    pub max: CellIndex,
}

impl CellRect {
    /// The rectangle holding just `c`.
    pub fn point(c: CellIndex) -> Self {
        Self { min: c, max: c }
    }

    /// Columns, `max.x - min.x + 1`.
    pub fn width(&self) -> u64 {
        (i64::from(self.max.x) - i64::from(self.min.x) + 1) as u64
    }

    /// Rows, `max.y - min.y + 1`.
    pub fn height(&self) -> u64 {
        (i64::from(self.max.y) - i64::from(self.min.y) + 1) as u64
    }

    /// Whether `c` is inside (edges included).
    pub fn contains(&self, c: CellIndex) -> bool {
        (self.min.x..=self.max.x).contains(&c.x) && (self.min.y..=self.max.y).contains(&c.y)
    }

    /// The smallest rectangle holding both.
    pub fn union(&self, other: &CellRect) -> CellRect {
        CellRect {
            min: CellIndex::new(self.min.x.min(other.min.x), self.min.y.min(other.min.y)),
            max: CellIndex::new(self.max.x.max(other.max.x), self.max.y.max(other.max.y)),
        }
    }

    /// Grow by `n` cells on every side (saturating at the supported index range).
    pub fn expand(&self, n: i32) -> CellRect {
        let lo = -MAX_CELL_INDEX;
        let hi = MAX_CELL_INDEX;
        CellRect {
            min: CellIndex::new(
                self.min.x.saturating_sub(n).max(lo),
                self.min.y.saturating_sub(n).max(lo),
            ),
            max: CellIndex::new(
                self.max.x.saturating_add(n).min(hi),
                self.max.y.saturating_add(n).min(hi),
            ),
        }
    }
}

/// Why a [`GridGeometry`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// The cell size given, mm: zero, negative, NaN or infinite.
    #[error("grid resolution must be a positive finite number of millimetres, got {0}")]
    InvalidResolution(f64),
    /// The origin given (x, y mm), with a NaN or infinite coordinate.
    #[error("grid origin must be finite, got ({0}, {1})")]
    InvalidOrigin(f64, f64),
}

/// Where the cells are: their size and the world position of cell (0, 0)'s lower-left corner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GridGeometry {
    resolution_mm: f64,
    origin_x_mm: f64,
    origin_y_mm: f64,
}

impl Default for GridGeometry {
    /// 50 mm cells, cell (0, 0) with its corner at the world origin.
    fn default() -> Self {
        Self {
            resolution_mm: 50.0,
            origin_x_mm: 0.0,
            origin_y_mm: 0.0,
        }
    }
}

impl GridGeometry {
    /// Cells of `resolution_mm` (positive, finite) with the lower-left corner of cell (0, 0) at
    /// world point `origin` (mm, finite).
    pub fn new(resolution_mm: f64, origin: Point2<f64>) -> Result<Self, GeometryError> {
        if !(resolution_mm.is_finite() && resolution_mm > 0.0) {
            return Err(GeometryError::InvalidResolution(resolution_mm));
        }
        if !(origin.x.is_finite() && origin.y.is_finite()) {
            return Err(GeometryError::InvalidOrigin(origin.x, origin.y));
        }
        Ok(Self {
            resolution_mm,
            origin_x_mm: origin.x,
            origin_y_mm: origin.y,
        })
    }

    /// Cells of `resolution_mm` with the corner of cell (0, 0) at the world origin.
    pub fn with_resolution(resolution_mm: f64) -> Result<Self, GeometryError> {
        Self::new(resolution_mm, Point2::origin())
    }

    /// Cell side, mm.
    pub fn resolution_mm(&self) -> f64 {
        self.resolution_mm
    }

    /// World position of the lower-left corner of cell (0, 0).
    pub fn origin(&self) -> Point2<f64> {
        Point2::new(self.origin_x_mm, self.origin_y_mm)
    }

    /// The cell holding world point `p`; `None` for non-finite points or points beyond the
    /// supported index range.
    pub fn world_to_cell(&self, p: Point2<f64>) -> Option<CellIndex> {
        Some(CellIndex::new(
            self.axis_to_index(p.x, self.origin_x_mm)?,
            self.axis_to_index(p.y, self.origin_y_mm)?,
        ))
    }

    /// Index along one axis of the cell holding world coordinate `v`.
    pub(crate) fn axis_to_index(&self, v: f64, origin: f64) -> Option<i32> {
        floor_index((v - origin) / self.resolution_mm)
    }

    /// World x of the centre of cells in column `x`.
    pub(crate) fn center_x(&self, x: i32) -> f64 {
        self.origin_x_mm + (f64::from(x) + 0.5) * self.resolution_mm
    }

    /// World y of the centre of cells in row `y`.
    pub(crate) fn center_y(&self, y: i32) -> f64 {
        self.origin_y_mm + (f64::from(y) + 0.5) * self.resolution_mm
    }

    pub(crate) fn origin_x(&self) -> f64 {
        self.origin_x_mm
    }

    pub(crate) fn origin_y(&self) -> f64 {
        self.origin_y_mm
    }

    /// World position of the centre of cell `c`.
    pub fn cell_center(&self, c: CellIndex) -> Point2<f64> {
        Point2::new(self.center_x(c.x), self.center_y(c.y))
    }

    /// World position of the lower-left corner of cell `c`.
    pub fn cell_corner(&self, c: CellIndex) -> Point2<f64> {
        Point2::new(
            self.origin_x_mm + f64::from(c.x) * self.resolution_mm,
            self.origin_y_mm + f64::from(c.y) * self.resolution_mm,
        )
    }
}

/// floor(v) as a cell index, if it is in the supported range. Hand-rolled because `f64::floor`
/// is a libm call on baseline x86-64 (no SSE4.1 `roundsd`), and the rasteriser does two per row.
#[inline]
pub(crate) fn floor_index(v: f64) -> Option<i32> {
    let t = trunc_index(v)?;
    Some(if f64::from(t) > v { t - 1 } else { t })
}

/// ceil(v) as a cell index, if it is in the supported range.
#[inline]
pub(crate) fn ceil_index(v: f64) -> Option<i32> {
    let t = trunc_index(v)?;
    Some(if f64::from(t) < v { t + 1 } else { t })
}

#[inline]
fn trunc_index(v: f64) -> Option<i32> {
    let limit = f64::from(MAX_CELL_INDEX);
    // The negated comparison also rejects NaN.
    if !(v >= -limit && v <= limit) {
        return None;
    }
    Some(v as i32)
}
