//! MobileSim status packets, protocol.md §4.8: SIMSTAT (0x62), SIMINFO (0x63) and
//! SIM_MAP_CHANGED (0x66).
//!
//! SIMSTAT as MobileSim 0.9.8 actually builds it (56 payload bytes; ARIA's own readers
//! disagree and are not followed):
//!
//! | off | size | field | unit |
//! |---|---|---|---|
//! | 0 | 1+ | legacy string (empty) | |
//! | 1 | 1+ | legacy string (empty) | |
//! | 2 | 4 | flags u32 | bit1 georeference, bit2 odometry error present |
//! | 6 | 2 | SimInterval u16 | simulated ms per update |
//! | 8 | 2 | RealInterval u16 | desired real ms per update |
//! | 10 | 2 | LastInterval u16 | measured real ms |
//! | 12 | 4×4 | true x, y, z, θ i32 | mm, mm, mm, degrees |
//! | 28 | 4 | latitude i32 | degrees × 1e7 |
//! | 32 | 4 | longitude i32 | degrees × 1e7 |
//! | 36 | 4 | altitude i32 | cm |
//! | 40 | 4 | GPS quality i32 | DOP × 100; 0 bad, −1 no georeference |
//! | 44 | 3×4 | odometry error x, y, θ i32 | × 1e7 |
//!
//! SIMINFO: str application, str version, u32 flags, u32 device count, then per device
//! str name, str type, u8 index, u32 status. SIM_MAP_CHANGED: u8 user, i8 loaded, str file.

use crate::error::ParseError;
use crate::wire::{FrameWriter, Reader};

/// SIMSTAT ID.
pub const SIMSTAT_ID: u8 = 0x62;
/// SIMINFO ID.
pub const SIMINFO_ID: u8 = 0x63;
/// SIM_MAP_CHANGED ID.
pub const SIM_MAP_CHANGED_ID: u8 = 0x66;

/// SIMINFO device type with which `p3d sim` announces a beam-like sonar (its realistic
/// model): the echo is the nearest surface in a cone, as on a real robot.
pub const SONAR_BEAM_DEVICE: &str = "sonar/beam";
/// SIMINFO device type for one ray per transducer (`p3d sim --sonar mobilesim`; MobileSim's
/// own sonar works so too, whatever it calls the device).
pub const SONAR_RAY_DEVICE: &str = "sonar/ray";

/// SIMSTAT: the simulator's ground truth about the robot.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct SimStat {
    /// First legacy string (empty from MobileSim).
    pub legacy1: String,
    /// Second legacy string (empty from MobileSim).
    pub legacy2: String,
    /// Flag bits (see module table).
    pub flags: u32,
    /// Simulated ms per update.
    pub sim_interval_ms: u16,
    /// Desired real ms per update.
    pub real_interval_ms: u16,
    /// Measured real ms of the last update.
    pub last_interval_ms: u16,
    /// True x, mm.
    pub true_x_mm: i32,
    /// True y, mm.
    pub true_y_mm: i32,
    /// True z, mm.
    pub true_z_mm: i32,
    /// True heading, degrees.
    pub true_th_deg: i32,
    /// Latitude, degrees × 1e7.
    pub lat_e7: i32,
    /// Longitude, degrees × 1e7.
    pub lon_e7: i32,
    /// Altitude, cm.
    pub alt_cm: i32,
    /// DOP × 100; 0 = bad, −1 = no georeference.
    pub gps_quality: i32,
    /// Odometry error in x, × 1e7.
    pub odom_err_x_e7: i32,
    /// Odometry error in y, × 1e7.
    pub odom_err_y_e7: i32,
    /// Odometry error in θ, × 1e7.
    pub odom_err_th_e7: i32,
}

impl SimStat {
    /// Flag: the map carries OriginLatLongAlt.
    pub const FLAG_GEOREF: u32 = 0x2;
    /// Flag: odometry error values are present.
    pub const FLAG_ODOM_ERROR: u32 = 0x4;

    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(SIMSTAT_ID, "SIMSTAT", payload);
        Ok(Self {
            legacy1: r.cstr("legacy string 1")?,
            legacy2: r.cstr("legacy string 2")?,
            flags: r.u32("flags")?,
            sim_interval_ms: r.u16("SimInterval")?,
            real_interval_ms: r.u16("RealInterval")?,
            last_interval_ms: r.u16("LastInterval")?,
            true_x_mm: r.i32("true x")?,
            true_y_mm: r.i32("true y")?,
            true_z_mm: r.i32("true z")?,
            true_th_deg: r.i32("true th")?,
            lat_e7: r.i32("latitude")?,
            lon_e7: r.i32("longitude")?,
            alt_cm: r.i32("altitude")?,
            gps_quality: r.i32("GPS quality")?,
            odom_err_x_e7: r.i32("odometry error x")?,
            odom_err_y_e7: r.i32("odometry error y")?,
            odom_err_th_e7: r.i32("odometry error th")?,
        })
    }

    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, SIMSTAT_ID);
        w.cstr(&self.legacy1)
            .cstr(&self.legacy2)
            .u32(self.flags)
            .u16(self.sim_interval_ms)
            .u16(self.real_interval_ms)
            .u16(self.last_interval_ms)
            .i32(self.true_x_mm)
            .i32(self.true_y_mm)
            .i32(self.true_z_mm)
            .i32(self.true_th_deg)
            .i32(self.lat_e7)
            .i32(self.lon_e7)
            .i32(self.alt_cm)
            .i32(self.gps_quality)
            .i32(self.odom_err_x_e7)
            .i32(self.odom_err_y_e7)
            .i32(self.odom_err_th_e7);
        w.finish()
    }
}

/// One simulated device in SIMINFO.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct SimDevice {
    /// Device name.
    pub name: String,
    /// Device type, e.g. "laser".
    pub kind: String,
    /// Index of the device.
    pub index: u8,
    /// Status word.
    pub status: u32,
}

/// SIMINFO: what simulator this is and which devices it simulates.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct SimInfo {
    /// Application name ("MobileSim").
    pub app_name: String,
    /// Version string.
    pub version: String,
    /// bit0 interactive GUI, bit1 restarted after a crash.
    pub flags: u32,
    /// Devices.
    pub devices: Vec<SimDevice>,
}

impl SimInfo {
    /// Parses the payload. The device count is trusted only as far as whole devices fit.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(SIMINFO_ID, "SIMINFO", payload);
        let app_name = r.cstr("application name")?;
        let version = r.cstr("version")?;
        let flags = r.u32("flags")?;
        let count = r.u32("device count")?;
        let mut devices = Vec::new();
        for _ in 0..count {
            if r.is_empty() {
                break;
            }
            devices.push(SimDevice {
                name: r.cstr("device name")?,
                kind: r.cstr("device type")?,
                index: r.u8("device index")?,
                status: r.u32("device status")?,
            });
        }
        Ok(Self {
            app_name,
            version,
            flags,
            devices,
        })
    }

    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, SIMINFO_ID);
        w.cstr(&self.app_name)
            .cstr(&self.version)
            .u32(self.flags)
            .u32(self.devices.len() as u32);
        for d in &self.devices {
            w.cstr(&d.name).cstr(&d.kind).u8(d.index).u32(d.status);
        }
        w.finish()
    }
}

/// SIM_MAP_CHANGED: a map was (re)loaded.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct SimMapChanged {
    /// 1 = loaded from the GUI, 0 = by a client's SIM_CTRL.
    pub user: u8,
    /// 1 = a new map was loaded, 0 = unchanged.
    pub loaded: i8,
    /// The map file name.
    pub filename: String,
}

impl SimMapChanged {
    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(SIM_MAP_CHANGED_ID, "SIM_MAP_CHANGED", payload);
        Ok(Self {
            user: r.u8("user")?,
            loaded: r.i8("loaded")?,
            filename: r.cstr("filename")?,
        })
    }

    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, SIM_MAP_CHANGED_ID);
        w.u8(self.user).i8(self.loaded).cstr(&self.filename);
        w.finish()
    }
}
