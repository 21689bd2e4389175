//! CONFIGpac (0x20), the robot's configuration, protocol.md §4.6.
//!
//! Fields in wire order, as ARIA's config packet reader takes them (types: str =
//! NUL-terminated string, integers little-endian). Later firmware appended fields, so a
//! packet may end early: ARIA reads missing fields as 0 / "" (HIGH_TEMP_SHUTDOWN as −128),
//! and so does [`ConfigPacket::parse`]. [`ConfigPacket::fields_present`] records how many
//! fields the packet carried, and [`ConfigPacket::encode`] writes exactly that many, so a
//! parsed packet re-encodes to the same bytes.
//!
//! | # | field | type | unit | | # | field | type | unit |
//! |---|---|---|---|---|---|---|---|---|
//! | 1 | ROBOT_TYPE | str | | | 35 | TRANSKV | u16 | |
//! | 2 | SUBTYPE | str | | | 36 | TRANSKI | u16 | |
//! | 3 | SERNUM | str | | | 37 | FRONTBUMPS | u8 | segments |
//! | 4 | 4MOTS | u8 | | | 38 | REARBUMPS | u8 | segments |
//! | 5 | ROTVELTOP | i16 | deg/s | | 39 | CHARGER | u8 | |
//! | 6 | TRANSVELTOP | i16 | mm/s | | 40 | SONARCYCLE | u8 | ms |
//! | 7 | ROTACCTOP | i16 | deg/s² | | 41 | AUTOBAUD | u8 | 2 = auto |
//! | 8 | TRANSACCTOP | i16 | mm/s² | | 42 | HASGYRO | u8 | |
//! | 9 | PWMMAX | i16 | | | 43 | DRIFTFACTOR | i16 | |
//! | 10 | NAME | str | | | 44 | AUX2BAUD | u8 | code |
//! | 11 | SIPCYCLE | u8 | ms | | 45 | AUX3BAUD | u8 | code |
//! | 12 | HOSTBAUD | u8 | code | | 46 | TICKSMM | u16 | |
//! | 13 | AUX1BAUD | u8 | code | | 47 | SHUTDOWNVOLTS | u16 | 0.1 V |
//! | 14 | GRIPPER | u16 | | | 48 | VERSION | str | |
//! | 15 | FRONT_SONAR | u16 | | | 49 | GYROCW | u16 | |
//! | 16 | REAR_SONAR | u8 | | | 50 | GYROCCW | u16 | |
//! | 17 | LOWBATTERY | u16 | 0.1 V | | 51 | KINEMATICS_DELAY | u8 | ms |
//! | 18 | REVCOUNT | u16 | | | 52 | LATVELTOP | u16 | mm/s |
//! | 19 | WATCHDOG | u16 | ms | | 53 | LATACCTOP | u16 | mm/s² |
//! | 20 | P2MPACS | u8 | | | 54 | LATVELMAX | u16 | mm/s |
//! | 21 | STALLVAL | u16 | | | 55 | LATACCEL | u16 | mm/s² |
//! | 22 | STALLCOUNT | u16 | ms | | 56 | LATDECEL | u16 | mm/s² |
//! | 23 | JOYVEL | u16 | mm/s | | 57 | POWERBOT_CHARGE_THRESHOLD | u16 | |
//! | 24 | JOYRVEL | u16 | deg/s | | 58 | PDBPORT | u8 | |
//! | 25 | ROTVELMAX | u16 | deg/s | | 59 | GYRORATELIMIT | u16 | |
//! | 26 | TRANSVELMAX | u16 | mm/s | | 60 | HIGH_TEMP_SHUTDOWN | i8 | °C |
//! | 27 | ROTACC | u16 | deg/s² | | 61 | POWERBITS | u16 | |
//! | 28 | ROTDECEL | u16 | deg/s² | | 62 | BATTERYTYPE | u8 | |
//! | 29–31 | ROTKP, ROTKV, ROTKI | u16 | | | 63 | SOC_LOW | u16 | % |
//! | 32 | TRANSACC | u16 | mm/s² | | 64 | SOC_SHUTDOWN | u16 | % |
//! | 33 | TRANSDECEL | u16 | mm/s² | | 65 | BOOTLOADER_VERSION | str | |
//! | 34 | TRANSKP | u16 | | | 66 | CONFIGFLAGS | u32 | |
//! | | | | | | 67 | GYRO_FW_VERSION | i16 | |

use crate::error::ParseError;
use crate::wire::{FrameWriter, Reader};

/// Packet ID of CONFIGpac.
pub const CONFIG_ID: u8 = 0x20;

macro_rules! config_fields {
    ( $( $field:ident : $kind:ident = $default:expr, $wire:literal; )* ) => {
        /// A CONFIG packet. Field names follow the manual; units are in the module table.
        #[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize)]
        pub struct ConfigPacket {
            $(
                #[doc = $wire]
                pub $field: config_fields!(@ty $kind),
            )*
            /// How many of the 67 fields the packet carried (the rest are defaults).
            pub fields_present: u8,
        }

        impl Default for ConfigPacket {
            fn default() -> Self {
                Self { $( $field: $default, )* fields_present: FIELD_COUNT }
            }
        }

        /// Number of fields this crate knows.
        pub const FIELD_COUNT: u8 = [$( $wire ),*].len() as u8;

        impl ConfigPacket {
            /// Parses a CONFIG payload; fields past the end keep ARIA's defaults.
            pub fn parse(payload: &[u8]) -> Result<Self, ParseError> {
                let mut r = Reader::new(CONFIG_ID, "CONFIG", payload);
                let mut c = ConfigPacket { fields_present: 0, ..ConfigPacket::default() };
                $(
                    if r.is_empty() {
                        return Ok(c);
                    }
                    c.$field = config_fields!(@read $kind, r, $wire);
                    c.fields_present += 1;
                )*
                Ok(c)
            }

            /// This packet as if only its first `n` fields had been sent: later fields take
            /// their defaults.
            pub fn with_fields(&self, n: u8) -> Self {
                let d = Self::default();
                let mut out = self.clone();
                let mut i = 0u8;
                $(
                    if i >= n {
                        out.$field = d.$field.clone();
                    }
                    i += 1;
                )*
                let _ = i;
                out.fields_present = n.min(FIELD_COUNT);
                out
            }

            fn write_fields(&self, w: &mut FrameWriter<'_>) {
                let mut left = self.fields_present;
                $(
                    if left == 0 {
                        return;
                    }
                    left -= 1;
                    config_fields!(@write $kind, w, self.$field);
                )*
                let _ = left;
            }
        }
    };
    (@ty str) => { String };
    (@ty u8) => { u8 };
    (@ty i8) => { i8 };
    (@ty u16) => { u16 };
    (@ty i16) => { i16 };
    (@ty u32) => { u32 };
    // A cut-off multi-byte field reads its missing bytes as zero, like ARIA.
    (@read str, $r:ident, $w:literal) => { $r.cstr($w)? };
    (@read u8, $r:ident, $w:literal) => { $r.opt_u8().unwrap_or(0) };
    (@read i8, $r:ident, $w:literal) => { $r.opt_u8().unwrap_or(0) as i8 };
    (@read u16, $r:ident, $w:literal) => { $r.opt_u16().unwrap_or(0) };
    (@read i16, $r:ident, $w:literal) => { $r.opt_u16().unwrap_or(0) as i16 };
    (@read u32, $r:ident, $w:literal) => { $r.opt_u32().unwrap_or(0) };
    (@write str, $w:ident, $v:expr) => { $w.cstr(&$v) };
    (@write u8, $w:ident, $v:expr) => { $w.u8($v) };
    (@write i8, $w:ident, $v:expr) => { $w.i8($v) };
    (@write u16, $w:ident, $v:expr) => { $w.u16($v) };
    (@write i16, $w:ident, $v:expr) => { $w.i16($v) };
    (@write u32, $w:ident, $v:expr) => { $w.u32($v) };
}

config_fields! {
    robot_type: str = String::new(), "ROBOT_TYPE";
    subtype: str = String::new(), "SUBTYPE";
    serial_number: str = String::new(), "SERNUM";
    four_mots: u8 = 0, "4MOTS";
    rot_vel_top: i16 = 0, "ROTVELTOP";
    trans_vel_top: i16 = 0, "TRANSVELTOP";
    rot_acc_top: i16 = 0, "ROTACCTOP";
    trans_acc_top: i16 = 0, "TRANSACCTOP";
    pwm_max: i16 = 0, "PWMMAX";
    name: str = String::new(), "NAME";
    sip_cycle_ms: u8 = 0, "SIPCYCLE";
    host_baud: u8 = 0, "HOSTBAUD";
    aux1_baud: u8 = 0, "AUX1BAUD";
    gripper: u16 = 0, "GRIPPER";
    front_sonar: u16 = 0, "FRONT_SONAR";
    rear_sonar: u8 = 0, "REAR_SONAR";
    low_battery_dv: u16 = 0, "LOWBATTERY";
    rev_count: u16 = 0, "REVCOUNT";
    watchdog_ms: u16 = 0, "WATCHDOG";
    p2mpacs: u8 = 0, "P2MPACS";
    stall_val: u16 = 0, "STALLVAL";
    stall_count: u16 = 0, "STALLCOUNT";
    joy_vel: u16 = 0, "JOYVEL";
    joy_rvel: u16 = 0, "JOYRVEL";
    rot_vel_max: u16 = 0, "ROTVELMAX";
    trans_vel_max: u16 = 0, "TRANSVELMAX";
    rot_accel: u16 = 0, "ROTACC";
    rot_decel: u16 = 0, "ROTDECEL";
    rot_kp: u16 = 0, "ROTKP";
    rot_kv: u16 = 0, "ROTKV";
    rot_ki: u16 = 0, "ROTKI";
    trans_accel: u16 = 0, "TRANSACC";
    trans_decel: u16 = 0, "TRANSDECEL";
    trans_kp: u16 = 0, "TRANSKP";
    trans_kv: u16 = 0, "TRANSKV";
    trans_ki: u16 = 0, "TRANSKI";
    front_bumps: u8 = 0, "FRONTBUMPS";
    rear_bumps: u8 = 0, "REARBUMPS";
    charger: u8 = 0, "CHARGER";
    sonar_cycle_ms: u8 = 0, "SONARCYCLE";
    autobaud: u8 = 0, "AUTOBAUD";
    has_gyro: u8 = 0, "HASGYRO";
    drift_factor: i16 = 0, "DRIFTFACTOR";
    aux2_baud: u8 = 0, "AUX2BAUD";
    aux3_baud: u8 = 0, "AUX3BAUD";
    ticks_mm: u16 = 0, "TICKSMM";
    shutdown_volts_dv: u16 = 0, "SHUTDOWNVOLTS";
    version: str = String::new(), "VERSION";
    gyro_cw: u16 = 0, "GYROCW";
    gyro_ccw: u16 = 0, "GYROCCW";
    kinematics_delay_ms: u8 = 0, "KINEMATICS_DELAY";
    lat_vel_top: u16 = 0, "LATVELTOP";
    lat_acc_top: u16 = 0, "LATACCTOP";
    lat_vel_max: u16 = 0, "LATVELMAX";
    lat_accel: u16 = 0, "LATACCEL";
    lat_decel: u16 = 0, "LATDECEL";
    powerbot_charge_threshold: u16 = 0, "POWERBOT_CHARGE_THRESHOLD";
    pdb_port: u8 = 0, "PDBPORT";
    gyro_rate_limit: u16 = 0, "GYRORATELIMIT";
    high_temp_shutdown_c: i8 = -128, "HIGH_TEMP_SHUTDOWN";
    power_bits: u16 = 0, "POWERBITS";
    battery_type: u8 = 0, "BATTERYTYPE";
    soc_low: u16 = 0, "SOC_LOW";
    soc_shutdown: u16 = 0, "SOC_SHUTDOWN";
    bootloader_version: str = String::new(), "BOOTLOADER_VERSION";
    config_flags: u32 = 0, "CONFIGFLAGS";
    gyro_fw_version: i16 = 0, "GYRO_FW_VERSION";
}

/// How many fields MobileSim 0.9.8 sends (through POWERBOT_CHARGE_THRESHOLD).
pub const MOBILESIM_FIELDS: u8 = 57;

impl ConfigPacket {
    /// Appends the CONFIG frame to `dst`.
    pub fn encode(&self, dst: &mut bytes::BytesMut) -> Result<(), crate::EncodeError> {
        let mut w = FrameWriter::new(dst, CONFIG_ID);
        self.write_fields(&mut w);
        w.finish()
    }

    /// The values MobileSim 0.9.8 reports for a robot of this class, subclass and name
    /// (protocol.md §4.6, "MobileSim value" column).
    pub fn mobilesim(robot_type: &str, subtype: &str, name: &str) -> Self {
        ConfigPacket {
            robot_type: robot_type.into(),
            subtype: subtype.into(),
            serial_number: "SIM".into(),
            rot_vel_top: 9999,
            trans_vel_top: 9999,
            rot_acc_top: 9999,
            trans_acc_top: 9999,
            pwm_max: 400,
            name: name.into(),
            sip_cycle_ms: 100,
            front_sonar: 1,
            rear_sonar: 1,
            watchdog_ms: 2000,
            rot_vel_max: 150,
            trans_vel_max: 3000,
            rot_accel: 100,
            rot_decel: 100,
            trans_accel: 300,
            trans_decel: 300,
            autobaud: 2,
            version: "S.0".into(),
            lat_vel_top: 9999,
            lat_acc_top: 9999,
            lat_vel_max: 3000,
            lat_accel: 300,
            lat_decel: 300,
            fields_present: MOBILESIM_FIELDS,
            ..ConfigPacket::default()
        }
    }
}
