//! Argument encodings of client commands (protocol.md §1.6, §1.7, §3.1).

/// Type byte of a positive (or zero) 16-bit integer argument.
pub const ARG_INT: u8 = 0x3B;
/// Type byte of a negative integer argument; the magnitude follows.
pub const ARG_NINT: u8 = 0x1B;
/// Type byte of a string argument.
pub const ARG_STR: u8 = 0x2B;

/// The longest string ARIA's `comStr` sends.
pub const MAX_STR_LEN: usize = 199;

/// Encodes an `i16` as ARIA's `comInt` does: `3B lo hi` for v ≥ 0, `1B` and the magnitude
/// for v < 0. −32768 negates to 0x8000 in 16 bits, which is what ARIA puts on the wire.
pub fn int_bytes(v: i16) -> [u8; 3] {
    let (ty, mag) = if v >= 0 {
        (ARG_INT, v as u16)
    } else {
        (ARG_NINT, v.unsigned_abs())
    };
    let [lo, hi] = mag.to_le_bytes();
    [ty, lo, hi]
}

/// The canonical inverse of [`int_bytes`]: `None` for anything ARIA would never send
/// (a wrong type byte, a "negative zero", a positive value above 0x7FFF, a wrong length).
pub fn parse_int_strict(payload: &[u8]) -> Option<i16> {
    let [ty, lo, hi] = payload else { return None };
    let mag = u16::from_le_bytes([*lo, *hi]);
    match *ty {
        ARG_INT if mag <= 0x7FFF => Some(mag as i16),
        ARG_NINT if (1..=0x8000).contains(&mag) => Some((mag as i16).wrapping_neg()),
        _ => None,
    }
}

/// Reads an integer argument as MobileSim does: type byte, i16, negated when the type is
/// `1B`; any other type counts as positive and missing bytes read as zero.
pub fn parse_int_lenient(payload: &[u8]) -> i16 {
    let ty = payload.first().copied().unwrap_or(0);
    let lo = payload.get(1).copied().unwrap_or(0);
    let hi = payload.get(2).copied().unwrap_or(0);
    let v = i16::from_le_bytes([lo, hi]);
    if ty == ARG_NINT {
        v.wrapping_neg()
    } else {
        v
    }
}

/// `3B lo hi` for an unsigned argument (ARIA sends `uint` arguments through `comInt` too,
/// but with values that only make sense as unsigned: calibration constants, cycle times).
pub fn uint_bytes(v: u16) -> [u8; 3] {
    let [lo, hi] = v.to_le_bytes();
    [ARG_INT, lo, hi]
}

/// Canonical inverse of [`uint_bytes`].
pub fn parse_uint_strict(payload: &[u8]) -> Option<u16> {
    match payload {
        [ARG_INT, lo, hi] => Some(u16::from_le_bytes([*lo, *hi])),
        _ => None,
    }
}

/// The 16-bit word ARIA's `com2Bytes(high, low)` builds before sending it as an int.
pub fn two_bytes_word(high: u8, low: u8) -> i16 {
    i16::from_be_bytes([high, low])
}

/// Splits a word received through an int argument back into (high, low).
pub fn split_word(v: i16) -> (u8, u8) {
    let [high, low] = v.to_be_bytes();
    (high, low)
}

/// Canonical `comStr` form: `2B len bytes… 00`, the NUL not counted.
pub fn parse_str_strict(payload: &[u8]) -> Option<&[u8]> {
    let [ARG_STR, len, rest @ ..] = payload else {
        return None;
    };
    let len = usize::from(*len);
    match rest.split_at_checked(len) {
        Some((s, [0])) if len <= MAX_STR_LEN => Some(s),
        _ => None,
    }
}

/// A string as MobileSim reads one: skip the type byte, take up to `len` bytes, stopping at
/// a NUL or the end of the packet.
pub fn parse_str_lenient(payload: &[u8]) -> &[u8] {
    let len = usize::from(payload.get(1).copied().unwrap_or(0));
    let body = payload.get(2..).unwrap_or_default();
    let body = body.get(..len.min(body.len())).unwrap_or_default();
    match memchr::memchr(0, body) {
        Some(nul) => body.get(..nul).unwrap_or_default(),
        None => body,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn int_forms() {
        assert_eq!(int_bytes(200), [0x3B, 0xC8, 0x00]);
        assert_eq!(int_bytes(-200), [0x1B, 0xC8, 0x00]);
        assert_eq!(int_bytes(0), [0x3B, 0, 0]);
        assert_eq!(int_bytes(i16::MIN), [0x1B, 0x00, 0x80]);
        for v in [i16::MIN, -1, 0, 1, i16::MAX, -300, 1275] {
            assert_eq!(parse_int_strict(&int_bytes(v)), Some(v));
            assert_eq!(parse_int_lenient(&int_bytes(v)), v);
        }
        assert_eq!(parse_int_strict(&[0x1B, 0, 0]), None);
        assert_eq!(parse_int_strict(&[0x3B, 0, 0x80]), None);
        assert_eq!(parse_int_strict(&[0x3B, 0]), None);
        assert_eq!(parse_int_lenient(&[0x3B, 5]), 5);
        assert_eq!(parse_int_lenient(&[]), 0);
    }

    #[test]
    fn vel2_word_is_negated_as_aria_does() {
        // VEL2 left = -5, right = +5: word 0xFB05 = -1275 → 1B FB 04.
        let w = two_bytes_word((-5i8) as u8, 5);
        assert_eq!(w, -1275);
        assert_eq!(int_bytes(w), [0x1B, 0xFB, 0x04]);
        assert_eq!(
            split_word(parse_int_lenient(&[0x1B, 0xFB, 0x04])),
            (0xFB, 0x05)
        );
    }

    #[test]
    fn strings() {
        assert_eq!(
            parse_str_strict(&[0x2B, 2, b'H', b'i', 0]),
            Some(&b"Hi"[..])
        );
        assert_eq!(parse_str_strict(&[0x2B, 2, b'H', b'i']), None);
        assert_eq!(parse_str_lenient(&[0x2B, 2, b'H', b'i']), b"Hi");
        assert_eq!(parse_str_lenient(&[0x2B, 5, b'H', 0, b'x']), b"H");
        assert_eq!(parse_str_lenient(&[0x2B]), b"");
    }
}
