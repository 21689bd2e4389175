use super::*;
use crate::frame::decode_all;
use proptest::prelude::*;

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

fn parse_one(bytes: &[u8]) -> ServerPacket {
    let (frames, stats) = decode_all(bytes);
    assert_eq!((stats.frames, stats.bad_checksum), (1, 0), "{bytes:02x?}");
    ServerPacket::parse(frames[0].as_ref()).unwrap()
}

const SYNC2_REPLY: &str = "FA FB 1A 02 4D 6F 62 69 6C 65 53 69 6D 00 50 69 6F 6E 65 65 72 00 \
                           70 33 64 78 00 93 45";

/// The worked SIP of protocol.md §1.9: p3dx at x=1000, y=500, θ=90°, two sonar readings.
const WORKED_SIP: &str = "FA FB 2C 32 0D 08 06 04 FF 03 00 00 00 00 82 00 00 00 00 1F 00 00 02 \
                          03 DC 05 04 88 13 00 00 00 FF FF 82 00 00 00 00 00 00 00 00 81 00 74 0A";

const MOBILESIM_CONFIG: &str = "FA FB 7B 20 50 69 6F 6E 65 65 72 00 70 33 64 78 00 53 49 4D 00 00 \
    0F 27 0F 27 0F 27 0F 27 90 01 4D 6F 62 69 6C 65 53 69 6D 00 64 00 00 00 00 01 00 01 00 00 00 \
    00 D0 07 00 00 00 00 00 00 00 00 00 96 00 B8 0B 64 00 64 00 00 00 00 00 00 00 2C 01 2C 01 00 \
    00 00 00 00 00 00 00 00 00 02 00 00 00 00 00 00 00 00 00 53 2E 30 00 00 00 00 00 00 0F 27 0F \
    27 B8 0B 2C 01 2C 01 00 00 48 F7";

#[test]
fn sync2_reply_golden() {
    let id = RobotId {
        name: "MobileSim".into(),
        class: "Pioneer".into(),
        subclass: "p3dx".into(),
    };
    let wire = hex(SYNC2_REPLY);
    assert_eq!(ServerPacket::RobotId(id.clone()).to_bytes().unwrap(), wire);
    assert_eq!(parse_one(&wire), ServerPacket::RobotId(id));
}

#[test]
fn sync_echoes() {
    assert_eq!(
        parse_one(&hex("FA FB 03 00 00 00")),
        ServerPacket::SyncEcho(0)
    );
    assert_eq!(
        parse_one(&hex("FA FB 03 01 00 01")),
        ServerPacket::SyncEcho(1)
    );
    assert_eq!(
        ServerPacket::SyncEcho(1).to_bytes().unwrap(),
        hex("FA FB 03 01 00 01")
    );
}

#[test]
fn worked_sip_golden() {
    let wire = hex(WORKED_SIP);
    let ServerPacket::Sip(sip) = parse_one(&wire) else {
        panic!("not a SIP")
    };
    assert!(!sip.moving);
    assert_eq!((sip.x_raw, sip.y_raw, sip.th_raw), (0x080D, 0x0406, 0x03FF));
    assert_eq!((sip.left_vel_raw, sip.right_vel_raw), (0, 0));
    assert_eq!(sip.battery_dv, 130);
    assert_eq!(sip.stall_bumpers, 0);
    assert_eq!(sip.flags, 0x001F);
    assert!(sip.motors_enabled() && sip.sonar_enabled());
    assert_eq!(sip.sonar_arrays(), 0x0F);
    assert_eq!(sip.compass_raw, 0);
    assert_eq!(
        sip.sonar.as_slice(),
        &[
            SonarReading {
                number: 3,
                range_raw: 1500
            },
            SonarReading {
                number: 4,
                range_raw: 5000
            }
        ]
    );
    let expected_tail = SipTail::mobilesim(130, 0xFF, 0);
    assert_eq!(sip.tail, expected_tail);
    // Encoding the decoded value gives the same bytes back.
    assert_eq!(ServerPacket::Sip(sip).to_bytes().unwrap(), wire);
}

#[test]
fn sip_bit_accessors() {
    use sip::stall_bits::*;
    let sip = Sip {
        stall_bumpers: LEFT_STALL | front_segment(0) | front_segment(4) | rear_segment(2),
        flags: 0x0021,
        ..Sip::default()
    };
    assert!(sip.left_stalled() && !sip.right_stalled());
    assert_eq!(sip.front_bumpers(), 0b1_0001);
    assert_eq!(sip.rear_bumpers(), 0b100);
    assert!(sip.estop_pressed() && sip.motors_enabled() && !sip.sonar_enabled());
}

#[test]
fn sip_sonar_count_is_clamped_to_the_payload() {
    // Fixed part with SONAR_COUNT = 200 but only one reading and no tail.
    let mut payload = vec![0u8; 18];
    payload.push(200);
    payload.extend_from_slice(&[5, 0x10, 0x00]);
    let sip = Sip::parse(0x32, &payload).unwrap();
    assert_eq!(sip.sonar.len(), 1);
    assert_eq!(sip.tail, SipTail::default());
}

#[test]
fn short_sip_is_a_typed_error() {
    let err = Sip::parse(0x32, &[1, 2, 3]).unwrap_err();
    assert_eq!(
        err,
        ParseError::Short {
            id: 0x32,
            packet: "SIP",
            field: "YPOS",
            needed: 2,
            available: 1
        }
    );
    assert_eq!(
        err.to_string(),
        "packet 0x32 (SIP): field YPOS needs 2 byte(s) but only 1 remain"
    );
}

#[test]
fn mobilesim_config_golden() {
    let wire = hex(MOBILESIM_CONFIG);
    let ServerPacket::Config(cfg) = parse_one(&wire) else {
        panic!("not CONFIG")
    };
    assert_eq!(cfg, ConfigPacket::mobilesim("Pioneer", "p3dx", "MobileSim"));
    assert_eq!(cfg.fields_present, 57);
    assert_eq!(cfg.high_temp_shutdown_c, -128);
    assert_eq!(ServerPacket::Config(cfg).to_bytes().unwrap(), wire);
}

#[test]
fn short_config_keeps_aria_defaults() {
    let full = ConfigPacket::mobilesim("Pioneer", "p3dx", "MobileSim").to_owned();
    let mut b = BytesMut::new();
    full.encode(&mut b).unwrap();
    // Cut the packet after SERNUM ("SIM\0") and re-frame it.
    let payload = &b[4..4 + "Pioneer\0p3dx\0SIM\0".len()];
    let cfg = ConfigPacket::parse(payload).unwrap();
    assert_eq!(cfg.fields_present, 3);
    assert_eq!(cfg.serial_number, "SIM");
    assert_eq!(cfg.watchdog_ms, 0);
    assert_eq!(cfg.high_temp_shutdown_c, -128);
    // A u16 cut in half reads its missing byte as zero.
    let mut half = payload.to_vec();
    half.extend_from_slice(&[0, 0x0F]);
    let cfg = ConfigPacket::parse(&half).unwrap();
    assert_eq!((cfg.fields_present, cfg.rot_vel_top), (5, 0x0F));
}

#[test]
fn simstat_from_capture() {
    // testMobileSim's SIMSTAT reply (AMRISim, robot at the origin, no georeference).
    let wire = hex(
        "fa fb 3b 62 00 00 04 00 00 00 64 00 64 00 64 00 00 00 00 00 00 00 00 00 00 00 00 00 \
         00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 ff ff ff ff 00 00 00 00 00 00 00 00 00 \
         00 00 00 63 2e",
    );
    let ServerPacket::SimStat(s) = parse_one(&wire) else {
        panic!("not SIMSTAT")
    };
    assert_eq!(s.flags, SimStat::FLAG_ODOM_ERROR);
    assert_eq!(
        (s.sim_interval_ms, s.real_interval_ms, s.last_interval_ms),
        (100, 100, 100)
    );
    assert_eq!(s.gps_quality, -1);
    assert_eq!(ServerPacket::SimStat(s).to_bytes().unwrap(), wire);
}

#[test]
fn unknown_and_reset() {
    assert_eq!(
        parse_one(&hex("FA FB 04 77 01 77 01")),
        ServerPacket::Unknown {
            id: 0x77,
            payload: (&[1u8][..]).into()
        }
    );
    let reset = parse_one(&hex("FA FB 03 FF 00 FF"));
    assert!(matches!(reset, ServerPacket::Reset { id: 0xFF, .. }));
}

fn arb_string() -> impl Strategy<Value = String> {
    "[ -~]{0,12}"
}

fn arb_sip() -> impl Strategy<Value = Sip> {
    let fixed = (
        any::<bool>(),
        any::<(u16, u16, i16, i16, i16)>(),
        any::<(u8, u16, i16, u16, u8)>(),
    );
    let sonar = proptest::collection::vec(any::<(u8, u16)>(), 0..=32);
    let tail = (
        0usize..=11,
        any::<(SipIoTuple, u16, u8, i16, u16, i16, i8, i8, u32, u32)>(),
    );
    (fixed, sonar, tail).prop_map(|((moving, a, b), sonar, (n, t))| {
        let io = SipIo {
            grip_state: t.0 .0,
            an_port: t.0 .1,
            analog: t.0 .2,
            dig_in: t.0 .3,
            dig_out: t.0 .4,
        };
        let present = |k: usize| n > k;
        Sip {
            moving,
            x_raw: a.0,
            y_raw: a.1,
            th_raw: a.2,
            left_vel_raw: a.3,
            right_vel_raw: a.4,
            battery_dv: b.0,
            stall_bumpers: b.1,
            control_raw: b.2,
            flags: b.3,
            compass_raw: b.4,
            sonar: sonar
                .into_iter()
                .map(|(number, range_raw)| SonarReading { number, range_raw })
                .collect(),
            tail: SipTail {
                io: present(0).then_some(io),
                battery_x10: present(1).then_some(t.1),
                charge_state: present(2).then_some(t.2),
                rot_vel_raw: present(3).then_some(t.3),
                fault_flags: present(4).then_some(t.4),
                lat_vel_raw: present(5).then_some(t.5),
                temperature_c: present(6).then_some(t.6),
                state_of_charge: present(7).then_some(t.7),
                uc_time_us: present(8).then_some(t.8),
                flags3: present(9).then_some(t.9),
            },
        }
    })
}

type SipIoTuple = (u8, u8, u8, u8, u8);

fn arb_config() -> impl Strategy<Value = ConfigPacket> {
    (
        arb_string(),
        arb_string(),
        any::<(i16, u16, u8, i8, u32)>(),
        0u8..=config::FIELD_COUNT,
    )
        .prop_map(|(name, version, (a, b, c, d, e), n)| {
            ConfigPacket {
                robot_type: "Pioneer".into(),
                subtype: name.clone(),
                name,
                version,
                rot_vel_top: a,
                watchdog_ms: b,
                autobaud: c,
                high_temp_shutdown_c: d,
                config_flags: e,
                bootloader_version: "b1".into(),
                gyro_fw_version: a,
                ..ConfigPacket::default()
            }
            .with_fields(n)
        })
}

fn arb_packet() -> impl Strategy<Value = ServerPacket> {
    prop_oneof![
        (0u8..=1).prop_map(ServerPacket::SyncEcho),
        (arb_string(), arb_string(), arb_string()).prop_map(|(name, class, subclass)| {
            ServerPacket::RobotId(RobotId {
                name,
                class,
                subclass,
            })
        }),
        arb_sip().prop_map(ServerPacket::Sip),
        arb_config().prop_map(ServerPacket::Config),
        any::<(i32, i32)>().prop_map(|(l, r)| ServerPacket::Encoder(EncoderPacket {
            left_ticks: l,
            right_ticks: r
        })),
        (
            proptest::collection::vec(any::<u8>(), 0..8),
            proptest::collection::vec(any::<u8>(), 0..8),
            proptest::collection::vec(any::<u16>(), 0..8)
        )
            .prop_map(
                |(digital_in, digital_out, analog_raw)| ServerPacket::Io(IoPacket {
                    digital_in,
                    digital_out,
                    analog_raw
                })
            ),
        proptest::collection::vec(any::<(i16, u8)>(), 0..20).prop_map(|s| ServerPacket::Gyro(
            GyroPacket {
                samples: s
                    .into_iter()
                    .map(|(rate_raw, temperature_raw)| GyroSample {
                        rate_raw,
                        temperature_raw
                    })
                    .collect()
            }
        )),
        (any::<[i16; 9]>(), any::<(u8, u8)>()).prop_map(|(t, (h, v))| {
            ServerPacket::Tcm2(Tcm2Packet {
                heading_x10: t[0],
                pitch_x10: t[1],
                roll_x10: t[2],
                x_mag_x100: t[3],
                y_mag_x100: t[4],
                z_mag_x100: t[5],
                temperature_x10: t[6],
                error: t[7],
                cal_h: h,
                cal_v: v,
                cal_m_x100: t[8],
            })
        }),
        any::<(u8, u8, u8)>().prop_map(|(a, b, c)| ServerPacket::Gripper(GripperPacket {
            gripper_type: a,
            switches: b,
            grasp_time: c
        })),
        any::<(u8, u8, u16, u16, u16)>().prop_map(|(a, b, x, y, t)| ServerPacket::Joystick(
            JoystickPacket {
                button1: a,
                button2: b,
                x,
                y,
                throttle: t
            }
        )),
        (
            prop_oneof![Just(0xB0u8), Just(0xB8), Just(0xC8)],
            proptest::collection::vec(any::<u8>(), 0..40)
        )
            .prop_map(|(id, d)| ServerPacket::SerAux {
                id,
                data: crate::ByteString(d)
            }),
        (
            arb_string(),
            any::<[i32; 13]>(),
            any::<(u32, u16, u16, u16)>()
        )
            .prop_map(|(s, v, (f, a, b, c))| ServerPacket::SimStat(SimStat {
                legacy1: s,
                legacy2: String::new(),
                flags: f,
                sim_interval_ms: a,
                real_interval_ms: b,
                last_interval_ms: c,
                true_x_mm: v[0],
                true_y_mm: v[1],
                true_z_mm: v[2],
                true_th_deg: v[3],
                lat_e7: v[4],
                lon_e7: v[5],
                alt_cm: v[6],
                gps_quality: v[7],
                odom_err_x_e7: v[8],
                odom_err_y_e7: v[9],
                odom_err_th_e7: v[10],
            })),
        (
            arb_string(),
            any::<u32>(),
            proptest::collection::vec((arb_string(), any::<u8>(), any::<u32>()), 0..4)
        )
            .prop_map(|(v, f, d)| ServerPacket::SimInfo(SimInfo {
                app_name: "MobileSim".into(),
                version: v,
                flags: f,
                devices: d
                    .into_iter()
                    .map(|(name, index, status)| SimDevice {
                        name,
                        kind: "laser".into(),
                        index,
                        status
                    })
                    .collect(),
            })),
        (any::<u8>(), any::<i8>(), arb_string()).prop_map(|(user, loaded, filename)| {
            ServerPacket::SimMapChanged(SimMapChanged {
                user,
                loaded,
                filename,
            })
        }),
        (
            any::<(i16, i16, i16, u16, u16)>(),
            proptest::collection::vec(any::<u16>(), 0..=32)
        )
            .prop_map(
                |((x, y, th, total, first), r)| ServerPacket::Laser(LaserPacket {
                    x_mm: x,
                    y_mm: y,
                    th_deg: th,
                    total,
                    first,
                    ranges_mm: r
                })
            ),
        (
            any::<(u16, u16, u8, u8)>(),
            proptest::collection::vec(any::<(u16, u8)>(), 0..=32)
        )
            .prop_map(|((total, first, li, fl), r)| ServerPacket::LaserExt(
                LaserExtPacket {
                    total,
                    first,
                    readings: r
                        .into_iter()
                        .map(|(range_mm, reflectance)| LaserReading {
                            range_mm,
                            reflectance
                        })
                        .collect(),
                    laser_index: li,
                    flags: fl
                }
            )),
        (
            prop_oneof![Just(0xFEu8), Just(0xFF)],
            proptest::collection::vec(any::<u8>(), 0..8)
        )
            .prop_map(|(id, d)| ServerPacket::Reset {
                id,
                data: crate::ByteString(d)
            }),
    ]
}

proptest! {
    /// encode then parse gives back every server packet.
    #[test]
    fn server_packets_round_trip(p in arb_packet()) {
        let bytes = p.to_bytes().unwrap();
        let (frames, stats) = decode_all(&bytes);
        prop_assert_eq!(stats.frames, 1);
        prop_assert_eq!(frames[0].id, p.id());
        prop_assert_eq!(ServerPacket::parse(frames[0].as_ref()).unwrap(), p);
    }

    /// Any payload under any ID parses to a value or a typed error, never a panic, and
    /// whatever parses re-encodes to something that parses to the same value.
    #[test]
    fn arbitrary_payloads_never_panic(id in any::<u8>(), payload in proptest::collection::vec(any::<u8>(), 0..=200)) {
        if let Ok(p) = ServerPacket::parse(FrameRef { id, payload: &payload }) {
            if let Ok(b) = p.to_bytes() {
                let (frames, _) = decode_all(&b);
                prop_assert_eq!(ServerPacket::parse(frames[0].as_ref()).unwrap(), p);
            }
        }
    }
}
