//! The floor plan of an office world: a convex building outline, cut recursively into rooms and
//! corridors by thick walls (some at an angle), joined by doorways along a spanning tree, so every
//! room is reachable and the walls all hang together.
//!
//! Why a tree of doorways: with one more doorway a stretch of wall between two doorways could
//! come loose from everything else and become an island with doorway-wide (0.9 m) passages
//! around it; islands are placed on purpose, with wider passages, by [`super::furnish`].

use rand::Rng;
use rand_pcg::Pcg64;

use super::shapes::{
    cos_angle, len, min_width, perp, sign, slab_cut, uniform, unit, Region, Tag, Wall, P, V,
};

/// Narrowest room: three metres across in every direction.
pub(super) const ROOM_MIN_WIDTH_MM: f64 = 3000.0;
/// Corridor widths, kept 5 mm inside the advertised 1.2-3 m so rounding to whole millimetres
/// cannot push them out.
pub(super) const CORRIDOR_WIDTH_MM: (f64, f64) = (1205.0, 2995.0);
/// Doorway widths, likewise inside 0.9-1.5 m.
pub(super) const DOOR_WIDTH_MM: (f64, f64) = (905.0, 1495.0);
/// A wall meets the boundary at least this far from a corner, and passes at least this far from
/// it, so no room edge is short and no pocket by a corner narrower than 1 m (50 mm kept for
/// rounding).
const CUT_MARGIN_MM: f64 = 1050.0;
/// A doorway's jamb is this far from any corner at 90 deg or more, and `DOOR_CLEAR_MM / sin`
/// from an acute one, so the other wall is at least this far from the jamb (1 m and 50 mm for
/// rounding).
const DOOR_CLEAR_MM: f64 = 1050.0;
/// Walls meet at 35-145 deg: inside the 30-150 deg the world promises, with room for rounding.
const COS_35: f64 = 0.819_152_044_288_991_8;
const COS_150: f64 = -0.866_025_403_784_438_6;
const COS_30: f64 = 0.866_025_403_784_438_6;
const MAX_ROOMS: usize = 9;

/// A room or corridor: a convex region of free floor.
#[derive(Debug, Clone)]
pub(super) struct Leaf {
    pub region: Region,
    /// Width of a corridor; `None` for a room.
    pub corridor: Option<f64>,
}

/// A doorway through wall `wall` between `s0` and `s1` along it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Door {
    pub wall: usize,
    pub s0: f64,
    pub s1: f64,
}

#[derive(Debug, Clone)]
pub(super) struct Layout {
    pub width: f64,
    pub depth: f64,
    pub walls: Vec<Wall>,
    pub leaves: Vec<Leaf>,
    /// Where walls stand on the outline or on another wall (solid on both sides).
    pub ends: Vec<(P, P)>,
    pub doors: Vec<Door>,
}

/// One floor plan, or `None` if this draw of the dice gave rooms that no doorway tree joins.
pub(super) fn layout(rng: &mut Pcg64) -> Option<Layout> {
    let (outline, width, depth) = outline(rng);
    let t = uniform(rng, 100.0, 200.0_f64).round();
    let area = outline.area();
    let target = uniform(rng, 14.0e6, 40.0e6_f64).min(area / 2.2);
    let mut plan = Layout {
        width,
        depth,
        walls: Vec::new(),
        leaves: Vec::new(),
        ends: Vec::new(),
        doors: Vec::new(),
    };
    let mut todo = Vec::new();
    let first = rng
        .random_bool(0.75)
        .then(|| corridor(rng, &outline, t, &mut plan))
        .flatten();
    match first {
        Some(parts) => todo.extend(parts),
        None => todo.push(outline),
    }
    while let Some(r) = todo.pop() {
        let rooms = plan.leaves.len() + todo.len() + 1;
        if r.area() <= 1.3 * target || rooms >= MAX_ROOMS {
            plan.leaves.push(Leaf {
                region: r,
                corridor: None,
            });
            continue;
        }
        let wide = r.area() > 3.0 * target;
        let mut done = None;
        for _ in 0..12 {
            done = if wide && rng.random_bool(0.15) {
                corridor(rng, &r, t, &mut plan)
            } else {
                split(rng, &r, t, &mut plan).map(|(a, b)| vec![a, b])
            };
            if done.is_some() {
                break;
            }
        }
        match done {
            Some(parts) => todo.extend(parts),
            None => plan.leaves.push(Leaf {
                region: r,
                corridor: None,
            }),
        }
    }
    doors(rng, &mut plan).then_some(plan)
}

/// A rectangle of 9-17 x 7-13 m, sometimes with one side leaning in and some corners cut off
/// at an angle; every corner 30-150 deg, every side at least 1.5 m.
fn outline(rng: &mut Pcg64) -> (Region, f64, f64) {
    let w = uniform(rng, 9000.0, 17_000.0_f64).round();
    let h = uniform(rng, 7000.0, 13_000.0_f64.min(w)).round();
    let mut v = vec![
        P::new(0.0, 0.0),
        P::new(w, 0.0),
        P::new(w, h),
        P::new(0.0, h),
    ];
    if rng.random_bool(0.3) {
        // Moving one corner inwards along the x axis leans the east or west wall by 11-29 deg
        // and keeps the building inside its w x h box.
        let lean = (uniform(rng, 0.2, 0.55) * h).round();
        let corner = rng.random_range(0..4);
        if let Some(p) = v.get_mut(corner) {
            p.x += if corner == 1 || corner == 2 {
                -lean
            } else {
                lean
            };
        }
    }
    let mut i = 0;
    while i < v.len() {
        if rng.random_bool(0.3) {
            let a = uniform(rng, 900.0, 2500.0_f64).round();
            let b = (a * uniform(rng, 0.6, 1.7)).round();
            if let Some(cut) = chamfer(&v, i, a, b) {
                v = cut;
                i += 1;
            }
        }
        i += 1;
    }
    let tags = vec![Tag::Outline; v.len()];
    (Region { v, tags }, w, h)
}

/// `v` with corner `i` cut off `a` along the edge before it and `b` along the edge after, if
/// every corner stays 30-150 deg and every side 1.5 m or longer.
fn chamfer(v: &[P], i: usize, a: f64, b: f64) -> Option<Vec<P>> {
    let n = v.len();
    let (prev, at, next) = (*v.get((i + n - 1) % n)?, *v.get(i)?, *v.get((i + 1) % n)?);
    let x = at + unit(prev - at)? * a;
    let y = at + unit(next - at)? * b;
    let mut out: Vec<P> = v.get(..i)?.to_vec();
    out.extend([x, y]);
    out.extend(v.get(i + 1..)?.iter().copied());
    let m = out.len();
    let ok = (0..m).all(|k| {
        let (p, c, q) = (out[(k + m - 1) % m], out[k], out[(k + 1) % m]);
        let cos = cos_angle(p, c, q);
        (COS_150..=COS_30).contains(&cos) && len(q - c) >= 1500.0
    });
    ok.then_some(out)
}

/// The axis along which `r` is longest, and the other one.
fn axes(r: &Region) -> (V, V) {
    let (x0, x1) = r.extent(V::new(1.0, 0.0));
    let (y0, y1) = r.extent(V::new(0.0, 1.0));
    if x1 - x0 >= y1 - y0 {
        (V::new(1.0, 0.0), V::new(0.0, 1.0))
    } else {
        (V::new(0.0, 1.0), V::new(1.0, 0.0))
    }
}

/// `n0` leaned by 11-50 deg with probability `p`.
fn slant(rng: &mut Pcg64, n0: V, p: f64) -> V {
    if !rng.random_bool(p) {
        return n0;
    }
    let k = uniform(rng, 0.2, 1.2) * sign(rng);
    unit(n0 + perp(n0) * k).unwrap_or(n0)
}

/// A wall of thickness `t` along the line `n . p = c`.
fn wall_at(n: V, c: f64, t: f64) -> Wall {
    Wall {
        o: P::from(n * c),
        n,
        u: perp(n),
        t,
    }
}

/// Cuts `r` with `w` if both parts are at least `min_plus` / `min_minus` wide and the wall meets
/// the boundary at 35-145 deg; records the wall and its ends.
fn cut_with(
    r: &Region,
    w: Wall,
    min_plus: f64,
    min_minus: f64,
    plan: &mut Layout,
) -> Option<(Region, Region)> {
    let cut = slab_cut(r, &w, plan.walls.len(), CUT_MARGIN_MM)?;
    let square_enough = cut
        .ends
        .iter()
        .all(|&(a, b)| unit(b - a).is_some_and(|d| d.dot(&w.u).abs() <= COS_35));
    if !square_enough || min_width(&cut.plus.v) < min_plus || min_width(&cut.minus.v) < min_minus {
        return None;
    }
    plan.walls.push(w);
    plan.ends.extend(cut.ends);
    Some((cut.plus, cut.minus))
}

/// One wall across the long side of `r`, leaning with probability 0.4.
fn split(rng: &mut Pcg64, r: &Region, t: f64, plan: &mut Layout) -> Option<(Region, Region)> {
    let (long, _) = axes(r);
    let n = slant(rng, long, 0.4);
    let (lo, hi) = r.extent(n);
    let (a, b) = (
        lo + ROOM_MIN_WIDTH_MM + t / 2.0,
        hi - ROOM_MIN_WIDTH_MM - t / 2.0,
    );
    if b <= a {
        return None;
    }
    let c = a + (b - a) * uniform(rng, 0.15, 0.85);
    cut_with(
        r,
        wall_at(n, c, t),
        ROOM_MIN_WIDTH_MM,
        ROOM_MIN_WIDTH_MM,
        plan,
    )
}

/// A corridor through `r` (between two rooms) or along its longest side (one room beside it);
/// the corridor becomes a leaf, the rooms are returned to be cut further.
fn corridor(rng: &mut Pcg64, r: &Region, t: f64, plan: &mut Layout) -> Option<Vec<Region>> {
    // Narrow corridors are the common (and the hard) case: 41% under 1.5 m.
    let x = uniform(rng, 0.0, 1.0);
    let cw = (CORRIDOR_WIDTH_MM.0 + (CORRIDOR_WIDTH_MM.1 - CORRIDOR_WIDTH_MM.0) * x * x).round();
    if rng.random_bool(0.6) {
        central_corridor(rng, r, t, cw, plan).or_else(|| side_corridor(r, t, cw, plan))
    } else {
        side_corridor(r, t, cw, plan).or_else(|| central_corridor(rng, r, t, cw, plan))
    }
}

/// Two parallel walls `cw` apart along the long side of `r`, leaning with probability 0.25.
fn central_corridor(
    rng: &mut Pcg64,
    r: &Region,
    t: f64,
    cw: f64,
    plan: &mut Layout,
) -> Option<Vec<Region>> {
    let (_, short) = axes(r);
    let n = slant(rng, short, 0.25);
    let (lo, hi) = r.extent(n);
    let (a, b) = (
        lo + ROOM_MIN_WIDTH_MM + t / 2.0,
        hi - ROOM_MIN_WIDTH_MM - 1.5 * t - cw,
    );
    if b <= a {
        return None;
    }
    let c1 = a + (b - a) * uniform(rng, 0.1, 0.9);
    let (walls, ends) = (plan.walls.len(), plan.ends.len());
    let (rest, room_minus) = cut_with(r, wall_at(n, c1, t), cw, ROOM_MIN_WIDTH_MM, plan)?;
    let cut = cut_with(
        &rest,
        wall_at(n, c1 + t + cw, t),
        ROOM_MIN_WIDTH_MM,
        cw - 1.0,
        plan,
    );
    match cut {
        Some((room_plus, strip)) if keep_corridor(strip.clone(), n, cw, plan) => {
            Some(vec![room_plus, room_minus])
        }
        _ => {
            plan.walls.truncate(walls);
            plan.ends.truncate(ends);
            None
        }
    }
}

/// One wall parallel to the longest side of `r`, `cw` in from it.
fn side_corridor(r: &Region, t: f64, cw: f64, plan: &mut Layout) -> Option<Vec<Region>> {
    let (a, b, _) = r
        .edges()
        .max_by(|x, y| len(x.1 - x.0).total_cmp(&len(y.1 - y.0)))?;
    // Counter-clockwise: the floor is on the left of every edge.
    let n = perp(unit(b - a)?);
    let c = a.coords.dot(&n) + cw + t / 2.0;
    let (walls, ends) = (plan.walls.len(), plan.ends.len());
    let (room, strip) = cut_with(r, wall_at(n, c, t), ROOM_MIN_WIDTH_MM, cw - 1.0, plan)?;
    if keep_corridor(strip, n, cw, plan) {
        Some(vec![room])
    } else {
        plan.walls.truncate(walls);
        plan.ends.truncate(ends);
        None
    }
}

/// Records `strip` as a corridor if it is at least three times as long as it is wide (and
/// 4.5 m): a shorter one is a room.
fn keep_corridor(strip: Region, n: V, cw: f64, plan: &mut Layout) -> bool {
    let (s0, s1) = strip.extent(perp(n));
    if s1 - s0 < 3.0 * cw.max(1500.0) {
        return false;
    }
    plan.leaves.push(Leaf {
        region: strip,
        corridor: Some(cw),
    });
    true
}

/// Where along its wall one leaf's face edge runs, and how close to each end a doorway may come.
struct FaceSpan {
    leaf: usize,
    lo: f64,
    hi: f64,
}

/// How far a jamb stays from a corner whose angle has cosine `cos`.
fn corner_margin(cos: f64) -> f64 {
    if cos > 0.0 {
        DOOR_CLEAR_MM / (1.0 - cos * cos).max(1e-6).sqrt()
    } else {
        DOOR_CLEAR_MM
    }
}

/// The stretch of wall a doorway may use on each face edge, by wall and side.
fn face_spans(plan: &Layout) -> Vec<(usize, i8, FaceSpan)> {
    let mut out = Vec::new();
    for (li, leaf) in plan.leaves.iter().enumerate() {
        let v = &leaf.region.v;
        let n = v.len();
        for (j, &tag) in leaf.region.tags.iter().enumerate() {
            let Tag::Face { wall, side } = tag else {
                continue;
            };
            let (Some(w), Some(&a), Some(&b)) =
                (plan.walls.get(wall), v.get(j), v.get((j + 1) % n))
            else {
                continue;
            };
            let (Some(&before), Some(&after)) = (v.get((j + n - 1) % n), v.get((j + 2) % n)) else {
                continue;
            };
            let (sa, sb) = (w.along(a), w.along(b));
            let (ma, mb) = (
                corner_margin(cos_angle(before, a, b)),
                corner_margin(cos_angle(a, b, after)),
            );
            let (lo, hi) = if sa <= sb {
                (sa + ma, sb - mb)
            } else {
                (sb + mb, sa - ma)
            };
            out.push((wall, side, FaceSpan { leaf: li, lo, hi }));
        }
    }
    out
}

fn root(parent: &mut [usize], mut i: usize) -> usize {
    while let Some(&p) = parent.get(i) {
        if p == i {
            break;
        }
        let grand = parent.get(p).copied().unwrap_or(p);
        if let Some(slot) = parent.get_mut(i) {
            *slot = grand;
        }
        i = grand;
    }
    i
}

/// Joins every leaf with doorways along a random spanning tree, rooms to corridors first.
/// `false` if some leaf cannot be reached (no wall stretch long enough for a doorway).
fn doors(rng: &mut Pcg64, plan: &mut Layout) -> bool {
    let spans = face_spans(plan);
    let mut options = Vec::new();
    for (wall, side, a) in spans.iter().filter(|s| s.1 == 1) {
        for (_, _, b) in spans.iter().filter(|s| s.0 == *wall && s.1 == -*side) {
            let (lo, hi) = (a.lo.max(b.lo), a.hi.min(b.hi));
            if hi - lo < DOOR_WIDTH_MM.0 + 1.0 {
                continue;
            }
            let corridor = [a.leaf, b.leaf]
                .iter()
                .any(|&l| plan.leaves.get(l).is_some_and(|x| x.corridor.is_some()));
            let weight = uniform(rng, 0.0, 1.0) + if corridor { 0.0 } else { 1.0 };
            options.push((weight, a.leaf, b.leaf, *wall, lo, hi));
        }
    }
    options.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut parent: Vec<usize> = (0..plan.leaves.len()).collect();
    let mut joined = 1;
    for (_, a, b, wall, lo, hi) in options {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra == rb {
            continue;
        }
        if let Some(slot) = parent.get_mut(ra) {
            *slot = rb;
        }
        joined += 1;
        let widest = (hi - lo).min(DOOR_WIDTH_MM.1);
        let dw = uniform(rng, DOOR_WIDTH_MM.0, widest).round().min(hi - lo);
        let s0 = lo + (hi - lo - dw) * uniform(rng, 0.0, 1.0);
        plan.doors.push(Door {
            wall,
            s0,
            s1: s0 + dw,
        });
    }
    joined == plan.leaves.len()
}
