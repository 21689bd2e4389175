//! The promises [`office`] makes, checked on seeds 0-199 from the written map alone (see
//! [`check`](super::check)), and how often each feature turns up.

use super::check::{analyse, Analysis};
use super::{office, IslandKind, OfficeSummary};
use crate::world::MapFile;

const SEEDS: u64 = 200;

#[test]
fn same_seed_same_world_and_the_file_reads_back_identically() {
    for seed in 0..SEEDS {
        let map = office(seed);
        assert_eq!(map, office(seed), "seed {seed}: not deterministic");
        let text = map.to_map_string();
        let back = MapFile::parse(&text).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_eq!(
            back, map,
            "seed {seed}: the written file reads back differently"
        );
        let whole = |v: f64| v.fract() == 0.0 && v.abs() < 1e6;
        assert!(
            map.lines
                .iter()
                .all(|l| [l.a.x, l.a.y, l.b.x, l.b.y].into_iter().all(whole)),
            "seed {seed}: coordinates must be whole millimetres for ARIA"
        );
        let home = map.cairns.first().expect("a RobotHome cairn");
        assert!(home.kind == "RobotHome" && whole(home.x_mm) && whole(home.theta_deg));
    }
    assert_ne!(office(1).lines, office(2).lines);
}

/// One world's failures, each naming the promise it breaks.
fn problems(seed: u64, a: &Analysis, s: &OfficeSummary) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |ok: bool, what: String| {
        if !ok {
            out.push(format!("seed {seed}: {what}"));
        }
    };
    check(!a.leaks, "the flood fill from the start gets out".into());
    check(
        a.dangling == 0,
        format!("{} wall ends join nothing", a.dangling),
    );
    check(
        a.start_clearance >= 800.0,
        format!("start {:.0} mm from a wall", a.start_clearance),
    );
    check(
        a.first_wall
            .is_some_and(|(d, building)| building && d <= 2500.0),
        format!("first wall ahead of the start: {:?}", a.first_wall),
    );
    check(
        a.disc_share >= 0.70,
        format!(
            "the robot's disc sweeps only {:.0}% of the floor",
            100.0 * a.disc_share
        ),
    );
    check(
        a.island_gap >= 1000.0,
        format!("an island {:.0} mm from something", a.island_gap),
    );
    for &(width, mid, _, _) in &a.narrow {
        let in_door = s
            .doorways
            .iter()
            .any(|d| (mid - d.centre).norm() <= d.width_mm / 2.0 + 250.0);
        check(
            in_door && width >= 899.0,
            format!("a {width:.0} mm passage at ({:.0}, {:.0})", mid.x, mid.y),
        );
    }
    for c in &a.corners {
        check(
            (29.5..=150.5).contains(&c.angle_deg),
            format!("a {:?} corner", c),
        );
    }
    check(
        [a.size_m.0, a.size_m.1]
            .iter()
            .all(|m| (7.0..=22.0).contains(m)),
        format!("walls span {:.1} x {:.1} m", a.size_m.0, a.size_m.1),
    );
    check(
        (40.0..=230.0).contains(&a.free_m2),
        format!("{:.0} m^2 of floor", a.free_m2),
    );
    check(
        (9000.0..=17_000.0).contains(&s.width_mm) && (7000.0..=13_000.0).contains(&s.depth_mm),
        format!("building {} x {} mm", s.width_mm, s.depth_mm),
    );
    for d in &s.doorways {
        check(
            (900.0..=1500.0).contains(&d.width_mm),
            format!("a {:.0} mm doorway", d.width_mm),
        );
    }
    for w in &s.corridor_widths_mm {
        check(
            (1200.0..=3000.0).contains(w),
            format!("a {w:.0} mm corridor"),
        );
    }
    for i in &s.islands {
        check(
            (100.0..=2000.0).contains(&i.width_mm),
            format!("a {:.0} mm wide island", i.width_mm),
        );
    }
    out
}

/// Share of worlds where `f` holds, in percent.
fn share<T>(all: &[T], f: impl Fn(&T) -> bool) -> f64 {
    100.0 * all.iter().filter(|x| f(x)).count() as f64 / all.len().max(1) as f64
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len().saturating_sub(1)) as f64 * p).round() as usize;
    v.get(i).copied().unwrap_or(f64::NAN)
}

/// Checks every seed in `seeds`, prints how often each feature turns up and the measured
/// margins, and fails on any broken promise or a feature in fewer than 30% of the worlds.
fn sweep(seeds: std::ops::Range<u64>) {
    let mut failures = Vec::new();
    let mut worlds = Vec::new();
    let mut attempts = Vec::new();
    for seed in seeds.clone() {
        let (map, summary, tries) = super::office::build(seed);
        let a = analyse(&map);
        failures.extend(problems(seed, &a, &summary));
        attempts.push(tries as f64);
        worlds.push((a, summary));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));

    let angled = |c: &super::check::Corner| (c.angle_deg - 90.0).abs() > 2.0;
    let stats = [
        (
            "a corridor",
            share(&worlds, |w| !w.1.corridor_widths_mm.is_empty()),
        ),
        ("3+ rooms", share(&worlds, |w| w.1.rooms >= 3)),
        ("an island", share(&worlds, |w| w.0.islands > 0)),
        (
            "an island narrower than the robot (425 mm)",
            share(&worlds, |w| w.1.islands.iter().any(|i| i.width_mm < 425.0)),
        ),
        (
            "a thin wall",
            share(&worlds, |w| {
                w.1.islands.iter().any(|i| i.kind == IslandKind::ThinWall)
            }),
        ),
        (
            "a free-standing block",
            share(&worlds, |w| {
                w.1.islands.iter().any(|i| i.kind == IslandKind::Block)
            }),
        ),
        (
            "a pillar",
            share(&worlds, |w| {
                w.1.islands.iter().any(|i| i.kind == IslandKind::Pillar)
            }),
        ),
        (
            "a block against a wall",
            share(&worlds, |w| w.1.wall_blocks > 0),
        ),
        (
            "a partition out of a wall",
            share(&worlds, |w| w.1.partitions > 0),
        ),
        (
            "a thin wall or partition",
            share(&worlds, |w| {
                w.1.partitions > 0 || w.1.islands.iter().any(|i| i.kind == IslandKind::ThinWall)
            }),
        ),
        (
            "an angled wall (>= 0.5 m)",
            share(&worlds, |w| w.0.angled_walls > 0),
        ),
        (
            "a concave corner not 90 deg",
            share(&worlds, |w| {
                w.0.corners.iter().any(|c| !c.convex && angled(c))
            }),
        ),
        (
            "a concave corner under 60 deg",
            share(&worlds, |w| {
                w.0.corners.iter().any(|c| !c.convex && c.angle_deg < 60.0)
            }),
        ),
        (
            "a convex corner not 90 deg",
            share(&worlds, |w| {
                w.0.corners.iter().any(|c| c.convex && angled(c))
            }),
        ),
        (
            "a convex corner under 60 deg",
            share(&worlds, |w| {
                w.0.corners.iter().any(|c| c.convex && c.angle_deg < 60.0)
            }),
        ),
        (
            "a doorway under 1 m",
            share(&worlds, |w| {
                w.1.doorways.iter().any(|d| d.width_mm < 1000.0)
            }),
        ),
        (
            "a corridor under 1.5 m",
            share(&worlds, |w| {
                w.1.corridor_widths_mm.iter().any(|c| *c < 1500.0)
            }),
        ),
        (
            "a turned building",
            share(&worlds, |w| w.1.turned_deg != 0.0),
        ),
    ];
    let all = |f: &dyn Fn(&(Analysis, OfficeSummary)) -> f64| -> Vec<f64> {
        worlds.iter().map(f).collect()
    };
    let range = |name: &str, v: Vec<f64>, unit: &str| {
        eprintln!(
            "  {name}: min {:.2}, 10th pct {:.2}, median {:.2}, max {:.2}{unit}",
            percentile(v.clone(), 0.0),
            percentile(v.clone(), 0.1),
            percentile(v.clone(), 0.5),
            percentile(v, 1.0)
        );
    };
    eprintln!("office worlds, seeds {}-{}:", seeds.start, seeds.end - 1);
    for (what, pct) in &stats {
        eprintln!("  {pct:5.1}% have {what}");
    }
    range(
        "disc-swept share of the floor",
        all(&|w| 100.0 * w.0.disc_share),
        " %",
    );
    range("floor", all(&|w| w.0.free_m2), " m^2");
    range("rooms", all(&|w| w.1.rooms as f64), "");
    range("wall segments", all(&|w| w.0.segments as f64), "");
    range(
        "start clearance",
        all(&|w| w.0.start_clearance / 1000.0),
        " m",
    );
    range(
        "first wall ahead of the start",
        all(&|w| w.0.first_wall.map_or(f64::NAN, |f| f.0 / 1000.0)),
        " m",
    );
    let gaps: Vec<f64> = worlds
        .iter()
        .filter(|w| w.0.islands > 0)
        .map(|w| w.0.island_gap / 1000.0)
        .collect();
    range(
        "narrowest gap round an island (worlds with one)",
        gaps,
        " m",
    );
    let corners = |convex: bool| -> Vec<f64> {
        worlds
            .iter()
            .flat_map(|w| w.0.corners.iter())
            .filter(|c| c.convex == convex)
            .map(|c| c.angle_deg)
            .collect()
    };
    range("concave corners", corners(false), " deg");
    range("convex corners", corners(true), " deg");
    range("floor plans drawn", attempts, "");
    let unprobed: usize = worlds.iter().map(|w| w.0.unprobed).sum();
    eprintln!("  {unprobed} vertices too tight to probe");
    for (what, pct) in stats {
        assert!(pct >= 30.0, "only {pct:.0}% of worlds have {what}");
    }
}

#[test]
fn every_world_is_closed_free_passable_and_varied() {
    sweep(0..SEEDS);
}

/// The same on ten times as many seeds, for release builds:
/// `cargo test -p p3d-sim --release --lib office_tests -- --ignored --nocapture`.
#[test]
#[ignore = "slow in debug builds; run with --release"]
fn two_thousand_more_seeds() {
    sweep(SEEDS..SEEDS + 2000);
}

#[test]
fn the_fallback_world_keeps_the_promises_too() {
    let (map, summary) = super::office::fallback();
    let a = analyse(&map);
    assert_eq!(problems(u64::MAX, &a, &summary), Vec::<String>::new());
}

/// FNV-1a of the written map: a change of platform, of `rand`'s streams or of the generator
/// changes these, and with them every world a recorded run or a statistic refers to.
fn fingerprint(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn the_first_worlds_are_pinned() {
    let got: Vec<(usize, u64)> = (0..4)
        .map(|seed| {
            let map = office(seed);
            (map.lines.len(), fingerprint(&map.to_map_string()))
        })
        .collect();
    assert_eq!(
        got,
        [
            (52, 0x0a34_94ed_e50c_465f),
            (59, 0x6771_ee4d_deee_fb2b),
            (33, 0x1941_feb1_4a27_a6d2),
            (36, 0x4802_92e9_30f4_949d),
        ],
        "the generator, rand or this platform's arithmetic changed the worlds"
    );
}
