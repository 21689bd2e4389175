//! The hub between what p3d knows (robot states, the map, the world) and the browsers
//! watching it.
//!
//! Producers call [`ViewHub::scene`], [`ViewHub::state`], [`ViewHub::map`]; each becomes one
//! JSON text frame, built once and shared by every viewer through a bounded broadcast
//! channel. A viewer that falls behind skips the frames it missed (they are samples: the
//! next one supersedes them) and the skip is counted; nothing a viewer does can block a
//! producer. The latest scene, each robot's latest state and the whole map as it stands
//! are kept, so a viewer that connects late starts from the present.
//!
//! What viewers send back (drive, stop, motors, wall following, seek) arrives as
//! [`Control`] on a bounded channel for whoever owns the robot; a full channel drops the
//! message and counts it.

use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};
use tokio::sync::{broadcast, mpsc};

use crate::mapping::OccupancyMap;

/// Frames kept for a slow viewer before it starts skipping.
const FRAME_QUEUE: usize = 64;
/// Controls queued for the robot's owner before new ones are dropped.
const CONTROL_QUEUE: usize = 32;

/// What a viewer may ask for. Robot ids are the simulator's robot index (0 for the one
/// robot of `p3d connect`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Control {
    /// Translational (mm/s) and rotational (deg/s) velocity.
    Drive {
        /// Robot id.
        robot: u32,
        /// Translational velocity, mm/s, positive forwards.
        vel: f64,
        /// Rotational velocity, deg/s, positive counter-clockwise.
        rot: f64,
    },
    /// Stop the wheels.
    Stop {
        /// Robot id.
        robot: u32,
    },
    /// Motors on or off.
    Motors {
        /// Robot id.
        robot: u32,
        /// `true` enables the motors.
        on: bool,
    },
    /// Wall following on or off.
    WallFollow {
        /// Robot id.
        robot: u32,
        /// `true` starts wall following.
        on: bool,
    },
    /// `p3d view`: show the session as it was at `t` seconds.
    Seek {
        /// Seconds on the recording's clock.
        t: f64,
    },
}

impl Control {
    /// Whether this moves or switches something (needs the control token when one is set).
    pub fn is_command(&self) -> bool {
        !matches!(self, Control::Seek { .. })
    }
}

/// Counters (for tests and the status line).
#[derive(Debug, Default)]
pub struct ViewStats {
    /// Viewers connected now.
    pub viewers: AtomicU64,
    /// Frames viewers skipped because they fell behind.
    pub skipped_frames: AtomicU64,
    /// Viewer messages refused (not JSON, unknown, oversized, or a command without the
    /// token).
    pub refused: AtomicU64,
    /// Controls dropped because the owner's queue was full.
    pub dropped_controls: AtomicU64,
    /// Frames published.
    pub frames: AtomicU64,
}

/// The map as viewers have been sent it: cell -> occupancy in percent (-1 unknown).
#[derive(Debug, Default)]
struct MapMirror {
    resolution_mm: f64,
    origin: [f64; 3],
    cells: HashMap<(i32, i32), i8>,
}

/// One robot's state as the page draws it.
#[derive(Debug, Clone, Serialize)]
pub struct RobotView {
    /// Robot id.
    pub robot: u32,
    /// Seconds (the stream's clock).
    pub t: f64,
    /// Pose drawn: x mm, y mm, heading degrees, in the scene's frame.
    pub pose: [f64; 3],
    /// Odometric pose, mm, mm, degrees.
    pub odometry: [f64; 3],
    /// Ground truth (simulators), in the scene's frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub true_pose: Option<[f64; 3]>,
    /// Translational velocity, mm/s.
    pub vel: f64,
    /// Rotational velocity, deg/s.
    pub rot_vel: f64,
    /// Volts.
    pub battery_v: f64,
    /// Motors enabled.
    pub motors: bool,
    /// Either wheel stalled.
    pub stall: bool,
    /// Front and rear bumper bits.
    pub bumpers: [u8; 2],
    /// SIPs received per second.
    pub sip_rate_hz: f64,
    /// Packets with a bad checksum so far.
    pub bad_checksums: u64,
    /// Body outline (robot frame, mm): length ahead of the centre, length behind it, half
    /// width.
    pub body: [f64; 3],
    /// Sonar beams: transducer pose in the scene's frame, range, age, echo.
    pub sonar: Vec<BeamView>,
    /// One ray per transducer (MobileSim) rather than a 30° cone.
    pub ray: bool,
    /// The controller's winning behaviour this cycle.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub behaviour: Option<String>,
}

/// One sonar beam.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BeamView {
    /// Sonar number (0-15).
    pub n: u8,
    /// Transducer position, scene frame, mm.
    pub x: f64,
    /// Transducer position, scene frame, mm (see `x`).
    pub y: f64,
    /// Axis heading, degrees.
    pub th: f64,
    /// Range, mm.
    pub range: f64,
    /// Age, s.
    pub age: f64,
    /// Heard an echo (not the maximum range).
    pub echo: bool,
}

/// The hub; see the module doc.
#[derive(Debug)]
pub struct ViewHub {
    tx: broadcast::Sender<Arc<str>>,
    scene: Mutex<Option<Arc<str>>>,
    robots: Mutex<BTreeMap<u32, Arc<str>>>,
    map: Mutex<MapMirror>,
    extra: Mutex<Option<Arc<str>>>,
    /// Each robot's path so far (drawn pose, true pose), for viewers that connect late.
    trails: Mutex<BTreeMap<u32, Trails>>,
    controls: mpsc::Sender<Control>,
    token: Option<String>,
    /// Counters.
    pub stats: ViewStats,
}

impl ViewHub {
    /// A hub whose controls go to the returned receiver; `token`, when set, is what a viewer
    /// must present to send commands.
    pub fn new(token: Option<String>) -> (Arc<Self>, mpsc::Receiver<Control>) {
        let (tx, _) = broadcast::channel(FRAME_QUEUE);
        let (ctx, crx) = mpsc::channel(CONTROL_QUEUE);
        let hub = Arc::new(Self {
            tx,
            scene: Mutex::new(None),
            robots: Mutex::new(BTreeMap::new()),
            map: Mutex::new(MapMirror::default()),
            extra: Mutex::new(None),
            trails: Mutex::new(BTreeMap::new()),
            controls: ctx,
            token,
            stats: ViewStats::default(),
        });
        (hub, crx)
    }

    /// The control token, if commands need one.
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    fn publish(&self, frame: Arc<str>) {
        self.stats.frames.fetch_add(1, Ordering::Relaxed);
        // No viewer is not an error.
        let _ = self.tx.send(frame);
    }

    /// The world's walls (mm, scene frame) and how the page should title itself.
    pub fn scene(&self, title: &str, walls: &[[f64; 4]], replay: Option<(f64, f64)>) {
        let v = serde_json::json!({
            "type": "scene",
            "title": title,
            "walls": walls,
            "timeline": replay.map(|(a, b)| [a, b]),
        });
        let frame: Arc<str> = v.to_string().into();
        if let Ok(mut s) = self.scene.lock() {
            *s = Some(frame.clone());
        }
        self.publish(frame);
    }

    /// A robot's state.
    pub fn state(&self, r: &RobotView) {
        let mut v = serde_json::to_value(r).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("type".into(), "state".into());
        }
        let frame: Arc<str> = v.to_string().into();
        if let Ok(mut m) = self.robots.lock() {
            m.insert(r.robot, frame.clone());
        }
        if let Ok(mut t) = self.trails.lock() {
            let (drawn, truth) = t.entry(r.robot).or_default();
            extend_trail(drawn, r.pose);
            if let Some(p) = r.true_pose {
                extend_trail(truth, p);
            }
        }
        self.publish(frame);
    }

    /// Anything else the page shows as text (the demo's score, a replay's position).
    pub fn info(&self, text: &str) {
        let frame: Arc<str> = serde_json::json!({"type": "info", "text": text})
            .to_string()
            .into();
        if let Ok(mut e) = self.extra.lock() {
            *e = Some(frame.clone());
        }
        self.publish(frame);
    }

    /// The map: only the cells that changed since the last call go out. `origin` is where
    /// the map frame sits in the scene's frame (x mm, y mm, rotation degrees); the page
    /// places cells with it.
    pub fn map(&self, map: &dyn OccupancyMap, origin: [f64; 3]) {
        let geom = map.geometry();
        let res = geom.resolution_mm();
        let Ok(mut mirror) = self.map.lock() else {
            return;
        };
        let reset = mirror.resolution_mm != res || mirror.origin != origin;
        if reset {
            mirror.cells.clear();
            mirror.resolution_mm = res;
            mirror.origin = origin;
        }
        let mut changed = Vec::new();
        let mut seen = 0usize;
        for (c, p) in map.known_occupancy() {
            seen += 1;
            let v = (p * 100.0).round().clamp(0.0, 100.0) as i8;
            if mirror.cells.insert((c.x, c.y), v) != Some(v) {
                changed.push([c.x, c.y, i32::from(v)]);
            }
        }
        // Cells that are no longer known (a map restart) go back to unknown.
        if seen < mirror.cells.len() {
            let known: std::collections::HashSet<(i32, i32)> =
                map.known_occupancy().map(|(c, _)| (c.x, c.y)).collect();
            let gone: Vec<(i32, i32)> = mirror
                .cells
                .keys()
                .filter(|k| !known.contains(k))
                .copied()
                .collect();
            for k in gone {
                mirror.cells.remove(&k);
                changed.push([k.0, k.1, -1]);
            }
        }
        if changed.is_empty() && !reset {
            return;
        }
        let frame = map_frame(res, origin, reset, &changed);
        drop(mirror);
        self.publish(frame);
    }

    /// Viewers forget the paths drawn so far (a replay seeking).
    pub fn reset_trails(&self) {
        if let Ok(mut t) = self.trails.lock() {
            t.clear();
        }
        self.publish(r#"{"type":"reset"}"#.into());
    }

    /// A robot's whole path so far (scene frame), replacing what viewers drew.
    pub fn trail(&self, robot: u32, points: &[[f64; 3]]) {
        if let Ok(mut t) = self.trails.lock() {
            let e = t.entry(robot).or_default();
            e.0 = points.to_vec();
            e.1.clear();
        }
        self.publish(trail_frame(robot, points, &[]));
    }

    /// Forgets the map (a replay seeking backwards); viewers clear theirs.
    pub fn clear_map(&self) {
        if let Ok(mut m) = self.map.lock() {
            m.cells.clear();
            let frame = map_frame(m.resolution_mm, m.origin, true, &[]);
            drop(m);
            self.publish(frame);
        }
    }

    /// What a viewer connecting now is sent first: the scene, every robot's latest state,
    /// the whole map, the latest info line.
    pub(crate) fn snapshot(&self) -> Vec<Arc<str>> {
        let mut out = Vec::new();
        if let Ok(s) = self.scene.lock() {
            out.extend(s.iter().cloned());
        }
        if let Ok(m) = self.map.lock() {
            let cells: Vec<[i32; 3]> = m
                .cells
                .iter()
                .map(|((x, y), v)| [*x, *y, i32::from(*v)])
                .collect();
            out.push(map_frame(m.resolution_mm, m.origin, true, &cells));
        }
        if let Ok(t) = self.trails.lock() {
            out.extend(t.iter().map(|(id, (d, tr))| trail_frame(*id, d, tr)));
        }
        if let Ok(r) = self.robots.lock() {
            out.extend(r.values().cloned());
        }
        if let Ok(e) = self.extra.lock() {
            out.extend(e.iter().cloned());
        }
        out
    }

    /// Every frame published from now on (a viewer's feed; lagging receivers skip).
    pub fn frames(&self) -> broadcast::Receiver<Arc<str>> {
        self.tx.subscribe()
    }

    /// A control from a viewer; `authorised` says whether it presented the token (or none
    /// is needed). Returns whether it was accepted.
    pub(crate) fn control(&self, c: Control, authorised: bool) -> bool {
        if c.is_command() && !authorised {
            self.stats.refused.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        if self.controls.try_send(c).is_err() {
            self.stats.dropped_controls.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        true
    }
}

/// A robot's drawn path and true path, scene frame (x, y, heading).
type Trails = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// Most points kept per path (older halves are thinned when it fills).
const TRAIL_POINTS: usize = 20_000;

/// Appends a pose to a path when it moved 20 mm or turned 5° since the last point.
fn extend_trail(v: &mut Vec<[f64; 3]>, p: [f64; 3]) {
    let far = v.last().is_none_or(|q| {
        (p[0] - q[0]).hypot(p[1] - q[1]) >= 20.0
            || p3d_protocol::units::fix_angle_deg(p[2] - q[2]).abs() >= 5.0
    });
    if far {
        if v.len() >= TRAIL_POINTS {
            // Keep every other point of the older half.
            let half = v.len() / 2;
            let old: Vec<[f64; 3]> = v.drain(..half).step_by(2).collect();
            v.splice(0..0, old);
        }
        v.push(p);
    }
}

fn trail_frame(robot: u32, drawn: &[[f64; 3]], truth: &[[f64; 3]]) -> Arc<str> {
    serde_json::json!({"type": "trail", "robot": robot, "points": drawn, "true_points": truth})
        .to_string()
        .into()
}

fn map_frame(res: f64, origin: [f64; 3], reset: bool, cells: &[[i32; 3]]) -> Arc<str> {
    serde_json::json!({
        "type": "map",
        "resolution_mm": res,
        "origin": origin,
        "reset": reset,
        "cells": cells,
    })
    .to_string()
    .into()
}
