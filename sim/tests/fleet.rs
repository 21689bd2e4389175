//! Robots in one world are obstacles to each other, through the protocol as a client sees
//! them: bumpers and stall in the SIP, sonar and laser ranges, SIM_SET_POSE refused, start
//! poses. Each robot has its own session, as each ARIA client has.

use nalgebra::{Isometry2, Vector2};
use p3d_protocol::packet::sip::stall_bits;
use p3d_protocol::packet::{ServerPacket, Sip};
use p3d_protocol::params::RobotParams;
use p3d_protocol::{decode_all, Command};
use p3d_sim::core::SONAR_QUIET_AFTER_S;
use p3d_sim::model::RobotModel;
use p3d_sim::odometry_error::OdometryErrorMode;
use p3d_sim::session::SessionKind;
use p3d_sim::sonar::{RealisticSonar, SonarModel};
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, SimCore};

fn cfg(sonar: SonarModel) -> SimConfig {
    SimConfig {
        sonar,
        odometry_error: OdometryErrorMode::None,
        ..SimConfig::default()
    }
}

fn box10m() -> World {
    World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap())
}

fn send(c: &mut SimCore, r: usize, cmds: &[Command]) {
    for cmd in cmds {
        c.feed(r, &cmd.to_bytes().unwrap());
    }
}

fn packets(c: &mut SimCore, r: usize) -> Vec<ServerPacket> {
    let (frames, stats) = decode_all(&c.take_output(r));
    assert_eq!(stats.bad_checksum, 0);
    frames
        .iter()
        .map(|f| ServerPacket::parse(f.as_ref()).unwrap())
        .collect()
}

fn sips(c: &mut SimCore, r: usize) -> Vec<Sip> {
    packets(c, r)
        .into_iter()
        .filter_map(|p| match p {
            ServerPacket::Sip(s) => Some(s),
            _ => None,
        })
        .collect()
}

/// A robot at `pose` with a client through the handshake, motors on, SIPs flowing.
fn robot_at(c: &mut SimCore, pose: Isometry2<f64>) -> usize {
    let r = c.add_robot_at(SessionKind::MobileSim, false, pose);
    connect(c, r);
    r
}

/// A client on robot `r`, through the handshake, motors on, SIPs flowing.
fn connect(c: &mut SimCore, r: usize) {
    c.attach(r).unwrap();
    send(c, r, &[Command::Pulse, Command::Sync1, Command::Sync2]);
    send(c, r, &[Command::Open, Command::Enable(true)]);
    let _ = c.take_output(r);
}

/// The SIPs each of `robots` was sent since the last look carry two or three rounds of both
/// sonar banks (fewer in the first): what its ring fired since its client came, not a
/// reading of every transducer as if it had fired since 0.
fn assert_sonar_fired_since_the_client_came(c: &mut SimCore, robots: &[usize]) {
    for &r in robots {
        let counts: Vec<usize> = sips(c, r).iter().map(|s| s.sonar.len()).collect();
        assert!(
            counts.len() >= 2
                && counts.iter().all(|&n| n <= 6)
                && counts.iter().skip(1).all(|n| (4..=6).contains(n)),
            "robot {r}: {counts:?}"
        );
    }
}

fn pose(x: f64, y: f64, th_deg: f64) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(x, y), th_deg.to_radians())
}

/// Runs the simulation, every client sending a PULSE each 100 ms (a quiet client trips the
/// watchdog, which stops its robot).
fn run(c: &mut SimCore, seconds: f64) {
    let steps = (seconds / c.config().step).round() as usize;
    let per_pulse = (0.1 / c.config().step).round().max(1.0) as usize;
    for k in 0..steps {
        if k % per_pulse == 0 {
            for r in c.robots() {
                c.feed(r, &Command::Pulse.to_bytes().unwrap());
            }
        }
        c.step();
    }
}

/// Rear extent of the P3-DX body, mm (positive).
fn rear() -> f64 {
    -RobotModel::for_subclass("p3dx")
        .body
        .iter()
        .map(|p| p.x)
        .fold(f64::MAX, f64::min)
}

/// Front extent of the P3-DX body, mm.
fn front() -> f64 {
    RobotModel::for_subclass("p3dx")
        .body
        .iter()
        .map(|p| p.x)
        .fold(f64::MIN, f64::max)
}

#[test]
fn two_robots_driven_head_on_stop_at_contact_with_bumpers_set() {
    let mut c = SimCore::new(cfg(SonarModel::MobileSim), World::empty());
    let a = robot_at(&mut c, pose(0.0, 0.0, 0.0));
    let b = robot_at(&mut c, pose(2000.0, 0.0, 180.0));
    for r in [a, b] {
        send(&mut c, r, &[Command::Vel(300)]);
    }
    run(&mut c, 6.0);
    let (pa, pb) = (c.robot(a).unwrap().true_pose, c.robot(b).unwrap().true_pose);
    let gap = (pb.translation.vector - pa.translation.vector).norm() - 2.0 * front();
    // Touching: no overlap, and stopped within a few millimetres of each other (each moves
    // at most 3 mm per 10 ms step at 300 mm/s).
    assert!((0.0..5.0).contains(&gap), "gap between the fronts {gap} mm");
    for r in [a, b] {
        let robot = c.robot(r).unwrap();
        assert!(robot.stalled(), "robot {r} stalled");
        let (front_bumps, rear_bumps) = robot.bumpers();
        // Head on: the middle front segment (bearing 0) and nothing behind.
        assert_ne!(
            front_bumps & 0b00100,
            0,
            "robot {r} front bumps {front_bumps:05b}"
        );
        assert_eq!(rear_bumps, 0);
        assert_eq!(robot.collisions, 1, "one contact, not a flicker");
        let last = sips(&mut c, r).pop().expect("SIPs");
        assert_ne!(last.stall_bumpers & stall_bits::LEFT_STALL, 0);
        assert_ne!(last.stall_bumpers & stall_bits::RIGHT_STALL, 0);
        assert_ne!(last.stall_bumpers & stall_bits::front_segment(2), 0);
    }
    // The stall is the body's doing: each can back away.
    for r in [a, b] {
        send(&mut c, r, &[Command::Vel(-200)]);
    }
    run(&mut c, 2.0);
    for r in [a, b] {
        let robot = c.robot(r).unwrap();
        assert!(!robot.stalled());
        assert_eq!(robot.bumpers(), (0, 0));
    }
    let (pa, pb) = (c.robot(a).unwrap().true_pose, c.robot(b).unwrap().true_pose);
    assert!((pb.translation.vector - pa.translation.vector).norm() > 2.0 * front() + 300.0);
}

#[test]
fn a_robot_driving_into_a_standing_one_stops_without_pushing_it() {
    let mut c = SimCore::new(cfg(SonarModel::MobileSim), World::empty());
    let a = robot_at(&mut c, pose(0.0, 0.0, 0.0));
    // Broadside on: the mover's front meets the other's flank.
    let b = robot_at(&mut c, pose(1200.0, 0.0, 90.0));
    send(&mut c, a, &[Command::Vel(400)]);
    run(&mut c, 5.0);
    let standing = c.robot(b).unwrap();
    assert_eq!(standing.true_pose, pose(1200.0, 0.0, 90.0));
    assert!(!standing.stalled());
    let mover = c.robot(a).unwrap();
    assert!(mover.stalled());
    let half_width = RobotParams::for_subclass("p3dx").robot_width / 2.0;
    let reach = mover.true_pose.translation.x + front();
    assert!(
        (1200.0 - half_width - reach) < 5.0 && reach <= 1200.0 - half_width,
        "front at {reach}, flank at {}",
        1200.0 - half_width
    );
    // The standing robot feels it: a bumper pressed at its left flank (the end segments of
    // its rings there), its wheels not stalled, in its own SIPs as in the mover's.
    let (front_bumps, rear_bumps) = standing.bumpers();
    assert!(
        front_bumps & 0b00001 != 0 || rear_bumps & 0b10000 != 0,
        "struck robot's bumpers {front_bumps:05b} {rear_bumps:05b}"
    );
    let last = sips(&mut c, b).pop().expect("SIPs");
    let flank = stall_bits::front_segment(0) | stall_bits::rear_segment(4);
    assert_ne!(last.stall_bumpers & flank, 0, "{:016b}", last.stall_bumpers);
    assert_eq!(
        last.stall_bumpers & (stall_bits::LEFT_STALL | stall_bits::RIGHT_STALL),
        0
    );
    assert_eq!(
        c.robot(b).unwrap().collisions,
        0,
        "the struck one did not drive into it"
    );
    // The mover backs off: nothing presses on the standing one any more.
    send(&mut c, a, &[Command::Vel(-200)]);
    run(&mut c, 1.0);
    assert_eq!(c.robot(b).unwrap().bumpers(), (0, 0));
    let last = sips(&mut c, b).pop().expect("SIPs");
    assert_eq!(last.stall_bumpers & flank, 0);
}

/// The readings of transducer `n` in the SIPs.
fn readings(sips: &[Sip], n: u8) -> Vec<f64> {
    sips.iter()
        .flat_map(|s| s.sonar.iter())
        .filter(|r| r.number == n)
        .map(|r| f64::from(r.range_raw))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    assert!(!v.is_empty());
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn one_robots_sonar_sees_the_other_at_the_right_range() {
    let units = RobotParams::for_subclass("p3dx").sonar;
    let axis = |n: u8| units.iter().find(|u| u.number == n).copied().unwrap();
    for sonar in [
        SonarModel::MobileSim,
        SonarModel::Realistic(RealisticSonar::ideal()),
    ] {
        // Near enough that the MobileSim model's one ray along each axis meets the other
        // robot too (at 10° off the line between them).
        for (distance, heading) in [(900.0, 180.0), (1000.0, 0.0), (800.0, 90.0)] {
            let mut c = SimCore::new(cfg(sonar), World::empty());
            let a = robot_at(&mut c, pose(0.0, 0.0, 0.0));
            let b = robot_at(&mut c, pose(distance, 0.0, heading));
            run(&mut c, 3.0);
            let got = sips(&mut c, a);
            // The face of the other robot that looks at this one, mm from its centre.
            let body = RobotModel::for_subclass("p3dx").body;
            let face = match heading as i64 {
                180 => body.iter().map(|p| p.x).fold(f64::MIN, f64::max),
                0 => -body.iter().map(|p| p.x).fold(f64::MAX, f64::min),
                _ => body.iter().map(|p| p.y).fold(f64::MIN, f64::max),
            };
            for n in [3u8, 4] {
                let u = axis(n);
                let square = distance - face - u.x_mm;
                // A ray meets the face along its axis; a cone at the foot of the perpendicular.
                let want = match sonar {
                    SonarModel::MobileSim => square / u.heading_deg.to_radians().cos(),
                    _ => square,
                };
                let r = median(readings(&got, n));
                assert!(
                    (r - want).abs() < 25.0,
                    "{sonar:?}, other robot {distance} mm ahead facing {heading}°: \
                     sonar {n} reads {r}, the other's face is {want:.0} mm away"
                );
            }
            // Transducers looking away see nothing (the empty world).
            let side = median(readings(&got, 0));
            assert!(side >= 4999.0, "sonar 0 reads {side}");
            // Without the other robot the same transducers see nothing either.
            c.detach(b);
            let _ = c.take_output(a);
            c.remove_robot(b);
            run(&mut c, 3.0);
            let alone = median(readings(&sips(&mut c, a), 3));
            assert!(alone >= 4999.0, "{sonar:?}: alone, sonar 3 reads {alone}");
        }
    }
}

#[test]
fn the_laser_sees_the_other_robot() {
    let mut c = SimCore::new(cfg(SonarModel::MobileSim), box10m());
    let a = robot_at(&mut c, pose(-2000.0, 0.0, 0.0));
    let _b = robot_at(&mut c, pose(0.0, 0.0, 180.0));
    // ARIA's simulated laser: enable.
    send(&mut c, a, &[Command::AdSel(1)]);
    run(&mut c, 1.0);
    let ranges: Vec<u16> = packets(&mut c, a)
        .into_iter()
        .filter_map(|p| match p {
            ServerPacket::Laser(l) => Some(l),
            _ => None,
        })
        .flat_map(|l| l.ranges_mm)
        .collect();
    assert!(!ranges.is_empty(), "laser packets");
    let nearest = ranges.iter().copied().min().unwrap();
    // The other's front face is 2000 - front() from the laser at the robot centre; the box
    // walls are 3 m away or more.
    let want = 2000.0 - front();
    assert!(
        (f64::from(nearest) - want).abs() < 40.0,
        "nearest laser range {nearest}, the other robot at {want:.0}"
    );
}

#[test]
fn sim_set_pose_into_another_robot_or_a_wall_is_refused() {
    let mut c = SimCore::new(cfg(SonarModel::MobileSim), box10m());
    let a = robot_at(&mut c, pose(0.0, 0.0, 0.0));
    let _b = robot_at(&mut c, pose(2000.0, 0.0, 0.0));
    let stat = |c: &mut SimCore| {
        send(c, a, &[Command::SimStat(1)]);
        packets(c, a)
            .into_iter()
            .filter_map(|p| match p {
                ServerPacket::SimStat(s) => Some((s.true_x_mm, s.true_y_mm)),
                _ => None,
            })
            .next_back()
            .unwrap()
    };
    // Onto the other robot, and overlapping it by a few centimetres.
    for (x, y) in [(2000, 0), (2000 - (front() + rear()) as i32 + 30, 0)] {
        send(&mut c, a, &[Command::SimSetPose { x, y, th: 0 }]);
        assert_eq!(stat(&mut c), (0, 0), "SIM_SET_POSE to {x},{y} refused");
    }
    // Into the box's wall (the box is 10 m across, centred on the start).
    send(
        &mut c,
        a,
        &[Command::SimSetPose {
            x: 0,
            y: 4990,
            th: 0,
        }],
    );
    assert_eq!(stat(&mut c), (0, 0));
    assert_eq!(c.session_stats(a).unwrap().refused_poses, 3);
    // Next to the other robot, touching nothing: done.
    let beside = 2000 - (front() + rear()) as i32 - 30;
    send(
        &mut c,
        a,
        &[Command::SimSetPose {
            x: beside,
            y: 0,
            th: 0,
        }],
    );
    assert_eq!(stat(&mut c), (beside, 0));
    // SIM_RESET home is free again: done.
    send(&mut c, a, &[Command::SimReset]);
    assert_eq!(stat(&mut c), (0, 0));
}

#[test]
fn a_fleet_starts_on_free_places_and_each_start_is_its_own() {
    let world = box10m();
    let mut cfg = cfg(SonarModel::MobileSim);
    cfg.start = Some(pose(-3000.0, -3000.0, 45.0));
    cfg.more_starts = vec![pose(3000.0, 3000.0, -90.0), pose(3000.0, 3000.0, 0.0)];
    let mut c = SimCore::new(cfg.clone(), world.clone());
    let robots: Vec<usize> = (0..12)
        .map(|_| c.try_add_robot(SessionKind::MobileSim, false).unwrap())
        .collect();
    let p = |r: usize| c.robot(r).unwrap().true_pose;
    assert_eq!(p(robots[0]), pose(-3000.0, -3000.0, 45.0));
    assert_eq!(p(robots[1]), pose(3000.0, 3000.0, -90.0));
    // The third robot's own start is taken by the second: it goes to a free place.
    assert_ne!(p(robots[2]).translation, p(robots[1]).translation);
    // Nobody touches a wall or another robot.
    for &r in &robots {
        let body = c.robot(r).unwrap().body_at(&p(r));
        assert!(
            !p3d_sim::fleet::Obstacles::touches(&c.scene(r), &body),
            "robot {r}"
        );
    }
    // box10m holds a few hundred, not a thousand; an empty world's open floor as many.
    let fits = SimCore::fleet_fits(&cfg, &world, 1000);
    assert!((100..1000).contains(&fits), "{fits} robots fit in box10m");
}

#[test]
fn a_thousand_robots_fit_in_the_warehouse() {
    let world = World::from_map(&MapFile::parse(bundled("warehouse").unwrap()).unwrap());
    let cfg = cfg(SonarModel::MobileSim);
    assert_eq!(SimCore::fleet_fits(&cfg, &world, 1000), 1000);
}

#[test]
fn a_turn_blocked_by_a_neighbour_stalls_and_counts() {
    let mut c = SimCore::new(cfg(SonarModel::MobileSim), World::empty());
    let a = robot_at(&mut c, pose(0.0, 0.0, 0.0));
    // Side by side, the flanks clear, but a corner of a turning P3-DX sweeps farther out
    // than its flank.
    let body = RobotModel::for_subclass("p3dx").body;
    let corner = body.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
    let flank = body.iter().map(|p| p.y).fold(0.0, f64::max);
    let apart = flank + corner - 30.0;
    let b = robot_at(&mut c, pose(0.0, apart, 0.0));
    // Clockwise the rear-left corner (the farthest) swings towards the neighbour, facing it
    // after a 63° turn.
    send(&mut c, a, &[Command::RVel(-30)]);
    run(&mut c, 4.0);
    let turner = c.robot(a).unwrap();
    let th = turner.true_pose.rotation.angle().to_degrees();
    assert!((-63.0..-20.0).contains(&th), "turned {th}°");
    assert!(turner.stalled(), "a blocked turn stalls the wheels");
    assert_eq!((turner.collisions, turner.robot_contacts), (1, 1));
    assert_eq!(turner.drive.velocities().1, 0.0);
    let last = sips(&mut c, a).pop().unwrap();
    assert_ne!(last.stall_bumpers & stall_bits::LEFT_STALL, 0);
    assert_eq!(c.robot(b).unwrap().true_pose, pose(0.0, apart, 0.0));
    // Turning the other way is free.
    send(&mut c, a, &[Command::RVel(30)]);
    run(&mut c, 2.0);
    assert!(!c.robot(a).unwrap().stalled());
    // Against a wall it is a collision but not a robot contact.
    let mut c = SimCore::new(cfg(SonarModel::MobileSim), box10m());
    let a = robot_at(&mut c, pose(0.0, 5000.0 - corner + 30.0, 0.0));
    send(&mut c, a, &[Command::RVel(-30)]);
    run(&mut c, 4.0);
    let r = c.robot(a).unwrap();
    assert_eq!((r.collisions, r.robot_contacts), (1, 0));
}

/// A crowd run on one thread and on four gives the same bytes to every client and the same
/// true poses: each robot senses and runs its session on whichever thread, from the poses the
/// step left, drawing its own random numbers in its own order. With this simulator's timing
/// and with MobileSim's (`--compat mobilesim`: its sonar, its sessions run after the
/// clients' commands are read).
#[test]
fn a_crowd_runs_the_same_on_any_number_of_threads() {
    for base in [SimConfig::default(), SimConfig::mobilesim()] {
        crowd_on_one_and_four_threads(base);
    }
}

fn crowd_on_one_and_four_threads(base: SimConfig) {
    let crowd = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut c = SimCore::new(
                SimConfig {
                    odometry_error: OdometryErrorMode::RandomEachUpdate,
                    // Flat out: the sensing runs on the pool's threads.
                    speed: 0.0,
                    ..base.clone()
                },
                box10m(),
            );
            // 24 robots side by side (more than the step's threshold for going parallel),
            // driving in circles into each other: contacts, stalls, robots in each other's
            // sonar.
            let robots: Vec<usize> = (0..24)
                .map(|_| c.add_robot(SessionKind::MobileSim, false))
                .collect();
            let mut out = vec![Vec::new(); robots.len()];
            for (k, &r) in robots.iter().enumerate() {
                c.attach(r).unwrap();
                send(&mut c, r, &[Command::Pulse, Command::Sync1, Command::Sync2]);
                send(&mut c, r, &[Command::Open, Command::Enable(true)]);
                let turn = if k % 2 == 0 { 40 } else { -30 };
                send(&mut c, r, &[Command::Vel(300), Command::RVel(turn)]);
            }
            for step in 0..1500 {
                if step % 10 == 0 {
                    for &r in &robots {
                        c.feed(r, &Command::Pulse.to_bytes().unwrap());
                    }
                }
                c.step();
                for (k, &r) in robots.iter().enumerate() {
                    out[k].extend_from_slice(&c.take_output(r));
                }
            }
            let poses: Vec<_> = robots
                .iter()
                .map(|&r| c.robot(r).unwrap().true_pose)
                .collect();
            let contacts: u64 = robots.iter().map(|&r| c.robot(r).unwrap().collisions).sum();
            (out, poses, contacts)
        })
    };
    let one = crowd(1);
    let four = crowd(4);
    assert!(one.2 > 0, "the crowd touched: {} collisions", one.2);
    assert!(one.0.iter().all(|o| o.len() > 5_000), "SIPs flowed");
    assert_eq!(one.1, four.1, "true poses");
    assert_eq!(one.0, four.0, "every client's bytes");
}

#[test]
fn a_robot_added_to_a_running_simulation_fires_from_when_it_came() {
    let mut c = SimCore::new(
        cfg(SonarModel::Realistic(RealisticSonar::default())),
        box10m(),
    );
    let first = robot_at(&mut c, pose(-2000.0, 0.0, 0.0));
    run(&mut c, 60.0);
    let _ = sips(&mut c, first);
    let late = robot_at(&mut c, pose(2000.0, 0.0, 0.0));
    run(&mut c, 0.3);
    // As for the robot there from the start.
    assert_sonar_fired_since_the_client_came(&mut c, &[first, late]);
}

#[test]
fn a_robot_long_without_a_client_fires_no_sonar_until_one_comes() {
    // Nobody would be sent what it reads: after SONAR_QUIET_AFTER_S its ring is quiet, and
    // starts when a client attaches, so the first SIPs carry what fired since, not a reading
    // of every transducer left from before. A client within that time (one that reconnects,
    // or comes a moment late) finds the ring running: its first SIP carries the newest
    // reading of each of the 16, as from a real robot's ring.
    let mut c = SimCore::new(
        cfg(SonarModel::Realistic(RealisticSonar::default())),
        box10m(),
    );
    let watched = robot_at(&mut c, pose(-2000.0, 0.0, 0.0));
    let idle = c.add_robot_at(SessionKind::MobileSim, false, pose(2000.0, 0.0, 0.0));
    let late = c.add_robot_at(SessionKind::MobileSim, false, pose(0.0, 2000.0, 0.0));
    run(&mut c, 1.0);
    connect(&mut c, late);
    run(&mut c, 0.3);
    let first: Vec<usize> = sips(&mut c, late).iter().map(|s| s.sonar.len()).collect();
    assert_eq!(first.first(), Some(&16), "{first:?}");
    run(&mut c, SONAR_QUIET_AFTER_S + 1.0);
    let _ = sips(&mut c, watched);
    let _ = sips(&mut c, late);
    connect(&mut c, idle);
    run(&mut c, 0.3);
    assert_sonar_fired_since_the_client_came(&mut c, &[watched, idle]);
    // One whose client left: quiet after the same time, afresh when the next comes.
    c.detach(late);
    run(&mut c, SONAR_QUIET_AFTER_S + 1.0);
    let _ = sips(&mut c, watched);
    let _ = sips(&mut c, idle);
    connect(&mut c, late);
    run(&mut c, 0.3);
    assert_sonar_fired_since_the_client_came(&mut c, &[watched, idle, late]);
}

#[test]
fn after_a_step_the_clients_to_wake_are_those_it_gave_output_each_listed_once() {
    // The server wakes, after each step, only the clients the core lists (`take_ready`), not
    // every client of a thousand: the list must hold every client a step gave output and no
    // other, and stay as short as the fleet when nobody takes it.
    let mut c = SimCore::new(cfg(SonarModel::MobileSim), box10m());
    let a = robot_at(&mut c, pose(-2000.0, 0.0, 0.0));
    let b = robot_at(&mut c, pose(2000.0, 0.0, 0.0));
    let alone = c.add_robot_at(SessionKind::MobileSim, false, pose(0.0, 2000.0, 0.0));
    let mut ready = Vec::new();
    c.take_ready(&mut ready);
    ready.clear();
    // Ten seconds of SIPs nobody took: each client listed once.
    run(&mut c, 10.0);
    c.take_ready(&mut ready);
    ready.sort_unstable();
    assert_eq!(ready, vec![a, b]);
    let _ = c.take_output(a);
    let _ = c.take_output(b);
    // Step by step: listed exactly when the step left it output (a SIP every 100 ms).
    let mut listed = [0, 0];
    for _ in 0..50 {
        c.step();
        ready.clear();
        c.take_ready(&mut ready);
        assert!(!ready.contains(&alone));
        for (n, r) in [a, b].into_iter().enumerate() {
            assert_eq!(ready.contains(&r), c.has_output(r), "robot {r}");
            if ready.contains(&r) {
                listed[n] += 1;
                assert!(!sips(&mut c, r).is_empty());
            }
        }
    }
    assert!(listed.iter().all(|&n| (4..=6).contains(&n)), "{listed:?}");
    // A client a step closes is listed too, so that its task flushes and goes: one that
    // never completes the handshake.
    c.attach(alone).unwrap();
    for _ in 0..1100 {
        c.step();
    }
    ready.clear();
    c.take_ready(&mut ready);
    assert_eq!(c.closing(alone), Some("handshake timed out"));
    assert!(ready.contains(&alone), "{ready:?}");
}
