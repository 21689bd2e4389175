//! ARIA `.map` files: the world description MobileSim loads with `-m` (protocol.md §7.1).
//!
//! [`MapFile::parse`] turns the text into typed data and [`MapFile::to_map_string`] writes it back,
//! so maps built by the mapper can be saved in the format every ARIA tool reads and loaded again.
//!
//! What is kept and what is derived:
//! * `LINES`, `DATA`, `Cairn:`, `Resolution:` and `OriginLatLongAlt:` are parsed into typed fields.
//! * `MinPos`, `MaxPos`, `NumPoints`, `LineMinPos`, `LineMaxPos`, `NumLines`, `PointsAreSorted` and
//!   `LinesAreSorted` describe the data, so they are checked (a malformed number is an error) and then
//!   dropped; the writer recomputes them. The reference says not to trust the counts, and keeping stale
//!   copies would let an edited map lie about itself.
//! * Every other `Keyword: value` line (`MapInfo`, `Sources`, `Display`, `CustomInfo`, per-source
//!   `<src>MinPos`, unknown keywords, ...) is preserved verbatim, in file order, in [`MapFile::extra`].
//! * `<src>_LINES` / `<src>_DATA` sections of `2D-Map-Ex*` maps are parsed and preserved in
//!   [`MapFile::sources`]; the simulator's [`World`](super::World) does **not** treat them as obstacles,
//!   because they are other sensors' views of the same surfaces and would double every wall.
//!
//! Tolerances beyond the reference: coordinates may carry decimals or exponents (written back in the
//! shortest exact form), CRLF line ends and a UTF-8 byte-order mark are accepted, and keyword lines are
//! accepted anywhere, including inside a data section. Parsing never panics; every malformed line is a
//! [`MapError`] naming its 1-based line number.

mod grammar;
mod writer;

#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry2, Point2, Vector2};
use thiserror::Error;

use crate::limits::{read_bounded, ReadError, MAX_MAP_BYTES};

/// The intro line (line 1) of a map file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum MapFormat {
    /// `2D-Map`.
    #[default]
    Plain,
    /// `2D-Map-Ex<suffix>`, e.g. suffix `""`, `"2"`, `"4"`: maps with several sensor sources.
    Extended(String),
}

/// One `LINES` entry: a wall segment, millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapLine {
    /// First endpoint (`x1 y1`), mm, map frame.
    pub a: Point2<f64>,
    /// Second endpoint (`x2 y2`), mm, map frame.
    pub b: Point2<f64>,
}

/// Georeference of map (0,0): `OriginLatLongAlt: lat lon alt` (WGS84 degrees, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatLongAlt {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude, metres.
    pub alt_m: f64,
}

/// A map object: `Cairn: <Type> <X> <Y> <Theta> "<InternalName>" <IconName> "<Label>" [type data]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cairn {
    /// `RobotHome`, `Dock`, `Goal`, `ForbiddenLine`, or a custom type from `MapInfo`.
    pub kind: String,
    /// Position, mm, map frame.
    pub x_mm: f64,
    /// Position, mm, map frame.
    pub y_mm: f64,
    /// Counter-clockwise degrees, as written in the file.
    pub theta_deg: f64,
    /// Unquoted; normally empty.
    pub internal_name: String,
    /// Normally `ICON`.
    pub icon: String,
    /// Unquoted label.
    pub label: String,
    /// Type-specific tokens (e.g. `x1 y1 x2 y2` of a `ForbiddenLine`), kept as written, quotes included.
    pub data: Vec<String>,
}

impl Cairn {
    /// Pose in map coordinates (mm, radians).
    pub fn pose(&self) -> Isometry2<f64> {
        Isometry2::new(
            Vector2::new(self.x_mm, self.y_mm),
            self.theta_deg.to_radians(),
        )
    }
}

/// A `Keyword: value` line kept verbatim (keyword without its colon, value trimmed).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetaEntry {
    /// The keyword as written, without the trailing colon (e.g. `MapInfo`).
    pub keyword: String,
    /// Everything after the colon, trimmed, quotes and all.
    pub value: String,
}

/// The `<name>_LINES` and `<name>_DATA` sections of one extra sensor source in an Ex map.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SourceSection {
    /// The source prefix, e.g. `Sonar` for `Sonar_LINES` / `Sonar_DATA`.
    pub name: String,
    /// `<name>_LINES` entries, mm.
    pub lines: Vec<MapLine>,
    /// `<name>_DATA` points, mm.
    pub points: Vec<Point2<f64>>,
}

/// A parsed ARIA map file. Units: millimetres, x right, y up, angles as documented per field.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MapFile {
    /// The intro line: plain `2D-Map` or an extended `2D-Map-Ex*`.
    pub format: MapFormat,
    /// `Resolution:` in mm; `Some(0.0)` is common in hand-drawn maps.
    pub resolution_mm: Option<f64>,
    /// `OriginLatLongAlt:`, if the map is georeferenced.
    pub origin: Option<LatLongAlt>,
    /// The `LINES` section: wall segments, the obstacles the simulator collides with and senses.
    pub lines: Vec<MapLine>,
    /// The `DATA` section: scanned points, mm; obstacles too (the world draws each as a square of
    /// side `Resolution`).
    pub points: Vec<Point2<f64>>,
    /// `Cairn:` lines (home, docks, goals, forbidden lines, ...), in file order.
    pub cairns: Vec<Cairn>,
    /// Extra sensor sources of an `2D-Map-Ex*` map, in file order; not obstacles.
    pub sources: Vec<SourceSection>,
    /// Keyword lines not interpreted above, in file order.
    pub extra: Vec<MetaEntry>,
}

/// Why a map file could not be read. Every parse variant carries the 1-based line number.
#[derive(Debug, Error)]
pub enum MapError {
    /// The file could not be opened or read.
    #[error("cannot read map file {path}: {source}")]
    Io {
        /// The file asked for.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// Line 1 is neither `2D-Map` nor `2D-Map-Ex<suffix>`.
    #[error("line 1: not an ARIA map: expected `2D-Map` or `2D-Map-Ex...`, found {found:?}")]
    BadIntro {
        /// The start of what line 1 holds (a short excerpt, not the whole line).
        found: String,
    },
    /// A `LINES` or `DATA` entry without exactly 4 or 2 values.
    #[error("line {line}: a {section} entry needs {expected} numbers, found {found} values")]
    WrongTokenCount {
        /// 1-based line number.
        line: usize,
        /// The section the entry is in, e.g. `LINES`, `DATA`, `Sonar_LINES`.
        section: String,
        /// Numbers an entry of that section has: 4 for lines, 2 for points.
        expected: usize,
        /// Whitespace-separated values on the line.
        found: usize,
    },
    /// A value that does not parse as a finite `f64` (NaN and infinities are rejected).
    #[error("line {line}: {token:?} is not a finite number")]
    NotANumber {
        /// 1-based line number.
        line: usize,
        /// The offending token (its start, if long).
        token: String,
    },
    /// A `Cairn:` line with too few fields or a bad number or quoting.
    #[error("line {line}: bad Cairn: {reason}")]
    BadCairn {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A keyword this parser interprets or checks (`Resolution`, `OriginLatLongAlt`, `MinPos`,
    /// `NumPoints`, ...) whose value is malformed.
    #[error("line {line}: bad {keyword}: {reason}")]
    BadKeyword {
        /// 1-based line number.
        line: usize,
        /// The keyword, without its colon.
        keyword: String,
        /// What is wrong with the value.
        reason: String,
    },
    /// Text that is neither blank, a keyword line nor a section header, before any section.
    #[error("line {line}: unexpected text before the first LINES/DATA section: {text:?}")]
    UnexpectedLine {
        /// 1-based line number.
        line: usize,
        /// The offending text.
        text: String,
    },
    /// The file is over the size limit ([`MAX_MAP_BYTES`]); nothing was parsed.
    #[error("{path} is larger than {limit} bytes, the largest map p3d loads")]
    TooLarge {
        /// The file asked for.
        path: PathBuf,
        /// The limit, bytes.
        limit: u64,
    },
    /// The file is not valid UTF-8.
    #[error("{path} is not a text file (not UTF-8)")]
    NotText {
        /// The file asked for.
        path: PathBuf,
    },
    /// The text has too many lines ([`MAX_MAP_LINES`](crate::limits::MAX_MAP_LINES)); counted
    /// before parsing.
    #[error("the map has more than {limit} lines, the most p3d loads")]
    TooManyLines {
        /// The limit, text lines.
        limit: usize,
    },
    /// A coordinate beyond ±[`MAX_WORLD_COORD_MM`](crate::limits::MAX_WORLD_COORD_MM).
    #[error(
        "line {line}: coordinate {value} mm is beyond ±{limit} mm, the largest world p3d handles"
    )]
    OutOfRange {
        /// 1-based line number.
        line: usize,
        /// The coordinate, mm.
        value: f64,
        /// The limit, mm.
        limit: f64,
    },
    /// A generated world's name (`random:SEED`) whose seed is not a `u64`.
    #[error(
        "a generated world is random:SEED with SEED a whole number from 0 to {}, not random:{seed}",
        u64::MAX
    )]
    BadSeed {
        /// The text after `random:`.
        seed: String,
    },
}

impl MapError {
    /// The 1-based line the error refers to (`None` for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            MapError::Io { .. }
            | MapError::TooLarge { .. }
            | MapError::NotText { .. }
            | MapError::TooManyLines { .. }
            | MapError::BadSeed { .. } => None,
            MapError::BadIntro { .. } => Some(1),
            MapError::WrongTokenCount { line, .. }
            | MapError::NotANumber { line, .. }
            | MapError::BadCairn { line, .. }
            | MapError::BadKeyword { line, .. }
            | MapError::UnexpectedLine { line, .. }
            | MapError::OutOfRange { line, .. } => Some(*line),
        }
    }

    /// The error without any text copied from the file, for logs of loads that someone else
    /// asked for (SIM_CTRL): a file outside the map folders must not leak into the log.
    pub fn summary(&self) -> String {
        let at = |what: &str| match self.line() {
            Some(l) => format!("line {l}: {what}"),
            None => what.to_owned(),
        };
        match self {
            MapError::Io { source, .. } => format!("cannot read the file: {source}"),
            MapError::BadIntro { .. } => at("not an ARIA map (no 2D-Map line)"),
            MapError::NotANumber { .. } => at("a value is not a finite number"),
            MapError::BadCairn { .. } => at("bad Cairn line"),
            MapError::BadKeyword { keyword, .. } => at(&format!("bad {keyword} line")),
            MapError::UnexpectedLine { .. } => at("unexpected text before LINES/DATA"),
            MapError::WrongTokenCount { .. }
            | MapError::TooLarge { .. }
            | MapError::NotText { .. }
            | MapError::TooManyLines { .. }
            | MapError::OutOfRange { .. }
            | MapError::BadSeed { .. } => self.to_string(),
        }
    }
}

impl MapFile {
    /// Parses the text of a `.map` file.
    pub fn parse(text: &str) -> Result<MapFile, MapError> {
        grammar::parse(text)
    }

    /// Reads and parses a `.map` file of at most [`MAX_MAP_BYTES`] bytes and
    /// [`MAX_MAP_LINES`](crate::limits::MAX_MAP_LINES) lines.
    pub fn load(path: impl AsRef<Path>) -> Result<MapFile, MapError> {
        let path = path.as_ref();
        let bytes = read_bounded(path, MAX_MAP_BYTES).map_err(|e| match e {
            ReadError::Io { path, source } => MapError::Io { path, source },
            ReadError::TooLarge { path, limit } => MapError::TooLarge { path, limit },
        })?;
        let text = String::from_utf8(bytes).map_err(|_| MapError::NotText {
            path: path.to_path_buf(),
        })?;
        MapFile::parse(&text)
    }

    /// Writes the map in ARIA's format; [`MapFile::parse`] reads it back to an equal `MapFile`.
    ///
    /// Strings that the format cannot carry are made safe rather than rejected: double quotes in
    /// labels and names become `'`, line breaks become spaces, whitespace in bare tokens (type, icon)
    /// becomes `_`.
    pub fn to_map_string(&self) -> String {
        writer::write(self)
    }

    /// Where MobileSim puts the robot: the first `RobotHome` cairn (exact name, case-insensitive),
    /// else the first `Dock`, else the origin (protocol.md §7.3).
    pub fn start_pose(&self) -> Isometry2<f64> {
        self.first_cairn_of_kind("RobotHome")
            .or_else(|| self.first_cairn_of_kind("Dock"))
            .map_or_else(Isometry2::identity, Cairn::pose)
    }

    fn first_cairn_of_kind(&self, kind: &str) -> Option<&Cairn> {
        self.cairns
            .iter()
            .find(|c| c.kind.eq_ignore_ascii_case(kind))
    }

    /// Bounding box (min, max) of the `DATA` points, as the writer's `MinPos`/`MaxPos`.
    pub fn points_bounds(&self) -> Option<(Point2<f64>, Point2<f64>)> {
        bounds_of(self.points.iter().copied())
    }

    /// Bounding box (min, max) of the `LINES` endpoints, as the writer's `LineMinPos`/`LineMaxPos`.
    pub fn lines_bounds(&self) -> Option<(Point2<f64>, Point2<f64>)> {
        bounds_of(self.lines.iter().flat_map(|l| [l.a, l.b]))
    }
}

fn bounds_of(points: impl Iterator<Item = Point2<f64>>) -> Option<(Point2<f64>, Point2<f64>)> {
    points.fold(None, |acc, p| {
        Some(match acc {
            None => (p, p),
            Some((lo, hi)) => (
                Point2::new(lo.x.min(p.x), lo.y.min(p.y)),
                Point2::new(hi.x.max(p.x), hi.y.max(p.y)),
            ),
        })
    })
}
