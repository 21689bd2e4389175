//! The index of a fleet's moving bodies: each robot filed by its centre in a uniform grid
//! (see the parent module for what a query may skip and why).

use nalgebra::{Isometry2, Point2};
use smallvec::SmallVec;

use crate::world::World;

/// Side of an index cell, mm.
pub const CELL_MM: f64 = 1000.0;
/// Most cells along one side of the index (a larger world gets larger cells).
const MAX_CELLS_PER_SIDE: usize = 512;
/// How far past the walls' bounding box the index reaches before it clamps, mm.
const INDEX_MARGIN_MM: f64 = 10_000.0;

/// The robots filed in one index cell: up to six (more than fit on a square metre) in the
/// cell itself, 32 bytes, so a query reads a row of cells without a pointer to follow per
/// cell (a thousand robots' queries were waiting on memory); a crowd beyond spills to the
/// heap.
type Cell = SmallVec<[u32; 6]>;

/// The bodies of every robot in a simulation, indexed by where they are.
#[derive(Debug, Clone)]
pub struct Bodies {
    pub(super) shape: World,
    pub(super) radius: f64,
    pub(super) poses: Vec<Option<Isometry2<f64>>>,
    filed: Vec<Option<usize>>,
    cells: Vec<Cell>,
    lo: Point2<f64>,
    /// Cells per mm (one over the side of a cell).
    per_mm: f64,
    nx: usize,
    /// The last cell's number along x and along y, as floats (for [`Bodies::cell_xy`]).
    last: (f64, f64),
    travel: f64,
    /// The square of the largest move of the current step, mm².
    step_max2: f64,
    epoch: u64,
    /// Bodies here.
    present: usize,
}

impl Bodies {
    /// An empty fleet of robots with body outline `body` (robot frame, mm) in `world`.
    pub fn new(body: &[Point2<f64>], world: &World) -> Bodies {
        let shape = World::convex_outline(body);
        let radius = body.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        let b = world.bounds();
        let lo = Point2::new(b.min.x - INDEX_MARGIN_MM, b.min.y - INDEX_MARGIN_MM);
        let span = (b.max.x - b.min.x).max(b.max.y - b.min.y) + 2.0 * INDEX_MARGIN_MM;
        let cell = CELL_MM.max(span / MAX_CELLS_PER_SIDE as f64);
        let n = |extent: f64| ((extent + 2.0 * INDEX_MARGIN_MM) / cell).ceil().max(1.0) as usize;
        let (nx, ny) = (n(b.max.x - b.min.x), n(b.max.y - b.min.y));
        Bodies {
            shape,
            radius,
            poses: Vec::new(),
            filed: Vec::new(),
            cells: vec![Cell::new(); nx * ny],
            lo,
            per_mm: 1.0 / cell,
            nx,
            last: ((nx - 1) as f64, (ny - 1) as f64),
            travel: 0.0,
            step_max2: 0.0,
            epoch: 0,
            present: 0,
        }
    }

    /// The body outline as a world in the robot's own frame.
    pub fn shape(&self) -> &World {
        &self.shape
    }

    /// Largest distance of a body vertex from a robot's centre, mm.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Robot `i`'s pose, if it has a body here.
    pub fn pose(&self, i: usize) -> Option<Isometry2<f64>> {
        self.poses.get(i).copied().flatten()
    }

    /// Sum over steps of the largest distance any body moved in the step (the current
    /// step's so far included), mm.
    pub fn travel(&self) -> f64 {
        self.travel + self.step_max2.sqrt()
    }

    /// Changes whenever a body appears, leaves or jumps.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    fn cell_xy(&self, p: Point2<f64>) -> (usize, usize) {
        // NaN fails `c > 0.0`, so it goes to 0. The rest is clamped to the last cell before
        // the cast, whose truncation is then the floor of a small non-negative number: a
        // `u32` cast, a few instructions where a saturating `usize` one takes a dozen (this
        // is on every query's path, several times).
        let f = |v: f64, lo: f64, last: f64| {
            let c = (v - lo) * self.per_mm;
            // Not `f64::max`: NaN-aware, and this is on every query's path.
            if c > 0.0 {
                c.min(last) as u32 as usize
            } else {
                0
            }
        };
        (
            f(p.x, self.lo.x, self.last.0),
            f(p.y, self.lo.y, self.last.1),
        )
    }

    /// The index cell a body at `pose` is filed in.
    #[inline]
    fn cell_of(&self, pose: &Isometry2<f64>) -> usize {
        let (x, y) = self.cell_xy(pose.translation.vector.into());
        y * self.nx + x
    }

    fn file(&mut self, i: usize, pose: Option<Isometry2<f64>>) {
        if self.poses.len() <= i {
            self.poses.resize(i + 1, None);
            self.filed.resize(i + 1, None);
        }
        let cell = pose.map(|p| self.cell_of(&p));
        let was = self.pose(i).is_some();
        match (was, pose.is_some()) {
            (false, true) => self.present += 1,
            (true, false) => self.present -= 1,
            _ => {}
        }
        let old = self.filed.get(i).copied().flatten();
        if old != cell {
            if let Some(list) = old.and_then(|c| self.cells.get_mut(c)) {
                list.retain(|k| *k as usize != i);
            }
            if let Some(list) = cell.and_then(|c| self.cells.get_mut(c)) {
                list.push(i as u32);
            }
            if let Some(f) = self.filed.get_mut(i) {
                *f = cell;
            }
        }
        if let Some(p) = self.poses.get_mut(i) {
            *p = pose;
        }
    }

    /// Robot `i` appears at, or jumps to, `pose`.
    pub fn place(&mut self, i: usize, pose: Isometry2<f64>) {
        self.epoch += 1;
        self.file(i, Some(pose));
    }

    /// Robot `i` is gone.
    pub fn remove(&mut self, i: usize) {
        self.epoch += 1;
        self.file(i, None);
    }

    /// Robot `i` moved to `pose` in the current step (by driving: see [`Bodies::end_step`]).
    pub fn moved(&mut self, i: usize, pose: Isometry2<f64>) {
        let Some(old) = self.pose(i) else {
            self.place(i, pose);
            return;
        };
        // Squared here, one square root per step in `travel`.
        let d2 = (pose.translation.vector - old.translation.vector).norm_squared();
        self.step_max2 = self.step_max2.max(d2);
        // Most steps a body stays in its cell: then only its pose changes.
        if self.filed.get(i) == Some(&Some(self.cell_of(&pose))) {
            if let Some(p) = self.poses.get_mut(i) {
                *p = Some(pose);
            }
        } else {
            self.file(i, Some(pose));
        }
    }

    /// Robot `i` is wherever `pose` says: a no-op if it is already there, else a jump.
    pub fn sync(&mut self, i: usize, pose: Isometry2<f64>) {
        if self.pose(i) != Some(pose) {
            self.place(i, pose);
        }
    }

    /// The step is over: its largest move goes on the odometer.
    pub fn end_step(&mut self) {
        self.travel += self.step_max2.sqrt();
        self.step_max2 = 0.0;
    }

    /// Robots (other than `me`) whose bodies may reach into the box `lo..hi`.
    pub(super) fn near(
        &self,
        lo: Point2<f64>,
        hi: Point2<f64>,
        me: Option<usize>,
    ) -> impl Iterator<Item = (usize, Isometry2<f64>)> + '_ {
        let r = self.radius;
        let (x0, y0) = self.cell_xy(Point2::new(lo.x - r, lo.y - r));
        let (x1, y1) = self.cell_xy(Point2::new(hi.x + r, hi.y + r));
        (y0..=y1)
            .flat_map(move |y| (x0..=x1).map(move |x| y * self.nx + x))
            .filter_map(|c| self.cells.get(c))
            .flatten()
            .map(|&k| k as usize)
            .filter(move |&k| Some(k) != me)
            .filter_map(|k| self.pose(k).map(|p| (k, p)))
    }

    /// [`Bodies::near`] as a loop: `f` for each robot (other than `me`) whose body may reach
    /// into the box `lo..hi`.
    #[inline]
    pub(super) fn for_each_near(
        &self,
        lo: Point2<f64>,
        hi: Point2<f64>,
        me: Option<usize>,
        mut f: impl FnMut(usize, &Isometry2<f64>),
    ) {
        let r = self.radius;
        let (x0, y0) = self.cell_xy(Point2::new(lo.x - r, lo.y - r));
        let (x1, y1) = self.cell_xy(Point2::new(hi.x + r, hi.y + r));
        // No robot has this index.
        let me = me.unwrap_or(usize::MAX);
        for y in y0..=y1 {
            let row = y * self.nx;
            let Some(cells) = self.cells.get(row + x0..=row + x1) else {
                continue;
            };
            for cell in cells {
                for &k in cell {
                    let k = k as usize;
                    if k == me {
                        continue;
                    }
                    if let Some(Some(pose)) = self.poses.get(k) {
                        f(k, pose);
                    }
                }
            }
        }
    }

    /// Whether any body other than `me` is here at all.
    pub(super) fn others(&self, me: Option<usize>) -> bool {
        let mine = me.is_some_and(|i| self.pose(i).is_some());
        self.present > usize::from(mine)
    }
}
