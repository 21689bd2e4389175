//! The ROS 2 bridge end to end, on loopback only: the simulator, an in-process p3d client,
//! the bridge on a Zenoh peer listening on 127.0.0.1, and a Zenoh peer in the test that
//! connects to it (multicast and gossip scouting off: no packet leaves 127.0.0.1). Real
//! time: the simulator runs at speed 1, SIPs every 100 ms.

mod ros2_support;
use ros2_support::{free_port, key, tokens};

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use p3d::client::{ClientConfig, Robot};
use p3d::ros2::attachment::{Attachment, ATTACHMENT_LEN};
use p3d::ros2::msgs::{
    self, BumperState, OccupancyGrid, Odometry, PointCloud, PointCloud2Xyz, Pose, TfMessage, Time,
    Twist, Vector3,
};
use p3d::ros2::{BridgeConfig, Ros2Session, ZenohOptions};
use p3d_sim::odometry_error::OdometryErrorMode;
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};
use tokio::sync::watch;
use zenoh::bytes::ZBytes;

const ODOM_HASH: &str = "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0";
const TWIST_HASH: &str = "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a";

/// Samples per topic: (payload, attachment).
type Got = HashMap<String, Vec<(Vec<u8>, Vec<u8>)>>;

struct Rig {
    sim: Simulator,
    idx: p3d_sim::core::RobotIndex,
    robot: Robot,
    bridge: Ros2Session,
    peer: zenoh::Session,
    map_tx: watch::Sender<Option<Arc<OccupancyGrid>>>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<Result<p3d::ros2::BridgeStats, p3d::ros2::Ros2Error>>,
}

async fn rig() -> Rig {
    let cfg = SimConfig {
        odometry_error: OdometryErrorMode::None,
        ..SimConfig::default()
    };
    let world = World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap());
    let sim = Simulator::start(cfg, world);
    let idx = sim.add_robot(SessionKind::MobileSim);
    let s = sim.clone();
    let connector = p3d::transport::FnConnector::new("in-process simulator", None, move || {
        let link = s.connect_in_process(Some(idx));
        async move { Ok(link) }
    });
    let robot = Robot::connect_with(connector, ClientConfig::default(), None)
        .await
        .unwrap();
    let port = free_port();
    let listen = format!("tcp/127.0.0.1:{port}");
    let bridge = Ros2Session::open(&ZenohOptions::loopback(&[&listen], &[]))
        .await
        .unwrap();
    let (map_tx, map_rx) = watch::channel(None);
    let cfg = BridgeConfig::new("RosAria", 0, robot.info().params.sonar.clone());
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let (b, h) = (bridge.clone(), robot.handle());
    let task = tokio::spawn(async move {
        p3d::ros2::run(&b, h, cfg, map_rx, async move {
            let _ = stop_rx.await;
        })
        .await
    });
    let peer_cfg = ZenohOptions::loopback(&["tcp/127.0.0.1:0"], &[&listen])
        .config()
        .unwrap();
    let peer = zenoh::open(peer_cfg).await.unwrap();
    Rig {
        sim,
        idx,
        robot,
        bridge,
        peer,
        map_tx,
        stop: Some(stop_tx),
        task,
    }
}

impl Rig {
    fn sim_pose_vel(&self) -> (f64, f64, f64, f64, bool) {
        self.sim.with_core(|c| {
            let r = c.robot(self.idx).unwrap();
            let (v, _) = r.drive.velocities();
            (r.odo.x, r.odo.y, r.odo.th, v, r.drive.motors_enabled())
        })
    }

    async fn finish(mut self) -> p3d::ros2::BridgeStats {
        let _ = self.stop.take().unwrap().send(());
        let stats = self.task.await.unwrap().unwrap();
        self.peer.close().await.unwrap();
        self.bridge.close().await;
        self.robot.disconnect().await.unwrap();
        self.sim.shutdown().await;
        stats
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_bridge_speaks_rmw_zenoh() {
    let rig = rig().await;
    let zid = rig.bridge.zid();

    // Liveliness: the node, 8 publishers, 1 subscription, 2 services, as rmw_zenoh names them.
    let keys = tokens(&rig.peer, 12, Duration::from_secs(10)).await;
    assert_eq!(keys.len(), 12, "{keys:#?}");
    let node = format!("@ros2_lv/0/{zid}/0/0/NN/%/%/RosAria");
    assert!(keys.contains(&node), "{keys:#?}");
    let pose_tok = keys
        .iter()
        .find(|k| k.contains("/MP/") && k.contains("%RosAria%pose/"))
        .unwrap();
    let parts: Vec<&str> = pose_tok.split('/').collect();
    assert_eq!(parts.len(), 13, "{pose_tok}");
    assert_eq!(&parts[..4], ["@ros2_lv", "0", zid.as_str(), "0"]);
    assert!(parts[4].parse::<usize>().unwrap() > 0);
    assert_eq!(
        &parts[5..],
        [
            "MP",
            "%",
            "%",
            "RosAria",
            "%RosAria%pose",
            "nav_msgs::msg::dds_::Odometry_",
            ODOM_HASH,
            "::,1000:,:,:,,"
        ]
    );
    let expect = [
        "MP/%/%/RosAria/%tf/tf2_msgs::msg::dds_::TFMessage_/".to_string(),
        "MP/%/%/RosAria/%RosAria%motors_state/std_msgs::msg::dds_::Bool_/".to_string(),
        "MP/%/%/RosAria/%RosAria%map/nav_msgs::msg::dds_::OccupancyGrid_/".to_string(),
        format!("MS/%/%/RosAria/%RosAria%cmd_vel/geometry_msgs::msg::dds_::Twist_/{TWIST_HASH}/::,1:,:,:,,"),
        "SS/%/%/RosAria/%RosAria%enable_motors/std_srvs::srv::dds_::Empty_/".to_string(),
        "SS/%/%/RosAria/%RosAria%disable_motors/std_srvs::srv::dds_::Empty_/".to_string(),
    ];
    for e in &expect {
        assert!(
            keys.iter().any(|k| k.contains(e.as_str())),
            "{e} not in {keys:#?}"
        );
    }
    assert!(keys
        .iter()
        .any(|k| k.contains("%motors_state/") && k.ends_with("/:1:,5:,:,:,,")));
    assert!(keys
        .iter()
        .any(|k| k.contains("%map/") && k.ends_with("/:1:,1:,:,:,,")));

    // Every topic, decoded, against the simulator.
    let topics = [
        ("pose", msgs::Odometry::TYPE),
        ("sonar", PointCloud::TYPE),
        ("sonar_pointcloud2", PointCloud2Xyz::TYPE),
        ("bumper_state", BumperState::TYPE),
        ("battery_voltage", "std_msgs/msg/Float64"),
        ("motors_state", "std_msgs/msg/Bool"),
    ];
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<(String, Vec<u8>, Vec<u8>)>();
    let mut subs = Vec::new();
    let mut keys_to_topic = HashMap::new();
    for (topic, ty) in topics {
        keys_to_topic.insert(key("RosAria", topic, ty), topic.to_owned());
    }
    let tf_key = format!(
        "0/tf/tf2_msgs::msg::dds_::TFMessage_/{}",
        p3d::ros2::type_hash::type_hash(TfMessage::TYPE).unwrap()
    );
    keys_to_topic.insert(tf_key, "/tf".to_owned());
    for k in keys_to_topic.keys() {
        let tx = tx.clone();
        let name = keys_to_topic[k].clone();
        subs.push(
            rig.peer
                .declare_subscriber(k.clone())
                .callback(move |s| {
                    let att = s
                        .attachment()
                        .map(|a| a.to_bytes().to_vec())
                        .unwrap_or_default();
                    let _ = tx.send((name.clone(), s.payload().to_bytes().to_vec(), att));
                })
                .await
                .unwrap(),
        );
    }
    let mut got: Got = HashMap::new();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    let mut next = async |got: &mut Got| {
        let (name, payload, att) = tokio::time::timeout_at(deadline, rx.recv())
            .await
            .expect("the topics within 10 s")
            .unwrap();
        got.entry(name.clone()).or_default().push((payload, att));
        name
    };
    while got.len() < 6 {
        next(&mut got).await;
    }
    // motors_state is published when it changes (latched, as RosAria's): toggle it.
    rig.robot.disable_motors().await.unwrap();
    let last_motors = |got: &Got| {
        got.get("motors_state")
            .and_then(|v| v.last())
            .map(|(p, _)| msgs::decode_bool(p).unwrap())
    };
    while last_motors(&got) != Some(false) {
        next(&mut got).await;
    }
    rig.robot.enable_motors().await.unwrap();
    while last_motors(&got) != Some(true) {
        next(&mut got).await;
    }
    // Two more SIPs, so that sequence numbers can be compared.
    let until = tokio::time::Instant::now() + Duration::from_millis(300);
    while let Ok(Some((name, payload, att))) = tokio::time::timeout_at(until, rx.recv()).await {
        got.entry(name).or_default().push((payload, att));
    }
    let (x, y, th, _, motors) = rig.sim_pose_vel();
    let state = rig.robot.snapshot();
    for (name, samples) in &got {
        let mut last = 0;
        for (_, att) in samples {
            assert_eq!(att.len(), ATTACHMENT_LEN, "{name}");
            let a = Attachment::decode(att).unwrap();
            assert!(
                a.sequence_number > last,
                "{name}: sequence numbers increase"
            );
            last = a.sequence_number;
            assert!(a.source_timestamp > 1_600_000_000_000_000_000);
        }
    }
    let newest = |t: &str| &got[t].last().unwrap().0;
    let o = Odometry::decode(newest("pose")).unwrap();
    assert_eq!(o.header.frame_id, "odom");
    assert_eq!(o.child_frame_id, "base_link");
    // The robot stands still: the simulator's odometry is the published pose.
    assert!(
        (o.pose.position.x - x / 1000.0).abs() < 0.002,
        "{o:?} vs {x}"
    );
    assert!((o.pose.position.y - y / 1000.0).abs() < 0.002);
    assert!((o.pose.orientation.yaw() - th).abs() < 0.01);
    let tf = TfMessage::decode(newest("/tf")).unwrap();
    assert_eq!(tf.transforms[0].header.frame_id, "odom");
    assert_eq!(tf.transforms[0].child_frame_id, "base_link");
    assert!((tf.transforms[0].translation.x - x / 1000.0).abs() < 0.002);
    let cloud = PointCloud::decode(newest("sonar")).unwrap();
    assert_eq!(cloud.header.frame_id, "sonar_frame");
    let cloud2 = PointCloud2Xyz::decode(newest("sonar_pointcloud2")).unwrap();
    assert_eq!(cloud2.points, cloud.points);
    let expected = p3d::ros2::convert::sonar_points(&state, &rig.robot.info().params.sonar);
    assert!(!cloud.points.is_empty());
    assert_eq!(cloud.points.len(), expected.len());
    // Each echo is a wall of the 10 m box seen from the middle: 0.2-6 m from the robot.
    for p in &cloud.points {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        assert!(r > 0.1 && r < 7.5, "{p:?}");
    }
    let b = BumperState::decode(newest("bumper_state")).unwrap();
    assert_eq!(b.header.frame_id, "bumpers_frame");
    assert_eq!(
        b.front_bumpers.len(),
        usize::from(state.bumpers.front_segments)
    );
    assert!(b.front_bumpers.iter().chain(&b.rear_bumpers).all(|p| !p));
    let v = msgs::decode_float64(newest("battery_voltage")).unwrap();
    let sim_v = rig
        .sim
        .with_core(|c| f64::from(c.robot(rig.idx).unwrap().battery_dv) / 10.0);
    assert!((v - sim_v).abs() < 0.11, "{v} vs {sim_v}");
    let m: Vec<bool> = got["motors_state"]
        .iter()
        .map(|(p, _)| msgs::decode_bool(p).unwrap())
        .collect();
    // (The first SIP's `true` may have come after our subscriber was up.)
    assert!(m.ends_with(&[false, true]), "{m:?}");
    assert!(motors);

    // A Twist drives the robot; when the commands stop, the watchdog stops it.
    let cmd = rig
        .peer
        .declare_publisher(key("RosAria", "cmd_vel", Twist::TYPE))
        .await
        .unwrap();
    let (x0, ..) = rig.sim_pose_vel();
    let twist = Twist {
        linear: Vector3 {
            x: 0.3,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3::default(),
    };
    for seq in 1..=12 {
        let att = Attachment {
            sequence_number: seq,
            source_timestamp: p3d::ros2::attachment::now_ns(),
            gid: [7; 16],
        };
        cmd.put(twist.encode())
            .attachment(ZBytes::from(att.encode().to_vec()))
            .await
            .unwrap();
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let (x1, _, _, v1, _) = rig.sim_pose_vel();
    assert!(v1 > 250.0, "driving at {v1} mm/s");
    assert!(x1 - x0 > 150.0, "moved {} mm", x1 - x0);
    // 0.6 s without a command, then the deceleration.
    let stopped = tokio::time::Instant::now();
    loop {
        let (.., v, _) = rig.sim_pose_vel();
        if v.abs() < 1.0 {
            break;
        }
        assert!(
            stopped.elapsed() < Duration::from_secs(3),
            "still at {v} mm/s"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(
        stopped.elapsed() >= Duration::from_millis(400),
        "stopped before the timeout"
    );

    // disable_motors as a ROS 2 client calls it: a query with rmw_zenoh's attachment.
    let srv = key("RosAria", "disable_motors", "std_srvs/srv/Empty");
    let req = Attachment {
        sequence_number: 42,
        source_timestamp: p3d::ros2::attachment::now_ns(),
        gid: [9; 16],
    };
    let replies = rig
        .peer
        .get(srv)
        .payload(msgs::encode_empty())
        .attachment(ZBytes::from(req.encode().to_vec()))
        .await
        .unwrap();
    let reply = tokio::time::timeout(Duration::from_secs(5), replies.recv_async())
        .await
        .unwrap()
        .unwrap();
    let sample = reply.result().unwrap();
    assert_eq!(
        sample.payload().to_bytes().as_ref(),
        &msgs::encode_empty()[..]
    );
    let a = Attachment::decode(&sample.attachment().unwrap().to_bytes()).unwrap();
    assert_eq!((a.sequence_number, a.gid), (42, [9; 16]));
    let deadline = tokio::time::Instant::now() + Duration::from_secs(3);
    while rig.sim_pose_vel().4 {
        assert!(tokio::time::Instant::now() < deadline, "motors still on");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    // map: a grid handed to the bridge is published, and kept for late joiners
    // (TRANSIENT_LOCAL through the advanced publisher's cache, as rmw_zenoh).
    let grid = OccupancyGrid {
        header: msgs::Header {
            stamp: Time::now(),
            frame_id: "map".into(),
        },
        map_load_time: Time::now(),
        resolution: 0.1,
        width: 4,
        height: 2,
        origin: Pose::planar(-0.2, -0.1, 0.0),
        data: vec![-1, 0, 0, 100, 50, 0, -1, -1],
    };
    rig.map_tx.send_replace(Some(Arc::new(grid.clone())));
    tokio::time::sleep(Duration::from_millis(300)).await;
    use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig};
    let late = rig
        .peer
        .declare_subscriber(key("RosAria", "map", OccupancyGrid::TYPE))
        .history(HistoryConfig::default().detect_late_publishers())
        .await
        .unwrap();
    let s = tokio::time::timeout(Duration::from_secs(5), late.recv_async())
        .await
        .expect("the cached map")
        .unwrap();
    assert_eq!(
        OccupancyGrid::decode(&s.payload().to_bytes()).unwrap(),
        grid
    );
    drop(late);
    drop(subs);

    let stats = rig.finish().await;
    assert_eq!(stats.commands, 12);
    assert_eq!(stats.timeouts, 1);
    assert_eq!(stats.service_calls, 1);
    assert!(stats.sips >= 5);
}
