//! The reflector against the keep-alive traffic of the shared ARIA captures.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use p3d_protocol::Command;

use super::*;

/// MobileSim's CONFIG current values (3000 mm/s, 300, 300, 150 deg/s, 100, 100), tops 9999.
fn mobilesim_limits() -> Limits {
    Limits {
        desired: [3000.0, 300.0, 300.0, 150.0, 100.0, 100.0],
        top: [9999.0; 6],
        settable_vel: true,
        settable_acc: true,
    }
}

struct Run {
    r: Reflector,
    t0: Instant,
}

impl Run {
    fn new() -> Self {
        Self {
            r: Reflector::new(
                ReflectorConfig::default(),
                Conversions::default(),
                mobilesim_limits(),
            ),
            t0: Instant::now(),
        }
    }
    /// One cycle at `ms` after the start.
    fn cycle(&mut self, ms: u64) -> Vec<Command> {
        let mut out = VecDeque::new();
        self.r
            .on_cycle(self.t0 + Duration::from_millis(ms), 0.0, &mut out);
        out.into()
    }
}

#[test]
fn first_cycle_sends_limits_in_aria_order_then_pulse() {
    let mut run = Run::new();
    // amrisim_a_simpleConnect at 0.922 s.
    assert_eq!(
        run.cycle(0),
        vec![
            Command::SetV(3000),
            Command::SetA(300),
            Command::SetA(-300),
            Command::SetRv(150),
            Command::SetRa(100),
            Command::SetRa(-100),
            Command::Pulse,
        ]
    );
}

#[test]
fn idle_pulse_every_refresh_on_sip_boundaries() {
    let mut run = Run::new();
    run.cycle(0);
    let mut pulses = Vec::new();
    for k in 1..=30 {
        let ms = k * 100;
        if run.cycle(ms) == vec![Command::Pulse] {
            pulses.push(ms);
        }
    }
    assert_eq!(pulses, vec![500, 1000, 1500, 2000, 2500, 3000]);
    // A SIP period slightly under 100 ms pushes the PULSE to the sixth SIP, as in the
    // captures (0.60 s gaps).
    let mut run = Run::new();
    run.cycle(0);
    let got: Vec<u64> = (1..=12)
        .map(|k| k * 99)
        .filter(|ms| !run.cycle(*ms).is_empty())
        .collect();
    assert_eq!(got, vec![594, 1188]);
}

#[test]
fn velocity_is_refreshed_every_500_ms_and_replaces_pulse() {
    let mut run = Run::new();
    run.cycle(0);
    run.r.set_vel(300.0);
    run.r.set_rot_vel(0.0);
    assert_eq!(run.cycle(100), vec![Command::Vel(300), Command::RVel(0)]);
    for ms in [200, 300, 400, 500] {
        assert!(run.cycle(ms).is_empty(), "{ms}");
    }
    assert_eq!(run.cycle(600), vec![Command::Vel(300), Command::RVel(0)]);
    // Only the rotation changes: it goes now, the translation keeps its own timer
    // (amrisim_b3 at 14.955 s).
    run.r.set_rot_vel(-10.0);
    assert_eq!(run.cycle(800), vec![Command::RVel(-10)]);
    assert_eq!(run.cycle(1100), vec![Command::Vel(300)]);
    assert_eq!(run.cycle(1300), vec![Command::RVel(-10)]);
}

#[test]
fn stop_is_immediate_and_cycle_resends_only_what_differs() {
    // amrisim_b3 at 29.84 s: stop() sends VEL 0 RVEL 0 at once; the next cycle sends only
    // VEL 0 (the reflector last sent VEL 150 but already RVEL 0).
    let mut run = Run::new();
    run.cycle(0);
    run.r.set_vel(150.0);
    run.r.set_rot_vel(0.0);
    run.cycle(100);
    assert_eq!(run.r.stop(), [Command::Vel(0), Command::RVel(0)]);
    assert_eq!(run.cycle(200), vec![Command::Vel(0)]);
    assert_eq!(run.cycle(600), vec![Command::RVel(0)]);
    assert_eq!(run.cycle(700), vec![Command::Vel(0)]);
}

#[test]
fn only_vel_set_means_no_rvel() {
    // amrisim_b3: setVel(250) alone sends VEL 250 only.
    let mut run = Run::new();
    run.cycle(0);
    run.r.set_vel(250.0);
    assert_eq!(run.cycle(100), vec![Command::Vel(250)]);
    assert_eq!(run.cycle(600), vec![Command::Vel(250)]);
}

#[test]
fn limits_resent_only_on_change_and_decel_is_negative() {
    let mut run = Run::new();
    run.cycle(0);
    run.r.set_limit(Limit::TransDecel, 500.0);
    run.r.set_limit(Limit::RotVelMax, 150.4);
    assert_eq!(run.cycle(100), vec![Command::SetA(-500)]);
    run.r.set_limit(Limit::TransVelMax, 1e6);
    assert_eq!(run.r.limit(Limit::TransVelMax), 9999.0);
    assert_eq!(run.cycle(200), vec![Command::SetV(9999)]);
}

#[test]
fn velocity_is_clamped_to_current_maximum() {
    let mut run = Run::new();
    run.cycle(0);
    run.r.set_vel(5000.0);
    run.r.set_rot_vel(-400.0);
    assert_eq!(
        run.cycle(100),
        vec![Command::Vel(3000), Command::RVel(-150)]
    );
}

#[test]
fn heading_goes_out_in_the_raw_frame() {
    let mut run = Run::new();
    run.cycle(0);
    run.r.set_heading(90.0);
    let mut out = VecDeque::new();
    // Global heading is 30° ahead of the raw odometric heading.
    run.r
        .on_cycle(run.t0 + Duration::from_millis(100), 30.0, &mut out);
    assert_eq!(Vec::from(out), vec![Command::Head(60)]);
    run.r.set_heading(-170.0);
    let mut out = VecDeque::new();
    run.r
        .on_cycle(run.t0 + Duration::from_millis(200), 30.0, &mut out);
    assert_eq!(Vec::from(out), vec![Command::Head(160)]);
}

#[test]
fn move_is_sent_once_then_pulse_keeps_alive() {
    let mut run = Run::new();
    run.cycle(0);
    run.r.move_by(1000.0);
    assert_eq!(run.cycle(100), vec![Command::Move(1000)]);
    assert!(run.cycle(500).is_empty());
    assert_eq!(run.cycle(600), vec![Command::Pulse]);
    assert_eq!(run.cycle(1100), vec![Command::Pulse]);
}

#[test]
fn vel2_replaces_rotation() {
    let mut run = Run::new();
    run.cycle(0);
    run.r.set_rot_vel(10.0);
    run.r.set_vel2(-100.0, 100.0);
    assert_eq!(run.cycle(100), vec![Command::Vel2 { left: -5, right: 5 }]);
    assert_eq!(run.r.rotation(), Rotation::None);
}

#[test]
fn nothing_settable_sends_no_limits() {
    let mut l = mobilesim_limits();
    l.settable_vel = false;
    l.settable_acc = false;
    let mut r = Reflector::new(ReflectorConfig::default(), Conversions::default(), l);
    let mut out = VecDeque::new();
    r.on_cycle(Instant::now(), 0.0, &mut out);
    assert_eq!(Vec::from(out), vec![Command::Pulse]);
}
