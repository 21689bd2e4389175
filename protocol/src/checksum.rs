//! The Pioneer packet checksum (protocol.md §1.4).
//!
//! The data bytes (packet ID and payload) are summed as big-endian 16-bit words, wrapping at
//! 16 bits; an odd trailing byte is XORed into the low byte. The result goes on the wire high
//! byte first, the one big-endian value in an otherwise little-endian protocol.

/// Computes the checksum of the data bytes of a packet (ID first, then payload).
#[inline]
pub fn checksum(data: &[u8]) -> u16 {
    let (words, rest) = data.as_chunks::<2>();
    // Summing in a wide accumulator and truncating once is the same as wrapping at every
    // step (addition modulo 2^16), and lets the compiler vectorise the loop. A packet has at
    // most 127 words, far from overflowing 32 bits.
    let sum: u32 = words
        .iter()
        .map(|w| u32::from(u16::from_be_bytes(*w)))
        .sum();
    let mut c = sum as u16;
    if let [last] = rest {
        c ^= u16::from(*last);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::checksum;

    #[test]
    fn worked_examples_from_protocol_md() {
        assert_eq!(checksum(&[0x00]), 0x0000); // SYNC0
        assert_eq!(checksum(&[0x01]), 0x0001); // SYNC1
        assert_eq!(checksum(&[0x01, 0x3B, 0x01, 0x00]), 0x023B); // OPEN 1
        assert_eq!(checksum(&[0x0B, 0x3B, 0xC8, 0x00]), 0xD33B); // VEL 200
        assert_eq!(checksum(&[0x05, 0x1B, 0x2C, 0x01]), 0x311C); // SETA -300
                                                                 // TTY2 "ABC": odd length, the trailing NUL is XORed (a no-op).
        assert_eq!(
            checksum(&[0x2A, 0x2B, 0x03, 0x41, 0x42, 0x43, 0x00]),
            0x6FAF
        );
    }

    #[test]
    fn wraps_at_16_bits() {
        // 0xFFFF + 0x0002 = 0x0001 after wrapping.
        assert_eq!(checksum(&[0xFF, 0xFF, 0x00, 0x02]), 0x0001);
        // Many words: the wide accumulator must agree with step-by-step wrapping.
        let data: Vec<u8> = (0..=255u8).rev().cycle().take(251).collect();
        let mut c: u16 = 0;
        for w in data.chunks(2) {
            if w.len() == 2 {
                c = c.wrapping_add(u16::from_be_bytes([w[0], w[1]]));
            } else {
                c ^= u16::from(w[0]);
            }
        }
        assert_eq!(checksum(&data), c);
    }

    #[test]
    fn odd_byte_is_xored_not_added() {
        assert_eq!(checksum(&[0x12, 0x34, 0xFF]), 0x1234 ^ 0x00FF);
    }
}
