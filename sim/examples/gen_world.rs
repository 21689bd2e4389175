//! Writes a generated office world as an ARIA `.map` file and says what is in it.
//!
//! ```text
//! cargo run -p p3d-sim --example gen_world -- SEED OUT.map
//! ```
//!
//! The same world is `random:SEED` wherever p3d takes a world name (`p3d sim --map random:7`,
//! `p3d demo --world random:7`); the file is for MobileSim and other ARIA tools.

use std::io::Write;
use std::process::ExitCode;

use p3d_sim::world::generate::office_with_summary;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(seed), Some(out), None) = (args.first(), args.get(1), args.get(2)) else {
        eprintln!("usage: gen_world SEED OUT.map");
        return ExitCode::from(2);
    };
    let Ok(seed) = seed.parse::<u64>() else {
        eprintln!(
            "SEED must be a whole number from 0 to {}, got {seed:?}",
            u64::MAX
        );
        return ExitCode::from(2);
    };
    let (map, summary) = office_with_summary(seed);
    if let Err(e) = std::fs::write(out, map.to_map_string()) {
        eprintln!("cannot write {out}: {e}");
        return ExitCode::FAILURE;
    }
    let list = |v: &[f64]| {
        v.iter()
            .map(|w| format!("{:.2}", w / 1000.0))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let doors: Vec<f64> = summary.doorways.iter().map(|d| d.width_mm).collect();
    let mut text = format!(
        "random:{seed}: {:.1} x {:.1} m building turned {:.0} deg, {} walls, {} rooms\n",
        summary.width_mm / 1000.0,
        summary.depth_mm / 1000.0,
        summary.turned_deg,
        map.lines.len(),
        summary.rooms
    );
    text += &format!(
        "  corridors (m wide): [{}]\n",
        list(&summary.corridor_widths_mm)
    );
    text += &format!("  doorways (m wide): [{}]\n", list(&doors));
    text += &format!(
        "  against walls: {} blocks, {} partitions\n",
        summary.wall_blocks, summary.partitions
    );
    for i in &summary.islands {
        text += &format!(
            "  island: {:?} {:.2} m wide at ({:.0}, {:.0})\n",
            i.kind,
            i.width_mm / 1000.0,
            i.centre.x,
            i.centre.y
        );
    }
    text += &format!("written to {out}\n");
    // A closed pipe (`| head`) is not worth a panic.
    let _ = std::io::stdout().write_all(text.as_bytes());
    ExitCode::SUCCESS
}
