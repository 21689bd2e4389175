//! Maps from the real MobileSim 0.9.8: four sessions of p3d's wall following against it,
//! recorded byte for byte with MobileSim's true pose in SIMSTAT (`tests/fixtures/mobilesim/`,
//! its README says how they were made). Nothing in the server bytes was made by p3d, so these
//! are the check of the ray sensor model on a simulator whose sonar we did not write.
//!
//! Every method except the thesis's is scored against each world, from odometry as recorded
//! (precision >= 0.90, recall >= 0.80) and from SIMSTAT's true pose (>= 0.95 / 0.85), which
//! separates sensor-model error from MobileSim's odometry error. The thesis method must still
//! draw a map. `cargo test --test mapping_mobilesim -- --nocapture` prints the table.

use nalgebra::Point2;
use p3d::map_pipeline::builder::PoseSource;
use p3d::map_pipeline::scoring::score_against_world;
use p3d::map_pipeline::{MapBuildConfig, MapBuilder};
use p3d::mapping::{Method, SonarModelKind};
use p3d_protocol::capture::{Capture, Record};
use p3d_sim::world::{MapFile, World};

const WORLDS: [&str; 4] = ["world1", "world3", "mapping-room", "box10m"];

fn fixture(name: &str) -> String {
    let path = format!(
        "{}/tests/fixtures/mobilesim/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn build(cap: &Capture, method: Method, pose: PoseSource) -> MapBuilder {
    let mut b = MapBuilder::new(MapBuildConfig {
        method,
        pose,
        ..MapBuildConfig::default()
    })
    .unwrap();
    for r in &cap.records {
        if let Record::Data(d) = r {
            b.on_record(d);
        }
    }
    b.finish().unwrap_or_else(|e| panic!("{method}: {e}"));
    b
}

#[test]
fn every_method_maps_mobilesim_with_the_ray_model() {
    let mut failures = Vec::new();
    for w in WORLDS {
        let cap = Capture::parse_jsonl(&fixture(&format!("mobilesim098_p3d_wallfollow_{w}.jsonl")));
        assert!(cap.bad_lines.is_empty(), "{w}: {:?}", cap.bad_lines);
        let world = World::from_map(&MapFile::parse(&fixture(&format!("{w}.map"))).unwrap());
        let start = world.start_pose();
        for pose in [PoseSource::Odometry, PoseSource::True] {
            let mut cells = Vec::new();
            for method in Method::ALL {
                let b = build(&cap, method, pose);
                // MobileSim names itself and sends no p3d sonar announcement: rays.
                assert_eq!(b.stats().sonar_model, Some(SonarModelKind::Ray), "{w}");
                let path: Vec<Point2<f64>> = b
                    .path()
                    .iter()
                    .map(|p| Point2::new(p.x_mm, p.y_mm))
                    .collect();
                let s = score_against_world(b.map(), &world, &start, &path);
                cells.push(format!("{method} {:.3}/{:.3}", s.precision, s.recall));
                let (pmin, rmin) = match (method, pose) {
                    // The thesis's two-sonar fusion only marks what sonar 7 and 8 both see.
                    (Method::Thesis, _) => (0.9, 0.25),
                    (_, PoseSource::Odometry) => (0.90, 0.80),
                    (_, PoseSource::True) => (0.95, 0.85),
                };
                if s.precision < pmin || s.recall < rmin {
                    failures.push(format!(
                        "{w} {method} {pose:?}: {:.3}/{:.3} (want {pmin}/{rmin})",
                        s.precision, s.recall
                    ));
                }
            }
            eprintln!("{w:13} {pose:?}: {}", cells.join(", "));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn simstat_heading_is_normalised_and_the_true_path_starts_at_the_origin() {
    let cap = Capture::parse_jsonl(&fixture("mobilesim098_p3d_wallfollow_world1.jsonl"));
    let b = build(&cap, Method::LogOdds, PoseSource::True);
    let path = b.path();
    assert!(path.len() > 1000, "{}", path.len());
    let first = path.first().unwrap();
    assert!(first.x_mm.abs() < 1e-9 && first.y_mm.abs() < 1e-9 && first.th_deg.abs() < 1e-9);
    // MobileSim sent headings of 5,040 + th; every heading here is within one turn.
    assert!(path.iter().all(|p| p.th_deg > -180.0 && p.th_deg <= 180.0));
    // The robot went round the room (it turned through every quadrant).
    let quadrants: std::collections::BTreeSet<i32> = path
        .iter()
        .map(|p| (p.th_deg.rem_euclid(360.0) / 90.0) as i32)
        .collect();
    assert_eq!(quadrants.len(), 4, "{quadrants:?}");
    // The odometric and the true path agree to within MobileSim's odometry error.
    let odo = build(&cap, Method::LogOdds, PoseSource::Odometry);
    // (The SIPs before the first SIMSTAT have no true pose: pair the paths by time.)
    let skipped = odo.path().len() - path.len();
    let worst = odo
        .path()
        .iter()
        .skip(skipped)
        .zip(path.iter())
        .map(|(a, b)| {
            assert_eq!(a.t, b.t);
            (a.x_mm - b.x_mm).hypot(a.y_mm - b.y_mm)
        })
        .fold(0.0f64, f64::max);
    eprintln!("largest odometric - true distance over 120 s: {worst:.0} mm");
    assert!(worst < 500.0, "{worst}");
}
