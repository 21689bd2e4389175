//! The one-line live status of `connect` and `teleop`.

use crate::client::RobotState;

/// One character per transducer: fuller = closer (█ at 250 mm or less, space at 5 m).
pub(super) fn sonar_bar(st: &RobotState) -> String {
    const LEVELS: [char; 9] = [' ', '▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    st.sonar
        .iter()
        .map(|s| match s.range_mm {
            None => '·',
            Some(r) => {
                let closeness = ((5000.0 - r.clamp(250.0, 5000.0)) / 4750.0 * 8.0).round();
                LEVELS.get(closeness as usize).copied().unwrap_or('?')
            }
        })
        .collect()
}

fn segments(mask: u8, n: u8) -> String {
    if n == 0 {
        return "none".into();
    }
    (0..n)
        .map(|i| if mask & (1 << i) != 0 { 'X' } else { '-' })
        .collect()
}

/// Columns a redrawn line may use on the controlling terminal: one less than its width, so
/// the cursor never reaches the last column (some terminals wrap there); 80 if unknown.
pub(super) fn terminal_width() -> usize {
    crossterm::terminal::size()
        .map(|(cols, _)| usize::from(cols).saturating_sub(1))
        .unwrap_or(79)
}

/// The live status line, fitted to `width` characters when given (a terminal's width:
/// a line that wraps scrolls on every refresh instead of being redrawn in place). Fields go
/// least important first: link counters, sonar bar, motor flags, battery, bumpers, stall,
/// velocities; the pose and the alarms (LINK DOWN, ESTOP) stay, cut to fit as a last resort.
pub(super) fn status_line(st: &RobotState, width: Option<usize>) -> String {
    // (importance: lower stays longer, text), in display order.
    let mut fields: Vec<(u8, String)> = Vec::with_capacity(10);
    if st.link.stale {
        fields.push((0, "LINK DOWN".into()));
    }
    if st.estop_pressed {
        fields.push((0, "ESTOP".into()));
    }
    fields.push((
        1,
        format!(
            "x {:.0} y {:.0} th {:.1}°",
            st.pose.x_mm, st.pose.y_mm, st.pose.th_deg
        ),
    ));
    fields.push((
        2,
        format!("v {:.0} mm/s w {:.1}°/s", st.vel_mm_s, st.rot_vel_deg_s),
    ));
    if st.stall_left || st.stall_right {
        fields.push((
            3,
            format!(
                "stall {}{}",
                if st.stall_left { 'L' } else { '-' },
                if st.stall_right { 'R' } else { '-' }
            ),
        ));
    }
    fields.push((
        4,
        format!(
            "bump F {} R {}",
            segments(st.bumpers.front, st.bumpers.front_segments),
            segments(st.bumpers.rear, st.bumpers.rear_segments)
        ),
    ));
    let doubt = if st.implausible.battery { "?" } else { "" };
    fields.push((5, format!("{:.1} V{doubt}", st.battery_v)));
    fields.push((
        6,
        format!(
            "M{} S{}",
            u8::from(st.motors_enabled),
            u8::from(st.sonar_enabled)
        ),
    ));
    fields.push((7, format!("sonar [{}]", sonar_bar(st))));
    if !st.link.stale {
        fields.push((
            8,
            format!(
                "{:.1} Hz, {} bad ck, {} resync",
                st.link.sip_rate_hz, st.link.bad_checksums, st.link.resyncs
            ),
        ));
    }
    let join = |f: &[(u8, String)]| {
        f.iter()
            .map(|(_, t)| t.as_str())
            .collect::<Vec<_>>()
            .join(" | ")
    };
    let Some(width) = width else {
        return join(&fields);
    };
    loop {
        let line = join(&fields);
        if line.chars().count() <= width || fields.len() <= 1 {
            return line.chars().take(width).collect();
        }
        // Drop the least important field (the last of equals).
        let worst = fields
            .iter()
            .enumerate()
            .max_by_key(|(i, (p, _))| (*p, *i))
            .map_or(0, |(i, _)| i);
        if fields.get(worst).is_some_and(|(p, _)| *p <= 1) {
            return line.chars().take(width).collect();
        }
        fields.remove(worst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::client::config::SonarConfig;
    use crate::client::state::SonarState;

    fn states() -> Vec<RobotState> {
        let mut st = RobotState::new(&SonarConfig::default());
        st.link.stale = false;
        st.link.sip_rate_hz = 10.0;
        st.pose.x_mm = -1_234_567.0;
        st.pose.y_mm = 7_654_321.0;
        st.pose.th_deg = -179.9;
        st.vel_mm_s = -1200.0;
        st.rot_vel_deg_s = -300.0;
        st.battery_v = 6553.5;
        st.bumpers.front_segments = 7;
        st.bumpers.rear_segments = 7;
        st.bumpers.front = 0x55;
        st.stall_left = true;
        st.link.bad_checksums = 123_456;
        st.link.resyncs = 99_999;
        for n in 0..16 {
            st.sonar.push(SonarState {
                number: n,
                range_mm: Some(f64::from(n) * 300.0),
                ..SonarState::default()
            });
        }
        let mut down = st.clone();
        down.link.stale = true;
        let mut estop = st.clone();
        estop.estop_pressed = true;
        vec![st, down, estop]
    }

    #[test]
    fn fits_80_columns_keeping_the_pose_and_the_alarms() {
        for st in states() {
            let full = status_line(&st, None);
            assert!(full.chars().count() > 120, "{full}");
            let l = status_line(&st, Some(80));
            assert!(l.chars().count() <= 80, "{} chars: {l}", l.chars().count());
            assert!(l.contains("x -1234567 y 7654321"), "{l}");
            if st.link.stale {
                assert!(l.starts_with("LINK DOWN"), "{l}");
            }
            if st.estop_pressed {
                assert!(l.contains("ESTOP"), "{l}");
            }
            let wide = status_line(&st, Some(160));
            assert!(
                wide.chars().count() <= 160 && wide.contains("mm/s"),
                "{wide}"
            );
            for w in [0, 1, 10, 30] {
                assert!(status_line(&st, Some(w)).chars().count() <= w);
            }
        }
    }
}
