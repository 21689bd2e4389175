use super::*;

#[test]
fn twist_golden_bytes() {
    let t = Twist {
        linear: Vector3 {
            x: 0.5,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: -1.0,
        },
    };
    #[rustfmt::skip]
    let want: [u8; 52] = [
        0x00, 0x01, 0x00, 0x00,                         // CDR_LE encapsulation
        0, 0, 0, 0, 0, 0, 0xe0, 0x3f,                   // linear.x 0.5
        0, 0, 0, 0, 0, 0, 0, 0,                         // linear.y 0
        0, 0, 0, 0, 0, 0, 0, 0,                         // linear.z 0
        0, 0, 0, 0, 0, 0, 0, 0,                         // angular.x 0
        0, 0, 0, 0, 0, 0, 0, 0,                         // angular.y 0
        0, 0, 0, 0, 0, 0, 0xf0, 0xbf,                   // angular.z -1.0
    ];
    assert_eq!(t.encode(), want);
    assert_eq!(Twist::decode(&want).unwrap(), t);
    assert!(Twist::decode(&want[..51]).is_err());
}

#[test]
fn small_messages_golden_bytes() {
    // Float64 12.5 V: header, then the double at body offset 0 (no padding).
    assert_eq!(
        encode_float64(12.5),
        [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0x29, 0x40]
    );
    assert_eq!(decode_float64(&encode_float64(12.5)).unwrap(), 12.5);
    assert_eq!(encode_bool(true), [0, 1, 0, 0, 1]);
    assert!(decode_bool(&[0, 1, 0, 0, 1]).unwrap());
    assert_eq!(encode_empty(), [0, 1, 0, 0, 0]);
    let b = BumperState {
        header: Header {
            stamp: Time { sec: 2, nanosec: 3 },
            frame_id: "bf".into(),
        },
        front_bumpers: vec![false, true],
        rear_bumpers: vec![],
    };
    #[rustfmt::skip]
    let want = [
        0, 1, 0, 0,             // encapsulation
        2, 0, 0, 0,             // stamp.sec
        3, 0, 0, 0,             // stamp.nanosec
        3, 0, 0, 0,             // frame_id length with NUL
        b'b', b'f', 0,          // "bf\0"
        0,                      // pad to 4 (body offset 15 -> 16)
        2, 0, 0, 0,             // front_bumpers count
        0, 1,                   // false, true
        0, 0,                   // pad to 4
        0, 0, 0, 0,             // rear_bumpers count 0
    ];
    assert_eq!(b.encode(), want);
    assert_eq!(BumperState::decode(&want).unwrap(), b);
}

fn header(frame: &str) -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        },
        frame_id: frame.into(),
    }
}

#[test]
fn round_trips() {
    let o = Odometry {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        pose: Pose::planar(1.5, -2.0, 0.75),
        twist: Twist {
            linear: Vector3 {
                x: 0.3,
                ..Default::default()
            },
            angular: Vector3 {
                z: 0.1,
                ..Default::default()
            },
        },
    };
    let b = o.encode();
    // header 4+4+4+5 -> 17, pad 3 -> 20, "base_link\0" 4+10 -> 34, pad to 40, then
    // 7 + 36 + 6 + 36 doubles.
    assert_eq!(b.len(), 4 + 40 + 8 * (7 + 36 + 6 + 36));
    assert_eq!(Odometry::decode(&b).unwrap(), o);
    assert!((o.pose.orientation.yaw() - 0.75).abs() < 1e-12);

    let tf = TfMessage {
        transforms: vec![TransformStamped {
            header: header("odom"),
            child_frame_id: "base_link".into(),
            translation: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 0.0,
            },
            rotation: Quaternion::from_yaw(-0.5),
        }],
    };
    assert_eq!(TfMessage::decode(&tf.encode()).unwrap(), tf);

    let pc = PointCloud {
        header: header("sonar_frame"),
        points: vec![[0.1, 0.2, 0.0], [1.0, -1.0, 0.0]],
    };
    assert_eq!(PointCloud::decode(&pc.encode()).unwrap(), pc);
    let pc2 = PointCloud2Xyz {
        header: pc.header.clone(),
        points: pc.points.clone(),
    };
    assert_eq!(PointCloud2Xyz::decode(&pc2.encode()).unwrap(), pc2);

    let g = OccupancyGrid {
        header: header("map"),
        map_load_time: Time { sec: 5, nanosec: 0 },
        resolution: 0.05,
        width: 3,
        height: 2,
        origin: Pose::planar(-1.0, -0.5, 0.0),
        data: vec![-1, 0, 100, 50, -1, 0],
    };
    assert_eq!(OccupancyGrid::decode(&g.encode()).unwrap(), g);
}

#[test]
fn truncated_payloads_are_errors_at_every_length() {
    let o = Odometry {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        ..Default::default()
    }
    .encode();
    for n in 0..o.len() {
        assert!(Odometry::decode(&o[..n]).is_err(), "{n}");
    }
}
