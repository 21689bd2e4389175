//! `--ros2` on `p3d connect` and `p3d sim`: the options, and starting one bridge per robot
//! on one Zenoh session.

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use tokio::sync::{oneshot, watch};
use tokio::task::JoinHandle;

use super::CliError;
use crate::client::Robot;
use crate::ros2::{BridgeConfig, BridgeStats, MapRx, MapTx, Ros2Error, Ros2Session, ZenohOptions};

/// ROS 2 options.
#[derive(Debug, Args, Clone, Default)]
pub struct Ros2Args {
    /// Publish the robot as a RosAria-compatible ROS 2 node over Zenoh, as rmw_zenoh does
    /// (topics pose, sonar, sonar_pointcloud2, bumper_state, battery_voltage, motors_state,
    /// /tf, map; cmd_vel; services enable_motors, disable_motors).
    #[arg(long)]
    pub ros2: bool,
    /// Namespace of the robot's topics [default: RosAria; in `p3d sim --robots N`, robot1…robotN,
    /// or NS1…NSN when given].
    #[arg(long, value_name = "NS", requires = "ros2")]
    pub ros_namespace: Option<String>,
    /// ROS domain id.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "ros2")]
    pub ros_domain: u32,
    /// A Zenoh router (or peer) to connect to, e.g. tcp/192.168.1.10:7447 (repeatable)
    /// [default: tcp/localhost:7447, as rmw_zenoh].
    #[arg(long, value_name = "ENDPOINT", requires = "ros2")]
    pub zenoh_connect: Vec<String>,
    /// An endpoint to listen on, e.g. tcp/127.0.0.1:7448 (repeatable) [default:
    /// tcp/localhost:0, as rmw_zenoh].
    #[arg(long, value_name = "ENDPOINT", requires = "ros2")]
    pub zenoh_listen: Vec<String>,
    /// A Zenoh configuration file (JSON5) to start from instead of rmw_zenoh's defaults
    /// (--zenoh-connect and --zenoh-listen still apply on top).
    #[arg(long, value_name = "FILE", requires = "ros2")]
    pub zenoh_config: Option<PathBuf>,
}

impl Ros2Args {
    fn zenoh(&self) -> ZenohOptions {
        ZenohOptions {
            config_file: self.zenoh_config.clone(),
            connect: self.zenoh_connect.clone(),
            listen: self.zenoh_listen.clone(),
            ..ZenohOptions::default()
        }
    }

    /// The namespace of robot `k` (0-based) of `n`.
    pub fn namespace(&self, k: usize, n: usize) -> String {
        match (&self.ros_namespace, n) {
            (Some(ns), 1) => ns.clone(),
            (None, 1) => "RosAria".to_owned(),
            (Some(ns), _) => format!("{}{}", ns.trim_end_matches('/'), k + 1),
            (None, _) => format!("robot{}", k + 1),
        }
    }
}

fn cli(e: Ros2Error) -> CliError {
    CliError::Other(e.to_string())
}

/// Bridges running on one session; [`Bridges::stop`] ends them.
pub struct Bridges {
    session: Ros2Session,
    running: Vec<Running>,
}

/// One bridge: its namespace, its stop signal, its task.
type Running = (
    String,
    oneshot::Sender<()>,
    JoinHandle<Result<BridgeStats, Ros2Error>>,
);

impl Bridges {
    /// Opens the Zenoh session.
    pub async fn open(args: &Ros2Args) -> Result<Self, CliError> {
        let session = Ros2Session::open(&args.zenoh()).await.map_err(cli)?;
        Ok(Self {
            session,
            running: Vec::new(),
        })
    }

    /// Starts a bridge for `robot` under `namespace`.
    pub fn start(&mut self, robot: &Robot, namespace: &str, domain: u32, map: MapRx) {
        let cfg = BridgeConfig::new(namespace, domain, robot.info().params.sonar.clone());
        let (tx, rx) = oneshot::channel();
        let session = self.session.clone();
        let handle = robot.handle();
        let task = tokio::spawn(async move {
            crate::ros2::run(&session, handle, cfg, map, async move {
                let _ = rx.await;
            })
            .await
        });
        self.running.push((namespace.to_owned(), tx, task));
    }

    /// Whether a bridge has ended by itself (its error is reported by [`Bridges::stop`]).
    pub fn any_finished(&self) -> bool {
        self.running.iter().any(|(_, _, t)| t.is_finished())
    }

    /// Stops every bridge (their liveliness tokens go away) and closes the session.
    pub async fn stop(self) -> Result<(), CliError> {
        let mut first_err = None;
        for (ns, tx, task) in self.running {
            let _ = tx.send(());
            match task.await {
                Ok(Ok(s)) => tracing::info!(
                    namespace = %ns, sips = s.sips, commands = s.commands,
                    timeouts = s.timeouts, calls = s.service_calls, "ROS 2 bridge stopped"
                ),
                Ok(Err(e)) => {
                    note!("p3d: ROS 2 bridge {ns}: {e}");
                    first_err.get_or_insert(CliError::Other(format!("ROS 2 bridge {ns}: {e}")));
                }
                Err(e) => {
                    first_err.get_or_insert(CliError::Other(format!("ROS 2 bridge {ns}: {e}")));
                }
            }
        }
        self.session.close().await;
        first_err.map_or(Ok(()), Err)
    }

    /// The session's Zenoh id.
    pub fn zid(&self) -> String {
        self.session.zid()
    }
}

/// Where the live mapper hands its map to the bridge: the grid's frame and the channel.
pub struct MapFeed {
    frame: String,
    tx: MapTx,
}

/// With `--ros2`, the live mapper's side of `map` (and the bridge's side to pass to
/// [`for_robot`]).
pub fn map_channel(args: &Ros2Args) -> (Option<MapFeed>, MapRx) {
    let (tx, rx) = watch::channel(None);
    let feed = args.ros2.then(|| MapFeed {
        frame: crate::ros2::convert::Frames::for_namespace(&args.namespace(0, 1)).odom,
        tx,
    });
    (feed, rx)
}

/// Publishes the first method's map (the one the view shows) on the bridge's `map`.
pub fn feed_map(builders: &[crate::mapper::MapBuilder], feed: Option<&MapFeed>) {
    let (Some(feed), Some(b)) = (feed, builders.first()) else {
        return;
    };
    if let Some(g) = crate::ros2::grid::occupancy_grid(b.map(), &feed.frame) {
        feed.tx.send_replace(Some(Arc::new(g)));
    }
}

/// `p3d connect --ros2`: one bridge for the connected robot; `map` carries the live
/// mapper's grids (see [`map_channel`]).
pub async fn for_robot(
    args: &Ros2Args,
    robot: &Robot,
    rx: MapRx,
) -> Result<Option<Bridges>, CliError> {
    if !args.ros2 {
        return Ok(None);
    }
    let mut b = Bridges::open(args).await?;
    let ns = args.namespace(0, 1);
    b.start(robot, &ns, args.ros_domain, rx);
    note!(
        "p3d: ROS 2 node /{} on Zenoh (session {}, domain {})",
        ns.trim_matches('/'),
        b.zid(),
        args.ros_domain
    );
    Ok(Some(b))
}

/// `p3d sim --ros2`: an in-process p3d client on every simulated robot, each bridged under
/// its own namespace. Each robot's `map` is the world itself (walls at 5 cm, in the robot's
/// odometry frame): the simulator runs no mapper.
pub struct SimBridges {
    bridges: Bridges,
    robots: Vec<Robot>,
    _maps: Vec<MapTx>,
}

impl SimBridges {
    /// Connects and bridges every robot of `sim`.
    pub async fn start(args: &Ros2Args, sim: &p3d_sim::Simulator) -> Result<Self, CliError> {
        let mut bridges = Bridges::open(args).await?;
        let indices = sim.with_core(|c| c.robots());
        let n = indices.len();
        if n == 0 {
            return Err(CliError::Other(
                "--ros2 bridges the robots of --robots N (not a --factory)".into(),
            ));
        }
        // Connect every robot at once (each handshake waits on simulated time).
        let mut joins = tokio::task::JoinSet::new();
        for (k, idx) in indices.into_iter().enumerate() {
            let s = sim.clone();
            joins.spawn(async move {
                let link_sim = s.clone();
                let connector =
                    crate::transport::FnConnector::new("in-process simulator", None, move || {
                        let link = link_sim.connect_in_process(Some(idx));
                        async move { Ok(link) }
                    });
                let r =
                    Robot::connect_with(connector, crate::client::ClientConfig::default(), None)
                        .await;
                (k, idx, r)
            });
        }
        let mut connected = Vec::with_capacity(n);
        while let Some(j) = joins.join_next().await {
            let (k, idx, r) = j.map_err(|e| CliError::Other(format!("connecting: {e}")))?;
            let robot = r.map_err(|e| CliError::Other(format!("robot {}: {e}", k + 1)))?;
            connected.push((k, idx, robot));
        }
        connected.sort_by_key(|(k, ..)| *k);
        let mut robots = Vec::with_capacity(n);
        let mut maps = Vec::with_capacity(n);
        for (k, idx, robot) in connected {
            let ns = args.namespace(k, n);
            let (world, home) = sim.with_core(|c| (c.world(), c.robot(idx).map(|r| r.home)));
            let frame = crate::ros2::convert::Frames::for_namespace(&ns).odom;
            let grid = home
                .and_then(|h| crate::ros2::world_map::world_grid(&world, &h, 0.05, &frame))
                .map(Arc::new);
            let (tx, rx) = watch::channel(grid);
            bridges.start(&robot, &ns, args.ros_domain, rx);
            robots.push(robot);
            maps.push(tx);
        }
        note!(
            "p3d sim: {} robot(s) on ROS 2 over Zenoh (session {}, domain {}): {}",
            n,
            bridges.zid(),
            args.ros_domain,
            if n == 1 {
                format!("/{}", args.namespace(0, 1))
            } else {
                format!("/{} … /{}", args.namespace(0, n), args.namespace(n - 1, n))
            }
        );
        Ok(Self {
            bridges,
            robots,
            _maps: maps,
        })
    }

    /// Whether a bridge ended by itself.
    pub fn any_finished(&self) -> bool {
        self.bridges.any_finished()
    }

    /// Stops the bridges, then closes the robots.
    pub async fn stop(self) -> Result<(), CliError> {
        let r = self.bridges.stop().await;
        for robot in self.robots {
            let _ = robot.disconnect().await;
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_of_one_and_of_many_robots() {
        let mut a = Ros2Args::default();
        assert_eq!(a.namespace(0, 1), "RosAria");
        assert_eq!(a.namespace(0, 3), "robot1");
        assert_eq!(a.namespace(2, 3), "robot3");
        a.ros_namespace = Some("fleet/p3dx".into());
        assert_eq!(a.namespace(0, 1), "fleet/p3dx");
        assert_eq!(a.namespace(1, 2), "fleet/p3dx2");
    }
}
