use super::*;
use proptest::prelude::*;

fn bytes(c: &Command) -> Vec<u8> {
    c.to_bytes().unwrap().to_vec()
}

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

fn parse_bytes(b: &[u8]) -> Command {
    let (frames, stats) = crate::frame::decode_all(b);
    assert_eq!(stats.frames, 1, "one frame in {b:02x?}");
    Command::parse(frames[0].as_ref())
}

/// Every worked example of protocol.md §1.9 (client side), encode and decode.
#[test]
fn golden_bytes_of_protocol_md_1_9() {
    let cases: Vec<(Command, &str)> = vec![
        (Command::Pulse, "FA FB 03 00 00 00"),
        (Command::Sync1, "FA FB 03 01 00 01"),
        (Command::Sync2, "FA FB 03 02 00 02"),
        (Command::Open, "FA FB 06 01 3B 01 00 02 3B"),
        (Command::Close, "FA FB 06 02 3B 01 00 03 3B"),
        (Command::Enable(true), "FA FB 06 04 3B 01 00 05 3B"),
        (Command::Enable(false), "FA FB 06 04 3B 00 00 04 3B"),
        (Command::Vel(200), "FA FB 06 0B 3B C8 00 D3 3B"),
        (Command::Vel(-200), "FA FB 06 0B 1B C8 00 D3 1B"),
        (Command::RVel(-15), "FA FB 06 15 1B 0F 00 24 1B"),
        (Command::Head(90), "FA FB 06 0C 3B 5A 00 66 3B"),
        (Command::SetA(-300), "FA FB 06 05 1B 2C 01 31 1C"),
        (Command::Sonar(1), "FA FB 06 1C 3B 01 00 1D 3B"),
        (Command::Config, "FA FB 06 12 3B 01 00 13 3B"),
        (Command::SetO, "FA FB 03 07 00 07"),
        (Command::SimStat(2), "FA FB 06 ED 3B 02 00 EF 3B"),
        (
            Command::Tty2(ByteString::from("ABC")),
            "FA FB 09 2A 2B 03 41 42 43 00 6F AF",
        ),
        (
            Command::SimMessage(ByteString::from("Hi")),
            "FA FB 08 EE 2B 02 48 69 00 59 73",
        ),
        (
            Command::Vel2 { left: -5, right: 5 },
            "FA FB 06 20 1B FB 04 1B 1F",
        ),
        (
            Command::SimSetPose {
                x: 1000,
                y: -500,
                th: 90,
            },
            "FA FB 10 E0 00 E8 03 00 00 0C FE FF FF 5A 00 00 00 2F 00",
        ),
    ];
    for (cmd, wire) in cases {
        let expected = hex(wire);
        assert_eq!(bytes(&cmd), expected, "encoding {cmd:?}");
        assert_eq!(parse_bytes(&expected), cmd, "parsing {wire}");
    }
}

/// Commands seen in the real captures, byte for byte.
#[test]
fn golden_bytes_from_captures() {
    let cases: Vec<(Command, &str)> = vec![
        (Command::BatteryInfo(1), "fa fb 06 3e 3b 01 00 3f 3b"),
        (Command::SetV(3000), "fa fb 06 06 3b b8 0b be 46"),
        (Command::SetA(300), "fa fb 06 05 3b 2c 01 31 3c"),
        (Command::SetRv(150), "fa fb 06 0a 3b 96 00 a0 3b"),
        (Command::SetRa(100), "fa fb 06 17 3b 64 00 7b 3b"),
        (Command::SetRa(-100), "fa fb 06 17 1b 64 00 7b 1b"),
        (Command::Encoder(2), "fa fb 06 13 3b 02 00 15 3b"),
        (Command::IoRequest(2), "fa fb 06 28 3b 02 00 2a 3b"),
        (Command::SimStat(1), "fa fb 06 ed 3b 01 00 ee 3b"),
        (
            Command::SimMessage(ByteString::from("hello_from_aria")),
            "fa fb 15 ee 2b 0f 68 65 6c 6c 6f 5f 66 72 6f 6d 5f 61 72 69 61 00 d9 75",
        ),
        (
            Command::SimSetPose {
                x: 1000,
                y: -500,
                th: 45,
            },
            "fa fb 10 e0 00 e8 03 00 00 0c fe ff ff 2d 00 00 00 02 00",
        ),
    ];
    for (cmd, wire) in cases {
        let expected = hex(wire);
        assert_eq!(bytes(&cmd), expected, "encoding {cmd:?}");
        assert_eq!(parse_bytes(&expected), cmd, "parsing {wire}");
    }
}

#[test]
fn bare_config_is_other_strictly_and_config_leniently() {
    // testMobileSim sends CONFIG with no argument.
    let f = FrameRef {
        id: 18,
        payload: &[],
    };
    assert_eq!(
        Command::parse(f),
        Command::Other {
            id: 18,
            raw: ByteString::default()
        }
    );
    assert_eq!(Command::parse(f).name(), "CONFIG");
    assert_eq!(Command::parse_lenient(f), Command::Config);
}

#[test]
fn lenient_reads_like_mobilesim() {
    let l = |id, p: &[u8]| Command::parse_lenient(FrameRef { id, payload: p });
    assert_eq!(l(11, &[0x3B, 0x10]), Command::Vel(0x10));
    assert_eq!(l(11, &[0x99, 0x10, 0x00]), Command::Vel(0x10));
    assert_eq!(l(11, &[]), Command::Vel(0));
    assert_eq!(l(1, &[]), Command::Sync1);
    assert_eq!(l(1, &[0x3B, 0, 0]), Command::Open);
    assert_eq!(l(4, &[0x3B, 2, 0]), Command::Enable(true));
    assert_eq!(l(0, &[0x3B, 5, 0]), Command::Pulse);
    assert_eq!(
        l(238, &[0x2B, 9, b'a', b'b']),
        Command::SimMessage(ByteString::from("ab"))
    );
    assert_eq!(
        l(200, &[1, 2]),
        Command::Other {
            id: 200,
            raw: ByteString::from(&[1u8, 2][..])
        }
    );
}

#[test]
fn sim_ctrl_forms() {
    let load = Command::SimCtrl(SimCtrl::LoadMap {
        path: ByteString::from("box.map"),
    });
    let b = bytes(&load);
    // FA FB, count, EC, 3B, op 01 00, len 07 00, "box.map", checksum
    assert_eq!(&b[3..10], &[0xEC, 0x3B, 0x01, 0x00, 0x07, 0x00, b'b']);
    assert_eq!(parse_bytes(&b), load);
    let info = Command::SimCtrl(SimCtrl::RequestSimInfo);
    assert_eq!(parse_bytes(&bytes(&info)), info);
}

#[test]
fn string_limits() {
    let long = Command::Tty2(ByteString(vec![b'x'; 200]));
    assert!(matches!(
        long.to_bytes(),
        Err(EncodeError::StringTooLong {
            id: 42,
            len: 200,
            ..
        })
    ));
    // 199 characters are within ARIA's string limit but make a 208-byte frame, one more
    // than MobileSim accepts, so the encoder refuses it too.
    let over = Command::Tty2(ByteString(vec![b'x'; 199]));
    assert!(matches!(
        over.to_bytes(),
        Err(EncodeError::TooLong { len: 208, .. })
    ));
    let ok = Command::Tty2(ByteString(vec![b'x'; 198]));
    assert_eq!(bytes(&ok).len(), 207);
    assert_eq!(parse_bytes(&bytes(&ok)), ok);
}

fn custom_samples(v: i16, hi: u8, lo: u8, big: i32, s: &[u8]) -> Vec<Command> {
    let nonul: Vec<u8> = s.iter().copied().filter(|b| *b != 0).collect();
    vec![
        Command::Open,
        Command::Close,
        Command::Config,
        Command::Enable(v & 1 == 1),
        Command::SetO,
        Command::SetOTo {
            x: v,
            y: v.wrapping_mul(3),
            th: v.wrapping_add(7),
        },
        Command::Vel2 {
            left: hi as i8,
            right: lo as i8,
        },
        Command::SimSetPose {
            x: big,
            y: big.wrapping_neg(),
            th: big / 7,
        },
        Command::SimCtrl(SimCtrl::LoadMap {
            path: ByteString(nonul.clone()),
        }),
        Command::SimCtrl(SimCtrl::MasterLoadMap {
            path: ByteString(nonul.clone()),
        }),
        Command::SimCtrl(SimCtrl::ClearMasterMap),
        Command::SimCtrl(SimCtrl::RotateLogs),
        Command::SimCtrl(SimCtrl::LogState { message: None }),
        Command::SimCtrl(SimCtrl::LogState {
            message: Some(ByteString(nonul)),
        }),
        Command::SimCtrl(SimCtrl::RequestSimInfo),
        Command::SimCtrl(SimCtrl::Ghost),
    ]
}

proptest! {
    /// encode then parse gives back every typed command.
    #[test]
    fn typed_commands_round_trip(
        v in any::<i16>(), u in any::<u16>(), hi in any::<u8>(), lo in any::<u8>(),
        big in any::<i32>(), s in proptest::collection::vec(any::<u8>(), 0..=150),
        laser in proptest::option::of(any::<u8>()),
    ) {
        let mut all = Command::generic_samples(v, u, hi, lo, &s, laser);
        all.extend(custom_samples(v, hi, lo, big, &s));
        for c in all {
            let b = c.to_bytes().unwrap();
            let (frames, _) = crate::frame::decode_all(&b);
            prop_assert_eq!(frames.len(), 1);
            prop_assert_eq!(frames[0].id, c.id());
            prop_assert_eq!(&Command::parse(frames[0].as_ref()), &c);
            prop_assert_eq!(&Command::parse_lenient(frames[0].as_ref()), &c);
        }
    }

    /// parse then encode gives back the exact bytes of any frame.
    #[test]
    fn any_frame_reencodes_identically(id in any::<u8>(), payload in proptest::collection::vec(any::<u8>(), 0..=200)) {
        let mut wire = BytesMut::new();
        crate::frame::encode_frame(id, &payload, &mut wire).unwrap();
        let f = FrameRef { id, payload: &payload };
        let c = Command::parse(f);
        prop_assert_eq!(c.to_bytes().unwrap(), wire.freeze());
        // The lenient parser never panics and keeps the ID.
        prop_assert_eq!(Command::parse_lenient(f).id(), id);
    }

    /// Payloads that are canonical argument forms parse to typed commands (not Other) for
    /// every command number that has a typed form of that shape.
    #[test]
    fn canonical_int_arguments_are_typed(v in any::<i16>()) {
        for id in [5u8, 6, 8, 9, 10, 11, 12, 13, 19, 21, 23, 28, 40, 50, 237, 239, 250] {
            let c = Command::parse(FrameRef { id, payload: &arg::int_bytes(v) });
            prop_assert!(!matches!(c, Command::Other { .. }), "{} {:?}", id, c);
        }
    }
}
