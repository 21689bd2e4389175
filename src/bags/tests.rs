//! Hostile and hand-made bags: clear errors, counted skips, never a panic.

use std::path::PathBuf;

use super::ros1_msgs::encode;
use super::*;
use crate::ros2::msgs;

fn temp(name: &str, bytes: &[u8]) -> PathBuf {
    let p = std::env::temp_dir().join(format!("p3d-bags-unit-{}-{name}", std::process::id()));
    std::fs::write(&p, bytes).unwrap();
    p
}

fn field(out: &mut Vec<u8>, name: &str, val: &[u8]) {
    out.extend_from_slice(&((name.len() + 1 + val.len()) as u32).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.push(b'=');
    out.extend_from_slice(val);
}

fn record(out: &mut Vec<u8>, header: &[u8], data: &[u8]) {
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(header);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

fn connection(id: u32, topic: &str, ty: &str) -> Vec<u8> {
    let mut h = Vec::new();
    field(&mut h, "op", &[0x07]);
    field(&mut h, "conn", &id.to_le_bytes());
    field(&mut h, "topic", topic.as_bytes());
    let mut d = Vec::new();
    field(&mut d, "topic", topic.as_bytes());
    field(&mut d, "type", ty.as_bytes());
    field(&mut d, "md5sum", &[b'0'; 32]);
    field(&mut d, "message_definition", b"");
    let mut out = Vec::new();
    record(&mut out, &h, &d);
    out
}

/// A minimal ROS 1 bag (format 2.0, one uncompressed chunk): `conns` are (topic, type),
/// `msgs` are (connection, time ns, bytes).
fn ros1_bag(conns: &[(&str, &str)], msgs: &[(u32, u64, Vec<u8>)]) -> Vec<u8> {
    let mut chunk = Vec::new();
    for (i, (topic, ty)) in conns.iter().enumerate() {
        chunk.extend(connection(i as u32, topic, ty));
    }
    for (conn, t, data) in msgs {
        let mut h = Vec::new();
        field(&mut h, "op", &[0x02]);
        field(&mut h, "conn", &conn.to_le_bytes());
        let mut time = ((t / 1_000_000_000) as u32).to_le_bytes().to_vec();
        time.extend_from_slice(&((t % 1_000_000_000) as u32).to_le_bytes());
        field(&mut h, "time", &time);
        record(&mut chunk, &h, data);
    }
    let mut body = Vec::new();
    let mut h = Vec::new();
    field(&mut h, "op", &[0x05]);
    field(&mut h, "compression", b"none");
    field(&mut h, "size", &(chunk.len() as u32).to_le_bytes());
    record(&mut body, &h, &chunk);
    // Bag header record padded to 4096 bytes, as rosbag writes it.
    let header_fixed = ROS1_MAGIC.len() + 4096;
    let index_pos = (header_fixed + body.len()) as u64;
    let mut out = ROS1_MAGIC.to_vec();
    let mut bh = Vec::new();
    field(&mut bh, "op", &[0x03]);
    field(&mut bh, "index_pos", &index_pos.to_le_bytes());
    field(&mut bh, "conn_count", &(conns.len() as u32).to_le_bytes());
    field(&mut bh, "chunk_count", &1u32.to_le_bytes());
    let pad = 4096 - 8 - bh.len();
    record(&mut out, &bh, &vec![b' '; pad]);
    assert_eq!(out.len(), header_fixed);
    out.extend(body);
    for (i, (topic, ty)) in conns.iter().enumerate() {
        out.extend(connection(i as u32, topic, ty));
    }
    out
}

fn rosaria_ros1(n: usize) -> Vec<u8> {
    let mut msgs = Vec::new();
    for k in 0..n {
        let t = 1_000_000_000 + k as u64 * 100_000_000;
        msgs.push((0, t, encode::odometry(k as f64 * 0.01, 0.0, 0.0)));
        msgs.push((1, t + 1000, encode::point_cloud(&[[0.2, 0.1, 0.0]; 16])));
    }
    ros1_bag(
        &[
            ("/RosAria/pose", "nav_msgs/Odometry"),
            ("/RosAria/sonar", "sensor_msgs/PointCloud"),
        ],
        &msgs,
    )
}

#[test]
fn a_hand_made_ros1_bag_reads() {
    let p = temp("ok.bag", &rosaria_ros1(5));
    let (msgs, stats) = read(&p, &Topics::default()).unwrap();
    assert_eq!(msgs.len(), 10);
    assert_eq!(stats, ReadStats::default());
    assert!(matches!(msgs[2].payload, Payload::Pose { x_m, .. } if (x_m - 0.01).abs() < 1e-12));
}

#[test]
fn truncated_ros1_bags_are_errors_at_every_length() {
    let bag = rosaria_ros1(3);
    // The index section (the connection records again) ends the file: a cut inside it
    // leaves every message readable, and the connections are in the chunk too.
    let index_len = connection(0, "/RosAria/pose", "nav_msgs/Odometry").len()
        + connection(1, "/RosAria/sonar", "sensor_msgs/PointCloud").len();
    for n in (0..bag.len()).step_by(7) {
        let p = temp("trunc.bag", &bag[..n]);
        match read(&p, &Topics::default()) {
            Err(
                BagError::Malformed { .. } | BagError::NotABag { .. } | BagError::NoPose { .. },
            ) => {}
            Ok((msgs, _)) if n >= bag.len() - index_len => assert_eq!(msgs.len(), 6),
            other => panic!("cut at {n}: {other:?}"),
        }
    }
}

#[test]
fn wrong_magic_sqlite_and_old_bags_say_what_they_are() {
    let p = temp("x.bag", b"hello, world, this is not a bag");
    assert!(matches!(
        read(&p, &Topics::default()),
        Err(BagError::NotABag { .. })
    ));
    let p = temp("x.db3", b"SQLite format 3\0rest");
    let e = read(&p, &Topics::default()).unwrap_err();
    assert!(e.to_string().contains("ros2 bag convert"), "{e}");
    let p = temp("old.bag", b"#ROSBAG V1.2\nxxxx");
    assert!(matches!(
        read(&p, &Topics::default()),
        Err(BagError::OldRos1 { .. })
    ));
}

#[test]
fn a_rosaria_topic_of_another_type_is_an_error_and_other_topics_are_counted() {
    let bag = ros1_bag(
        &[
            ("/RosAria/pose", "geometry_msgs/PoseStamped"),
            ("/chatter", "std_msgs/String"),
        ],
        &[(1, 5, vec![0; 8])],
    );
    let e = read(&temp("type.bag", &bag), &Topics::default()).unwrap_err();
    assert!(
        e.to_string().contains(
            "/RosAria/pose has type geometry_msgs/PoseStamped, expected nav_msgs/Odometry"
        ),
        "{e}"
    );
    let bag = ros1_bag(
        &[
            ("/RosAria/pose", "nav_msgs/Odometry"),
            ("/chatter", "std_msgs/String"),
        ],
        &[
            (1, 5, vec![0; 8]),
            (0, 6, encode::odometry(0.0, 0.0, 0.0)),
            (0, 7, vec![1, 2]),
        ],
    );
    let (msgs, stats) = read(&temp("other.bag", &bag), &Topics::default()).unwrap();
    assert_eq!(msgs.len(), 1);
    assert_eq!((stats.other_topics, stats.undecodable), (1, 1));
}

#[test]
fn missing_pose_is_an_error_naming_the_topics_there() {
    let bag = ros1_bag(
        &[("/robot/pose", "nav_msgs/Odometry")],
        &[(0, 6, encode::odometry(0.0, 0.0, 0.0))],
    );
    let p = temp("nopose.bag", &bag);
    let e = read(&p, &Topics::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("no /RosAria/pose messages (topics in the bag: /robot/pose)"),
        "{e}"
    );
    // With the right prefix it reads.
    assert!(read(&p, &Topics::with_prefix("robot")).is_ok());
}

#[test]
fn out_of_order_messages_are_counted_and_sorted() {
    let bag = ros1_bag(
        &[("/RosAria/pose", "nav_msgs/Odometry")],
        &[
            (0, 300, encode::odometry(0.3, 0.0, 0.0)),
            (0, 100, encode::odometry(0.1, 0.0, 0.0)),
            (0, 200, encode::odometry(0.2, 0.0, 0.0)),
        ],
    );
    let (msgs, stats) = read(&temp("order.bag", &bag), &Topics::default()).unwrap();
    assert_eq!(stats.out_of_order, 2);
    let t: Vec<u64> = msgs.iter().map(|m| m.log_time_ns).collect();
    assert_eq!(t, [100, 200, 300]);
}

fn mcap_bag(pose_type: &str, n: usize) -> Vec<u8> {
    let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let schema = w.add_schema(pose_type, "ros2msg", b"").unwrap();
    let ch = w
        .add_channel(schema, "/RosAria/pose", "cdr", &Default::default())
        .unwrap();
    for k in 0..n {
        let o = msgs::Odometry {
            pose: msgs::Pose::planar(k as f64, 0.0, 0.5),
            ..Default::default()
        };
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: k as u32,
            log_time: 1_000 + k as u64,
            publish_time: 1_000 + k as u64,
        };
        w.write_to_known_channel(&header, &o.encode()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[test]
fn mcap_reads_and_truncated_mcap_is_an_error_at_every_length() {
    let bag = mcap_bag("nav_msgs/msg/Odometry", 20);
    let (msgs, _) = read(&temp("ok.mcap", &bag), &Topics::default()).unwrap();
    assert_eq!(msgs.len(), 20);
    assert!(
        matches!(msgs[3].payload, Payload::Pose { x_m, yaw, .. } if x_m == 3.0 && (yaw - 0.5).abs() < 1e-12)
    );
    for n in (0..bag.len()).step_by(5) {
        let p = temp("trunc.mcap", &bag[..n]);
        match read(&p, &Topics::default()) {
            Err(
                BagError::Malformed { .. } | BagError::NotABag { .. } | BagError::NoPose { .. },
            ) => {}
            other => panic!("cut at {n}: {other:?}"),
        }
    }
    let e = read(
        &temp("type.mcap", &mcap_bag("std_msgs/msg/String", 1)),
        &Topics::default(),
    )
    .unwrap_err();
    assert!(matches!(e, BagError::WrongType { .. }), "{e}");
}
