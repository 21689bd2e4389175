//! Three wall-following robots in one world for 20 simulated minutes: each treats the others
//! as obstacles (it sees them with its sonar, as it sees walls), and none touches another.
//! Scored from the simulator's true trajectories, not from what the robots believe: at every
//! moment one robot reports its pose, the others' poses are interpolated to it and the three
//! bodies are tested for overlap.
//!
//! Paused tokio time: the run takes seconds, and is the same on every machine.

use std::time::Duration;

use nalgebra::{Isometry2, Point2, Vector2};
use p3d::client::{ClientConfig, Robot};
use p3d::controller::{task, Controller, Params};
use p3d::scenario::{ScenarioConfig, SonarChoice};
use p3d::transport::FnConnector;
use p3d_sim::model::RobotModel;
use p3d_sim::robot::TrajectoryPoint;
use p3d_sim::session::SessionKind;
use p3d_sim::world::{resolve, Segment, Surface, World};
use p3d_sim::Simulator;

const MINUTES: f64 = 20.0;

/// One robot's controller for the whole run; returns its run statistics.
async fn follow(sim: Simulator, index: usize) -> task::RunStats {
    let link = sim.clone();
    let connector = FnConnector::new("simulator (in-process)", None, move || {
        let s = link.clone();
        async move { Ok(s.connect_in_process(Some(index))) }
    });
    let robot = Robot::connect_with(connector, ClientConfig::default(), None)
        .await
        .expect("connect");
    let mut controller = Controller::from_params(&Params::fixed());
    let stop = tokio::time::sleep(Duration::from_secs_f64(MINUTES * 60.0));
    let stats = task::run(&robot, &mut controller, None, &mut |_| {}, stop)
        .await
        .expect("controller run");
    robot.disconnect().await.expect("disconnect");
    stats
}

/// The pose of a trajectory at time `t`, interpolated between its samples.
fn pose_at(traj: &[TrajectoryPoint], t: f64) -> Option<Isometry2<f64>> {
    let k = traj.partition_point(|p| p.t < t);
    let (a, b) = (traj.get(k.checked_sub(1)?)?, traj.get(k)?);
    let f = if b.t > a.t {
        (t - a.t) / (b.t - a.t)
    } else {
        0.0
    };
    let dth = nalgebra::UnitComplex::new(b.th_rad - a.th_rad).angle();
    Some(Isometry2::new(
        Vector2::new(
            a.x_mm + f * (b.x_mm - a.x_mm),
            a.y_mm + f * (b.y_mm - a.y_mm),
        ),
        a.th_rad + f * dth,
    ))
}

/// The body outline at `pose` as segments of a world, to test another body against.
fn body_world(body: &[Point2<f64>], pose: &Isometry2<f64>) -> World {
    let segments = body
        .iter()
        .zip(body.iter().cycle().skip(1))
        .map(|(a, b)| Segment {
            a: pose * a,
            b: pose * b,
            surface: Surface::Smooth,
        })
        .collect();
    World::from_segments(segments, Isometry2::identity())
}

async fn three_followers(world: &str) {
    let mut cfg = ScenarioConfig::new(world, SonarChoice::Realistic, Params::fixed()).sim_config();
    cfg.keep_trajectory = true;
    let (map, _) = resolve(world).unwrap();
    let sim = Simulator::start(cfg, World::from_map(&map));
    let robots: Vec<usize> = (0..3)
        .map(|_| sim.add_robot(SessionKind::MobileSim))
        .collect();
    let (a, b, c) = tokio::join!(
        follow(sim.clone(), robots[0]),
        follow(sim.clone(), robots[1]),
        follow(sim.clone(), robots[2]),
    );
    sim.shutdown().await;
    let body = RobotModel::for_subclass("p3dx").body;
    let (trajs, contacts, collisions): (Vec<Vec<TrajectoryPoint>>, Vec<u64>, Vec<u64>) = sim
        .with_core(|core| {
            let t = robots.iter().map(|&r| core.trajectory(r)).collect();
            let r = |f: fn(&p3d_sim::robot::SimRobot) -> u64| {
                robots.iter().map(|&i| core.robot(i).map_or(0, f)).collect()
            };
            (t, r(|r| r.robot_contacts), r(|r| r.collisions))
        });
    // Each robot drove its 20 minutes and moved on (it did not stand still to avoid the
    // others).
    for (k, (t, stats)) in trajs.iter().zip([&a, &b, &c]).enumerate() {
        let span = t.last().unwrap().t - t.first().unwrap().t;
        assert!(
            span > MINUTES * 60.0 - 5.0,
            "{world}: robot {k} ran {span} s"
        );
        let path: f64 = t
            .windows(2)
            .map(|w| ((w[1].x_mm - w[0].x_mm).powi(2) + (w[1].y_mm - w[0].y_mm).powi(2)).sqrt())
            .sum();
        assert!(
            path > 50_000.0,
            "{world}: robot {k} drove only {path:.0} mm; {stats:?}"
        );
    }
    // From the true trajectories: at each of robot k's samples, no other body overlaps its.
    let mut closest = f64::INFINITY;
    let mut overlaps = 0;
    for (k, tk) in trajs.iter().enumerate() {
        for p in tk {
            let mine = Isometry2::new(Vector2::new(p.x_mm, p.y_mm), p.th_rad);
            let poly: Vec<Point2<f64>> = body.iter().map(|v| mine * v).collect();
            for (j, tj) in trajs.iter().enumerate().filter(|(j, _)| *j > k) {
                let Some(other) = pose_at(tj, p.t) else {
                    continue;
                };
                let d = (other.translation.vector - mine.translation.vector).norm();
                closest = closest.min(d);
                if d < 800.0 && body_world(&body, &other).intersects_polygon(&poly) {
                    overlaps += 1;
                    eprintln!("{world}: robots {k} and {j} touch at t = {:.1} s", p.t);
                }
            }
        }
    }
    eprintln!(
        "{world}: closest centres {closest:.0} mm, robot contacts {contacts:?}, \
         collisions {collisions:?}"
    );
    assert_eq!(overlaps, 0, "{world}: bodies overlapped");
    assert_eq!(
        contacts,
        vec![0, 0, 0],
        "{world}: the simulator stopped a robot on another"
    );
}

#[tokio::test(start_paused = true)]
async fn three_wall_followers_in_box10m_never_touch() {
    three_followers("box10m").await;
}

#[tokio::test(start_paused = true)]
async fn three_wall_followers_in_world3_never_touch() {
    three_followers("world3").await;
}

#[tokio::test(start_paused = true)]
async fn three_wall_followers_in_a_generated_office_never_touch() {
    three_followers("random:3").await;
}
