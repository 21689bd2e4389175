//! The JSON-lines capture format shared by recordings and the real-session fixtures.
//!
//! One JSON object per line:
//! * data: `{"t": <s>, "dir": "c2s"|"s2c", "conn": <n>, "hex": "<bytes as read>"}`
//! * event: `{"t": <s>, "ev": "accept"|"connected"|"s2c_eof"|"c2s_eof"|"closed", "conn": <n>, …}`
//!
//! Chunk boundaries are whatever one read returned; [`Capture::stream`] reassembles a
//! direction into one byte stream before framing. A malformed line is reported with its
//! number and skipped, never fatal, so a recording cut off by a crash still replays.

use serde::{Deserialize, Serialize};

use crate::frame::{DecoderStats, FrameDecoder, FrameRef};

/// Which way bytes went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Direction {
    /// Client to server (commands).
    #[serde(rename = "c2s")]
    C2s,
    /// Server to client (robot packets).
    #[serde(rename = "s2c")]
    S2c,
}

impl Direction {
    /// "c2s" or "s2c".
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::C2s => "c2s",
            Self::S2c => "s2c",
        }
    }
}

/// A chunk of bytes as one read returned it.
#[derive(Debug, Clone, PartialEq)]
pub struct DataRecord {
    /// Seconds since the recorder started.
    pub t: f64,
    /// Direction.
    pub dir: Direction,
    /// Connection number.
    pub conn: u32,
    /// The bytes.
    pub bytes: Vec<u8>,
    /// 1-based line in the file.
    pub line: usize,
}

/// A connection event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRecord {
    /// Seconds since the recorder started.
    pub t: f64,
    /// Event name.
    pub ev: String,
    /// Connection number.
    pub conn: u32,
    /// 1-based line in the file.
    pub line: usize,
}

/// One line of a capture.
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// Bytes.
    Data(DataRecord),
    /// An event.
    Event(EventRecord),
}

/// A line that could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct BadLine {
    /// 1-based line number.
    pub line: usize,
    /// What was wrong.
    pub reason: String,
}

#[derive(Deserialize)]
struct RawLine {
    t: Option<f64>,
    dir: Option<Direction>,
    conn: Option<u32>,
    hex: Option<String>,
    ev: Option<String>,
}

/// A parsed capture.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Capture {
    /// Records in file order.
    pub records: Vec<Record>,
    /// Lines that were skipped, with the reason.
    pub bad_lines: Vec<BadLine>,
}

impl Capture {
    /// Parses JSON-lines text. Never fails: bad lines are collected in `bad_lines`.
    pub fn parse_jsonl(text: &str) -> Capture {
        // A byte-order mark (Windows editors) is not part of line 1.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut cap = Capture::default();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            if raw.trim().is_empty() {
                continue;
            }
            match parse_line(raw, line) {
                Ok(r) => cap.records.push(r),
                Err(reason) => cap.bad_lines.push(BadLine { line, reason }),
            }
        }
        cap
    }

    /// A one-direction raw byte stream (`.bin`), as one record at t = 0.
    pub fn from_raw(dir: Direction, bytes: &[u8]) -> Capture {
        Capture {
            records: vec![Record::Data(DataRecord {
                t: 0.0,
                dir,
                conn: 1,
                bytes: bytes.to_vec(),
                line: 0,
            })],
            bad_lines: Vec::new(),
        }
    }

    /// All bytes of one direction (of one connection, or of all when `conn` is `None`),
    /// concatenated in file order.
    pub fn stream(&self, dir: Direction, conn: Option<u32>) -> Vec<u8> {
        self.data(dir, conn)
            .flat_map(|d| d.bytes.iter().copied())
            .collect()
    }

    /// The data records of one direction.
    pub fn data(&self, dir: Direction, conn: Option<u32>) -> impl Iterator<Item = &DataRecord> {
        self.records.iter().filter_map(move |r| match r {
            Record::Data(d) if d.dir == dir && conn.is_none_or(|c| c == d.conn) => Some(d),
            _ => None,
        })
    }

    /// Connection numbers that appear, in order of first appearance.
    pub fn connections(&self) -> Vec<u32> {
        let mut v = Vec::new();
        for r in &self.records {
            let c = match r {
                Record::Data(d) => d.conn,
                Record::Event(e) => e.conn,
            };
            if !v.contains(&c) {
                v.push(c);
            }
        }
        v
    }
}

fn parse_line(raw: &str, line: usize) -> Result<Record, String> {
    let r: RawLine = serde_json::from_str(raw).map_err(|e| format!("not a capture record: {e}"))?;
    let t = r.t.ok_or("missing \"t\"")?;
    if !t.is_finite() {
        return Err("\"t\" is not a finite number".into());
    }
    let conn = r.conn.unwrap_or(1);
    match (r.dir, r.hex, r.ev) {
        (Some(dir), Some(h), None) => {
            let bytes = hex::decode(h.trim()).map_err(|e| format!("bad \"hex\": {e}"))?;
            Ok(Record::Data(DataRecord {
                t,
                dir,
                conn,
                bytes,
                line,
            }))
        }
        (None, None, Some(ev)) => Ok(Record::Event(EventRecord { t, ev, conn, line })),
        (Some(_), None, _) => Err("data record without \"hex\"".into()),
        _ => Err("neither a data record (dir + hex) nor an event (ev)".into()),
    }
}

/// A time on a recording's clock: seconds since its start, to the microsecond, as a
/// recording writes it. Everything that timestamps the link (the recorder, the client's
/// decoded stream) goes through here, so a time read back from a file equals the time a
/// live consumer was given, bit for bit: `{t:.6}` prints this value's microseconds
/// exactly, and parsing them back divides the same two integers.
pub fn seconds(since_start: std::time::Duration) -> f64 {
    let micros = u64::try_from(since_start.as_micros()).unwrap_or(u64::MAX);
    micros as f64 / 1e6
}

/// Every frame in `records` (one direction's, in order), with the record that completed
/// it: one decoder per connection, each ended with [`FrameDecoder::finish`] (the bytes of
/// one connection never complete a frame of the next). Returns the summed counters.
pub fn for_each_frame<'a>(
    records: impl IntoIterator<Item = &'a DataRecord>,
    mut f: impl FnMut(&'a DataRecord, FrameRef<'_>),
) -> DecoderStats {
    let mut d = FrameDecoder::new();
    let mut total = DecoderStats::default();
    let mut last: Option<&'a DataRecord> = None;
    for rec in records {
        if last.is_some_and(|l| l.conn != rec.conn) {
            end_connection(&mut d, last, &mut total, &mut f);
        }
        d.push(&rec.bytes);
        while let Some(frame) = d.next_frame() {
            f(rec, frame);
        }
        last = Some(rec);
    }
    end_connection(&mut d, last, &mut total, &mut f);
    total
}

fn end_connection<'a>(
    d: &mut FrameDecoder,
    last: Option<&'a DataRecord>,
    total: &mut DecoderStats,
    f: &mut impl FnMut(&'a DataRecord, FrameRef<'_>),
) {
    if let Some(rec) = last {
        d.finish(|frame| f(rec, frame));
    }
    total.add(&d.stats());
    *d = FrameDecoder::new();
}

/// One data line for a recording (no trailing newline).
pub fn data_line(t: f64, dir: Direction, conn: u32, bytes: &[u8]) -> String {
    format!(
        "{{\"t\": {t:.6}, \"dir\": \"{}\", \"conn\": {conn}, \"hex\": \"{}\"}}",
        dir.as_str(),
        hex::encode(bytes)
    )
}

/// One event line for a recording (no trailing newline).
pub fn event_line(t: f64, ev: &str, conn: u32) -> String {
    let ev = serde_json::to_string(ev).unwrap_or_else(|_| "\"?\"".into());
    format!("{{\"t\": {t:.6}, \"ev\": {ev}, \"conn\": {conn}}}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_bad_lines() {
        let text = [
            event_line(0.1, "accept", 1),
            data_line(0.2, Direction::C2s, 1, &[0xFA, 0xFB, 3, 0, 0, 0]),
            "{\"t\": 0.3, \"dir\": \"s2c\", \"conn\": 1, \"hex\": \"zz\"}".to_string(),
            "not json".to_string(),
            data_line(0.4, Direction::S2c, 1, &[1, 2]),
            "{\"t\": 0.5, \"dir\": \"s2c\", \"conn\": 1, \"hex\": \"0304\"}".to_string(),
            "{\"t\": 0.6, \"dir\": \"s2c\"".to_string(), // cut off by a crash
        ]
        .join("\n");
        let cap = Capture::parse_jsonl(&text);
        assert_eq!(cap.records.len(), 4);
        assert_eq!(cap.stream(Direction::S2c, None), vec![1, 2, 3, 4]);
        assert_eq!(cap.stream(Direction::C2s, Some(1)).len(), 6);
        let lines: Vec<usize> = cap.bad_lines.iter().map(|b| b.line).collect();
        assert_eq!(lines, vec![3, 4, 7]);
        assert!(cap.bad_lines[0]
            .to_string()
            .starts_with("line 3: bad \"hex\""));
    }
}
