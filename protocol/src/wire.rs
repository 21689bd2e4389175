//! Checked little-endian readers and writers for payloads.
//!
//! Every read names the packet and field it is for, so a short payload becomes a
//! [`ParseError::Short`] that says exactly what was missing; nothing here can panic.

use bytes::{Buf, BufMut, BytesMut};

use crate::error::{EncodeError, ParseError};
use crate::frame::MAX_ENCODED_LEN;

/// A cursor over a verified payload.
#[derive(Debug, Clone)]
pub(crate) struct Reader<'a> {
    id: u8,
    packet: &'static str,
    buf: &'a [u8],
}

macro_rules! reader_fn {
    ($name:ident, $ty:ty, $get:ident) => {
        pub(crate) fn $name(&mut self, field: &'static str) -> Result<$ty, ParseError> {
            self.buf
                .$get()
                .map_err(|e| self.short(field, e.requested, e.available))
        }
    };
}

impl<'a> Reader<'a> {
    pub(crate) fn new(id: u8, packet: &'static str, payload: &'a [u8]) -> Self {
        Self {
            id,
            packet,
            buf: payload,
        }
    }

    fn short(&self, field: &'static str, needed: usize, available: usize) -> ParseError {
        ParseError::Short {
            id: self.id,
            packet: self.packet,
            field,
            needed,
            available,
        }
    }

    reader_fn!(u8, u8, try_get_u8);
    reader_fn!(i8, i8, try_get_i8);
    reader_fn!(u16, u16, try_get_u16_le);
    reader_fn!(i16, i16, try_get_i16_le);
    reader_fn!(u32, u32, try_get_u32_le);
    reader_fn!(i32, i32, try_get_i32_le);

    /// Bytes not read yet.
    pub(crate) fn remaining(&self) -> usize {
        self.buf.len()
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// Takes exactly `n` bytes.
    pub(crate) fn bytes(&mut self, field: &'static str, n: usize) -> Result<&'a [u8], ParseError> {
        match self.buf.split_at_checked(n) {
            Some((head, tail)) => {
                self.buf = tail;
                Ok(head)
            }
            None => Err(self.short(field, n, self.buf.len())),
        }
    }

    /// Takes everything that is left.
    pub(crate) fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.buf)
    }

    /// A NUL-terminated string as the robot sends them (protocol.md §1.7). ARIA reads to the
    /// end of the packet when the NUL is missing, and so do we; bytes that are not UTF-8 are
    /// replaced rather than rejected, since a robot name is for display.
    pub(crate) fn cstr(&mut self, field: &'static str) -> Result<String, ParseError> {
        if self.buf.is_empty() {
            return Err(self.short(field, 1, 0));
        }
        let raw = match memchr::memchr(0, self.buf) {
            Some(nul) => {
                let (s, tail) = self.buf.split_at(nul);
                self.buf = tail.get(1..).unwrap_or_default();
                s
            }
            None => self.rest(),
        };
        Ok(String::from_utf8_lossy(raw).into_owned())
    }

    /// An `u8` if any byte is left (ARIA's "present if bytes remain" tail fields).
    pub(crate) fn opt_u8(&mut self) -> Option<u8> {
        self.buf.try_get_u8().ok()
    }

    /// A little-endian `u16` if any byte is left; a lone last byte is the low byte, the
    /// missing high byte reads as 0, as ARIA reads past the end of a packet.
    pub(crate) fn opt_u16(&mut self) -> Option<u16> {
        match self.buf {
            [] => None,
            [lo] => {
                let v = u16::from(*lo);
                self.buf = &[];
                Some(v)
            }
            _ => self.buf.try_get_u16_le().ok(),
        }
    }

    /// Like [`Reader::opt_u16`] for four bytes.
    pub(crate) fn opt_u32(&mut self) -> Option<u32> {
        if self.buf.is_empty() {
            return None;
        }
        let mut b = [0u8; 4];
        let n = self.buf.len().min(4);
        if let (Some(dst), Some(src)) = (b.get_mut(..n), self.buf.get(..n)) {
            dst.copy_from_slice(src);
        }
        self.buf = self.buf.get(n..).unwrap_or_default();
        Some(u32::from_le_bytes(b))
    }
}

/// Builds one frame in place: header, ID, payload, then count and checksum on `finish`.
pub(crate) struct FrameWriter<'a> {
    dst: &'a mut BytesMut,
    start: usize,
    id: u8,
}

impl<'a> FrameWriter<'a> {
    pub(crate) fn new(dst: &'a mut BytesMut, id: u8) -> Self {
        let start = dst.len();
        dst.reserve(64);
        dst.put_slice(&[crate::frame::SYNC_1, crate::frame::SYNC_2, 0, id]);
        Self { dst, start, id }
    }

    pub(crate) fn u8(&mut self, v: u8) -> &mut Self {
        self.dst.put_u8(v);
        self
    }
    pub(crate) fn i8(&mut self, v: i8) -> &mut Self {
        self.dst.put_i8(v);
        self
    }
    pub(crate) fn u16(&mut self, v: u16) -> &mut Self {
        self.dst.put_u16_le(v);
        self
    }
    pub(crate) fn i16(&mut self, v: i16) -> &mut Self {
        self.dst.put_i16_le(v);
        self
    }
    pub(crate) fn u32(&mut self, v: u32) -> &mut Self {
        self.dst.put_u32_le(v);
        self
    }
    pub(crate) fn i32(&mut self, v: i32) -> &mut Self {
        self.dst.put_i32_le(v);
        self
    }
    pub(crate) fn bytes(&mut self, v: &[u8]) -> &mut Self {
        self.dst.put_slice(v);
        self
    }
    /// A robot-side string: the bytes and a terminating NUL.
    pub(crate) fn cstr(&mut self, v: &str) -> &mut Self {
        self.dst.put_slice(v.as_bytes());
        self.dst.put_u8(0);
        self
    }

    /// Removes the partial frame again.
    pub(crate) fn abandon(self) {
        self.dst.truncate(self.start);
    }

    /// Writes count and checksum. On error the partial frame is removed again, so `dst`
    /// is left as it was before [`FrameWriter::new`].
    pub(crate) fn finish(self) -> Result<(), EncodeError> {
        let total = self.dst.len() - self.start + 2;
        if total > MAX_ENCODED_LEN {
            self.dst.truncate(self.start);
            return Err(EncodeError::TooLong {
                id: self.id,
                len: total,
                max: MAX_ENCODED_LEN,
            });
        }
        // COUNT covers ID, payload and checksum: everything after the count byte.
        let count = (total - 3) as u8;
        if let Some(c) = self.dst.get_mut(self.start + 2) {
            *c = count;
        }
        let sum = crate::checksum::checksum(self.dst.get(self.start + 3..).unwrap_or_default());
        self.dst.put_u16(sum);
        Ok(())
    }
}
