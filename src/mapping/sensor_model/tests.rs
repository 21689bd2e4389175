use super::*;
use nalgebra::Vector2;

fn obs(range: f64) -> SonarObservation {
    SonarObservation::new(
        Isometry2::new(Vector2::new(100.0, -50.0), 0.3),
        range,
        5000.0,
    )
}

/// World point at distance `d` and signed off-axis angle `a` (degrees) from `o`'s axis.
fn at(o: &SonarObservation, d: f64, a_deg: f64) -> Point2<f64> {
    let a = a_deg.to_radians();
    o.sensor_pose_world * Point2::new(d * a.cos(), d * a.sin())
}

#[test]
fn murphy_standard_region_boundaries() {
    let m = MurphyModel::standard();
    let o = obs(1000.0);
    assert_eq!(m.region(&o, 949.0, 0.0), Region::II);
    assert_eq!(m.region(&o, 950.0, 0.0), Region::I);
    assert_eq!(m.region(&o, 1050.0, 0.0), Region::I);
    assert_eq!(m.region(&o, 1050.1, 0.0), Region::III);
    assert_eq!(m.region(&o, 500.0, 15f64.to_radians()), Region::II);
    assert_eq!(m.region(&o, 500.0, 15.01f64.to_radians()), Region::III);
    assert!(matches!(
        m.evidence(&o, at(&o, 1000.0, 0.0)),
        Evidence::Occupied(_)
    ));
    assert!(matches!(
        m.evidence(&o, at(&o, 300.0, 10.0)),
        Evidence::Empty(_)
    ));
    assert_eq!(m.evidence(&o, at(&o, 1300.0, 0.0)), Evidence::Nothing);
    assert_eq!(m.evidence(&o, at(&o, 500.0, 16.0)), Evidence::Nothing);
}

#[test]
fn murphy_formulas_match_the_thesis() {
    let m = MurphyModel::standard();
    let o = obs(1000.0);
    // Eq. 3.1: ((5000-1000)/5000 + (15-5)/15)/2 * 0.98.
    let Evidence::Occupied(p) = m.evidence(&o, at(&o, 1000.0, 5.0)) else {
        panic!()
    };
    assert!((p - (0.8 + 10.0 / 15.0) / 2.0 * 0.98).abs() < 1e-9);
    // Eq. 3.4: ((5000-400)/5000 + (15-0)/15)/2.
    let Evidence::Empty(q) = m.evidence(&o, at(&o, 400.0, 0.0)) else {
        panic!()
    };
    assert!((q - (0.92 + 1.0) / 2.0).abs() < 1e-9);
}

#[test]
fn murphy_is_symmetric_and_monotone() {
    let m = MurphyModel::standard();
    let o = obs(2000.0);
    let value = |e| match e {
        Evidence::Occupied(p) => (1, p),
        Evidence::Empty(p) => (2, p),
        Evidence::Nothing => (3, 0.0),
    };
    for a in [0.0, 3.0, 7.5, 14.0] {
        for d in [1990.0, 700.0] {
            let (k1, p1) = value(m.evidence(&o, at(&o, d, a)));
            let (k2, p2) = value(m.evidence(&o, at(&o, d, -a)));
            assert!(k1 == k2 && (p1 - p2).abs() < 1e-9, "d {d} a {a}");
        }
    }
    let mut last = f64::INFINITY;
    for a in 0..=15 {
        let s = m.strength(1000.0, f64::from(a).to_radians());
        assert!(s < last);
        last = s;
    }
    let mut last = f64::INFINITY;
    for d in (0..=5000).step_by(250) {
        let s = m.strength(f64::from(d), 0.0);
        assert!(s < last);
        last = s;
    }
    assert_eq!(m.strength(6000.0, 1.0), 0.0);
}

#[test]
fn thesis_regions_gate_the_reading() {
    let m = MurphyModel::thesis_regions();
    for r in [150.0, 200.0, 1500.0, 3000.0, 5000.0] {
        let o = obs(r);
        assert_eq!(m.evidence(&o, at(&o, r, 0.0)), Evidence::Nothing, "r = {r}");
        assert_eq!(
            m.evidence(&o, at(&o, 100.0, 0.0)),
            Evidence::Nothing,
            "r = {r}"
        );
    }
    let o = obs(800.0);
    assert!(matches!(
        m.evidence(&o, at(&o, 800.0, 0.0)),
        Evidence::Occupied(_)
    ));
    assert!(matches!(
        m.evidence(&o, at(&o, 100.0, 0.0)),
        Evidence::Empty(_)
    ));
}

#[test]
fn no_echo_readings_only_free() {
    let m = MurphyModel::standard();
    let o = obs(5000.0);
    assert!(matches!(
        m.evidence(&o, at(&o, 1999.0, 0.0)),
        Evidence::Empty(_)
    ));
    assert_eq!(m.evidence(&o, at(&o, 2001.0, 0.0)), Evidence::Nothing);
    let l = LogOddsModel::default();
    assert_eq!(l.inverse(&o, at(&o, 1500.0, 5.0)), l.l_free);
    assert_eq!(l.inverse(&o, at(&o, 2500.0, 0.0)), l.l0);
    let ignore = LogOddsModel {
        no_echo: NoEcho::Ignore,
        ..l
    };
    assert_eq!(ignore.inverse(&o, at(&o, 500.0, 0.0)), l.l0);
}

#[test]
fn log_odds_model_regions() {
    // A 100 mm band, so the edges are far from cell-size rounding.
    let l = LogOddsModel {
        obstacle_thickness_mm: 100.0,
        occupied_falloff: 0.0,
        ..LogOddsModel::default()
    };
    let o = obs(1000.0);
    assert_eq!(l.inverse(&o, at(&o, 949.0, 0.0)), l.l_free);
    assert_eq!(l.inverse(&o, at(&o, 951.0, 14.0)), l.l_occ);
    assert_eq!(l.inverse(&o, at(&o, 1049.0, -14.0)), l.l_occ);
    assert_eq!(l.inverse(&o, at(&o, 1051.0, 0.0)), l.l0);
    let thin = LogOddsModel::default();
    assert_eq!(thin.obstacle_thickness_mm, 50.0);
    assert_eq!(thin.inverse(&o, at(&o, 974.0, 0.0)), thin.l_free);
    assert_eq!(thin.inverse(&o, at(&o, 1024.0, 0.0)), thin.l_occ);
    assert_eq!(thin.inverse(&o, at(&o, 1026.0, 0.0)), thin.l0);
    // The default band falls off across the beam: 1 - 0.75 (tan a / tan 15°)^2.
    let w = |a: f64| 1.0 - 0.75 * (a.to_radians().tan() / 15f64.to_radians().tan()).powi(2);
    for a in [3.0, 10.0, 14.9] {
        let v = thin.inverse(&o, at(&o, 1000.0, a));
        assert!(
            (f64::from(v) - f64::from(thin.l_occ) * w(a)).abs() < 1e-6,
            "{a}: {v}"
        );
    }
    assert!(thin.occupied_weight(14.9f64.to_radians()) > 0.2);
    // A ray's band is flat, and only on the axis.
    let ray = LogOddsModel::ray();
    let ro = o.with_kind(SonarModelKind::Ray);
    assert_eq!(ray.inverse(&ro, at(&ro, 1000.0, 0.0)), ray.l_occ);
    assert_eq!(ray.inverse(&ro, at(&ro, 1000.0, 1.0)), ray.l_occ);
    assert_eq!(ray.inverse(&ro, at(&ro, 1000.0, 2.0)), ray.l0);
    assert_eq!(l.inverse(&o, at(&o, 500.0, 15.5)), l.l0);
    assert_eq!(l.inverse(&o, at(&o, 500.0, -15.5)), l.l0);
}

#[test]
fn log_odds_probability_round_trip() {
    for p in [0.02f32, 0.2, 0.5, 0.7, 0.98] {
        assert!((probability(log_odds(p)) - p).abs() < 1e-6);
    }
    assert_eq!(log_odds(0.5), 0.0);
    assert!(LogOddsModel::default().l_occ > 0.0 && LogOddsModel::default().l_free < 0.0);
}

#[test]
fn invalid_observations_say_nothing() {
    let mut o = obs(1000.0);
    o.range_mm = f64::NAN;
    assert!(!o.is_valid());
    let m = MurphyModel::standard();
    assert_eq!(
        m.evidence(&o, at(&obs(1000.0), 500.0, 0.0)),
        Evidence::Nothing
    );
    o.range_mm = -1.0;
    assert!(!o.is_valid());
}
