//! A tiled occupancy grid that grows as the robot explores.
//!
//! Cells live in 64 x 16 tiles allocated on first write and found through a hash map, so the
//! grid has no fixed extent, negative cell indices are ordinary, and memory is proportional to
//! the explored area: a fully touched 200 m x 200 m area at 50 mm (16 M cells) costs 4 bytes per
//! `f32` cell plus a few % for the ragged edge and bookkeeping (see the test
//! `memory_of_200m_square`). Tiles are small (1024 cells) to keep that edge waste low, and wide
//! rather than square because cones are swept row by row: a row segment of a cone crosses a
//! tile boundary less often, and each crossing costs a tile look-up and a kernel restart. The
//! write path keeps a tiny cache of recently used tiles, so sweeping a cone costs a hash
//! look-up per tile rather than per cell.
//!
//! A cell is *known* when its value differs from the grid's `unknown` value (the prior); an
//! update that lands exactly back on the prior therefore reads as "no information", which is
//! what it means.
//!
//! Why one file: the tiled grid, its geometry and its rectangle/index types are one data
//! structure used together; its tests are at the end.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::Point2;
use serde::Serialize;

/// log2 of the tile width and height in cells.
const SHIFT_X: u32 = 6;
const SHIFT_Y: u32 = 4;
/// Tile width in cells (64).
pub const TILE_WIDTH: i32 = 1 << SHIFT_X;
/// Tile height in cells (16).
pub const TILE_HEIGHT: i32 = 1 << SHIFT_Y;
const MASK_X: i32 = TILE_WIDTH - 1;
const MASK_Y: i32 = TILE_HEIGHT - 1;
const TILE_CELLS: usize = (TILE_WIDTH * TILE_HEIGHT) as usize;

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

type TileKey = (i32, i32);

fn tile_key(c: CellIndex) -> TileKey {
    (c.x >> SHIFT_X, c.y >> SHIFT_Y)
}

fn local_offset(c: CellIndex) -> usize {
    (((c.y & MASK_Y) << SHIFT_X) | (c.x & MASK_X)) as usize
}

/// A key no valid cell maps to (|tile index| <= 2^26), marking empty cache slots.
const NO_TILE: TileKey = (i32::MIN, i32::MIN);
const CACHE_WAYS: usize = 4;

/// Multiply-rotate hash for tile keys: fast, deterministic, and good enough for keys that
/// come from our own poses (no adversary to defend against).
#[derive(Default, Clone, Copy)]
pub struct TileHasher(u64);

impl Hasher for TileHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.mix(u64::from(b));
        }
    }

    fn write_i32(&mut self, i: i32) {
        self.mix(u64::from(i as u32));
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

impl TileHasher {
    fn mix(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(26) ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// A growable grid of `C` cells; see the module doc.
#[derive(Clone, Debug)]
pub struct OccupancyGrid<C> {
    geometry: GridGeometry,
    unknown: C,
    index: HashMap<TileKey, u32, BuildHasherDefault<TileHasher>>,
    keys: Vec<TileKey>,
    tiles: Vec<Box<[C; TILE_CELLS]>>,
    cache: [(TileKey, u32); CACHE_WAYS],
    cache_next: usize,
    cache_mru: usize,
}

impl<C: Copy + PartialEq> OccupancyGrid<C> {
    /// An empty grid whose every cell reads `unknown` until written.
    pub fn new(geometry: GridGeometry, unknown: C) -> Self {
        Self {
            geometry,
            unknown,
            index: HashMap::default(),
            keys: Vec::new(),
            tiles: Vec::new(),
            cache: [(NO_TILE, 0); CACHE_WAYS],
            cache_next: 0,
            cache_mru: 0,
        }
    }

    /// Cell size and origin.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The value of a cell nothing has been learnt about (the prior).
    pub fn unknown_value(&self) -> C {
        self.unknown
    }

    /// The stored value of `c`; `None` if `c` lies outside every allocated tile.
    pub fn get(&self, c: CellIndex) -> Option<&C> {
        let i = *self.index.get(&tile_key(c))?;
        self.tiles.get(i as usize)?.get(local_offset(c))
    }

    /// The value of `c` if it carries information (differs from the prior).
    pub fn known(&self, c: CellIndex) -> Option<C> {
        self.get(c).copied().filter(|v| *v != self.unknown)
    }

    /// Whether `c` carries information.
    pub fn is_known(&self, c: CellIndex) -> bool {
        self.known(c).is_some()
    }

    /// The value at world point `p`, if allocated.
    pub fn get_world(&self, p: Point2<f64>) -> Option<&C> {
        self.get(self.geometry.world_to_cell(p)?)
    }

    /// Mutable access to an already allocated cell; never grows the grid.
    pub fn get_mut(&mut self, c: CellIndex) -> Option<&mut C> {
        let i = *self.index.get(&tile_key(c))?;
        self.tiles.get_mut(i as usize)?.get_mut(local_offset(c))
    }

    /// Mutable access to `c`, allocating its tile if needed. `None` only for indices beyond
    /// [`MAX_CELL_INDEX`].
    pub fn entry(&mut self, c: CellIndex) -> Option<&mut C> {
        if c.x.abs() > MAX_CELL_INDEX || c.y.abs() > MAX_CELL_INDEX {
            return None;
        }
        let t = self.tile_slot(tile_key(c));
        self.tiles.get_mut(t)?.get_mut(local_offset(c))
    }

    /// Write `v` into `c`, growing the grid; false if `c` is out of the supported range.
    pub fn set(&mut self, c: CellIndex, v: C) -> bool {
        match self.entry(c) {
            Some(cell) => {
                *cell = v;
                true
            }
            None => false,
        }
    }

    /// Visit cells `x0..=x1` of row `y` as contiguous slices (one per tile), allocating tiles
    /// as needed. `f` gets the column of the slice's first cell. Indices outside the
    /// supported range are skipped.
    pub fn update_row(&mut self, y: i32, x0: i32, x1: i32, mut f: impl FnMut(i32, &mut [C])) {
        if y.abs() > MAX_CELL_INDEX {
            return;
        }
        let mut x = x0.max(-MAX_CELL_INDEX);
        let x1 = x1.min(MAX_CELL_INDEX);
        let ty = y >> SHIFT_Y;
        let row_base = ((y & MASK_Y) << SHIFT_X) as usize;
        while x <= x1 {
            let tx = x >> SHIFT_X;
            let end = x1.min((tx << SHIFT_X) + MASK_X);
            let t = self.tile_slot((tx, ty));
            let lo = row_base + (x & MASK_X) as usize;
            let hi = row_base + (end & MASK_X) as usize;
            if let Some(chunk) = self.tiles.get_mut(t).and_then(|tile| tile.get_mut(lo..=hi)) {
                f(x, chunk);
            }
            x = end + 1;
        }
    }

    /// [`update_row`](Self::update_row) for SIMD kernels: each slice is widened, where the
    /// tile's storage allows, to a multiple of `lanes` cells, so the kernel's vector loop
    /// covers it without a scalar tail (which on short row pieces costs as much as the vector
    /// part). `f` gets the column of the slice's first cell, the slice, and the index range
    /// `active` of the cells that belong to `x0..=x1`; it must leave the others (padding:
    /// neighbours in the row, or the next/previous row of the tile) unchanged.
    #[inline(always)]
    pub(crate) fn update_row_padded(
        &mut self,
        y: i32,
        x0: i32,
        x1: i32,
        lanes: usize,
        mut f: impl FnMut(i32, &mut [C], std::ops::Range<usize>),
    ) {
        if y.abs() > MAX_CELL_INDEX {
            return;
        }
        let lanes = lanes.clamp(1, TILE_CELLS);
        let mut x = x0.max(-MAX_CELL_INDEX);
        let x1 = x1.min(MAX_CELL_INDEX);
        let ty = y >> SHIFT_Y;
        let row_base = ((y & MASK_Y) << SHIFT_X) as usize;
        while x <= x1 {
            let tx = x >> SHIFT_X;
            let end = x1.min((tx << SHIFT_X) + MASK_X);
            let t = self.tile_slot((tx, ty));
            let lo = row_base + (x & MASK_X) as usize;
            let len = (end - x) as usize + 1;
            let padded = len.div_ceil(lanes) * lanes;
            // Pad after the cells if the tile has room, else before them.
            let start = if lo + padded <= TILE_CELLS {
                lo
            } else {
                (lo + len).saturating_sub(padded)
            };
            let active = lo - start..lo - start + len;
            let stop = (start + padded).min(TILE_CELLS);
            if let Some(chunk) = self
                .tiles
                .get_mut(t)
                .and_then(|tile| tile.get_mut(start..stop))
            {
                f(x - active.start as i32, chunk, active);
            }
            x = end + 1;
        }
    }

    /// Visit the cells of the 8-connected digital line from `a` to `b` (Bresenham) in order,
    /// allocating tiles as needed; `f` gets each cell and whether it is `b`, the last. Nothing
    /// happens if an end is beyond the supported index range. The tile is looked up only when
    /// the line leaves it, so a step costs a few integer operations.
    pub fn update_line(&mut self, a: CellIndex, b: CellIndex, mut f: impl FnMut(&mut C, bool)) {
        if [a.x, a.y, b.x, b.y]
            .iter()
            .any(|v| v.abs() > MAX_CELL_INDEX)
        {
            return;
        }
        // i64: the two ends may be 2^31 apart.
        let (ax, ay, bx, by) = (
            i64::from(a.x),
            i64::from(a.y),
            i64::from(b.x),
            i64::from(b.y),
        );
        let (dx, dy) = ((bx - ax).abs(), -(by - ay).abs());
        let (sx, sy) = (if ax < bx { 1 } else { -1 }, if ay < by { 1 } else { -1 });
        let mut err = dx + dy;
        let (mut x, mut y) = (a.x, a.y);
        let mut key = tile_key(a);
        let mut slot = self.tile_slot(key);
        for left in (0..=dx.max(-dy)).rev() {
            let c = CellIndex::new(x, y);
            let k = tile_key(c);
            if k != key {
                key = k;
                slot = self.tile_slot(k);
            }
            if let Some(v) = self
                .tiles
                .get_mut(slot)
                .and_then(|t| t.get_mut(local_offset(c)))
            {
                f(v, left == 0);
            }
            // Branch-free steps: for a diagonal line the branch pattern is irregular.
            let e2 = 2 * err;
            let (step_x, step_y) = (e2 >= dy, e2 <= dx);
            err += if step_x { dy } else { 0 } + if step_y { dx } else { 0 };
            x += if step_x { sx } else { 0 };
            y += if step_y { sy } else { 0 };
        }
    }

    /// Slot of tile `key` in `tiles`, creating the tile if it does not exist yet.
    #[inline]
    fn tile_slot(&mut self, key: TileKey) -> usize {
        // Walks stay in one tile for many steps: try the last hit before anything else.
        if let Some(&(k, i)) = self.cache.get(self.cache_mru) {
            if k == key {
                return i as usize;
            }
        }
        if let Some(way) = self.cache.iter().position(|(k, _)| *k == key) {
            self.cache_mru = way;
            return self.cache.get(way).map_or(0, |&(_, i)| i as usize);
        }
        self.tile_slot_slow(key)
    }

    /// Cache miss: hash look-up, allocating the tile if it does not exist.
    #[cold]
    fn tile_slot_slow(&mut self, key: TileKey) -> usize {
        let next = self.tiles.len() as u32;
        let unknown = self.unknown;
        let tiles = &mut self.tiles;
        let keys = &mut self.keys;
        let i = *self.index.entry(key).or_insert_with(|| {
            tiles.push(Box::new([unknown; TILE_CELLS]));
            keys.push(key);
            next
        });
        if let Some(slot) = self.cache.get_mut(self.cache_next) {
            *slot = (key, i);
        }
        self.cache_mru = self.cache_next;
        self.cache_next = (self.cache_next + 1) % CACHE_WAYS;
        i as usize
    }

    /// Every known cell with its value, in a deterministic order (tiles by row then column,
    /// cells row-major inside a tile).
    pub fn known_cells(&self) -> impl Iterator<Item = (CellIndex, C)> + '_ {
        let mut order: Vec<usize> = (0..self.keys.len()).collect();
        order.sort_by_key(|&i| self.keys.get(i).map(|&(tx, ty)| (ty, tx)));
        order.into_iter().flat_map(move |i| {
            let (tx, ty) = self.keys.get(i).copied().unwrap_or(NO_TILE);
            let cells: &[C] = self.tiles.get(i).map_or(&[], |t| &t[..]);
            cells
                .iter()
                .enumerate()
                .filter(move |(_, v)| **v != self.unknown)
                .map(move |(off, v)| {
                    let off = off as i32;
                    let c = CellIndex::new(
                        (tx << SHIFT_X) | (off & MASK_X),
                        (ty << SHIFT_Y) | (off >> SHIFT_X),
                    );
                    (c, *v)
                })
        })
    }

    /// The smallest rectangle holding every known cell; `None` when nothing is known.
    pub fn known_bounds(&self) -> Option<CellRect> {
        let mut bounds: Option<CellRect> = None;
        for (i, tile) in self.tiles.iter().enumerate() {
            let Some(&(tx, ty)) = self.keys.get(i) else {
                continue;
            };
            // Skip tiles whose bounding box cannot enlarge what we have.
            if let Some(b) = bounds {
                let tile_rect = CellRect {
                    min: CellIndex::new(tx << SHIFT_X, ty << SHIFT_Y),
                    max: CellIndex::new((tx << SHIFT_X) + MASK_X, (ty << SHIFT_Y) + MASK_Y),
                };
                if b.contains(tile_rect.min) && b.contains(tile_rect.max) {
                    continue;
                }
            }
            for (off, v) in tile.iter().enumerate() {
                if *v == self.unknown {
                    continue;
                }
                let off = off as i32;
                let c = CellIndex::new(
                    (tx << SHIFT_X) | (off & MASK_X),
                    (ty << SHIFT_Y) | (off >> SHIFT_X),
                );
                bounds = Some(bounds.map_or(CellRect::point(c), |b| b.union(&CellRect::point(c))));
            }
        }
        bounds
    }

    /// Number of allocated tiles.
    pub fn tile_count(&self) -> usize {
        self.tiles.len()
    }

    /// Heap plus inline bytes held by the grid: tiles, the tile index (estimated from its
    /// capacity) and the grid struct itself. Allocator overhead is not included.
    pub fn memory_bytes(&self) -> usize {
        let tile_bytes = self.tiles.len() * std::mem::size_of::<[C; TILE_CELLS]>();
        let vec_bytes = self.tiles.capacity() * std::mem::size_of::<Box<[C; TILE_CELLS]>>()
            + self.keys.capacity() * std::mem::size_of::<TileKey>();
        // hashbrown: one control byte per bucket, buckets = capacity * 8 / 7 rounded up.
        let buckets = self.index.capacity() * 8 / 7 + 1;
        let index_bytes = buckets * (std::mem::size_of::<(TileKey, u32)>() + 1);
        std::mem::size_of::<Self>() + tile_bytes + vec_bytes + index_bytes
    }

    /// Forget everything (keeps geometry and prior).
    pub fn clear(&mut self) {
        *self = Self::new(self.geometry, self.unknown);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> OccupancyGrid<f32> {
        OccupancyGrid::new(GridGeometry::default(), 0.0)
    }

    #[test]
    fn geometry_rejects_bad_resolution_and_origin() {
        assert!(GridGeometry::with_resolution(0.0).is_err());
        assert!(GridGeometry::with_resolution(f64::NAN).is_err());
        assert!(GridGeometry::with_resolution(-5.0).is_err());
        assert!(GridGeometry::new(50.0, Point2::new(f64::INFINITY, 0.0)).is_err());
    }

    #[test]
    fn floor_and_ceil_indices() {
        for v in [-3.5, -3.0, -0.2, 0.0, 0.2, 2.0, 2.7, 1e6 + 0.5] {
            assert_eq!(floor_index(v), Some(v.floor() as i32), "{v}");
            assert_eq!(ceil_index(v), Some(v.ceil() as i32), "{v}");
        }
        assert_eq!(floor_index(f64::NAN), None);
        assert_eq!(ceil_index(2e9), None);
    }

    #[test]
    fn world_cell_round_trip_including_negative_coordinates() {
        let g = GridGeometry::new(50.0, Point2::new(-10.0, 20.0)).unwrap();
        assert_eq!(
            g.world_to_cell(Point2::new(-10.0, 20.0)),
            Some(CellIndex::new(0, 0))
        );
        assert_eq!(
            g.world_to_cell(Point2::new(-10.1, 19.9)),
            Some(CellIndex::new(-1, -1))
        );
        assert_eq!(
            g.world_to_cell(Point2::new(-1000.0, -1000.0)),
            Some(CellIndex::new(-20, -21))
        );
        for c in [
            CellIndex::new(-7, 3),
            CellIndex::new(0, -1),
            CellIndex::new(123, -456),
        ] {
            assert_eq!(g.world_to_cell(g.cell_center(c)), Some(c));
        }
        assert_eq!(g.world_to_cell(Point2::new(f64::NAN, 0.0)), None);
        assert_eq!(g.world_to_cell(Point2::new(1e300, 0.0)), None);
    }

    #[test]
    fn lookups_are_options_and_the_grid_grows_in_every_direction() {
        let mut g = grid();
        assert_eq!(g.get(CellIndex::new(0, 0)), None);
        assert_eq!(g.known_bounds(), None);
        assert!(g.set(CellIndex::new(-100, -3), 1.0));
        assert!(g.set(CellIndex::new(5000, 70), -2.0));
        assert_eq!(g.get(CellIndex::new(-100, -3)), Some(&1.0));
        assert_eq!(g.known(CellIndex::new(5000, 70)), Some(-2.0));
        // Same tile as (-100, -3) but never written: allocated, yet unknown.
        assert_eq!(g.get(CellIndex::new(-99, -3)), Some(&0.0));
        assert_eq!(g.known(CellIndex::new(-99, -3)), None);
        assert_eq!(g.get(CellIndex::new(10_000, 10_000)), None);
        assert!(g.get_mut(CellIndex::new(10_000, 10_000)).is_none());
        assert_eq!(g.tile_count(), 2);
        assert_eq!(
            g.known_bounds(),
            Some(CellRect {
                min: CellIndex::new(-100, -3),
                max: CellIndex::new(5000, 70)
            })
        );
        assert!(!g.set(CellIndex::new(i32::MAX, 0), 1.0));
    }

    #[test]
    fn update_row_crosses_tiles_and_known_cells_is_deterministic() {
        let mut g = grid();
        let mut seen = Vec::new();
        g.update_row(-1, -40, 40, |x0, chunk| {
            seen.push((x0, chunk.len()));
            for v in chunk.iter_mut() {
                *v += 1.0;
            }
        });
        assert_eq!(seen, vec![(-40, 40), (0, 41)]);
        let cells: Vec<_> = g.known_cells().collect();
        assert_eq!(cells.len(), 81);
        assert!(cells.iter().all(|(c, v)| c.y == -1 && *v == 1.0));
        let mut xs: Vec<i32> = cells.iter().map(|(c, _)| c.x).collect();
        xs.sort_unstable();
        assert_eq!(xs, (-40..=40).collect::<Vec<_>>());
        let again: Vec<_> = g.known_cells().collect();
        assert_eq!(cells, again);
    }

    #[test]
    fn padded_rows_cover_exactly_the_asked_cells_as_active() {
        let mut g = grid();
        let mut seen = Vec::new();
        // Row 15 is the top row of its tiles: padding after column 63 would leave the tile,
        // so the second tile's piece is padded before.
        for (x0, x1) in [(-3, 5), (60, 63), (-40, 40)] {
            g.update_row_padded(15, x0, x1, 4, |first, chunk, active| {
                assert_eq!(chunk.len() % 4, 0);
                seen.push((first, chunk.len(), active.clone()));
                for v in &mut chunk[active] {
                    *v += 1.0;
                }
            });
        }
        assert_eq!(
            seen,
            vec![
                (-4, 4, 1..4),
                (0, 8, 0..6),
                (60, 4, 0..4),
                (-40, 40, 0..40),
                (0, 44, 0..41)
            ]
        );
        let cells: Vec<_> = g.known_cells().collect();
        assert!(cells.iter().all(|(c, _)| c.y == 15));
        assert_eq!(cells.len(), 85);
        assert_eq!(g.known(CellIndex::new(3, 15)), Some(2.0));
        assert_eq!(g.known(CellIndex::new(62, 15)), Some(1.0));
    }

    #[test]
    fn update_line_visits_a_digital_line_from_end_to_end() {
        let mut g = grid();
        let (a, b) = (CellIndex::new(-70, 5), CellIndex::new(45, -33));
        let mut n = 0;
        g.update_line(a, b, |v, last| {
            n += 1;
            *v = if last { 2.0 } else { 1.0 };
        });
        // 8-connected: one cell per step of the longer axis.
        assert_eq!(n, 116);
        assert_eq!(g.known(b), Some(2.0));
        assert_eq!(g.known(a), Some(1.0));
        let cells: Vec<_> = g.known_cells().collect();
        assert_eq!(cells.len(), 116);
        // Every cell is within half a cell of the ideal line (Bresenham's guarantee).
        for (c, _) in cells {
            let t = f64::from(c.x - a.x) / 115.0;
            let y = f64::from(a.y) + t * f64::from(b.y - a.y);
            assert!((f64::from(c.y) - y).abs() <= 0.5 + 1e-9, "{c:?}");
        }
        let mut one = 0;
        g.update_line(a, a, |_, last| {
            assert!(last);
            one += 1;
        });
        assert_eq!(one, 1);
        g.update_line(a, CellIndex::new(i32::MAX, 0), |_, _| {
            panic!("out of range")
        });
    }

    #[test]
    fn memory_of_200m_square() {
        // 200 m x 200 m at 50 mm = 4000 x 4000 cells, every one written. Deliberately not
        // aligned to tiles so the ragged edges cost what they would in the field.
        let g = GridGeometry::default();
        let mut grid: OccupancyGrid<f32> = OccupancyGrid::new(g, 0.0);
        let x0 = -1999;
        for y in -2017..(-2017 + 4000) {
            grid.update_row(y, x0, x0 + 3999, |_, chunk| chunk.fill(0.5));
        }
        let bounds = grid.known_bounds().unwrap();
        assert_eq!(bounds.width() * bounds.height(), 16_000_000);
        let bytes = grid.memory_bytes();
        assert!(bytes <= 64 * 1024 * 1024, "{bytes} bytes for 16 M cells");
        // And the overhead over the raw 4 bytes/cell is small.
        assert!(bytes < 16_000_000 * 4 * 105 / 100, "{bytes}");
    }
}
