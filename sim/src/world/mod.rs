//! The simulated world: obstacle segments from an ARIA map, the start pose, and the geometric
//! queries the simulator runs every physics step (laser rays, sonar cones, body collision).
//!
//! Units are millimetres and radians; angles are counter-clockwise from +x in map coordinates.
//! Everything here is deterministic: the same map and query always give the same answer.

mod build;
pub mod bundled;
mod cone;
mod contact;
pub mod generate;
mod geom;
mod index;
pub mod mapfile;
mod query;

#[cfg(test)]
mod bundled_tests;
#[cfg(test)]
mod query_tests;

use nalgebra::{Isometry2, Point2};

pub use bundled::{bundled, bundled_names, is_built_in, resolve, GENERATED_PREFIX};
pub use cone::Beam;
pub use mapfile::{
    Cairn, LatLongAlt, MapError, MapFile, MapFormat, MapLine, MetaEntry, SourceSection,
};

use geom::Prepared;
use index::Grid;

/// Side of the square drawn around each `DATA` point when the map's `Resolution` is 0 or missing
/// (MobileSim's default `--resolution`).
pub const DEFAULT_POINT_SIZE_MM: f64 = 20.0;

/// How a surface reflects sound, for a later specular sonar model.
///
/// `LINES` are drawn walls (flat, hard): [`Surface::Smooth`]. `DATA` points come from laser scans of
/// whatever was there (furniture, clutter); the little squares drawn around them are an artefact of
/// the grid, so treating their edges as mirrors would invent reflections: [`Surface::Rough`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Surface {
    Smooth,
    Rough,
}

/// One obstacle edge, mm in map coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub a: Point2<f64>,
    pub b: Point2<f64>,
    pub surface: Surface,
}

/// Axis-aligned bounding box, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Point2<f64>,
    pub max: Point2<f64>,
}

impl Aabb {
    pub fn contains(&self, p: Point2<f64>) -> bool {
        (self.min.x..=self.max.x).contains(&p.x) && (self.min.y..=self.max.y).contains(&p.y)
    }
}

/// The nearest surface along a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// From the ray origin, mm.
    pub distance: f64,
    pub point: Point2<f64>,
    /// Index into [`World::segments`].
    pub segment_index: usize,
    /// Angle between the ray and the surface normal, `[0, pi/2]` rad; 0 is head-on.
    pub incidence_angle: f64,
}

/// The nearest surface point inside a sector (a sonar cone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConeHit {
    /// From the apex, mm.
    pub distance: f64,
    pub point: Point2<f64>,
    /// Index into [`World::segments`].
    pub segment_index: usize,
    /// Angle between the line apex -> point and the surface normal, `[0, pi/2]` rad. 0 means the
    /// point is the foot of the perpendicular from the apex (a wall squarely in view); a larger value
    /// means the nearest point is an edge of the cone or a segment end, seen obliquely.
    pub incidence_angle: f64,
}

/// Where a body polygon overlaps one world segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Index into [`World::segments`].
    pub segment_index: usize,
    /// The part of the segment inside the polygon runs from `entry` to `exit` (equal if it only
    /// touches). For bumpers, take `point` into the robot frame with
    /// `pose.inverse_transform_point(&contact.point)`.
    pub entry: Point2<f64>,
    pub exit: Point2<f64>,
    /// Midpoint of `entry`..`exit`.
    pub point: Point2<f64>,
}

/// Obstacles plus a spatial index, built once per map and then only queried.
#[derive(Debug, Clone)]
pub struct World {
    segments: Vec<Segment>,
    prepared: Vec<Prepared>,
    grid: Grid,
    start: Isometry2<f64>,
    origin: Option<LatLongAlt>,
    bounds: Aabb,
}

impl World {
    /// Builds the world MobileSim would build from this map: every `LINES` entry as a smooth segment,
    /// every `DATA` point as a rough square of side `Resolution` (20 mm if 0 or missing), the start
    /// pose from [`MapFile::start_pose`]. Extra sensor sources of Ex maps are not obstacles (see
    /// [`mapfile`]).
    pub fn from_map(map: &MapFile) -> World {
        let mut segments: Vec<Segment> = map
            .lines
            .iter()
            .map(|l| Segment {
                a: l.a,
                b: l.b,
                surface: Surface::Smooth,
            })
            .collect();
        let size = map
            .resolution_mm
            .filter(|r| *r > 0.0 && r.is_finite())
            .unwrap_or(DEFAULT_POINT_SIZE_MM);
        segments.extend(build::point_squares(&map.points, size));
        let mut world = World::from_segments(segments, map.start_pose());
        world.origin = map.origin;
        world
    }

    /// Builds a world from explicit segments. Zero-length and non-finite segments are dropped,
    /// because no ray or body can meaningfully hit them.
    pub fn from_segments(segments: Vec<Segment>, start: Isometry2<f64>) -> World {
        let (segments, prepared): (Vec<Segment>, Vec<Prepared>) = segments
            .into_iter()
            .filter_map(|s| Prepared::new(s.a, s.b).map(|p| (s, p)))
            .unzip();
        let grid = Grid::build(&prepared);
        let bounds = build::bounds(&segments, start.translation.vector.into());
        World {
            segments,
            prepared,
            grid,
            start,
            origin: None,
            bounds,
        }
    }

    /// A world without obstacles (MobileSim's `--nomap`), robot at the origin.
    pub fn empty() -> World {
        World::from_segments(Vec::new(), Isometry2::identity())
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Robot start pose (mm, rad).
    pub fn start_pose(&self) -> Isometry2<f64> {
        self.start
    }

    /// The map's `OriginLatLongAlt`, for simulated GPS.
    pub fn origin_lat_long_alt(&self) -> Option<LatLongAlt> {
        self.origin
    }

    /// Bounding box of all segments and the start position.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }
}
