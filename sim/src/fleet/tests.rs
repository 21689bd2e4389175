//! The bodies of other robots answer every query as a wall of the same outline would: checked
//! against a static world with the bodies drawn in as segments.

use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};
use proptest::prelude::*;

use super::*;
use crate::model::RobotModel;
use crate::world::{Beam, Segment, Surface, World};

fn body() -> Vec<Point2<f64>> {
    RobotModel::for_subclass("p3dx").body
}

fn walls() -> World {
    let s = |ax: f64, ay: f64, bx: f64, by: f64| Segment {
        a: Point2::new(ax, ay),
        b: Point2::new(bx, by),
        surface: Surface::Smooth,
    };
    World::from_segments(
        vec![
            s(-5000.0, -5000.0, 5000.0, -5000.0),
            s(5000.0, -5000.0, 5000.0, 5000.0),
            s(5000.0, 5000.0, -5000.0, 5000.0),
            s(-5000.0, 5000.0, -5000.0, -5000.0),
            s(1000.0, 1000.0, 1500.0, 1200.0),
        ],
        Isometry2::identity(),
    )
}

/// The walls with every body in `poses` drawn in as segments.
fn drawn(world: &World, poses: &[Isometry2<f64>]) -> World {
    let b = body();
    let mut segs = world.segments().to_vec();
    for p in poses {
        for (a, c) in b.iter().zip(b.iter().cycle().skip(1)) {
            segs.push(Segment {
                a: p * a,
                b: p * c,
                surface: Surface::Smooth,
            });
        }
    }
    World::from_segments(segs, Isometry2::identity())
}

fn bodies(world: &World, poses: &[Isometry2<f64>]) -> Bodies {
    let mut b = Bodies::new(&body(), world);
    for (i, p) in poses.iter().enumerate() {
        b.place(i, *p);
    }
    b
}

fn pose() -> impl Strategy<Value = Isometry2<f64>> {
    (-4500.0..4500.0f64, -4500.0..4500.0f64, -3.2..3.2f64)
        .prop_map(|(x, y, th)| Isometry2::new(Vector2::new(x, y), th))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn rays_and_beams_meet_bodies_as_drawn_walls(
        others in proptest::collection::vec(pose(), 1..6),
        ox in -4000.0..4000.0f64, oy in -4000.0..4000.0f64, h in -3.2..3.2f64,
        half in 0.0..0.6f64, range in 100.0..12000.0f64, share in 0.0..1.0f64,
        near_o in proptest::bool::ANY, ax in -4000.0..4000.0f64, ay in -4000.0..4000.0f64,
        walls_share in 0.0..1.2f64,
    ) {
        let w = walls();
        let b = bodies(&w, &others);
        let scene = Scene::new(&w, &b, None);
        let reference = drawn(&w, &others);
        let o = Point2::new(ox, oy);
        let heading = UnitComplex::new(h);
        let got = scene.see_ray(o, heading, range, 0.0).map(|s| s.distance);
        let want = reference.ray_cast_heading(o, heading, range).map(|s| s.distance);
        match (got, want) {
            (Some(g), Some(r)) => prop_assert!((g - r).abs() < 1e-6, "ray {g} vs {r}"),
            (g, r) => prop_assert_eq!(g, r),
        }
        let beam = Beam::new(half, range);
        let got = scene.see_beam(o, heading, &beam, 0.0);
        let want = reference.beam_cast(o, heading, &beam);
        match (got, want) {
            (Some(g), Some(r)) => {
                prop_assert!((g.distance - r.distance).abs() < 1e-6, "beam {} vs {}", g.distance, r.distance);
                // At a corner two faces are equally near and either may answer (the
                // transformed query rounds differently); elsewhere the face is the same.
                let corner = body().iter().any(|v| others.iter().any(|p| (p * v - g.point).norm() < 1e-6));
                prop_assert!(corner || (g.incidence_angle - r.incidence_angle).abs() < 1e-6);
                // A body is met where the drawn world says; a wall reports no robot.
                prop_assert!((g.point - r.point).norm() < 1e-6);
                prop_assert_eq!(g.robot.is_some(), r.segment_index >= w.segments().len());
            }
            (g, r) => prop_assert_eq!(g.map(|s| s.distance), r.map(|s| s.distance)),
        }
        // Told that no body is nearer than it is (any share of the true distance), the
        // answers are the same.
        let nearest = drawn(&World::empty(), &others)
            .nearest_surface(o, f64::INFINITY)
            .map_or(f64::INFINITY, |n| n.distance);
        let clear = if nearest.is_finite() { nearest * share } else { 1e9 };
        let told = scene.see_beam(o, heading, &beam, clear).map(|s| (s.distance, s.robot));
        let untold = scene.see_beam(o, heading, &beam, 0.0).map(|s| (s.distance, s.robot));
        prop_assert_eq!(told, untold);
        let told = scene.see_ray(o, heading, range, clear).map(|s| (s.distance, s.robot));
        let untold = scene.see_ray(o, heading, range, 0.0).map(|s| (s.distance, s.robot));
        prop_assert_eq!(told, untold);
        // Told that no wall is nearer a point than it is (any share of the true distance,
        // up to all of it; the point the origin itself or near it), the beam's answer is the
        // same, whatever it met.
        let at = if near_o { o + Vector2::new(ax, ay) / 40.0 } else { Point2::new(ax, ay) };
        let wall_gap = w.nearest_surface(at, f64::INFINITY).map_or(1e9, |n| n.distance);
        let knowing = scene.knowing_walls_beyond(Some((at, wall_gap * walls_share.min(1.0))));
        for c in [0.0, clear] {
            let told = knowing.see_beam(o, heading, &beam, c);
            let untold = scene.see_beam(o, heading, &beam, c);
            prop_assert_eq!(told, untold);
        }
        let fan = [heading, heading * UnitComplex::new(0.3), heading * UnitComplex::new(-1.0)];
        for (k, s) in scene.see_rays(o, &fan, range, 0.0).into_iter().enumerate() {
            let r = reference.ray_cast_heading(o, fan[k], range);
            prop_assert_eq!(s.map(|s| (s.distance * 1e6).round()), r.map(|r| (r.distance * 1e6).round()));
        }
    }

    #[test]
    fn polygons_touch_bodies_as_drawn_walls(
        others in proptest::collection::vec(pose(), 1..6),
        me in pose(),
    ) {
        let w = walls();
        let b = bodies(&w, &others);
        let scene = Scene::new(&w, &b, None);
        let reference = drawn(&w, &others);
        let poly: Vec<Point2<f64>> = body().iter().map(|p| me * p).collect();
        prop_assert_eq!(scene.touches(&poly), reference.intersects_polygon(&poly));
        let mut got: Vec<(i64, i64)> = scene.contacts_with(&poly).iter()
            .map(|c| ((c.point.x * 1e3).round() as i64, (c.point.y * 1e3).round() as i64)).collect();
        let mut want: Vec<(i64, i64)> = reference.contacts(&poly).iter()
            .map(|c| ((c.point.x * 1e3).round() as i64, (c.point.y * 1e3).round() as i64)).collect();
        got.sort_unstable();
        want.sort_unstable();
        prop_assert_eq!(got, want);
    }

    #[test]
    fn the_gap_bounds_the_distance_to_every_other_body(
        others in proptest::collection::vec(pose(), 1..8),
        c in pose(),
        reach in 100.0..5000.0f64,
    ) {
        let w = walls();
        let b = bodies(&w, &others);
        let scene = Scene::new(&w, &b, None);
        let centre = Point2::from(c.translation.vector);
        let gap = scene.body_gap(centre, reach);
        prop_assert!(gap <= reach);
        let reference = drawn(&World::empty(), &others);
        if let Some(n) = reference.nearest_surface(centre, f64::INFINITY) {
            // No body is closer than the gap says.
            prop_assert!(n.distance >= gap - 1e-9, "{} < {gap}", n.distance);
        }
    }
}

#[test]
fn a_robot_does_not_see_its_own_body() {
    let w = World::empty();
    let me = Isometry2::identity();
    let b = bodies(&w, &[me]);
    let inside = Point2::new(100.0, 0.0);
    assert!(Scene::new(&w, &b, Some(0))
        .see_ray(inside, UnitComplex::new(0.0), 5000.0, 0.0)
        .is_none());
    let poly: Vec<Point2<f64>> = body().iter().map(|p| me * p).collect();
    assert!(!Scene::new(&w, &b, Some(0)).touches(&poly));
    // Another robot asking sees it.
    let seen = Scene::new(&w, &b, Some(1))
        .see_ray(
            Point2::new(2000.0, 0.0),
            UnitComplex::new(std::f64::consts::PI),
            5000.0,
            0.0,
        )
        .expect("the body");
    assert_eq!(seen.robot, Some(0));
    let front = body().iter().map(|p| p.x).fold(f64::MIN, f64::max);
    assert!((seen.distance - (2000.0 - front)).abs() < 1e-9);
    assert!(Scene::new(&w, &b, Some(1)).touches(&poly));
}

/// A robot just behind a wall, its bounding circle reaching in front of it, within the first
/// radius the beam looks for bodies in: the wall is what the beam meets (it once answered the
/// robot behind, when no wall was within that first radius).
#[test]
fn a_robot_behind_a_wall_is_not_seen_through_it() {
    let wall_x = 1030.0;
    let w = World::from_segments(
        vec![Segment {
            a: Point2::new(wall_x, -800.0),
            b: Point2::new(wall_x, 800.0),
            surface: Surface::Smooth,
        }],
        Isometry2::identity(),
    );
    // Side on, 10 mm behind the wall.
    let half_w = body().iter().map(|p| p.y).fold(f64::MIN, f64::max);
    let other = Isometry2::new(
        Vector2::new(wall_x + half_w + 10.0, 0.0),
        std::f64::consts::FRAC_PI_2,
    );
    let b = bodies(&w, &[other]);
    assert!(
        other.translation.x - b.radius() < NEAR_MM && wall_x > NEAR_MM,
        "the case this test is for"
    );
    let scene = Scene::new(&w, &b, Some(1));
    let heading = UnitComplex::new(0.0);
    for half in [0.0, 0.2] {
        let seen = scene
            .see_beam(Point2::origin(), heading, &Beam::new(half, 5000.0), 0.0)
            .expect("the wall");
        assert_eq!(seen.robot, None, "half-width {half}");
        assert!((seen.distance - wall_x).abs() < 1e-9, "{}", seen.distance);
    }
    let ray = scene
        .see_ray(Point2::origin(), heading, 5000.0, 0.0)
        .expect("the wall");
    assert_eq!(ray.robot, None);
    // Without the wall the robot is what the beam meets.
    let open = World::empty();
    let b = bodies(&open, &[other]);
    let seen = Scene::new(&open, &b, Some(1))
        .see_beam(Point2::origin(), heading, &Beam::new(0.2, 5000.0), 0.0)
        .expect("the robot");
    assert_eq!(seen.robot, Some(0));
}

#[test]
fn moving_refiles_and_removing_forgets() {
    let w = walls();
    let mut b = bodies(&w, &[Isometry2::identity()]);
    let (t0, e0) = (b.travel(), b.epoch());
    let far = Isometry2::new(Vector2::new(4000.0, 4000.0), 0.0);
    for k in 1..=400 {
        b.moved(
            0,
            Isometry2::new(Vector2::new(10.0 * k as f64, 10.0 * k as f64), 0.0),
        );
        b.end_step();
    }
    assert_eq!(b.epoch(), e0, "driving is not a jump");
    let travelled = b.travel() - t0;
    assert!(
        (travelled - 400.0 * 200f64.sqrt()).abs() < 1e-6,
        "{travelled}"
    );
    assert_eq!(b.pose(0), Some(far));
    let scene = Scene::new(&w, &b, None);
    let near_far = scene.body_gap(Point2::new(4000.0, 3000.0), 3000.0);
    assert!(
        (near_far - (1000.0 - b.radius())).abs() < 1e-6,
        "{near_far}"
    );
    let near_origin = scene.body_gap(Point2::new(0.0, 0.0), 3000.0);
    assert_eq!(near_origin, 3000.0, "nothing left at the origin");
    b.remove(0);
    assert_ne!(b.epoch(), e0);
    assert!(Scene::new(&w, &b, None)
        .see_ray(
            Point2::new(4000.0, 3000.0),
            UnitComplex::new(std::f64::consts::FRAC_PI_2),
            5000.0,
            0.0
        )
        .is_some_and(|s| s.robot.is_none()));
}

#[test]
fn robots_far_outside_the_index_are_still_found() {
    let w = walls();
    let out = Isometry2::new(Vector2::new(80_000.0, -70_000.0), 0.0);
    let b = bodies(&w, &[out]);
    let s = Scene::new(&w, &b, None)
        .see_ray(
            Point2::new(78_000.0, -70_000.0),
            UnitComplex::new(0.0),
            5000.0,
            0.0,
        )
        .expect("the body outside the walls");
    assert_eq!(s.robot, Some(0));
}

#[test]
fn a_crowd_packed_into_one_cell_is_all_found_as_it_comes_and_goes() {
    // Twelve centres in one index cell (1 m, [0, 1000) on both axes here), more than a cell
    // holds in itself: the rest spill over, and every query still finds each of them.
    let w = walls();
    let poses: Vec<Isometry2<f64>> = (0..12)
        .map(|k| {
            let k = f64::from(k);
            Isometry2::new(Vector2::new(100.0 + 60.0 * k, 300.0 + 40.0 * k), 0.0)
        })
        .collect();
    let mut b = bodies(&w, &poses);
    let found = |b: &Bodies| {
        let mut v = Vec::new();
        b.for_each_near(
            Point2::new(0.0, 0.0),
            Point2::new(999.0, 999.0),
            Some(3),
            |k, p| v.push((k, *p)),
        );
        v.sort_by_key(|(k, _)| *k);
        v
    };
    let expect = |ks: &[usize]| -> Vec<(usize, Isometry2<f64>)> {
        ks.iter().map(|&k| (k, poses[k])).collect()
    };
    assert_eq!(found(&b), expect(&[0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11]));
    // The first filed and the last (spilled) leave, one drives out and back.
    b.remove(0);
    b.remove(11);
    let out = Isometry2::new(Vector2::new(3500.0, 3500.0), 0.0);
    b.moved(5, out);
    b.end_step();
    assert_eq!(found(&b), expect(&[1, 2, 4, 6, 7, 8, 9, 10]));
    b.moved(5, poses[5]);
    b.end_step();
    assert_eq!(found(&b), expect(&[1, 2, 4, 5, 6, 7, 8, 9, 10]));
    // The gap from a point is to the nearest of those left, as a search of them all finds it.
    let at = Point2::new(-400.0, 250.0);
    let nearest = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
        .iter()
        .map(|&k| (Point2::from(poses[k].translation.vector) - at).norm() - b.radius())
        .fold(f64::INFINITY, f64::min);
    let gap = Scene::new(&w, &b, None).body_gap(at, 3000.0);
    assert!((gap - nearest).abs() < 1e-9, "{gap} against {nearest}");
}
