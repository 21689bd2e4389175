//! Every `.map` file p3d ships or writes must load in ARIA's `ArMap` (MobileSim 0.9.8 and every
//! ARIA program use it). The rules below are what its header handlers accept (ARIA's
//! `ArMapScan` and `ArArgumentBuilder`, read for behaviour; see protocol.md §7.1):
//!
//! * `MinPos:`, `MaxPos:`, `LineMinPos:`, `LineMaxPos:`: exactly two integers.
//! * `NumPoints:`, `NumLines:`: a count that is a *positive* integer (0 is refused: "bad
//!   argument, should be one integer").
//! * `Resolution:`: exactly one integer.
//! * `PointsAreSorted:`, `LinesAreSorted:`: `true`, `false`, `1` or `0`.
//! * `DATA` lines are two integers, `LINES` lines four.
//!
//! and what the ARIA tools themselves write: no point keywords (`NumPoints`, `Resolution`,
//! `MinPos`, `MaxPos`, `PointsAreSorted`) without points, no line keywords (`NumLines`,
//! `LineMinPos`, `LineMaxPos`, `LinesAreSorted`) without lines (AriaCoda's `triangle.map`).
//! Keywords are matched without regard to case, as ARIA's file parser does.

use p3d::map_pipeline::{MapBuildConfig, MapBuilder};
use p3d::mapping::{output::encode_aria_map, Thresholds};
use p3d_protocol::capture::{Capture, Record};
use p3d_sim::world::{bundled, bundled_names, generate, MapFile};

/// An integer as ARIA's `strtol`-based readers take it: optional sign, decimal digits, the
/// whole token, within a C `int`.
fn aria_int(t: &str) -> Option<i64> {
    let digits = t.strip_prefix(['-', '+']).unwrap_or(t);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    t.parse::<i64>().ok().filter(|v| i32::try_from(*v).is_ok())
}

/// What ARIA would refuse or what an ARIA tool would not write, one message per problem.
fn aria_problems(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut lines = text.lines();
    let intro = lines.next().unwrap_or("").trim();
    if intro != "2D-Map" && !intro.starts_with("2D-Map-Ex") {
        out.push(format!("line 1 is {intro:?}, not 2D-Map"));
    }
    #[derive(PartialEq)]
    enum Sec {
        Header,
        Lines,
        Data,
    }
    let mut sec = Sec::Header;
    let (mut points, mut segments) = (0usize, 0usize);
    let mut keywords: Vec<(usize, String)> = Vec::new();
    for (i, raw) in lines.enumerate() {
        let n = i + 2;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        let mut tok = line.split_whitespace();
        let first = tok.next().unwrap_or("");
        let args: Vec<&str> = tok.collect();
        if let Some(kw) = first.strip_suffix(':') {
            let kw = kw.to_ascii_lowercase();
            let ints = |k: usize| args.len() == k && args.iter().all(|a| aria_int(a).is_some());
            let ok = match kw.as_str() {
                "minpos" | "maxpos" | "lineminpos" | "linemaxpos" => ints(2),
                "numpoints" | "numlines" => args
                    .first()
                    .and_then(|a| aria_int(a))
                    .is_some_and(|v| v > 0),
                "resolution" => ints(1),
                "pointsaresorted" | "linesaresorted" => args.first().is_some_and(|a| {
                    ["true", "false", "1", "0"].contains(&a.to_ascii_lowercase().as_str())
                }),
                _ => true,
            };
            if !ok {
                out.push(format!("line {n}: ARIA refuses {line:?}"));
            }
            keywords.push((n, kw));
            continue;
        }
        match first {
            "LINES" => sec = Sec::Lines,
            "DATA" => sec = Sec::Data,
            _ => {
                let all: Vec<&str> = line.split_whitespace().collect();
                let ints = all.iter().all(|a| aria_int(a).is_some());
                match sec {
                    Sec::Lines if all.len() == 4 && ints => segments += 1,
                    Sec::Data if all.len() == 2 && ints => points += 1,
                    _ => out.push(format!("line {n}: ARIA cannot read {line:?}")),
                }
            }
        }
    }
    for (n, kw) in keywords {
        let point_kw = [
            "numpoints",
            "resolution",
            "minpos",
            "maxpos",
            "pointsaresorted",
        ];
        let line_kw = ["numlines", "lineminpos", "linemaxpos", "linesaresorted"];
        if points == 0 && point_kw.contains(&kw.as_str()) {
            out.push(format!("line {n}: {kw} in a map without points"));
        }
        if segments == 0 && line_kw.contains(&kw.as_str()) {
            out.push(format!("line {n}: {kw} in a map without lines"));
        }
    }
    out
}

fn assert_aria_loads(name: &str, text: &str) {
    let problems = aria_problems(text);
    assert!(
        problems.is_empty(),
        "{name}:\n{}\n--- file:\n{text}",
        problems.join("\n")
    );
}

#[test]
fn the_checker_catches_what_aria_refuses() {
    let old_world = "2D-Map\nNumPoints: 0\nResolution: 0\nLineMinPos: 0 0\nLineMaxPos: 1 1\nNumLines: 1\nLINES\n0 0 1 1\nDATA\n";
    assert_eq!(
        aria_problems(old_world).len(),
        3,
        "{:?}",
        aria_problems(old_world)
    );
    let old_output = "2D-Map\nMinPos: 0 0\nMaxPos: 0 0\nNumPoints: 1\nPointsAreSorted: false\nResolution: 50\nLineMinPos: 0 0\nLineMaxPos: 0 0\nNumLines: 0\nLinesAreSorted: false\nLINES\nDATA\n0 0\n";
    assert_eq!(
        aria_problems(old_output).len(),
        5,
        "{:?}",
        aria_problems(old_output)
    );
    assert!(!aria_problems("2D-Map\nLINES\n0 0 1.5 1\n").is_empty());
    assert!(!aria_problems("2D-Map\nMinPos: 0\nDATA\n1 1\n").is_empty());
}

#[test]
fn shipped_worlds_load_in_aria() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/sim/worlds");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "map") {
            assert_aria_loads(
                &p.display().to_string(),
                &std::fs::read_to_string(&p).unwrap(),
            );
            n += 1;
        }
    }
    assert_eq!(
        n,
        bundled_names().count(),
        "every bundled world is a file here"
    );
    for name in bundled_names() {
        let text = bundled(name).unwrap();
        assert_aria_loads(name, text);
        // The simulator's own writer, on every world and a generated maze.
        let m = MapFile::parse(text).unwrap();
        assert_aria_loads(&format!("{name} rewritten"), &m.to_map_string());
    }
    assert_aria_loads("maze", &generate::maze(3, 4, 3, 1500.0).to_map_string());
}

/// Generated office worlds (`random:SEED`) are written for MobileSim too: whole-millimetre
/// coordinates, a RobotHome cairn, and the header ARIA accepts; and `p3d_sim::world::resolve`
/// gives the same world as the generator.
#[test]
fn generated_worlds_load_in_aria() {
    for seed in [0, 1, 2, 7, 42, 99, 1234, u64::MAX] {
        let map = generate::office(seed);
        let text = map.to_map_string();
        assert_aria_loads(&format!("random:{seed}"), &text);
        let home = text
            .lines()
            .find(|l| l.starts_with("Cairn: RobotHome "))
            .unwrap_or_else(|| panic!("random:{seed}: no RobotHome"));
        // Cairn: RobotHome X Y TH "" ICON "Home": ARIA reads X, Y and TH as integers here too.
        let numbers: Vec<&str> = home.split_whitespace().skip(2).take(3).collect();
        assert!(
            numbers.iter().all(|t| aria_int(t).is_some()),
            "random:{seed}: {home}"
        );
        let (resolved, _) = p3d_sim::world::resolve(&format!("random:{seed}")).unwrap();
        assert_eq!(resolved, map);
    }
}

fn built(records: &[Record]) -> MapBuilder {
    let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
    for r in records {
        if let Record::Data(d) = r {
            b.on_record(d);
        }
    }
    b
}

#[test]
fn written_maps_load_in_aria() {
    // No points at all, then a real session's points.
    let empty = built(&[]);
    assert_aria_loads(
        "empty map",
        &encode_aria_map(empty.map(), &Thresholds::default()),
    );
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/amrisim_b_driveSonar.jsonl"
    ))
    .unwrap();
    let b = built(&Capture::parse_jsonl(&text).records);
    let map = encode_aria_map(b.map(), &Thresholds::default());
    assert!(map.lines().count() > 20, "the session has occupied cells");
    assert_aria_loads("session map", &map);
    // What `p3d map` writes (with the RobotHome cairn), and what p3d reads back.
    let dir = std::env::temp_dir().join(format!("p3d-aria-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args([
            "map",
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/tests/fixtures/amrisim_b_driveSonar.jsonl"
            ),
        ])
        .args(["--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written = std::fs::read_to_string(dir.join("map.map")).unwrap();
    assert_aria_loads("p3d map output", &written);
    let back = MapFile::parse(&written).unwrap();
    assert!(!back.points.is_empty() && back.cairns.len() == 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn both_header_forms_still_read() {
    let old = "2D-Map\nNumPoints: 0\nResolution: 0\nLineMinPos: 0 0\nLineMaxPos: 1000 0\nNumLines: 1\nLINES\n0 0 1000 0\nDATA\n";
    let new = "2D-Map\nLineMinPos: 0 0\nLineMaxPos: 1000 0\nNumLines: 1\nLINES\n0 0 1000 0\n";
    let (a, b) = (MapFile::parse(old).unwrap(), MapFile::parse(new).unwrap());
    assert_eq!(a.lines, b.lines);
    assert!(a.points.is_empty() && b.points.is_empty());
}
