//! MobileSim's in-band laser packets, protocol.md §4.9.
//!
//! 0x60 (normal): i16 x mm, i16 y mm, i16 θ deg (odometric pose); u16 total readings in the
//! scan; u16 index of the first reading here; u8 n (≤ 32); n × u16 range mm.
//!
//! 0x61 (extended): u16 total; u16 first index; u8 n; n × (u16 range mm, u8 reflectance,
//! u8 0, u8 0); u8 laser index; u8 flags (bit0: robot moved by SIM_SET_POSE).
//!
//! A scan (181 readings by default) is split over several packets right after each SIP.

use crate::error::ParseError;
use crate::wire::{FrameWriter, Reader};

/// Normal laser packet ID.
pub const LASER_ID: u8 = 0x60;
/// Extended laser packet ID.
pub const LASER_EXT_ID: u8 = 0x61;
/// Readings per packet MobileSim sends.
pub const READINGS_PER_PACKET: usize = 32;

/// A 0x60 packet: part of a scan with the robot's odometric pose.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct LaserPacket {
    /// Odometric x, mm.
    pub x_mm: i16,
    /// Odometric y, mm.
    pub y_mm: i16,
    /// Odometric heading, degrees.
    pub th_deg: i16,
    /// Readings in the whole scan.
    pub total: u16,
    /// Index of `ranges[0]` in the scan.
    pub first: u16,
    /// Ranges, mm.
    pub ranges_mm: Vec<u16>,
}

impl LaserPacket {
    /// Parses the payload; the count is trusted only as far as the payload goes.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(LASER_ID, "LASER", payload);
        let x_mm = r.i16("x")?;
        let y_mm = r.i16("y")?;
        let th_deg = r.i16("th")?;
        let total = r.u16("total")?;
        let first = r.u16("first")?;
        let n = usize::from(r.u8("count")?).min(r.remaining() / 2);
        let ranges_mm = (0..n).map(|_| r.u16("range")).collect::<Result<_, _>>()?;
        Ok(Self {
            x_mm,
            y_mm,
            th_deg,
            total,
            first,
            ranges_mm,
        })
    }

    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, LASER_ID);
        let ranges = self
            .ranges_mm
            .get(..self.ranges_mm.len().min(255))
            .unwrap_or_default();
        w.i16(self.x_mm)
            .i16(self.y_mm)
            .i16(self.th_deg)
            .u16(self.total)
            .u16(self.first)
            .u8(ranges.len() as u8);
        for v in ranges {
            w.u16(*v);
        }
        w.finish()
    }
}

/// One reading of an extended laser packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct LaserReading {
    /// Range, mm.
    pub range_mm: u16,
    /// Reflectance.
    pub reflectance: u8,
}

/// A 0x61 packet.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct LaserExtPacket {
    /// Readings in the whole scan.
    pub total: u16,
    /// Index of `readings[0]` in the scan.
    pub first: u16,
    /// The readings.
    pub readings: Vec<LaserReading>,
    /// Which laser.
    pub laser_index: u8,
    /// bit0: the robot was moved by SIM_SET_POSE since the last packet.
    pub flags: u8,
}

impl LaserExtPacket {
    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(LASER_EXT_ID, "LASER_EXT", payload);
        let total = r.u16("total")?;
        let first = r.u16("first")?;
        let declared = usize::from(r.u8("count")?);
        // Keep room for the two trailing bytes when clamping a lying count.
        let n = declared.min(r.remaining().saturating_sub(2) / 5);
        let mut readings = Vec::with_capacity(n);
        for _ in 0..n {
            let range_mm = r.u16("range")?;
            let reflectance = r.u8("reflectance")?;
            r.bytes("reserved", 2)?;
            readings.push(LaserReading {
                range_mm,
                reflectance,
            });
        }
        Ok(Self {
            total,
            first,
            readings,
            laser_index: r.u8("laser index")?,
            flags: r.u8("flags")?,
        })
    }

    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, LASER_EXT_ID);
        let rs = self
            .readings
            .get(..self.readings.len().min(255))
            .unwrap_or_default();
        w.u16(self.total).u16(self.first).u8(rs.len() as u8);
        for rd in rs {
            w.u16(rd.range_mm).u8(rd.reflectance).u8(0).u8(0);
        }
        w.u8(self.laser_index).u8(self.flags);
        w.finish()
    }
}
