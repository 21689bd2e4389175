//! Line grammar of ARIA `.map` files (protocol.md §7.1), written with nom.
//!
//! A file is read line by line; each line is classified on its own (blank, `Keyword: value`,
//! section header, or numbers), so an error can always name the line it came from. Nothing here
//! indexes into the text: slices come from nom or from `split_*`, so arbitrary input cannot panic.

use nalgebra::Point2;
use nom::branch::alt;
use nom::bytes::complete::{take_till, take_till1, take_while1};
use nom::character::complete::char;
use nom::combinator::{all_consuming, recognize, verify};
use nom::multi::many1;
use nom::number::complete::recognize_float;
use nom::sequence::delimited;
use nom::{IResult, Parser};
use tracing::debug;

use super::{Cairn, LatLongAlt, MapError, MapFile, MapFormat, MapLine, MetaEntry, SourceSection};
use crate::limits::{MAX_MAP_LINES, MAX_WORLD_COORD_MM};

/// Longest excerpt of offending text copied into an error, so a binary file gives a readable message.
const EXCERPT_CHARS: usize = 60;

/// How one physical line of the file reads.
#[derive(Debug, PartialEq)]
enum Line<'a> {
    Blank,
    Keyword { keyword: &'a str, value: &'a str },
    Section(Section<'a>),
    Other(&'a str),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Section<'a> {
    Lines,
    Data,
    SourceLines(&'a str),
    SourceData(&'a str),
}

/// Where the parser is: before any section, or filling one.
#[derive(Debug, Clone, Copy)]
enum State {
    Header,
    Lines,
    Data,
    SourceLines(usize),
    SourceData(usize),
}

pub(super) fn parse(text: &str) -> Result<MapFile, MapError> {
    // Counted before anything is built, so an oversized map costs one pass over its bytes.
    if text.bytes().filter(|&b| b == b'\n').count() >= MAX_MAP_LINES {
        return Err(MapError::TooManyLines {
            limit: MAX_MAP_LINES,
        });
    }
    let mut lines = text.lines();
    let intro = lines.next().unwrap_or("");
    let mut map = MapFile {
        format: parse_intro(intro)?,
        ..MapFile::default()
    };
    let mut declared = Declared::default();
    let mut state = State::Header;
    for (index, raw) in lines.enumerate() {
        let line_no = index + 2;
        match classify(raw) {
            Line::Blank => {}
            Line::Keyword { keyword, value } => {
                keyword_line(&mut map, &mut declared, line_no, keyword, value)?;
            }
            Line::Section(section) => state = enter_section(&mut map, section),
            Line::Other(text) => data_line(&mut map, state, line_no, text)?,
        }
    }
    declared.compare(&map);
    Ok(map)
}

fn parse_intro(line: &str) -> Result<MapFormat, MapError> {
    let word = line.trim_start_matches('\u{feff}').trim();
    if word == "2D-Map" {
        return Ok(MapFormat::Plain);
    }
    match word.strip_prefix("2D-Map-Ex") {
        Some(suffix) if !suffix.contains(char::is_whitespace) => {
            Ok(MapFormat::Extended(suffix.to_owned()))
        }
        _ => Err(MapError::BadIntro {
            found: excerpt(word),
        }),
    }
}

fn classify(raw: &str) -> Line<'_> {
    let line = raw.trim();
    if line.is_empty() {
        return Line::Blank;
    }
    if let Ok((value, keyword)) = keyword_prefix(line) {
        return Line::Keyword {
            keyword,
            value: value.trim(),
        };
    }
    match line {
        "LINES" => return Line::Section(Section::Lines),
        "DATA" => return Line::Section(Section::Data),
        _ => {}
    }
    if !line.contains(char::is_whitespace) {
        if let Some(src) = line.strip_suffix("_LINES").filter(|s| !s.is_empty()) {
            return Line::Section(Section::SourceLines(src));
        }
        if let Some(src) = line.strip_suffix("_DATA").filter(|s| !s.is_empty()) {
            return Line::Section(Section::SourceData(src));
        }
    }
    Line::Other(line)
}

/// `Keyword:` at the start of a line: a letter, then anything but whitespace or a colon, then `:`.
/// Requiring a leading letter keeps numbers such as `1:2` from passing as keywords.
fn keyword_prefix(line: &str) -> IResult<&str, &str> {
    let (rest, keyword) = verify(
        take_while1(|c: char| !c.is_whitespace() && c != ':'),
        |k: &str| k.chars().next().is_some_and(|c| c.is_ascii_alphabetic()),
    )
    .parse(line)?;
    let (rest, _) = char(':').parse(rest)?;
    Ok((rest, keyword))
}

fn enter_section(map: &mut MapFile, section: Section<'_>) -> State {
    let source_index = |map: &mut MapFile, name: &str| {
        if let Some(i) = map.sources.iter().position(|s| s.name == name) {
            return i;
        }
        map.sources.push(SourceSection {
            name: name.to_owned(),
            ..SourceSection::default()
        });
        map.sources.len() - 1
    };
    match section {
        Section::Lines => State::Lines,
        Section::Data => State::Data,
        Section::SourceLines(name) => State::SourceLines(source_index(map, name)),
        Section::SourceData(name) => State::SourceData(source_index(map, name)),
    }
}

fn data_line(map: &mut MapFile, state: State, line: usize, text: &str) -> Result<(), MapError> {
    match state {
        State::Header => Err(MapError::UnexpectedLine {
            line,
            text: excerpt(text),
        }),
        State::Lines => {
            map.lines.push(parse_map_line(line, text, "LINES")?);
            Ok(())
        }
        State::Data => {
            map.points.push(parse_point(line, text, "DATA")?);
            Ok(())
        }
        State::SourceLines(i) => {
            let parsed = parse_map_line(line, text, "source LINES")?;
            if let Some(source) = map.sources.get_mut(i) {
                source.lines.push(parsed);
            }
            Ok(())
        }
        State::SourceData(i) => {
            let parsed = parse_point(line, text, "source DATA")?;
            if let Some(source) = map.sources.get_mut(i) {
                source.points.push(parsed);
            }
            Ok(())
        }
    }
}

fn parse_map_line(line: usize, text: &str, section: &str) -> Result<MapLine, MapError> {
    let [x1, y1, x2, y2] = coordinates::<4>(line, text, section)?;
    Ok(MapLine {
        a: Point2::new(x1, y1),
        b: Point2::new(x2, y2),
    })
}

fn parse_point(line: usize, text: &str, section: &str) -> Result<Point2<f64>, MapError> {
    let [x, y] = coordinates::<2>(line, text, section)?;
    Ok(Point2::new(x, y))
}

/// [`numbers`] that are positions: each within the world extent p3d handles.
fn coordinates<const N: usize>(
    line: usize,
    text: &str,
    section: &str,
) -> Result<[f64; N], MapError> {
    let out = numbers::<N>(line, text, section)?;
    for v in out {
        in_extent(line, v)?;
    }
    Ok(out)
}

/// A position must lie within ±[`MAX_WORLD_COORD_MM`]: geometry and scoring cost then has a
/// bound, whatever a file says.
fn in_extent(line: usize, value: f64) -> Result<f64, MapError> {
    if value.abs() <= MAX_WORLD_COORD_MM {
        Ok(value)
    } else {
        Err(MapError::OutOfRange {
            line,
            value,
            limit: MAX_WORLD_COORD_MM,
        })
    }
}

/// Exactly `N` whitespace-separated numbers, without allocating (DATA sections can be 100k lines).
fn numbers<const N: usize>(line: usize, text: &str, section: &str) -> Result<[f64; N], MapError> {
    let found = text.split_whitespace().count();
    if found != N {
        return Err(MapError::WrongTokenCount {
            line,
            section: section.to_owned(),
            expected: N,
            found,
        });
    }
    let mut out = [0.0; N];
    for (slot, token) in out.iter_mut().zip(text.split_whitespace()) {
        *slot = number(line, token)?;
    }
    Ok(out)
}

/// A decimal number (`12`, `-3.5`, `1e3`); `inf`, `nan` and overflowing values are rejected because
/// geometry built on them would be meaningless.
fn number(line: usize, token: &str) -> Result<f64, MapError> {
    let bad = || MapError::NotANumber {
        line,
        token: excerpt(token),
    };
    let (_, digits) = all_consuming(recognize_float::<&str, nom::error::Error<&str>>)
        .parse(token)
        .map_err(|_| bad())?;
    digits
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(bad)
}

/// Keywords whose values are derived from the data: checked, then dropped (see the module docs).
#[derive(Debug, Default)]
struct Declared {
    num_points: Option<u64>,
    num_lines: Option<u64>,
}

impl Declared {
    fn compare(&self, map: &MapFile) {
        let pairs = [
            ("NumPoints", self.num_points, map.points.len()),
            ("NumLines", self.num_lines, map.lines.len()),
        ];
        for (keyword, declared, actual) in pairs {
            if let Some(declared) = declared.filter(|&d| usize::try_from(d).ok() != Some(actual)) {
                debug!(
                    keyword,
                    declared, actual, "map count does not match its data"
                );
            }
        }
    }
}

fn keyword_line(
    map: &mut MapFile,
    declared: &mut Declared,
    line: usize,
    keyword: &str,
    value: &str,
) -> Result<(), MapError> {
    let bad = |reason: String| MapError::BadKeyword {
        line,
        keyword: keyword.to_owned(),
        reason,
    };
    let fixed = |n: usize| -> Result<Vec<f64>, MapError> {
        let tokens: Vec<&str> = value.split_whitespace().collect();
        if tokens.len() != n {
            return Err(bad(format!(
                "expected {n} numbers, found {} values",
                tokens.len()
            )));
        }
        tokens
            .into_iter()
            .map(|t| number(line, t).map_err(|_| bad(format!("{:?} is not a number", excerpt(t)))))
            .collect()
    };
    let count = || -> Result<u64, MapError> {
        value
            .parse::<u64>()
            .map_err(|_| bad(format!("{:?} is not a count", excerpt(value))))
    };
    match keyword {
        "MinPos" | "MaxPos" | "LineMinPos" | "LineMaxPos" => {
            fixed(2)?;
        }
        "NumPoints" => declared.num_points = Some(count()?),
        "NumLines" => declared.num_lines = Some(count()?),
        "PointsAreSorted" | "LinesAreSorted" => {}
        "Resolution" => {
            let resolution = fixed(1)?.first().copied().unwrap_or(0.0);
            if resolution < 0.0 {
                return Err(bad("must not be negative".to_owned()));
            }
            map.resolution_mm = Some(resolution);
        }
        "OriginLatLongAlt" => {
            if let [lat_deg, lon_deg, alt_m] = fixed(3)?[..] {
                map.origin = Some(LatLongAlt {
                    lat_deg,
                    lon_deg,
                    alt_m,
                });
            }
        }
        "Cairn" => map.cairns.push(parse_cairn(line, value)?),
        _ => map.extra.push(MetaEntry {
            keyword: keyword.to_owned(),
            value: value.to_owned(),
        }),
    }
    Ok(())
}

/// `<Type> <X> <Y> <Theta> "<InternalName>" <IconName> "<Label>" [type data]`.
fn parse_cairn(line: usize, value: &str) -> Result<Cairn, MapError> {
    let bad = |reason: String| MapError::BadCairn { line, reason };
    let tokens = tokens(value).ok_or_else(|| bad("unterminated quoted string".to_owned()))?;
    let [kind, x, y, theta, internal_name, icon, label, data @ ..] = tokens.as_slice() else {
        return Err(bad(format!(
            "expected at least 7 fields (type x y theta \"name\" icon \"label\"), found {}",
            tokens.len()
        )));
    };
    let coordinate = |what: &str, token: &str| {
        number(line, token).map_err(|_| bad(format!("{what} {:?} is not a number", excerpt(token))))
    };
    let quoted = |what: &str, token: &str| {
        unquote(token).ok_or_else(|| {
            bad(format!(
                "{what} {:?} is not a quoted string",
                excerpt(token)
            ))
        })
    };
    Ok(Cairn {
        kind: (*kind).to_owned(),
        x_mm: in_extent(line, coordinate("X", x)?)?,
        y_mm: in_extent(line, coordinate("Y", y)?)?,
        theta_deg: coordinate("Theta", theta)?,
        internal_name: quoted("InternalName", internal_name)?,
        icon: (*icon).to_owned(),
        label: quoted("Label", label)?,
        data: data.iter().map(|t| (*t).to_owned()).collect(),
    })
}

/// Splits on whitespace, except inside double quotes (`"Label=Normal Goal"` is one token, and so is
/// `Label="Normal Goal"`). `None` if a quote is left open.
fn tokens(value: &str) -> Option<Vec<&str>> {
    let mut out = Vec::new();
    let mut rest = value.trim_start();
    while !rest.is_empty() {
        let (after, tok) = token(rest).ok()?;
        out.push(tok);
        rest = after.trim_start();
    }
    Some(out)
}

/// One token: a run of quoted strings and bare characters with no whitespace outside the quotes.
fn token(input: &str) -> IResult<&str, &str> {
    let quoted = recognize(delimited(char('"'), take_till(|c| c == '"'), char('"')));
    let bare = take_till1(|c: char| c.is_whitespace() || c == '"');
    recognize(many1(alt((quoted, bare)))).parse(input)
}

/// The inside of `"..."`; a bare word without quotes is accepted as is.
fn unquote(token: &str) -> Option<String> {
    match token.strip_prefix('"').and_then(|t| t.strip_suffix('"')) {
        Some(inner) if !inner.contains('"') => Some(inner.to_owned()),
        Some(_) => None,
        None if !token.contains('"') => Some(token.to_owned()),
        None => None,
    }
}

fn excerpt(text: &str) -> String {
    text.chars().take(EXCERPT_CHARS).collect()
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn classifies_lines() {
        assert_eq!(classify("   "), Line::Blank);
        assert_eq!(
            classify("Cairn: RobotHome 0 0 0"),
            Line::Keyword {
                keyword: "Cairn",
                value: "RobotHome 0 0 0"
            }
        );
        assert_eq!(
            classify("NumLines:8"),
            Line::Keyword {
                keyword: "NumLines",
                value: "8"
            }
        );
        assert_eq!(classify("LINES\r"), Line::Section(Section::Lines));
        assert_eq!(
            classify("sonar_DATA"),
            Line::Section(Section::SourceData("sonar"))
        );
        assert_eq!(classify("_DATA"), Line::Other("_DATA"));
        assert_eq!(classify("1:2"), Line::Other("1:2"));
        assert_eq!(classify(" 12 -3 "), Line::Other("12 -3"));
    }

    #[test]
    fn tokenizes_quotes() {
        assert_eq!(
            tokens(r#"Goal 1 2 3 "" ICON "Normal Goal" "Label=A B" Label="C D""#),
            Some(vec![
                "Goal",
                "1",
                "2",
                "3",
                r#""""#,
                "ICON",
                r#""Normal Goal""#,
                r#""Label=A B""#,
                r#"Label="C D""#
            ])
        );
        assert_eq!(tokens(r#"a "b c"#), None);
        assert_eq!(tokens("  "), Some(vec![]));
    }

    #[test]
    fn numbers_reject_non_finite() {
        assert_eq!(number(1, "-12.5").ok(), Some(-12.5));
        assert_eq!(number(1, "1e3").ok(), Some(1000.0));
        for bad in ["inf", "NaN", "1e999", "12a", "--1", "", "0x10"] {
            assert!(number(1, bad).is_err(), "{bad}");
        }
    }
}
