//! A fleet on ROS 2, on loopback only: one simulator with ten robots, ten in-process p3d
//! clients, ten bridges `robot1` … `robot10` (the namespaces `p3d sim --robots 10 --ros2`
//! gives them) on one Zenoh session listening on 127.0.0.1, and a Zenoh peer in the test
//! that connects to it (multicast and gossip scouting off: no packet leaves 127.0.0.1).
//! Each namespace's `cmd_vel` gets its own Twist; each robot must do what its namespace
//! was told and nothing else, in the simulator's true state and on its namespace's `pose`.
//! Real time: the simulator runs at speed 1, SIPs every 100 ms.

mod ros2_support;
use ros2_support::{free_port, key, tokens};

use std::time::Duration;

use p3d::cli::ros2::Ros2Args;
use p3d::client::{ClientConfig, Robot};
use p3d::ros2::attachment::{now_ns, Attachment};
use p3d::ros2::msgs::{Odometry, Twist, Vector3};
use p3d::ros2::{BridgeConfig, BridgeStats, MapTx, Ros2Error, Ros2Session, ZenohOptions};
use p3d_sim::core::RobotIndex;
use p3d_sim::odometry_error::OdometryErrorMode;
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};
use tokio::sync::{mpsc, oneshot, watch};
use tokio::task::JoinHandle;
use tokio::time::Instant;
use zenoh::bytes::ZBytes;

const N: usize = 10;

/// What each namespace is told: (forward m/s, turn deg/s). No two are alike, so a robot
/// that obeys another namespace's commands, or gets none, shows. Whole deg/s, because the
/// robot's RVEL is. The drivers are robots the simulator places with nothing ahead of them
/// (checked below). The turns stay small (about 25° at most): the simulator keeps the
/// robots' 250 mm RobotRadius circles apart, but a P3-DX body reaches 337 mm from its
/// centre of rotation at the rear corners, and neighbours placed 600 mm apart that turn far
/// enough lock each other's rotation.
const ORDERS: [(f64, f64); N] = [
    (0.0, 4.0),
    (0.0, -5.0),
    (0.10, 0.0),
    (0.0, 6.0),
    (0.15, 0.0),
    (0.0, -7.0),
    (0.0, 0.0),
    (0.0, 8.0),
    (0.0, -9.0),
    (0.0, 10.0),
];

/// `cmd_vel` messages per namespace, one every 100 ms.
const ROUNDS: u64 = 20;
/// From this round on the robots cruise (the longest ramp, 150 mm/s at 300 mm/s², takes
/// 0.5 s; the rest is slack for a loaded machine).
const CRUISING: u64 = 10;

fn wrap(a: f64) -> f64 {
    let a = a.rem_euclid(std::f64::consts::TAU);
    if a > std::f64::consts::PI {
        a - std::f64::consts::TAU
    } else {
        a
    }
}

/// A heading followed sample by sample, so that turns past ±180° add up.
#[derive(Debug, Clone, Copy)]
struct Turned {
    last: f64,
    total: f64,
}

impl Turned {
    fn new(th: f64) -> Self {
        Self {
            last: th,
            total: 0.0,
        }
    }

    fn on(&mut self, th: f64) {
        self.total += wrap(th - self.last);
        self.last = th;
    }
}

/// One robot's true state in the simulator: x, y (mm), heading (rad), velocities (mm/s,
/// deg/s), odometry (mm, mm, rad), collisions.
#[derive(Debug, Clone, Copy)]
struct Truth {
    x: f64,
    y: f64,
    th: f64,
    v: f64,
    w: f64,
    odo: (f64, f64, f64),
    collisions: u64,
}

type BridgeTask = JoinHandle<Result<BridgeStats, Ros2Error>>;

struct Fleet {
    sim: Simulator,
    namespaces: Vec<String>,
    idx: Vec<RobotIndex>,
    robots: Vec<Robot>,
    bridge: Ros2Session,
    peer: zenoh::Session,
    _maps: Vec<MapTx>,
    stops: Vec<oneshot::Sender<()>>,
    tasks: Vec<BridgeTask>,
}

async fn fleet() -> Fleet {
    let cfg = SimConfig {
        odometry_error: OdometryErrorMode::None,
        ..SimConfig::default()
    };
    let world = World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap());
    let sim = Simulator::start(cfg, world);
    let idx: Vec<RobotIndex> = (0..N)
        .map(|_| sim.add_robot(SessionKind::MobileSim))
        .collect();
    // Every handshake waits on simulated time: connect them all at once, as the CLI does.
    let mut joins = tokio::task::JoinSet::new();
    for (k, &i) in idx.iter().enumerate() {
        let s = sim.clone();
        joins.spawn(async move {
            let connector =
                p3d::transport::FnConnector::new("in-process simulator", None, move || {
                    let link = s.connect_in_process(Some(i));
                    async move { Ok(link) }
                });
            let r = Robot::connect_with(connector, ClientConfig::default(), None).await;
            (k, r.unwrap())
        });
    }
    let mut robots: Vec<(usize, Robot)> = joins.join_all().await;
    robots.sort_by_key(|(k, _)| *k);
    let robots: Vec<Robot> = robots.into_iter().map(|(_, r)| r).collect();

    let listen = format!("tcp/127.0.0.1:{}", free_port());
    let bridge = Ros2Session::open(&ZenohOptions::loopback(&[&listen], &[]))
        .await
        .unwrap();
    let args = Ros2Args::default();
    let namespaces: Vec<String> = (0..N).map(|k| args.namespace(k, N)).collect();
    let (mut maps, mut stops, mut tasks) = (Vec::new(), Vec::new(), Vec::new());
    for (robot, ns) in robots.iter().zip(&namespaces) {
        let (map_tx, map_rx) = watch::channel(None);
        let cfg = BridgeConfig::new(ns, 0, robot.info().params.sonar.clone());
        let (stop_tx, stop_rx) = oneshot::channel::<()>();
        let (b, h) = (bridge.clone(), robot.handle());
        tasks.push(tokio::spawn(async move {
            p3d::ros2::run(&b, h, cfg, map_rx, async move {
                let _ = stop_rx.await;
            })
            .await
        }));
        maps.push(map_tx);
        stops.push(stop_tx);
    }
    let peer_cfg = ZenohOptions::loopback(&["tcp/127.0.0.1:0"], &[&listen])
        .config()
        .unwrap();
    let peer = zenoh::open(peer_cfg).await.unwrap();
    Fleet {
        sim,
        namespaces,
        idx,
        robots,
        bridge,
        peer,
        _maps: maps,
        stops,
        tasks,
    }
}

impl Fleet {
    fn truth(&self) -> Vec<Truth> {
        self.sim.with_core(|c| {
            self.idx
                .iter()
                .map(|&i| {
                    let r = c.robot(i).unwrap();
                    let (v, w) = r.drive.velocities();
                    Truth {
                        x: r.true_pose.translation.x,
                        y: r.true_pose.translation.y,
                        th: r.true_pose.rotation.angle(),
                        v,
                        w,
                        odo: (r.odo.x, r.odo.y, r.odo.th),
                        collisions: r.collisions,
                    }
                })
                .collect()
        })
    }

    async fn finish(mut self) -> Vec<BridgeStats> {
        for stop in self.stops.drain(..) {
            let _ = stop.send(());
        }
        let mut stats = Vec::new();
        for t in self.tasks.drain(..) {
            stats.push(t.await.unwrap().unwrap());
        }
        self.peer.close().await.unwrap();
        self.bridge.close().await;
        for r in self.robots {
            r.disconnect().await.unwrap();
        }
        self.sim.shutdown().await;
        stats
    }
}

/// Each namespace's pose samples, with when they arrived.
type Poses = Vec<Vec<(Instant, Odometry)>>;
type PoseRx = mpsc::UnboundedReceiver<(usize, Instant, Vec<u8>)>;

fn take(rx: &mut PoseRx, poses: &mut Poses) {
    while let Ok((k, at, p)) = rx.try_recv() {
        poses[k].push((at, Odometry::decode(&p).unwrap()));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_robot_obeys_its_own_namespace() {
    let fleet = fleet().await;
    let ns = &fleet.namespaces.clone();
    assert_eq!(ns[0], "robot1");
    assert_eq!(ns[N - 1], "robot10");
    let start = fleet.truth();
    // A driver goes about 0.4 m: 1.5 m ahead of it, two bodies wide, must be free.
    for (k, a) in start.iter().enumerate() {
        if ORDERS[k].0 == 0.0 {
            continue;
        }
        let (c, s) = (a.th.cos(), a.th.sin());
        for (j, b) in start.iter().enumerate() {
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let (along, across) = (dx * c + dy * s, -dx * s + dy * c);
            assert!(
                j == k || !(0.0..=1500.0).contains(&along) || across.abs() > 700.0,
                "{} placed in the way of {}: {start:?}",
                ns[j],
                ns[k]
            );
        }
    }

    // Ten nodes of 12 tokens each (node, 8 publishers, cmd_vel, 2 services), one session.
    let keys = tokens(&fleet.peer, 12 * N, Duration::from_secs(20)).await;
    assert_eq!(keys.len(), 12 * N, "{keys:#?}");
    let zid = fleet.bridge.zid();
    for n in ns {
        let node = format!("@ros2_lv/0/{zid}/");
        let sub = format!("/MS/%/%/{n}/%{n}%cmd_vel/geometry_msgs::msg::dds_::Twist_/");
        assert!(
            keys.iter()
                .any(|k| k.starts_with(&node) && k.contains(&sub)),
            "{sub} not in {keys:#?}"
        );
    }

    // Every namespace's pose, tagged with the namespace's index.
    let (tx, mut rx) = mpsc::unbounded_channel::<(usize, Instant, Vec<u8>)>();
    let mut subs = Vec::new();
    for (k, n) in ns.iter().enumerate() {
        let tx = tx.clone();
        subs.push(
            fleet
                .peer
                .declare_subscriber(key(n, "pose", Odometry::TYPE))
                .callback(move |s| {
                    let _ = tx.send((k, Instant::now(), s.payload().to_bytes().to_vec()));
                })
                .await
                .unwrap(),
        );
    }
    let mut poses: Poses = vec![Vec::new(); N];
    let deadline = Instant::now() + Duration::from_secs(20);
    while poses.iter().any(Vec::is_empty) {
        assert!(
            Instant::now() < deadline,
            "no pose within 20 s from {:?}",
            (0..N)
                .filter(|&k| poses[k].is_empty())
                .map(|k| &ns[k])
                .collect::<Vec<_>>()
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
        take(&mut rx, &mut poses);
    }
    for (k, p) in poses.iter().enumerate() {
        let o = &p.last().unwrap().1;
        assert_eq!(o.header.frame_id, format!("{}/odom", ns[k]));
        assert_eq!(o.child_frame_id, format!("{}/base_link", ns[k]));
    }
    // Where each namespace's pose stood before the commands.
    let before: Vec<usize> = poses.iter().map(Vec::len).collect();
    let mut odom_turned: Vec<Turned> = poses
        .iter()
        .map(|p| Turned::new(p.last().unwrap().1.pose.orientation.yaw()))
        .collect();

    let mut cmd = Vec::new();
    for n in ns {
        cmd.push(
            fleet
                .peer
                .declare_publisher(key(n, "cmd_vel", Twist::TYPE))
                .await
                .unwrap(),
        );
    }
    let truth0 = fleet.truth();
    let mut sim_turned: Vec<Turned> = truth0.iter().map(|t| Turned::new(t.th)).collect();
    let mut cruise: Vec<Vec<Truth>> = vec![Vec::new(); N];
    let mut cruise_from = None;
    for seq in 1..=ROUNDS {
        for (k, c) in cmd.iter().enumerate() {
            let (v, w) = ORDERS[k];
            let twist = Twist {
                linear: Vector3 {
                    x: v,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: w.to_radians(),
                },
            };
            let att = Attachment {
                sequence_number: seq as i64,
                source_timestamp: now_ns(),
                gid: [k as u8 + 1; 16],
            };
            c.put(twist.encode())
                .attachment(ZBytes::from(att.encode().to_vec()))
                .await
                .unwrap();
        }
        if seq == CRUISING {
            cruise_from = Some(Instant::now());
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        let now = fleet.truth();
        for (k, t) in now.iter().enumerate() {
            sim_turned[k].on(t.th);
            if seq >= CRUISING {
                cruise[k].push(*t);
            }
        }
        take(&mut rx, &mut poses);
    }
    let cruise_to = Instant::now();
    let cruise_from = cruise_from.unwrap();

    // The commands stop; 0.6 s later each bridge's watchdog stops its robot.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        tokio::time::sleep(Duration::from_millis(100)).await;
        take(&mut rx, &mut poses);
        let now = fleet.truth();
        for (k, t) in now.iter().enumerate() {
            sim_turned[k].on(t.th);
        }
        if now.iter().all(|t| t.v.abs() < 0.5 && t.w.abs() < 0.5) {
            break;
        }
        assert!(Instant::now() < deadline, "still moving: {now:?}");
    }
    // Let the last SIPs of the stopped robots arrive.
    tokio::time::sleep(Duration::from_millis(500)).await;
    take(&mut rx, &mut poses);
    let end = fleet.truth();

    // The true velocities while cruising are each namespace's own command.
    for k in 0..N {
        let (v, w) = ORDERS[k];
        for t in &cruise[k] {
            assert!(
                (t.v - v * 1000.0).abs() < 0.5 && (t.w - w).abs() < 0.05,
                "{}: told ({v} m/s, {w} deg/s), doing ({} mm/s, {} deg/s)",
                ns[k],
                t.v,
                t.w
            );
        }
    }
    // So are the velocities on each namespace's pose, published while cruising.
    for k in 0..N {
        let (v, w) = ORDERS[k];
        let seen: Vec<&Odometry> = poses[k][before[k]..]
            .iter()
            .filter(|(at, _)| *at > cruise_from + Duration::from_millis(300) && *at <= cruise_to)
            .map(|(_, o)| o)
            .collect();
        assert!(!seen.is_empty(), "{}: no pose while cruising", ns[k]);
        for o in seen {
            let (ov, ow) = (o.twist.linear.x, o.twist.angular.z.to_degrees());
            assert!(
                (ov - v).abs() < 0.002 && (ow - w).abs() < 0.15,
                "{}: told ({v} m/s, {w} deg/s), its pose says ({ov} m/s, {ow} deg/s)",
                ns[k]
            );
        }
    }

    // What each robot did in all: the turners turned their own way, by their own rate
    // times one common duration; the drivers drove straight ahead; the one told to stay
    // still did not move. No robot touched another (or a wall).
    let mut durations = Vec::new();
    for k in 0..N {
        let (v, w) = ORDERS[k];
        let (a, b) = (&truth0[k], &end[k]);
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let moved = dx.hypot(dy);
        let turned = sim_turned[k].total.to_degrees();
        eprintln!(
            "{}: moved {moved:.0} mm, turned {turned:.1}° (told {v} m/s, {w} deg/s)",
            ns[k]
        );
        assert_eq!(b.collisions, start[k].collisions, "{}: collided", ns[k]);
        if w != 0.0 {
            assert!(moved < 5.0, "{}: turning in place moved {moved} mm", ns[k]);
            assert!(
                turned * w > 0.0,
                "{}: turned {turned}° for {w} deg/s",
                ns[k]
            );
            durations.push((k, turned / w));
        } else if v != 0.0 {
            assert!(turned.abs() < 1.0, "{}: turned {turned}° driving", ns[k]);
            // Straight ahead: along the heading it started with.
            let ahead = dx * a.th.cos() + dy * a.th.sin();
            assert!(ahead > 0.98 * moved, "{}: moved ({dx}, {dy}) mm", ns[k]);
            durations.push((k, ahead / (v * 1000.0)));
        } else {
            assert!(moved < 1.0, "{}: told to stay, moved {moved} mm", ns[k]);
            assert!(
                turned.abs() < 0.1,
                "{}: told to stay, turned {turned}°",
                ns[k]
            );
        }
    }
    // Every mover obeyed for as long as the others: each got its commands at the same time,
    // and the ramps up and down cancel out (a robot whose turn was blocked shows here).
    let mut d: Vec<f64> = durations.iter().map(|(_, d)| *d).collect();
    d.sort_by(f64::total_cmp);
    let median = d[d.len() / 2];
    for (k, dk) in &durations {
        assert!(
            *dk > 0.8 * median && *dk < 1.25 * median,
            "{}: moved for {dk} s, the fleet for {median} s",
            ns[*k]
        );
    }

    // Each namespace's pose followed its own robot: the same turn, and at the end the
    // simulator's odometry of that robot.
    for k in 0..N {
        for (_, o) in &poses[k][before[k]..] {
            assert_eq!(o.header.frame_id, format!("{}/odom", ns[k]));
            odom_turned[k].on(o.pose.orientation.yaw());
        }
        let (st, ot) = (sim_turned[k].total, odom_turned[k].total);
        assert!(
            (st - ot).abs() < 0.5_f64.to_radians(),
            "{}: turned {}° in the simulator, {}° on its pose",
            ns[k],
            st.to_degrees(),
            ot.to_degrees()
        );
        let o = &poses[k].last().unwrap().1;
        let (x, y, th) = end[k].odo;
        assert!(
            (o.pose.position.x - x / 1000.0).abs() < 0.002
                && (o.pose.position.y - y / 1000.0).abs() < 0.002
                && wrap(o.pose.orientation.yaw() - th).abs() < 0.01,
            "{}: pose {:?} vs odometry ({x}, {y}, {th})",
            ns[k],
            o.pose
        );
    }
    drop(subs);
    drop(cmd);

    // Each bridge took its own namespace's commands, all of them, and only those.
    let stats = fleet.finish().await;
    for (k, s) in stats.iter().enumerate() {
        assert_eq!(s.commands, ROUNDS, "{}: {s:?}", ns[k]);
        assert_eq!(s.timeouts, 1, "{}: {s:?}", ns[k]);
        assert_eq!(s.bad_commands, 0, "{}: {s:?}", ns[k]);
    }
}
