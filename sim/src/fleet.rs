//! Robots as obstacles to each other: the moving bodies of a fleet, their spatial index, and
//! the [`Obstacles`] a robot's sensors and collision test query (the walls, plus every other
//! robot's body).
//!
//! Every robot has the same model, so its body is one small [`World`] in the robot's own
//! frame ([`Bodies::shape`]), built once. A query against another robot is the same query
//! against that shape, with the origin and direction taken into the other robot's frame and
//! the answer taken back: distances and incidence angles do not change under a rigid motion,
//! so the sonar's beam model, the laser's rays and the collision test treat a robot exactly
//! as they treat a wall of the same outline (flat, hard panels:
//! [`Surface::Smooth`](crate::world::Surface::Smooth); its corners are edges that scatter, as
//! a wall's are).
//!
//! The index is a uniform grid of [`CELL_MM`] cells over the world's bounds (robots outside
//! them are kept in the border cells, so nothing is lost, only searched more). Each robot is
//! filed by its centre; a query pads its box by the body's radius. Moving a robot within a
//! cell costs one store.
//!
//! What a query may skip: [`Bodies::travel`] bounds how far any body has moved since a given
//! moment (the sum over steps of the largest step any body made), and [`Bodies::epoch`]
//! changes whenever a body jumps (placed, removed, teleported). A robot that found the nearest
//! other body `g` mm away needs no body test until the bodies may have closed that gap.

use arrayvec::ArrayVec;
use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};

use crate::world::{Beam, ConeHit, Contact, Segment, Wedge, World};

mod bodies;
pub use bodies::{Bodies, CELL_MM};

/// The first radius searched for other robots, mm: a crowd's neighbours are nearer. A
/// beam looks that far past what is known free of them (a fleet spread out, a robot to a
/// maze cell, is known free nearly up to its neighbours).
const NEAR_MM: f64 = 1000.0;

/// What a beam's reach must fall short of a known wall clearance by for the walls to be
/// skipped, mm (two distances computed two ways may differ in their last bits).
const WALLS_BEYOND_SLACK_MM: f64 = 1e-3;

/// What a ray or a beam met first: a wall or another robot's body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// From the origin, mm.
    pub distance: f64,
    /// The point met, mm, world frame.
    pub point: Point2<f64>,
    /// Angle between the line origin -> point and the surface normal, `[0, pi/2]` rad.
    pub incidence_angle: f64,
    /// The surface met, world frame (for a mirrored second path).
    pub segment: Segment,
    /// The point is an edge or a corner of what was met, not the middle of a face.
    pub edge: bool,
    /// The robot whose body was met; `None` for a wall.
    pub robot: Option<usize>,
}

/// What a robot's sensors and body meet. [`World`] alone is the world of a robot on its own;
/// [`Scene`] adds the other robots.
pub trait Obstacles {
    /// The walls.
    fn walls(&self) -> &World;
    /// The nearest surface in the sonar beam (see [`World::beam_cast`]). `clear`: no other
    /// robot's body is nearer than this to `origin` (0 when not known), so the bodies need
    /// no look within it.
    fn see_beam(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        beam: &Beam,
        clear: f64,
    ) -> Option<Seen>;
    /// The nearest surface along the ray (see [`World::ray_cast_heading`]); `clear` as for
    /// [`Obstacles::see_beam`].
    fn see_ray(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        max: f64,
        clear: f64,
    ) -> Option<Seen>;
    /// [`Obstacles::see_ray`] for a fan of rays from one origin (a laser scan).
    fn see_rays(
        &self,
        origin: Point2<f64>,
        headings: &[UnitComplex<f64>],
        max: f64,
        clear: f64,
    ) -> Vec<Option<Seen>> {
        headings
            .iter()
            .map(|h| self.see_ray(origin, *h, max, clear))
            .collect()
    }
    /// Whether the convex polygon touches anything.
    fn touches(&self, polygon: &[Point2<f64>]) -> bool;
    /// Whether the convex polygon touches another robot's body.
    fn touches_bodies(&self, polygon: &[Point2<f64>]) -> bool;
    /// Where the convex polygon touches anything (points in the world frame).
    fn contacts_with(&self, polygon: &[Point2<f64>]) -> Vec<Contact>;
    /// A lower bound on the distance from `centre` to the nearest other robot's body (its
    /// bounding circle), looking `reach` mm around: `reach` if none is that near.
    fn body_gap(&self, centre: Point2<f64>, reach: f64) -> f64;
    /// The bodies' clock: ([`Bodies::travel`], [`Bodies::epoch`]). A gap measured at one
    /// reading has shrunk by at most the difference in travel since, while the epoch stays.
    fn body_clock(&self) -> (f64, u64);
}

/// A wall the world's query met.
fn wall_seen(world: &World, h: ConeHit) -> Option<Seen> {
    let segment = *world.segments().get(h.segment_index)?;
    Some(Seen {
        distance: h.distance,
        point: h.point,
        incidence_angle: h.incidence_angle,
        segment,
        edge: world.is_edge(h.segment_index, h.point),
        robot: None,
    })
}

impl Obstacles for World {
    fn walls(&self) -> &World {
        self
    }

    fn see_beam(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        beam: &Beam,
        _clear: f64,
    ) -> Option<Seen> {
        wall_seen(self, self.beam_cast(origin, heading, beam)?)
    }

    fn see_ray(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        max: f64,
        _clear: f64,
    ) -> Option<Seen> {
        wall_seen(self, self.ray_cast_heading(origin, heading, max)?.into())
    }

    fn touches(&self, polygon: &[Point2<f64>]) -> bool {
        self.intersects_polygon(polygon)
    }

    fn touches_bodies(&self, _polygon: &[Point2<f64>]) -> bool {
        false
    }

    fn contacts_with(&self, polygon: &[Point2<f64>]) -> Vec<Contact> {
        self.contacts(polygon)
    }

    fn body_gap(&self, _centre: Point2<f64>, reach: f64) -> f64 {
        reach
    }

    fn body_clock(&self) -> (f64, u64) {
        (0.0, 0)
    }
}

/// A sector looked along: apex, axis, half-width (0 for a ray) and its sine and cosine.
#[derive(Debug, Clone, Copy)]
struct Look {
    origin: Point2<f64>,
    heading: UnitComplex<f64>,
    half_width: f64,
    sin_cos: (f64, f64),
}

/// The walls and the other robots, as robot `me` meets them.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    world: &'a World,
    bodies: &'a Bodies,
    me: Option<usize>,
    /// No wall is nearer than `.1` to the point `.0` ([`Scene::knowing_walls_beyond`]).
    walls_beyond: Option<(Point2<f64>, f64)>,
}

impl<'a> Scene<'a> {
    /// `world` with the bodies of every robot but `me`.
    pub fn new(world: &'a World, bodies: &'a Bodies, me: Option<usize>) -> Scene<'a> {
        Scene {
            world,
            bodies,
            me,
            walls_beyond: None,
        }
    }

    /// The same scene, knowing that no wall is nearer than `distance` to the point `at`
    /// (a robot's cached wall clearance, [`SimRobot::wall_clearance`](crate::robot::SimRobot::wall_clearance)).
    /// A beam that meets another robot nearer than the walls can be from its origin then
    /// needs no walk through the walls' grid: in a crowd, most beams.
    pub fn knowing_walls_beyond(self, walls_beyond: Option<(Point2<f64>, f64)>) -> Scene<'a> {
        Scene {
            walls_beyond,
            ..self
        }
    }

    /// The nearest wall in `beam` from `origin` along `heading`; none without a look when the
    /// walls are known to be farther from `origin` than the beam reaches.
    fn walls_in_beam(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        beam: &Beam,
    ) -> Option<Seen> {
        if let Some((at, distance)) = self.walls_beyond {
            // No wall within `distance` of `at`, so none within `distance - |origin - at|` of
            // `origin`; a micrometre off for the rounding of the two distances.
            if beam.max_range() < distance - (origin - at).norm() - WALLS_BEYOND_SLACK_MM {
                return None;
            }
        }
        self.world.see_beam(origin, heading, beam, 0.0)
    }

    /// A hit on robot `k`'s body (shape frame) taken back into the world frame.
    fn body_seen(&self, k: usize, pose: &Isometry2<f64>, h: ConeHit) -> Option<Seen> {
        let (index, local_point) = (h.segment_index, h.point);
        let s = self.bodies.shape.segments().get(index)?;
        Some(Seen {
            distance: h.distance,
            point: pose * local_point,
            incidence_angle: h.incidence_angle,
            segment: Segment {
                a: pose * s.a,
                b: pose * s.b,
                surface: s.surface,
            },
            edge: self.bodies.shape.is_edge(index, local_point),
            robot: Some(k),
        })
    }

    /// The nearest of `best` and what the other bodies give through `query` (origin and
    /// heading in the body's frame), for a sector of half-width `half_width` (0: a ray) and
    /// radius `reach` from `origin` along `heading`. Only bodies whose bounding circle meets
    /// the sector, and could be nearer than what was met so far, are queried, nearest first;
    /// none is nearer than `from`.
    fn nearest_body<F>(
        &self,
        mut best: Option<Seen>,
        look: &Look,
        reach: f64,
        from: f64,
        query: F,
    ) -> Option<Seen>
    where
        F: Fn(&World, Point2<f64>, UnitComplex<f64>) -> Option<ConeHit>,
    {
        if !self.bodies.others(self.me) {
            return best;
        }
        let reach = best.map_or(reach, |b| b.distance.min(reach));
        if reach.is_nan() {
            return best;
        }
        let r = reach.clamp(0.0, f64::MAX / 4.0);
        // Near first: if something is met within a short radius, nothing farther can beat
        // it (every body with a point that near is among the near ones).
        for radius in [NEAR_MM, 3.0 * NEAR_MM, r] {
            let phase = radius.min(r);
            // Known free of bodies up to `from`.
            if phase <= from && phase < r {
                continue;
            }
            best = self.nearest_body_within(best, look, phase, &query);
            if phase >= r || best.is_some_and(|b| b.distance <= phase) {
                break;
            }
        }
        best
    }

    /// [`Scene::nearest_body`] over the bodies that reach into the sector of radius `r`.
    fn nearest_body_within<F>(
        &self,
        mut best: Option<Seen>,
        look: &Look,
        r: f64,
        query: &F,
    ) -> Option<Seen>
    where
        F: Fn(&World, Point2<f64>, UnitComplex<f64>) -> Option<ConeHit>,
    {
        let Look {
            origin,
            heading,
            half_width,
            sin_cos,
        } = *look;
        let radius = self.bodies.radius;
        let wide = half_width >= std::f64::consts::FRAC_PI_2;
        // Below 90 deg of half-width the sector is the wedge's three half-planes: a body's
        // circle that lies wholly outside one of them cannot meet it. That lets through a
        // superset of the circles that meet the sector, with a few multiplications where
        // the angles took two square roots and a division per body (in a crowd most of a
        // query's time): what is let through is cast against, and only what a cast meets
        // counts.
        let wedge = Wedge::from_sin_cos(
            origin,
            (heading.sin_angle(), heading.cos_angle()),
            sin_cos,
            r,
        );
        // The sector's bounding box: a wedge's own below 90 deg of half-width, else the
        // square round the circle.
        let (lo, hi) = if wide {
            (
                Point2::new(origin.x - r, origin.y - r),
                Point2::new(origin.x + r, origin.y + r),
            )
        } else {
            wedge.bounding_box(r)
        };
        let mut candidates: ArrayVec<(f64, usize, Isometry2<f64>), 32> = ArrayVec::new();
        let mut overflow = Vec::new();
        let reach2 = (r + radius) * (r + radius);
        self.bodies.for_each_near(lo, hi, self.me, |k, pose| {
            let v = Point2::<f64>::from(pose.translation.vector) - origin;
            // Farther than `r` from every point of the body: no square root needed.
            let d2 = v.norm_squared();
            if d2 > reach2 {
                return;
            }
            if !wide && !wedge.may_meet_circle(pose.translation.vector.into(), radius) {
                return;
            }
            let d = d2.sqrt();
            if d - radius > r {
                return;
            }
            let c = ((d - radius).max(0.0), k, *pose);
            if let Err(e) = candidates.try_push(c) {
                overflow.push(e.element());
            }
        });
        let mut all: Vec<(f64, usize, Isometry2<f64>)>;
        let list: &mut [(f64, usize, Isometry2<f64>)] = if overflow.is_empty() {
            candidates.as_mut_slice()
        } else {
            all = candidates.into_iter().chain(overflow).collect();
            all.as_mut_slice()
        };
        list.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for &(nearest, k, pose) in list.iter() {
            if best.is_some_and(|b| nearest > b.distance) {
                break;
            }
            let o = pose.inverse_transform_point(&origin);
            let h = pose.rotation.inverse() * heading;
            if let Some(hit) = query(&self.bodies.shape, o, h) {
                if best.is_none_or(|b| hit.distance < b.distance) {
                    best = self.body_seen(k, &pose, hit).or(best);
                }
            }
        }
        best
    }

    /// The robots the convex polygon presses into, each with a contact point in that robot's
    /// frame (where its bumper is pressed).
    pub fn pressed_into(&self, polygon: &[Point2<f64>]) -> Vec<(usize, Point2<f64>)> {
        let mut out = Vec::new();
        for (k, pose) in self.touching_bodies(polygon) {
            for c in self.bodies.shape.contacts(&Self::local(&pose, polygon)) {
                out.push((k, c.point));
            }
        }
        out
    }

    /// Other bodies whose bounding circle may touch the polygon.
    fn touching_bodies<'p>(
        &'p self,
        polygon: &'p [Point2<f64>],
    ) -> impl Iterator<Item = (usize, Isometry2<f64>)> + 'p {
        let (mut lo, mut hi) = (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in polygon {
            lo = Point2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Point2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        let finite = lo.x.is_finite() && lo.y.is_finite() && hi.x.is_finite() && hi.y.is_finite();
        let r = self.bodies.radius;
        self.bodies
            .near(lo, hi, self.me)
            .filter(move |_| finite)
            .filter(move |(_, p)| {
                let c = p.translation.vector;
                c.x + r >= lo.x && c.x - r <= hi.x && c.y + r >= lo.y && c.y - r <= hi.y
            })
    }

    fn local(
        pose: &Isometry2<f64>,
        polygon: &[Point2<f64>],
    ) -> arrayvec::ArrayVec<Point2<f64>, 16> {
        polygon
            .iter()
            .take(16)
            .map(|p| pose.inverse_transform_point(p))
            .collect()
    }
}

impl Obstacles for Scene<'_> {
    fn walls(&self) -> &World {
        self.world
    }

    fn see_beam(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        beam: &Beam,
        clear: f64,
    ) -> Option<Seen> {
        let (half, max) = (beam.half_width(), beam.max_range());
        if !self.bodies.others(self.me) || clear >= max {
            return self.world.see_beam(origin, heading, beam, 0.0);
        }
        let look = Look {
            origin,
            heading,
            half_width: half,
            sin_cos: beam.half_sin_cos(),
        };
        let query = |shape: &World, o, h| shape.beam_cast(o, h, beam);
        let first = (clear + NEAR_MM).min(max);
        // Another robot may be within a short radius past `clear` (in a crowd one nearly
        // always is): the bodies there first. The nearest of them met that near is the
        // nearest body, and only a wall as near as it (a wall wins a tie) can beat it: the
        // walls need a walk through the world's grid only as far as that body, and none when
        // they are known to be farther.
        let near = self.nearest_body_within(None, &look, first, &query);
        if let Some(b) = near.filter(|b| b.distance <= first) {
            return self
                .walls_in_beam(origin, heading, &beam.with_range(b.distance))
                .or(Some(b));
        }
        // None that near (a body whose bounding circle comes within `first` may be met
        // farther on, behind a wall or another body). The walls, as far as that body if one
        // was met.
        let reach = near.map_or(*beam, |b| beam.with_range(b.distance));
        let wall = self.walls_in_beam(origin, heading, &reach);
        if wall.is_some_and(|w| w.distance <= first) {
            // Nearer than any body: none met within `first` (which is past `clear`).
            return wall;
        }
        // A wall as near as the body wins (a body replaces what was met only when strictly
        // nearer).
        let met = match (wall, near) {
            (Some(w), Some(b)) if b.distance < w.distance => Some(b),
            (None, b) => b,
            (w, _) => w,
        };
        self.nearest_body(met, &look, max, first, query)
    }

    fn see_ray(
        &self,
        origin: Point2<f64>,
        heading: UnitComplex<f64>,
        max: f64,
        clear: f64,
    ) -> Option<Seen> {
        let wall = self.world.see_ray(origin, heading, max, 0.0);
        if !self.bodies.others(self.me) || clear >= max || wall.is_some_and(|w| w.distance <= clear)
        {
            return wall;
        }
        let look = Look {
            origin,
            heading,
            half_width: 0.0,
            sin_cos: (0.0, 1.0),
        };
        self.nearest_body(wall, &look, max, clear, |shape, o, h| {
            shape.ray_cast_heading(o, h, max).map(ConeHit::from)
        })
    }

    fn see_rays(
        &self,
        origin: Point2<f64>,
        headings: &[UnitComplex<f64>],
        max: f64,
        clear: f64,
    ) -> Vec<Option<Seen>> {
        if clear >= max {
            return headings
                .iter()
                .map(|h| self.world.see_ray(origin, *h, max, 0.0))
                .collect();
        }
        // The bodies within range, found once for the whole fan.
        let r = if max.is_finite() { max } else { f64::MAX / 4.0 };
        let radius = self.bodies.radius;
        let near: Vec<(usize, Isometry2<f64>)> = self
            .bodies
            .near(
                Point2::new(origin.x - r, origin.y - r),
                Point2::new(origin.x + r, origin.y + r),
                self.me,
            )
            .filter(|(_, p)| {
                (Point2::<f64>::from(p.translation.vector) - origin).norm() - radius <= max
            })
            .collect();
        headings
            .iter()
            .map(|&heading| {
                let mut best = self.world.see_ray(origin, heading, max, 0.0);
                let u = Vector2::new(heading.cos_angle(), heading.sin_angle());
                for (k, pose) in &near {
                    let limit = best.map_or(max, |b| b.distance);
                    // The ray passes the bounding circle by, or it lies behind or beyond.
                    let v = Point2::<f64>::from(pose.translation.vector) - origin;
                    let along = u.dot(&v);
                    let across = (u.x * v.y - u.y * v.x).abs();
                    if across > radius || along < -radius || along - radius > limit {
                        continue;
                    }
                    let o = pose.inverse_transform_point(&origin);
                    let h = pose.rotation.inverse() * heading;
                    if let Some(c) = self.bodies.shape.ray_cast_heading(o, h, limit) {
                        if best.is_none_or(|b| c.distance < b.distance) {
                            best = self.body_seen(*k, pose, c.into()).or(best);
                        }
                    }
                }
                best
            })
            .collect()
    }

    fn touches(&self, polygon: &[Point2<f64>]) -> bool {
        self.world.intersects_polygon(polygon) || self.touches_bodies(polygon)
    }

    fn touches_bodies(&self, polygon: &[Point2<f64>]) -> bool {
        self.bodies.others(self.me)
            && self.touching_bodies(polygon).any(|(_, pose)| {
                self.bodies
                    .shape
                    .intersects_polygon(&Self::local(&pose, polygon))
            })
    }

    fn contacts_with(&self, polygon: &[Point2<f64>]) -> Vec<Contact> {
        let mut out = self.world.contacts(polygon);
        for (_, pose) in self.touching_bodies(polygon) {
            for c in self.bodies.shape.contacts(&Self::local(&pose, polygon)) {
                out.push(Contact {
                    // Not an index into the walls: a body's edge.
                    segment_index: usize::MAX,
                    entry: pose * c.entry,
                    exit: pose * c.exit,
                    point: pose * c.point,
                });
            }
        }
        out
    }

    fn body_gap(&self, centre: Point2<f64>, reach: f64) -> f64 {
        let lo = Point2::new(centre.x - reach, centre.y - reach);
        let hi = Point2::new(centre.x + reach, centre.y + reach);
        let mut gap = reach;
        self.bodies.for_each_near(lo, hi, self.me, |_, p| {
            gap = gap.min(
                (Point2::<f64>::from(p.translation.vector) - centre).norm() - self.bodies.radius,
            );
        });
        gap
    }

    fn body_clock(&self) -> (f64, u64) {
        (self.bodies.travel(), self.bodies.epoch())
    }
}

#[cfg(test)]
mod tests;
