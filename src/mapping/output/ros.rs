//! ROS map_server maps: an 8-bit binary PGM (P5) plus a YAML description, and a reader for
//! such a pair (also P2 ASCII PGMs, and any 8-bit maxval) so maps from elsewhere can be scored.
//!
//! Conventions (ROS `map_server` documentation): pixel 254 = free (white), 0 = occupied
//! (black), 205 = unknown; row 0 of the image is the top, i.e. the largest y; `origin` is the
//! world pose (x, y in metres, yaw) of the lower-left pixel; with `negate: 0` a pixel's
//! occupancy is p = (255 - value) / 255, and in `trinary` mode p > `occupied_thresh` is
//! occupied, p < `free_thresh` free, anything else unknown. 205 gives p = 0.19608, just
//! above the usual `free_thresh` of 0.196, hence that odd grey.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{write_atomic, MapIoError, StateRaster, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
use crate::mapping::grid::{CellIndex, CellRect, GridGeometry};
use crate::mapping::update::{CellState, OccupancyMap, Thresholds};

/// Keys of a map_server YAML file.
const KEYS: [&str; 7] = [
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
];
/// Finest pixel accepted, m (1 mm).
pub(super) const MIN_RESOLUTION_M: f64 = 0.001;
/// Coarsest pixel accepted, m (10 m: a pixel bigger than a room is no map).
pub(super) const MAX_RESOLUTION_M: f64 = 10.0;

pub(super) const PGM_FREE: u8 = 254;
pub(super) const PGM_OCCUPIED: u8 = 0;
pub(super) const PGM_UNKNOWN: u8 = 205;

/// How map_server turns pixels into occupancy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum RosMapMode {
    /// Each pixel is occupied, free or unknown by the two thresholds (what p3d writes).
    Trinary,
    /// Between the thresholds, occupancy is scaled from the pixel rather than unknown.
    Scale,
    /// The pixel value is the occupancy value itself, unconverted.
    Raw,
}

impl RosMapMode {
    fn name(self) -> &'static str {
        match self {
            RosMapMode::Trinary => "trinary",
            RosMapMode::Scale => "scale",
            RosMapMode::Raw => "raw",
        }
    }
}

/// The YAML half of a map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RosMapYaml {
    /// Image file, relative to the YAML file's directory unless absolute.
    pub image: String,
    /// Metres per pixel.
    pub resolution_m: f64,
    /// World pose of the lower-left pixel: x, y (m), yaw (rad; ignored, as by most of ROS).
    pub origin: [f64; 3],
    /// Whether white means occupied (`negate: 1`, p = value / 255) instead of black; p3d writes
    /// `false`.
    pub negate: bool,
    /// Occupancy probability (0..1) above which a pixel is occupied; p3d writes ROS's 0.65.
    pub occupied_thresh: f64,
    /// Occupancy probability (0..1) below which a pixel is free; p3d writes ROS's 0.196.
    pub free_thresh: f64,
    /// How map_server interprets the pixels; trinary if the file has no `mode`.
    pub mode: RosMapMode,
}

impl RosMapYaml {
    fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "image: {}", self.image);
        let _ = writeln!(s, "resolution: {}", self.resolution_m);
        let _ = writeln!(
            s,
            "origin: [{:?}, {:?}, {:?}]",
            self.origin[0], self.origin[1], self.origin[2]
        );
        let _ = writeln!(s, "negate: {}", u8::from(self.negate));
        let _ = writeln!(s, "occupied_thresh: {}", self.occupied_thresh);
        let _ = writeln!(s, "free_thresh: {}", self.free_thresh);
        let _ = writeln!(s, "mode: {}", self.mode.name());
        s
    }

    /// Parse the flat `key: value` YAML map_server writes; unknown keys are ignored, `mode`
    /// defaults to trinary.
    fn parse(text: &str, path: &Path) -> Result<Self, MapIoError> {
        let yaml_err = |line, message: String| MapIoError::Yaml {
            path: path.to_owned(),
            line,
            message,
        };
        let invalid = |key, value: &str| MapIoError::InvalidValue {
            path: path.to_owned(),
            key,
            value: value.to_owned(),
        };
        let (mut image, mut resolution, mut origin, mut negate) = (None, None, None, None);
        let (mut occ, mut free, mut mode) = (None, None, RosMapMode::Trinary);
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut known_keys = 0usize;
        for (i, raw) in text.lines().enumerate() {
            let line = strip_comment(raw).trim();
            if line.is_empty() || line == "---" {
                continue;
            }
            let Some((key, value)) = line.split_once(':') else {
                if known_keys == 0 {
                    return Err(MapIoError::NotYaml {
                        path: path.to_owned(),
                    });
                }
                return Err(yaml_err(i + 1, "expected `key: value`".to_owned()));
            };
            if KEYS.contains(&key.trim()) {
                known_keys += 1;
            }
            let value = unquote(value.trim());
            let number = |key| {
                value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| invalid(key, value))
            };
            match key.trim() {
                "image" if !value.is_empty() => image = Some(value.to_owned()),
                "image" => return Err(invalid("image", value)),
                "resolution" => {
                    let r = number("resolution")?;
                    if !(MIN_RESOLUTION_M..=MAX_RESOLUTION_M).contains(&r) {
                        return Err(MapIoError::OutOfRange {
                            path: path.to_owned(),
                            key: "resolution",
                            value: value.to_owned(),
                            range: format!("{MIN_RESOLUTION_M} to {MAX_RESOLUTION_M} m per pixel"),
                        });
                    }
                    resolution = Some(r);
                }
                "origin" => {
                    let o = parse_origin(value).ok_or_else(|| invalid("origin", value))?;
                    let limit = p3d_sim::limits::MAX_WORLD_COORD_MM / 1000.0;
                    if o[0].abs() > limit || o[1].abs() > limit {
                        return Err(MapIoError::OutOfRange {
                            path: path.to_owned(),
                            key: "origin",
                            value: value.to_owned(),
                            range: format!("x and y within ±{limit} m"),
                        });
                    }
                    origin = Some(o)
                }
                "negate" => {
                    negate = Some(match value {
                        "0" | "false" => false,
                        "1" | "true" => true,
                        _ => return Err(invalid("negate", value)),
                    })
                }
                "occupied_thresh" => occ = Some(number("occupied_thresh")?),
                "free_thresh" => free = Some(number("free_thresh")?),
                "mode" => {
                    mode = match value {
                        "trinary" => RosMapMode::Trinary,
                        "scale" => RosMapMode::Scale,
                        "raw" => RosMapMode::Raw,
                        _ => return Err(invalid("mode", value)),
                    }
                }
                _ => {}
            }
        }
        if known_keys == 0 {
            return Err(MapIoError::NotYaml {
                path: path.to_owned(),
            });
        }
        let missing = |key| MapIoError::MissingKey {
            path: path.to_owned(),
            key,
        };
        Ok(Self {
            image: image.ok_or_else(|| missing("image"))?,
            resolution_m: resolution.ok_or_else(|| missing("resolution"))?,
            origin: origin.ok_or_else(|| missing("origin"))?,
            negate: negate.ok_or_else(|| missing("negate"))?,
            occupied_thresh: occ.ok_or_else(|| missing("occupied_thresh"))?,
            free_thresh: free.ok_or_else(|| missing("free_thresh"))?,
            mode,
        })
    }
}

fn strip_comment(line: &str) -> &str {
    // A `#` starts a comment at the line start or after whitespace, outside quotes.
    let mut quote = None;
    let mut prev_space = true;
    for (i, ch) in line.char_indices() {
        match (quote, ch) {
            (None, '"' | '\'') => quote = Some(ch),
            (Some(q), c) if c == q => quote = None,
            (None, '#') if prev_space => return &line[..i],
            _ => {}
        }
        prev_space = ch.is_whitespace();
    }
    line
}

fn unquote(v: &str) -> &str {
    for q in ['"', '\''] {
        if let Some(inner) = v.strip_prefix(q).and_then(|r| r.strip_suffix(q)) {
            return inner;
        }
    }
    v
}

fn parse_origin(v: &str) -> Option<[f64; 3]> {
    let inner = v.strip_prefix('[')?.strip_suffix(']')?;
    let vals: Vec<f64> = inner
        .split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<_>>()?;
    match vals.as_slice() {
        [x, y, yaw] => Some([*x, *y, *yaw]),
        _ => None,
    }
}

/// The PGM (P5) bytes of `map` and the cell rectangle they cover (its known cells, or a
/// single unknown cell for an empty map). Row 0 is the top row.
pub fn encode_pgm<M: OccupancyMap + ?Sized>(
    map: &M,
    thresholds: &Thresholds,
) -> Result<(Vec<u8>, CellRect), MapIoError> {
    let rect = StateRaster::default_rect(map);
    let raster = StateRaster::new(map, thresholds, rect)?;
    let mut out = format!(
        "P5\n# p3d occupancy map, {} mm per pixel\n{} {}\n255\n",
        map.geometry().resolution_mm(),
        raster.width,
        raster.height
    )
    .into_bytes();
    out.extend(raster.states.iter().map(|s| match s {
        CellState::Free => PGM_FREE,
        CellState::Occupied => PGM_OCCUPIED,
        CellState::Unknown => PGM_UNKNOWN,
    }));
    Ok((out, rect))
}

/// Paths of a written map.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RosMapFiles {
    /// The YAML description, as asked for.
    pub yaml: PathBuf,
    /// The image beside it: the YAML path with extension `.pgm`.
    pub pgm: PathBuf,
}

/// Write `map` as `yaml_path` plus a PGM of the same stem beside it (`map.yaml` ->
/// `map.pgm`, referenced as `image: map.pgm`). The PGM goes first so that the YAML never
/// names a missing image. The YAML thresholds are ROS's defaults (0.65 / 0.196); the pixels are
/// classified with `thresholds`.
pub fn write_ros_map<M: OccupancyMap + ?Sized>(
    yaml_path: &Path,
    map: &M,
    thresholds: &Thresholds,
) -> Result<RosMapFiles, MapIoError> {
    let pgm_path = yaml_path.with_extension("pgm");
    let image = pgm_path
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|n| !n.starts_with('.') && yaml_path.file_stem().is_some())
        .ok_or_else(|| MapIoError::BadFileName {
            path: yaml_path.to_owned(),
        })?
        .to_owned();
    let (pgm, rect) = encode_pgm(map, thresholds)?;
    let geom = map.geometry();
    let corner = geom.cell_corner(rect.min);
    let yaml = RosMapYaml {
        image,
        resolution_m: geom.resolution_mm() / 1000.0,
        origin: [corner.x / 1000.0, corner.y / 1000.0, 0.0],
        negate: false,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode: RosMapMode::Trinary,
    };
    write_atomic(&pgm_path, &pgm)?;
    write_atomic(yaml_path, yaml.to_text().as_bytes())?;
    Ok(RosMapFiles {
        yaml: yaml_path.to_owned(),
        pgm: pgm_path,
    })
}

/// A map read back from PGM + YAML.
#[derive(Clone, Debug, PartialEq)]
pub struct RosMap {
    /// The YAML description.
    pub yaml: RosMapYaml,
    /// Image width, pixels (one grid cell each).
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Pixel values scaled to 0..=255, row 0 = top.
    pub pixels: Vec<u8>,
    geometry: GridGeometry,
}

/// Read a map_server YAML and the image it names.
pub fn read_ros_map(yaml_path: &Path) -> Result<RosMap, MapIoError> {
    let text = crate::fsutil::read_text_io(yaml_path, crate::fsutil::MAX_TEXT_BYTES).map_err(
        |source| MapIoError::Read {
            path: yaml_path.to_owned(),
            source,
        },
    )?;
    let yaml = RosMapYaml::parse(&text, yaml_path)?;
    let image_path = match Path::new(&yaml.image) {
        p if p.is_absolute() => p.to_owned(),
        p => yaml_path.parent().unwrap_or(Path::new(".")).join(p),
    };
    let bytes = crate::fsutil::read_bytes_io(&image_path, crate::fsutil::MAX_PGM_BYTES).map_err(
        |source| MapIoError::Read {
            path: image_path.clone(),
            source,
        },
    )?;
    let (width, height, pixels) = parse_pgm(&bytes).map_err(|message| MapIoError::Pgm {
        path: image_path,
        message,
    })?;
    let origin = nalgebra::Point2::new(yaml.origin[0] * 1000.0, yaml.origin[1] * 1000.0);
    let geometry = GridGeometry::new(yaml.resolution_m * 1000.0, origin).map_err(|e| {
        MapIoError::InvalidValue {
            path: yaml_path.to_owned(),
            key: "resolution/origin",
            value: e.to_string(),
        }
    })?;
    Ok(RosMap {
        yaml,
        width,
        height,
        pixels,
        geometry,
    })
}

/// Decode an 8-bit PGM (P5 binary or P2 ASCII) into (width, height, pixels scaled to 255).
pub(crate) fn parse_pgm(bytes: &[u8]) -> Result<(usize, usize, Vec<u8>), String> {
    let ascii = match bytes.get(..2) {
        Some(b"P5") => false,
        Some(b"P2") => true,
        _ => return Err("does not start with P5 or P2".into()),
    };
    let mut pos = 2;
    let mut header = [0u64; 3];
    for (slot, name) in header.iter_mut().zip(["width", "height", "maxval"]) {
        *slot = next_number(bytes, &mut pos).ok_or_else(|| format!("bad or missing {name}"))?;
    }
    let [w, h, maxval] = header;
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE || w * h > MAX_IMAGE_PIXELS {
        return Err(format!("unsupported size {w} x {h}"));
    }
    if !(1..=255).contains(&maxval) {
        return Err(format!("maxval {maxval} not supported (8-bit images only)"));
    }
    let n = (w * h) as usize;
    let raw: Vec<u64> = if ascii {
        (0..n)
            .map(|_| next_number(bytes, &mut pos))
            .collect::<Option<_>>()
            .ok_or("truncated pixel data")?
    } else {
        // Exactly one whitespace byte separates maxval from the pixels.
        let data = bytes
            .get(pos + 1..pos + 1 + n)
            .ok_or_else(|| format!("truncated: expected {n} pixel bytes"))?;
        data.iter().map(|&b| u64::from(b)).collect()
    };
    let pixels = raw
        .into_iter()
        .map(|v| (v <= maxval).then(|| ((v * 255 + maxval / 2) / maxval) as u8))
        .collect::<Option<Vec<u8>>>()
        .ok_or_else(|| format!("pixel value above maxval {maxval}"))?;
    Ok((w as usize, h as usize, pixels))
}

/// Next decimal number after whitespace and `#` comments; `pos` ends on the byte after it.
fn next_number(bytes: &[u8], pos: &mut usize) -> Option<u64> {
    loop {
        match bytes.get(*pos)? {
            b'#' => {
                while bytes.get(*pos).is_some_and(|&b| b != b'\n') {
                    *pos += 1;
                }
            }
            b if b.is_ascii_whitespace() => *pos += 1,
            _ => break,
        }
    }
    let start = *pos;
    while bytes.get(*pos).is_some_and(u8::is_ascii_digit) {
        *pos += 1;
    }
    std::str::from_utf8(bytes.get(start..*pos)?)
        .ok()?
        .parse()
        .ok()
}

impl RosMap {
    /// Pixel of cell `c` (cell (0, 0) = lower-left pixel).
    fn pixel_of(&self, c: CellIndex) -> Option<u8> {
        let col = usize::try_from(c.x).ok().filter(|&x| x < self.width)?;
        let up = usize::try_from(c.y).ok().filter(|&y| y < self.height)?;
        self.pixels
            .get((self.height - 1 - up) * self.width + col)
            .copied()
    }

    /// map_server's interpretation of a pixel value: occupancy, `None` = unknown.
    pub fn occupancy_of_pixel(&self, v: u8) -> Option<f32> {
        let p = if self.yaml.negate {
            f64::from(v) / 255.0
        } else {
            f64::from(255 - v) / 255.0
        };
        match self.yaml.mode {
            RosMapMode::Raw => (v <= 100).then(|| f32::from(v) / 100.0),
            _ if p > self.yaml.occupied_thresh => Some(1.0),
            _ if p < self.yaml.free_thresh => Some(0.0),
            RosMapMode::Scale => Some(p as f32),
            RosMapMode::Trinary => None,
        }
    }
}

impl OccupancyMap for RosMap {
    fn geometry(&self) -> GridGeometry {
        self.geometry
    }

    fn occupancy(&self, cell: CellIndex) -> Option<f32> {
        self.occupancy_of_pixel(self.pixel_of(cell)?)
    }

    fn known_bounds(&self) -> Option<CellRect> {
        self.known_occupancy().fold(None, |r, (c, _)| {
            Some(r.map_or(CellRect::point(c), |r: CellRect| {
                r.union(&CellRect::point(c))
            }))
        })
    }

    fn known_occupancy(&self) -> Box<dyn Iterator<Item = (CellIndex, f32)> + '_> {
        Box::new(self.pixels.iter().enumerate().filter_map(move |(i, &v)| {
            let c = CellIndex::new(
                (i % self.width) as i32,
                (self.height - 1 - i / self.width) as i32,
            );
            self.occupancy_of_pixel(v).map(|p| (c, p))
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::grid::OccupancyGrid;
    use crate::mapping::test_support::FixedMap as Fixed;
    use crate::mapping::test_support::TempDir;
    use nalgebra::Point2;
    use proptest::prelude::*;

    fn sample_map() -> Fixed {
        let g = GridGeometry::new(50.0, Point2::new(-25.0, 10.0)).unwrap();
        let mut grid = OccupancyGrid::new(g, -1.0);
        for x in -30..20 {
            for y in -7..12 {
                let v = if x == -30 || y == 11 {
                    0.9
                } else if (x + y) % 7 == 0 {
                    0.5
                } else {
                    0.05
                };
                grid.set(CellIndex::new(x, y), v);
            }
        }
        Fixed(grid)
    }

    #[test]
    fn write_then_read_round_trips_states_and_geometry() {
        let dir = TempDir::new("ros");
        let map = sample_map();
        let t = Thresholds::default();
        let files = write_ros_map(&dir.0.join("lab.yaml"), &map, &t).unwrap();
        assert_eq!(files.pgm, dir.0.join("lab.pgm"));
        let yaml = std::fs::read_to_string(&files.yaml).unwrap();
        assert!(yaml.contains("image: lab.pgm\n") && yaml.contains("resolution: 0.05\n"));
        assert!(yaml.contains("negate: 0\n") && yaml.contains("mode: trinary\n"));
        assert!(yaml.contains("occupied_thresh: 0.65\n") && yaml.contains("free_thresh: 0.196\n"));
        // Lower-left pixel = cell (-30, -7): corner (-25 - 1500, 10 - 350) mm.
        assert!(yaml.contains("origin: [-1.525, -0.34, 0.0]\n"), "{yaml}");
        let pgm = std::fs::read(&files.pgm).unwrap();
        assert!(pgm.starts_with(b"P5\n"));
        // Top row is y = 11, all occupied.
        let back = read_ros_map(&files.yaml).unwrap();
        assert_eq!((back.width, back.height), (50, 19));
        assert!(back.pixels[..50].iter().all(|&v| v == PGM_OCCUPIED));
        // Read-back cells are in the PGM's own frame: compare through world positions.
        let g = map.geometry();
        for x in -30..20 {
            for y in -7..12 {
                let c = CellIndex::new(x, y);
                let w = g.cell_center(c);
                let c2 = back.geometry().world_to_cell(w).unwrap();
                assert_eq!(back.classify(c2, &t), map.classify(c, &t), "{c:?}");
            }
        }
        assert_eq!(
            back.geometry().cell_center(CellIndex::new(0, 0)),
            g.cell_center(CellIndex::new(-30, -7))
        );
    }

    #[test]
    fn reader_reports_malformed_files_with_typed_errors() {
        let dir = TempDir::new("ros-bad");
        let good_pgm = b"P5\n2 2\n255\n\x00\xfe\xcd\x00".to_vec();
        std::fs::write(dir.0.join("m.pgm"), &good_pgm).unwrap();
        let base = "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
        let write = |name: &str, text: &str| {
            let p = dir.0.join(name);
            std::fs::write(&p, text).unwrap();
            p
        };
        let ok = read_ros_map(&write("ok.yaml", base)).unwrap();
        assert_eq!(ok.occupancy(CellIndex::new(0, 1)), Some(1.0));
        assert_eq!(ok.occupancy(CellIndex::new(1, 1)), Some(0.0));
        assert_eq!(ok.occupancy(CellIndex::new(0, 0)), None);
        assert_eq!(ok.occupancy(CellIndex::new(5, 0)), None);

        let e = read_ros_map(&write("a.yaml", &base.replace("negate: 0\n", ""))).unwrap_err();
        assert!(
            matches!(e, MapIoError::MissingKey { key: "negate", .. }),
            "{e}"
        );
        let e = read_ros_map(&write("b.yaml", &base.replace("0.05", "fast"))).unwrap_err();
        assert!(
            matches!(
                e,
                MapIoError::InvalidValue {
                    key: "resolution",
                    ..
                }
            ),
            "{e}"
        );
        let e = read_ros_map(&write("c.yaml", &base.replace("0.05", "-1"))).unwrap_err();
        assert!(
            matches!(
                e,
                MapIoError::OutOfRange {
                    key: "resolution",
                    ..
                }
            ),
            "{e}"
        );
        let e =
            read_ros_map(&write("d.yaml", &base.replace("[0.0, 0.0, 0.0]", "[1, 2]"))).unwrap_err();
        assert!(
            matches!(e, MapIoError::InvalidValue { key: "origin", .. }),
            "{e}"
        );
        let e = read_ros_map(&write("e.yaml", &format!("{base}just some words\n"))).unwrap_err();
        assert!(matches!(e, MapIoError::Yaml { line: 7, .. }), "{e}");
        let e = read_ros_map(&write("f.yaml", &base.replace("m.pgm", "nope.pgm"))).unwrap_err();
        assert!(matches!(e, MapIoError::Read { .. }), "{e}");
        let e = read_ros_map(&dir.0.join("absent.yaml")).unwrap_err();
        assert!(matches!(e, MapIoError::Read { .. }), "{e}");
        for (name, bytes) in [
            ("t.pgm", &b"P5\n2 2\n255\n\x00\xfe"[..]),
            ("u.pgm", &b"P6\n2 2\n255\n\x00\x00\x00\x00"[..]),
            ("v.pgm", &b"P5\n2 2\n65535\n\x00\x00\x00\x00"[..]),
            ("w.pgm", &b"P5\n99999999 99999999\n255\n"[..]),
            ("x.pgm", &b"P2\n2 2\n255\n0 254 205\n"[..]),
        ] {
            std::fs::write(dir.0.join(name), bytes).unwrap();
            let e = read_ros_map(&write("g.yaml", &base.replace("m.pgm", name))).unwrap_err();
            assert!(matches!(e, MapIoError::Pgm { .. }), "{name}: {e}");
        }
    }

    #[test]
    fn yaml_comments_quotes_and_modes() {
        let p = Path::new("x.yaml");
        let y = RosMapYaml::parse(
            "# a map\nimage: \"my map.pgm\" # trailing\nresolution: 0.1\norigin: [ -1.5 , 2 , 0 ]\nnegate: 1\noccupied_thresh: 0.7\nfree_thresh: 0.2\nmode: scale\nextra: ignored\n",
            p,
        )
        .unwrap();
        assert_eq!(y.image, "my map.pgm");
        assert_eq!(y.origin, [-1.5, 2.0, 0.0]);
        assert!(y.negate);
        assert_eq!(y.mode, RosMapMode::Scale);
        assert_eq!(RosMapYaml::parse(&y.to_text(), p).unwrap(), y);
    }

    #[test]
    fn ascii_pgm_and_maxval_scaling() {
        let (w, h, px) = parse_pgm(b"P2\n# comment\n3 1\n15\n0 15 7\n").unwrap();
        assert_eq!((w, h), (3, 1));
        assert_eq!(px, vec![0, 255, 119]);
    }

    proptest! {
        #[test]
        fn pgm_parser_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..64), prefix in 0usize..3) {
            let mut input = [&b"P5\n"[..], b"P2 ", b""][prefix].to_vec();
            input.extend(bytes);
            let _ = parse_pgm(&input);
        }

        #[test]
        fn yaml_parser_never_panics(text in "[ -~\n]{0,200}") {
            let _ = RosMapYaml::parse(&text, Path::new("p.yaml"));
        }
    }
}
