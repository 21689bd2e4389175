//! Decoding recorded sessions: summaries and per-packet dumps of capture files.
//!
//! A capture (the shared JSON-lines format, or a raw one-direction `.bin`) is reassembled
//! per connection and direction, framed, and every frame parsed with the same code the live
//! client uses. The pose is integrated exactly as ARIA would, with the parameters for the
//! subclass the robot announced in its SYNC2 reply.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

use std::collections::BTreeMap;

use p3d_protocol::capture::{BadLine, Capture, DataRecord, Direction};
use p3d_protocol::odometry::{Odometry, PoseMm};
use p3d_protocol::packet::{RobotId, ServerPacket};
use p3d_protocol::params::RobotParams;
use p3d_protocol::{Command, DecoderStats, FrameRef};
use serde::Serialize;

/// Counters of one direction.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DirectionSummary {
    /// Frames that verified.
    pub frames: u64,
    /// Candidate frames with a wrong checksum.
    pub bad_checksum: u64,
    /// Bytes skipped while hunting for frames.
    pub bytes_skipped: u64,
    /// Frames per packet type / command number, keyed `0x` + two hex digits.
    pub counts: BTreeMap<String, u64>,
    /// Frames whose payload did not parse as their type (server packets only).
    pub parse_errors: u64,
    /// Bytes in the direction.
    pub bytes: u64,
}

impl DirectionSummary {
    fn add_stats(&mut self, s: DecoderStats) {
        self.frames += s.frames;
        self.bad_checksum += s.bad_checksum;
        self.bytes_skipped += s.bytes_skipped;
    }
}

/// What a capture contains. The serialised form is the `--summary-json` output; scripts
/// depend on the keys `c2s`, `s2c`, `robot`, `sips`, `final_pose`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ReplaySummary {
    /// Client to server.
    pub c2s: DirectionSummary,
    /// Server to client.
    pub s2c: DirectionSummary,
    /// The robot's SYNC2 identification, if it was captured.
    pub robot: Option<RobotId>,
    /// Standard SIPs (0x32/0x33).
    pub sips: u64,
    /// The pose ARIA would have reported after the last SIP.
    pub final_pose: Option<FinalPose>,
    /// Connections in the capture.
    pub connections: usize,
    /// Seconds from the first to the last record.
    pub duration_s: f64,
    /// Lines of the file that were skipped.
    pub bad_lines: Vec<BadLineSummary>,
}

/// A pose in the summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FinalPose {
    /// mm
    pub x_mm: f64,
    /// mm
    pub y_mm: f64,
    /// degrees
    pub th_deg: f64,
}

impl From<PoseMm> for FinalPose {
    fn from(p: PoseMm) -> Self {
        Self {
            x_mm: p.x_mm,
            y_mm: p.y_mm,
            th_deg: p.th_deg,
        }
    }
}

/// A skipped line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BadLineSummary {
    /// 1-based line number.
    pub line: usize,
    /// Why.
    pub reason: String,
}

impl From<&BadLine> for BadLineSummary {
    fn from(b: &BadLine) -> Self {
        Self {
            line: b.line,
            reason: b.reason.clone(),
        }
    }
}

/// One decoded packet, as `--packets-json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct PacketLine {
    /// Time of the chunk that completed the frame, s.
    pub t: f64,
    /// "c2s" or "s2c".
    pub dir: &'static str,
    /// Connection.
    pub conn: u32,
    /// `0x` + two hex digits.
    pub id: String,
    /// Packet type or command name.
    pub name: &'static str,
    /// The decoded packet, or absent when it did not parse.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub packet: Option<serde_json::Value>,
    /// The parse error, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A frame with where it came from.
struct Decoded<'a> {
    rec: &'a DataRecord,
    frame: FrameRef<'a>,
}

/// Feeds one connection's chunks of one direction through a decoder, calling `f` per frame
/// (see [`p3d_protocol::capture::for_each_frame`]).
fn decode_direction<'a>(
    records: impl Iterator<Item = &'a DataRecord>,
    mut f: impl FnMut(Decoded<'_>),
) -> DecoderStats {
    p3d_protocol::capture::for_each_frame(records, |rec, frame| f(Decoded { rec, frame }))
}

fn key(id: u8) -> String {
    format!("0x{id:02x}")
}

/// Summarises a capture.
pub fn summarize(cap: &Capture) -> ReplaySummary {
    let mut s = ReplaySummary {
        connections: cap.connections().len(),
        bad_lines: cap.bad_lines.iter().map(Into::into).collect(),
        ..ReplaySummary::default()
    };
    let times: Vec<f64> = cap
        .records
        .iter()
        .map(|r| match r {
            p3d_protocol::capture::Record::Data(d) => d.t,
            p3d_protocol::capture::Record::Event(e) => e.t,
        })
        .collect();
    if let (Some(first), Some(last)) = (times.first(), times.last()) {
        s.duration_s = (last - first).max(0.0);
    }
    for conn in cap.connections() {
        let stats = decode_direction(cap.data(Direction::C2s, Some(conn)), |d| {
            *s.c2s.counts.entry(key(d.frame.id)).or_default() += 1;
        });
        s.c2s.add_stats(stats);
        let mut odo: Option<Odometry> = None;
        let mut robot = None;
        let mut sips = 0;
        let stats = decode_direction(cap.data(Direction::S2c, Some(conn)), |d| {
            *s.s2c.counts.entry(key(d.frame.id)).or_default() += 1;
            match ServerPacket::parse(d.frame) {
                Ok(ServerPacket::RobotId(id)) => {
                    let params = RobotParams::for_subclass(&id.subclass);
                    odo = Some(Odometry::new(params.conversions()));
                    robot = Some(id);
                }
                Ok(ServerPacket::Sip(sip)) => {
                    sips += 1;
                    // Without a SYNC2 reply in the capture (a raw stream, say), assume a
                    // p3dx, as ARIA's fallback would.
                    odo.get_or_insert_with(|| Odometry::new(RobotParams::p3dx().conversions()))
                        .on_sip(sip.x_raw, sip.y_raw, sip.th_raw);
                }
                Ok(_) => {}
                Err(_) => s.s2c.parse_errors += 1,
            }
        });
        s.s2c.add_stats(stats);
        s.sips += sips;
        if robot.is_some() {
            s.robot = robot;
        }
        if let Some(o) = odo.filter(|o| o.started()) {
            s.final_pose = Some(o.pose().into());
        }
    }
    for (dir, sum) in [(Direction::C2s, &mut s.c2s), (Direction::S2c, &mut s.s2c)] {
        sum.bytes = cap.data(dir, None).map(|d| d.bytes.len() as u64).sum();
    }
    s
}

/// Every decoded packet of a capture, in file order per connection and direction.
pub fn packets(cap: &Capture) -> Vec<PacketLine> {
    let mut out = Vec::new();
    for conn in cap.connections() {
        for dir in [Direction::C2s, Direction::S2c] {
            decode_direction(cap.data(dir, Some(conn)), |d| {
                let (name, packet, error) = match dir {
                    Direction::C2s => {
                        let c = Command::parse(d.frame);
                        (c.name(), serde_json::to_value(&c).ok(), None)
                    }
                    Direction::S2c => match ServerPacket::parse(d.frame) {
                        Ok(p) => (p.name(), serde_json::to_value(&p).ok(), None),
                        Err(e) => (
                            p3d_protocol::packet::packet_name(d.frame.id),
                            None,
                            Some(e.to_string()),
                        ),
                    },
                };
                out.push(PacketLine {
                    t: d.rec.t,
                    dir: dir.as_str(),
                    conn,
                    id: key(d.frame.id),
                    name,
                    packet,
                    error,
                });
            });
        }
    }
    // Interleave directions by time, as they happened.
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

impl std::fmt::Display for ReplaySummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.robot {
            Some(r) => writeln!(
                f,
                "robot: {} (class {}, subclass {})",
                r.name, r.class, r.subclass
            )?,
            None => writeln!(f, "robot: no SYNC2 reply in the capture")?,
        }
        writeln!(
            f,
            "{} connection(s), {:.1} s recorded",
            self.connections, self.duration_s
        )?;
        for (name, d) in [("client->robot", &self.c2s), ("robot->client", &self.s2c)] {
            writeln!(
                f,
                "{name}: {} bytes, {} frames, {} bad checksums, {} bytes skipped{}",
                d.bytes,
                d.frames,
                d.bad_checksum,
                d.bytes_skipped,
                if d.parse_errors > 0 {
                    format!(", {} unparsable payloads", d.parse_errors)
                } else {
                    String::new()
                }
            )?;
            let counts: Vec<String> = d
                .counts
                .iter()
                .map(|(k, v)| {
                    let id = u8::from_str_radix(k.trim_start_matches("0x"), 16).unwrap_or(0);
                    let n = if name.starts_with("client") {
                        p3d_protocol::command::command_name(id).unwrap_or("?")
                    } else {
                        p3d_protocol::packet::packet_name(id)
                    };
                    format!("{n}({k}) {v}")
                })
                .collect();
            if !counts.is_empty() {
                writeln!(f, "  {}", counts.join(", "))?;
            }
        }
        writeln!(f, "SIPs: {}", self.sips)?;
        match self.final_pose {
            Some(p) => writeln!(
                f,
                "final pose (as ARIA computes it): x {:.1} mm, y {:.1} mm, th {:.2} deg",
                p.x_mm, p.y_mm, p.th_deg
            )?,
            None => writeln!(f, "final pose: no SIP")?,
        }
        for b in &self.bad_lines {
            writeln!(f, "skipped line {}: {}", b.line, b.reason)?;
        }
        Ok(())
    }
}
