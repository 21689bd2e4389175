//! A map built live (from the link's decoded stream) equals the map built afterwards from
//! the recording file; `p3d map` on that file writes the same map.

use std::time::Duration;

use p3d::client::{subscription, ClientConfig, Recorder, Robot, Taps};
use p3d::map_pipeline::feed::feed_until_closed;
use p3d::map_pipeline::{MapBuildConfig, MapBuilder};
use p3d::mapping::{Method, OccupancyMap};
use p3d::transport::FnConnector;
use p3d_protocol::capture::{Capture, Record};
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};

fn cells(b: &MapBuilder) -> Vec<(i32, i32, u32)> {
    b.map()
        .known_occupancy()
        .map(|(c, p)| (c.x, c.y, p.to_bits()))
        .collect()
}

#[tokio::test(start_paused = true)]
async fn live_map_equals_offline_map() {
    let dir = std::env::temp_dir().join(format!("p3d-live-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec_path = dir.join("session.jsonl");

    let world = World::from_map(&MapFile::parse(bundled("world1").unwrap()).unwrap());
    let sim = Simulator::start(SimConfig::default(), world);
    let idx = sim.add_robot(SessionKind::MobileSim);
    let s = sim.clone();
    let connector = FnConnector::new("in-process simulator", None, move || {
        let link = s.connect_in_process(Some(idx));
        async move { Ok(link) }
    });
    let (tx, rx) = subscription(p3d::client::stream::SUBSCRIPTION_QUEUE);
    let file = std::fs::File::create(&rec_path).unwrap();
    let recorder = Recorder::new(Box::new(file), tokio::time::Instant::now().into_std());
    let cfg = MapBuildConfig {
        method: Method::LogOdds,
        ..MapBuildConfig::default()
    };
    let live = tokio::spawn(feed_until_closed(rx, MapBuilder::new(cfg.clone()).unwrap()));
    let taps = Taps {
        recorder: Some(recorder),
        subscribers: vec![tx],
    };
    let robot = Robot::connect_with_taps(connector, ClientConfig::default(), taps)
        .await
        .unwrap();
    robot.enable_motors().await.unwrap();
    robot.set_vel(250.0).await.unwrap();
    robot.set_rot_vel(25.0).await.unwrap();
    tokio::time::sleep(Duration::from_secs(40)).await;
    robot.disconnect().await.unwrap();
    let live = live.await.unwrap();
    sim.shutdown().await;

    let text = std::fs::read_to_string(&rec_path).unwrap();
    let cap = Capture::parse_jsonl(&text);
    assert!(cap.bad_lines.is_empty());
    let mut offline = MapBuilder::new(cfg).unwrap();
    for r in &cap.records {
        if let Record::Data(d) = r {
            offline.on_record(d);
        }
    }
    assert!(live.stats().sips > 350, "{:?}", live.stats());
    assert!(live.stats().readings > 1000, "{:?}", live.stats());
    assert_eq!(live.stats(), offline.stats());
    assert_eq!(live.path(), offline.path());
    let (a, b) = (cells(&live), cells(&offline));
    assert!(a.len() > 500, "{} known cells", a.len());
    assert_eq!(a, b, "live and offline maps differ");

    // The CLI on the same recording writes that map.
    let out = dir.join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args([
            "map",
            rec_path.to_str().unwrap(),
            "--method",
            "log-odds",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let ros = p3d::mapping::output::read_ros_map(&out.join("map.yaml")).unwrap();
    let th = p3d::mapping::Thresholds::default();
    // The read-back map has its own cell origin (the image's lower-left corner): compare
    // through world coordinates.
    let (lg, rg) = (live.map().geometry(), ros.geometry());
    let mut same = 0;
    let mut total = 0;
    for (c, _) in live.map().known_occupancy() {
        total += 1;
        let rc = rg.world_to_cell(lg.cell_center(c));
        let ros_state = rc.map(|rc| ros.classify(rc, &th));
        if ros_state == Some(live.map().classify(c, &th)) {
            same += 1;
        }
    }
    assert_eq!(same, total, "the written map differs from the live one");
}
