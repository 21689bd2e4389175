//! `p3d sim --view`: every robot of a running simulator, seen from the simulator's side
//! (true pose, what its sonar last sent), and the page's drive controls applied to it.

use std::sync::Arc;
use std::time::Duration;

use nalgebra::Point2;
use p3d_sim::sonar::SonarModel;
use p3d_sim::Simulator;
use tokio::sync::mpsc;

use super::hub::{BeamView, Control, RobotView, ViewHub};

/// Publishes the simulator's world once and its robots every `period`, and carries out the
/// viewers' controls, until the simulator shuts down.
pub async fn run(
    sim: Simulator,
    hub: Arc<ViewHub>,
    mut controls: mpsc::Receiver<Control>,
    title: String,
    period: Duration,
) {
    let walls = sim.with_core(|c| super::feed::walls(&c.world()));
    hub.scene(&title, &walls, None);
    let cancelled = sim.cancelled();
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tokio::select! {
            _ = cancelled.cancelled() => break,
            _ = tick.tick() => {
                for v in snapshot(&sim) {
                    hub.state(&v);
                }
            }
            Some(c) = controls.recv() => apply(&sim, &c),
        }
    }
}

/// Every robot as the page draws it.
pub fn snapshot(sim: &Simulator) -> Vec<RobotView> {
    sim.with_core(|core| {
        let now = core.time();
        core.robots()
            .into_iter()
            .filter_map(|i| {
                let r = core.robot(i)?;
                let p = r.true_pose;
                let th = p.rotation.angle().to_degrees();
                let params = &r.config().model.params;
                let conv = params.conversions();
                let sonar = r
                    .last_sonar()
                    .iter()
                    .filter_map(|(n, raw, t)| {
                        let u = params.sonar_unit(*n)?;
                        let at = p * Point2::new(u.x_mm, u.y_mm);
                        let range = conv.range_mm(*raw);
                        Some(BeamView {
                            n: *n,
                            x: at.x,
                            y: at.y,
                            th: p3d_protocol::units::fix_angle_deg(th + u.heading_deg),
                            range,
                            age: (now - t).max(0.0),
                            echo: range < r.config().model.sonar_max_range_mm,
                        })
                    })
                    .collect();
                let (vel, rot_vel) = r.drive.velocities();
                let (front, rear) = r.bumpers();
                let pose = [p.translation.x, p.translation.y, th];
                Some(RobotView {
                    robot: u32::try_from(i).unwrap_or(u32::MAX),
                    t: now,
                    pose,
                    odometry: [r.odo.x, r.odo.y, r.odo.th.to_degrees()],
                    true_pose: Some(pose),
                    vel,
                    rot_vel,
                    battery_v: f64::from(r.battery_dv) / 10.0,
                    motors: r.drive.motors_enabled(),
                    stall: r.stalled(),
                    bumpers: [front, rear],
                    sip_rate_hz: 10.0,
                    bad_checksums: core.decoder_stats(i).map_or(0, |s| s.bad_checksum),
                    body: [
                        params.robot_length_front,
                        params.robot_length_rear,
                        params.robot_width / 2.0,
                    ],
                    sonar,
                    ray: matches!(r.sonar_model(), SonarModel::MobileSim),
                    behaviour: None,
                })
            })
            .collect()
    })
}

/// A viewer's control, applied to the simulated robot directly (as MobileSim's window
/// lets one drag a robot). Wall following belongs to a client, not to the simulator.
pub fn apply(sim: &Simulator, c: &Control) {
    sim.with_core(|core| {
        let find = |robot: u32| {
            core.robots()
                .into_iter()
                .find(|i| u32::try_from(*i).ok() == Some(robot))
        };
        match *c {
            Control::Drive { robot, vel, rot } => {
                if let Some(r) = find(robot).and_then(|i| core.robot_mut(i)) {
                    if vel.is_finite() && rot.is_finite() {
                        r.drive.set_vel(vel.clamp(-2000.0, 2000.0));
                        r.drive.set_rot_vel(rot.clamp(-300.0, 300.0));
                    }
                }
            }
            Control::Stop { robot } => {
                if let Some(r) = find(robot).and_then(|i| core.robot_mut(i)) {
                    r.drive.stop();
                }
            }
            Control::Motors { robot, on } => {
                if let Some(r) = find(robot).and_then(|i| core.robot_mut(i)) {
                    r.drive.set_motors(on);
                }
            }
            Control::WallFollow { .. } | Control::Seek { .. } => {
                tracing::info!("the simulator's view cannot {}", super::server::describe(c));
            }
        }
    });
}
