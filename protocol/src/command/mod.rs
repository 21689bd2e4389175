//! Client commands (client to robot), protocol.md §3.
//!
//! Every command of §3.2 and §3.3 is a variant of [`Command`] with typed arguments and is
//! encoded exactly as ARIA sends it: integer arguments as `3B`/`1B` + magnitude, OPEN, CLOSE
//! and CONFIG with int 1, two-byte commands packed into a signed word, strings with ARIA's
//! uncounted trailing NUL, SIM_SET_POSE's raw layout and SIM_CTRL's two-byte length.
//!
//! Two parsers go back from bytes:
//! * [`Command::parse`] is strict: it yields a typed variant only for the exact bytes that
//!   variant encodes to, and [`Command::Other`] for anything else, so
//!   `encode(parse(bytes)) == bytes` for every frame. Replay and verification use it.
//! * [`Command::parse_lenient`] reads arguments the way MobileSim does (wrong type bytes are
//!   positive, missing bytes are zero, arguments on argument-less commands are ignored). The
//!   simulator uses it, so it accepts what real clients send.
//!
//! Why one file: the command table (a macro over every command of protocol.md §6 with its id,
//! name and argument type) is one list by design, so a command is added in one place.

pub mod arg;
mod names;
mod sim;

use bytes::{Bytes, BytesMut};

pub use names::command_name;
pub use sim::SimCtrl;

use crate::error::EncodeError;
use crate::frame::FrameRef;
use crate::wire::FrameWriter;
use arg::{
    int_bytes, parse_int_lenient, parse_int_strict, parse_str_lenient, parse_str_strict,
    parse_uint_strict, split_word, two_bytes_word, uint_bytes, ARG_INT, ARG_STR, MAX_STR_LEN,
};

/// The argument of OPEN, CLOSE and CONFIG as ARIA sends them (`comInt(cmd, 1)`).
const ARIA_ONE: [u8; 3] = [ARG_INT, 1, 0];

macro_rules! define_commands {
    (
        unit { $( $uid:literal $uvar:ident $uname:literal $udoc:literal; )* }
        int { $( $iid:literal $ivar:ident $iname:literal $idoc:literal; )* }
        uint { $( $nid:literal $nvar:ident $nname:literal $ndoc:literal; )* }
        two { $( $tid:literal $tvar:ident $tname:literal $thi:ident $tlo:ident $tdoc:literal; )* }
        lrf { $( $lid:literal $lvar:ident $lname:literal $ldoc:literal; )* }
        string { $( $sid:literal $svar:ident $sname:literal $sdoc:literal; )* }
    ) => {
        /// A client command with typed arguments. See the module docs for encoding rules.
        #[derive(Debug, Clone, PartialEq, Eq, Hash, serde::Serialize)]
        #[serde(tag = "cmd", content = "arg")]
        pub enum Command {
            $( #[doc = $udoc] $uvar, )*
            $( #[doc = $idoc] $ivar(i16), )*
            $( #[doc = $ndoc] $nvar(u16), )*
            $( #[doc = $tdoc] $tvar { #[allow(missing_docs)] $thi: u8, #[allow(missing_docs)] $tlo: u8 }, )*
            $( #[doc = $ldoc] $lvar {
                /// The value (see the command's documentation).
                value: i16,
                /// Optional laser index byte that MobileSim accepts after the value.
                laser: Option<u8>,
            }, )*
            $( #[doc = $sdoc] $svar(ByteString), )*
            /// #1 OPEN as ARIA sends it (int 1): start the robot's servers and SIPs.
            Open,
            /// #2 CLOSE as ARIA sends it (int 1): stop the servers, end the session.
            Close,
            /// #18 CONFIG as ARIA sends it (int 1): request a CONFIG packet (0x20).
            Config,
            /// #4 ENABLE: motors on (1) or off (0).
            Enable(bool),
            /// #7 SETO without argument: reset the odometry origin to 0,0,0.
            SetO,
            /// #7 SETO with MobileSim's extension (`3B` + 3 × i16): set odometry to x, y (mm), θ (deg).
            SetOTo {
                /// mm
                x: i16,
                /// mm
                y: i16,
                /// degrees
                th: i16,
            },
            /// #32 VEL2: independent wheel velocities in Vel2Divisor units (20 mm/s on a P3-DX).
            Vel2 {
                /// Left wheel, sent in the high byte.
                left: i8,
                /// Right wheel, sent in the low byte.
                right: i8,
            },
            /// #224 SIM_SET_POSE: teleport the simulated robot's true pose (type byte 0, 3 × i32).
            SimSetPose {
                /// mm
                x: i32,
                /// mm
                y: i32,
                /// degrees
                th: i32,
            },
            /// #236 SIM_CTRL: simulator control operation (protocol.md §3.4).
            SimCtrl(SimCtrl),
            /// A command number this crate has no typed form for, or bytes that are not the
            /// canonical encoding of a typed form; re-encodes identically.
            Other {
                /// Command number.
                id: u8,
                /// Everything after the ID.
                raw: ByteString,
            },
        }

        impl Command {
            /// The command number.
            pub fn id(&self) -> u8 {
                match self {
                    $( Self::$uvar => $uid, )*
                    $( Self::$ivar(_) => $iid, )*
                    $( Self::$nvar(_) => $nid, )*
                    $( Self::$tvar { .. } => $tid, )*
                    $( Self::$lvar { .. } => $lid, )*
                    $( Self::$svar(_) => $sid, )*
                    Self::Open => 1,
                    Self::Close => 2,
                    Self::Config => 18,
                    Self::Enable(_) => 4,
                    Self::SetO | Self::SetOTo { .. } => 7,
                    Self::Vel2 { .. } => 32,
                    Self::SimSetPose { .. } => 224,
                    Self::SimCtrl(_) => 236,
                    Self::Other { id, .. } => *id,
                }
            }

            /// The name ARIA (or the ARCOS manual) gives this command.
            pub fn name(&self) -> &'static str {
                match self {
                    $( Self::$uvar => $uname, )*
                    $( Self::$ivar(_) => $iname, )*
                    $( Self::$nvar(_) => $nname, )*
                    $( Self::$tvar { .. } => $tname, )*
                    $( Self::$lvar { .. } => $lname, )*
                    $( Self::$svar(_) => $sname, )*
                    Self::Open => "OPEN",
                    Self::Close => "CLOSE",
                    Self::Config => "CONFIG",
                    Self::Enable(_) => "ENABLE",
                    Self::SetO | Self::SetOTo { .. } => "SETO",
                    Self::Vel2 { .. } => "VEL2",
                    Self::SimSetPose { .. } => "SIM_SET_POSE",
                    Self::SimCtrl(_) => "SIM_CTRL",
                    Self::Other { id, .. } => command_name(*id).unwrap_or("UNKNOWN"),
                }
            }

            /// Writes the argument bytes (everything after the ID).
            fn write_args(&self, w: &mut FrameWriter<'_>) -> Result<(), EncodeError> {
                match self {
                    $( Self::$uvar => {} )*
                    $( Self::$ivar(v) => { w.bytes(&int_bytes(*v)); } )*
                    $( Self::$nvar(v) => { w.bytes(&uint_bytes(*v)); } )*
                    $( Self::$tvar { $thi, $tlo } => { w.bytes(&int_bytes(two_bytes_word(*$thi, *$tlo))); } )*
                    $( Self::$lvar { value, laser } => {
                        w.bytes(&int_bytes(*value));
                        if let Some(l) = laser { w.u8(*l); }
                    } )*
                    $( Self::$svar(s) => { write_str(w, $sid, s)?; } )*
                    Self::Open | Self::Close | Self::Config => { w.bytes(&ARIA_ONE); }
                    Self::Enable(on) => { w.bytes(&int_bytes(i16::from(*on))); }
                    Self::SetO => {}
                    Self::SetOTo { x, y, th } => { w.u8(ARG_INT).i16(*x).i16(*y).i16(*th); }
                    Self::Vel2 { left, right } => {
                        w.bytes(&int_bytes(two_bytes_word(*left as u8, *right as u8)));
                    }
                    Self::SimSetPose { x, y, th } => { w.u8(0).i32(*x).i32(*y).i32(*th); }
                    Self::SimCtrl(op) => op.write(w),
                    Self::Other { raw, .. } => { w.bytes(raw); }
                }
                Ok(())
            }

            /// Strict parse of the generic groups: the typed variant whose encoding is exactly
            /// these bytes.
            fn parse_generic(id: u8, p: &[u8]) -> Option<Self> {
                match id {
                    $( $uid if p.is_empty() => Some(Self::$uvar), )*
                    $( $iid => parse_int_strict(p).map(Self::$ivar), )*
                    $( $nid => parse_uint_strict(p).map(Self::$nvar), )*
                    $( $tid => parse_int_strict(p).map(split_word).map(|($thi, $tlo)| Self::$tvar { $thi, $tlo }), )*
                    $( $lid => parse_lrf_strict(p).map(|(value, laser)| Self::$lvar { value, laser }), )*
                    $( $sid => parse_str_strict(p).map(|s| Self::$svar(ByteString::from(s))), )*
                    _ => None,
                }
            }

            /// One command of every generic variant, for round-trip tests.
            #[cfg(test)]
            pub(crate) fn generic_samples(v: i16, u: u16, hi: u8, lo: u8, s: &[u8], laser: Option<u8>) -> Vec<Self> {
                let _ = (v, u, hi, lo, s, laser);
                vec![
                    $( Self::$uvar, )*
                    $( Self::$ivar(v), )*
                    $( Self::$nvar(u), )*
                    $( Self::$tvar { $thi: hi, $tlo: lo }, )*
                    $( Self::$lvar { value: v, laser }, )*
                    $( Self::$svar(ByteString::from(s)), )*
                ]
            }

            /// MobileSim-style reading of the generic groups.
            fn parse_generic_lenient(id: u8, p: &[u8]) -> Option<Self> {
                match id {
                    $( $uid => Some(Self::$uvar), )*
                    $( $iid => Some(Self::$ivar(parse_int_lenient(p))), )*
                    $( $nid => Some(Self::$nvar(parse_int_lenient(p) as u16)), )*
                    $( $tid => {
                        let ($thi, $tlo) = split_word(parse_int_lenient(p));
                        Some(Self::$tvar { $thi, $tlo })
                    } )*
                    $( $lid => Some(Self::$lvar { value: parse_int_lenient(p), laser: p.get(3).copied() }), )*
                    $( $sid => Some(Self::$svar(ByteString::from(parse_str_lenient(p)))), )*
                    _ => None,
                }
            }
        }
    };
}

define_commands! {
    unit {
        0 Pulse "PULSE" "#0 PULSE: keep-alive. Identical bytes to SYNC0, which is what the handshake sends.";
        1 Sync1 "SYNC1" "#1 bare: SYNC1 of the handshake (the manual's argument-less OPEN has the same bytes).";
        2 Sync2 "SYNC2" "#2 bare: SYNC2 of the handshake; the robot answers with its identification.";
        29 Stop "STOP" "#29 STOP: stop, motors stay enabled.";
        55 EStop "ESTOP" "#55 ESTOP: emergency stop, overriding deceleration.";
        57 QStop "QSTOP" "#57: treated by MobileSim exactly like ESTOP.";
        64 Step "STEP" "#64 STEP: single-step the old simulator.";
        69 ResetSimToOrigin "RESETSIMTOORIGIN" "#69: old simulator reset (MobileSim only with --srisim-compat).";
        70 ArmInfo "ARM_INFO" "#70 ARM_INFO: request an ARMINFOpac.";
        72 ArmInit "ARM_INIT" "#72 ARM_INIT: warm-reset the arm.";
        73 ArmCheck "ARM_CHECK" "#73 ARM_CHECK: arm alive check.";
        76 ArmPark "ARM_PARK" "#76 ARM_PARK: home all joints and power off.";
        117 SkrMaint "SKRMAINT" "#117: Seekur maintenance mode.";
        119 SyskillRecenter "SYSKILL_RECENTER" "#119: Seekur.";
        120 RecenterWheels "RECENTERWHEELS" "#120: Seekur.";
        225 SimReset "SIM_RESET" "#225 SIM_RESET: true pose back to the start pose, odometry to 0,0,0.";
        253 Reset "POWERONLIKE_RESET" "#253: power-on-like reset of the controller.";
        255 Maintenance "MAINTENANCE" "#255: enter maintenance mode.";
    }
    int {
        5 SetA "SETA" "#5 SETA: translational acceleration (+) or deceleration (−), mm/s².";
        6 SetV "SETV" "#6 SETV: maximum translational velocity (also MOVE speed), mm/s.";
        8 Move "MOVE" "#8 MOVE: translate by ± mm at SETV speed.";
        9 Rotate "ROTATE" "#9 ROTATE: rotate at ± deg/s.";
        10 SetRv "SETRV" "#10 SETRV: maximum rotational velocity (also HEAD turn speed), deg/s.";
        11 Vel "VEL" "#11 VEL: translational velocity, mm/s (+ forward).";
        12 Head "HEAD" "#12 HEAD: turn to an absolute heading, degrees (odometric frame, + CCW).";
        13 DHead "DHEAD" "#13 DHEAD: turn relative to the current heading, degrees.";
        17 JoyInfo "JOYINFO" "#17 JOYINFO: joystick packets: 0 stop, 1 one, 2 continuous.";
        19 Encoder "ENCODER" "#19 ENCODER: encoder packets (0x90): 0 stop, 1 one, >1 continuous.";
        20 SetRvDir "SETRVDIR" "#20 SETRVDIR: max rot vel per direction (+ for the CCW limit, − for CW).";
        21 RVel "RVEL" "#21 RVEL: rotational velocity, deg/s (+ CCW).";
        22 DcHead "DCHEAD" "#22 DCHEAD: adjust heading relative to the last setpoint, degrees.";
        23 SetRa "SETRA" "#23 SETRA: rotational acceleration (+) or deceleration (−), deg/s².";
        26 ImuRequest "IMUREQUEST" "#26 IMUREQUEST: IMU packets 0/1/2.";
        28 Sonar "SONAR" "#28 SONAR: 1 enable / 0 disable all sonar (ARCOS: bits 1–3 select an array).";
        31 Timer "TIMER" "#31 TIMER: start the user input timer.";
        33 Gripper "GRIPPER" "#33 GRIPPER: gripper server command.";
        34 Kick "KICK" "#34 KICK: pulse digital output OD0 for n ms.";
        35 AdSel "ADSEL" "#35 ADSEL: select the analog port reported in the SIP (MobileSim: old LRF enable, 2 = extended).";
        36 GripperVal "GRIPPERVAL" "#36 GRIPPERVAL: gripper value (MobileSim: old LRF start angle).";
        37 GripperPacRequest "GRIPPERPACREQUEST" "#37 GRIPPERPACREQUEST: gripper packets (MobileSim: old LRF end angle).";
        40 IoRequest "IOREQUEST" "#40 IOREQUEST: IO packets (0xF0): 0 stop, 1 one, >1 continuous.";
        44 BumpStall "BUMPSTALL" "#44 BUMPSTALL: stall on bump: 0 never, 1 front, 2 rear, 3 both.";
        45 Tcm2 "TCM2" "#45 TCM2: compass mode (0 off, 1 heading in SIP, 2 one packet, 3 continuous, 4–7 calibration).";
        47 JoyDrive "JOYDRIVE" "#47 JOYDRIVE: 1 allow joystick driving while a client is connected.";
        49 MovingBlink "MOVINGBLINK" "#49 MOVINGBLINK: blink lamp before moving.";
        50 HostBaud "HOSTBAUD" "#50 HOSTBAUD: HOST port baud: 0=9600 1=19200 2=38400 3=57600 4=115200.";
        51 Aux1Baud "AUX1BAUD" "#51 AUX1BAUD: same codes as HOSTBAUD.";
        52 Aux2Baud "AUX2BAUD" "#52 AUX2BAUD.";
        53 Aux3Baud "AUX3BAUD" "#53 AUX3BAUD.";
        56 EStall "ESTALL" "#56 ESTALL: 1 = MOTORS button off causes a stall.";
        58 Gyro "GYRO" "#58 GYRO: gyro packets or controller gyro enable.";
        61 GetAux3 "GETAUX3" "#61 GETAUX3: request bytes from AUX3 (old simulator: LOADPARAM).";
        62 BatteryInfo "BATTERYINFO" "#62 BATTERYINFO: battery packets 0/1/2 (old simulator: exit).";
        65 CalComp "CALCOMP" "#65 CALCOMP: compass calibration.";
        67 GetAux2 "GETAUX2" "#67 GETAUX2: request bytes from AUX2.";
        68 Charge "CHARGE" "#68 CHARGE: 0 release / 1 deploy autocharge docking.";
        71 ArmStatus "ARM_STATUS" "#71 ARM_STATUS: ARMpac 0/1/>1.";
        74 ArmPower "ARM_POWER" "#74 ARM_POWER: arm servo power 0/1.";
        75 ArmHome "ARM_HOME" "#75 ARM_HOME: joint 1–6 home, >6 all.";
        79 ArmStop "ARM_STOP" "#79 ARM_STOP: stop joint 1–6 or 255 all.";
        80 ArmAutoPark "ARM_AUTOPARK" "#80 ARM_AUTOPARK: autopark timer, s.";
        81 ArmGripPark "ARM_GRIPPARK" "#81 ARM_GRIPPARK: gripper park timer, s.";
        82 RotKp "ROTKP" "#82 ROTKP: working rotation P gain.";
        83 RotKv "ROTKV" "#83 ROTKV: working rotation V gain.";
        84 RotKi "ROTKI" "#84 ROTKI: working rotation I gain.";
        85 TransKp "TRANSKP" "#85 TRANSKP: working translation P gain.";
        86 TransKv "TRANSKV" "#86 TRANSKV: working translation V gain.";
        87 TransKi "TRANSKI" "#87 TRANSKI: working translation I gain.";
        88 RevCount "REVCOUNT" "#88 REVCOUNT: working differential encoder count.";
        89 DriftFactor "DRIFTFACTOR" "#89 DRIFTFACTOR: working drift factor.";
        90 Sound "SOUND" "#90 SOUND: play sound n.";
        91 Playlist "PLAYLIST" "#91 PLAYLIST: request sound names.";
        92 SoundTog "SOUNDTOG" "#92 SOUNDTOG: 0 mute / 1 enable.";
        93 TicksMm "TICKSMM" "#93 TICKSMM: working encoder ticks per mm.";
        95 PowerPc "POWER_PC" "#95 POWER_PC.";
        96 PowerLrf "POWER_LRF" "#96 POWER_LRF.";
        97 Power5V "POWER_5V" "#97 POWER_5V.";
        98 Power12V "POWER_12V" "#98 POWER_12V (also POWER_24V).";
        110 LatVel "LATVEL" "#110 LATVEL: lateral velocity, mm/s.";
        113 LatAccel "LATACCEL" "#113 LATACCEL: lateral acceleration (+) / deceleration (−).";
        123 AccelInfo "ACCELINFO" "#123 ACCELINFO: accelerometer packets.";
        124 TorqueInfo "TORQUEINFO" "#124 TORQUEINFO: torque packets.";
        125 PowerAuxPc "POWER_AUX_PC" "#125 POWER_AUX_PC.";
        126 PowerTouchscreen "POWER_TOUCHSCREEN" "#126 POWER_TOUCHSCREEN.";
        127 PowerPtz "POWER_PTZ" "#127 POWER_PTZ.";
        128 PowerAudio "POWER_AUDIO" "#128 POWER_AUDIO.";
        129 PowerLrf2 "POWER_LRF2" "#129 POWER_LRF2.";
        149 HeadingInfo "HEADINGINFO" "#149 HEADINGINFO: heading packets.";
        150 RotVelClosedLoopEnable "ROTVEL_CLOSEDLOOP_ENABLE" "#150: 0/1.";
        237 SimStat "SIM_STAT" "#237 SIM_STAT: 0 stop, 1 one SIMSTAT now, 2 one before every SIP.";
        239 SimExit "SIM_EXIT" "#239 SIM_EXIT: the simulator exits with this code.";
        250 BatTest "BATTEST" "#250 BATTEST: fake battery voltage, decivolts (0 = real).";
        251 DigTempTest "DIGTEMPTEST" "#251 DIGTEMPTEST: fake digital temperature.";
        252 AnTempTest "ANTEMPTEST" "#252 ANTEMPTEST: fake analog temperature, °C.";
    }
    uint {
        38 GyroCalCw "GYROCALCW" "#38 GYROCALCW: gyro CW calibration (MobileSim: old LRF increment, 1/100 deg).";
        39 GyroCalCcw "GYROCALCCW" "#39 GYROCALCCW: gyro CCW calibration.";
        43 GetAux "GETAUX" "#43 GETAUX: request 1–200 bytes from AUX1; 0 flushes.";
        48 SonarCycle "SONARCYCLE" "#48 SONARCYCLE: sonar cycle time, ms.";
    }
    two {
        30 DigOut "DIGOUT" mask states "#30 DIGOUT: high byte = mask of outputs to change, low byte = new states.";
        41 PtuPos "PTUPOS" port pulse "#41 PTUPOS: RC servo: high byte = port, low byte = pulse width (100 µs units).";
        77 ArmPos "ARM_POS" joint position "#77 ARM_POS: joint, position.";
        78 ArmSpeed "ARM_SPEED" joint ms_per_step "#78 ARM_SPEED: joint, ms per step.";
        116 SeekurPdb "SEEKURPDB" port on "#116 SEEKURPDB: Seekur PDB port on/off.";
    }
    lrf {
        230 SimLrfEnable "SIM_LRF_ENABLE" "#230 SIM_LRF_ENABLE: 0 off, 1 normal (0x60), 2 extended (0x61) laser packets.";
        231 SimLrfSetFovStart "SIM_LRF_SET_FOV_START" "#231 SIM_LRF_SET_FOV_START: degrees (normally −90).";
        232 SimLrfSetFovEnd "SIM_LRF_SET_FOV_END" "#232 SIM_LRF_SET_FOV_END: degrees (normally 90).";
        233 SimLrfSetRes "SIM_LRF_SET_RES" "#233 SIM_LRF_SET_RES: hundredths of a degree.";
    }
    string {
        3 Polling "POLLING" "#3 POLLING: sonar polling sequence (empty disables all sonar).";
        15 Say "SAY" "#15 SAY: up to 20 (duration, tone) byte pairs.";
        42 Tty2 "TTY2" "#42 TTY2: send a string out the AUX1 serial port.";
        59 LcdWrite "LCDWRITE" "#59 LCDWRITE: column, row, clear flag, then up to 20 chars.";
        60 Tty4 "TTY4" "#60 TTY4: send a string out AUX3.";
        63 LoadWorld "LOADWORLD" "#63 LOADWORLD: old simulator.";
        66 Tty3 "TTY3" "#66 TTY3: send a string out AUX2.";
        238 SimMessage "SIM_MESSAGE" "#238 SIM_MESSAGE: log or display a message in the simulator.";
    }
}

impl Command {
    /// Appends the command's frame to `dst`, exactly as ARIA would send it.
    pub fn encode(&self, dst: &mut BytesMut) -> Result<(), EncodeError> {
        let mut w = FrameWriter::new(dst, self.id());
        match self.write_args(&mut w) {
            Ok(()) => w.finish(),
            Err(e) => {
                w.abandon();
                Err(e)
            }
        }
    }

    /// The command's frame as bytes.
    pub fn to_bytes(&self) -> Result<Bytes, EncodeError> {
        let mut b = BytesMut::with_capacity(16);
        self.encode(&mut b)?;
        Ok(b.freeze())
    }

    /// Strict parse: the typed variant whose exact encoding this frame is, else
    /// [`Command::Other`]. Never fails.
    pub fn parse(frame: FrameRef<'_>) -> Command {
        let (id, p) = (frame.id, frame.payload);
        let typed = match id {
            1 if p == ARIA_ONE => Some(Self::Open),
            2 if p == ARIA_ONE => Some(Self::Close),
            18 if p == ARIA_ONE => Some(Self::Config),
            4 => match parse_int_strict(p) {
                Some(0) => Some(Self::Enable(false)),
                Some(1) => Some(Self::Enable(true)),
                _ => None,
            },
            7 => match p {
                [] => Some(Self::SetO),
                [ARG_INT, x0, x1, y0, y1, t0, t1] => Some(Self::SetOTo {
                    x: i16::from_le_bytes([*x0, *x1]),
                    y: i16::from_le_bytes([*y0, *y1]),
                    th: i16::from_le_bytes([*t0, *t1]),
                }),
                _ => None,
            },
            32 => parse_int_strict(p).map(|w| {
                let (hi, lo) = split_word(w);
                Self::Vel2 {
                    left: hi as i8,
                    right: lo as i8,
                }
            }),
            224 => match p {
                [0, rest @ ..] => match rest.as_chunks::<4>() {
                    ([x, y, th], []) => Some(Self::SimSetPose {
                        x: i32::from_le_bytes(*x),
                        y: i32::from_le_bytes(*y),
                        th: i32::from_le_bytes(*th),
                    }),
                    _ => None,
                },
                _ => None,
            },
            236 => SimCtrl::parse_strict(p).map(Self::SimCtrl),
            _ => Self::parse_generic(id, p),
        };
        typed.unwrap_or_else(|| Self::Other {
            id,
            raw: ByteString::from(p),
        })
    }

    /// MobileSim-style parse, for servers: known commands always get their typed variant,
    /// with arguments read leniently. Unknown numbers are [`Command::Other`].
    pub fn parse_lenient(frame: FrameRef<'_>) -> Command {
        let strict = Self::parse(frame);
        if !matches!(strict, Self::Other { .. }) {
            return strict;
        }
        let (id, p) = (frame.id, frame.payload);
        let lenient = match id {
            // Whatever the argument, these mean the same to a robot after the handshake.
            1 => Some(Self::Open),
            2 => Some(Self::Close),
            18 => Some(Self::Config),
            4 => Some(Self::Enable(parse_int_lenient(p) != 0)),
            7 => match p {
                [ARG_INT, ..] if p.len() >= 7 => {
                    let v = |i: usize| {
                        i16::from_le_bytes([
                            p.get(i).copied().unwrap_or(0),
                            p.get(i + 1).copied().unwrap_or(0),
                        ])
                    };
                    Some(Self::SetOTo {
                        x: v(1),
                        y: v(3),
                        th: v(5),
                    })
                }
                _ => Some(Self::SetO),
            },
            32 => {
                let (hi, lo) = split_word(parse_int_lenient(p));
                Some(Self::Vel2 {
                    left: hi as i8,
                    right: lo as i8,
                })
            }
            224 => {
                let v = |i: usize| {
                    let mut b = [0u8; 4];
                    for (k, slot) in b.iter_mut().enumerate() {
                        *slot = p.get(i + k).copied().unwrap_or(0);
                    }
                    i32::from_le_bytes(b)
                };
                Some(Self::SimSetPose {
                    x: v(1),
                    y: v(5),
                    th: v(9),
                })
            }
            236 => SimCtrl::parse_lenient(p).map(Self::SimCtrl),
            _ => Self::parse_generic_lenient(id, p),
        };
        lenient.unwrap_or(strict)
    }

    /// Whether this command changes how the robot moves (used by keep-alive logic).
    pub fn is_motion(&self) -> bool {
        matches!(
            self,
            Self::Vel(_)
                | Self::RVel(_)
                | Self::Vel2 { .. }
                | Self::Head(_)
                | Self::DHead(_)
                | Self::Move(_)
                | Self::Rotate(_)
                | Self::Stop
                | Self::EStop
                | Self::LatVel(_)
        )
    }
}

fn write_str(w: &mut FrameWriter<'_>, id: u8, s: &[u8]) -> Result<(), EncodeError> {
    if s.len() > MAX_STR_LEN {
        return Err(EncodeError::StringTooLong {
            id,
            len: s.len(),
            max: MAX_STR_LEN,
        });
    }
    w.u8(ARG_STR).u8(s.len() as u8).bytes(s).u8(0);
    Ok(())
}

fn parse_lrf_strict(p: &[u8]) -> Option<(i16, Option<u8>)> {
    match p {
        [a, b, c] => parse_int_strict(&[*a, *b, *c]).map(|v| (v, None)),
        [a, b, c, l] => parse_int_strict(&[*a, *b, *c]).map(|v| (v, Some(*l))),
        _ => None,
    }
}

/// Bytes of a string argument or raw payload. Shown (and serialised) as text when they are
/// printable, so logs stay readable; the bytes themselves are kept exactly.
#[derive(Clone, PartialEq, Eq, Hash, Default)]
pub struct ByteString(pub Vec<u8>);

impl From<&[u8]> for ByteString {
    fn from(b: &[u8]) -> Self {
        Self(b.to_vec())
    }
}

impl From<&str> for ByteString {
    fn from(s: &str) -> Self {
        Self(s.as_bytes().to_vec())
    }
}

impl std::ops::Deref for ByteString {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        &self.0
    }
}

impl std::fmt::Debug for ByteString {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "b\"{}\"", self.0.escape_ascii())
    }
}

impl std::fmt::Display for ByteString {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0.escape_ascii())
    }
}

impl serde::Serialize for ByteString {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&self.0.escape_ascii())
    }
}

#[cfg(test)]
mod tests;
