//! Map files: PNG pictures, ROS map_server PGM + YAML (write and read), ARIA `.map` points.
//!
//! Every writer goes through [`write_atomic`], so a reader (or a crash) never sees half a
//! file. Images are laid out with row 0 at the top, i.e. the largest world y, as every image
//! viewer and ROS expect.

mod aria;
mod png_image;
mod ros;

use std::path::{Path, PathBuf};

pub use aria::{encode_aria_map, write_aria_map};
pub use png_image::{encode_png, write_png, PngOptions};
pub use ros::{
    encode_pgm, read_ros_map, write_ros_map, RosMap, RosMapFiles, RosMapMode, RosMapYaml,
};

use super::grid::{CellIndex, CellRect};
use super::update::{CellState, OccupancyMap, Thresholds};

/// Largest image side in pixels (and cells) any writer produces or the reader accepts.
pub const MAX_IMAGE_SIDE: u64 = 65_535;
/// Largest image area in pixels (2^28, e.g. 16384 x 16384 = 820 m square at 50 mm): room for
/// any building, and a corrupt header cannot ask for gigabytes.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 28;

/// Everything that can go wrong reading or writing map files.
#[derive(Debug, thiserror::Error)]
pub enum MapIoError {
    /// A file (YAML or the image it names) could not be read, or was over the size limit.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS (or the size check) said.
        source: std::io::Error,
    },
    /// A file or its folder could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A map_server YAML line that is not `key: value`.
    #[error("{path}: line {line}: {message}")]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        message: String,
    },
    /// A map_server YAML without one of the keys every map needs.
    #[error("{path}: missing required key `{key}`")]
    MissingKey {
        /// The YAML file.
        path: PathBuf,
        /// The missing key, e.g. `negate`.
        key: &'static str,
    },
    /// A key whose value does not parse (not a finite number, unknown `mode`, ...).
    #[error("{path}: `{key}` has an invalid value {value:?}")]
    InvalidValue {
        /// The YAML file.
        path: PathBuf,
        /// The key (`resolution/origin` when the two together make no grid).
        key: &'static str,
        /// The value as written (or the reason, for `resolution/origin`).
        value: String,
    },
    /// Not a ROS map YAML at all: none of its keys is one map_server knows.
    #[error("{path} is not a ROS map YAML file (no `image:`, `resolution:`, `origin:` … keys)")]
    NotYaml {
        /// The file.
        path: PathBuf,
    },
    /// A number outside what p3d accepts (`resolution` 1 mm to 10 m, `origin` within the
    /// largest world).
    #[error("{path}: `{key}` is {value}, outside {range}")]
    OutOfRange {
        /// The YAML file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// The value as written.
        value: String,
        /// The accepted range, in words with units.
        range: String,
    },
    /// The image is not an 8-bit PGM (P2 or P5) this reader can use.
    #[error("{path}: not a usable PGM image: {message}")]
    Pgm {
        /// The image file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The PNG encoder failed; its message.
    #[error("PNG encoding failed: {0}")]
    Png(String),
    /// The image would exceed [`MAX_IMAGE_SIDE`] or [`MAX_IMAGE_PIXELS`].
    #[error("a {width} x {height} image is too large (limits: {MAX_IMAGE_SIDE} per side, {MAX_IMAGE_PIXELS} pixels)")]
    ImageTooLarge {
        /// Pixels (cells) across.
        width: u64,
        /// Pixels (cells) down.
        height: u64,
    },
    /// The target path has no file name (or, for ROS maps, no stem for the PGM's name).
    #[error("{path}: file name has no usable stem to name the image after")]
    BadFileName {
        /// The path given.
        path: PathBuf,
    },
}

/// Write `bytes` to `path` atomically (see [`crate::fsutil::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), MapIoError> {
    if path.file_name().is_none() {
        return Err(MapIoError::BadFileName {
            path: path.to_owned(),
        });
    }
    crate::fsutil::write_atomic(path, bytes).map_err(|source| MapIoError::Write {
        path: path.to_owned(),
        source,
    })
}

/// A classified rectangle of cells, row 0 = top (largest y).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StateRaster {
    pub rect: CellRect,
    pub width: usize,
    pub height: usize,
    pub states: Vec<CellState>,
}

impl StateRaster {
    /// Classify every known cell of `map` inside `rect` (unknown elsewhere).
    pub(crate) fn new<M: OccupancyMap + ?Sized>(
        map: &M,
        thresholds: &Thresholds,
        rect: CellRect,
    ) -> Result<Self, MapIoError> {
        let (w, h) = (rect.width(), rect.height());
        if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE || w * h > MAX_IMAGE_PIXELS {
            return Err(MapIoError::ImageTooLarge {
                width: w,
                height: h,
            });
        }
        let (width, height) = (w as usize, h as usize);
        let mut states = vec![CellState::Unknown; width * height];
        for (c, p) in map.known_occupancy() {
            if let Some(i) = index_in(&rect, width, c) {
                if let Some(s) = states.get_mut(i) {
                    *s = thresholds.classify(Some(p));
                }
            }
        }
        Ok(Self {
            rect,
            width,
            height,
            states,
        })
    }

    /// The rectangle to draw for `map`: its known cells (a single cell if none).
    pub(crate) fn default_rect<M: OccupancyMap + ?Sized>(map: &M) -> CellRect {
        map.known_bounds()
            .unwrap_or(CellRect::point(CellIndex::new(0, 0)))
    }
}

/// Row-major index (row 0 = top) of `c` in `rect`.
fn index_in(rect: &CellRect, width: usize, c: CellIndex) -> Option<usize> {
    if !rect.contains(c) {
        return None;
    }
    let col = (c.x - rect.min.x) as usize;
    let row = (rect.max.y - c.y) as usize;
    Some(row * width + col)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::test_support::TempDir;
    use std::fs;

    #[test]
    fn atomic_write_replaces_whole_file_and_leaves_no_temporaries() {
        let dir = TempDir::new("atomic");
        let p = dir.0.join("map.txt");
        write_atomic(&p, b"first version, rather long").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second");
        let names: Vec<_> = fs::read_dir(&dir.0)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("map.txt")]);
    }

    #[test]
    fn atomic_write_failure_is_typed_and_leaves_target_untouched() {
        let dir = TempDir::new("atomic-fail");
        let p = dir.0.join("missing-subdir").join("map.txt");
        let err = write_atomic(&p, b"x").unwrap_err();
        assert!(matches!(err, MapIoError::Write { .. }), "{err}");
        assert!(err.to_string().contains("missing-subdir"));
        // Renaming onto a directory fails after the temporary was written: it must be cleaned.
        let target = dir.0.join("a-directory");
        fs::create_dir(&target).unwrap();
        assert!(write_atomic(&target, b"x").is_err());
        let names: Vec<_> = fs::read_dir(&dir.0)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a-directory")]);
    }
}
