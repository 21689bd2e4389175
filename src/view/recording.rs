//! `p3d view RECORDING`: a recorded session as a timeline the page scrubs through.
//!
//! The robot-to-client bytes are decoded once into the robot's state at every SIP (the
//! client's own state tracker, so the page shows what `p3d connect` showed), and the map as
//! it was at a time is rebuilt from the recording up to that time with the mapper the
//! recording would get from `p3d map`.

use std::collections::VecDeque;
use std::sync::Arc;

use p3d_protocol::capture::{DataRecord, Direction};
use p3d_protocol::params::RobotParams;
use p3d_protocol::ServerPacket;

use super::feed::{robot_view, Frame};
use super::hub::{RobotView, ViewHub};
use crate::client::config::SonarConfig;
use crate::client::state::Tracker;
use crate::client::RobotState;
use crate::map_pipeline::{MapBuildConfig, MapBuilder};

/// The decoded session.
#[derive(Debug)]
pub struct Timeline {
    views: Vec<RobotView>,
    records: Vec<DataRecord>,
    map: MapBuildConfig,
    frame: Frame,
}

impl Timeline {
    /// Decodes the robot's side of a recording. `frame` places its odometry in the scene.
    pub fn new(records: Vec<DataRecord>, map: MapBuildConfig, frame: Frame) -> Self {
        let records: Vec<DataRecord> = records
            .into_iter()
            .filter(|r| r.dir == Direction::S2c)
            .collect();
        let sonar = SonarConfig::default();
        let mut params = RobotParams::p3dx();
        let mut state = RobotState::new(&sonar);
        let mut tracker = Tracker::new(&params, None, sonar, &mut state);
        let mut events = VecDeque::new();
        let mut views = Vec::new();
        let mut ray = false;
        p3d_protocol::capture::for_each_frame(&records, |r, f| {
            let Ok(p) = ServerPacket::parse(f) else {
                return;
            };
            if let ServerPacket::RobotId(id) = &p {
                params = RobotParams::for_subclass(&id.subclass);
                state = RobotState::new(&sonar);
                tracker = Tracker::new(&params, None, sonar, &mut state);
                ray = matches!(id.name.as_str(), "MobileSim" | "AMRISim");
            }
            if let ServerPacket::SimInfo(info) = &p {
                ray = !info
                    .devices
                    .iter()
                    .any(|d| d.kind == p3d_protocol::packet::simulator::SONAR_BEAM_DEVICE);
            }
            let sip = tracker.on_packet(r.t, &p, &mut state, &mut events);
            events.clear();
            if sip {
                state.t_s = r.t;
                views.push(robot_view(0, &state, &params, &frame, false, ray, None));
            }
        });
        Self {
            views,
            records,
            map,
            frame,
        }
    }

    /// First and last SIP time, s.
    pub fn span(&self) -> Option<(f64, f64)> {
        Some((self.views.first()?.t, self.views.last()?.t))
    }

    /// How many SIPs.
    pub fn len(&self) -> usize {
        self.views.len()
    }

    /// Whether there is nothing to show.
    pub fn is_empty(&self) -> bool {
        self.views.is_empty()
    }

    /// Publishes the session as it was at `t`: the robot, its path so far and the map.
    pub fn show(&self, hub: &Arc<ViewHub>, t: f64) {
        let n = self.views.partition_point(|v| v.t <= t);
        hub.reset_trails();
        let path: Vec<[f64; 3]> = self.views.iter().take(n).map(|v| v.pose).collect();
        hub.trail(0, &path);
        if let Some(v) = n.checked_sub(1).and_then(|i| self.views.get(i)) {
            hub.state(v);
        }
        if let Ok(mut b) = MapBuilder::new(self.map.clone()) {
            for r in self.records.iter().take_while(|r| r.t <= t) {
                b.on_record(r);
            }
            let _ = b.finish();
            hub.clear_map();
            hub.map(b.map(), self.frame.origin());
        }
        hub.info(&format!(
            "{:.1} s of {:.1} s",
            t,
            self.span().map_or(0.0, |s| s.1)
        ));
    }
}
