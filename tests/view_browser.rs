//! The live view in a real browser: headless Chromium, driven by Playwright
//! (tests/browser/view_test.mjs), opens the page of a recorded session and of a running
//! simulator, and the test checks from the page's own state that the walls, the robot and
//! the map are drawn, and that holding the up arrow drives the simulated robot.
//!
//! `.ci/run` installs Chromium (Debian's `chromium`) and `playwright-core`
//! (`npm ci` in tests/browser). Without them this test says it skipped and why, and passes.
//! `P3D_SCREENSHOT=docs/view.png cargo test --test view_browser` writes the README's
//! screenshot.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use p3d::map_pipeline::MapBuildConfig;
use p3d::view::feed::{walls, Frame};
use p3d::view::recording::Timeline;
use p3d::view::{server, sim_feed, ViewHub};
use p3d_protocol::capture::{Capture, Record};
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};

fn missing() -> Option<String> {
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    if !Path::new(&chromium).exists() {
        return Some(format!("no Chromium at {chromium} (apt install chromium)"));
    }
    if Command::new("node").arg("--version").output().is_err() {
        return Some("no node on PATH".into());
    }
    let pw = browser_dir().join("node_modules/playwright-core");
    if !pw.exists() {
        return Some(format!("no {} (cd tests/browser && npm ci)", pw.display()));
    }
    None
}

fn browser_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_draws_and_drives_in_chromium() {
    if let Some(why) = missing() {
        eprintln!("view_browser: skipped: {why}");
        return;
    }
    // A recorded session (the real MobileSim's, world1) with its world.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/mobilesim/mobilesim098_p3d_wallfollow_world1.jsonl"
    ))
    .unwrap();
    let world_text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/mobilesim/world1.map"
    ))
    .unwrap();
    let rec_world = World::from_map(&MapFile::parse(&world_text).unwrap());
    let records: Vec<_> = Capture::parse_jsonl(&text)
        .records
        .into_iter()
        .filter_map(|r| match r {
            Record::Data(d) => Some(d),
            _ => None,
        })
        .collect();
    let timeline = Timeline::new(
        records,
        MapBuildConfig::default(),
        Frame::at(rec_world.start_pose()),
    );
    let span = timeline.span().unwrap();
    let (rec_hub, _rec_controls) = ViewHub::new(None);
    rec_hub.scene("recording", &walls(&rec_world), Some(span));
    timeline.show(&rec_hub, span.1);
    let rec_listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let rec_url = server::url(rec_listener.local_addr().unwrap(), None);
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(server::run(rec_listener, rec_hub, async move {
        let _ = stop_rx.await;
    }));

    // A running simulator with one robot.
    let world = World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap());
    let sim = Simulator::start(SimConfig::default(), world);
    let idx = sim.add_robot(SessionKind::MobileSim);
    let (hub, controls) = ViewHub::new(None);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let sim_url = server::url(listener.local_addr().unwrap(), None);
    let cancel = sim.cancelled();
    tokio::spawn(server::run(listener, hub.clone(), async move {
        cancel.cancelled().await
    }));
    tokio::spawn(sim_feed::run(
        sim.clone(),
        hub,
        controls,
        "sim".into(),
        Duration::from_millis(100),
    ));
    let x0 = sim.with_core(|c| c.robot(idx).map(|r| r.true_pose.translation.x));

    let shot = std::env::var("P3D_SCREENSHOT")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            std::env::temp_dir().join(format!("p3d-view-{}.png", std::process::id()))
        });
    let out = tokio::task::spawn_blocking(move || {
        Command::new("node")
            .arg(browser_dir().join("view_test.mjs"))
            .arg(&rec_url)
            .arg(&sim_url)
            .arg(&shot)
            .current_dir(browser_dir())
            .output()
    })
    .await
    .unwrap()
    .expect("node runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("{e}: {stdout} {}", String::from_utf8_lossy(&out.stderr)));
    assert!(v.get("error").is_none(), "{v}");
    let r = &v["recording"];
    assert_eq!(r["walls"], 4, "{v}");
    assert_eq!(r["robots"], 1, "{v}");
    assert!(r["map_cells"].as_u64().unwrap() > 100, "{v}");
    assert!(r["trail"].as_u64().unwrap() > 100, "{v}");
    // The up arrow drove the simulated robot forward, seen by the page and the simulator.
    let (before, after) = (&v["sim"]["before"], &v["sim"]["after"]);
    assert!(
        after[0].as_f64().unwrap() > before[0].as_f64().unwrap() + 50.0,
        "{v}"
    );
    let x1 = sim.with_core(|c| c.robot(idx).map(|r| r.true_pose.translation.x));
    assert!(x1.unwrap() > x0.unwrap() + 50.0, "{x0:?} -> {x1:?}");
    let _ = stop_tx.send(());
    sim.shutdown().await;
}
