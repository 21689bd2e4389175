use nalgebra::Point2;
use proptest::prelude::*;

use super::*;

/// Every keyword kind of protocol.md 7.1, an Ex source, DATA before LINES, CRLF and a BOM.
const FULL: &str = "\u{feff}2D-Map-Ex4\r
MinPos: -100 -200\r
MaxPos: 300 400\r
NumPoints: 3\r
PointsAreSorted: true\r
Resolution: 20\r
LineMinPos: 0 0\r
LineMaxPos: 1000 1000\r
NumLines: 2\r
LinesAreSorted: false\r
Display: Laser\r
Sources: sonar\r
sonarMinPos: 0 0\r
OriginLatLongAlt: 42.3601 -71.0942 12.5\r
MapInfo: GoalType Name=Goal \"Label=Normal Goal\" \"Desc=A goal with spaces\"\r
MapInfo: SectorType Name=Sim.BoxObstacle\r
CustomInfo: anything goes here\r
MetaInfo:\r
FutureKeyword: 1 2 3\r
Cairn: Goal 1234.5 -200 -38.2063 \"\" ICON \"Normal Goal\"\r
Cairn: RobotHome 5090 3580 54 \"home point\" ICON \"Home\"\r
Cairn: ForbiddenLine 0 0 0 \"\" ICON \"\" -100 200 300 400\r
Cairn: Sim.BoxObstacle 10 20 30 \"\" ICON \"A box\" 1 2 3 4 \"Label=x y\"\r
\r
DATA\r
-100 -200\r
300 400\r
0 0\r
LINES\r
0 0 1000 0\r
1000 0 1000 1000\r
sonar_DATA\r
5 5\r
sonar_LINES\r
1 2 3 4\r
";

#[test]
fn parses_every_keyword_kind() {
    let m = MapFile::parse(FULL).unwrap();
    assert_eq!(m.format, MapFormat::Extended("4".into()));
    assert_eq!(m.resolution_mm, Some(20.0));
    assert_eq!(
        m.origin,
        Some(LatLongAlt {
            lat_deg: 42.3601,
            lon_deg: -71.0942,
            alt_m: 12.5
        })
    );
    assert_eq!(m.points.len(), 3);
    assert_eq!(m.points[1], Point2::new(300.0, 400.0));
    assert_eq!(m.lines.len(), 2);
    assert_eq!(m.lines[1].b, Point2::new(1000.0, 1000.0));
    assert_eq!(m.sources.len(), 1);
    assert_eq!(m.sources[0].name, "sonar");
    assert_eq!(m.sources[0].points, vec![Point2::new(5.0, 5.0)]);
    assert_eq!(m.sources[0].lines.len(), 1);
    let kw: Vec<&str> = m.extra.iter().map(|e| e.keyword.as_str()).collect();
    assert_eq!(
        kw,
        [
            "Display",
            "Sources",
            "sonarMinPos",
            "MapInfo",
            "MapInfo",
            "CustomInfo",
            "MetaInfo",
            "FutureKeyword"
        ]
    );
    assert_eq!(
        m.extra[3].value,
        "GoalType Name=Goal \"Label=Normal Goal\" \"Desc=A goal with spaces\""
    );
    assert_eq!(m.extra[6].value, "");
    assert_eq!(m.cairns.len(), 4);
}

#[test]
fn cairns_with_quotes_decimals_and_type_data() {
    let m = MapFile::parse(FULL).unwrap();
    let goal = &m.cairns[0];
    assert_eq!(goal.kind, "Goal");
    assert_eq!(
        (goal.x_mm, goal.y_mm, goal.theta_deg),
        (1234.5, -200.0, -38.2063)
    );
    assert_eq!(goal.internal_name, "");
    assert_eq!(goal.icon, "ICON");
    assert_eq!(goal.label, "Normal Goal");
    assert!(goal.data.is_empty());
    assert_eq!(m.cairns[1].internal_name, "home point");
    assert_eq!(m.cairns[2].data, ["-100", "200", "300", "400"]);
    assert_eq!(m.cairns[3].label, "A box");
    assert_eq!(m.cairns[3].data, ["1", "2", "3", "4", "\"Label=x y\""]);
    let pose = m.start_pose();
    assert_eq!(pose.translation.vector.x, 5090.0);
    assert!((pose.rotation.angle() - 54f64.to_radians()).abs() < 1e-12);
}

#[test]
fn start_pose_rules() {
    let with = |cairns: &str| {
        MapFile::parse(&format!("2D-Map\n{cairns}"))
            .unwrap()
            .start_pose()
    };
    let xy = |p: nalgebra::Isometry2<f64>| (p.translation.vector.x, p.translation.vector.y);
    assert_eq!(xy(with("")), (0.0, 0.0));
    let dock = "Cairn: Dock 7 8 90 \"\" ICON \"d\"\n";
    let home = "Cairn: robothome 1 2 0 \"\" ICON \"h\"\n";
    let home2 = "Cairn: RobotHome 3 4 0 \"\" ICON \"h2\"\n";
    let not_home = "Cairn: RobotHomeWithHeading 5 6 0 \"\" ICON \"x\"\n";
    assert_eq!(xy(with(dock)), (7.0, 8.0));
    assert_eq!(xy(with(&format!("{not_home}{dock}"))), (7.0, 8.0));
    assert_eq!(xy(with(&format!("{dock}{home}{home2}"))), (1.0, 2.0));
    assert_eq!(xy(with(not_home)), (0.0, 0.0));
}

#[test]
fn parses_the_shared_capture() {
    let m = MapFile::parse(include_str!("../../../worlds/box10m.map")).unwrap();
    assert_eq!(m.format, MapFormat::Plain);
    assert_eq!(m.lines.len(), 8);
    assert!(m.points.is_empty());
    assert_eq!(m.start_pose(), nalgebra::Isometry2::identity());
}

#[test]
fn loads_from_disk_and_reports_io_errors() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/worlds/world1.map");
    assert_eq!(MapFile::load(path).unwrap().lines.len(), 4);
    let err = MapFile::load("/nonexistent/x.map").unwrap_err();
    assert!(matches!(err, MapError::Io { .. }));
    assert_eq!(err.line(), None);
    assert!(err.to_string().contains("/nonexistent/x.map"));
}

#[test]
fn loads_are_bounded_in_bytes_lines_and_extent() {
    // An endless device stops at the byte limit, which the message states.
    let e = MapFile::load("/dev/zero").unwrap_err();
    assert!(matches!(e, MapError::TooLarge { .. }), "{e}");
    assert!(
        e.to_string()
            .contains(&crate::limits::MAX_MAP_BYTES.to_string()),
        "{e}"
    );
    // Too many lines: refused before anything is built.
    let mut text = String::from("2D-Map\nDATA\n");
    text.push_str(&"0 0\n".repeat(crate::limits::MAX_MAP_LINES));
    let e = err(&text);
    assert!(matches!(e, MapError::TooManyLines { .. }), "{e}");
    assert!(e.to_string().contains("2000000"), "{e}");
    // A wall 1e20 mm long would make geometry cost grow with its length.
    for text in [
        "2D-Map\nLINES\n0 0 1e20 0\n",
        "2D-Map\nDATA\n-10000001 0\n",
        "2D-Map\nCairn: RobotHome 1e9 0 0 \"\" ICON \"x\"\n",
    ] {
        let e = err(text);
        assert!(matches!(e, MapError::OutOfRange { .. }), "{text:?}: {e}");
        assert!(e.to_string().contains("10000000 mm"), "{e}");
    }
    assert!(MapFile::parse("2D-Map\nLINES\n-10000000 0 10000000 0\n").is_ok());
}

#[test]
fn summaries_never_quote_the_file() {
    let secret = "root:$6$secret:19000:0:99999:7:::";
    for text in [
        secret.to_string(),
        format!("2D-Map\n# {secret}\n"),
        format!("2D-Map\nLINES\n1 2 3 {secret}\n"),
        format!("2D-Map\nDATA\n1 x{secret}\n"),
        format!("2D-Map\nCairn: Goal {secret} 0 0 \"\" ICON \"x\"\n"),
        format!("2D-Map\nMinPos: {secret} 1\n"),
    ] {
        let e = err(&text);
        assert!(
            e.to_string().contains("secret"),
            "the full message may quote: {e}"
        );
        assert!(!e.summary().contains("secret"), "{}", e.summary());
    }
}

fn err(text: &str) -> MapError {
    MapFile::parse(text).unwrap_err()
}

#[test]
fn malformed_intro() {
    for text in [
        "",
        "\n",
        "2D-Mapx\n",
        "3D-Map\nLINES\n",
        "2D-Map-Ex 2\n",
        "LINES\n0 0 1 1\n",
    ] {
        let e = err(text);
        assert!(matches!(e, MapError::BadIntro { .. }), "{text:?}: {e}");
        assert_eq!(e.line(), Some(1));
    }
    assert!(MapFile::parse("2D-Map-Ex\n").is_ok());
    assert!(MapFile::parse("  2D-Map  \r\n").is_ok());
}

#[test]
fn malformed_data_names_the_line() {
    // Line numbers count every physical line, blank ones included.
    let e = err("2D-Map\n\nLINES\n0 0 10 10\n0 0 x 10\n");
    assert!(
        matches!(&e, MapError::NotANumber { line: 5, token } if token == "x"),
        "{e}"
    );
    assert!(e.to_string().starts_with("line 5:"), "{e}");
    let e = err("2D-Map\r\nDATA\r\n1 2\r\n1 2 3\r\n");
    assert!(
        matches!(
            e,
            MapError::WrongTokenCount {
                line: 4,
                expected: 2,
                found: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = err("2D-Map\nLINES\n0 0 1\n");
    assert!(matches!(
        e,
        MapError::WrongTokenCount {
            line: 3,
            expected: 4,
            found: 3,
            ..
        }
    ));
    let e = err("2D-Map\nLINES\n0 0 1 inf\n");
    assert!(matches!(e, MapError::NotANumber { line: 3, .. }));
    let e = err("2D-Map\nLINES\n0 0 1 1e400\n");
    assert!(matches!(e, MapError::NotANumber { line: 3, .. }));
    let e = err("2D-Map\nlaser_DATA\n1 2\n3\n");
    assert!(matches!(e, MapError::WrongTokenCount { line: 4, .. }));
}

#[test]
fn malformed_cairns() {
    let cases = [
        "Cairn: Goal 1 2 3 \"\" ICON",
        "Cairn: Goal 1 two 3 \"\" ICON \"g\"",
        "Cairn: Goal 1 2 3 \"\" ICON \"unterminated",
        "Cairn: Goal 1 2 3 \"\" ICON lab\"el",
        "Cairn: Goal 1 2 3deg \"\" ICON \"g\"",
        "Cairn:",
    ];
    for cairn in cases {
        let e = err(&format!("2D-Map\nResolution: 0\n{cairn}\n"));
        assert!(
            matches!(e, MapError::BadCairn { line: 3, .. }),
            "{cairn}: {e}"
        );
        assert!(e.to_string().starts_with("line 3: bad Cairn"), "{e}");
    }
    // A bare (unquoted) label is tolerated.
    assert!(MapFile::parse("2D-Map\nCairn: Goal 1 2 3 x ICON label\n").is_ok());
}

#[test]
fn malformed_keywords_and_stray_lines() {
    let cases = [
        ("Resolution: fine", "Resolution"),
        ("Resolution: -5", "Resolution"),
        ("Resolution: 1 2", "Resolution"),
        ("OriginLatLongAlt: 1 2", "OriginLatLongAlt"),
        ("NumPoints: -1", "NumPoints"),
        ("NumLines: many", "NumLines"),
        ("MinPos: 1", "MinPos"),
        ("LineMaxPos: a b", "LineMaxPos"),
    ];
    for (line, keyword) in cases {
        let e = err(&format!("2D-Map\n{line}\n"));
        assert!(
            matches!(&e, MapError::BadKeyword { line: 2, keyword: k, .. } if k == keyword),
            "{line}: {e}"
        );
    }
    let e = err("2D-Map\nNumLines: 1\n0 0 1 1\nLINES\n");
    assert!(matches!(e, MapError::UnexpectedLine { line: 3, .. }), "{e}");
    // Garbage is quoted in the error but truncated.
    let long = "z".repeat(500);
    let e = err(&format!("2D-Map\n{long}\n"));
    assert!(e.to_string().len() < 200);
}

#[test]
fn keyword_lines_inside_sections_and_wrong_counts_are_tolerated() {
    let m = MapFile::parse(
        "2D-Map\nNumLines: 9\nLINES\n0 0 1 1\nCairn: Dock 1 1 0 \"\" ICON \"\"\n2 2 3 3\n",
    )
    .unwrap();
    assert_eq!(m.lines.len(), 2);
    assert_eq!(m.cairns.len(), 1);
}

#[test]
fn writer_round_trips_a_parsed_map() {
    let m = MapFile::parse(FULL).unwrap();
    let text = m.to_map_string();
    assert!(text.starts_with("2D-Map-Ex4\n"));
    assert!(text.contains("NumPoints: 3\n"));
    assert!(text.contains("MinPos: -100 -200\n"));
    assert!(text.contains("LineMaxPos: 1000 1000\n"));
    assert!(text.contains("Cairn: Goal 1234.5 -200 -38.2063 \"\" ICON \"Normal Goal\"\n"));
    assert_eq!(MapFile::parse(&text).unwrap(), m);
    // Bundled worlds survive a round trip too.
    for name in crate::world::bundled_names() {
        let m = MapFile::parse(crate::world::bundled(name).unwrap()).unwrap();
        assert_eq!(MapFile::parse(&m.to_map_string()).unwrap(), m, "{name}");
    }
}

#[test]
fn writer_makes_unsafe_strings_safe() {
    let mut m = MapFile::default();
    m.cairns.push(Cairn {
        kind: "My Type".into(),
        x_mm: f64::NAN,
        y_mm: 2.0,
        theta_deg: 0.5,
        internal_name: "a\"b".into(),
        icon: "".into(),
        label: "line\nbreak".into(),
        data: vec!["odd\"quote".into(), "two words".into(), "".into()],
    });
    m.extra.push(MetaEntry {
        keyword: "Cairn".into(),
        value: "not a cairn".into(),
    });
    m.extra.push(MetaEntry {
        keyword: "9lives: x".into(),
        value: "v".into(),
    });
    let back = MapFile::parse(&m.to_map_string()).unwrap();
    let c = &back.cairns[0];
    assert_eq!(
        (
            c.kind.as_str(),
            c.x_mm,
            c.internal_name.as_str(),
            c.icon.as_str(),
            c.label.as_str()
        ),
        ("My_Type", 0.0, "a'b", "ICON", "line break")
    );
    assert_eq!(c.data, ["oddquote", "\"two words\""]);
    assert_eq!(back.cairns.len(), 1);
    assert_eq!(back.extra[0].keyword, "X9lives__x");
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        (-100_000i32..100_000).prop_map(f64::from),
        (-1e7f64..1e7),
        Just(-0.0),
    ]
}

fn point() -> impl Strategy<Value = Point2<f64>> {
    (number(), number()).prop_map(|(x, y)| Point2::new(x, y))
}

fn line() -> impl Strategy<Value = MapLine> {
    (point(), point()).prop_map(|(a, b)| MapLine { a, b })
}

fn cairn() -> impl Strategy<Value = Cairn> {
    let word = "[A-Za-z][A-Za-z0-9_.]{0,8}";
    let text = "[A-Za-z0-9 =_.-]{0,12}";
    (
        word,
        number(),
        number(),
        number(),
        text,
        word,
        text,
        proptest::collection::vec("[A-Za-z0-9=.-]{1,6}", 0..4),
    )
        .prop_map(
            |(kind, x_mm, y_mm, theta_deg, internal_name, icon, label, data)| Cairn {
                kind,
                x_mm,
                y_mm,
                theta_deg,
                internal_name,
                icon,
                label,
                data,
            },
        )
}

fn map_file() -> impl Strategy<Value = MapFile> {
    let format = prop_oneof![
        Just(MapFormat::Plain),
        "[0-9]{0,1}".prop_map(MapFormat::Extended)
    ];
    let lat = (number(), number(), number()).prop_map(|(lat_deg, lon_deg, alt_m)| LatLongAlt {
        lat_deg,
        lon_deg,
        alt_m,
    });
    let extra = ("[A-Z][A-Za-z]{0,8}Info", "[ -~]{0,20}").prop_map(|(keyword, value)| MetaEntry {
        keyword,
        value: value.trim().to_owned(),
    });
    let source = (
        "[a-z]{1,6}",
        proptest::collection::vec(line(), 0..3),
        proptest::collection::vec(point(), 0..3),
    )
        .prop_map(|(name, lines, points)| SourceSection {
            name,
            lines,
            points,
        });
    (
        format,
        proptest::option::of(prop_oneof![Just(0.0), 1.0f64..100.0]),
        proptest::option::of(lat),
        proptest::collection::vec(line(), 0..20),
        proptest::collection::vec(point(), 0..20),
        proptest::collection::vec(cairn(), 0..4),
        proptest::collection::btree_map("[a-z]{1,6}", source, 0..2),
        proptest::collection::vec(extra, 0..4),
    )
        .prop_map(
            |(format, resolution_mm, origin, lines, points, cairns, sources, extra)| MapFile {
                format,
                resolution_mm,
                origin,
                lines,
                points,
                cairns,
                sources: sources
                    .into_iter()
                    .map(|(name, s)| SourceSection { name, ..s })
                    .collect(),
                extra,
            },
        )
}

proptest! {
    #[test]
    fn any_map_round_trips(mut m in map_file()) {
        let text = m.to_map_string();
        // `Resolution` only sizes points, and ARIA's tools leave it out without them.
        if m.points.is_empty() {
            m.resolution_mm = None;
        }
        prop_assert_eq!(MapFile::parse(&text).unwrap(), m);
    }

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        let _ = MapFile::parse(&text);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = MapFile::parse(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn arbitrary_body_after_a_valid_intro_never_panics(
        lines in proptest::collection::vec(
            prop_oneof![
                "[ -~]{0,30}",
                "(Cairn|Resolution|OriginLatLongAlt|NumLines|MapInfo): [ -~\"]{0,30}",
                Just("LINES".to_owned()),
                Just("DATA".to_owned()),
                "[a-z]{1,3}_(DATA|LINES)",
                "[-+0-9. eE]{0,20}",
            ],
            0..30,
        )
    ) {
        let text = format!("2D-Map\n{}", lines.join("\n"));
        if let Err(e) = MapFile::parse(&text) {
            let line = e.line().unwrap_or(0);
            prop_assert!(line >= 1 && line <= lines.len() + 1, "{}", e);
        }
    }
}
