use super::*;

#[test]
fn commands_are_shown_by_name_and_argument() {
    assert_eq!(text(&Command::Vel(-200)), "VEL -200");
    assert_eq!(text(&Command::Pulse), "PULSE");
    assert_eq!(text(&Command::Enable(true)), "ENABLE true");
    // Struct arguments are shown whole (the Debug-based text dropped them).
    let t = text(&Command::SetOTo {
        x: 1,
        y: -2,
        th: 90,
    });
    assert!(t.starts_with("SETO {") && t.contains("\"th\":90"), "{t}");
}

fn check(name: &str, text: &str) -> VerifyReport {
    let r = verify(&Capture::parse_jsonl(text), VerifyOptions::default());
    assert!(
        r.connections.iter().all(|c| c.handshake_identical),
        "{name}:\n{r}"
    );
    assert!(r.passed(), "{name}:\n{r}");
    for c in &r.connections {
        // Every recorded command is matched; the only extras are p3d's intended stop
        // before ENABLE 0 / CLOSE.
        assert_eq!(c.matched, c.recorded, "{name}:\n{r}");
        assert!(
            c.shifted * 8 <= c.recorded,
            "{name}: too many shifted:\n{r}"
        );
    }
    r
}

#[test]
fn the_report_names_the_tolerance_it_was_made_with() {
    let cap = Capture::parse_jsonl(include_str!(
        "../../tests/fixtures/amrisim_b_driveSonar.jsonl"
    ));
    let with = |ms| {
        verify(
            &cap,
            VerifyOptions {
                tolerance: Duration::from_millis(ms),
                ..VerifyOptions::default()
            },
        )
    };
    let (default, wide) = (with(110), with(250));
    let shifted = |r: &VerifyReport| r.connections.iter().map(|c| c.shifted).sum::<usize>();
    // The capture has commands one SIP off the recorded ones, so the line is written.
    assert!(shifted(&default) > 0, "{default}");
    assert!(wide.connections.iter().all(|c| c.tolerance_ms == 250.0));
    let text = wide.to_string();
    assert!(text.contains("within the 250 ms tolerance"), "{text}");
    assert!(!text.contains("110 ms"), "{text}");
    assert!(default.to_string().contains("within the 110 ms tolerance"));
}

#[test]
fn aria_handshakes_match_in_all_captures() {
    for (name, text) in [
        (
            "a",
            include_str!("../../tests/fixtures/amrisim_a_simpleConnect.jsonl"),
        ),
        (
            "b",
            include_str!("../../tests/fixtures/amrisim_b_driveSonar.jsonl"),
        ),
        (
            "b3",
            include_str!("../../tests/fixtures/amrisim_b3_simpleMotionCommands.jsonl"),
        ),
        (
            "c",
            include_str!("../../tests/fixtures/amrisim_c_configEncoder.jsonl"),
        ),
        (
            "d",
            include_str!(
                "../../tests/fixtures/amrisim_d_testMobileSim_simstat_setpose_config.jsonl"
            ),
        ),
        (
            "e",
            include_str!("../../tests/fixtures/nosrv_e_silentListener_simpleConnect.jsonl"),
        ),
    ] {
        let r = check(name, text);
        println!("{name}:\n{r}");
    }
}
