//! Server packets (robot to client), protocol.md §4. Every type has `parse` and `encode`,
//! so the client and the simulator share one implementation and round trips are testable.

pub mod accessory;
pub mod config;
pub mod laser;
pub mod simulator;
pub mod sip;
pub mod sync;

use bytes::{Bytes, BytesMut};

pub use accessory::{
    EncoderPacket, GripperPacket, GyroPacket, GyroSample, IoPacket, JoystickPacket, Tcm2Packet,
};
pub use config::ConfigPacket;
pub use laser::{LaserExtPacket, LaserPacket, LaserReading};
pub use simulator::{SimDevice, SimInfo, SimMapChanged, SimStat};
pub use sip::{Sip, SipIo, SipTail, SonarReading};
pub use sync::RobotId;

use crate::error::{EncodeError, ParseError};
use crate::frame::FrameRef;

/// Any packet a robot or simulator sends.
#[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(tag = "type", content = "fields")]
pub enum ServerPacket {
    /// Echo of SYNC0 (0) or SYNC1 (1) during the handshake: ID only, no payload.
    SyncEcho(u8),
    /// The SYNC2 reply (ID 2) with the robot's identification.
    RobotId(RobotId),
    /// Standard SIP, 0x32 / 0x33.
    Sip(Sip),
    /// CONFIGpac, 0x20.
    Config(ConfigPacket),
    /// ENCODERpac, 0x90.
    Encoder(EncoderPacket),
    /// IOpac, 0xF0.
    Io(IoPacket),
    /// GYROpac, 0x98.
    Gyro(GyroPacket),
    /// TCM2 compass, 0xC0.
    Tcm2(Tcm2Packet),
    /// GRIPPERpac, 0xE0.
    Gripper(GripperPacket),
    /// JOYSTICKpac, 0xF8.
    Joystick(JoystickPacket),
    /// Bytes from an auxiliary serial port: 0xB0 (AUX1), 0xB8 (AUX2), 0xC8 (AUX3).
    SerAux {
        /// Which of the three IDs.
        id: u8,
        /// Raw bytes.
        data: crate::ByteString,
    },
    /// MobileSim SIMSTAT, 0x62.
    SimStat(SimStat),
    /// MobileSim SIMINFO, 0x63.
    SimInfo(SimInfo),
    /// MobileSim SIM_MAP_CHANGED, 0x66.
    SimMapChanged(SimMapChanged),
    /// Simulated laser, 0x60.
    Laser(LaserPacket),
    /// Simulated laser, extended, 0x61.
    LaserExt(LaserExtPacket),
    /// Controller reset notification, 0xFF or 0xFE (with reset data). ARIA disconnects.
    Reset {
        /// 0xFE or 0xFF.
        id: u8,
        /// Reset data bytes (0xFE).
        data: crate::ByteString,
    },
    /// Any other packet type, kept as is.
    Unknown {
        /// Packet ID.
        id: u8,
        /// Payload.
        payload: crate::ByteString,
    },
}

/// The name of server packet type `id`, for display.
pub fn packet_name(id: u8) -> &'static str {
    match id {
        0 => "SYNC0",
        1 => "SYNC1",
        2 => "SYNC2",
        0x20 => "CONFIG",
        0x32 | 0x33 => "SIP",
        0x30..=0x3F => "SIP(other)",
        0x60 => "LASER",
        0x61 => "LASER_EXT",
        0x62 => "SIMSTAT",
        0x63 => "SIMINFO",
        0x64 => "SIM_DEVICE",
        0x66 => "SIM_MAP_CHANGED",
        0x7B => "ACCEL",
        0x7C => "TORQUE",
        0x90 => "ENCODER",
        0x95 => "HEADING",
        0x98 => "GYRO",
        0x9A => "IMU",
        0xA0 => "ARM",
        0xA1 => "ARMINFO",
        0xB0 => "SERAUX",
        0xB8 => "SERAUX2",
        0xC0 => "TCM2",
        0xC8 => "SERAUX3",
        0xE0 => "GRIPPER",
        0xF0 => "IO",
        0xF8 => "JOYSTICK",
        0xFA => "BATTERY",
        0xFE | 0xFF => "RESET",
        _ => "UNKNOWN",
    }
}

impl ServerPacket {
    /// Parses a verified frame. A payload that does not fit its type is an error value;
    /// unknown types are [`ServerPacket::Unknown`].
    #[inline]
    pub fn parse(frame: FrameRef<'_>) -> Result<ServerPacket, ParseError> {
        let p = frame.payload;
        Ok(match frame.id {
            id @ 0..=2 if p.is_empty() => Self::SyncEcho(id),
            2 => Self::RobotId(RobotId::parse(p)?),
            id @ (sip::SIP_STOPPED | sip::SIP_MOVING) => Self::Sip(Sip::parse(id, p)?),
            config::CONFIG_ID => Self::Config(ConfigPacket::parse(p)?),
            accessory::ENCODER_ID => Self::Encoder(EncoderPacket::parse(p)?),
            accessory::IO_ID => Self::Io(IoPacket::parse(p)?),
            accessory::GYRO_ID => Self::Gyro(GyroPacket::parse(p)?),
            accessory::TCM2_ID => Self::Tcm2(Tcm2Packet::parse(p)?),
            accessory::GRIPPER_ID => Self::Gripper(GripperPacket::parse(p)?),
            accessory::JOYSTICK_ID => Self::Joystick(JoystickPacket::parse(p)?),
            id @ (0xB0 | 0xB8 | 0xC8) => Self::SerAux { id, data: p.into() },
            simulator::SIMSTAT_ID => Self::SimStat(SimStat::parse(p)?),
            simulator::SIMINFO_ID => Self::SimInfo(SimInfo::parse(p)?),
            simulator::SIM_MAP_CHANGED_ID => Self::SimMapChanged(SimMapChanged::parse(p)?),
            laser::LASER_ID => Self::Laser(LaserPacket::parse(p)?),
            laser::LASER_EXT_ID => Self::LaserExt(LaserExtPacket::parse(p)?),
            id @ (0xFE | 0xFF) => Self::Reset { id, data: p.into() },
            id => Self::Unknown {
                id,
                payload: p.into(),
            },
        })
    }

    /// The packet ID this value encodes to.
    pub fn id(&self) -> u8 {
        match self {
            Self::SyncEcho(n) => *n,
            Self::RobotId(_) => 2,
            Self::Sip(s) => s.packet_id(),
            Self::Config(_) => config::CONFIG_ID,
            Self::Encoder(_) => accessory::ENCODER_ID,
            Self::Io(_) => accessory::IO_ID,
            Self::Gyro(_) => accessory::GYRO_ID,
            Self::Tcm2(_) => accessory::TCM2_ID,
            Self::Gripper(_) => accessory::GRIPPER_ID,
            Self::Joystick(_) => accessory::JOYSTICK_ID,
            Self::SimStat(_) => simulator::SIMSTAT_ID,
            Self::SimInfo(_) => simulator::SIMINFO_ID,
            Self::SimMapChanged(_) => simulator::SIM_MAP_CHANGED_ID,
            Self::Laser(_) => laser::LASER_ID,
            Self::LaserExt(_) => laser::LASER_EXT_ID,
            Self::SerAux { id, .. } | Self::Reset { id, .. } | Self::Unknown { id, .. } => *id,
        }
    }

    /// A short name for display.
    pub fn name(&self) -> &'static str {
        packet_name(self.id())
    }

    /// Appends the packet's frame to `dst`.
    pub fn encode(&self, dst: &mut BytesMut) -> Result<(), EncodeError> {
        match self {
            Self::SyncEcho(n) => crate::frame::encode_frame(*n, &[], dst),
            Self::RobotId(p) => p.encode(dst),
            Self::Sip(p) => p.encode(dst),
            Self::Config(p) => p.encode(dst),
            Self::Encoder(p) => p.encode(dst),
            Self::Io(p) => p.encode(dst),
            Self::Gyro(p) => p.encode(dst),
            Self::Tcm2(p) => p.encode(dst),
            Self::Gripper(p) => p.encode(dst),
            Self::Joystick(p) => p.encode(dst),
            Self::SimStat(p) => p.encode(dst),
            Self::SimInfo(p) => p.encode(dst),
            Self::SimMapChanged(p) => p.encode(dst),
            Self::Laser(p) => p.encode(dst),
            Self::LaserExt(p) => p.encode(dst),
            Self::SerAux { id, data } | Self::Reset { id, data } => {
                crate::frame::encode_frame(*id, data, dst)
            }
            Self::Unknown { id, payload } => crate::frame::encode_frame(*id, payload, dst),
        }
    }

    /// The packet's frame as bytes.
    pub fn to_bytes(&self) -> Result<Bytes, EncodeError> {
        let mut b = BytesMut::with_capacity(96);
        self.encode(&mut b)?;
        Ok(b.freeze())
    }
}

#[cfg(test)]
mod tests;
