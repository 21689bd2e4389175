//! The live view's HTTP and WebSocket API on 127.0.0.1 port 0: the page, state messages,
//! map deltas that rebuild the mapper's grid, a drive command reaching the simulator, the
//! token rule, and hostile messages refused and counted without closing the viewer.

mod view_support;

use std::sync::atomic::Ordering;
use std::time::Duration;

use futures_util::SinkExt;
use p3d::map_pipeline::{MapBuildConfig, MapBuilder};
use p3d::view::{server, sim_feed, Control, ViewHub};
use p3d_protocol::capture::{Capture, Record};
use p3d_sim::session::SessionKind;
use p3d_sim::world::{bundled, MapFile, World};
use p3d_sim::{SimConfig, Simulator};
use tokio::net::TcpListener;
use tokio_tungstenite::tungstenite::Message;
use view_support::{next_json, Ws};

async fn until_type(ws: &mut Ws, kind: &str) -> serde_json::Value {
    loop {
        let v = next_json(ws).await;
        if v["type"] == kind {
            return v;
        }
    }
}

async fn start(token: Option<String>) -> (Simulator, std::sync::Arc<ViewHub>, String) {
    let world = World::from_map(&MapFile::parse(bundled("box10m").unwrap()).unwrap());
    let sim = Simulator::start(SimConfig::default(), world);
    sim.add_robot(SessionKind::MobileSim);
    let (hub, controls) = ViewHub::new(token);
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let cancel = sim.cancelled();
    tokio::spawn(server::run(listener, hub.clone(), async move {
        cancel.cancelled().await
    }));
    tokio::spawn(sim_feed::run(
        sim.clone(),
        hub.clone(),
        controls,
        "test".into(),
        Duration::from_millis(100),
    ));
    (sim, hub, addr.to_string())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn page_state_drive_and_hostile_messages() {
    let (sim, hub, addr) = start(None).await;
    // The page is served from the binary.
    let page = http_get(&addr, "/").await;
    assert!(page.contains("<canvas id=\"canvas\">") && page.contains("new WebSocket"));
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws"))
        .await
        .unwrap();
    let hello = next_json(&mut ws).await;
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["controls"], true);
    let scene = until_type(&mut ws, "scene").await;
    assert_eq!(
        scene["walls"].as_array().unwrap().len(),
        8,
        "box10m's walls"
    );
    let st = until_type(&mut ws, "state").await;
    assert_eq!(st["robot"], 0);
    let x0 = st["pose"][0].as_f64().unwrap();
    // Drive: the command reaches the simulated robot.
    for m in [
        r#"{"type":"motors","robot":0,"on":true}"#,
        r#"{"type":"drive","robot":0,"vel":400,"rot":0}"#,
    ] {
        ws.send(Message::Text(m.into())).await.unwrap();
    }
    let mut moved = false;
    for _ in 0..100 {
        let s = until_type(&mut ws, "state").await;
        if s["pose"][0].as_f64().unwrap() > x0 + 100.0 {
            moved = true;
            break;
        }
    }
    assert!(moved, "the robot did not move");
    // Hostile messages: refused and counted, the viewer still gets frames.
    let before = hub.stats.refused.load(Ordering::Relaxed);
    for m in [
        Message::Text("not json".into()),
        Message::Text(r#"{"type":"self_destruct"}"#.into()),
        Message::Text(
            format!(
                r#"{{"type":"stop","robot":0,"pad":"{}"}}"#,
                "x".repeat(8000)
            )
            .into(),
        ),
        Message::Binary(vec![1u8, 2, 3].into()),
    ] {
        ws.send(m).await.unwrap();
    }
    let _ = until_type(&mut ws, "state").await;
    let _ = until_type(&mut ws, "state").await;
    assert_eq!(hub.stats.refused.load(Ordering::Relaxed) - before, 4);
    let stats = http_get(&addr, "/stats").await;
    assert!(stats.contains("\"viewers\":1"), "{stats}");
    ws.send(Message::Text(r#"{"type":"stop","robot":0}"#.into()))
        .await
        .unwrap();
    sim.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_need_the_token_off_loopback() {
    let (sim, hub, addr) = start(Some("s3cret".into())).await;
    // Without the token: read-only.
    let (mut ro, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws"))
        .await
        .unwrap();
    assert_eq!(next_json(&mut ro).await["controls"], false);
    ro.send(Message::Text(
        r#"{"type":"motors","robot":0,"on":true}"#.into(),
    ))
    .await
    .unwrap();
    // A seek is not a command and passes.
    ro.send(Message::Text(r#"{"type":"seek","t":1.0}"#.into()))
        .await
        .unwrap();
    let _ = until_type(&mut ro, "state").await;
    let _ = until_type(&mut ro, "state").await;
    assert_eq!(hub.stats.refused.load(Ordering::Relaxed), 1);
    // With it: commands count.
    let (mut rw, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws?token=s3cret"))
        .await
        .unwrap();
    assert_eq!(next_json(&mut rw).await["controls"], true);
    rw.send(Message::Text(
        r#"{"type":"motors","robot":0,"on":false}"#.into(),
    ))
    .await
    .unwrap();
    let mut off = false;
    for _ in 0..50 {
        let s = until_type(&mut rw, "state").await;
        if s["motors"] == false {
            off = true;
            break;
        }
    }
    assert!(off, "motors off did not arrive");
    assert_eq!(hub.stats.refused.load(Ordering::Relaxed), 1);
    sim.shutdown().await;
}

/// Map deltas applied in order rebuild exactly the grid the mapper holds.
#[tokio::test]
async fn map_deltas_rebuild_the_mappers_grid() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/mobilesim/mobilesim098_p3d_wallfollow_world1.jsonl"
    ))
    .unwrap();
    let cap = Capture::parse_jsonl(&text);
    let (hub, _controls) = ViewHub::new(None);
    let mut rx = hub_subscribe(&hub);
    let mut b = MapBuilder::new(MapBuildConfig::default()).unwrap();
    let mut mirror = std::collections::HashMap::<(i64, i64), i64>::new();
    let mut frames = 0;
    for (k, r) in cap.records.iter().enumerate() {
        if let Record::Data(d) = r {
            b.on_record(d);
        }
        if k % 200 == 0 {
            hub.map(b.map(), [0.0, 0.0, 0.0]);
        }
        while let Ok(f) = rx.try_recv() {
            let v: serde_json::Value = serde_json::from_str(&f).unwrap();
            if v["type"] != "map" {
                continue;
            }
            frames += 1;
            if v["reset"] == true {
                mirror.clear();
            }
            for c in v["cells"].as_array().unwrap() {
                let (x, y, o) = (
                    c[0].as_i64().unwrap(),
                    c[1].as_i64().unwrap(),
                    c[2].as_i64().unwrap(),
                );
                if o < 0 {
                    mirror.remove(&(x, y));
                } else {
                    mirror.insert((x, y), o);
                }
            }
        }
    }
    hub.map(b.map(), [0.0, 0.0, 0.0]);
    while let Ok(f) = rx.try_recv() {
        let v: serde_json::Value = serde_json::from_str(&f).unwrap();
        for c in v["cells"].as_array().into_iter().flatten() {
            mirror.insert(
                (c[0].as_i64().unwrap(), c[1].as_i64().unwrap()),
                c[2].as_i64().unwrap(),
            );
        }
    }
    let expected: std::collections::HashMap<(i64, i64), i64> = b
        .map()
        .known_occupancy()
        .map(|(c, p)| ((i64::from(c.x), i64::from(c.y)), (p * 100.0).round() as i64))
        .collect();
    assert!(frames > 10, "{frames} map frames");
    assert!(expected.len() > 1000);
    assert_eq!(mirror, expected);
}

fn hub_subscribe(hub: &ViewHub) -> tokio::sync::broadcast::Receiver<std::sync::Arc<str>> {
    hub.frames()
}

async fn http_get(addr: &str, path: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    s.write_all(
        format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .await
    .unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).await.unwrap();
    out
}

#[test]
fn control_messages_parse_and_commands_are_told_apart() {
    let c: Control =
        serde_json::from_str(r#"{"type":"drive","robot":2,"vel":100,"rot":-5}"#).unwrap();
    assert_eq!(
        c,
        Control::Drive {
            robot: 2,
            vel: 100.0,
            rot: -5.0
        }
    );
    assert!(c.is_command());
    let s: Control = serde_json::from_str(r#"{"type":"seek","t":3.5}"#).unwrap();
    assert!(!s.is_command());
}
