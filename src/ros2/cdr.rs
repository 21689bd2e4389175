//! CDR (OMG CDR as ROS 2 serialises messages: plain "XCDR1", little endian), sans-IO.
//!
//! Every payload starts with the 4-byte encapsulation header `00 01 00 00` (representation
//! CDR_LE, options 0). After it, each primitive is aligned to its own size (1, 2, 4 or 8
//! bytes), counted from the first byte *after* the header; a string is a `u32` length
//! that includes the terminating NUL, the bytes and the NUL; a sequence is a `u32` count and
//! the elements; a fixed array is its elements alone. This is what Fast-CDR (behind
//! rmw_zenoh_cpp) writes for ROS 2 messages, and what `rosbags` reads.
//!
//! The encoder is our own (the `cdr` crate is serde-based and would need serde mirrors of
//! every message plus care with its size limits; a checked encoder of a hundred lines says
//! exactly what goes on the wire and is tested byte by byte).

use thiserror::Error;

/// The encapsulation header of a little-endian CDR payload.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A payload that cannot be read as the message it should be.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum CdrError {
    /// The payload ended inside a field.
    #[error("CDR payload ends at byte {len} inside `{field}` (needs {need} more bytes)")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// The payload's length.
        len: usize,
        /// Bytes missing.
        need: usize,
    },
    /// Not the little-endian CDR encapsulation (big endian, XCDR2 or garbage).
    #[error("CDR encapsulation {0:02x?} is not 00 01 00 00 (little-endian CDR)")]
    Encapsulation([u8; 4]),
    /// A string without its NUL or not UTF-8.
    #[error("CDR string `{0}` is not a NUL-terminated UTF-8 string")]
    BadString(&'static str),
    /// A sequence longer than the payload could hold.
    #[error("CDR sequence `{field}` claims {count} elements, more than the payload holds")]
    BadCount {
        /// The field.
        field: &'static str,
        /// The count read.
        count: u32,
    },
}

/// Writes one CDR payload, encapsulation header first.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::with_capacity(64)
    }
}

impl CdrWriter {
    /// A writer with room for `n` bytes of body.
    pub fn with_capacity(n: usize) -> Self {
        let mut buf = Vec::with_capacity(n + 4);
        buf.extend_from_slice(&CDR_LE_HEADER);
        Self { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - CDR_LE_HEADER.len();
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// `uint8` / `octet` / `char`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// `int8`.
    pub fn i8(&mut self, v: i8) {
        self.buf.push(v as u8);
    }
    /// `boolean` (one byte, 0 or 1).
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }
    /// `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// `int64`.
    pub fn i64(&mut self, v: i64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// `float32`.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A sequence's element count. Counts above `u32::MAX` cannot be written: callers
    /// keep sequences far below that (a map is at most a few million cells).
    pub fn seq_len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }
    /// `string`: length with the NUL, bytes, NUL.
    pub fn string(&mut self, s: &str) {
        self.seq_len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// Raw bytes of a `uint8[]`/`int8[]` body (after its count).
    pub fn bytes(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }
    /// The payload.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR payload with checked reads.
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header and starts after it.
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        let head: [u8; 4] =
            buf.get(..4)
                .and_then(|h| h.try_into().ok())
                .ok_or(CdrError::Truncated {
                    field: "encapsulation",
                    len: buf.len(),
                    need: 4usize.saturating_sub(buf.len()),
                })?;
        if head != CDR_LE_HEADER {
            return Err(CdrError::Encapsulation(head));
        }
        Ok(Self { buf, pos: 4 })
    }

    fn take(&mut self, n: usize, align: usize, field: &'static str) -> Result<&'a [u8], CdrError> {
        let body = self.pos - 4;
        let start = self.pos + (align - body % align) % align;
        let end = start.saturating_add(n);
        match self.buf.get(start..end) {
            Some(s) => {
                self.pos = end;
                Ok(s)
            }
            None => Err(CdrError::Truncated {
                field,
                len: self.buf.len(),
                need: end.saturating_sub(self.buf.len()),
            }),
        }
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], CdrError> {
        let s = self.take(N, N, field)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    /// `uint8`.
    pub fn u8(&mut self, field: &'static str) -> Result<u8, CdrError> {
        Ok(self.array::<1>(field)?[0])
    }
    /// `int8`.
    pub fn i8(&mut self, field: &'static str) -> Result<i8, CdrError> {
        Ok(self.array::<1>(field)?[0] as i8)
    }
    /// `boolean` (any non-zero byte is true).
    pub fn bool(&mut self, field: &'static str) -> Result<bool, CdrError> {
        Ok(self.u8(field)? != 0)
    }
    /// `uint32`.
    pub fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.array(field)?))
    }
    /// `int32`.
    pub fn i32(&mut self, field: &'static str) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.array(field)?))
    }
    /// `int64`.
    pub fn i64(&mut self, field: &'static str) -> Result<i64, CdrError> {
        Ok(i64::from_le_bytes(self.array(field)?))
    }
    /// `float32`.
    pub fn f32(&mut self, field: &'static str) -> Result<f32, CdrError> {
        Ok(f32::from_le_bytes(self.array(field)?))
    }
    /// `float64`.
    pub fn f64(&mut self, field: &'static str) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.array(field)?))
    }
    /// A sequence count, checked against what is left (each element is at least
    /// `min_elem` bytes).
    pub fn seq_len(&mut self, field: &'static str, min_elem: usize) -> Result<usize, CdrError> {
        let count = self.u32(field)?;
        let left = self.buf.len() - self.pos;
        let n = count as usize;
        if n.saturating_mul(min_elem.max(1)) > left && min_elem > 0 {
            return Err(CdrError::BadCount { field, count });
        }
        Ok(n)
    }
    /// `string`.
    pub fn string(&mut self, field: &'static str) -> Result<String, CdrError> {
        let n = self.seq_len(field, 1)?;
        let raw = self.take(n, 1, field)?;
        match raw.split_last() {
            Some((0, s)) => std::str::from_utf8(s)
                .map(str::to_owned)
                .map_err(|_| CdrError::BadString(field)),
            _ => Err(CdrError::BadString(field)),
        }
    }
    /// `n` raw bytes (a `uint8[]` body).
    pub fn bytes(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], CdrError> {
        self.take(n, 1, field)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut w = CdrWriter::default();
        w.u8(7);
        w.f64(1.0);
        w.string("ab");
        w.u8(1);
        w.u32(5);
        let b = w.finish();
        #[rustfmt::skip]
        let want = [
            0x00, 0x01, 0x00, 0x00,             // encapsulation: CDR_LE, options 0
            0x07,                               // body 0: u8
            0, 0, 0, 0, 0, 0, 0,                // body 1-7: pad to 8
            0, 0, 0, 0, 0, 0, 0xf0, 0x3f,       // body 8-15: 1.0f64 LE
            0x03, 0, 0, 0,                      // body 16-19: string length 3 (with NUL)
            b'a', b'b', 0,                      // body 20-22: "ab\0"
            0x01,                               // body 23: u8
            0x05, 0, 0, 0,                      // body 24-27: u32 (already aligned)
        ];
        assert_eq!(b, want);
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.f64("b").unwrap(), 1.0);
        assert_eq!(r.string("c").unwrap(), "ab");
        assert_eq!(r.u8("d").unwrap(), 1);
        assert_eq!(r.u32("e").unwrap(), 5);
        assert!(matches!(
            r.u8("f"),
            Err(CdrError::Truncated { field: "f", .. })
        ));
    }

    #[test]
    fn bad_payloads_are_errors() {
        assert!(matches!(
            CdrReader::new(&[0, 1]),
            Err(CdrError::Truncated { .. })
        ));
        assert_eq!(
            CdrReader::new(&[0, 0, 0, 0]).unwrap_err(),
            CdrError::Encapsulation([0, 0, 0, 0])
        );
        // A string whose length runs past the end, and one without its NUL.
        let mut r = CdrReader::new(&[0, 1, 0, 0, 9, 0, 0, 0, b'a']).unwrap();
        assert!(r.string("s").is_err());
        let mut r = CdrReader::new(&[0, 1, 0, 0, 1, 0, 0, 0, b'a']).unwrap();
        assert_eq!(r.string("s"), Err(CdrError::BadString("s")));
        // A count no payload of this size could hold.
        let mut r = CdrReader::new(&[0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff]).unwrap();
        assert!(matches!(r.seq_len("q", 4), Err(CdrError::BadCount { .. })));
    }
}
