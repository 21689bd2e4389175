//! Accessory packets the robot sends on request (protocol.md §4.7).
//!
//! | packet | ID | payload |
//! |---|---|---|
//! | ENCODERpac | 0x90 | i32 left ticks, i32 right ticks |
//! | IOpac | 0xF0 | u8 n, n × u8 digital in; u8 n, n × u8 digital out; u8 n, n × u16 analog |
//! | GYROpac | 0x98 | u8 n, n × (i16 rate, u8 temperature) |
//! | TCM2 | 0xC0 | i16 heading×10, pitch×10, roll×10, Xmag×100, Ymag×100, Zmag×100, temperature×10, error; u8 calH, u8 calV; i16 calM×100 |
//! | GRIPPERpac | 0xE0 | u8 type, u8 switches, u8 grasp time |
//! | JOYSTICKpac | 0xF8 | u8 button 1, u8 button 2, u16 x, u16 y, u16 throttle |
//! | SERAUX | 0xB0 / 0xB8 / 0xC8 | raw bytes from AUX1 / AUX2 / AUX3 |

use crate::error::ParseError;
use crate::wire::{FrameWriter, Reader};

/// ENCODERpac ID.
pub const ENCODER_ID: u8 = 0x90;
/// IOpac ID.
pub const IO_ID: u8 = 0xF0;
/// GYROpac ID.
pub const GYRO_ID: u8 = 0x98;
/// TCM2 compass packet ID.
pub const TCM2_ID: u8 = 0xC0;
/// GRIPPERpac ID.
pub const GRIPPER_ID: u8 = 0xE0;
/// JOYSTICKpac ID.
pub const JOYSTICK_ID: u8 = 0xF8;

/// Raw wheel encoder counts (ENCODERpac).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct EncoderPacket {
    /// Left encoder, ticks.
    pub left_ticks: i32,
    /// Right encoder, ticks.
    pub right_ticks: i32,
}

impl EncoderPacket {
    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(ENCODER_ID, "ENCODER", payload);
        Ok(Self {
            left_ticks: r.i32("left")?,
            right_ticks: r.i32("right")?,
        })
    }
    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, ENCODER_ID);
        w.i32(self.left_ticks).i32(self.right_ticks);
        w.finish()
    }
}

/// Digital and analog I/O (IOpac).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct IoPacket {
    /// Digital input bytes.
    pub digital_in: Vec<u8>,
    /// Digital output bytes.
    pub digital_out: Vec<u8>,
    /// Analog readings; the low 12 bits are the value (ARIA: × 0.0048828 V).
    pub analog_raw: Vec<u16>,
}

impl IoPacket {
    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(IO_ID, "IO", payload);
        let n = r.u8("digital in count")?;
        let digital_in = r.bytes("digital in", n.into())?.to_vec();
        let n = r.u8("digital out count")?;
        let digital_out = r.bytes("digital out", n.into())?.to_vec();
        let n = r.u8("analog count")?;
        let analog_raw = (0..n).map(|_| r.u16("analog")).collect::<Result<_, _>>()?;
        Ok(Self {
            digital_in,
            digital_out,
            analog_raw,
        })
    }
    /// Appends the frame (lists longer than 255 entries are cut to 255).
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, IO_ID);
        let di = self
            .digital_in
            .get(..self.digital_in.len().min(255))
            .unwrap_or_default();
        w.u8(di.len() as u8).bytes(di);
        let dout = self
            .digital_out
            .get(..self.digital_out.len().min(255))
            .unwrap_or_default();
        w.u8(dout.len() as u8).bytes(dout);
        let an = self
            .analog_raw
            .get(..self.analog_raw.len().min(255))
            .unwrap_or_default();
        w.u8(an.len() as u8);
        for a in an {
            w.u16(*a);
        }
        w.finish()
    }
    /// Analog input `i` in volts, as ARIA converts it.
    pub fn analog_volts(&self, i: usize) -> Option<f64> {
        self.analog_raw
            .get(i)
            .map(|v| f64::from(v & 0x0FFF) * 0.004_882_8)
    }
}

/// One gyro rate sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct GyroSample {
    /// Raw rate reading.
    pub rate_raw: i16,
    /// Temperature byte.
    pub temperature_raw: u8,
}

/// Analog gyro samples (GYROpac), sent before the SIP.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct GyroPacket {
    /// Samples since the last packet.
    pub samples: Vec<GyroSample>,
}

impl GyroPacket {
    /// Parses the payload; the count is trusted only as far as the payload goes.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(GYRO_ID, "GYRO", payload);
        let n = usize::from(r.u8("count")?).min(r.remaining() / 3);
        let mut samples = Vec::with_capacity(n);
        for _ in 0..n {
            samples.push(GyroSample {
                rate_raw: r.i16("rate")?,
                temperature_raw: r.u8("temperature")?,
            });
        }
        Ok(Self { samples })
    }
    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, GYRO_ID);
        let s = self
            .samples
            .get(..self.samples.len().min(255))
            .unwrap_or_default();
        w.u8(s.len() as u8);
        for g in s {
            w.i16(g.rate_raw).u8(g.temperature_raw);
        }
        w.finish()
    }
}

/// TCM2 compass packet (0xC0); angles in tenths of a degree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct Tcm2Packet {
    /// Heading × 10, degrees.
    pub heading_x10: i16,
    /// Pitch × 10, degrees.
    pub pitch_x10: i16,
    /// Roll × 10, degrees.
    pub roll_x10: i16,
    /// Magnetometer X × 100.
    pub x_mag_x100: i16,
    /// Magnetometer Y × 100.
    pub y_mag_x100: i16,
    /// Magnetometer Z × 100.
    pub z_mag_x100: i16,
    /// Temperature × 10, °C.
    pub temperature_x10: i16,
    /// Error code.
    pub error: i16,
    /// Horizontal calibration score.
    pub cal_h: u8,
    /// Vertical calibration score.
    pub cal_v: u8,
    /// Magnitude calibration × 100.
    pub cal_m_x100: i16,
}

impl Tcm2Packet {
    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(TCM2_ID, "TCM2", payload);
        Ok(Self {
            heading_x10: r.i16("heading")?,
            pitch_x10: r.i16("pitch")?,
            roll_x10: r.i16("roll")?,
            x_mag_x100: r.i16("Xmag")?,
            y_mag_x100: r.i16("Ymag")?,
            z_mag_x100: r.i16("Zmag")?,
            temperature_x10: r.i16("temperature")?,
            error: r.i16("error")?,
            cal_h: r.u8("calH")?,
            cal_v: r.u8("calV")?,
            cal_m_x100: r.i16("calM")?,
        })
    }
    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, TCM2_ID);
        w.i16(self.heading_x10)
            .i16(self.pitch_x10)
            .i16(self.roll_x10)
            .i16(self.x_mag_x100)
            .i16(self.y_mag_x100)
            .i16(self.z_mag_x100)
            .i16(self.temperature_x10)
            .i16(self.error)
            .u8(self.cal_h)
            .u8(self.cal_v)
            .i16(self.cal_m_x100);
        w.finish()
    }
}

/// Gripper state (GRIPPERpac).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct GripperPacket {
    /// 0 none, 1 user I/O, 2 general I/O.
    pub gripper_type: u8,
    /// Switch bits (paddles, beams, lift).
    pub switches: u8,
    /// Grasp time.
    pub grasp_time: u8,
}

impl GripperPacket {
    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(GRIPPER_ID, "GRIPPER", payload);
        Ok(Self {
            gripper_type: r.u8("type")?,
            switches: r.u8("switches")?,
            grasp_time: r.u8("grasp time")?,
        })
    }
    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, GRIPPER_ID);
        w.u8(self.gripper_type)
            .u8(self.switches)
            .u8(self.grasp_time);
        w.finish()
    }
}

/// Joystick state (JOYSTICKpac).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct JoystickPacket {
    /// Button 1.
    pub button1: u8,
    /// Button 2.
    pub button2: u8,
    /// X axis.
    pub x: u16,
    /// Y axis.
    pub y: u16,
    /// Throttle.
    pub throttle: u16,
}

impl JoystickPacket {
    /// Parses the payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
        let mut r = Reader::new(JOYSTICK_ID, "JOYSTICK", payload);
        Ok(Self {
            button1: r.u8("button1")?,
            button2: r.u8("button2")?,
            x: r.u16("x")?,
            y: r.u16("y")?,
            throttle: r.u16("throttle")?,
        })
    }
    /// Appends the frame.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, JOYSTICK_ID);
        w.u8(self.button1)
            .u8(self.button2)
            .u16(self.x)
            .u16(self.y)
            .u16(self.throttle);
        w.finish()
    }
}
