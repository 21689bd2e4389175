//! The simulation core: the world, every robot, every client's session, and the clock.
//! Sans-IO: bytes in, bytes out, one fixed physics step at a time; [`crate::server`] owns
//! sockets, pseudo-terminals and timers around it.
//!
//! Why one file: the core owns all robots and clients and runs one physics step over them; what
//! it does per client is in [`crate::session`] and per robot in [`crate::robot`].

use std::sync::Arc;

use bytes::{Bytes, BytesMut};
use nalgebra::{Isometry2, Point2};
use p3d_protocol::packet::{ServerPacket, SimMapChanged};
use p3d_protocol::{DecoderStats, FrameDecoder};

use crate::config::SimConfig;
use crate::fleet::{Bodies, Obstacles, Scene};
use crate::maps::{MapLoadError, MapRequest};
use crate::model::RobotModel;
use crate::robot::{SimRobot, TrajectoryPoint};
use crate::session::{Action, Session, SessionConfig, SessionKind};
use crate::sonar::SonarLayout;
use crate::spawn::SpawnArea;
use crate::world::World;

mod keep_awake;
mod step;

/// Index of a robot in the simulation.
pub type RobotIndex = usize;

/// Frames one client may send per simulated second before it counts as flooding.
pub const FLOOD_FRAMES_PER_SECOND: u32 = 2000;
/// Output a client may leave unread before it is dropped, bytes.
pub const MAX_OUTBOX: usize = 256 * 1024;
/// How long a robot goes without a client before its sonar falls quiet, simulated s: nobody
/// would be sent what it reads, but a client that reconnects, or one a moment late (a
/// scenario's, connecting after the clock started), finds the ring running as it was.
pub const SONAR_QUIET_AFTER_S: f64 = 5.0;

/// A client attached to a robot.
#[derive(Debug)]
struct Conn {
    session: Session,
    decoder: FrameDecoder,
    outbox: BytesMut,
    closing: Option<&'static str>,
    frames_this_second: u32,
    second: i64,
    pending_baud: Option<u32>,
    /// MobileSim timing: bytes received since the last update, acted on at its end.
    deferred: Vec<u8>,
}

/// A robot and, while a client is attached, its session.
#[derive(Debug)]
struct Slot {
    robot: SimRobot,
    kind: SessionKind,
    conn: Option<Conn>,
    /// Created for one client (factory mode) and removed when it leaves.
    transient: bool,
    /// Counts the clients attached, so a displaced client's task can tell it is no longer
    /// the robot's (see [`SimCore::attach`]).
    generation: u64,
    /// When its last client left (or it was made), simulated s.
    alone_since: f64,
    /// Its sonar fell quiet for want of a client ([`SONAR_QUIET_AFTER_S`]).
    sonar_quiet: bool,
}

impl Slot {
    /// Whether its sonar fires at `now`: with a client, or without one for less than
    /// [`SONAR_QUIET_AFTER_S`].
    fn sonar_wanted(&self, now: f64) -> bool {
        self.conn.is_some() || now - self.alone_since < SONAR_QUIET_AFTER_S
    }
}

/// Why a client could not be attached.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AttachError {
    /// The robot already has a client (MobileSim serves one client per robot).
    #[error("robot {0} already has a client")]
    Busy(RobotIndex),
    /// No such robot.
    #[error("no robot {0}")]
    NoRobot(RobotIndex),
    /// Every free place reachable from the start is taken.
    #[error("no free place left for another robot")]
    NoRoom,
}

/// The simulation.
#[derive(Debug)]
pub struct SimCore {
    cfg: SimConfig,
    world: Arc<World>,
    master_map: bool,
    slots: Vec<Option<Slot>>,
    time: f64,
    steps: u64,
    exit: Option<i32>,
    placed: usize,
    /// Free space reachable from the start, computed at the first placement in a world.
    spawn: Option<Arc<SpawnArea>>,
    /// SIM_CTRL loads asked for and not yet taken by the server.
    map_requests: Vec<MapRequest>,
    /// A load is being read; the robots run on the old map meanwhile.
    map_loading: bool,
    /// Which robot's client sent SIM_EXIT.
    exit_by: Option<RobotIndex>,
    /// Every robot's body, indexed by place: what each robot's sensors and body meet
    /// besides the walls.
    bodies: Bodies,
    /// A scratch copy ([`SimCore::fleet_fits`]): placements are not logged.
    quiet: bool,
    /// A robot was handed out for changes ([`SimCore::robot_mut`]).
    bodies_dirty: bool,
    /// The rayon pool's other threads, kept awake while the fleet steps on every core.
    keep_awake: keep_awake::KeepAwake,
    /// The sonar layouts the robots share (one per model in use).
    sonar_layouts: Vec<Arc<SonarLayout>>,
    /// Robots whose clients the core gave output (or a close) to be woken for, since the
    /// server last took them ([`SimCore::take_ready`]); each listed once (`ready_mark`).
    ready: Vec<RobotIndex>,
    ready_mark: Vec<bool>,
    /// What a step's session cycles left, gone through at its end (kept for the next).
    cycled: Vec<step::Cycled>,
}

impl SimCore {
    /// A simulation of `world` with no robots yet.
    pub fn new(cfg: SimConfig, world: World) -> Self {
        let bodies = Bodies::new(&RobotModel::for_subclass(&cfg.model).body, &world);
        Self {
            bodies,
            quiet: false,
            bodies_dirty: false,
            keep_awake: keep_awake::KeepAwake::default(),
            sonar_layouts: Vec::new(),
            ready: Vec::new(),
            ready_mark: Vec::new(),
            cycled: Vec::new(),
            cfg,
            world: Arc::new(world),
            master_map: false,
            slots: Vec::new(),
            time: 0.0,
            steps: 0,
            exit: None,
            placed: 0,
            spawn: None,
            map_requests: Vec::new(),
            map_loading: false,
            exit_by: None,
        }
    }

    /// Simulated seconds since start.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Physics steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The world, for scoring and display.
    pub fn world(&self) -> Arc<World> {
        Arc::clone(&self.world)
    }

    /// The exit code a client asked for with SIM_EXIT.
    pub fn exit_requested(&self) -> Option<i32> {
        self.exit
    }

    /// Adds a robot in free space (see [`crate::spawn`]): its own `--start` pose if one was
    /// given for it and is free, else the start pose (the world's, or the first `--start`),
    /// else 1 m further in −y per robot as MobileSim places them, else the free place nearest
    /// the start. If every place is taken it goes to the start anyway (a fleet of fixed
    /// robots must have all its members; [`SimCore::try_add_robot`] refuses instead, and
    /// [`SimCore::fleet_fits`] tells beforehand).
    pub fn add_robot(&mut self, kind: SessionKind, transient: bool) -> RobotIndex {
        match self.try_add_robot(kind, transient) {
            Ok(i) => i,
            Err(_) => {
                let base = self.base_pose();
                tracing::warn!(
                    x_mm = base.translation.x,
                    y_mm = base.translation.y,
                    "no free place for another robot; it starts at the start pose, overlapping"
                );
                let i = self.add_robot_at(kind, transient, base);
                tracing::info!(robot = i, "robot placed at the start pose");
                i
            }
        }
    }

    /// [`SimCore::add_robot`], or [`AttachError::NoRoom`] when no free place is left.
    pub fn try_add_robot(
        &mut self,
        kind: SessionKind,
        transient: bool,
    ) -> Result<RobotIndex, AttachError> {
        let base = self.base_pose();
        let others: Vec<Point2<f64>> = self
            .slots
            .iter()
            .flatten()
            .map(|s| s.robot.true_pose.translation.vector.into())
            .collect();
        let own = self.own_start();
        let pose = if let Some(p) = own {
            p
        } else if others.is_empty() {
            // The first robot goes where the map says: no need to survey the free space.
            base
        } else {
            let radius = self.spawn_radius();
            let area = match &self.spawn {
                Some(a) => Arc::clone(a),
                None => {
                    let a = Arc::new(SpawnArea::new(
                        &self.world,
                        base.translation.vector.into(),
                        radius,
                    ));
                    self.spawn = Some(Arc::clone(&a));
                    a
                }
            };
            area.choose(base.rotation.angle(), &others, radius)
                .ok_or(AttachError::NoRoom)?
        };
        let i = self.add_robot_at(kind, transient, pose);
        if self.quiet {
            return Ok(i);
        }
        tracing::info!(
            robot = i,
            x_mm = pose.translation.x,
            y_mm = pose.translation.y,
            th_deg = pose.rotation.angle().to_degrees(),
            "robot placed"
        );
        Ok(i)
    }

    /// Where `n` robots would start in this world (what `--robots n` gets), found by placing
    /// them in a scratch copy; `Err(k)` if only `k` fit before robots would overlap. Given
    /// back as the start poses (`start`, `more_starts`), the fleet is placed without the
    /// search being done again.
    pub fn fleet_poses(
        cfg: &SimConfig,
        world: &World,
        n: usize,
    ) -> Result<Vec<Isometry2<f64>>, usize> {
        let mut scratch = SimCore::new(cfg.clone(), world.clone());
        scratch.quiet = true;
        let mut poses = Vec::with_capacity(n);
        for _ in 0..n {
            match scratch.try_add_robot(SessionKind::MobileSim, false) {
                Ok(i) => poses.extend(scratch.robot(i).map(|r| r.true_pose)),
                Err(_) => return Err(poses.len()),
            }
        }
        Ok(poses)
    }

    /// How many of `n` robots fit in this world from its start ([`SimCore::fleet_poses`]).
    pub fn fleet_fits(cfg: &SimConfig, world: &World, n: usize) -> usize {
        Self::fleet_poses(cfg, world, n).map_or_else(|k| k, |p| p.len())
    }

    /// The next robot's own `--start` pose, if it has one and it is free.
    fn own_start(&self) -> Option<Isometry2<f64>> {
        let k = self.placed.checked_sub(1)?;
        let pose = *self.cfg.more_starts.get(k)?;
        let body = RobotModel::for_subclass(&self.cfg.model).body;
        let at: Vec<Point2<f64>> = body.iter().map(|v| pose * v).collect();
        if Scene::new(&self.world, &self.bodies, None).touches(&at) {
            tracing::warn!(
                robot = self.placed,
                x_mm = pose.translation.x,
                y_mm = pose.translation.y,
                "this robot's --start overlaps a wall or a robot; it goes to a free place instead"
            );
            return None;
        }
        Some(pose)
    }

    /// The room a robot needs around its centre to turn in place: its body's farthest corner
    /// (337 mm for a P3-DX, more than the parameter file's 250 mm RobotRadius).
    fn spawn_radius(&self) -> f64 {
        let model = RobotModel::for_subclass(&self.cfg.model);
        model
            .body
            .iter()
            .map(|p| p.coords.norm())
            .fold(model.params.robot_radius, f64::max)
    }

    fn base_pose(&self) -> Isometry2<f64> {
        self.cfg.start.unwrap_or_else(|| self.world.start_pose())
    }

    /// Adds a robot at a given true pose.
    pub fn add_robot_at(
        &mut self,
        kind: SessionKind,
        transient: bool,
        pose: Isometry2<f64>,
    ) -> RobotIndex {
        let mut rc = self.cfg.robot_config();
        rc.seed = self.cfg.seed.wrapping_add(self.placed as u64 * 7919);
        rc.motors_at_start = kind == SessionKind::MobileSim;
        let mut robot = SimRobot::new(rc, pose);
        robot.share_sonar_layout(&mut self.sonar_layouts);
        robot.start_clock(self.time);
        if self.cfg.keep_trajectory {
            robot.keep_trajectory();
        }
        self.placed += 1;
        let pose = robot.true_pose;
        let slot = Slot {
            robot,
            kind,
            conn: None,
            transient,
            generation: 0,
            alone_since: self.time,
            sonar_quiet: false,
        };
        let i = match self.slots.iter().position(Option::is_none) {
            Some(i) => {
                if let Some(s) = self.slots.get_mut(i) {
                    *s = Some(slot);
                }
                i
            }
            None => {
                self.slots.push(Some(slot));
                self.slots.len() - 1
            }
        };
        self.bodies.place(i, pose);
        i
    }

    /// Removes robot `i` (its client, if any, is dropped): it is no longer in the world.
    pub fn remove_robot(&mut self, i: RobotIndex) {
        if let Some(s) = self.slots.get_mut(i) {
            if s.is_some() {
                *s = None;
                self.bodies.remove(i);
            }
        }
    }

    /// The bodies of every robot, as the sensors meet them.
    pub fn bodies(&self) -> &Bodies {
        &self.bodies
    }

    /// What robot `i` meets: the walls and every other robot.
    pub fn scene(&self, i: RobotIndex) -> Scene<'_> {
        Scene::new(&self.world, &self.bodies, Some(i))
    }

    /// Indices of the robots.
    pub fn robots(&self) -> Vec<RobotIndex> {
        (0..self.slots.len())
            .filter(|i| self.slot(*i).is_some())
            .collect()
    }

    fn slot(&self, i: RobotIndex) -> Option<&Slot> {
        self.slots.get(i).and_then(Option::as_ref)
    }

    fn slot_mut(&mut self, i: RobotIndex) -> Option<&mut Slot> {
        self.slots.get_mut(i).and_then(Option::as_mut)
    }

    /// A robot, for inspection.
    pub fn robot(&self, i: RobotIndex) -> Option<&SimRobot> {
        self.slot(i).map(|s| &s.robot)
    }

    /// A robot, for tests and scripted scenarios.
    pub fn robot_mut(&mut self, i: RobotIndex) -> Option<&mut SimRobot> {
        // It may be moved: its body is looked up again before the next step.
        self.bodies_dirty = true;
        self.slot_mut(i).map(|s| &mut s.robot)
    }

    /// The robot's recorded true trajectory.
    pub fn trajectory(&self, i: RobotIndex) -> Vec<TrajectoryPoint> {
        self.robot(i)
            .map(|r| r.trajectory().to_vec())
            .unwrap_or_default()
    }

    /// Attaches a new client to robot `i` and returns its generation (see
    /// [`SimCore::generation`]). A firmware robot keeps its session state across clients (it
    /// may still be open); a MobileSim robot gets a fresh session. A MobileSim robot whose
    /// client has not completed the handshake goes to the new client: one silent connection
    /// must not hold a robot's port (MobileSim served nobody else for 10 s).
    pub fn attach(&mut self, i: RobotIndex) -> Result<u64, AttachError> {
        let now = self.time;
        let scfg = self.session_config();
        let slot = self.slot_mut(i).ok_or(AttachError::NoRobot(i))?;
        if let Some(c) = &mut slot.conn {
            if slot.kind == SessionKind::Firmware {
                // The line is the same; the new client inherits whatever state it is in.
                c.closing = None;
                c.decoder = FrameDecoder::new();
                return Ok(slot.generation);
            }
            if c.session.connected() && c.closing.is_none() {
                return Err(AttachError::Busy(i));
            }
            tracing::info!(
                robot = i,
                "a new client takes the robot from one that never completed the handshake"
            );
            c.session.on_disconnect(&mut slot.robot);
        }
        slot.generation += 1;
        let mut scfg = scfg;
        scfg.kind = slot.kind;
        if std::mem::take(&mut slot.sonar_quiet) {
            // Its sonar fell quiet while nobody was there (see `step`): it starts now, not
            // with a burst of every firing missed since.
            slot.robot.restart_sonar();
        }
        slot.conn = Some(Conn {
            session: Session::new(scfg, now),
            decoder: FrameDecoder::new(),
            outbox: BytesMut::new(),
            closing: None,
            frames_this_second: 0,
            second: now.floor() as i64,
            pending_baud: None,
            deferred: Vec::new(),
        });
        Ok(slot.generation)
    }

    /// Which client robot `i` is serving: the value [`SimCore::attach`] returned to it.
    pub fn generation(&self, i: RobotIndex) -> Option<u64> {
        self.slot(i).map(|s| s.generation)
    }

    fn session_config(&self) -> SessionConfig {
        let step_ms = (self.cfg.step * 1000.0).round().clamp(1.0, 65535.0) as u16;
        let real_ms = if self.cfg.speed > 0.0 {
            (self.cfg.step * 1000.0 / self.cfg.speed)
                .round()
                .clamp(0.0, 65535.0) as u16
        } else {
            0
        };
        SessionConfig {
            kind: SessionKind::MobileSim,
            name: self.cfg.name.clone(),
            sip_cycle: self.cfg.sip_cycle,
            watchdog: self.cfg.watchdog,
            handshake_timeout: 10.0,
            step_ms,
            real_step_ms: real_ms,
            bumpers: self.cfg.bumpers,
        }
    }

    /// Feeds bytes received from robot `i`'s client. With MobileSim timing they wait for the
    /// end of the current update, as MobileSim reads its clients once per update.
    pub fn feed(&mut self, i: RobotIndex, bytes: &[u8]) {
        if self.cfg.mobilesim_timing {
            if let Some(c) = self.slot_mut(i).and_then(|s| s.conn.as_mut()) {
                c.deferred.extend_from_slice(bytes);
            }
            return;
        }
        self.process(i, bytes);
    }

    fn process(&mut self, i: RobotIndex, bytes: &[u8]) {
        let now = self.time;
        let mut actions = Vec::new();
        let world = Arc::clone(&self.world);
        let Some(slot) = self.slots.get_mut(i).and_then(Option::as_mut) else {
            return;
        };
        let Some(conn) = slot.conn.as_mut() else {
            return;
        };
        if conn.closing.is_some() {
            return;
        }
        conn.decoder.push(bytes);
        while let Some(frame) = conn.decoder.next_frame() {
            let sec = now.floor() as i64;
            if sec != conn.second {
                conn.second = sec;
                conn.frames_this_second = 0;
            }
            conn.frames_this_second += 1;
            if conn.frames_this_second > FLOOD_FRAMES_PER_SECOND {
                tracing::warn!(robot = i, "client floods commands; dropping it");
                conn.closing = Some("client flooded commands");
                break;
            }
            conn.session
                .on_frame(now, frame, &mut slot.robot, &mut conn.outbox, &mut actions);
            // Moves take effect before the next command (a SIMSTAT right after SIM_SET_POSE
            // reports the new pose).
            actions.retain(|a| {
                let to = match a {
                    Action::SetPose(p) => *p,
                    Action::Reset => slot.robot.home,
                    _ => return true,
                };
                let scene = Scene::new(&world, &self.bodies, Some(i));
                if scene.touches(&slot.robot.body_at(&to)) {
                    conn.session.stats.refused_poses += 1;
                    tracing::warn!(
                        robot = i,
                        x_mm = to.translation.x,
                        y_mm = to.translation.y,
                        "SIM_SET_POSE/SIM_RESET refused: the robot would overlap a wall or another robot there"
                    );
                } else {
                    match a {
                        Action::Reset => slot.robot.reset_to_home(),
                        _ => slot.robot.teleport(to),
                    }
                    self.bodies.place(i, to);
                }
                false
            });
        }
        self.apply(i, actions);
    }

    /// The client of robot `i` went away.
    pub fn detach(&mut self, i: RobotIndex) {
        let now = self.time;
        let Some(slot) = self.slot_mut(i) else { return };
        if let Some(conn) = slot.conn.as_mut() {
            conn.session.on_disconnect(&mut slot.robot);
        }
        match slot.kind {
            // Firmware keeps its session (and may keep sending SIPs into the void).
            SessionKind::Firmware => {}
            SessionKind::MobileSim => {
                slot.conn = None;
                slot.alone_since = now;
            }
        }
        if slot.transient {
            if let Some(s) = self.slots.get_mut(i) {
                *s = None;
            }
            self.bodies.remove(i);
        }
    }

    /// Bytes waiting for robot `i`'s client.
    pub fn take_output(&mut self, i: RobotIndex) -> Bytes {
        self.slot_mut(i)
            .and_then(|s| s.conn.as_mut())
            .map(|c| c.outbox.split().freeze())
            .unwrap_or_default()
    }

    /// [`SimCore::take_output`] appended to `out`: the client's outbox keeps its room and
    /// `out` is the caller's to reuse, so a client sent ten SIPs a second allocates nothing.
    pub fn take_output_into(&mut self, i: RobotIndex, out: &mut Vec<u8>) {
        if let Some(c) = self.slot_mut(i).and_then(|s| s.conn.as_mut()) {
            out.extend_from_slice(&c.outbox);
            c.outbox.clear();
        }
    }

    /// Appends to `out` the robots whose clients the core gave output or a close since the
    /// last call: a step's SIPs and replies, a map load's answer, a session closing. Only
    /// those clients need waking after a step, not every client of a thousand. Output that a
    /// client's own bytes produced ([`SimCore::feed`]) is not listed: the task that fed
    /// them takes it next.
    pub fn take_ready(&mut self, out: &mut Vec<RobotIndex>) {
        for i in self.ready.drain(..) {
            if let Some(m) = self.ready_mark.get_mut(i) {
                *m = false;
            }
            out.push(i);
        }
    }

    /// Lists robot `i` for [`SimCore::take_ready`], once however often it is marked (the
    /// list stays as short as the fleet when nobody takes it: a core run without a server).
    fn mark_ready(&mut self, i: RobotIndex) {
        if self.ready_mark.len() <= i {
            self.ready_mark.resize(i + 1, false);
        }
        if let Some(m) = self.ready_mark.get_mut(i) {
            if !*m {
                *m = true;
                self.ready.push(i);
            }
        }
    }

    /// Whether robot `i` has output waiting.
    pub fn has_output(&self, i: RobotIndex) -> bool {
        self.slot(i)
            .and_then(|s| s.conn.as_ref())
            .is_some_and(|c| !c.outbox.is_empty())
    }

    /// Why robot `i`'s connection should be closed, once its output is flushed.
    pub fn closing(&self, i: RobotIndex) -> Option<&'static str> {
        self.slot(i)
            .and_then(|s| s.conn.as_ref())
            .and_then(|c| c.closing)
    }

    /// A baud change the firmware session asked for (taken once).
    pub fn take_baud_change(&mut self, i: RobotIndex) -> Option<u32> {
        self.slot_mut(i)
            .and_then(|s| s.conn.as_mut())
            .and_then(|c| c.pending_baud.take())
    }

    /// The frame decoder counters of robot `i`'s current client.
    pub fn decoder_stats(&self, i: RobotIndex) -> Option<DecoderStats> {
        self.slot(i)
            .and_then(|s| s.conn.as_ref())
            .map(|c| c.decoder.stats())
    }

    /// Whether robot `i`'s session is sending SIPs.
    pub fn sending(&self, i: RobotIndex) -> bool {
        self.slot(i)
            .and_then(|s| s.conn.as_ref())
            .is_some_and(|c| c.session.sending())
    }

    /// Session counters of robot `i`'s client.
    pub fn session_stats(&self, i: RobotIndex) -> Option<crate::session::SessionStats> {
        self.slot(i)
            .and_then(|s| s.conn.as_ref())
            .map(|c| c.session.stats)
    }

    /// SIM_CTRL map loading, first half: the request waits for the server, which reads the
    /// file off the simulation thread ([`crate::maps::load_requested`]) and hands the result
    /// to [`SimCore::finish_map_load`]. Until then every robot runs on the current map.
    fn request_map(&mut self, requester: RobotIndex, path: String, master: bool) {
        if self.master_map && !master {
            tracing::info!(robot = requester, path = ?path, "map load ignored: master-map mode");
            self.send_map_changed(requester, &path, 0);
            return;
        }
        if self.map_loading {
            let e = MapLoadError::Busy { path: path.clone() };
            tracing::warn!(robot = requester, "map load refused: {e}");
            self.send_map_changed(requester, &path, 0);
            return;
        }
        self.map_loading = true;
        self.map_requests.push(MapRequest {
            requester,
            path,
            master,
        });
    }

    /// The map loads asked for since the last call (the server starts reading them).
    pub fn take_map_requests(&mut self) -> Vec<MapRequest> {
        std::mem::take(&mut self.map_requests)
    }

    /// SIM_CTRL map loading, second half: installs the new world for every robot (each goes
    /// to the new start) or keeps the old one, and tells the requester with SIM_MAP_CHANGED.
    pub fn finish_map_load(&mut self, req: MapRequest, loaded: Result<World, MapLoadError>) {
        self.map_loading = false;
        match loaded {
            Ok(world) => {
                tracing::info!(robot = req.requester, path = ?req.path, "map loaded");
                self.bodies = Bodies::new(&RobotModel::for_subclass(&self.cfg.model).body, &world);
                self.world = Arc::new(world);
                self.spawn = None;
                self.master_map = req.master;
                // Every robot goes to a free place of the new map, as a fleet starts.
                let start = self.world.start_pose();
                let radius = self.spawn_radius();
                let area = SpawnArea::new(&self.world, start.translation.vector.into(), radius);
                let mut placed: Vec<Point2<f64>> = Vec::new();
                for (i, slot) in self.slots.iter_mut().enumerate() {
                    let Some(slot) = slot else { continue };
                    let pose = if placed.is_empty() {
                        start
                    } else {
                        area.choose(start.rotation.angle(), &placed, radius)
                            .unwrap_or(start)
                    };
                    placed.push(pose.translation.vector.into());
                    slot.robot.home = pose;
                    slot.robot.teleport(pose);
                    self.bodies.place(i, pose);
                }
                self.spawn = Some(Arc::new(area));
                self.send_map_changed(req.requester, &req.path, 1);
            }
            Err(e) => {
                tracing::warn!(robot = req.requester, "map load refused: {e}");
                self.send_map_changed(req.requester, &req.path, 0);
            }
        }
    }

    /// The robot whose client sent SIM_EXIT, if one did.
    pub fn exit_requested_by(&self) -> Option<RobotIndex> {
        self.exit_by
    }

    fn send_map_changed(&mut self, i: RobotIndex, path: &str, loaded: i8) {
        if let Some(c) = self.slot_mut(i).and_then(|s| s.conn.as_mut()) {
            let p = ServerPacket::SimMapChanged(SimMapChanged {
                user: 0,
                loaded,
                filename: path.to_string(),
            });
            if let Err(e) = p.encode(&mut c.outbox) {
                tracing::error!(error = %e, "could not encode SIM_MAP_CHANGED");
            }
            self.mark_ready(i);
        }
    }
}
