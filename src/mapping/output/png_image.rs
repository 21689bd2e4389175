//! PNG pictures of a map: free white, occupied black, unknown grey, the robot's trajectory in
//! colour and a scale bar in the lower-left corner.

use std::path::Path;

use nalgebra::Point2;

use super::{write_atomic, MapIoError, StateRaster, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
use crate::mapping::grid::{CellRect, GridGeometry};
use crate::mapping::update::{CellState, OccupancyMap, Thresholds};

/// Colour of free cells.
pub(super) const FREE_RGB: [u8; 3] = [255, 255, 255];
/// Colour of occupied cells.
pub(super) const OCCUPIED_RGB: [u8; 3] = [0, 0, 0];
/// Colour of unknown cells (ROS's 205 grey).
pub(super) const UNKNOWN_RGB: [u8; 3] = [205, 205, 205];
/// Colour of the scale bar.
pub(super) const SCALE_BAR_RGB: [u8; 3] = [220, 30, 30];

/// Gap between the scale bar and the image border, pixels.
const BAR_MARGIN_PX: i64 = 6;
const BAR_THICKNESS_PX: i64 = 3;
const BAR_TICK_PX: i64 = 6;

/// How to draw the picture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PngOptions {
    /// Occupancy probabilities that make a cell free, occupied or unknown.
    pub thresholds: Thresholds,
    /// Each cell becomes a square of this many pixels (1..=16).
    pub pixels_per_cell: u32,
    /// Unknown border around the known cells and the trajectory, cells.
    pub margin_cells: i32,
    /// Colour of the trajectory line, RGB.
    pub trajectory_rgb: [u8; 3],
    /// Length of the scale bar. The image is widened if needed so that the bar always has
    /// exactly this length (there is no text in the picture to say otherwise).
    pub scale_bar_mm: f64,
}

impl Default for PngOptions {
    /// 1 pixel per cell, 5-cell margin, blue trajectory, 1 m scale bar.
    fn default() -> Self {
        Self {
            thresholds: Thresholds::default(),
            pixels_per_cell: 1,
            margin_cells: 5,
            trajectory_rgb: [0, 102, 255],
            scale_bar_mm: 1000.0,
        }
    }
}

/// A PNG of `map` with `trajectory` (world mm) drawn over it.
pub fn encode_png<M: OccupancyMap + ?Sized>(
    map: &M,
    trajectory: &[Point2<f64>],
    opts: &PngOptions,
) -> Result<Vec<u8>, MapIoError> {
    let geom = map.geometry();
    let ppc = opts.pixels_per_cell.clamp(1, 16) as usize;
    let rect = picture_rect(map, &geom, trajectory, opts, ppc);
    let raster = StateRaster::new(map, &opts.thresholds, rect)?;
    let (w, h) = (raster.width * ppc, raster.height * ppc);
    let (w64, h64) = (w as u64, h as u64);
    if w64 > MAX_IMAGE_SIDE || h64 > MAX_IMAGE_SIDE || w64 * h64 > MAX_IMAGE_PIXELS {
        return Err(MapIoError::ImageTooLarge {
            width: w64,
            height: h64,
        });
    }
    let mut img = Rgb {
        w,
        h,
        data: vec![0; w * h * 3],
    };
    for (i, s) in raster.states.iter().enumerate() {
        let colour = match s {
            CellState::Free => FREE_RGB,
            CellState::Occupied => OCCUPIED_RGB,
            CellState::Unknown => UNKNOWN_RGB,
        };
        let (col, row) = ((i % raster.width) * ppc, (i / raster.width) * ppc);
        for y in row..row + ppc {
            for x in col..col + ppc {
                img.put(x as i64, y as i64, colour);
            }
        }
    }
    // Pixel coordinates of a world point: x from the rect's left edge, y down from its top.
    let left = geom.cell_corner(rect.min);
    let top = left.y + raster.height as f64 * geom.resolution_mm();
    let scale = ppc as f64 / geom.resolution_mm();
    let to_px = |p: &Point2<f64>| {
        (
            ((p.x - left.x) * scale).floor() as i64,
            ((top - p.y) * scale).floor() as i64,
        )
    };
    let mut last: Option<(i64, i64)> = None;
    for p in trajectory {
        if !(p.x.is_finite() && p.y.is_finite()) {
            last = None;
            continue;
        }
        let q = to_px(p);
        img.line(last.unwrap_or(q), q, opts.trajectory_rgb);
        last = Some(q);
    }
    let bar = bar_px(opts.scale_bar_mm, &geom, ppc);
    if bar > 0 {
        let (x0, y1) = (BAR_MARGIN_PX, h as i64 - 1 - BAR_MARGIN_PX);
        for y in y1 - BAR_THICKNESS_PX + 1..=y1 {
            img.line((x0, y), (x0 + bar - 1, y), SCALE_BAR_RGB);
        }
        for x in [x0, x0 + bar - 1] {
            img.line((x, y1), (x, y1 - BAR_TICK_PX), SCALE_BAR_RGB);
        }
    }
    let mut out = Vec::new();
    let png_err = |e: png::EncodingError| MapIoError::Png(e.to_string());
    let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(png_err)?;
    writer.write_image_data(&img.data).map_err(png_err)?;
    writer.finish().map_err(png_err)?;
    Ok(out)
}

/// [`encode_png`] written atomically to `path`.
pub fn write_png<M: OccupancyMap + ?Sized>(
    path: &Path,
    map: &M,
    trajectory: &[Point2<f64>],
    opts: &PngOptions,
) -> Result<(), MapIoError> {
    write_atomic(path, &encode_png(map, trajectory, opts)?)
}

/// Scale bar length in pixels (0 = no bar).
fn bar_px(scale_bar_mm: f64, geom: &GridGeometry, ppc: usize) -> i64 {
    let px = (scale_bar_mm / geom.resolution_mm() * ppc as f64).round();
    if px.is_finite() && px >= 1.0 && px <= MAX_IMAGE_SIDE as f64 {
        px as i64
    } else {
        0
    }
}

/// Known cells and trajectory plus margin, widened/heightened to fit the scale bar.
fn picture_rect<M: OccupancyMap + ?Sized>(
    map: &M,
    geom: &GridGeometry,
    trajectory: &[Point2<f64>],
    opts: &PngOptions,
    ppc: usize,
) -> CellRect {
    let traj = trajectory
        .iter()
        .filter_map(|p| geom.world_to_cell(*p))
        .fold(None, |r: Option<CellRect>, c| {
            Some(r.map_or(CellRect::point(c), |r| r.union(&CellRect::point(c))))
        });
    let rect = match (map.known_bounds(), traj) {
        (Some(a), Some(b)) => a.union(&b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => StateRaster::default_rect(map),
    };
    let mut rect = rect.expand(opts.margin_cells.max(0));
    let ppc = ppc as i64;
    let need_w =
        (bar_px(opts.scale_bar_mm, geom, ppc as usize) + 2 * BAR_MARGIN_PX + ppc - 1) / ppc;
    let need_h = (BAR_TICK_PX + 2 * BAR_MARGIN_PX + ppc) / ppc;
    if (rect.width() as i64) < need_w {
        rect.max.x = rect
            .max
            .x
            .saturating_add((need_w - rect.width() as i64) as i32);
    }
    if (rect.height() as i64) < need_h {
        rect.min.y = rect
            .min
            .y
            .saturating_sub((need_h - rect.height() as i64) as i32);
    }
    rect
}

/// A plain RGB buffer with clipped drawing.
struct Rgb {
    w: usize,
    h: usize,
    data: Vec<u8>,
}

impl Rgb {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 {
            return;
        }
        let i = (y as usize * self.w + x as usize) * 3;
        if let Some(px) = self.data.get_mut(i..i + 3) {
            px.copy_from_slice(&c);
        }
    }

    /// Bresenham line, both ends included, clipped per pixel.
    fn line(&mut self, (x0, y0): (i64, i64), (x1, y1): (i64, i64), c: [u8; 3]) {
        // Segments far outside the picture (a wild pose) would only waste time.
        let limit = 4 * MAX_IMAGE_SIDE as i64;
        if [x0, y0, x1, y1].iter().any(|v| v.abs() > limit) {
            return;
        }
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            self.put(x, y, c);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::grid::{CellIndex, OccupancyGrid};
    use crate::mapping::test_support::FixedMap as Fixed;
    use crate::mapping::test_support::TempDir;
    use crate::mapping::update::{LogOddsConfig, LogOddsUpdater};

    fn decode(bytes: &[u8]) -> (usize, usize, Vec<u8>) {
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width as usize, info.height as usize, buf)
    }

    fn pixel(img: &(usize, usize, Vec<u8>), x: usize, y: usize) -> [u8; 3] {
        let i = (y * img.0 + x) * 3;
        [img.2[i], img.2[i + 1], img.2[i + 2]]
    }

    #[test]
    fn png_decodes_with_the_expected_colours_and_orientation() {
        let mut g = OccupancyGrid::new(GridGeometry::default(), -1.0);
        // Column of cells x = 0, y = 0..40: bottom 20 free, top 20 occupied.
        for y in 0..40 {
            g.set(CellIndex::new(0, y), if y < 20 { 0.0 } else { 1.0 });
        }
        let map = Fixed(g);
        let traj = [Point2::new(500.0, 25.0), Point2::new(500.0, 1975.0)];
        let opts = PngOptions {
            margin_cells: 2,
            ..Default::default()
        };
        let img = decode(&encode_png(&map, &traj, &opts).unwrap());
        // Cells x -2..=12 (the trajectory at x = 500 mm is cell 10), widened to fit the 1 m
        // (20 px) bar plus margins: 32 px; y -2..=41 = 44 rows.
        assert_eq!((img.0, img.1), (32, 44));
        // Row 0 is the top: cell y = 41. Cell (0, 39) is at column 2, row 2: occupied.
        assert_eq!(pixel(&img, 2, 2), OCCUPIED_RGB);
        // Cell (0, 5): row 41 - 5 = 36, above the bar.
        assert_eq!(pixel(&img, 2, 30), FREE_RGB);
        assert_eq!(pixel(&img, 25, 0), UNKNOWN_RGB);
        // The trajectory: column 12 (cell 10), rows 2..41.
        assert_eq!(pixel(&img, 12, 10), opts.trajectory_rgb);
        // Scale bar: bottom-left, 20 px from x = 6.
        let y = img.1 - 1 - 6;
        assert_eq!(pixel(&img, 6, y), SCALE_BAR_RGB);
        assert_eq!(pixel(&img, 25, y), SCALE_BAR_RGB);
        assert_ne!(pixel(&img, 26, y), SCALE_BAR_RGB);
    }

    #[test]
    fn png_of_a_real_map_is_written_and_readable() {
        let mut u = LogOddsUpdater::new(GridGeometry::default(), LogOddsConfig::default());
        let obs = crate::mapping::SonarObservation::new(
            nalgebra::Isometry2::new(nalgebra::Vector2::new(0.0, 0.0), 0.3),
            1500.0,
            5000.0,
        );
        for _ in 0..5 {
            crate::mapping::BeamUpdater::integrate(&mut u, &obs);
        }
        let dir = TempDir::new("png");
        let p = dir.0.join("map.png");
        let opts = PngOptions {
            pixels_per_cell: 3,
            ..Default::default()
        };
        write_png(&p, &u, &[Point2::new(0.0, 0.0)], &opts).unwrap();
        let img = decode(&std::fs::read(&p).unwrap());
        assert_eq!(img.0 % 3, 0);
        assert!(img.2.chunks(3).any(|c| c == OCCUPIED_RGB));
        assert!(img.2.chunks(3).any(|c| c == FREE_RGB));
        // An empty map still makes a (small, all unknown) picture.
        let empty = LogOddsUpdater::new(GridGeometry::default(), LogOddsConfig::default());
        let img = decode(&encode_png(&empty, &[], &PngOptions::default()).unwrap());
        assert!(img.0 >= 32 && img.2.chunks(3).any(|c| c == UNKNOWN_RGB));
    }
}
