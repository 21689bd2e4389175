//! Ground-truth geometry for scoring a run: body clearance and the world's convex corners.

use nalgebra::{Point2, Vector2};
use p3d_sim::world::World;

use crate::mapping::score::distance_to_segment;

fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Whether the segments `p1`–`p2` and `q1`–`q2` cross (touching counts).
pub fn segments_cross(p1: Point2<f64>, p2: Point2<f64>, q1: Point2<f64>, q2: Point2<f64>) -> bool {
    let d1 = cross(q2 - q1, p1 - q1);
    let d2 = cross(q2 - q1, p2 - q1);
    let d3 = cross(p2 - p1, q1 - p1);
    let d4 = cross(p2 - p1, q2 - p1);
    (d1 * d2 <= 0.0) && (d3 * d4 <= 0.0) && !(d1 == 0.0 && d2 == 0.0 && d3 == 0.0 && d4 == 0.0)
}

/// Precomputed for clearance queries: every wall end point.
#[derive(Debug, Clone)]
pub struct Clearance {
    ends: Vec<Point2<f64>>,
}

impl Clearance {
    /// For `world`.
    pub fn new(world: &World) -> Self {
        let ends = world.segments().iter().flat_map(|s| [s.a, s.b]).collect();
        Self { ends }
    }

    /// The smallest distance from the convex `body` polygon (world frame) to any wall, mm;
    /// 0 when they touch. The closest pair is a body vertex and a wall (the world's nearest
    /// surface query) or a wall end and a body edge.
    pub fn of(&self, world: &World, body: &[Point2<f64>], centre: Point2<f64>) -> f64 {
        if world.intersects_polygon(body) {
            return 0.0;
        }
        let reach = body.iter().map(|v| (v - centre).norm()).fold(0.0, f64::max);
        let mut best = f64::INFINITY;
        for v in body {
            if let Some(h) = world.nearest_surface(*v, 5000.0) {
                best = best.min(h.distance);
            }
        }
        let edges = body.len();
        for e in &self.ends {
            if (e - centre).norm() > reach + best {
                continue;
            }
            for i in 0..edges {
                if let (Some(a), Some(b)) = (body.get(i), body.get((i + 1) % edges)) {
                    best = best.min(distance_to_segment(*e, *a, *b));
                }
            }
        }
        best
    }
}

/// A convex corner of the world as seen from the free space the robot starts in: one wall
/// vertex, or several within 300 mm of each other (the end of a thin partition).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Corner {
    /// The vertices, mm.
    #[serde(serialize_with = "points")]
    pub vertices: Vec<Point2<f64>>,
    /// Their mean, mm.
    #[serde(serialize_with = "point")]
    pub centre: Point2<f64>,
    /// How far a robot going round it turns, degrees (90 for a box corner, 180 for the end
    /// of a thin wall).
    pub exterior_deg: f64,
    /// Indices of the segments whose both ends are vertices of this corner.
    pub segments: Vec<usize>,
}

fn point<S: serde::Serializer>(p: &Point2<f64>, s: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&[p.x, p.y], s)
}

fn points<S: serde::Serializer>(ps: &[Point2<f64>], s: S) -> Result<S::Ok, S::Error> {
    let v: Vec<[f64; 2]> = ps.iter().map(|p| [p.x, p.y]).collect();
    serde::Serialize::serialize(&v, s)
}

/// Whether `a` and `b` are in the same region of the walls: the segment between them
/// crosses an even number of them (exact for closed outlines such as rooms and blocks). A
/// path through a wall vertex would count the vertex twice, so `b` is nudged until the
/// path clears every vertex by a millimetre.
pub fn same_region(world: &World, a: Point2<f64>, b: Point2<f64>) -> bool {
    let segs = world.segments();
    let nudges = [(0.0, 0.0), (37.1, 11.3), (-23.7, 41.9), (13.3, -29.9)];
    let clear = |b: Point2<f64>| {
        segs.iter()
            .all(|s| distance_to_segment(s.a, a, b) > 1.0 && distance_to_segment(s.b, a, b) > 1.0)
    };
    let b = nudges
        .iter()
        .map(|(dx, dy)| b + Vector2::new(*dx, *dy))
        .find(|b| clear(*b))
        .unwrap_or(b);
    segs.iter()
        .filter(|s| segments_cross(a, b, s.a, s.b))
        .count()
        % 2
        == 0
}

/// The convex corners reachable from `free` (the robot's start): vertices where two walls
/// meet at less than 180° on the far side from `free`'s region, and free ends of walls;
/// vertices within 300 mm merge into one corner whose turn is the sum of theirs.
pub fn convex_corners(world: &World, free: Point2<f64>) -> Vec<Corner> {
    const MERGE_MM: f64 = 300.0;
    const SAME_MM: f64 = 1.0;
    let segs = world.segments();
    // Distinct vertices and the other ends of the segments at them.
    let mut verts: Vec<(Point2<f64>, Vec<Point2<f64>>)> = Vec::new();
    for s in segs {
        for (v, other) in [(s.a, s.b), (s.b, s.a)] {
            match verts.iter_mut().find(|(p, _)| (p - v).norm() < SAME_MM) {
                Some((_, o)) => o.push(other),
                None => verts.push((v, vec![other])),
            }
        }
    }
    let mut convex: Vec<(Point2<f64>, f64)> = Vec::new();
    for (v, others) in &verts {
        let dirs: Vec<Vector2<f64>> = others
            .iter()
            .filter_map(|o| (o - v).try_normalize(1e-9))
            .collect();
        let (away, exterior) = match dirs.as_slice() {
            [u] => (-u, 180.0),
            [u1, u2] => {
                let inner = u1.dot(u2).clamp(-1.0, 1.0).acos().to_degrees();
                match (-(u1 + u2)).try_normalize(1e-9) {
                    Some(b) if inner < 179.0 => (b, 180.0 - inner),
                    _ => continue,
                }
            }
            _ => continue,
        };
        let probe = v + away * 200.0;
        if same_region(world, probe, free) && world.nearest_surface(probe, 150.0).is_none() {
            convex.push((*v, exterior));
        }
    }
    // Merge neighbours (greedy: a vertex joins the first corner it is near).
    let mut corners: Vec<Corner> = Vec::new();
    for (v, ext) in convex {
        match corners
            .iter_mut()
            .find(|c| c.vertices.iter().any(|p| (p - v).norm() < MERGE_MM))
        {
            Some(c) => {
                c.vertices.push(v);
                c.exterior_deg += ext;
            }
            None => corners.push(Corner {
                vertices: vec![v],
                centre: v,
                exterior_deg: ext,
                segments: Vec::new(),
            }),
        }
    }
    for c in &mut corners {
        let n = c.vertices.len() as f64;
        let sum = c
            .vertices
            .iter()
            .fold(Vector2::zeros(), |acc, p| acc + p.coords);
        c.centre = Point2::from(sum / n);
        let has = |p: Point2<f64>| c.vertices.iter().any(|q| (q - p).norm() < SAME_MM);
        c.segments = segs
            .iter()
            .enumerate()
            .filter(|(_, s)| has(s.a) && has(s.b))
            .map(|(i, _)| i)
            .collect();
    }
    corners
}

#[cfg(test)]
mod tests {
    use super::*;
    use p3d_sim::world::{bundled, MapFile};

    fn world(name: &str) -> World {
        World::from_map(&MapFile::parse(bundled(name).unwrap()).unwrap())
    }

    #[test]
    fn world3_has_the_partition_end_and_the_two_block_corners() {
        let w = world("world3");
        let c = convex_corners(&w, Point2::new(6000.0, 6000.0));
        let mut found: Vec<(f64, f64, f64)> = c
            .iter()
            .map(|c| (c.centre.x, c.centre.y, c.exterior_deg))
            .collect();
        found.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(
            found,
            vec![
                (4000.0, 3500.0, 180.0),
                (8000.0, 3000.0, 90.0),
                (8000.0, 5000.0, 90.0)
            ]
        );
        let partition = c.iter().find(|c| c.exterior_deg == 180.0).unwrap();
        assert_eq!(partition.segments.len(), 1, "the 100 mm end face");
    }

    #[test]
    fn plain_rooms_have_none() {
        for name in ["world1", "world2"] {
            let w = world(name);
            let s = w.start_pose().translation.vector;
            assert!(convex_corners(&w, Point2::from(s)).is_empty(), "{name}");
        }
    }

    #[test]
    fn clearance_of_a_box_near_a_wall() {
        let w = world("world1");
        let c = Clearance::new(&w);
        let body = |x: f64, y: f64| {
            vec![
                Point2::new(x - 100.0, y - 100.0),
                Point2::new(x + 100.0, y - 100.0),
                Point2::new(x + 100.0, y + 100.0),
                Point2::new(x - 100.0, y + 100.0),
            ]
        };
        let d = c.of(&w, &body(0.0, -1500.0), Point2::new(0.0, -1500.0));
        assert!((d - 400.0).abs() < 1e-9, "{d}");
        assert_eq!(
            c.of(&w, &body(0.0, -1950.0), Point2::new(0.0, -1950.0)),
            0.0
        );
        // A wall vertex closest to the middle of a body edge: the partition's corner at
        // (3950, 3500) under a diamond's slanted edge, 70.7 mm away (every vertex of the
        // diamond is 100 mm or more from any wall).
        let w3 = world("world3");
        let c3 = Clearance::new(&w3);
        let diamond = vec![
            Point2::new(3850.0, 3700.0),
            Point2::new(3750.0, 3600.0),
            Point2::new(3850.0, 3500.0),
            Point2::new(3950.0, 3600.0),
        ];
        let d = c3.of(&w3, &diamond, Point2::new(3850.0, 3600.0));
        assert!((d - 100.0 / 2f64.sqrt()).abs() < 1e-9, "{d}");
    }
}
