//! Checks on the bundled worlds: each parses, the robot starts enclosed, clear of walls and not
//! overlapping anything, and passages are wide enough for a P3-DX following a wall.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry2, Point2};

use super::{bundled, bundled_names, MapFile, Segment, World};

/// P3-DX footprint in the robot frame (x forward, y left, mm): 511 x 425 mm, centre of rotation
/// 210 mm behind the front and 301 mm ahead of the rear, corners chamfered into an octagon.
pub(crate) const P3DX_BODY: [(f64, f64); 8] = [
    (210.0, -130.0),
    (210.0, 130.0),
    (150.0, 212.5),
    (-240.0, 212.5),
    (-301.0, 130.0),
    (-301.0, -130.0),
    (-240.0, -212.5),
    (150.0, -212.5),
];

pub(crate) fn body_at(pose: &Isometry2<f64>) -> Vec<Point2<f64>> {
    P3DX_BODY
        .iter()
        .map(|&(x, y)| pose.transform_point(&Point2::new(x, y)))
        .collect()
}

fn load(name: &str) -> World {
    let text = bundled(name).unwrap_or_else(|| panic!("{name} is not bundled"));
    World::from_map(&MapFile::parse(text).unwrap_or_else(|e| panic!("{name}: {e}")))
}

/// Angle wrapped to `(-pi, pi]`.
fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r - 2.0 * PI
    } else {
        r
    }
}

fn heading(w: &World) -> f64 {
    w.start_pose().rotation.angle()
}

fn start(w: &World) -> Point2<f64> {
    w.start_pose().translation.vector.into()
}

#[test]
fn bundled_lookup() {
    let names: Vec<_> = bundled_names().collect();
    assert_eq!(
        names,
        [
            "world1",
            "world2",
            "world3",
            "mapping-room",
            "box10m",
            "warehouse"
        ]
    );
    assert_eq!(bundled("world1.map"), bundled("world1"));
    assert_eq!(bundled("nope"), None);
}

#[test]
fn every_world_starts_enclosed_clear_and_collision_free() {
    for name in bundled_names() {
        let w = load(name);
        let p = start(&w);
        for k in 0..72 {
            let angle = f64::from(k) * PI / 36.0;
            assert!(
                w.ray_cast(p, angle, f64::INFINITY).is_some(),
                "{name}: ray at {k} x 5 deg escapes the room"
            );
        }
        let nearest = w.nearest_surface(p, f64::INFINITY).unwrap();
        assert!(
            nearest.distance >= 300.0,
            "{name}: wall {} mm from start",
            nearest.distance
        );
        assert!(
            !w.intersects_polygon(&body_at(&w.start_pose())),
            "{name}: body overlaps a wall"
        );
        assert!(w.bounds().contains(p));
    }
}

#[test]
fn world1_wall_is_on_the_right() {
    let w = load("world1");
    let p = start(&w);
    let nearest = w.nearest_surface(p, f64::INFINITY).unwrap();
    let v = nearest.point - p;
    let relative = wrap(v.y.atan2(v.x) - heading(&w));
    assert!(
        (relative + FRAC_PI_2).abs() < 1e-9,
        "nearest wall at {relative} rad"
    );
    assert!((300.0..=500.0).contains(&nearest.distance));
    let right = w.ray_cast(p, heading(&w) - FRAC_PI_2, 5000.0).unwrap();
    assert!((right.distance - nearest.distance).abs() < 1e-9);
    // Straight ahead there is a long run of wall before the first corner.
    assert!(w.ray_cast(p, heading(&w), 5000.0).unwrap().distance > 3000.0);
}

#[test]
fn world2_starts_away_from_walls() {
    let w = load("world2");
    let p = start(&w);
    assert!(w.nearest_surface(p, f64::INFINITY).unwrap().distance > 1000.0);
    // No wall within the find-wall threshold on the right.
    assert!(
        w.ray_cast(p, heading(&w) - FRAC_PI_2, 5000.0)
            .unwrap()
            .distance
            > 1000.0
    );
}

fn cross(o: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    (a - o).perp(&(b - o))
}

/// Distance between two segments and the closest pair of points (for disjoint segments the
/// minimum is reached at an endpoint of one of them).
fn closest_pair(s: &Segment, t: &Segment) -> (f64, Point2<f64>, Point2<f64>) {
    let crosses = cross(s.a, s.b, t.a) * cross(s.a, s.b, t.b) <= 0.0
        && cross(t.a, t.b, s.a) * cross(t.a, t.b, s.b) <= 0.0;
    if crosses {
        return (0.0, s.a, s.a);
    }
    let project = |p: Point2<f64>, s: &Segment| {
        let d = s.b - s.a;
        s.a + d * ((p - s.a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
    };
    [
        (s.a, project(s.a, t)),
        (s.b, project(s.b, t)),
        (project(t.a, s), t.a),
        (project(t.b, s), t.b),
    ]
    .into_iter()
    .map(|(p, q)| ((p - q).norm(), p, q))
    .fold((f64::INFINITY, s.a, s.a), |best, c| {
        if c.0 < best.0 {
            c
        } else {
            best
        }
    })
}

fn segment_distance(s: &Segment, t: &Segment) -> f64 {
    closest_pair(s, t).0
}

/// Free space (inside the room, outside every obstacle) by crossing parity along a ray in a
/// direction no wall or vertex lines up with.
fn is_free(w: &World, p: Point2<f64>) -> bool {
    let u = nalgebra::Vector2::new(0.8_f64.cos(), 0.8_f64.sin());
    let crossings = w
        .segments()
        .iter()
        .filter(|s| {
            let d = s.b - s.a;
            let denom = u.perp(&d);
            let w0 = s.a - p;
            let (t_ray, t_seg) = (w0.perp(&d) / denom, w0.perp(&u) / denom);
            denom != 0.0 && t_ray > 0.0 && (0.0..1.0).contains(&t_seg)
        })
        .count();
    crossings % 2 == 1
}

/// Wherever two walls come closer than 1.2 m, the space between them is solid (the inside of a
/// block or partition), so every passage a 425 mm wide robot following at 400 mm could enter is
/// at least 1.2 m wide. The outlines are closed, so crossing parity tells free from solid.
#[test]
fn passages_are_wide_enough() {
    for name in bundled_names() {
        let w = load(name);
        assert!(is_free(&w, start(&w)), "{name}: start is not in free space");
        let segs = w.segments();
        for (i, s) in segs.iter().enumerate() {
            for (j, t) in segs.iter().enumerate().skip(i + 1) {
                let (d, p, q) = closest_pair(s, t);
                if d > 0.0 && d < 1200.0 {
                    // A midpoint on a wall means a wall separates them: no passage either.
                    let mid = nalgebra::center(&p, &q);
                    let on_wall = w.nearest_surface(mid, 1.0).is_some();
                    assert!(
                        on_wall || !is_free(&w, mid),
                        "{name}: segments {i} and {j} leave a {d} mm passage at {mid}"
                    );
                }
            }
        }
    }
}

/// World 3's obstacles hang off the outer wall (so a right-wall follower meets them): a partition
/// thinner than the robot (its end is a 180 deg convex corner) and a block with two free corners
/// (90 deg convex corners).
#[test]
fn world3_has_both_convex_corner_kinds_on_the_wall() {
    let w = load("world3");
    let segs = w.segments();
    let (partition, block) = (&segs[1..4], &segs[6..9]);
    let touches =
        |group: &[Segment], wall: &Segment| group.iter().any(|s| segment_distance(s, wall) == 0.0);
    assert!(
        touches(partition, &segs[0]),
        "partition stands on the south wall"
    );
    assert!(touches(block, &segs[5]), "block stands on the east wall");
    let thickness = segment_distance(&partition[0], &partition[2]);
    assert!(thickness <= 150.0 && thickness > 0.0);
    // The partition's free end: clear space all around it for the 180 deg turn.
    let end = Point2::new(4000.0, 3500.0);
    for angle in [0.0, FRAC_PI_2, PI] {
        let probe = end + nalgebra::Vector2::new(angle.cos(), angle.sin()) * 700.0;
        assert!(w.nearest_surface(probe, f64::INFINITY).unwrap().distance > 500.0);
    }
    // The block's two free corners are outside (convex) corners: probing diagonally away from the
    // block finds open space.
    for corner in [Point2::new(8000.0, 3000.0), Point2::new(8000.0, 5000.0)] {
        let out = corner + (corner - Point2::new(9000.0, 4000.0)).normalize() * 700.0;
        assert!(w.nearest_surface(out, f64::INFINITY).unwrap().distance > 600.0);
    }
}

#[test]
fn random_seed_names_a_generated_world() {
    let (map, label) = super::resolve("random:42").unwrap();
    assert_eq!(map, super::generate::office(42));
    assert_eq!(label, "random:42");
    assert_eq!(
        super::resolve(&format!("random:{}", u64::MAX)).unwrap().0,
        super::generate::office(u64::MAX)
    );
    assert!(super::is_built_in("random:7") && super::is_built_in("box10m"));
    assert!(!super::is_built_in("rooms/office.map"));
    for bad in [
        "random:x",
        "random:",
        "random:-1",
        "random:1.5",
        "random:18446744073709551616",
    ] {
        let e = super::resolve(bad).unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(e, super::MapError::BadSeed { .. })
                && text.contains("random:SEED")
                && text.contains(&u64::MAX.to_string()),
            "{bad}: {text}"
        );
        assert_eq!(e.line(), None);
        assert_eq!(e.summary(), text);
    }
}
