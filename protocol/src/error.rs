//! Errors of the protocol layer: one enum for encoding, one for parsing payloads.
//!
//! Framing never fails (the decoder counts and resynchronises instead, see [`crate::frame`]);
//! these errors only describe a verified frame whose payload does not hold what its packet
//! type promises, or a value that cannot be put on the wire.

/// Why a value could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// The packet would exceed the largest packet the peers accept (protocol.md §1.3).
    #[error("packet 0x{id:02x} would be {len} bytes on the wire; at most {max} are allowed")]
    TooLong {
        /// Packet ID or command number.
        id: u8,
        /// Total length it would have, header and checksum included.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// A string argument longer than the protocol's one-byte length (or ARIA's limit).
    #[error("command {id}: string argument of {len} bytes is longer than the {max} allowed")]
    StringTooLong {
        /// Command number.
        id: u8,
        /// Length of the string.
        len: usize,
        /// The limit.
        max: usize,
    },
}

/// Why a verified frame's payload could not be parsed into its packet type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    /// The payload ended before a required field.
    #[error("packet 0x{id:02x} ({packet}): field {field} needs {needed} byte(s) but only {available} remain")]
    Short {
        /// Packet ID.
        id: u8,
        /// Packet type name.
        packet: &'static str,
        /// The field that was cut off.
        field: &'static str,
        /// Bytes the field needs.
        needed: usize,
        /// Bytes that were left.
        available: usize,
    },
}
