//! The attachment rmw_zenoh puts on every sample, query and reply (sans-IO).
//!
//! From rmw_zenoh_cpp's design document and `attachment_helpers.cpp` (Jazzy 0.2.x and
//! Rolling): written with zenoh-ext's serializer as `i64 sequence_number`, `i64
//! source_timestamp` (ns since the UNIX epoch), then the 16-byte GID as a fixed array, which
//! that serializer prefixes with its length (one LEB128 byte, 16). 33 bytes, little endian:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | sequence number (i64 LE), from 1 per publisher; a request's, echoed in its reply |
//! | 8 | 8 | source timestamp, ns (i64 LE) |
//! | 16 | 1 | 0x10, the GID's length |
//! | 17 | 16 | GID of the publisher (or the client, echoed by the service) |

use thiserror::Error;

/// Size of a GID (RMW_GID_STORAGE_SIZE in Jazzy).
pub const GID_LEN: usize = 16;
/// Size of an encoded attachment.
pub const ATTACHMENT_LEN: usize = 8 + 8 + 1 + GID_LEN;

/// One attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// Sequence number.
    pub sequence_number: i64,
    /// Source timestamp, ns since the epoch.
    pub source_timestamp: i64,
    /// GID of the sender (or of the client, in a reply).
    pub gid: [u8; GID_LEN],
}

/// An attachment that is not rmw_zenoh's.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("attachment of {len} bytes is not rmw_zenoh's (33 bytes, GID length 16)")]
pub struct BadAttachment {
    /// Length received.
    pub len: usize,
}

impl Attachment {
    /// The bytes.
    pub fn encode(&self) -> [u8; ATTACHMENT_LEN] {
        let mut b = [0u8; ATTACHMENT_LEN];
        b[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        b[8..16].copy_from_slice(&self.source_timestamp.to_le_bytes());
        b[16] = GID_LEN as u8;
        b[17..].copy_from_slice(&self.gid);
        b
    }

    /// From bytes.
    pub fn decode(b: &[u8]) -> Result<Self, BadAttachment> {
        let bad = BadAttachment { len: b.len() };
        if b.len() != ATTACHMENT_LEN || b.get(16) != Some(&(GID_LEN as u8)) {
            return Err(bad);
        }
        let i64_at = |o: usize| {
            b.get(o..o + 8)
                .and_then(|s| s.try_into().ok())
                .map(i64::from_le_bytes)
                .ok_or(bad.clone())
        };
        let mut gid = [0u8; GID_LEN];
        gid.copy_from_slice(b.get(17..).ok_or(bad.clone())?);
        Ok(Self {
            sequence_number: i64_at(0)?,
            source_timestamp: i64_at(8)?,
            gid,
        })
    }
}

/// Nanoseconds since the UNIX epoch now.
pub fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// A GID for an entity: rmw_zenoh hashes the entity's liveliness token (XXH3-128); any 16
/// bytes unique to the entity serve (subscribers compare GIDs, never recompute them), so p3d
/// takes the first 16 bytes of the token's SHA-256.
pub fn gid_for(token: &str) -> [u8; GID_LEN] {
    use sha2::{Digest, Sha256};
    let d = Sha256::digest(token.as_bytes());
    let mut g = [0u8; GID_LEN];
    g.copy_from_slice(&d[..GID_LEN]);
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_bytes_and_zenoh_ext_agree() {
        let a = Attachment {
            sequence_number: 1,
            source_timestamp: 0x0102_0304_0506_0708,
            gid: [0xaa; 16],
        };
        #[rustfmt::skip]
        let want: [u8; 33] = [
            1, 0, 0, 0, 0, 0, 0, 0,                 // sequence number 1
            8, 7, 6, 5, 4, 3, 2, 1,                 // timestamp, LE
            16,                                     // GID length
            0xaa, 0xaa, 0xaa, 0xaa, 0xaa, 0xaa, 0xaa, 0xaa,
            0xaa, 0xaa, 0xaa, 0xaa, 0xaa, 0xaa, 0xaa, 0xaa,
        ];
        assert_eq!(a.encode(), want);
        assert_eq!(Attachment::decode(&want).unwrap(), a);
        // The serializer rmw_zenoh uses (zenoh-ext's, same format as zenoh-cpp's) writes
        // the same bytes for (i64, i64, [u8; 16]).
        let mut s = zenoh_ext::ZSerializer::new();
        s.serialize(a.sequence_number);
        s.serialize(a.source_timestamp);
        s.serialize(a.gid);
        assert_eq!(s.finish().to_bytes().as_ref(), &want[..]);
        assert!(Attachment::decode(&want[..32]).is_err());
        let mut wrong = want;
        wrong[16] = 24;
        assert!(Attachment::decode(&wrong).is_err());
    }
}
