//! One physics step of the whole simulation: every robot moves, then senses and runs its
//! session (on every core when a crowd is in a hurry), then the sessions' actions are taken.

use std::sync::Arc;

use rayon::prelude::*;

use super::{RobotIndex, SimCore, Slot, MAX_OUTBOX};
use crate::fleet::Scene;
use crate::session::{Action, SessionKind};

/// From this many robots on, a step's sensing and sessions run on every core, when the
/// simulation runs faster than real time and the step is called from a rayon pool's thread
/// (`ThreadPool::install` round the loop of steps).
const PARALLEL_MIN_ROBOTS: usize = 16;

/// The fewest robots a thread takes at a time in that case.
const PARALLEL_BLOCK: usize = 8;

/// What a robot's session cycle left the core: whether its client is to be woken (output
/// waiting, or its connection closing) and the actions the session asks.
#[derive(Debug)]
pub(super) struct Cycled {
    i: RobotIndex,
    ready: bool,
    actions: Vec<Action>,
}

/// One session's cycle after its robot's step (SIPs and the rest, into its client's outbox);
/// `None` if it left nothing to do.
fn session_cycle(now: f64, i: RobotIndex, slot: &mut Slot, scene: &Scene<'_>) -> Option<Cycled> {
    let conn = slot.conn.as_mut()?;
    // Nothing to do this step (most steps): nothing sent, nothing asked.
    if conn.closing.is_some() || !conn.session.has_work(now) {
        return None;
    }
    let mut actions = Vec::new();
    let before = conn.outbox.len();
    conn.session
        .on_step(now, &mut slot.robot, scene, &mut conn.outbox, &mut actions);
    if conn.outbox.len() > MAX_OUTBOX {
        conn.outbox.clear();
        match slot.kind {
            // A serial line sends into the void when nobody listens.
            SessionKind::Firmware => {}
            SessionKind::MobileSim => {
                tracing::warn!(robot = i, "client does not read its packets; dropping it");
                conn.closing = Some("client stopped reading");
            }
        }
    }
    // Woken for what this cycle gave it (output left from before woke it then).
    let ready = conn.outbox.len() > before || conn.closing.is_some();
    (ready || !actions.is_empty()).then_some(Cycled { i, ready, actions })
}

/// Whether at least [`PARALLEL_MIN_ROBOTS`] robots have costly work (`of`) this step.
fn busy(slots: &[Option<Slot>], of: impl Fn(&Slot) -> bool) -> bool {
    slots.iter().flatten().filter(|s| of(s)).count() >= PARALLEL_MIN_ROBOTS
}

impl SimCore {
    /// Advances every robot by one physics step and runs every session's cycle.
    pub fn step(&mut self) {
        let dt = self.cfg.step;
        self.steps += 1;
        // From the step count, so the clock does not drift by accumulated rounding.
        self.time = self.steps as f64 * dt;
        let now = self.time;
        let world = Arc::clone(&self.world);
        // A robot moved from outside (a test, a map load) has jumped.
        if std::mem::take(&mut self.bodies_dirty) {
            for (i, slot) in self.slots.iter().enumerate() {
                if let Some(slot) = slot {
                    self.bodies.sync(i, slot.robot.true_pose);
                }
            }
        }
        // Every robot moves, one after the other, among the others where they are now (those
        // before it in the order have moved already), as two robots must not both move into
        // the same gap. Then every robot senses, and its session runs, among the others
        // where this step left them: a robot's sonar, laser and SIP depend on nothing but
        // itself and the poses, so they run on every core for a crowd in a hurry (the same
        // result on any number of threads: each robot draws its own random numbers, in its
        // own order).
        // MobileSim's order within an update instead: move the robots, read the clients,
        // then send the SIPs.
        let one_pass = !self.cfg.mobilesim_timing;
        let mut deferred = Vec::new();
        // A robot that drives into another presses that one's bumper too (its wheels are
        // free): pressed after every robot has moved, so whichever moved first.
        let mut strikes = Vec::new();
        for (i, slot) in self.slots.iter_mut().enumerate() {
            let Some(slot) = slot.as_mut() else { continue };
            slot.robot.unstrike();
            slot.robot
                .move_step(dt, &Scene::new(&world, &self.bodies, Some(i)));
            self.bodies.moved(i, slot.robot.true_pose);
            if let Some(body) = slot.robot.take_pressed() {
                strikes.extend(Scene::new(&world, &self.bodies, Some(i)).pressed_into(&body));
            }
            if !one_pass {
                if let Some(conn) = slot.conn.as_mut() {
                    if !conn.deferred.is_empty() {
                        deferred.push((i, std::mem::take(&mut conn.deferred)));
                    }
                }
            }
        }
        self.bodies.end_step();
        for (k, point) in strikes {
            if let Some(Some(slot)) = self.slots.get_mut(k) {
                slot.robot.struck_at(point);
            }
        }
        let bodies = &self.bodies;
        let sense = |i: usize, slot: &mut Option<Slot>| -> Option<Cycled> {
            let slot = slot.as_mut()?;
            // What its moves know of the walls around it spares the beams that meet another
            // robot nearer a look at the walls.
            let scene = Scene::new(&world, bodies, Some(i))
                .knowing_walls_beyond(slot.robot.wall_clearance());
            // Nobody would be sent what the sonar of a robot long without a client reads:
            // its ring falls quiet (and starts afresh when one attaches, `SimCore::attach`).
            if slot.sonar_wanted(now) {
                slot.robot.sense(&scene);
            } else {
                slot.sonar_quiet = true;
                slot.robot.finish_move();
            }
            if one_pass {
                session_cycle(now, i, slot, &scene)
            } else {
                None
            }
        };
        // On every core only faster than real time (or flat out): at real time a step has
        // its 10 ms to spare, and handing the work to other threads only costs CPU. And only
        // from a thread of a rayon pool, which takes its own share and lets the others steal
        // theirs: from any other thread each step hands all of it over and waits, which on
        // this project's 2-core machine was slower than one thread doing it all.
        // And only in a step with enough costly work to share (sonar firing, SIPs going out):
        // the others cost less than handing them out (most steps, as a fleet started
        // together fires and reports together).
        let hurried = self.cfg.speed <= 0.0 || self.cfg.speed > 1.0;
        // The cheap tests first: asking rayon costs a lone robot's step more than it saves.
        let on_every_core = hurried
            && self.slots.len() >= PARALLEL_MIN_ROBOTS
            && rayon::current_thread_index().is_some()
            && rayon::current_num_threads() > 1;
        if on_every_core {
            self.keep_awake.step();
        }
        let sip_due = |s: &Slot| s.conn.as_ref().is_some_and(|c| c.session.sip_due(now));
        let parallel = on_every_core
            && busy(&self.slots, |s| {
                (s.sonar_wanted(now) && s.robot.sonar_fires_by(now)) || (one_pass && sip_due(s))
            });
        // Kept from step to step: a step that sends SIPs lists every robot with a client.
        let mut cycled = std::mem::take(&mut self.cycled);
        cycled.clear();
        if parallel {
            cycled.par_extend(
                self.slots
                    .par_iter_mut()
                    .enumerate()
                    .with_min_len(PARALLEL_BLOCK)
                    .filter_map(|(i, slot)| sense(i, slot)),
            );
        } else {
            for (i, slot) in self.slots.iter_mut().enumerate() {
                if let Some(c) = sense(i, slot) {
                    cycled.push(c);
                }
            }
        }
        if !one_pass {
            for (i, bytes) in deferred {
                self.process(i, &bytes);
                // Its replies, or its close (a flood), are this step's news too: the
                // client's task is not the one that fed them now, so it waits to be woken.
                if self.has_output(i) || self.closing(i).is_some() {
                    self.mark_ready(i);
                }
            }
            let bodies = &self.bodies;
            let cycle = |i: usize, slot: &mut Option<Slot>| {
                let slot = slot.as_mut()?;
                let scene = Scene::new(&world, bodies, Some(i));
                session_cycle(now, i, slot, &scene)
            };
            if on_every_core && busy(&self.slots, sip_due) {
                cycled.par_extend(
                    self.slots
                        .par_iter_mut()
                        .enumerate()
                        .with_min_len(PARALLEL_BLOCK)
                        .filter_map(|(i, slot)| cycle(i, slot)),
                );
            } else {
                for (i, slot) in self.slots.iter_mut().enumerate() {
                    cycled.extend(cycle(i, slot));
                }
            }
        }
        for Cycled { i, ready, actions } in cycled.drain(..) {
            if ready {
                self.mark_ready(i);
            }
            if !actions.is_empty() {
                self.apply(i, actions);
            }
        }
        self.cycled = cycled;
    }

    pub(super) fn apply(&mut self, i: RobotIndex, actions: Vec<Action>) {
        for a in actions {
            match a {
                Action::Close(why) => {
                    tracing::info!(robot = i, why, "closing the connection");
                    if let Some(c) = self.slot_mut(i).and_then(|s| s.conn.as_mut()) {
                        c.closing = Some(why);
                        self.mark_ready(i);
                    }
                }
                Action::Exit(code) => {
                    tracing::warn!(
                        robot = i,
                        code,
                        "a client sent SIM_EXIT: the simulator exits"
                    );
                    self.exit = Some(code);
                    self.exit_by = Some(i);
                }
                Action::SetBaud(b) => {
                    if let Some(c) = self.slot_mut(i).and_then(|s| s.conn.as_mut()) {
                        c.pending_baud = Some(b);
                    }
                }
                Action::ClearMasterMap => self.master_map = false,
                // Taken in `process`, where the frame was read.
                Action::SetPose(_) | Action::Reset => {}
                Action::LoadMap { path, master } => self.request_map(i, path, master),
            }
        }
    }
}
