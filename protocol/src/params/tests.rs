use super::*;

#[test]
fn embedded_sets_parse_and_match_section_5() {
    for name in RobotParams::embedded_names() {
        let p = RobotParams::embedded(name).unwrap_or_else(|| panic!("{name} must parse"));
        assert_eq!(p.subclass, name);
        assert_eq!(p.class, "Pioneer");
        assert_eq!(p.sonar.len(), 16, "{name}");
    }
    let dx = RobotParams::p3dx();
    assert_eq!(dx.dist_conv_factor, 0.485);
    assert_eq!(dx.angle_conv_factor, 0.00153);
    assert_eq!(dx.vel2_divisor, 20.0);
    assert_eq!(dx.robot_radius, 250.0);
    assert!(!dx.front_bumpers && !dx.rear_bumpers);
    assert_eq!(
        dx.sonar_unit(7),
        Some(&SonarUnit {
            number: 7,
            x_mm: 69.0,
            y_mm: -136.0,
            heading_deg: -90.0
        })
    );
    // The embedded file and the built-in fallback agree on every scalar.
    let mut builtin = RobotParams::builtin_p3dx();
    builtin.sonar = dx.sonar.clone();
    builtin.extra = dx.extra.clone();
    assert_eq!(dx, builtin);
    assert_eq!(
        RobotParams::embedded("p3dx-sh").unwrap().dist_conv_factor,
        1.0
    );
    assert_eq!(
        RobotParams::embedded("p3at").unwrap().dist_conv_factor,
        0.465
    );
}

#[test]
fn lookup_is_case_insensitive_and_unknown_falls_back() {
    assert_eq!(RobotParams::for_subclass("P3DX-SH").subclass, "p3dx-sh");
    let fallback = RobotParams::for_subclass("amigo-sh");
    assert_eq!(fallback.subclass, "p3dx");
}

#[test]
fn overlay_replaces_only_what_it_names() {
    let base = RobotParams::p3dx();
    let over = base
        .overlay("Section Accessories\nrearbumpers true\nNumRearBumpers 5\nMyCustomKey 12 x\n")
        .unwrap();
    assert!(over.rear_bumpers);
    assert_eq!(over.sonar, base.sonar);
    assert_eq!(
        over.extra.get("mycustomkey").map(String::as_str),
        Some("12 x")
    );
}

#[test]
fn malformed_files_name_the_line() {
    let err = RobotParams::parse("Class Pioneer\nRobotRadius big\n").unwrap_err();
    assert_eq!(
        err.to_string(),
        "line 2: RobotRadius expects a length in mm, got \"big\""
    );
    let err = RobotParams::parse("\n\nSonarUnit 3 10\n").unwrap_err();
    assert!(matches!(err, ParamsError::BadSonarUnit { line: 3, .. }));
    let err = RobotParams::parse("Holonomic maybe").unwrap_err();
    assert!(matches!(err, ParamsError::BadValue { line: 1, .. }));
    let err = RobotParams::parse("NumFrontBumpers 900").unwrap_err();
    assert!(matches!(err, ParamsError::BadValue { line: 1, .. }));
    assert!(RobotParams::parse("=oops").is_err());
}

proptest::proptest! {
    #[test]
    fn arbitrary_text_never_panics(s in "\\PC{0,400}") {
        let _ = RobotParams::parse(&s);
    }
}
