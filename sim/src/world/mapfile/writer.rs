//! Writes a [`MapFile`] in ARIA's `.map` format (protocol.md §7.1).
//!
//! Derived header lines (`MinPos`, `NumPoints`, `LineMinPos`, `NumLines`) are computed from the data
//! so they are always right, and only written for data that is there: ARIA refuses `NumPoints: 0`
//! and `NumLines: 0`, so a map without points carries no point keywords (`Resolution` included,
//! which only sizes the points) and a map without lines no line keywords. Numbers use Rust's shortest exact decimal form, which is a plain integer
//! for integral millimetres (what ARIA tools expect) and never an exponent, so the grammar reads back
//! exactly the same `f64`.

use std::fmt::Write;

use nalgebra::Point2;

use super::{Cairn, MapFile, MapFormat, MapLine};

/// Keywords the typed fields own; an `extra` entry using one is skipped, so the output always parses.
const RESERVED: [&str; 11] = [
    "MinPos",
    "MaxPos",
    "NumPoints",
    "LineMinPos",
    "LineMaxPos",
    "NumLines",
    "PointsAreSorted",
    "LinesAreSorted",
    "Resolution",
    "OriginLatLongAlt",
    "Cairn",
];

/// A number as the grammar reads it back; non-finite values (which no parsed map holds) become 0.
struct N(f64);

impl std::fmt::Display for N {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.0.is_finite() {
            write!(f, "{}", self.0)
        } else {
            f.write_str("0")
        }
    }
}

pub(super) fn write(map: &MapFile) -> String {
    let mut out = String::new();
    match &map.format {
        MapFormat::Plain => out.push_str("2D-Map\n"),
        MapFormat::Extended(suffix) => {
            let _ = writeln!(out, "2D-Map-Ex{}", bare(suffix, ""));
        }
    }
    if let Some((lo, hi)) = map.points_bounds() {
        let _ = writeln!(out, "MinPos: {} {}", N(lo.x), N(lo.y));
        let _ = writeln!(out, "MaxPos: {} {}", N(hi.x), N(hi.y));
    }
    // ARIA's loader refuses a count of 0 ("bad argument, should be one integer"), and its
    // tools write no point keywords without points and no line keywords without lines.
    if !map.points.is_empty() {
        let _ = writeln!(out, "NumPoints: {}", map.points.len());
        if let Some(resolution) = map.resolution_mm {
            let _ = writeln!(out, "Resolution: {}", N(resolution.max(0.0)));
        }
    }
    if let Some((lo, hi)) = map.lines_bounds() {
        let _ = writeln!(out, "LineMinPos: {} {}", N(lo.x), N(lo.y));
        let _ = writeln!(out, "LineMaxPos: {} {}", N(hi.x), N(hi.y));
        let _ = writeln!(out, "NumLines: {}", map.lines.len());
    }
    if let Some(o) = map.origin {
        let _ = writeln!(
            out,
            "OriginLatLongAlt: {} {} {}",
            N(o.lat_deg),
            N(o.lon_deg),
            N(o.alt_m)
        );
    }
    for entry in &map.extra {
        let keyword = keyword(&entry.keyword);
        if RESERVED.contains(&keyword.as_str()) {
            continue;
        }
        let value = one_line(&entry.value);
        let value = value.trim();
        if value.is_empty() {
            let _ = writeln!(out, "{keyword}:");
        } else {
            let _ = writeln!(out, "{keyword}: {value}");
        }
    }
    for cairn in &map.cairns {
        write_cairn(&mut out, cairn);
    }
    for source in &map.sources {
        let name = bare(&source.name.replace(':', "_"), "source");
        let _ = writeln!(out, "{name}_LINES");
        write_lines(&mut out, &source.lines);
        let _ = writeln!(out, "{name}_DATA");
        write_points(&mut out, &source.points);
    }
    out.push_str("LINES\n");
    write_lines(&mut out, &map.lines);
    out.push_str("DATA\n");
    write_points(&mut out, &map.points);
    out
}

fn write_cairn(out: &mut String, c: &Cairn) {
    let _ = write!(
        out,
        "Cairn: {} {} {} {} \"{}\" {} \"{}\"",
        bare(&c.kind, "Unknown"),
        N(c.x_mm),
        N(c.y_mm),
        N(c.theta_deg),
        quotable(&c.internal_name),
        bare(&c.icon, "ICON"),
        quotable(&c.label),
    );
    for token in &c.data {
        let token = one_line(token);
        let mut token = token.trim().to_owned();
        if token.matches('"').count() % 2 == 1 {
            token.retain(|c| c != '"');
        }
        if token.is_empty() {
            continue;
        }
        if token.contains(char::is_whitespace) && !token.contains('"') {
            let _ = write!(out, " \"{token}\"");
        } else {
            let _ = write!(out, " {token}");
        }
    }
    out.push('\n');
}

fn write_lines(out: &mut String, lines: &[MapLine]) {
    for l in lines {
        let _ = writeln!(out, "{} {} {} {}", N(l.a.x), N(l.a.y), N(l.b.x), N(l.b.y));
    }
}

fn write_points(out: &mut String, points: &[Point2<f64>]) {
    for p in points {
        let _ = writeln!(out, "{} {}", N(p.x), N(p.y));
    }
}

/// A keyword the grammar recognises: starts with a letter, no whitespace, quotes or colons.
fn keyword(text: &str) -> String {
    let cleaned = bare(&text.replace(':', "_"), "Unknown");
    if cleaned.starts_with(|c: char| c.is_ascii_alphabetic()) {
        cleaned
    } else {
        format!("X{cleaned}")
    }
}

/// A single bare token: no whitespace, no quotes; `fallback` if nothing is left.
fn bare(text: &str, fallback: &str) -> String {
    let cleaned: String = text
        .chars()
        .filter(|&c| c != '"')
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    if cleaned.is_empty() {
        fallback.to_owned()
    } else {
        cleaned
    }
}

/// Content that can sit between double quotes on one line.
fn quotable(text: &str) -> String {
    one_line(text).replace('"', "'")
}

fn one_line(text: &str) -> String {
    text.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}
