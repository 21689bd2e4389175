//! `p3d replay FILE --verify`: feed a recorded `s2c` stream into the client's own state
//! machines with the recorded timing and compare what the client would send with the
//! recorded `c2s`.
//!
//! The recorded commands fall into two kinds. Those the client produces by itself (the
//! handshake, OPEN/CONFIG, BATTERYINFO, the first cycle's SETV/SETA/SETRV/SETRA, PULSE and
//! the 500 ms refresh of VEL/RVEL/HEAD/VEL2) are *verified*: the session must send the same
//! bytes at about the same time. Those that come from the recorded application (ENABLE,
//! SONAR, simulator commands, explicit CONFIG, a new VEL value, `stop()`, disconnect) are
//! *replayed*: they are injected into the session through the same request API at the
//! recorded time (a new setpoint just before the SIP whose cycle sent it), so the session's
//! reaction to them is verified too.
//!
//! Tolerances (documented, because the capture's times are the relay's, not ARIA's clock):
//! * handshake: 25 ms. ARIA's steps are timed by its own sleeps (70 ms between steps, 90 ms
//!   before OPEN, 1 s SYNC waits); the relay sees them within a few ms.
//! * everything after the handshake: 110 ms, one SIP period plus jitter. ARIA's 500 ms
//!   refresh test runs once per SIP, so whether a PULSE or refresh goes out on the fifth or
//!   the sixth SIP after the last one is decided by sub-millisecond jitter.
//!
//! The report's types are in `verify_report.rs`; here the replay and the diff rules. Its
//! tests are in `verify_tests.rs`.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use p3d_protocol::capture::{Capture, DataRecord, Direction, Record};
use p3d_protocol::Command;

use super::config::ClientConfig;
use super::session::{Output, Request, Session};
use super::state::RobotState;

#[path = "verify_report.rs"]
mod report;
pub use report::{ConnectionReport, Difference, Section, VerifyReport};

/// Tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyOptions {
    /// For handshake commands.
    pub handshake_tolerance: Duration,
    /// For everything after the handshake.
    pub tolerance: Duration,
    /// How long after the recorder saw a packet the recorded client handled it. `None`
    /// estimates it from the capture: the median gap between a SIP and the keep-alive
    /// command it triggered (0.5 ms for the relay of the shared captures, 0 for p3d's own
    /// recordings).
    pub reaction: Option<Duration>,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        Self {
            handshake_tolerance: Duration::from_millis(25),
            tolerance: Duration::from_millis(110),
            reaction: None,
        }
    }
}

#[derive(Debug, Clone)]
struct Rec {
    t: f64,
    cmd: Command,
    section: Section,
}

enum Inject {
    Request(Request),
    Close,
}

fn frames_with_times<'a>(
    data: impl Iterator<Item = &'a DataRecord>,
) -> Vec<(f64, u8, Vec<u8>, Command)> {
    let mut out = Vec::new();
    p3d_protocol::capture::for_each_frame(data, |r, f| {
        out.push((r.t, f.id, f.payload.to_vec(), Command::parse(f)));
    });
    out
}

/// Client frames with their time and the time of the last robot bytes before them in the
/// file (what the recorded client had read when it sent them).
fn c2s_frames(cap: &Capture, conn: u32) -> Vec<(f64, f64, Command)> {
    let mut last_s2c = f64::NEG_INFINITY;
    // The time of the last robot bytes before each client record.
    let mut before = Vec::new();
    for r in &cap.records {
        let Record::Data(r) = r else { continue };
        if r.conn != conn {
            continue;
        }
        match r.dir {
            Direction::S2c => last_s2c = r.t,
            Direction::C2s => before.push((r, last_s2c)),
        }
    }
    let mut out = Vec::new();
    let mut k = 0;
    p3d_protocol::capture::for_each_frame(before.iter().map(|(r, _)| *r), |r, f| {
        // Records are visited in order; find this frame's record among them.
        while before.get(k).is_some_and(|(b, _)| !std::ptr::eq(*b, r)) {
            k += 1;
        }
        let s2c = before.get(k).map_or(f64::NEG_INFINITY, |(_, t)| *t);
        out.push((r.t, s2c, Command::parse(f)));
    });
    out
}

/// A command as the report shows it: its protocol name and its argument, if any, as JSON
/// (the command's serde form, `{"cmd": ..., "arg": ...}`).
fn text(c: &Command) -> String {
    match serde_json::to_value(c)
        .ok()
        .and_then(|v| v.get("arg").cloned())
    {
        Some(arg) => format!("{} {arg}", c.name()),
        None => c.name().to_string(),
    }
}

/// Verifies every connection of a capture.
pub fn verify(cap: &Capture, opts: VerifyOptions) -> VerifyReport {
    verify_with_state(cap, opts).0
}

/// [`verify`], also returning the state the client decoded from each connection's robot
/// side, as it was when the replay ended.
pub fn verify_with_state(cap: &Capture, opts: VerifyOptions) -> (VerifyReport, Vec<RobotState>) {
    let (connections, states) = cap
        .connections()
        .into_iter()
        .map(|c| verify_connection(cap, c, opts))
        .unzip();
    (VerifyReport { connections }, states)
}

fn verify_connection(
    cap: &Capture,
    conn: u32,
    opts: VerifyOptions,
) -> (ConnectionReport, RobotState) {
    let events: Vec<(f64, &str)> = cap
        .records
        .iter()
        .filter_map(|r| match r {
            Record::Event(e) if e.conn == conn => Some((e.t, e.ev.as_str())),
            _ => None,
        })
        .collect();
    let s2c: Vec<&DataRecord> = cap.data(Direction::S2c, Some(conn)).collect();
    let c2s: Vec<(f64, f64, Command)> = c2s_frames(cap, conn);
    let sip_times: Vec<f64> = frames_with_times(s2c.iter().copied())
        .into_iter()
        .filter(|(_, id, _, _)| *id == 0x32 || *id == 0x33)
        .map(|(t, ..)| t)
        .collect();
    let first_t = c2s.first().map(|x| x.0).unwrap_or(0.0);
    let react = opts
        .reaction
        .map_or_else(|| estimate_reaction(&c2s, &sip_times), |d| d.as_secs_f64());
    let start = events
        .iter()
        .find(|(_, e)| *e == "connected" || *e == "accept")
        .map(|(t, _)| *t)
        .unwrap_or(first_t - 0.07);
    let rel = |t: f64| t - start;
    // A direct command goes in after the robot bytes the recorded client had read.
    let direct_at = |t: f64, prev: f64| (t - start).max(prev - start + react + 1e-6);

    // Classify the recorded commands and build the application script.
    let connected_at = c2s
        .iter()
        .position(|(_, _, c)| *c == Command::BatteryInfo(1));
    let mut recs: Vec<Rec> = Vec::new();
    let mut script: Vec<(f64, Inject)> = Vec::new();
    let mut trans: Option<Command> = None;
    let mut rot: Option<Command> = None;
    let at_sip = |t: f64| {
        sip_times
            .iter()
            .rev()
            .find(|s| **s <= t && t - **s <= 0.005)
            .copied()
    };
    let mut skip = 0;
    for (i, (t, prev, c)) in c2s.iter().enumerate() {
        if skip > 0 {
            skip -= 1;
            continue;
        }
        let t = *t;
        let prev = *prev;
        let handshake_end = connected_at.map_or(usize::MAX, |k| k);
        let bi_t = connected_at.and_then(|k| c2s.get(k)).map(|x| x.0);
        let section = if i <= handshake_end
            || (matches!(c, Command::Config) && bi_t.is_some_and(|b| (t - b).abs() < 0.001))
        {
            Section::Handshake
        } else {
            match c {
                Command::Pulse
                | Command::SetV(_)
                | Command::SetA(_)
                | Command::SetRv(_)
                | Command::SetRa(_) => Section::KeepAlive,
                Command::Vel(_)
                | Command::RVel(_)
                | Command::Head(_)
                | Command::Vel2 { .. }
                | Command::Move(_) => {
                    let is_trans = !matches!(c, Command::RVel(_) | Command::Head(_));
                    // ARIA's stop() (and p3d's) is VEL 0 + RVEL 0 sent at once. The reflector
                    // never repeats a value within its refresh time, so such a pair followed
                    // soon by a cycle's VEL 0 was sent directly even if it follows a SIP.
                    let next = c2s.get(i + 1);
                    let stop_pair = *c == Command::Vel(0)
                        && next.is_some_and(|n| n.2 == Command::RVel(0) && (n.0 - t).abs() < 0.001);
                    let closing = stop_pair
                        && c2s
                            .get(i + 2)
                            .is_some_and(|n| n.2 == Command::Enable(false) && n.0 - t < 0.001)
                        && c2s
                            .get(i + 3)
                            .is_some_and(|n| n.2 == Command::Close && n.0 - t < 0.001);
                    if closing {
                        // p3d's own clean close; the close injection reproduces it.
                        recs.push(Rec {
                            t: rel(t),
                            cmd: c.clone(),
                            section: Section::Disconnect,
                        });
                        recs.push(Rec {
                            t: rel(t),
                            cmd: Command::RVel(0),
                            section: Section::Disconnect,
                        });
                        skip = 1;
                        continue;
                    }
                    let repeated_by_cycle = stop_pair
                        && c2s
                            .iter()
                            .skip(i + 2)
                            .find(|n| {
                                matches!(
                                    n.2,
                                    Command::Vel(_) | Command::Vel2 { .. } | Command::Move(_)
                                )
                            })
                            .is_some_and(|n| {
                                n.2 == Command::Vel(0)
                                    && n.0 - t > 0.02
                                    && n.0 - t < 0.4
                                    && at_sip(n.0).is_some()
                            });
                    let direct = repeated_by_cycle || at_sip(t).is_none();
                    match (!direct).then(|| at_sip(t)).flatten() {
                        None => {
                            if stop_pair {
                                trans = Some(Command::Vel(0));
                                rot = Some(Command::RVel(0));
                                script.push((direct_at(t, prev), Inject::Request(Request::Stop)));
                                recs.push(Rec {
                                    t: rel(t),
                                    cmd: c.clone(),
                                    section: Section::Application,
                                });
                                recs.push(Rec {
                                    t: rel(t),
                                    cmd: Command::RVel(0),
                                    section: Section::Application,
                                });
                                skip = 1;
                                continue;
                            }
                            script.push((
                                direct_at(t, prev),
                                Inject::Request(Request::Raw(c.clone())),
                            ));
                            Section::Application
                        }
                        Some(sip) => {
                            let slot = if is_trans { &mut trans } else { &mut rot };
                            if slot.as_ref() != Some(c) {
                                *slot = Some(c.clone());
                                if let Some(req) = setpoint(c) {
                                    let before = rel(sip) + react - 1e-6;
                                    script.push((before, Inject::Request(req)));
                                }
                            }
                            Section::KeepAlive
                        }
                    }
                }
                Command::Enable(false)
                    if c2s
                        .get(i + 1)
                        .is_some_and(|n| n.2 == Command::Close && n.0 - t < 0.3) =>
                {
                    script.push((direct_at(t, prev), Inject::Close));
                    Section::Disconnect
                }
                Command::Close => {
                    if !recs
                        .last()
                        .is_some_and(|r| r.section == Section::Disconnect)
                    {
                        script.push((direct_at(t, prev), Inject::Close));
                    }
                    Section::Disconnect
                }
                other => {
                    script.push((
                        direct_at(t, prev),
                        Inject::Request(Request::Raw(other.clone())),
                    ));
                    Section::Application
                }
            }
        };
        recs.push(Rec {
            t: rel(t),
            cmd: c.clone(),
            section,
        });
    }
    script.sort_by(|a, b| a.0.total_cmp(&b.0));

    // Replay.
    let end_t = cap
        .records
        .iter()
        .filter_map(|r| match r {
            Record::Data(d) if d.conn == conn => Some(d.t),
            Record::Event(e) if e.conn == conn => Some(e.t),
            _ => None,
        })
        .fold(start, f64::max);
    let keepalive: Vec<(f64, Command)> = recs
        .iter()
        .filter(|r| r.section == Section::KeepAlive)
        .map(|r| (r.t, r.cmd.clone()))
        .collect();
    let (ours, outcome, ended_at, state) =
        replay(&s2c, script, &keepalive, opts, react, start, rel(end_t));

    // Compare.
    let mut used = vec![false; ours.len()];
    let mut matched = 0;
    let mut diffs = Vec::new();
    let (mut hs_max, mut max) = (0.0f64, 0.0f64);
    let mut shifted = 0;
    for r in &recs {
        let tol = if r.section == Section::Handshake {
            opts.handshake_tolerance
        } else {
            opts.tolerance
        }
        .as_secs_f64();
        let best = ours
            .iter()
            .enumerate()
            .filter(|(j, o)| !used[*j] && o.1 == r.cmd && (o.0 - r.t).abs() <= tol)
            .min_by(|a, b| (a.1 .0 - r.t).abs().total_cmp(&(b.1 .0 - r.t).abs()))
            .map(|(j, _)| j);
        match best {
            Some(j) => {
                used[j] = true;
                matched += 1;
                let off = (ours[j].0 - r.t).abs() * 1000.0;
                if r.section == Section::Handshake {
                    hs_max = hs_max.max(off);
                } else {
                    max = max.max(off);
                    if off > 50.0 {
                        shifted += 1;
                    }
                }
            }
            None => diffs.push(Difference {
                t_s: r.t,
                kind: "missing",
                command: text(&r.cmd),
                section: r.section,
                intended: None,
            }),
        }
    }
    for (j, (t, c, section)) in ours.iter().enumerate() {
        if used[j] {
            continue;
        }
        let intended = (*section == Section::Disconnect
            && matches!(c, Command::Vel(0) | Command::RVel(0)))
        .then_some("p3d stops the wheels before ENABLE 0 and CLOSE");
        diffs.push(Difference {
            t_s: *t,
            kind: "extra",
            command: text(c),
            section: *section,
            intended,
        });
    }
    // A failed handshake: ARIA closes the link when it gives up.
    if let Some(t) = ended_at {
        let rec_end = events
            .iter()
            .find(|(_, e)| *e == "c2s_eof" || *e == "closed")
            .map(|(t, _)| rel(*t));
        if let Some(re) = rec_end {
            if (re - t).abs() > opts.handshake_tolerance.as_secs_f64() {
                diffs.push(Difference {
                    t_s: t,
                    kind: "end",
                    command: format!("gave up at {t:.3} s, ARIA at {re:.3} s"),
                    section: Section::Handshake,
                    intended: None,
                });
            }
        }
    }
    diffs.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let hs_rec: Vec<&Command> = recs
        .iter()
        .filter(|r| r.section == Section::Handshake)
        .map(|r| &r.cmd)
        .collect();
    let hs_ours: Vec<&Command> = ours
        .iter()
        .filter(|o| o.2 == Section::Handshake)
        .map(|o| &o.1)
        .collect();
    let bytes = |v: &[&Command]| -> Vec<u8> {
        v.iter()
            .flat_map(|c| c.to_bytes().map(|b| b.to_vec()).unwrap_or_default())
            .collect()
    };
    let report = ConnectionReport {
        conn,
        recorded: recs.len(),
        sent: ours.len(),
        matched,
        handshake_identical: bytes(&hs_rec) == bytes(&hs_ours)
            && diffs.iter().all(|d| d.section != Section::Handshake),
        handshake_commands: hs_rec.len(),
        handshake_max_offset_ms: hs_max,
        max_offset_ms: max,
        shifted,
        tolerance_ms: opts.tolerance.as_secs_f64() * 1e3,
        outcome,
        differences: diffs,
    };
    (report, state)
}

/// Median gap between a SIP and a keep-alive command sent within 5 ms after it.
fn estimate_reaction(c2s: &[(f64, f64, Command)], sips: &[f64]) -> f64 {
    let mut gaps: Vec<f64> = c2s
        .iter()
        .filter(|(_, _, c)| matches!(c, Command::Pulse | Command::Vel(_) | Command::RVel(_)))
        .filter_map(|(t, _, _)| {
            let i = sips.partition_point(|s| s <= t);
            let s = sips.get(i.checked_sub(1)?)?;
            (t - s <= 0.005).then_some(t - s)
        })
        .collect();
    gaps.sort_by(f64::total_cmp);
    gaps.get(gaps.len() / 2).copied().unwrap_or(0.0)
}

fn setpoint(c: &Command) -> Option<Request> {
    Some(match c {
        Command::Vel(v) => Request::SetVel(f64::from(*v)),
        Command::RVel(v) => Request::SetRotVel(f64::from(*v)),
        Command::Head(h) => Request::SetHeading(f64::from(*h)),
        Command::Move(mm) => Request::MoveBy(f64::from(*mm)),
        Command::Vel2 { left, right } => Request::SetVel2 {
            left: f64::from(*left) * 20.0,
            right: f64::from(*right) * 20.0,
        },
        _ => return None,
    })
}

type Sent = (f64, Command, Section);

/// Runs a session over the recorded s2c bytes and the script, in virtual time.
fn replay(
    s2c: &[&DataRecord],
    script: Vec<(f64, Inject)>,
    keepalive: &[(f64, Command)],
    opts: VerifyOptions,
    react: f64,
    start: f64,
    end: f64,
) -> (Vec<Sent>, String, Option<f64>, RobotState) {
    let mut anchored = vec![false; keepalive.len()];
    let t0 = Instant::now();
    let at = |s: f64| t0 + Duration::from_secs_f64(s.max(0.0));
    let secs = |i: Instant| i.duration_since(t0).as_secs_f64();
    // ARIA does not ask for SIMINFO.
    let cfg = ClientConfig {
        sim_info: false,
        ..ClientConfig::default()
    };
    let mut s = Session::new(cfg, t0);
    let mut deferred: VecDeque<Request> = VecDeque::new();
    let mut data: VecDeque<(f64, &[u8])> = s2c
        .iter()
        .map(|d| (d.t - start + react, d.bytes.as_slice()))
        .collect();
    let mut script: VecDeque<(f64, Inject)> = script.into();
    let mut out: Vec<Sent> = Vec::new();
    let mut section = Section::Handshake;
    let mut outcome = String::from("the recording ended with the client still connected");
    let mut ended = None;
    let mut now = t0;
    loop {
        while let Some(o) = s.poll_output() {
            let t = secs(now);
            match o {
                Output::Send(c) => {
                    let sec = if s.is_running() && section == Section::Handshake {
                        // The connect-time burst is still handshake.
                        match c {
                            Command::BatteryInfo(_) | Command::Config => Section::Handshake,
                            _ => {
                                section = Section::KeepAlive;
                                section
                            }
                        }
                    } else {
                        section
                    };
                    if sec == Section::KeepAlive {
                        // Take the recorded send of the same command within the tolerance as
                        // the reference for the next refresh, so one jittery decision does
                        // not shift all later ones.
                        let tol = opts.tolerance.as_secs_f64();
                        let hit = keepalive
                            .iter()
                            .enumerate()
                            .filter(|(k, (rt, rc))| {
                                !anchored[*k] && *rc == c && (rt - t).abs() <= tol
                            })
                            .min_by(|a, b| (a.1 .0 - t).abs().total_cmp(&(b.1 .0 - t).abs()))
                            .map(|(k, (rt, _))| (k, *rt));
                        if let Some((k, rt)) = hit {
                            anchored[k] = true;
                            s.reanchor_keepalive(&c, at(rt));
                        }
                    }
                    out.push((t, c, sec));
                }
                Output::Failed(e) => {
                    outcome = format!("the client gave up at {t:.3} s: {e}");
                    ended = Some(t);
                }
                Output::LinkLost(r) => outcome = format!("link lost at {t:.3} s: {r}"),
                Output::Closed => outcome = format!("closed cleanly at {t:.3} s"),
                Output::SendRaw(_) | Output::SetBaud(_) | Output::Event(_) => {}
            }
        }
        if s.is_over() {
            break;
        }
        if s.is_running() {
            while let Some(r) = deferred.pop_front() {
                let _ = s.request(now, r);
                while let Some(o) = s.poll_output() {
                    if let Output::Send(c) = o {
                        out.push((secs(now), c, Section::Application));
                    }
                }
            }
        }
        let next_data = data.front().map(|d| d.0);
        let next_script = script.front().map(|d| d.0);
        let next_timer = s.poll_timeout().map(secs);
        let next = [next_data, next_script, next_timer]
            .into_iter()
            .flatten()
            .fold(f64::INFINITY, f64::min);
        if !next.is_finite() || next > end + 1.0 {
            break;
        }
        now = at(next).max(now);
        if next_timer == Some(next) {
            // At equal times the client's own step comes first (a connect step and an
            // application command recorded in the same instant).
            s.on_timeout(now);
        } else if next_script == Some(next) {
            if let Some((_, inj)) = script.pop_front() {
                match inj {
                    Inject::Request(r) => {
                        if !s.is_running() {
                            // Issued while the replayed handshake is a moment behind.
                            deferred.push_back(r);
                        } else if matches!(r, Request::Raw(_) | Request::Stop) {
                            let prev = section;
                            section = Section::Application;
                            let _ = s.request(now, r);
                            // Outputs are taken below with the application label.
                            while let Some(o) = s.poll_output() {
                                if let Output::Send(c) = o {
                                    out.push((secs(now), c, section));
                                }
                            }
                            section = prev;
                        } else {
                            let _ = s.request(now, r);
                        }
                    }
                    Inject::Close => {
                        section = Section::Disconnect;
                        s.close(now);
                    }
                }
            }
        } else if let Some((_, b)) = data.pop_front() {
            s.on_bytes(now, b);
        }
    }
    (out, outcome, ended, s.state().clone())
}

#[cfg(test)]
#[path = "verify_tests.rs"]
mod tests;
