//! The connect handshake as a sans-IO state machine: ARIA's `asyncConnectHandler` rules
//! (protocol.md §2.3) with the time passed in.
//!
//! Feed it every server packet with [`Handshake::on_packet`] and call
//! [`Handshake::on_timeout`] when [`Handshake::poll_timeout`] says; take what it wants done
//! with [`Handshake::poll_action`] (send a command, send raw bytes, change the local baud rate)
//! and look at [`Handshake::outcome`]. It never sleeps and never reads a clock, so the silent
//! listener of `nosrv_e_silentListener_simpleConnect` is reproduced in microseconds.
//!
//! The rules, as ARIA applies them:
//! * Init: on serial send `WMS2\r`; drop packets already waiting; after one step gap, state 0.
//! * States 0, 1, 2: each step counts a try, sends the bare SYNC*n* and waits up to 1 s for one
//!   packet. A SIP means the robot is still open from an earlier session: CLOSE it (again for
//!   every SIP in a 200 ms window) and restart at 0. 0xFF: drop what is waiting, restart at 0.
//!   The expected echo advances the state; anything else restarts at 0. Silence counts: give
//!   up when (silent > 5 and silent ≥ tries) or silent > 10; on the second silent step of a
//!   serial link send CLOSE at all five rates; from the fourth on send OPEN "to dislodge".
//!   Give up after 50 tries.
//! * SYNC2 reply: wait one cycle, send OPEN (int 1) (and IOREQUEST/ENCODER 2 if the
//!   parameters ask), then CONFIG (int 1), re-requested every 200 ms for up to 1 s after OPEN.
//! * Serial with CONFIG AUTOBAUD = 2 and a faster `SwitchToBaudRate`: HOSTBAUD, switch, PULSE,
//!   and keep the new rate only if a packet arrives within 900 ms.
//! * Connected: BATTERYINFO 1, and CONFIG again if it never came.
//!
//! p3d adds one rule: on a serial link where nothing valid arrived at all, the handshake is
//! retried at each rate of [`SerialHandshake::sweep`] before giving up, because a previous
//! run may have left the robot at another rate. A robot at the right rate answers the first
//! SYNC0 (or shows its SIPs), so each swept rate gets only
//! [`SerialHandshake::sweep_silent_limit`] silent waits: about 2.2 s, 15 s for all five.
//! A robot that answers ARIA's CLOSE sweep at another rate is followed there at once (a
//! robot in its SYNC state takes that CLOSE, command 2, for SYNC2 and identifies itself, so
//! the client goes on with OPEN).
//!
//! One state machine for ARIA's whole connect sequence (SYNC0-2, the serial baud switch, OPEN,
//! CONFIG, the first SIPs): its steps share one struct and read as one sequence. What it
//! hands back (actions, the connection, the attempts and errors) is in
//! `handshake_outcome.rs`, its tests in `handshake_tests.rs`.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use p3d_protocol::packet::{ConfigPacket, RobotId, ServerPacket};
use p3d_protocol::params::RobotParams;
use p3d_protocol::units::baud_code;
use p3d_protocol::Command;

use super::config::{aria, HandshakeConfig, SerialHandshake};

#[path = "handshake_outcome.rs"]
mod outcome;
pub use outcome::{Action, Attempt, Connected, HandshakeError};

#[derive(Debug, Clone)]
enum Phase {
    Init {
        at: Instant,
    },
    Gap {
        until: Instant,
    },
    Await {
        sent_at: Instant,
    },
    CloseWindow {
        until: Instant,
    },
    Sweep {
        idx: usize,
        at: Instant,
    },
    OpenDelay {
        at: Instant,
    },
    Config {
        opened_at: Instant,
        last_request: Instant,
        next_step: Instant,
    },
    BaudHost {
        at: Instant,
        new: u32,
        old: u32,
    },
    BaudPulse {
        at: Instant,
        new: u32,
        old: u32,
        switched_at: Instant,
    },
    BaudVerify {
        next_pulse: Instant,
        new: u32,
        old: u32,
        switched_at: Instant,
    },
    Done,
}

/// Packets that arrived between steps, read by the next step as ARIA reads its buffer.
#[derive(Debug, Clone)]
struct Pending {
    id: u8,
    robot: Option<RobotId>,
}

const MAX_PENDING: usize = 32;

/// The handshake state machine. See the module docs.
#[derive(Debug)]
pub struct Handshake {
    cfg: HandshakeConfig,
    phase: Phase,
    state: u8,
    tries: u32,
    silent: u32,
    pending: VecDeque<Pending>,
    actions: VecDeque<Action>,
    outcome: Option<Result<Connected, HandshakeError>>,
    started: Instant,
    attempt_started: Instant,
    attempt: Attempt,
    attempts: Vec<Attempt>,
    baud: Option<u32>,
    bauds_left: Vec<u32>,
    robot: Option<RobotId>,
    config: Option<ConfigPacket>,
    params: Option<RobotParams>,
    total_tries: u32,
    swept: bool,
    /// A valid packet arrived during the CLOSE sweep while the line was at this rate.
    heard_at: Option<u32>,
    /// ... and it was the robot's identification (it took the sweep's CLOSE for SYNC2).
    heard_id: Option<RobotId>,
}

impl Handshake {
    /// A handshake that starts at `now`.
    pub fn new(cfg: HandshakeConfig, now: Instant) -> Self {
        let baud = cfg.serial.as_ref().map(|s| s.baud);
        let bauds_left = cfg
            .serial
            .as_ref()
            .map(|s: &SerialHandshake| {
                let mut v: Vec<u32> = Vec::new();
                for b in &s.sweep {
                    if *b != s.baud && !v.contains(b) {
                        v.push(*b);
                    }
                }
                v
            })
            .unwrap_or_default();
        Self {
            cfg,
            phase: Phase::Init { at: now },
            state: 0,
            tries: 0,
            silent: 0,
            pending: VecDeque::new(),
            actions: VecDeque::new(),
            outcome: None,
            started: now,
            attempt_started: now,
            attempt: Attempt {
                baud,
                ..Attempt::default()
            },
            attempts: Vec::new(),
            baud,
            bauds_left,
            robot: None,
            config: None,
            params: None,
            total_tries: 0,
            swept: false,
            heard_at: None,
            heard_id: None,
        }
    }

    /// The next thing to do on the link.
    pub fn poll_action(&mut self) -> Option<Action> {
        self.actions.pop_front()
    }

    /// When [`Handshake::on_timeout`] must be called next; `None` once finished.
    pub fn poll_timeout(&self) -> Option<Instant> {
        Some(match &self.phase {
            Phase::Init { at }
            | Phase::Gap { until: at }
            | Phase::CloseWindow { until: at }
            | Phase::Sweep { at, .. }
            | Phase::OpenDelay { at }
            | Phase::BaudHost { at, .. }
            | Phase::BaudPulse { at, .. } => *at,
            Phase::Await { sent_at } => *sent_at + self.cfg.timing.sync_wait,
            Phase::Config { next_step, .. } => *next_step,
            Phase::BaudVerify {
                next_pulse,
                switched_at,
                ..
            } => (*next_pulse).min(*switched_at + self.cfg.timing.baud_verify),
            Phase::Done => return None,
        })
    }

    /// The result, once there is one.
    pub fn outcome(&self) -> Option<&Result<Connected, HandshakeError>> {
        self.outcome.as_ref()
    }

    /// Takes the result, once there is one.
    pub fn take_outcome(&mut self) -> Option<Result<Connected, HandshakeError>> {
        self.outcome.take()
    }

    /// Whether OPEN has been sent, so a robot must be CLOSEd if we stop now.
    pub fn is_open(&self) -> bool {
        matches!(
            self.phase,
            Phase::Config { .. }
                | Phase::BaudHost { .. }
                | Phase::BaudPulse { .. }
                | Phase::BaudVerify { .. }
                | Phase::Done
        )
    }

    /// The current local serial rate (`None` on TCP).
    pub fn baud(&self) -> Option<u32> {
        self.baud
    }

    /// Tells the handshake that bytes arrived (for error messages).
    pub fn note_input(&mut self, bytes: usize, bad_checksums: u64) {
        self.attempt.bytes += bytes as u64;
        self.attempt.bad_checksums += bad_checksums;
    }

    /// A verified packet arrived.
    pub fn on_packet(&mut self, now: Instant, packet: &ServerPacket) {
        if let Phase::Sweep { idx, .. } = self.phase {
            // The line is at one of the sweep's rates, not the attempt's: a robot that
            // answers now is at that rate.
            let rate = idx
                .checked_sub(1)
                .and_then(|i| aria::CLOSE_SWEEP_BAUDS.get(i).copied());
            if rate.is_some() && rate != self.baud {
                self.heard_at = rate;
                if let ServerPacket::RobotId(r) = packet {
                    self.heard_id = Some(r.clone());
                }
                return;
            }
        }
        self.attempt.packets += 1;
        match &self.phase {
            // ARIA drops what is waiting when it starts.
            Phase::Init { .. } | Phase::Done => {}
            Phase::Gap { .. } | Phase::Sweep { .. } => {
                if self.pending.len() == MAX_PENDING {
                    self.pending.pop_front();
                }
                self.pending.push_back(Pending {
                    id: packet.id(),
                    robot: match packet {
                        ServerPacket::RobotId(r) => Some(r.clone()),
                        _ => None,
                    },
                });
            }
            Phase::Await { .. } => {
                let robot = match packet {
                    ServerPacket::RobotId(r) => Some(r.clone()),
                    _ => None,
                };
                self.on_sync_reply(now, packet.id(), robot);
            }
            Phase::CloseWindow { .. } => {
                if is_sip(packet.id()) {
                    self.send(Command::Close);
                    self.attempt.closes += 1;
                }
            }
            Phase::OpenDelay { .. } | Phase::Config { .. } => {
                if let ServerPacket::Config(c) = packet {
                    self.config = Some(c.clone());
                }
            }
            Phase::BaudHost { .. } => {}
            Phase::BaudPulse { new, .. } | Phase::BaudVerify { new, .. } => {
                let new = *new;
                self.baud = Some(new);
                self.finish(now);
            }
        }
    }

    /// Advances time: call at (or after) [`Handshake::poll_timeout`].
    pub fn on_timeout(&mut self, now: Instant) {
        // Several deadlines may have passed if the caller was late; take them in order.
        for _ in 0..64 {
            match self.poll_timeout() {
                Some(t) if t <= now => self.step(now),
                _ => return,
            }
        }
    }

    fn send(&mut self, c: Command) {
        self.actions.push_back(Action::Send(c));
    }

    fn end_step(&mut self, now: Instant) {
        self.phase = Phase::Gap {
            until: now + self.cfg.timing.step_gap,
        };
    }

    fn step(&mut self, now: Instant) {
        let t = self.cfg.timing;
        match self.phase.clone() {
            Phase::Init { .. } => {
                if self.cfg.serial.as_ref().is_some_and(|s| s.preamble) {
                    self.actions
                        .push_back(Action::SendRaw(aria::SERIAL_PREAMBLE));
                }
                self.pending.clear();
                self.end_step(now);
            }
            Phase::Gap { .. } => self.sync_step(now),
            Phase::Await { .. } => self.on_silence(now),
            Phase::CloseWindow { .. } => {
                self.state = 0;
                self.end_step(now);
            }
            Phase::Sweep { idx, .. } => match aria::CLOSE_SWEEP_BAUDS.get(idx) {
                Some(rate) => {
                    self.actions.push_back(Action::SetBaud(*rate));
                    self.send(Command::Close);
                    // The bytes must be out before the next rate change.
                    let on_wire = Duration::from_micros(9 * 10 * 1_000_000 / u64::from(*rate));
                    self.phase = Phase::Sweep {
                        idx: idx + 1,
                        at: now + t.sweep_gap.max(on_wire),
                    };
                }
                None => {
                    if let Some(b) = self.baud {
                        self.actions.push_back(Action::SetBaud(b));
                    }
                    match self.heard_at.take() {
                        // Something answered at another rate: go there now.
                        Some(rate) if self.bauds_left.contains(&rate) => {
                            self.bauds_left.retain(|b| *b != rate);
                            self.bauds_left.insert(0, rate);
                            self.attempt.heard_at = Some(rate);
                            self.attempt_failed(now);
                            // A robot is known to be there: ARIA's full schedule, and if it
                            // identified itself it is waiting for OPEN.
                            self.swept = false;
                            if let Some(id) = self.heard_id.take() {
                                self.robot = Some(id);
                                self.phase = Phase::OpenDelay {
                                    at: now + t.open_delay,
                                };
                            }
                        }
                        _ => self.end_step(now),
                    }
                }
            },
            Phase::OpenDelay { .. } => self.open(now),
            Phase::Config {
                opened_at,
                last_request,
                ..
            } => {
                if self.config.is_some() || now.duration_since(opened_at) >= t.config_wait {
                    self.after_config(now);
                } else {
                    let mut last_request = last_request;
                    if now.duration_since(last_request) >= t.config_resend {
                        self.send(Command::Config);
                        last_request = now;
                    }
                    self.phase = Phase::Config {
                        opened_at,
                        last_request,
                        next_step: now + t.step_gap,
                    };
                }
            }
            Phase::BaudHost { new, old, .. } => {
                self.actions.push_back(Action::SetBaud(new));
                self.phase = Phase::BaudPulse {
                    at: now + t.baud_settle,
                    new,
                    old,
                    switched_at: now,
                };
            }
            Phase::BaudPulse {
                new,
                old,
                switched_at,
                ..
            } => {
                self.send(Command::Pulse);
                self.phase = Phase::BaudVerify {
                    next_pulse: now + t.baud_pulse,
                    new,
                    old,
                    switched_at,
                };
            }
            Phase::BaudVerify {
                next_pulse,
                new,
                old,
                switched_at,
            } => {
                if now.duration_since(switched_at) >= t.baud_verify {
                    tracing::warn!(
                        new,
                        old,
                        "no packet after switching the robot to {new} baud; back to {old}"
                    );
                    self.actions.push_back(Action::SetBaud(old));
                    self.baud = Some(old);
                    self.finish(now);
                } else if now >= next_pulse {
                    self.send(Command::Pulse);
                    self.phase = Phase::BaudVerify {
                        next_pulse: now + t.baud_pulse,
                        new,
                        old,
                        switched_at,
                    };
                }
            }
            Phase::Done => {}
        }
    }

    fn sync_step(&mut self, now: Instant) {
        if self.tries >= aria::MAX_SYNC_TRIES {
            self.attempt_failed(now);
            return;
        }
        self.tries += 1;
        self.total_tries += 1;
        self.attempt.syncs += 1;
        self.send(match self.state {
            0 => Command::Pulse,
            1 => Command::Sync1,
            _ => Command::Sync2,
        });
        self.phase = Phase::Await { sent_at: now };
        if let Some(p) = self.pending.pop_front() {
            self.on_sync_reply(now, p.id, p.robot);
        }
    }

    fn on_sync_reply(&mut self, now: Instant, id: u8, robot: Option<RobotId>) {
        let Phase::Await { sent_at } = self.phase else {
            return;
        };
        let try_harder = self.cfg.try_harder;
        if is_sip(id) && try_harder {
            self.send(Command::Close);
            self.attempt.closes += 1;
            let until = sent_at + self.cfg.timing.close_window;
            self.state = 0;
            if until <= now {
                self.end_step(now);
            } else {
                self.phase = Phase::CloseWindow { until };
            }
        } else if id == 0xFF && try_harder {
            self.pending.clear();
            self.state = 0;
            self.end_step(now);
        } else if id == self.state {
            if self.state == 2 {
                // ARIA reads the three strings of whatever ID-2 packet came; a bare echo
                // reads as empty strings.
                self.robot = Some(robot.unwrap_or_default());
                self.phase = Phase::OpenDelay {
                    at: now + self.cfg.timing.open_delay,
                };
            } else {
                self.state += 1;
                self.end_step(now);
            }
        } else {
            self.state = 0;
            self.end_step(now);
        }
    }

    fn on_silence(&mut self, now: Instant) {
        self.silent += 1;
        self.attempt.silent += 1;
        let (s, tries) = (self.silent, self.tries);
        self.state = 0;
        let sweep_limit = self
            .cfg
            .serial
            .as_ref()
            .map_or(u32::MAX, |x| x.sweep_silent_limit.max(1));
        if (s > 5 && s >= tries) || s > 10 || (self.swept && s >= sweep_limit) {
            self.attempt_failed(now);
        } else if s == 2
            && s >= tries
            && self.cfg.serial.is_some()
            && self.cfg.try_harder
            && !self.swept
        {
            self.attempt.close_sweeps += 1;
            self.phase = Phase::Sweep { idx: 0, at: now };
        } else {
            if s > 3 && self.cfg.try_harder {
                self.send(Command::Open);
                self.attempt.dislodge_opens += 1;
            }
            self.end_step(now);
        }
    }

    fn attempt_failed(&mut self, now: Instant) {
        self.attempt.elapsed = now.duration_since(self.attempt_started);
        let nothing_valid = self.attempt.packets == 0;
        self.attempts.push(std::mem::take(&mut self.attempt));
        if nothing_valid && !self.bauds_left.is_empty() {
            let next = self.bauds_left.remove(0);
            tracing::info!(baud = next, "nothing answered; trying another baud rate");
            self.baud = Some(next);
            self.swept = true;
            self.actions.push_back(Action::SetBaud(next));
            self.attempt = Attempt {
                baud: Some(next),
                ..Attempt::default()
            };
            self.attempt_started = now;
            self.tries = 0;
            self.silent = 0;
            self.state = 0;
            self.pending.clear();
            self.end_step(now);
            return;
        }
        let attempts = std::mem::take(&mut self.attempts);
        let any_valid = attempts.iter().any(|a| a.packets > 0);
        self.outcome = Some(Err(if any_valid {
            HandshakeError::NoSync { attempts }
        } else {
            HandshakeError::NoResponse { attempts }
        }));
        self.phase = Phase::Done;
    }

    fn open(&mut self, now: Instant) {
        let subclass = self
            .robot
            .as_ref()
            .map(|r| r.subclass.to_ascii_lowercase())
            .unwrap_or_default();
        let params = self
            .cfg
            .params
            .clone()
            .unwrap_or_else(|| RobotParams::for_subclass(&subclass));
        self.send(Command::Open);
        if params.request_io_packets {
            self.send(Command::IoRequest(2));
        }
        if params.request_encoder_packets {
            self.send(Command::Encoder(2));
        }
        self.params = Some(params);
        self.send(Command::Config);
        self.phase = Phase::Config {
            opened_at: now,
            last_request: now,
            next_step: now + self.cfg.timing.step_gap,
        };
    }

    fn after_config(&mut self, now: Instant) {
        let switch_to = self.cfg.switch_baud.unwrap_or_else(|| {
            self.params
                .as_ref()
                .map(|p| p.switch_to_baud_rate)
                .unwrap_or(0)
        });
        let autobaud = self.config.as_ref().is_some_and(|c| c.autobaud == 2);
        match (self.baud, baud_code(switch_to)) {
            (Some(cur), Some(code)) if autobaud && switch_to > cur => {
                self.pending.clear();
                self.send(Command::HostBaud(code));
                self.phase = Phase::BaudHost {
                    at: now + self.cfg.timing.baud_settle,
                    new: switch_to,
                    old: cur,
                };
            }
            _ => self.finish(now),
        }
    }

    fn finish(&mut self, now: Instant) {
        self.send(Command::BatteryInfo(1));
        let config_pending = self.config.is_none();
        if config_pending {
            self.send(Command::Config);
        }
        let robot = self.robot.take().unwrap_or_default();
        let simulator = robot.is_mobilesim()
            || self
                .config
                .as_ref()
                .is_some_and(|c| c.serial_number == "SIM");
        self.outcome = Some(Ok(Connected {
            robot,
            config: self.config.take(),
            params: self.params.take().unwrap_or_else(RobotParams::p3dx),
            simulator,
            baud: self.baud,
            config_pending,
            tries: self.total_tries,
            elapsed: now.duration_since(self.started),
        }));
        self.phase = Phase::Done;
    }
}

/// ARIA tests for ID 0x32 only; p3d also takes 0x33 (a robot left open while moving).
fn is_sip(id: u8) -> bool {
    id == 0x32 || id == 0x33
}

#[cfg(test)]
#[path = "handshake_tests.rs"]
mod tests;
