//! SIM_CTRL (#236) operations, protocol.md §3.4.
//!
//! Layout after the ID: an argument type byte (`3B`), the operation as i16 LE, then
//! operation-specific bytes. Map loads carry a **two-byte** little-endian length and the file
//! name (MobileSim's code reads a u16, although its README says "length-prefixed string").

use super::arg::ARG_INT;
use super::ByteString;
use crate::wire::FrameWriter;

/// A simulator control operation.
#[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize)]
pub enum SimCtrl {
    /// 1: load a map, replacing the current one; a SIM_MAP_CHANGED packet follows.
    LoadMap {
        /// File name, relative to the simulator's working directory.
        path: ByteString,
    },
    /// 2: load a map and ignore later op-1 requests.
    MasterLoadMap {
        /// File name.
        path: ByteString,
    },
    /// 3: leave master-map mode.
    ClearMasterMap,
    /// 4: rotate log files.
    RotateLogs,
    /// 5: log detailed state, optionally with a message.
    LogState {
        /// Message (sent NUL-terminated).
        message: Option<ByteString>,
    },
    /// 6: request a SIMINFO packet (0x63).
    RequestSimInfo,
    /// 7: ghost mode: invisible to other robots' sensors and collisions.
    Ghost,
}

impl SimCtrl {
    /// The operation code.
    pub fn op(&self) -> i16 {
        match self {
            Self::LoadMap { .. } => 1,
            Self::MasterLoadMap { .. } => 2,
            Self::ClearMasterMap => 3,
            Self::RotateLogs => 4,
            Self::LogState { .. } => 5,
            Self::RequestSimInfo => 6,
            Self::Ghost => 7,
        }
    }

    pub(crate) fn write(&self, w: &mut FrameWriter<'_>) {
        w.u8(ARG_INT).i16(self.op());
        match self {
            Self::LoadMap { path } | Self::MasterLoadMap { path } => {
                w.u16(path.len() as u16).bytes(path);
            }
            Self::LogState { message: Some(m) } => {
                w.bytes(m).u8(0);
            }
            _ => {}
        }
    }

    /// Exactly the bytes [`SimCtrl::write`] produces, else `None`.
    pub(crate) fn parse_strict(p: &[u8]) -> Option<Self> {
        let [ARG_INT, o0, o1, rest @ ..] = p else {
            return None;
        };
        let op = i16::from_le_bytes([*o0, *o1]);
        let load = |rest: &[u8]| -> Option<ByteString> {
            let [l0, l1, name @ ..] = rest else {
                return None;
            };
            (usize::from(u16::from_le_bytes([*l0, *l1])) == name.len() && !name.contains(&0))
                .then(|| ByteString::from(name))
        };
        match (op, rest) {
            (1, r) => load(r).map(|path| Self::LoadMap { path }),
            (2, r) => load(r).map(|path| Self::MasterLoadMap { path }),
            (3, []) => Some(Self::ClearMasterMap),
            (4, []) => Some(Self::RotateLogs),
            (5, []) => Some(Self::LogState { message: None }),
            (5, [m @ .., 0]) if !m.contains(&0) => Some(Self::LogState {
                message: Some(ByteString::from(m)),
            }),
            (6, []) => Some(Self::RequestSimInfo),
            (7, []) => Some(Self::Ghost),
            _ => None,
        }
    }

    /// As MobileSim reads it: type byte ignored, names end at their length or a NUL.
    pub(crate) fn parse_lenient(p: &[u8]) -> Option<Self> {
        let op = i16::from_le_bytes([p.get(1).copied()?, p.get(2).copied().unwrap_or(0)]);
        let rest = p.get(3..).unwrap_or_default();
        let until_nul = |b: &[u8]| -> ByteString {
            let end = memchr::memchr(0, b).unwrap_or(b.len());
            ByteString::from(b.get(..end).unwrap_or_default())
        };
        let load = || {
            let len = usize::from(u16::from_le_bytes([
                rest.first().copied().unwrap_or(0),
                rest.get(1).copied().unwrap_or(0),
            ]));
            let name = rest.get(2..).unwrap_or_default();
            until_nul(name.get(..len.min(name.len())).unwrap_or_default())
        };
        Some(match op {
            1 => Self::LoadMap { path: load() },
            2 => Self::MasterLoadMap { path: load() },
            3 => Self::ClearMasterMap,
            4 => Self::RotateLogs,
            5 => {
                let m = until_nul(rest);
                Self::LogState {
                    message: (!m.is_empty()).then_some(m),
                }
            }
            6 => Self::RequestSimInfo,
            7 => Self::Ghost,
            _ => return None,
        })
    }
}
