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
//! The grid's geometry (cell size and origin) and its index and rectangle types are in
//! `geometry`; its tests in `grid/tests.rs`.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::Point2;

mod geometry;
pub(crate) use geometry::{ceil_index, floor_index};
pub use geometry::{CellIndex, CellRect, GeometryError, GridGeometry, MAX_CELL_INDEX};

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
mod tests;
