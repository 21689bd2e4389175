//! Office-like worlds from a seed: [`office`] and [`office_with_summary`].

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::furnish::{self, Piece};
use super::layout::{self, Layout};
use super::shapes::{uniform, unit, P, V};
use crate::world::{Cairn, MapFile, MapLine};

/// How many floor plans are drawn before giving up on a seed (see the tests for how many seeds
/// need); then the world is [`fallback`].
const ATTEMPTS: usize = 24;

/// What an island is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IslandKind {
    /// A free-standing wall 0.1-0.4 m thick (always narrower than a P3-DX) and 0.8-2.5 m long.
    ThinWall,
    /// A box, parallelogram or wedge 0.45-2 m wide.
    Block,
    /// A square or octagonal pillar 0.2-0.5 m across.
    Pillar,
}

/// A free-standing obstacle of an office world, in map coordinates (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Island {
    /// Thin wall, block or pillar.
    pub kind: IslandKind,
    /// Narrowest extent (the thickness of a thin wall), mm.
    pub width_mm: f64,
    /// Centre of its footprint, mm, map frame (after the building is turned).
    pub centre: Point2<f64>,
}

/// A doorway of an office world, in map coordinates (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Doorway {
    /// The middle of the opening, on the wall's centre line.
    pub centre: Point2<f64>,
    /// Clear width between the jambs, mm.
    pub width_mm: f64,
}

/// What [`office_with_summary`] built, for printing and for tests that need to know where the
/// doorways are.
#[derive(Debug, Clone, PartialEq)]
pub struct OfficeSummary {
    /// The building's outline before it was turned, mm (its bounding box in the map is larger
    /// when the world is turned).
    pub width_mm: f64,
    /// The building's other side before it was turned, mm.
    pub depth_mm: f64,
    /// Rooms, corridors not counted.
    pub rooms: usize,
    /// Width of each corridor, mm.
    pub corridor_widths_mm: Vec<f64>,
    /// Every doorway, in map coordinates.
    pub doorways: Vec<Doorway>,
    /// The free-standing obstacles.
    pub islands: Vec<Island>,
    /// Boxes, trapezoids and wedges standing against walls.
    pub wall_blocks: usize,
    /// Partitions standing out of walls at 40-79 deg, 0.1-0.2 m thick (narrower than the
    /// robot), 1.25-2 m long, with a free end.
    pub partitions: usize,
    /// The whole building is turned by this much, degrees counter-clockwise.
    pub turned_deg: f64,
}

/// An office-like world from `seed`: rooms (up to 9) off corridors 1.2-3 m wide, doorways
/// 0.9-1.5 m, thick inner walls at any angle, concave and convex corners of 30-150 deg, blocks
/// and partitions against walls, and free-standing thin walls, blocks and pillars (0.1-2 m
/// wide, many narrower than the robot). The building is 9-17 x 7-13 m, turned by up to 45 deg
/// in half the worlds.
///
/// Every world is closed (its walls join end to end, so a robot can never get out) and every
/// room is reachable; doorways join the rooms as a tree, so a wall follower that keeps to the
/// building's walls passes through every room. Every island leaves at least 1 m to everything
/// around it, blocks against walls leave 1.2 m, and no passage is narrower than 1 m except a
/// doorway. The robot starts (`RobotHome`) at least 1 m from any wall, 1.2-2 m from a room wall
/// that it faces, with nothing in between: a wall follower that drives forward until it meets a
/// wall finds one at once. Coordinates are whole millimetres, so ARIA and MobileSim load the
/// written file. The same seed gives the same world on every platform.
pub fn office(seed: u64) -> MapFile {
    office_with_summary(seed).0
}

/// [`office`] and what is in it.
pub fn office_with_summary(seed: u64) -> (MapFile, OfficeSummary) {
    let (map, summary, _) = build(seed);
    (map, summary)
}

/// The world and how many floor plans were drawn for it (`ATTEMPTS + 1` for the fallback).
pub(super) fn build(seed: u64) -> (MapFile, OfficeSummary, usize) {
    let mut rng = Pcg64::seed_from_u64(seed);
    for n in 1..=ATTEMPTS {
        if let Some((map, summary)) = attempt(&mut rng) {
            return (map, summary, n);
        }
    }
    let (map, summary) = fallback();
    (map, summary, ATTEMPTS + 1)
}

fn attempt(rng: &mut Pcg64) -> Option<(MapFile, OfficeSummary)> {
    let plan = layout::layout(rng)?;
    let mut pieces = furnish::pieces(&plan);
    let blocks = match rng.random_range(0..20) {
        0..=4 => 0,
        5..=10 => 1,
        11..=16 => 2,
        _ => 3,
    };
    let partitions = match rng.random_range(0..20) {
        0..=8 => 0,
        9..=16 => 1,
        _ => 2,
    };
    let attached = furnish::wall_blocks(rng, &mut pieces, blocks, partitions);
    let way = furnish::start(rng, &plan, &pieces)?;
    let wanted = match rng.random_range(0..20) {
        0..=1 => 1,
        2..=5 => 2,
        6..=11 => 3,
        12..=16 => 4,
        _ => 5,
    };
    let islands = furnish::islands(rng, &plan.leaves, &mut pieces, way, wanted);
    // Half the worlds are turned by up to 45 deg either way, so that no wall need be along an axis.
    let turn = if rng.random_bool(0.5) {
        unit(V::new(1.0, uniform(rng, -1.0, 1.0))).unwrap_or(V::new(1.0, 0.0))
    } else {
        V::new(1.0, 0.0)
    };
    let summary = OfficeSummary {
        width_mm: plan.width,
        depth_mm: plan.depth,
        rooms: plan.leaves.iter().filter(|l| l.corridor.is_none()).count(),
        corridor_widths_mm: plan.leaves.iter().filter_map(|l| l.corridor).collect(),
        doorways: doorways(&plan, turn),
        islands: islands
            .iter()
            .map(|i| Island {
                kind: i.kind,
                width_mm: i.width,
                centre: whole(turned(turn, i.centre)),
            })
            .collect(),
        wall_blocks: attached.blocks,
        partitions: attached.partitions,
        turned_deg: turn.y.atan2(turn.x).to_degrees(),
    };
    Some((map(&pieces, way, turn), summary))
}

fn turned(turn: V, p: P) -> P {
    P::new(turn.x * p.x - turn.y * p.y, turn.y * p.x + turn.x * p.y)
}

/// To whole millimetres (`+ 0.0` turns `-0` into `0`, which reads better in the file).
fn whole(p: P) -> P {
    P::new(p.x.round() + 0.0, p.y.round() + 0.0)
}

fn doorways(plan: &Layout, turn: V) -> Vec<Doorway> {
    plan.doors
        .iter()
        .filter_map(|d| {
            let w = plan.walls.get(d.wall)?;
            Some(Doorway {
                centre: whole(turned(turn, w.o + w.u * ((d.s0 + d.s1) / 2.0))),
                width_mm: d.s1 - d.s0,
            })
        })
        .collect()
}

/// The map: every piece turned and rounded (a point shared by two pieces is the same `f64`, so
/// it rounds to the same millimetre and the outline stays joined), the start facing its wall.
fn map(pieces: &[Piece], way: (P, P), turn: V) -> MapFile {
    let lines = pieces
        .iter()
        .map(|p| MapLine {
            a: whole(turned(turn, p.a)),
            b: whole(turned(turn, p.b)),
        })
        .filter(|l| l.a != l.b)
        .collect();
    let (start, target) = (turned(turn, way.0), turned(turn, way.1));
    let d = target - start;
    // The one transcendental call: rounded to whole degrees, a last-bit difference between
    // C libraries could only matter exactly at a half degree.
    let heading = d.y.atan2(d.x).to_degrees().round() + 0.0;
    home(whole(start), heading, lines)
}

fn home(start: P, heading: f64, lines: Vec<MapLine>) -> MapFile {
    MapFile {
        lines,
        cairns: vec![Cairn {
            kind: "RobotHome".to_owned(),
            x_mm: start.x,
            y_mm: start.y,
            theta_deg: heading,
            internal_name: String::new(),
            icon: "ICON".to_owned(),
            label: "Home".to_owned(),
            data: Vec::new(),
        }],
        ..MapFile::default()
    }
}

/// A 10 x 8 m room with a block, for a seed whose floor plans all failed (none known).
pub(super) fn fallback() -> (MapFile, OfficeSummary) {
    let p = |x: f64, y: f64| P::new(x, y);
    let ring = [
        vec![
            p(0.0, 0.0),
            p(10_000.0, 0.0),
            p(10_000.0, 8000.0),
            p(0.0, 8000.0),
        ],
        vec![
            p(6000.0, 3000.0),
            p(7000.0, 3000.0),
            p(7000.0, 4500.0),
            p(6000.0, 4500.0),
        ],
    ];
    let lines = ring
        .iter()
        .flat_map(|r| super::shapes::ring(r).map(|(a, b)| MapLine { a, b }))
        .collect();
    let summary = OfficeSummary {
        width_mm: 10_000.0,
        depth_mm: 8000.0,
        rooms: 1,
        corridor_widths_mm: Vec::new(),
        doorways: Vec::new(),
        islands: vec![Island {
            kind: IslandKind::Block,
            width_mm: 1000.0,
            centre: p(6500.0, 3750.0),
        }],
        wall_blocks: 0,
        partitions: 0,
        turned_deg: 0.0,
    };
    (home(p(2000.0, 4000.0), 180.0, lines), summary)
}
