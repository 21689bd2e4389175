//! From a floor plan to the drawn walls: doorways cut into the wall faces, blocks standing against
//! walls, the start pose, and free-standing islands, each placed only where it leaves the passages
//! a P3-DX needs.

use rand::Rng;
use rand_pcg::Pcg64;

use super::layout::{Layout, Leaf};
use super::shapes::{
    angle_within, cross, len, min_width, perp, point_segment, polygon_polygon, segment_segment,
    sign, uniform, unit, Tag, P, V,
};
use super::IslandKind;

/// An island keeps at least this much floor to every wall and island (a P3-DX is 425 mm wide and
/// follows at 400 mm; 1 m is the narrowest passage the worlds promise, 50 mm kept for rounding).
pub(super) const ISLAND_CLEARANCE_MM: (f64, f64) = (1050.0, 1500.0);
/// A block against a wall leaves this much to every other wall: the pocket between the block and
/// a corner is a dead end, and dead ends are at least 1.2 m wide.
const BLOCK_CLEARANCE_MM: f64 = 1200.0;
const COS_30: f64 = 0.866_025_403_784_438_6;
const COS_150: f64 = -0.866_025_403_784_438_6;

/// What a drawn segment is, for the placement rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    /// A room's wall (outline or inner wall face); `leaf` is the room it faces.
    Wall {
        leaf: usize,
    },
    /// The side of a doorway, across the wall's thickness.
    Jamb,
    /// A wall's end where it stands on another wall (solid on both sides).
    End,
    /// A block against a wall.
    Block,
    Island,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Piece {
    pub a: P,
    pub b: P,
    pub kind: Kind,
}

/// The walls of every leaf with the doorways cut out, the jambs, and the wall ends.
pub(super) fn pieces(plan: &Layout) -> Vec<Piece> {
    let mut out = Vec::new();
    for (li, leaf) in plan.leaves.iter().enumerate() {
        for (a, b, tag) in leaf.region.edges() {
            let kind = Kind::Wall { leaf: li };
            let Tag::Face { wall, side } = tag else {
                out.push(Piece { a, b, kind });
                continue;
            };
            let Some(w) = plan.walls.get(wall) else {
                continue;
            };
            let (sa, sb) = (w.along(a), w.along(b));
            let (lo, hi) = (sa.min(sb), sa.max(sb));
            let mut cuts: Vec<(f64, f64)> = plan
                .doors
                .iter()
                .filter(|d| d.wall == wall && d.s0 > lo && d.s1 < hi)
                .map(|d| (d.s0, d.s1))
                .collect();
            cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
            if sa > sb {
                cuts.reverse();
                cuts.iter_mut().for_each(|c| *c = (c.1, c.0));
            }
            let mut from = a;
            for (enter, leave) in cuts {
                out.push(Piece {
                    a: from,
                    b: w.face_point(enter, side),
                    kind,
                });
                from = w.face_point(leave, side);
            }
            out.push(Piece { a: from, b, kind });
        }
    }
    for d in &plan.doors {
        if let Some(w) = plan.walls.get(d.wall) {
            for s in [d.s0, d.s1] {
                out.push(Piece {
                    a: w.face_point(s, 1),
                    b: w.face_point(s, -1),
                    kind: Kind::Jamb,
                });
            }
        }
    }
    out.extend(plan.ends.iter().map(|&(a, b)| Piece {
        a,
        b,
        kind: Kind::End,
    }));
    out
}

/// Distance from the polygon's edges to every piece but `skip`, stopping early once below `min`.
fn clear_of(poly: &[P], pieces: &[Piece], skip: Option<usize>, min: f64) -> bool {
    let (lo, hi) = poly.iter().fold(
        (
            P::new(f64::INFINITY, f64::INFINITY),
            P::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    pieces.iter().enumerate().all(|(i, s)| {
        if Some(i) == skip {
            return true;
        }
        let far = s.a.x.min(s.b.x) > hi.x + min
            || s.a.x.max(s.b.x) < lo.x - min
            || s.a.y.min(s.b.y) > hi.y + min
            || s.a.y.max(s.b.y) < lo.y - min;
        far || polygon_polygon(poly, &[s.a, s.b]) >= min
    })
}

/// What [`wall_blocks`] stood against the walls.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct Attached {
    /// Boxes, trapezoids and wedges.
    pub blocks: usize,
    /// Partitions: thin walls (0.1-0.2 m, narrower than the robot) standing out of a wall at
    /// 40-79 deg, 1.25-2 m long, with a free end.
    pub partitions: usize,
}

/// Up to `blocks` blocks standing against room walls (boxes, trapezoids and wedges 0.5-2 m wide
/// and 0.3-1.2 m deep) and up to `partitions` partitions, whose free corners are convex corners
/// of 30-150 deg.
pub(super) fn wall_blocks(
    rng: &mut Pcg64,
    pieces: &mut Vec<Piece>,
    blocks: usize,
    partitions: usize,
) -> Attached {
    let mut placed = Attached::default();
    let wishes = std::iter::repeat_n(false, blocks).chain(std::iter::repeat_n(true, partitions));
    for partition in wishes {
        if (0..40).any(|_| place_block(rng, pieces, partition).is_some()) {
            if partition {
                placed.partitions += 1;
            } else {
                placed.blocks += 1;
            }
        }
    }
    placed
}

/// One block (or partition) on a random wall, if it fits there.
fn place_block(rng: &mut Pcg64, pieces: &mut Vec<Piece>, partition: bool) -> Option<()> {
    let hosts: Vec<usize> = (0..pieces.len())
        .filter(|&i| {
            pieces.get(i).is_some_and(|p| {
                matches!(p.kind, Kind::Wall { .. })
                    && len(p.b - p.a) >= 2.0 * BLOCK_CLEARANCE_MM + 600.0
            })
        })
        .collect();
    let host = *hosts.get(rng.random_range(0..hosts.len().max(1)))?;
    let &Piece { a: p, b: q, kind } = pieces.get(host)?;
    let l = len(q - p);
    let dir = unit(q - p)?;
    let inward = perp(dir);
    let shape = if partition {
        100
    } else {
        rng.random_range(0..75)
    };
    let (base, depth) = if partition {
        (uniform(rng, 100.0, 200.0), uniform(rng, 1250.0, 2000.0))
    } else {
        (
            uniform(rng, 500.0, (l - 2.0 * BLOCK_CLEARANCE_MM).min(2000.0)),
            uniform(rng, 300.0, 1200.0),
        )
    };
    let at = uniform(rng, BLOCK_CLEARANCE_MM, l - BLOCK_CLEARANCE_MM - base);
    let a = p + dir * at;
    let b = a + dir * base;
    let top: Vec<P> = if shape < 30 {
        vec![a + inward * depth, b + inward * depth]
    } else if shape < 55 {
        // No overhangs: the floor under one would be a pocket narrower than 1.2 m.
        let (k1, k2) = (uniform(rng, 0.0, 0.9), uniform(rng, 0.0, 0.9));
        vec![
            a + inward * depth + dir * (depth * k1),
            b + inward * depth - dir * (depth * k2),
        ]
    } else if shape < 75 {
        vec![a + dir * (base * uniform(rng, 0.25, 0.75)) + inward * depth]
    } else {
        // Leaning 40-79 deg from the wall; the pocket under it is at least 1.25 m deep.
        let lean = dir * (depth * uniform(rng, 0.2, 1.2) * sign(rng));
        vec![a + inward * depth + lean, b + inward * depth + lean]
    };
    let mut poly = vec![a];
    poly.extend(top.iter().copied());
    poly.push(b);
    // The block must be a simple convex shape with every corner 30-150 deg, including the two
    // where it meets the wall (their free-side angles are 180 deg minus the block's).
    let m = poly.len();
    let convex = (0..m).all(|k| {
        let (u, c, w) = (poly[(k + m - 1) % m], poly[k], poly[(k + 1) % m]);
        cross(c - u, w - c) < 0.0 && angle_within(u, c, w, COS_30, COS_150)
    });
    if !convex || !clear_of(&poly, pieces, Some(host), BLOCK_CLEARANCE_MM) {
        return None;
    }
    let mut path = vec![p];
    path.extend(poly.iter().copied());
    path.push(q);
    let new: Vec<Piece> = path
        .windows(2)
        .enumerate()
        .filter_map(|(k, w)| {
            let (&s, &e) = (w.first()?, w.get(1)?);
            let on_wall = k == 0 || k + 2 == path.len();
            Some(Piece {
                a: s,
                b: e,
                kind: if on_wall { kind } else { Kind::Block },
            })
        })
        .collect();
    pieces.splice(host..=host, new);
    Some(())
}

/// The robot's start: 1.2-2 m from a room wall, facing it (within 27 deg), at least 1.05 m from
/// everything, the way to the wall clear. Returns the start and the point it drives to.
pub(super) fn start(rng: &mut Pcg64, plan: &Layout, pieces: &[Piece]) -> Option<(P, P)> {
    let room = |leaf: usize| plan.leaves.get(leaf).is_some_and(|l| l.corridor.is_none());
    let hosts: Vec<&Piece> = pieces
        .iter()
        .filter(|p| matches!(p.kind, Kind::Wall { leaf } if room(leaf)) && len(p.b - p.a) >= 1600.0)
        .collect();
    for _ in 0..200 {
        let host = hosts.get(rng.random_range(0..hosts.len().max(1)))?;
        let l = len(host.b - host.a);
        let dir = unit(host.b - host.a)?;
        let target = host.a + dir * uniform(rng, 700.0, l - 700.0);
        let d = uniform(rng, 1200.0, 2000.0);
        let s = target + perp(dir) * d - dir * (d * uniform(rng, -0.5, 0.5));
        let way = target - s;
        let stop = s + way * (1.0 - 600.0 / len(way));
        let clear = pieces.iter().all(|p| {
            point_segment(s, p.a, p.b) >= 1050.0 && segment_segment(s, stop, p.a, p.b) >= 500.0
        });
        if clear {
            return Some((s, target));
        }
    }
    None
}

/// An island placed by [`islands`]: what it is, how wide, and where (before the building is
/// turned).
pub(super) struct Placed {
    pub kind: IslandKind,
    pub width: f64,
    pub centre: P,
}

/// Up to `n` free-standing islands in the leaves: thin walls 0.1-0.4 m thick, blocks 0.45-2 m
/// wide (boxes, parallelograms, wedges), pillars 0.2-0.5 m (square or octagonal), each turned
/// at any angle and 1.05-1.5 m clear of every wall, island and the robot's way to its first wall.
pub(super) fn islands(
    rng: &mut Pcg64,
    leaves: &[Leaf],
    pieces: &mut Vec<Piece>,
    way: (P, P),
    n: usize,
) -> Vec<Placed> {
    let mut placed = Vec::new();
    for _ in 0..n {
        let kind = match rng.random_range(0..10) {
            0..=2 => IslandKind::ThinWall,
            3..=6 => IslandKind::Block,
            _ => IslandKind::Pillar,
        };
        for _ in 0..80 {
            if let Some(p) = try_island(rng, leaves, pieces, way, kind) {
                placed.push(p);
                break;
            }
        }
    }
    placed
}

fn island_shape(rng: &mut Pcg64, kind: IslandKind) -> Option<Vec<P>> {
    let rect = |l: f64, w: f64| {
        vec![
            P::new(-l / 2.0, -w / 2.0),
            P::new(l / 2.0, -w / 2.0),
            P::new(l / 2.0, w / 2.0),
            P::new(-l / 2.0, w / 2.0),
        ]
    };
    let shape = match kind {
        IslandKind::ThinWall => rect(uniform(rng, 800.0, 2500.0), uniform(rng, 100.0, 400.0)),
        IslandKind::Block => match rng.random_range(0..3) {
            0 => {
                let w = uniform(rng, 450.0, 2000.0_f64);
                rect(uniform(rng, w.max(600.0), 2500.0), w)
            }
            1 => {
                let (w, l) = (uniform(rng, 450.0, 1500.0), uniform(rng, 800.0, 2200.0));
                let k = uniform(rng, 0.4, 1.4) * sign(rng);
                let s = k * w / 2.0;
                vec![
                    P::new(-l / 2.0 - s, -w / 2.0),
                    P::new(l / 2.0 - s, -w / 2.0),
                    P::new(l / 2.0 + s, w / 2.0),
                    P::new(-l / 2.0 + s, w / 2.0),
                ]
            }
            _ => {
                let b = uniform(rng, 800.0, 2000.0);
                let apex = P::new(b * uniform(rng, -0.3, 0.3), b * uniform(rng, 0.5, 1.2));
                let (p, q) = (P::new(-b / 2.0, 0.0), P::new(b / 2.0, 0.0));
                let c = V::new(apex.x / 3.0, apex.y / 3.0);
                vec![p - c, q - c, apex - c]
            }
        },
        IslandKind::Pillar => {
            if rng.random_bool(0.5) {
                let s = uniform(rng, 200.0, 500.0);
                rect(s, s)
            } else {
                // A regular octagon of inradius r, from sqrt alone: tan(22.5 deg) = sqrt(2) - 1.
                let r = uniform(rng, 100.0, 250.0_f64);
                let q = r * (2.0_f64.sqrt() - 1.0);
                [
                    (r, -q),
                    (r, q),
                    (q, r),
                    (-q, r),
                    (-r, q),
                    (-r, -q),
                    (-q, -r),
                    (q, -r),
                ]
                .iter()
                .map(|&(x, y)| P::new(x, y))
                .collect()
            }
        }
    };
    let m = shape.len();
    let ok = (0..m).all(|k| {
        angle_within(
            shape[(k + m - 1) % m],
            shape[k],
            shape[(k + 1) % m],
            COS_30,
            COS_150,
        )
    });
    ok.then_some(shape)
}

fn try_island(
    rng: &mut Pcg64,
    leaves: &[Leaf],
    pieces: &mut Vec<Piece>,
    way: (P, P),
    kind: IslandKind,
) -> Option<Placed> {
    let pillar = kind == IslandKind::Pillar;
    let usable: Vec<&Leaf> = leaves
        .iter()
        .filter(|l| l.corridor.is_none_or(|w| pillar && w >= 2500.0))
        .collect();
    let total: f64 = usable.iter().map(|l| l.region.area()).sum();
    let mut pick = uniform(rng, 0.0, 1.0) * total;
    let leaf = usable
        .iter()
        .find(|l| {
            pick -= l.region.area();
            pick <= 0.0
        })
        .or(usable.last())?;
    let (x0, x1) = leaf.region.extent(V::new(1.0, 0.0));
    let (y0, y1) = leaf.region.extent(V::new(0.0, 1.0));
    let centre = P::new(uniform(rng, x0, x1), uniform(rng, y0, y1));
    if !super::shapes::inside_convex(centre, &leaf.region.v) {
        return None;
    }
    let shape = island_shape(rng, kind)?;
    let turn = loop {
        let v = V::new(uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0));
        if (0.0625..=1.0).contains(&v.norm_squared()) {
            break unit(v)?;
        }
    };
    let poly: Vec<P> = shape
        .iter()
        .map(|p| centre + V::new(turn.x * p.x - turn.y * p.y, turn.y * p.x + turn.x * p.y))
        .collect();
    // Mostly near the narrowest passage, where wall following is hardest.
    let x = uniform(rng, 0.0, 1.0);
    let clearance = ISLAND_CLEARANCE_MM.0 + (ISLAND_CLEARANCE_MM.1 - ISLAND_CLEARANCE_MM.0) * x * x;
    // Inside a convex room and this far from all its walls, the island is wholly in the room:
    // blocks against walls are too shallow (<= 1.2 m) to swallow it.
    if !clear_of(&poly, pieces, None, clearance)
        || polygon_polygon(&poly, &[way.0, way.1]) < clearance.max(1000.0)
    {
        return None;
    }
    let width = min_width(&poly);
    pieces.extend(super::shapes::ring(&poly).map(|(a, b)| Piece {
        a,
        b,
        kind: Kind::Island,
    }));
    Some(Placed {
        kind,
        width,
        centre,
    })
}
