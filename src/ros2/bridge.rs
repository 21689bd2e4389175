//! The bridge task: one robot as a RosAria-compatible ROS 2 node on rmw_zenoh.
//!
//! At every new SIP (10 Hz) it publishes `pose`, `sonar`, `sonar_pointcloud2`,
//! `bumper_state`, `battery_voltage` and `/tf`; `motors_state` when it changes (latched, as
//! RosAria's); `map` whenever the caller hands it a new grid (latched). It drives the robot
//! from `cmd_vel` (stopping it 0.6 s after the last command, as RosAria) and serves
//! `enable_motors` / `disable_motors`. Each entity declares rmw_zenoh's liveliness token, so
//! ROS 2 tools on rmw_zenoh list and echo them.
//!
//! The encoding is done in [`super::convert`] and [`super::msgs`]; this file only owns the
//! Zenoh entities and the timers.

use std::future::Future;
use std::sync::Arc;

use p3d_protocol::params::SonarUnit;
use tokio::sync::{mpsc, watch};
use zenoh::bytes::ZBytes;
use zenoh_ext::{AdvancedPublisher, AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};

use super::attachment::{gid_for, now_ns, Attachment};
use super::convert::{self, Frames};
use super::msgs::{self, OccupancyGrid, PointCloud2Xyz, Time, Twist};
use super::names::{dds_type_name, Endpoint, EntityKind, NodeName, Qos};
use super::session::Ros2Session;
use super::type_hash::type_hash;
use super::watchdog::{CmdVelWatchdog, CMD_VEL_TIMEOUT};
use super::Ros2Error;
use crate::client::{Request, RobotHandle, RobotState};

/// The grids a bridge publishes on `map` (`None` until there is one).
pub type MapRx = watch::Receiver<Option<Arc<OccupancyGrid>>>;
/// The caller's side of [`MapRx`].
pub type MapTx = watch::Sender<Option<Arc<OccupancyGrid>>>;

/// What a bridge is for.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    /// RosAria-style namespace: `RosAria` (RosAria's node name), `robot1`, …
    pub namespace: String,
    /// ROS domain id.
    pub domain: u32,
    /// Frame ids.
    pub frames: Frames,
    /// The robot's transducers (from its parameters), for the sonar points.
    pub sonar: Vec<SonarUnit>,
    /// Enable the motors when the bridge starts, as RosAria does.
    pub enable_motors: bool,
}

impl BridgeConfig {
    /// RosAria's defaults for `namespace`, with the frames named by [`Frames::for_namespace`].
    pub fn new(namespace: &str, domain: u32, sonar: Vec<SonarUnit>) -> Self {
        Self {
            namespace: namespace.to_owned(),
            domain,
            frames: Frames::for_namespace(namespace),
            sonar,
            enable_motors: true,
        }
    }
}

/// What the bridge did, when it ends.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BridgeStats {
    /// SIPs published.
    pub sips: u64,
    /// `cmd_vel` messages taken.
    pub commands: u64,
    /// Watchdog stops.
    pub timeouts: u64,
    /// `cmd_vel` payloads that were not a Twist.
    pub bad_commands: u64,
    /// Service calls answered.
    pub service_calls: u64,
}

enum Pub {
    Plain(zenoh::pubsub::Publisher<'static>),
    Latched(AdvancedPublisher<'static>),
}

/// One publisher with its sequence number and GID.
struct Topic {
    publisher: Pub,
    gid: [u8; 16],
    seq: i64,
    _token: zenoh::liveliness::LivelinessToken,
}

impl Topic {
    async fn put(&mut self, payload: Vec<u8>) -> Result<(), Ros2Error> {
        self.seq += 1;
        let att = Attachment {
            sequence_number: self.seq,
            source_timestamp: now_ns(),
            gid: self.gid,
        };
        let att = ZBytes::from(att.encode().to_vec());
        let r = match &self.publisher {
            Pub::Plain(p) => p.put(payload).attachment(att).await,
            Pub::Latched(p) => p.put(payload).attachment(att).await,
        };
        r.map_err(|e| zenoh_err("publish", e))
    }
}

fn zenoh_err(what: &'static str, e: zenoh::Error) -> Ros2Error {
    Ros2Error::Zenoh {
        what,
        why: e.to_string(),
    }
}

/// The node's naming: endpoints and their tokens.
struct Node {
    session: Ros2Session,
    name: NodeName,
    domain: u32,
    _token: zenoh::liveliness::LivelinessToken,
}

impl Node {
    async fn declare(
        session: &Ros2Session,
        namespace: &str,
        domain: u32,
    ) -> Result<Self, Ros2Error> {
        let name = NodeName::for_namespace(domain, session.zid(), session.next_id(), namespace);
        let token = session
            .zenoh()
            .liveliness()
            .declare_token(name.node_token())
            .await
            .map_err(|e| zenoh_err("declare the node's liveliness token", e))?;
        Ok(Self {
            session: session.clone(),
            name,
            domain,
            _token: token,
        })
    }

    fn endpoint(&self, topic: &str, ros_type: &str, qos: Qos) -> Result<Endpoint, Ros2Error> {
        Ok(Endpoint {
            domain: self.domain,
            fq_name: self.name.resolve(topic),
            dds_type: dds_type_name(ros_type)
                .ok_or_else(|| Ros2Error::Config(format!("bad type name {ros_type}")))?,
            type_hash: type_hash(ros_type).map_err(|e| Ros2Error::Config(e.to_string()))?,
            qos,
        })
    }

    async fn token(
        &self,
        kind: EntityKind,
        ep: &Endpoint,
    ) -> Result<(String, zenoh::liveliness::LivelinessToken), Ros2Error> {
        let key = self.name.endpoint_token(self.session.next_id(), kind, ep);
        let token = self
            .session
            .zenoh()
            .liveliness()
            .declare_token(key.clone())
            .await
            .map_err(|e| zenoh_err("declare a liveliness token", e))?;
        Ok((key, token))
    }

    async fn publisher(&self, topic: &str, ros_type: &str, qos: Qos) -> Result<Topic, Ros2Error> {
        let ep = self.endpoint(topic, ros_type, qos)?;
        let z = self.session.zenoh();
        // As rmw_zenoh: volatile topics are plain publishers; TRANSIENT_LOCAL ones are
        // advanced publishers with a cache of `depth` samples, publisher detection and, when
        // reliable, sporadic heartbeats every 500 ms for sample-miss detection.
        let publisher = if qos.transient_local {
            let mut b = z
                .declare_publisher(ep.keyexpr())
                .cache(CacheConfig::default().max_samples(qos.depth))
                .publisher_detection();
            if qos.reliable {
                b = b.sample_miss_detection(
                    MissDetectionConfig::default()
                        .sporadic_heartbeat(std::time::Duration::from_millis(500)),
                );
            }
            Pub::Latched(
                b.await
                    .map_err(|e| zenoh_err("declare a latched publisher", e))?,
            )
        } else {
            Pub::Plain(
                z.declare_publisher(ep.keyexpr())
                    .congestion_control(zenoh::qos::CongestionControl::Drop)
                    .await
                    .map_err(|e| zenoh_err("declare a publisher", e))?,
            )
        };
        let (key, token) = self.token(EntityKind::Publisher, &ep).await?;
        Ok(Topic {
            publisher,
            gid: gid_for(&key),
            seq: 0,
            _token: token,
        })
    }
}

/// A service request for the bridge's loop.
struct ServiceCall {
    query: zenoh::query::Query,
    enable: bool,
}

/// The topics one SIP publishes, encoded under the state's borrow (no copy of the state).
struct SipPayloads {
    pose: Vec<u8>,
    sonar: Vec<u8>,
    sonar2: Vec<u8>,
    bumpers: Vec<u8>,
    battery: Vec<u8>,
    tf: Vec<u8>,
    motors: bool,
}

fn encode_sip(s: &RobotState, cfg: &BridgeConfig) -> SipPayloads {
    let stamp = Time::now();
    let f = &cfg.frames;
    let cloud = convert::sonar(s, &cfg.sonar, f, stamp);
    let cloud2 = PointCloud2Xyz {
        header: cloud.header.clone(),
        points: cloud.points.clone(),
    };
    SipPayloads {
        pose: convert::odometry(s, f, stamp).encode(),
        sonar: cloud.encode(),
        sonar2: cloud2.encode(),
        bumpers: convert::bumpers(s, f, stamp).encode(),
        battery: msgs::encode_float64(s.battery_v),
        tf: convert::tf(s, f, stamp).encode(),
        motors: s.motors_enabled,
    }
}

/// Runs one robot's bridge until `shutdown` resolves or the robot's state channel closes.
/// `map` carries the grids to publish on `map` (`None` until there is one).
pub async fn run(
    session: &Ros2Session,
    robot: RobotHandle,
    cfg: BridgeConfig,
    mut map: MapRx,
    shutdown: impl Future<Output = ()>,
) -> Result<BridgeStats, Ros2Error> {
    let node = Node::declare(session, &cfg.namespace, cfg.domain).await?;
    // Depths are RosAria's queue sizes; motors_state is latched in RosAria.
    let mut pose = node
        .publisher("pose", msgs::Odometry::TYPE, Qos::keep_last(1000))
        .await?;
    let mut sonar = node
        .publisher("sonar", msgs::PointCloud::TYPE, Qos::keep_last(50))
        .await?;
    let mut sonar2 = node
        .publisher(
            "sonar_pointcloud2",
            PointCloud2Xyz::TYPE,
            Qos::keep_last(50),
        )
        .await?;
    let mut bumpers = node
        .publisher(
            "bumper_state",
            msgs::BumperState::TYPE,
            Qos::keep_last(1000),
        )
        .await?;
    let mut battery = node
        .publisher(
            "battery_voltage",
            "std_msgs/msg/Float64",
            Qos::keep_last(1000),
        )
        .await?;
    let mut motors = node
        .publisher("motors_state", "std_msgs/msg/Bool", Qos::latched(5))
        .await?;
    // tf2's TransformBroadcaster: /tf, depth 100.
    let mut tf = node
        .publisher("/tf", msgs::TfMessage::TYPE, Qos::keep_last(100))
        .await?;
    // nav2's map_server: transient local, depth 1.
    let mut map_topic = node
        .publisher("map", OccupancyGrid::TYPE, Qos::latched(1))
        .await?;

    // cmd_vel: RosAria subscribes with a queue of 1.
    let cmd_ep = node.endpoint("cmd_vel", Twist::TYPE, Qos::keep_last(1))?;
    let (cmd_tx, mut cmd_rx) = mpsc::channel::<Result<Twist, ()>>(4);
    let _cmd_sub = session
        .zenoh()
        .declare_subscriber(cmd_ep.keyexpr())
        .callback(move |sample| {
            let t = Twist::decode(&sample.payload().to_bytes()).map_err(|e| {
                tracing::debug!(error = %e, "cmd_vel: not a Twist");
            });
            // A full queue means the loop has the newest commands to do already.
            let _ = cmd_tx.try_send(t);
        })
        .await
        .map_err(|e| zenoh_err("subscribe to cmd_vel", e))?;
    let _cmd_token = node.token(EntityKind::Subscription, &cmd_ep).await?;

    let (srv_tx, mut srv_rx) = mpsc::channel::<ServiceCall>(8);
    let mut services = Vec::new();
    for (name, enable) in [("enable_motors", true), ("disable_motors", false)] {
        let ep = node.endpoint(name, "std_srvs/srv/Empty", Qos::keep_last(10))?;
        let tx = srv_tx.clone();
        let q = session
            .zenoh()
            .declare_queryable(ep.keyexpr())
            .complete(true)
            .callback(move |query| {
                if tx.try_send(ServiceCall { query, enable }).is_err() {
                    tracing::warn!("{name}: too many calls at once, one dropped");
                }
            })
            .await
            .map_err(|e| zenoh_err("declare a service", e))?;
        let token = node.token(EntityKind::Service, &ep).await?;
        services.push((q, token));
    }
    drop(srv_tx);

    tracing::info!(node = %node.name.node_token(), "ROS 2 bridge up");
    if cfg.enable_motors {
        robot.request(Request::EnableMotors(true)).await?;
    }

    let mut state = robot.state();
    let mut stats = BridgeStats::default();
    let mut watchdog = CmdVelWatchdog::new(CMD_VEL_TIMEOUT);
    let mut last_sips = u64::MAX;
    let mut motors_published: Option<bool> = None;
    let mut map_open = true;
    tokio::pin!(shutdown);
    // A grid already waiting is published at once.
    map.mark_changed();
    loop {
        let deadline = watchdog.poll_timeout().map(tokio::time::Instant::from_std);
        tokio::select! {
            _ = &mut shutdown => break,
            changed = state.changed() => {
                if changed.is_err() {
                    break;
                }
                let payloads = {
                    let s = state.borrow_and_update();
                    if s.link.sips == last_sips || s.link.sips == 0 {
                        continue;
                    }
                    last_sips = s.link.sips;
                    encode_sip(&s, &cfg)
                };
                pose.put(payloads.pose).await?;
                sonar.put(payloads.sonar).await?;
                sonar2.put(payloads.sonar2).await?;
                bumpers.put(payloads.bumpers).await?;
                battery.put(payloads.battery).await?;
                tf.put(payloads.tf).await?;
                if motors_published != Some(payloads.motors) {
                    motors.put(msgs::encode_bool(payloads.motors)).await?;
                    motors_published = Some(payloads.motors);
                }
                stats.sips += 1;
            }
            cmd = cmd_rx.recv() => {
                match cmd {
                    Some(Ok(t)) => {
                        stats.commands += 1;
                        watchdog.on_command(std::time::Instant::now());
                        robot.request(Request::SetVel(t.linear.x * 1000.0)).await?;
                        robot.request(Request::SetRotVel(t.angular.z.to_degrees())).await?;
                    }
                    Some(Err(())) => stats.bad_commands += 1,
                    None => break,
                }
            }
            _ = async { if let Some(d) = deadline { tokio::time::sleep_until(d).await } }, if deadline.is_some() => {
                if watchdog.on_timeout(std::time::Instant::now()) {
                    stats.timeouts += 1;
                    tracing::debug!("cmd_vel timeout: stopping");
                    robot.request(Request::Stop).await?;
                }
            }
            call = srv_rx.recv() => {
                let Some(call) = call else { break };
                robot.request(Request::EnableMotors(call.enable)).await?;
                answer(&call.query).await;
                stats.service_calls += 1;
            }
            changed = map.changed(), if map_open => {
                if changed.is_err() {
                    map_open = false;
                    continue;
                }
                let grid = map.borrow_and_update().clone();
                if let Some(g) = grid {
                    map_topic.put(g.encode()).await?;
                }
            }
        }
    }
    Ok(stats)
}

/// Replies to a service call as rmw_zenoh's service does: the response, and an attachment
/// with the request's sequence number and client GID and a new timestamp.
async fn answer(query: &zenoh::query::Query) {
    let req = query
        .attachment()
        .map(|a| Attachment::decode(&a.to_bytes()));
    let Some(Ok(req)) = req else {
        tracing::warn!("a service call without rmw_zenoh's attachment: not answered");
        return;
    };
    let att = Attachment {
        source_timestamp: now_ns(),
        ..req
    };
    let r = query
        .reply(query.key_expr().clone(), msgs::encode_empty())
        .attachment(ZBytes::from(att.encode().to_vec()))
        .await;
    if let Err(e) = r {
        tracing::warn!(error = %e, "could not answer a service call");
    }
}
