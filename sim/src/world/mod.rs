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
pub(crate) use geom::Wedge;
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
    /// A flat, hard surface that reflects specularly (`LINES` walls).
    Smooth,
    /// A surface that scatters (the squares around `DATA` points).
    Rough,
}

/// One obstacle edge, mm in map coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First endpoint, mm.
    pub a: Point2<f64>,
    /// Second endpoint, mm.
    pub b: Point2<f64>,
    /// How the edge reflects sonar, from the map section it came from.
    pub surface: Surface,
}

/// Axis-aligned bounding box, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower-left corner (smallest x and y), mm.
    pub min: Point2<f64>,
    /// Upper-right corner (largest x and y), mm.
    pub max: Point2<f64>,
}

impl Aabb {
    /// Whether `p` lies inside or on the edge of the box.
    pub fn contains(&self, p: Point2<f64>) -> bool {
        (self.min.x..=self.max.x).contains(&p.x) && (self.min.y..=self.max.y).contains(&p.y)
    }
}

/// The nearest surface along a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// From the ray origin, mm.
    pub distance: f64,
    /// Where the ray meets the surface, mm, map frame.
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
    /// The nearest surface point inside the sector, mm, map frame.
    pub point: Point2<f64>,
    /// Index into [`World::segments`].
    pub segment_index: usize,
    /// Angle between the line apex -> point and the surface normal, `[0, pi/2]` rad. 0 means the
    /// point is the foot of the perpendicular from the apex (a wall squarely in view); a larger value
    /// means the nearest point is an edge of the cone or a segment end, seen obliquely.
    pub incidence_angle: f64,
}

/// A ray is a sector of zero width: what it hits is what such a sector sees.
impl From<RayHit> for ConeHit {
    fn from(h: RayHit) -> ConeHit {
        ConeHit {
            distance: h.distance,
            point: h.point,
            segment_index: h.segment_index,
            incidence_angle: h.incidence_angle,
        }
    }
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
    /// Other end of the overlapping part, mm, map frame (see `entry`).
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
    /// Per segment, whether each end (a, b) is an edge or corner rather than the joint of
    /// two collinear pieces of one wall.
    ends: Vec<[bool; 2]>,
    /// The segments are the edges of one convex polygon, counter-clockwise (a robot's body:
    /// [`World::convex_outline`]): from outside, only the edges facing a point can be the
    /// nearest it sees.
    convex: bool,
}

/// Ends closer than this are one point, mm.
const JOINT_MM: f64 = 1.0;

/// For every segment end: `false` where another segment continues it in a straight line (a
/// wall drawn in pieces), `true` otherwise (a wall's end, a convex or a concave corner).
fn segment_ends(segments: &[Segment]) -> Vec<[bool; 2]> {
    use std::collections::HashMap;
    let key = |p: Point2<f64>| {
        (
            (p.x / JOINT_MM).round() as i64,
            (p.y / JOINT_MM).round() as i64,
        )
    };
    let mut at: HashMap<(i64, i64), Vec<(usize, bool)>> = HashMap::new();
    for (i, s) in segments.iter().enumerate() {
        at.entry(key(s.a)).or_default().push((i, false));
        at.entry(key(s.b)).or_default().push((i, true));
    }
    // The direction pointing away from the joint along segment i.
    let away = |i: usize, is_b: bool| -> Option<nalgebra::Vector2<f64>> {
        let s = segments.get(i)?;
        let d = if is_b { s.a - s.b } else { s.b - s.a };
        d.try_normalize(1e-9)
    };
    segments
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut ends = [true, true];
            for (slot, (p, is_b)) in [(s.a, false), (s.b, true)].into_iter().enumerate() {
                let (kx, ky) = key(p);
                let Some(mine) = away(i, is_b) else { continue };
                let continued = (-1..=1).any(|dx| {
                    (-1..=1).any(|dy| {
                        at.get(&(kx + dx, ky + dy)).is_some_and(|v| {
                            v.iter().any(|&(j, jb)| {
                                j != i
                                    && segments.get(j).is_some_and(|o| {
                                        let q = if jb { o.b } else { o.a };
                                        (q - p).norm() <= JOINT_MM
                                    })
                                    && away(j, jb).is_some_and(|other| mine.dot(&other) < -0.9998)
                            })
                        })
                    })
                });
                if let Some(e) = ends.get_mut(slot) {
                    *e = !continued;
                }
            }
            ends
        })
        .collect()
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
        let ends = segment_ends(&segments);
        World {
            segments,
            prepared,
            grid,
            start,
            origin: None,
            bounds,
            ends,
            convex: false,
        }
    }

    /// The outline of a convex body, `vertices` counter-clockwise (a robot seen by another):
    /// the same world as [`World::from_segments`] of its edges, whose queries from outside it
    /// look only at the edges that face the query's origin. The nearest point a ray or a beam
    /// meets on a convex body is on such an edge: the way to a point of a far edge crosses a
    /// near one first. Vertices that do not make a convex counter-clockwise polygon give the
    /// plain world.
    pub fn convex_outline(vertices: &[Point2<f64>]) -> World {
        let n = vertices.len();
        let edges: Vec<Segment> = (0..n)
            .filter_map(|k| {
                Some(Segment {
                    a: *vertices.get(k)?,
                    b: *vertices.get((k + 1) % n)?,
                    surface: Surface::Smooth,
                })
            })
            .collect();
        let convex = n >= 3
            && (0..n).all(|k| {
                let (a, b, c) = (vertices[k], vertices[(k + 1) % n], vertices[(k + 2) % n]);
                geom::cross(b - a, c - b) > 0.0
            });
        let mut world = World::from_segments(edges, Isometry2::identity());
        // Every edge kept (none degenerate), so the segments are the polygon's.
        world.convex = convex && world.segments.len() == n;
        world
    }

    /// `f` for each segment a query from `o` need look at, with its index, in index order:
    /// all of them, but on a convex outline only the edges facing `o` (all of them again if
    /// none does: `o` is inside). See [`World::convex_outline`]. One pass over the edges
    /// when `o` is outside (a body seen by another robot, the common case): each edge is
    /// tested once, and offered as soon as it is found to face `o`.
    #[inline]
    pub(super) fn for_each_facing(
        &self,
        o: Point2<f64>,
        mut f: impl FnMut(usize, &geom::Prepared),
    ) {
        if self.convex {
            let mut any = false;
            for (index, seg) in self.prepared.iter().enumerate() {
                if geom::faces(seg, o) {
                    any = true;
                    f(index, seg);
                }
            }
            if any {
                return;
            }
        }
        for (index, seg) in self.prepared.iter().enumerate() {
            f(index, seg);
        }
    }

    /// A world without obstacles (MobileSim's `--nomap`), robot at the origin.
    pub fn empty() -> World {
        World::from_segments(Vec::new(), Isometry2::identity())
    }

    /// Whether `point` is an end of segment `index` that is an edge or a corner (a wall's
    /// end, a convex or concave corner), not the joint of two collinear pieces of one wall.
    pub fn is_edge(&self, index: usize, point: Point2<f64>) -> bool {
        let (Some(s), Some(ends)) = (self.segments.get(index), self.ends.get(index)) else {
            return false;
        };
        ((point - s.a).norm() <= JOINT_MM && ends[0])
            || ((point - s.b).norm() <= JOINT_MM && ends[1])
    }

    /// All obstacle edges, indexed by the `segment_index` of hits and contacts (from a map file:
    /// its `LINES`, then the squares around its `DATA` points).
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
