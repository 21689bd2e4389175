//! World queries: hand-checked cases, and grid answers against brute force on random worlds.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

use super::bundled_tests::body_at;
use super::geom::{self, Prepared, Wedge};
use super::{bundled, generate, Beam, MapFile, Segment, Surface, World};

fn box10m() -> World {
    World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap())
}

fn seg(ax: f64, ay: f64, bx: f64, by: f64) -> Segment {
    Segment {
        a: Point2::new(ax, ay),
        b: Point2::new(bx, by),
        surface: Surface::Smooth,
    }
}

/// Direction of `p` seen from `o`, relative to `heading`, in `(-pi, pi]`.
fn bearing(p: Point2<f64>, o: Point2<f64>, heading: f64) -> f64 {
    let v = p - o;
    let (s, c) = heading.sin_cos();
    (c * v.y - s * v.x).atan2(c * v.x + s * v.y)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-6
}

#[test]
fn rays_in_box10m() {
    let w = box10m();
    let o = Point2::origin();
    let hit = w.ray_cast(o, 0.0, 5000.0).unwrap();
    assert!(close(hit.distance, 2000.0) && close(hit.incidence_angle, 0.0));
    assert_eq!(hit.segment_index, 4);
    assert_eq!(hit.point, Point2::new(2000.0, 0.0));
    let hit = w.ray_cast(o, FRAC_PI_4, 10_000.0).unwrap();
    assert!(close(hit.distance, 5000.0 * 2f64.sqrt()) && close(hit.incidence_angle, FRAC_PI_4));
    assert!(w.ray_cast(o, 0.0, 1999.0).is_none(), "beyond max range");
    assert!(w.ray_cast(o, PI, f64::INFINITY).is_some());
    // Along a wall: grazing a zero-width surface is not a hit (but its corner with the next is).
    let lone = World::from_segments(vec![seg(0.0, 0.0, 1000.0, 0.0)], Isometry2::identity());
    assert!(lone
        .ray_cast(Point2::new(-100.0, 0.0), 0.0, 5000.0)
        .is_none());
    let corner = w
        .ray_cast(Point2::new(-5000.0, -6000.0), FRAC_PI_2, 20_000.0)
        .unwrap();
    assert!(close(corner.distance, 1000.0));
    // From outside the map the ray enters and hits the outer wall.
    let outside = w.ray_cast(Point2::new(-8000.0, 0.0), 0.0, 5000.0).unwrap();
    assert!(close(outside.distance, 3000.0));
    assert!(w.ray_cast(Point2::new(f64::NAN, 0.0), 0.0, 1.0).is_none());
}

#[test]
fn cones_in_box10m() {
    let w = box10m();
    let o = Point2::origin();
    let hit = w.cone_cast(o, 0.0, 15f64.to_radians(), 5000.0).unwrap();
    assert!(
        close(hit.distance, 2000.0)
            && close(hit.incidence_angle, 0.0)
            && close(bearing(hit.point, o, 0.0), 0.0)
    );
    // Off to the side, only the edge of the beam catches the block's corner at (2000, 1000), well
    // before the central ray reaches the outer wall at 5000 mm.
    let o = Point2::new(0.0, 1500.0);
    assert!(close(w.ray_cast(o, 0.0, 6000.0).unwrap().distance, 5000.0));
    let hit = w.cone_cast(o, 0.0, 15f64.to_radians(), 5000.0).unwrap();
    assert!(
        close(hit.distance, (2000f64.powi(2) + 500f64.powi(2)).sqrt()),
        "{hit:?}"
    );
    assert!(close(bearing(hit.point, o, 0.0), -(500f64 / 2000.0).atan()));
    assert!(hit.incidence_angle > 1e-3);
    assert!(
        w.cone_cast(o, 0.0, 10f64.to_radians(), 5000.0)
            .unwrap()
            .distance
            > 4999.0
    );
    // Too short a range sees nothing; a zero-width cone is a ray.
    assert!(w.cone_cast(Point2::origin(), 0.0, 0.2, 1000.0).is_none());
    let ray = w.cone_cast(Point2::origin(), 0.0, 0.0, 5000.0).unwrap();
    assert!(close(ray.distance, 2000.0));
    // All around: the nearest wall of the block.
    let p = Point2::new(1500.0, 0.0);
    let near = w.nearest_surface(p, f64::INFINITY).unwrap();
    assert!(close(near.distance, 500.0) && close(bearing(near.point, p, 0.0), 0.0));
}

#[test]
fn data_points_become_rough_squares() {
    let m = MapFile::parse("2D-Map\nResolution: 0\nDATA\n1000 0\n1000 20\n").unwrap();
    let w = World::from_map(&m);
    assert!(w.segments().iter().all(|s| s.surface == Surface::Rough));
    let hit = w.ray_cast(Point2::origin(), 0.0, 5000.0).unwrap();
    assert!(close(hit.distance, 990.0));
    let m = MapFile::parse("2D-Map\nResolution: 100\nDATA\n1000 0\n").unwrap();
    assert!(close(
        World::from_map(&m)
            .ray_cast(Point2::origin(), 0.0, 5000.0)
            .unwrap()
            .distance,
        950.0
    ));
}

#[test]
fn empty_and_degenerate_worlds() {
    let w = World::empty();
    assert!(w.ray_cast(Point2::origin(), 0.0, f64::INFINITY).is_none());
    assert!(w.nearest_surface(Point2::origin(), f64::INFINITY).is_none());
    assert!(!w.intersects_polygon(&body_at(&Isometry2::identity())));
    let w = World::from_segments(
        vec![
            seg(0.0, 0.0, 0.0, 0.0),
            seg(f64::NAN, 0.0, 1.0, 1.0),
            seg(1.0, -1.0, 1.0, 1.0),
        ],
        Isometry2::identity(),
    );
    assert_eq!(w.segments().len(), 1);
}

#[test]
fn absurd_coordinates_do_not_panic() {
    for big in [1e300, f64::MAX / 2.0, f64::MAX] {
        let segs: Vec<_> = (0..40)
            .map(|k| {
                let k = f64::from(k);
                seg(-big, k, big, -k)
            })
            .chain([seg(0.0, 0.0, 1.0, 1.0)])
            .collect();
        let w = world_of(segs);
        for o in [
            Point2::origin(),
            Point2::new(-big, big),
            Point2::new(big, 0.0),
        ] {
            let _ = w.ray_cast(o, 0.3, f64::INFINITY);
            let _ = w.cone_cast(o, 0.3, 0.2, f64::INFINITY);
            let _ = w.nearest_surface(o, f64::INFINITY);
            let _ = w.contacts(&body_at(&Isometry2::new(o.coords, 0.0)));
        }
    }
}

#[test]
fn body_collisions_and_contacts() {
    let w = box10m();
    let at = |x: f64, y: f64, th: f64| body_at(&Isometry2::new(Vector2::new(x, y), th));
    assert!(!w.intersects_polygon(&at(0.0, 0.0, 0.0)));
    // Front 210 mm ahead of the centre: touching the block face at x = 2000 is a contact.
    assert!(w.intersects_polygon(&at(1790.0, 0.0, 0.0)));
    assert!(!w.intersects_polygon(&at(1789.0, 0.0, 0.0)));
    let pose = Isometry2::new(Vector2::new(1790.0, 0.0), 0.0);
    let contacts = w.contacts(&body_at(&pose));
    assert_eq!(contacts.len(), 1);
    let c = contacts[0];
    assert_eq!(c.segment_index, 4);
    assert!(close(c.entry.x, 2000.0) && close(c.exit.x, 2000.0));
    assert!(
        close((c.exit - c.entry).norm(), 260.0),
        "front edge overlap {c:?}"
    );
    let local = pose.inverse_transform_point(&c.point);
    assert!(
        close(local.x, 210.0) && close(local.y, 0.0),
        "contact dead ahead: {local}"
    );
    // 10 mm further in, the chamfers overlap too.
    let deeper = w.first_contact(&at(1800.0, 0.0, 0.0)).unwrap();
    assert!(close((deeper.exit - deeper.entry).norm(), 287.5));
    assert_eq!(w.first_contact(&body_at(&pose)), Some(c));
    // Rear of the robot against the block's east face while facing away from it.
    let rear = w.contacts(&at(2800.0, 0.0, 0.0));
    assert_eq!(rear.first().map(|c| c.segment_index), Some(6));
    // In the corner of the outer box both walls are in contact.
    assert_eq!(w.contacts(&at(-4850.0, -4850.0, 0.0)).len(), 2);
    assert!(w
        .contacts(&[Point2::origin(), Point2::new(1.0, 1.0)])
        .is_empty());
}

/// Segments in a 10 m square: random, plus axis-aligned integer ones that create exact ties.
fn segments() -> impl Strategy<Value = Vec<Segment>> {
    let c = -5000.0f64..5000.0;
    let free =
        (c.clone(), c.clone(), c.clone(), c).prop_map(|(ax, ay, bx, by)| seg(ax, ay, bx, by));
    let grid =
        (-50i32..50, -50i32..50, 1i32..30, any::<bool>()).prop_map(|(x, y, len, horizontal)| {
            let (x, y, len) = (
                f64::from(x) * 100.0,
                f64::from(y) * 100.0,
                f64::from(len) * 100.0,
            );
            if horizontal {
                seg(x, y, x + len, y)
            } else {
                seg(x, y, x, y + len)
            }
        });
    let short = (
        -5000.0f64..5000.0,
        -5000.0f64..5000.0,
        -300.0f64..300.0,
        -300.0f64..300.0,
    )
        .prop_map(|(x, y, dx, dy)| seg(x, y, x + dx, y + dy));
    proptest::collection::vec(prop_oneof![free, grid, short], 0..120)
}

fn world_of(segs: Vec<Segment>) -> World {
    World::from_segments(segs, Isometry2::identity())
}

/// Reference answers: every segment, the same primitives, lowest (distance, index).
fn brute_ray(w: &World, o: Point2<f64>, angle: f64, max: f64) -> Option<(f64, usize)> {
    let u = Vector2::new(angle.cos(), angle.sin());
    let mut best: Option<(f64, usize)> = None;
    for (i, s) in w.segments().iter().enumerate() {
        let Some(p) = Prepared::new(s.a, s.b) else {
            continue;
        };
        if let Some(d) = geom::ray_segment(o, u, &p, max) {
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, i));
            }
        }
    }
    best
}

fn brute_cone(w: &World, o: Point2<f64>, h: f64, hw: f64, max: f64) -> Option<(f64, usize)> {
    let wedge = Wedge::new(o, h, hw, max);
    let mut best: Option<(f64, usize)> = None;
    for (i, s) in w.segments().iter().enumerate() {
        let Some(p) = Prepared::new(s.a, s.b) else {
            continue;
        };
        if let Some((d2, _)) = wedge.closest(&p, max, max * max) {
            if best.is_none_or(|(bd, _)| d2 < bd) {
                best = Some((d2, i));
            }
        }
    }
    best.map(|(d2, i)| (d2.sqrt(), i))
}

/// Independent of the clipping code: distance to the closest point of each whole segment.
fn brute_nearest(w: &World, p: Point2<f64>) -> Option<f64> {
    w.segments()
        .iter()
        .map(|s| {
            let d = s.b - s.a;
            let t = ((p - s.a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            (s.a + d * t - p).norm()
        })
        .reduce(f64::min)
}

/// Independent of Cyrus-Beck: an endpoint inside the polygon, or a proper edge crossing.
fn brute_touches(poly: &[Point2<f64>], s: &Segment) -> bool {
    let orient = |a: Point2<f64>, b: Point2<f64>, c: Point2<f64>| (b - a).perp(&(c - a));
    let n = poly.len();
    let edges = || (0..n).map(|k| (poly[k], poly[(k + 1) % n]));
    let inside = |p: Point2<f64>| {
        let signs: Vec<f64> = edges().map(|(a, b)| orient(a, b, p)).collect();
        signs.iter().all(|&v| v >= 0.0) || signs.iter().all(|&v| v <= 0.0)
    };
    inside(s.a)
        || inside(s.b)
        || edges().any(|(a, b)| {
            orient(a, b, s.a) * orient(a, b, s.b) < 0.0
                && orient(s.a, s.b, a) * orient(s.a, s.b, b) < 0.0
        })
}

fn origin() -> impl Strategy<Value = Point2<f64>> {
    (-7000.0f64..7000.0, -7000.0f64..7000.0).prop_map(|(x, y)| Point2::new(x, y))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn ray_cast_matches_brute_force(
        segs in segments(), o in origin(), angle in -4.0f64..4.0, max in prop_oneof![100.0f64..15000.0, Just(f64::INFINITY)]
    ) {
        let w = world_of(segs);
        let got = w.ray_cast(o, angle, max).map(|h| (h.distance, h.segment_index));
        prop_assert_eq!(got, brute_ray(&w, o, angle, max));
        prop_assert_eq!(w.ray_cast_heading(o, UnitComplex::new(angle), max), w.ray_cast(o, angle, max));
        if let Some(h) = w.ray_cast(o, angle, max) {
            let u = Vector2::new(angle.cos(), angle.sin());
            prop_assert!((h.point - (o + u * h.distance)).norm() < 1e-9);
            prop_assert!((0.0..=FRAC_PI_2).contains(&h.incidence_angle));
        }
    }

    #[test]
    fn ray_cast_along_axes_matches_brute_force(segs in segments(), x in -60i32..60, y in -60i32..60, k in 0i32..4) {
        // Integer origins on axis-aligned walls: rays through endpoints and cell corners exactly.
        let w = world_of(segs);
        let o = Point2::new(f64::from(x) * 100.0, f64::from(y) * 100.0);
        let angle = f64::from(k) * FRAC_PI_2;
        let got = w.ray_cast(o, angle, 20_000.0).map(|h| h.distance);
        prop_assert_eq!(got, brute_ray(&w, o, angle, 20_000.0).map(|b| b.0));
    }

    #[test]
    fn cone_cast_matches_brute_force(
        segs in segments(), o in origin(), h in -4.0f64..4.0, hw in 0.001f64..1.5, max in 100.0f64..12000.0
    ) {
        let w = world_of(segs);
        let got = w.cone_cast(o, h, hw, max).map(|c| (c.distance, c.segment_index));
        let want = brute_cone(&w, o, h, hw, max);
        prop_assert_eq!(got, want);
        let beam = w.beam_cast(o, UnitComplex::new(h), &Beam::new(hw, max));
        prop_assert_eq!(beam, w.cone_cast(o, h, hw, max));
        if let Some(c) = w.cone_cast(o, h, hw, max) {
            // The point is in the sector, on its segment, and no ray in the beam hits closer.
            prop_assert!(c.distance <= max + 1e-9);
            prop_assert!(bearing(c.point, o, h).abs() <= hw + 1e-9);
            prop_assert!(((c.point - o).norm() - c.distance).abs() < 1e-6);
            for k in 0..=32 {
                let a = h - hw + 2.0 * hw * f64::from(k) / 32.0;
                if let Some(r) = w.ray_cast(o, a, max) {
                    prop_assert!(r.distance >= c.distance - 1e-6, "ray at {} hits at {} < cone {}", a, r.distance, c.distance);
                }
            }
        } else {
            prop_assert!(w.ray_cast(o, h, max).is_none());
        }
    }

    #[test]
    fn nearest_surface_matches_point_distance(segs in segments(), o in origin()) {
        let w = world_of(segs);
        let got = w.nearest_surface(o, f64::INFINITY).map(|c| c.distance);
        match (got, brute_nearest(&w, o)) {
            (Some(g), Some(b)) => prop_assert!((g - b).abs() < 1e-6, "{} vs {}", g, b),
            (g, b) => prop_assert_eq!(g.is_some(), b.is_some()),
        }
    }

    #[test]
    fn polygon_queries_match_brute_force(
        segs in segments(), o in origin(), th in -4.0f64..4.0, sx in 10.0f64..3000.0, sy in 10.0f64..3000.0
    ) {
        let w = world_of(segs);
        let pose = Isometry2::new(o.coords, th);
        let poly: Vec<_> = [(-sx, -sy), (sx, -sy), (sx, sy), (-sx, sy)]
            .iter()
            .map(|&(x, y)| pose.transform_point(&Point2::new(x / 2.0, y / 2.0)))
            .collect();
        let want: Vec<usize> = w.segments().iter().enumerate()
            .filter(|(_, s)| brute_touches(&poly, s)).map(|(i, _)| i).collect();
        let got: Vec<usize> = w.contacts(&poly).iter().map(|c| c.segment_index).collect();
        // Exact touching is measure-zero for random floats, so both methods must agree.
        prop_assert_eq!(&got, &want);
        prop_assert_eq!(w.intersects_polygon(&poly), !want.is_empty());
        let body = body_at(&pose);
        let want_body = w.segments().iter().any(|s| brute_touches(&body, s));
        prop_assert_eq!(w.intersects_polygon(&body), want_body);
    }
}

#[test]
fn large_generated_world_matches_brute_force() {
    let w = World::from_map(&generate::maze(3, 40, 40, 1500.0));
    assert!(w.segments().len() > 1600);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    for _ in 0..3000 {
        let o = Point2::new(
            rng.random_range(-1000.0..61_000.0),
            rng.random_range(-1000.0..61_000.0),
        );
        let h = rng.random_range(-PI..PI);
        let got = w.ray_cast(o, h, 8000.0).map(|r| r.distance);
        assert_eq!(got, brute_ray(&w, o, h, 8000.0).map(|b| b.0));
        let hw = rng.random_range(0.01..1.5);
        let got = w.cone_cast(o, h, hw, 5000.0).map(|c| c.distance);
        assert_eq!(got, brute_cone(&w, o, h, hw, 5000.0).map(|b| b.0));
    }
    // Cell-corner and wall-line origins, where grid bookkeeping is most fragile.
    for k in 0..200 {
        let o = Point2::new(f64::from(k % 40) * 1500.0, f64::from(k / 5) * 750.0);
        for q in 0..8 {
            let h = f64::from(q) * FRAC_PI_4;
            assert_eq!(
                w.ray_cast(o, h, 8000.0).map(|r| r.distance),
                brute_ray(&w, o, h, 8000.0).map(|b| b.0)
            );
            assert_eq!(
                w.cone_cast(o, h, 0.26, 5000.0).map(|c| c.distance),
                brute_cone(&w, o, h, 0.26, 5000.0).map(|b| b.0)
            );
        }
    }
}

/// A convex outline answers rays and beams as the plain world of its edges does, from
/// outside and from inside (where it looks at every edge); vertices that are not a convex
/// counter-clockwise polygon give the plain world.
#[test]
fn a_convex_outline_answers_as_its_edges() {
    let octagon: Vec<Point2<f64>> = (0..8)
        .map(|k| {
            let a = PI / 8.0 + k as f64 * PI / 4.0;
            Point2::new(300.0 * a.cos(), 200.0 * a.sin())
        })
        .collect();
    let edges = |v: &[Point2<f64>]| {
        let n = v.len();
        (0..n)
            .map(|k| seg(v[k].x, v[k].y, v[(k + 1) % n].x, v[(k + 1) % n].y))
            .collect::<Vec<_>>()
    };
    let clockwise: Vec<Point2<f64>> = octagon.iter().rev().copied().collect();
    let dent = {
        let mut v = octagon.clone();
        v[2] = Point2::new(0.0, 50.0);
        v
    };
    assert!(World::convex_outline(&octagon).convex);
    assert!(!World::convex_outline(&clockwise).convex);
    assert!(!World::convex_outline(&dent).convex);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    for v in [&octagon, &clockwise, &dent] {
        let outline = World::convex_outline(v);
        let plain = World::from_segments(edges(v), Isometry2::identity());
        for _ in 0..2000 {
            let far = if rng.random_bool(0.2) { 150.0 } else { 1500.0 };
            let o = Point2::new(rng.random_range(-far..far), rng.random_range(-far..far));
            let heading = UnitComplex::new(rng.random_range(-PI..PI));
            let beam = Beam::new(rng.random_range(0.0..0.5), 3000.0);
            let (a, b) = (
                outline.beam_cast(o, heading, &beam),
                plain.beam_cast(o, heading, &beam),
            );
            assert_eq!(
                a.map(|h| h.distance),
                b.map(|h| h.distance),
                "beam from {o}"
            );
            let (a, b) = (
                outline.ray_cast_heading(o, heading, 3000.0),
                plain.ray_cast_heading(o, heading, 3000.0),
            );
            assert_eq!(a.map(|h| h.distance), b.map(|h| h.distance), "ray from {o}");
        }
    }
}
