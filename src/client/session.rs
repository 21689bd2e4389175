//! The whole client protocol as one sans-IO machine: bytes in, commands out, time passed in.
//!
//! A [`Session`] runs the [`Handshake`], then the connected phase: every packet updates the
//! [`RobotState`] through the [`Tracker`]; every SIP is a robot cycle that runs the
//! [`Reflector`] (keep-alive). If SIPs stop, a cycle still runs every two cycle times, so
//! the robot's watchdog keeps being fed; after the link timeout (8 s) without a SIP, or on a
//! controller-reset packet, the session reports the link lost. [`Session::close`] stops the
//! wheels, disables the motors and CLOSEs the robot so the next connect succeeds at once.
//!
//! The async [`super::connection`] task owns the transport and drives this; replay
//! verification drives it from a capture with the recorded timestamps.
//!
//! Why one file: the session is one sans-IO machine whose phases (handshake, running, over)
//! hand the same queues to each other; splitting the phases would put one transition table in
//! several files. Tests are in `session_tests.rs`.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

use p3d_protocol::odometry::PoseMm;
use p3d_protocol::packet::{ConfigPacket, ServerPacket};
use p3d_protocol::params::RobotParams;
use p3d_protocol::{Command, PacketDecoder, ParseError};

use super::config::{aria, ClientConfig};
use super::handshake::{Action, Connected, Handshake, HandshakeError};
use super::reflector::{Limit, Limits, Reflector};
use super::state::{RobotEvent, RobotState, Tracker};

/// What the session wants done, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// Encode and send a command.
    Send(Command),
    /// Send raw bytes.
    SendRaw(&'static [u8]),
    /// Flush, then change the local serial rate.
    SetBaud(u32),
    /// Something happened.
    Event(RobotEvent),
    /// The handshake failed; the session is over.
    Failed(HandshakeError),
    /// The link is lost; the session is over (a new one may resume from it).
    LinkLost(String),
    /// Everything for a clean close has been output; flush and drop the link.
    Closed,
}

/// A command from the application.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// ENABLE 1 / ENABLE 0.
    EnableMotors(bool),
    /// SONAR 1 / SONAR 0.
    EnableSonar(bool),
    /// VEL, mm/s (sent at the next cycle and refreshed).
    SetVel(f64),
    /// RVEL, deg/s.
    SetRotVel(f64),
    /// VEL2 wheel speeds, mm/s.
    SetVel2 {
        /// Left wheel.
        left: f64,
        /// Right wheel.
        right: f64,
    },
    /// HEAD to a global heading, degrees.
    SetHeading(f64),
    /// HEAD to the current heading plus this, degrees (as an absolute HEAD).
    SetDeltaHeading(f64),
    /// MOVE by mm.
    MoveBy(f64),
    /// VEL 0, RVEL 0 now.
    Stop,
    /// ESTOP now, then hold VEL 0, RVEL 0.
    EStop,
    /// Stop commanding motion; PULSE keeps the link alive.
    Release,
    /// A maximum, acceleration or deceleration (positive values; 0 leaves the firmware's).
    SetLimit(Limit, f64),
    /// CONFIG.
    RequestConfig,
    /// ENCODER 2 / ENCODER 0.
    RequestEncoders(bool),
    /// IOREQUEST 2 / IOREQUEST 0.
    RequestIo(bool),
    /// SIM_STAT: 0 stop, 1 once, 2 before every SIP.
    SimStat(i16),
    /// SIM_SET_POSE (true pose), mm, mm, degrees.
    SimSetPose {
        /// mm
        x: i32,
        /// mm
        y: i32,
        /// degrees
        th: i32,
    },
    /// SIM_LRF_ENABLE 1 / 0.
    Laser(bool),
    /// ARIA `moveTo`: make the current global pose this one.
    MoveTo(PoseMm),
    /// Any command, sent as is.
    Raw(Command),
}

/// The session is not in a state that can take commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("not connected to the robot")]
pub struct NotConnected;

/// What carries over to the next session after a lost link.
#[derive(Debug, Clone)]
pub struct Resume {
    started: Instant,
    running: Option<Running>,
    state: RobotState,
}

#[derive(Debug, Clone)]
struct Running {
    tracker: Tracker,
    reflector: Reflector,
    cycle: Duration,
    last_sip: Instant,
    last_cycle: Instant,
}

#[derive(Debug)]
enum Phase {
    Handshake(Box<Handshake>),
    Running(Box<Running>),
    Over,
}

/// The sans-IO client. See the module docs.
#[derive(Debug)]
pub struct Session {
    cfg: ClientConfig,
    phase: Phase,
    decoder: PacketDecoder,
    /// Every packet decoded, for the link's stream (`Some` once [`Session::publish`] is
    /// called; nothing is copied otherwise).
    published: Option<VecDeque<ServerPacket>>,
    /// When bytes last arrived.
    last_input: Option<Instant>,
    out: VecDeque<Output>,
    cmds: VecDeque<Command>,
    events: VecDeque<RobotEvent>,
    state: RobotState,
    started: Instant,
    resumed: Option<Box<Running>>,
    connected: Option<Connected>,
    dirty: bool,
    last_bad: u64,
}

impl Session {
    /// A session that starts its handshake at `now`.
    pub fn new(cfg: ClientConfig, now: Instant) -> Self {
        let state = RobotState::new(&cfg.sonar);
        Self::build(cfg, now, now, state, None)
    }

    /// A session that continues after a lost link: the same time base, the pose and the
    /// setpoints carry over.
    pub fn resume(cfg: ClientConfig, now: Instant, from: Resume) -> Self {
        Self::build(
            cfg,
            now,
            from.started,
            from.state,
            from.running.map(Box::new),
        )
    }

    fn build(
        cfg: ClientConfig,
        now: Instant,
        started: Instant,
        state: RobotState,
        resumed: Option<Box<Running>>,
    ) -> Self {
        let hs = Handshake::new(cfg.handshake.clone(), now);
        Self {
            cfg,
            phase: Phase::Handshake(Box::new(hs)),
            decoder: PacketDecoder::new(),
            published: None,
            last_input: None,
            out: VecDeque::new(),
            cmds: VecDeque::new(),
            events: VecDeque::new(),
            state,
            started,
            resumed,
            connected: None,
            dirty: false,
            last_bad: 0,
        }
    }

    /// What to carry into the next session after this one lost its link.
    pub fn into_resume(self) -> Resume {
        let running = match self.phase {
            Phase::Running(r) => Some(*r),
            _ => self.resumed.map(|r| *r),
        };
        let mut state = self.state;
        state.link.connected = false;
        state.link.stale = true;
        Resume {
            started: self.started,
            running,
            state,
        }
    }

    /// The robot state.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// Replay verification: the keep-alive command `c` is taken as sent at `at`
    /// (see [`Reflector::reanchor`]).
    pub fn reanchor_keepalive(&mut self, c: &Command, at: Instant) {
        if let Phase::Running(r) = &mut self.phase {
            r.reflector.reanchor(c, at);
        }
    }

    /// Counts an event the application's channel had no room for.
    pub fn note_dropped_event(&mut self) {
        self.state.link.dropped_events += 1;
    }

    /// Whether the state changed since the last call (a SIP arrived).
    pub fn take_dirty(&mut self) -> bool {
        std::mem::take(&mut self.dirty)
    }

    /// The handshake result, once connected.
    pub fn connected(&self) -> Option<&Connected> {
        self.connected.as_ref()
    }

    /// Whether the handshake is done and the link is up.
    pub fn is_running(&self) -> bool {
        matches!(self.phase, Phase::Running(_))
    }

    /// Whether the session has ended (failed, lost or closed).
    pub fn is_over(&self) -> bool {
        matches!(self.phase, Phase::Over)
    }

    /// Seconds since the (first) session started.
    pub fn secs(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.started).as_secs_f64()
    }

    /// The next output.
    pub fn poll_output(&mut self) -> Option<Output> {
        self.out.pop_front()
    }

    /// When [`Session::on_timeout`] must be called next.
    pub fn poll_timeout(&self) -> Option<Instant> {
        match &self.phase {
            Phase::Handshake(h) => h.poll_timeout(),
            Phase::Running(r) => {
                Some((r.last_sip + self.cfg.link_timeout).min(r.last_cycle + 2 * r.cycle))
            }
            Phase::Over => None,
        }
    }

    /// Keeps a copy of every packet decoded from now on, for [`Session::poll_packet`].
    pub fn publish(&mut self) {
        self.published.get_or_insert_with(VecDeque::new);
    }

    /// The next packet decoded since the last call (with [`Session::publish`]), in order.
    pub fn poll_packet(&mut self) -> Option<ServerPacket> {
        self.published.as_mut()?.pop_front()
    }

    /// When bytes last arrived from the robot.
    pub fn last_input(&self) -> Option<Instant> {
        self.last_input
    }

    /// The link is gone: the packets behind incomplete frame candidates, if any, are
    /// decoded for the stream (as a recording's reader will find them), not acted on.
    pub fn end_stream(&mut self) {
        let mut d = std::mem::take(&mut self.decoder);
        d.finish(|p| {
            if let (Ok(p), Some(q)) = (p, self.published.as_mut()) {
                q.push_back(p);
            }
        });
        self.decoder = d;
    }

    /// Bytes arrived from the robot.
    pub fn on_bytes(&mut self, now: Instant, bytes: &[u8]) {
        if let Phase::Handshake(h) = &mut self.phase {
            h.note_input(bytes.len(), 0);
        }
        self.last_input = Some(now);
        let mut d = std::mem::take(&mut self.decoder);
        d.push(bytes, |p| self.on_parsed(now, p));
        self.decoder = d;
        let stats = self.decoder.stats();
        if let Phase::Handshake(h) = &mut self.phase {
            h.note_input(0, stats.bad_checksum - self.last_bad);
        }
        self.last_bad = stats.bad_checksum;
        let l = &mut self.state.link;
        l.frames = stats.frames;
        l.bad_checksums = stats.bad_checksum;
        l.resyncs = stats.resyncs;
        l.bytes_skipped = stats.bytes_skipped;
        self.after(now);
    }

    fn on_parsed(&mut self, now: Instant, p: Result<ServerPacket, ParseError>) {
        match p {
            Ok(p) => {
                self.on_packet(now, &p);
                if let Some(q) = self.published.as_mut() {
                    q.push_back(p);
                }
            }
            Err(e) => {
                self.state.link.parse_errors += 1;
                tracing::debug!(error = %e, "packet did not parse");
            }
        }
    }

    fn on_packet(&mut self, now: Instant, p: &ServerPacket) {
        let t_s = self.secs(now);
        if let (ServerPacket::Reset { id, .. }, Phase::Running(_)) = (p, &self.phase) {
            self.lose(format!("the robot's controller reset (packet 0x{id:02x})"));
            return;
        }
        match &mut self.phase {
            Phase::Handshake(h) => h.on_packet(now, p),
            Phase::Running(r) => {
                if r.tracker
                    .on_packet(t_s, p, &mut self.state, &mut self.events)
                {
                    r.last_sip = now;
                    r.last_cycle = now;
                    let off = r.tracker.raw_offset_deg();
                    r.reflector.on_cycle(now, off, &mut self.cmds);
                    self.dirty = true;
                }
            }
            Phase::Over => {}
        }
    }

    /// The connected phase ends: keep what a resumed session needs.
    fn lose(&mut self, reason: String) {
        if let Phase::Running(r) = std::mem::replace(&mut self.phase, Phase::Over) {
            self.resumed = Some(r);
        }
        self.events.push_back(RobotEvent::LinkLost { reason });
    }

    /// Time passed.
    pub fn on_timeout(&mut self, now: Instant) {
        match &mut self.phase {
            Phase::Handshake(h) => h.on_timeout(now),
            Phase::Running(r) => {
                if now.saturating_duration_since(r.last_sip) >= self.cfg.link_timeout {
                    let secs = self.cfg.link_timeout.as_secs_f64();
                    self.lose(format!("no SIP from the robot for {secs:.1} s"));
                } else if now >= r.last_cycle + 2 * r.cycle {
                    // No SIP this cycle: keep the robot's watchdog fed anyway.
                    r.last_cycle = now;
                    let off = r.tracker.raw_offset_deg();
                    r.reflector.on_cycle(now, off, &mut self.cmds);
                }
            }
            Phase::Over => {}
        }
        self.after(now);
    }

    /// The link failed (I/O error or end of stream).
    pub fn on_link_error(&mut self, now: Instant, reason: &str) {
        if matches!(self.phase, Phase::Over) {
            return;
        }
        if let Phase::Handshake(_) = self.phase {
            // Reported as the connection error by the caller.
            self.phase = Phase::Over;
            return;
        }
        self.lose(reason.to_string());
        self.after(now);
    }

    /// An application command.
    pub fn request(&mut self, now: Instant, req: Request) -> Result<(), NotConnected> {
        let Phase::Running(r) = &mut self.phase else {
            return Err(NotConnected);
        };
        let c = &mut self.cmds;
        match req {
            Request::EnableMotors(on) => c.push_back(Command::Enable(on)),
            Request::EnableSonar(on) => c.push_back(Command::Sonar(i16::from(on))),
            Request::SetVel(v) => r.reflector.set_vel(v),
            Request::SetRotVel(v) => r.reflector.set_rot_vel(v),
            Request::SetVel2 { left, right } => r.reflector.set_vel2(left, right),
            Request::SetHeading(h) => r.reflector.set_heading(h),
            Request::SetDeltaHeading(d) => r.reflector.set_heading(self.state.pose.th_deg + d),
            Request::MoveBy(mm) => r.reflector.move_by(mm),
            Request::Stop => c.extend(r.reflector.stop()),
            Request::EStop => c.push_back(r.reflector.e_stop()),
            Request::Release => r.reflector.release(),
            Request::SetLimit(l, v) => r.reflector.set_limit(l, v),
            Request::RequestConfig => c.push_back(Command::Config),
            Request::RequestEncoders(on) => c.push_back(Command::Encoder(if on { 2 } else { 0 })),
            Request::RequestIo(on) => c.push_back(Command::IoRequest(if on { 2 } else { 0 })),
            Request::SimStat(m) => c.push_back(Command::SimStat(m)),
            Request::SimSetPose { x, y, th } => c.push_back(Command::SimSetPose { x, y, th }),
            Request::Laser(on) => c.push_back(Command::SimLrfEnable {
                value: i16::from(on),
                laser: None,
            }),
            Request::MoveTo(p) => {
                r.tracker.move_to(p, &mut self.state);
                self.dirty = true;
            }
            Request::Raw(cmd) => c.push_back(cmd),
        }
        self.after(now);
        Ok(())
    }

    /// Starts a clean close: stop, ENABLE 0, CLOSE (when the robot was opened), then
    /// [`Output::Closed`].
    pub fn close(&mut self, now: Instant) {
        match &self.phase {
            Phase::Running(_) => {
                if self.cfg.stop_on_close {
                    self.cmds.extend([Command::Vel(0), Command::RVel(0)]);
                }
                self.cmds.extend([Command::Enable(false), Command::Close]);
            }
            Phase::Handshake(h) if h.is_open() => {
                self.cmds.extend([Command::Enable(false), Command::Close]);
            }
            _ => {}
        }
        if let Phase::Running(r) = std::mem::replace(&mut self.phase, Phase::Over) {
            self.resumed = Some(r);
        }
        self.state.link.connected = false;
        self.state.link.stale = true;
        self.dirty = true;
        self.after(now);
        self.out.push_back(Output::Closed);
    }

    /// Moves what the parts produced into the output queue, and handles the handshake's end.
    fn after(&mut self, now: Instant) {
        if let Phase::Handshake(h) = &mut self.phase {
            while let Some(a) = h.poll_action() {
                self.out.push_back(match a {
                    Action::Send(c) => Output::Send(c),
                    Action::SendRaw(b) => Output::SendRaw(b),
                    Action::SetBaud(b) => {
                        self.decoder.frames_mut().clear();
                        Output::SetBaud(b)
                    }
                });
            }
            match h.take_outcome() {
                Some(Ok(c)) => self.start_running(now, c),
                Some(Err(e)) => {
                    self.phase = Phase::Over;
                    self.out.push_back(Output::Failed(e));
                }
                None => {}
            }
        }
        while let Some(c) = self.cmds.pop_front() {
            self.out.push_back(Output::Send(c));
        }
        let lost = matches!(self.phase, Phase::Over) && self.state.link.connected;
        while let Some(e) = self.events.pop_front() {
            if let RobotEvent::LinkLost { reason } = &e {
                let reason = reason.clone();
                self.out.push_back(Output::Event(e));
                self.out.push_back(Output::LinkLost(reason));
            } else {
                self.out.push_back(Output::Event(e));
            }
        }
        if lost {
            self.state.link.connected = false;
            self.state.link.stale = true;
            self.dirty = true;
        }
    }

    fn start_running(&mut self, now: Instant, c: Connected) {
        let cycle = c
            .config
            .as_ref()
            .map(|k| u64::from(k.sip_cycle_ms))
            .filter(|ms| *ms > 0)
            .map_or(aria::CYCLE, Duration::from_millis);
        let mut running = match self.resumed.take() {
            Some(mut r) => {
                r.tracker.restart();
                r.reflector.resend_all();
                r.cycle = cycle;
                r.last_sip = now;
                r.last_cycle = now;
                self.state.link.reconnects += 1;
                self.events.push_back(RobotEvent::LinkRestored {
                    reconnects: self.state.link.reconnects,
                });
                *r
            }
            None => {
                let tracker = Tracker::new(
                    &c.params,
                    c.config.as_ref(),
                    self.cfg.sonar,
                    &mut self.state,
                );
                let reflector = Reflector::new(
                    self.cfg.reflector,
                    c.params.conversions(),
                    limits(&c.params, c.config.as_ref()),
                );
                Running {
                    tracker,
                    reflector,
                    cycle,
                    last_sip: now,
                    last_cycle: now,
                }
            }
        };
        running.last_cycle = now;
        let st = &mut self.state;
        st.robot = Some(Arc::new(c.robot.clone()));
        st.simulator = c.simulator;
        st.config = c.config.clone().map(Arc::new);
        st.baud = c.baud;
        st.link.connected = true;
        st.link.stale = false;
        st.link.sips = 0;
        self.dirty = true;
        if self.cfg.encoders {
            self.cmds.push_back(Command::Encoder(2));
        }
        if c.simulator && self.cfg.sim_info {
            self.cmds
                .push_back(Command::SimCtrl(p3d_protocol::SimCtrl::RequestSimInfo));
        }
        if c.simulator && self.cfg.true_pose {
            self.cmds.push_back(Command::SimStat(2));
        }
        if c.simulator && self.cfg.laser {
            self.cmds.push_back(Command::SimLrfEnable {
                value: 1,
                laser: None,
            });
        } else if self.cfg.laser {
            tracing::warn!("laser scans are only available from a simulator");
        }
        self.events.push_back(RobotEvent::Connected {
            name: c.robot.name.clone(),
            simulator: c.simulator,
        });
        self.connected = Some(c);
        self.phase = Phase::Running(Box::new(running));
        while let Some(c) = self.cmds.pop_front() {
            self.out.push_back(Output::Send(c));
        }
    }
}

/// The reflector's starting limits, as ARIA derives them (protocol.md §2.3, state 3): with
/// CONFIG, the firmware's current values, overridden by non-zero parameter-file values, and
/// its "top" values as absolute maxima; without, the file's values and maxima.
pub fn limits(params: &RobotParams, config: Option<&ConfigPacket>) -> Limits {
    let file = [
        params.trans_vel_max,
        params.trans_accel,
        params.trans_decel,
        params.rot_vel_max,
        params.rot_accel,
        params.rot_decel,
    ];
    let (firmware, top) = match config {
        Some(c) => (
            [
                f64::from(c.trans_vel_max),
                f64::from(c.trans_accel),
                f64::from(c.trans_decel),
                f64::from(c.rot_vel_max),
                f64::from(c.rot_accel),
                f64::from(c.rot_decel),
            ],
            [
                f64::from(c.trans_vel_top),
                f64::from(c.trans_acc_top),
                f64::from(c.trans_acc_top),
                f64::from(c.rot_vel_top),
                f64::from(c.rot_acc_top),
                f64::from(c.rot_acc_top),
            ],
        ),
        None => (
            [0.0; 6],
            [
                params.max_vel,
                1000.0,
                1000.0,
                params.max_rot_vel,
                100.0,
                100.0,
            ],
        ),
    };
    let mut desired = [0.0; 6];
    for ((d, f), w) in desired.iter_mut().zip(file).zip(firmware) {
        *d = if f > 0.0 { f } else { w };
    }
    Limits {
        desired,
        top,
        settable_vel: params.settable_vel_maxes,
        settable_acc: params.settable_accs_decs,
    }
}

#[cfg(test)]
#[path = "session_tests.rs"]
mod tests;
