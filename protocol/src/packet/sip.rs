//! The standard server information packet, SIP (0x32 stopped / 0x33 moving), protocol.md
//! §4.2–4.5.
//!
//! | off | size | field | type | unit |
//! |---|---|---|---|---|
//! | 0 | 2 | XPOS | u16, 15 bits | DistConvFactor mm |
//! | 2 | 2 | YPOS | u16, 15 bits | DistConvFactor mm |
//! | 4 | 2 | THPOS | i16 | AngleConvFactor rad (4096 per turn) |
//! | 6 | 2 | L VEL | i16 | VelConvFactor mm/s |
//! | 8 | 2 | R VEL | i16 | VelConvFactor mm/s |
//! | 10 | 1 | BATTERY | u8 | 0.1 V |
//! | 11 | 2 | STALL_AND_BUMPERS | u16 | bits, §4.3 |
//! | 13 | 2 | CONTROL | i16 | THPOS units |
//! | 15 | 2 | FLAGS | u16 | bits, §4.3 |
//! | 17 | 1 | COMPASS | u8 | 2 degrees |
//! | 18 | 1 | SONAR_COUNT | u8 | N |
//! | 19 | 3N | (NUMBER u8, RANGE u16) × N | | RangeConvFactor mm |
//! | k | … | optional tail, [`SipTail`] | | |
//!
//! Offsets are from the start of the payload (add 4 for offsets from the `FA` byte).

use arrayvec::ArrayVec;

use crate::error::ParseError;
use crate::wire::{FrameWriter, Reader};

/// SIP type when the motors are stopped.
pub const SIP_STOPPED: u8 = 0x32;
/// SIP type when the robot is moving.
pub const SIP_MOVING: u8 = 0x33;
/// The most sonar readings one SIP can hold (payload limit 252 minus 19 fixed bytes, / 3).
pub const MAX_SONAR_PER_SIP: usize = 77;

/// One sonar reading as carried in a SIP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct SonarReading {
    /// Transducer number (0–15 on a P3-DX).
    pub number: u8,
    /// Range in RangeConvFactor units (mm on a P3-DX), measured from the transducer.
    pub range_raw: u16,
}

/// The user I/O group at the start of the tail (GRIP_STATE … DIGOUT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct SipIo {
    /// Gripper state byte.
    pub grip_state: u8,
    /// Analog port selected with ADSEL.
    pub an_port: u8,
    /// Analog input, 0–255 = 0–5 V.
    pub analog: u8,
    /// User digital inputs.
    pub dig_in: u8,
    /// User digital outputs.
    pub dig_out: u8,
}

/// The variable-position tail of a SIP: each group is present only if bytes remain, and the
/// encoder writes groups in order up to the first absent one (protocol.md §4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct SipTail {
    /// GRIP_STATE, ANPORT, ANALOG, DIGIN, DIGOUT.
    pub io: Option<SipIo>,
    /// Battery voltage × 10 (ARIA's "real battery voltage").
    pub battery_x10: Option<u16>,
    /// 0 not charging, 1 bulk, 2 overcharge, 3 float, 4 balance.
    pub charge_state: Option<u8>,
    /// Rotational velocity in 0.1 deg/s.
    pub rot_vel_raw: Option<i16>,
    /// Internal fault bits.
    pub fault_flags: Option<u16>,
    /// Lateral velocity, mm/s.
    pub lat_vel_raw: Option<i16>,
    /// Temperature, °C (MobileSim sends −127 when there is none).
    pub temperature_c: Option<i8>,
    /// State of charge, percent.
    pub state_of_charge: Option<i8>,
    /// MTX only: controller time, µs.
    pub uc_time_us: Option<u32>,
    /// MTX only: more flags.
    pub flags3: Option<u32>,
}

/// A standard SIP. Fields ending in `_raw` are in robot units; see [`crate::units`].
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct Sip {
    /// True for type 0x33 ("moving"), false for 0x32.
    pub moving: bool,
    /// XPOS as sent (15 significant bits).
    pub x_raw: u16,
    /// YPOS as sent (15 significant bits).
    pub y_raw: u16,
    /// THPOS, 4096ths of a turn.
    pub th_raw: i16,
    /// Left wheel velocity.
    pub left_vel_raw: i16,
    /// Right wheel velocity.
    pub right_vel_raw: i16,
    /// Battery in 0.1 V.
    pub battery_dv: u8,
    /// Stall and bumper bits (§4.3).
    pub stall_bumpers: u16,
    /// Heading setpoint of the angular servo, THPOS units.
    pub control_raw: i16,
    /// Status flags (§4.3).
    pub flags: u16,
    /// Compass heading in 2-degree units; 0 when absent.
    pub compass_raw: u8,
    /// The readings carried, at most what the payload holds.
    pub sonar: ArrayVec<SonarReading, MAX_SONAR_PER_SIP>,
    /// The optional tail.
    pub tail: SipTail,
}

const NAME: &str = "SIP";
/// Bytes of the fixed part, XPOS through SONAR_COUNT.
const FIXED_LEN: usize = 19;

impl Sip {
    /// Parses the payload of a 0x32/0x33 frame.
    #[inline]
    pub fn parse(id: u8, payload: &[u8]) -> Result<Self, ParseError> {
        // The hot path of every client: take the fixed part as one array, so the field
        // reads below are bounds-check free.
        let Some((fixed, rest)) = payload.split_first_chunk::<FIXED_LEN>() else {
            return Err(Self::short_fixed(id, payload));
        };
        // Constant indices into an array: checked at compile time.
        macro_rules! u16_at {
            ($i:literal) => {
                u16::from_le_bytes([fixed[$i], fixed[$i + 1]])
            };
        }
        let mut sip = Sip {
            moving: id == SIP_MOVING,
            x_raw: u16_at!(0),
            y_raw: u16_at!(2),
            th_raw: u16_at!(4) as i16,
            left_vel_raw: u16_at!(6) as i16,
            right_vel_raw: u16_at!(8) as i16,
            battery_dv: fixed[10],
            stall_bumpers: u16_at!(11),
            control_raw: u16_at!(13) as i16,
            flags: u16_at!(15),
            compass_raw: fixed[17],
            sonar: ArrayVec::new(),
            tail: SipTail::default(),
        };
        // Trust the count only as far as the payload goes (a peer may lie, and MobileSim's
        // count can exceed what it packed).
        let (readings, _) = rest.as_chunks::<3>();
        let n = usize::from(fixed[18])
            .min(readings.len())
            .min(MAX_SONAR_PER_SIP);
        for r in readings.iter().take(n) {
            // Cannot fail: n is at most the capacity.
            let _ = sip.sonar.try_push(SonarReading {
                number: r[0],
                range_raw: u16::from_le_bytes([r[1], r[2]]),
            });
        }
        let mut r = Reader::new(id, NAME, rest.get(n * 3..).unwrap_or_default());
        sip.tail = parse_tail(&mut r);
        Ok(sip)
    }

    /// The error for a payload shorter than the fixed part, naming the first missing field.
    fn short_fixed(id: u8, payload: &[u8]) -> ParseError {
        let mut r = Reader::new(id, NAME, payload);
        let err = (|| {
            r.u16("XPOS")?;
            r.u16("YPOS")?;
            r.i16("THPOS")?;
            r.i16("L VEL")?;
            r.i16("R VEL")?;
            r.u8("BATTERY")?;
            r.u16("STALL_AND_BUMPERS")?;
            r.i16("CONTROL")?;
            r.u16("FLAGS")?;
            r.u8("COMPASS")?;
            r.u8("SONAR_COUNT")
        })();
        match err {
            Err(e) => e,
            // Unreachable for a payload shorter than FIXED_LEN; kept total anyway.
            Ok(_) => ParseError::Short {
                id,
                packet: NAME,
                field: "SONAR_COUNT",
                needed: 1,
                available: 0,
            },
        }
    }

    /// Appends the SIP frame to `dst`.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, self.packet_id());
        w.u16(self.x_raw)
            .u16(self.y_raw)
            .i16(self.th_raw)
            .i16(self.left_vel_raw)
            .i16(self.right_vel_raw)
            .u8(self.battery_dv)
            .u16(self.stall_bumpers)
            .i16(self.control_raw)
            .u16(self.flags)
            .u8(self.compass_raw)
            .u8(self.sonar.len() as u8);
        for s in &self.sonar {
            w.u8(s.number).u16(s.range_raw);
        }
        write_tail(&mut w, &self.tail);
        w.finish()
    }

    /// 0x32 or 0x33.
    pub fn packet_id(&self) -> u8 {
        if self.moving {
            SIP_MOVING
        } else {
            SIP_STOPPED
        }
    }

    /// Left wheel stalled (bit 0).
    pub fn left_stalled(&self) -> bool {
        self.stall_bumpers & 0x0001 != 0
    }
    /// Right wheel stalled (bit 8).
    pub fn right_stalled(&self) -> bool {
        self.stall_bumpers & 0x0100 != 0
    }
    /// Rear bump ring segments, bit i = segment i (SIP bits 1–7).
    pub fn rear_bumpers(&self) -> u8 {
        ((self.stall_bumpers >> 1) & 0x7F) as u8
    }
    /// Front bump ring segments, bit i = segment i (SIP bits 9–15).
    pub fn front_bumpers(&self) -> u8 {
        ((self.stall_bumpers >> 9) & 0x7F) as u8
    }
    /// Motors enabled (FLAGS bit 0).
    pub fn motors_enabled(&self) -> bool {
        self.flags & 0x0001 != 0
    }
    /// Sonar arrays 1–4 enabled, bit i = array i+1 (FLAGS bits 1–4).
    pub fn sonar_arrays(&self) -> u8 {
        ((self.flags >> 1) & 0x0F) as u8
    }
    /// Any sonar array enabled.
    pub fn sonar_enabled(&self) -> bool {
        self.sonar_arrays() != 0
    }
    /// The STOP (e-stop) button is pressed (FLAGS bit 5).
    pub fn estop_pressed(&self) -> bool {
        self.flags & 0x0020 != 0
    }
    /// E_STALL engaged (FLAGS bit 6).
    pub fn estall(&self) -> bool {
        self.flags & 0x0040 != 0
    }
    /// Charger power good (FLAGS bit 10).
    pub fn charger_power_good(&self) -> bool {
        self.flags & 0x0400 != 0
    }
}

/// Bits of [`Sip::stall_bumpers`] for building SIPs.
pub mod stall_bits {
    /// Left wheel stalled.
    pub const LEFT_STALL: u16 = 0x0001;
    /// Right wheel stalled.
    pub const RIGHT_STALL: u16 = 0x0100;
    /// Rear bumper segment `i` (0-based, up to 7).
    pub const fn rear_segment(i: u8) -> u16 {
        1 << (1 + (i & 7))
    }
    /// Front bumper segment `i` (0-based, up to 7).
    pub const fn front_segment(i: u8) -> u16 {
        1 << (9 + (i & 7))
    }
}

/// Bits of [`Sip::flags`].
pub mod flag_bits {
    /// Motors enabled.
    pub const MOTORS: u16 = 0x0001;
    /// All four sonar arrays enabled.
    pub const SONAR_ALL: u16 = 0x001E;
    /// STOP button pressed.
    pub const ESTOP: u16 = 0x0020;
}

fn parse_tail(r: &mut Reader<'_>) -> SipTail {
    let mut t = SipTail::default();
    if r.is_empty() {
        return t;
    }
    // ARIA reads the five I/O bytes as one group once any byte remains; missing bytes read 0.
    let mut b = || r.opt_u8().unwrap_or(0);
    t.io = Some(SipIo {
        grip_state: b(),
        an_port: b(),
        analog: b(),
        dig_in: b(),
        dig_out: b(),
    });
    t.battery_x10 = r.opt_u16();
    t.charge_state = r.opt_u8();
    t.rot_vel_raw = r.opt_u16().map(|v| v as i16);
    t.fault_flags = r.opt_u16();
    t.lat_vel_raw = r.opt_u16().map(|v| v as i16);
    t.temperature_c = r.opt_u8().map(|v| v as i8);
    t.state_of_charge = r.opt_u8().map(|v| v as i8);
    t.uc_time_us = r.opt_u32();
    t.flags3 = r.opt_u32();
    t
}

fn write_tail(w: &mut FrameWriter<'_>, t: &SipTail) {
    let Some(io) = t.io else { return };
    w.u8(io.grip_state)
        .u8(io.an_port)
        .u8(io.analog)
        .u8(io.dig_in)
        .u8(io.dig_out);
    // Each later group only if every earlier one is present, so parse(encode(x)) == x.
    let Some(v) = t.battery_x10 else { return };
    w.u16(v);
    let Some(v) = t.charge_state else { return };
    w.u8(v);
    let Some(v) = t.rot_vel_raw else { return };
    w.i16(v);
    let Some(v) = t.fault_flags else { return };
    w.u16(v);
    let Some(v) = t.lat_vel_raw else { return };
    w.i16(v);
    let Some(v) = t.temperature_c else { return };
    w.i8(v);
    let Some(v) = t.state_of_charge else { return };
    w.i8(v);
    let Some(v) = t.uc_time_us else { return };
    w.u32(v);
    let Some(v) = t.flags3 else { return };
    w.u32(v);
}

impl SipTail {
    /// The tail MobileSim sends: everything up to STATE_OF_CHARGE.
    pub fn mobilesim(battery_dv: u8, dig_out: u8, rot_vel_raw: i16) -> Self {
        SipTail {
            io: Some(SipIo {
                grip_state: 0,
                an_port: 0,
                analog: 0,
                dig_in: 0xFF,
                dig_out,
            }),
            battery_x10: Some(u16::from(battery_dv)),
            charge_state: Some(0),
            rot_vel_raw: Some(rot_vel_raw),
            fault_flags: Some(0),
            lat_vel_raw: Some(0),
            temperature_c: Some(-127),
            state_of_charge: Some(0),
            uc_time_us: None,
            flags3: None,
        }
    }
}
