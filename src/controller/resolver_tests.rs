//! The resolver against protocol.md §6.2, case by case.

use super::*;
use ChannelKind::*;

fn d(chans: &[(ChannelKind, f64, f64)]) -> Desired {
    let mut d = Desired::new();
    for (k, v, s) in chans {
        d.set(*k, *v, *s);
    }
    d
}

/// Resolves fixed desires (one per behaviour) at the given priorities.
fn run(list: &[(i32, Desired)]) -> Resolution {
    let prio: Vec<i32> = list.iter().map(|(p, _)| *p).collect();
    resolve(&prio, 0.0, |i, _| list[i].1)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn full_strength_masks_lower_priorities() {
    let r = run(&[
        (10, d(&[(Vel, 300.0, 1.0), (DeltaHeading, 5.0, 1.0)])),
        (50, d(&[(Vel, 100.0, 1.0)])),
    ]);
    assert_eq!(r.total.value(Vel), Some(100.0));
    // The lower one still gets its heading through: nobody above asked for one.
    assert_eq!(r.total.value(DeltaHeading), Some(5.0));
    assert_eq!(r.contributions[0][Vel as usize], 0.0);
    assert_eq!(r.contributions[1][Vel as usize], 1.0);
    assert_eq!(r.contributions[0][DeltaHeading as usize], 1.0);
}

#[test]
fn partial_strength_leaves_room_for_lower_priorities() {
    let r = run(&[(90, d(&[(Vel, 100.0, 0.5)])), (80, d(&[(Vel, 300.0, 1.0)]))]);
    let c = r.total.get(Vel);
    // The lower one contributes only the unused 0.5: (0.5·100 + 0.5·300) / 1.
    assert!(close(c.value, 200.0) && close(c.strength, 1.0), "{c:?}");
    assert!(close(r.contributions[1][Vel as usize], 0.5));
    // Below full strength, a priority with weak wishes leaves the value partly set.
    let r = run(&[(90, d(&[(Vel, 100.0, 0.2)])), (80, d(&[(Vel, 300.0, 0.3)]))]);
    let c = r.total.get(Vel);
    assert!(
        close(c.strength, 0.5) && close(c.value, (20.0 + 90.0) / 0.5),
        "{c:?}"
    );
}

#[test]
fn equal_priorities_average_by_strength_then_merge() {
    let r = run(&[
        (50, d(&[(Vel, 100.0, 0.5)])),
        (50, d(&[(Vel, 300.0, 0.25)])),
        (10, d(&[(Vel, 0.0, 1.0)])),
    ]);
    // Group: (50 + 75) / 0.75 = 166.67 at 0.75; then 0.25 of the stop below.
    let c = r.total.get(Vel);
    assert!(close(c.strength, 1.0), "{c:?}");
    assert!(close(c.value, 0.75 * (125.0 / 0.75)), "{c:?}");
    assert!(close(r.contributions[0][Vel as usize], 0.5));
    assert!(close(r.contributions[1][Vel as usize], 0.25));
    assert!(close(r.contributions[2][Vel as usize], 0.25));
}

#[test]
fn equal_priority_strengths_add_and_clip() {
    let r = run(&[
        (50, d(&[(DeltaHeading, 10.0, 0.7)])),
        (50, d(&[(DeltaHeading, -10.0, 0.6)])),
        (40, d(&[(DeltaHeading, 90.0, 1.0)])),
    ]);
    let c = r.total.get(DeltaHeading);
    assert_eq!(c.strength, 1.0, "0.7 + 0.6 clips at 1");
    assert!(close(c.value, (7.0 - 6.0) / 1.3), "{c:?}");
    assert_eq!(r.contributions[2][DeltaHeading as usize], 0.0, "masked");
}

#[test]
fn maxima_use_the_slowest_and_decelerations_the_largest() {
    let r = run(&[
        (
            50,
            d(&[
                (MaxVel, 300.0, 0.5),
                (TransDecel, 200.0, 0.5),
                (MaxNegVel, -300.0, 0.5),
                (MaxRotVel, 40.0, 0.5),
            ]),
        ),
        (
            50,
            d(&[
                (MaxVel, 200.0, 0.25),
                (TransDecel, 400.0, 0.25),
                (MaxNegVel, -100.0, 0.25),
                (MaxRotVel, 90.0, 0.25),
            ]),
        ),
    ]);
    assert_eq!(r.total.get(MaxVel), Channel::new(200.0, 0.75));
    assert_eq!(r.total.get(TransDecel), Channel::new(400.0, 0.75));
    assert_eq!(r.total.get(MaxNegVel), Channel::new(-100.0, 0.75));
    assert_eq!(r.total.get(MaxRotVel), Channel::new(40.0, 0.75));
    // The member whose value was taken wins the channel.
    assert!(close(r.contributions[1][MaxVel as usize], 0.75));
    assert_eq!(r.contributions[0][MaxVel as usize], 0.0);
    assert!(close(r.contributions[0][MaxRotVel as usize], 0.75));
}

#[test]
fn rot_vel_and_delta_heading_exclude_each_other() {
    // A rotVel above: lower deltaHeadings are ignored, lower rotVels still fill it up.
    let r = run(&[
        (90, d(&[(RotVel, 10.0, 0.5)])),
        (80, d(&[(DeltaHeading, 20.0, 1.0), (RotVel, 30.0, 1.0)])),
    ]);
    assert!(!r.total.get(DeltaHeading).is_set());
    assert!(close(r.total.value(RotVel).unwrap(), 20.0));
    assert_eq!(r.contributions[1][DeltaHeading as usize], 0.0);
    // The other way round.
    let r = run(&[
        (90, d(&[(DeltaHeading, -4.0, 0.5)])),
        (80, d(&[(RotVel, 30.0, 1.0), (DeltaHeading, 4.0, 1.0)])),
    ]);
    assert!(!r.total.get(RotVel).is_set());
    assert!(close(r.total.value(DeltaHeading).unwrap(), 0.0));
    // Neither above: both accumulate (the command conversion then prefers the heading).
    let r = run(&[(80, d(&[(RotVel, 30.0, 1.0), (DeltaHeading, 4.0, 1.0)]))]);
    assert!(r.total.get(RotVel).is_set() && r.total.get(DeltaHeading).is_set());
}

#[test]
fn each_fire_sees_what_higher_priorities_accumulated() {
    let list = [
        (10, d(&[(Vel, 1.0, 1.0)])),
        (90, d(&[(Vel, 100.0, 0.5)])),
        (50, d(&[(Vel, 200.0, 0.25)])),
        (50, d(&[(RotVel, 5.0, 1.0)])),
    ];
    let prio: Vec<i32> = list.iter().map(|(p, _)| *p).collect();
    let mut seen = Vec::new();
    let r = resolve(&prio, 0.0, |i, current| {
        seen.push((i, current.get(Vel), current.get(RotVel)));
        list[i].1
    });
    let order: Vec<usize> = seen.iter().map(|s| s.0).collect();
    assert_eq!(
        order,
        vec![1, 2, 3, 0],
        "highest first, equal ones in input order"
    );
    assert!(!seen[0].1.is_set());
    // Both members of priority 50 see only priority 90's total.
    assert_eq!(seen[1].1, Channel::new(100.0, 0.5));
    assert_eq!(seen[2].1, Channel::new(100.0, 0.5));
    assert!(!seen[2].2.is_set());
    // The last one sees everything above it.
    assert!(close(seen[3].1.strength, 0.75));
    assert_eq!(seen[3].2, Channel::new(5.0, 1.0));
    assert!(close(r.total.get(Vel).strength, 1.0));
}

#[test]
fn absolute_headings_are_made_relative_before_merging() {
    let mut h = Desired::new();
    h.set_heading(100.0, 1.0);
    let r = resolve(&[5], 90.0, |_, _| h);
    assert!(close(r.total.value(DeltaHeading).unwrap(), 10.0));
    assert!(close(r.asked[0].value(DeltaHeading).unwrap(), 10.0));
}

#[test]
fn nothing_asked_resolves_to_nothing() {
    let r = run(&[(5, Desired::new()), (7, Desired::new())]);
    assert!(r.total.is_empty());
    assert!(r.contributions.iter().flatten().all(|c| *c == 0.0));
    let r = resolve(&[], 0.0, |_, _| Desired::new());
    assert!(r.total.is_empty());
}
