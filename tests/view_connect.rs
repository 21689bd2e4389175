//! `p3d connect --view` and `p3d demo --view` as a user runs them (child processes, the page
//! on 127.0.0.1 port 0): state frames at the SIP rate with the controller's behaviour, map
//! deltas from the live mapper, the page's wall-following switch pausing and resuming the
//! controller, a drive command reaching the robot, and the demo's world and map.

mod view_support;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command as Proc, Stdio};
use std::time::Duration;

use futures_util::SinkExt;
use tokio_tungstenite::tungstenite::Message;
use view_support::{next_json, Ws};

struct Kill(Child);

impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `p3d ARGS` and returns it with the first stdout line that contains `marker`
/// (the rest of stdout keeps being read, so the child never blocks on a full pipe).
fn spawn(args: &[&str], marker: &'static str) -> (Kill, String) {
    let mut child = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start p3d");
    let out = child.stdout.take().unwrap();
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    for r in [
        Box::new(out) as Box<dyn std::io::Read + Send>,
        Box::new(err),
    ] {
        let tx = tx.clone();
        std::thread::spawn(move || {
            for l in BufReader::new(r).lines().map_while(Result::ok) {
                if l.contains(marker) {
                    let _ = tx.send(l);
                }
            }
        });
    }
    let line = rx
        .recv_timeout(Duration::from_secs(60))
        .unwrap_or_else(|_| panic!("p3d {args:?} never printed {marker:?}"));
    (Kill(child), line)
}

/// `p3d sim --port 0 ARGS…` and the robot's address.
fn sim(args: &[&str]) -> (Kill, String) {
    let mut all = vec!["sim", "--port", "0"];
    all.extend_from_slice(args);
    let (child, line) = spawn(&all, "listening on ");
    let addr = line
        .split("listening on ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    (child, addr)
}

/// `p3d connect ROBOT --view 127.0.0.1:0 --duration 120 ARGS…`, and a WebSocket on its page.
async fn connect_view(robot: &str, args: &[&str]) -> (Kill, Ws) {
    let mut all = vec![
        "connect",
        robot,
        "--view",
        "127.0.0.1:0",
        "--duration",
        "120",
    ];
    all.extend_from_slice(args);
    let (child, line) = spawn(&all, "live view at");
    let view = url_in(&line);
    let (ws, _) = tokio_tungstenite::connect_async(format!("ws://{view}/ws"))
        .await
        .unwrap();
    (child, ws)
}

/// `http://127.0.0.1:PORT/` in a line.
fn url_in(line: &str) -> String {
    line.split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .trim_end_matches('/')
        .trim_start_matches("http://")
        .to_string()
}

/// The first frame of `kind` for which `ok` holds, within `n` frames.
async fn wait_for(
    ws: &mut Ws,
    kind: &str,
    n: usize,
    ok: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    for _ in 0..n {
        let v = next_json(ws).await;
        if v["type"] == kind && ok(&v) {
            return v;
        }
    }
    panic!("no {kind} frame as wanted in {n} frames");
}

async fn send(ws: &mut Ws, v: serde_json::Value) {
    ws.send(Message::text(v.to_string())).await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connect_view_shows_behaviour_and_map_and_the_page_drives() {
    let (_sim, addr) = sim(&["--map", "world1"]);
    let (_client, mut ws) = connect_view(&addr, &["--behave", "wallfollow"]).await;
    let hello = next_json(&mut ws).await;
    assert_eq!(hello["controls"], true, "loopback: the page may drive");
    // The controller's behaviour is shown with the robot's state.
    let st = wait_for(&mut ws, "state", 200, |v| v["behaviour"].is_string()).await;
    assert_eq!(st["robot"], 0);
    let beams = st["sonar"].as_array().unwrap();
    assert!(
        !beams.is_empty() && beams.iter().all(|b| b["n"].as_u64() < Some(16)),
        "{st}"
    );
    // The live mapper's cells arrive as deltas.
    let m = wait_for(&mut ws, "map", 400, |v| {
        v["cells"].as_array().is_some_and(|c| !c.is_empty())
    })
    .await;
    assert!(m["resolution_mm"].as_f64().unwrap() > 0.0);
    // Wall following off: the robot stops and the page says the controller rests.
    send(
        &mut ws,
        serde_json::json!({"type": "wall_follow", "robot": 0, "on": false}),
    )
    .await;
    wait_for(&mut ws, "state", 200, |v| {
        v["behaviour"] == "paused" && v["vel"].as_f64() == Some(0.0)
    })
    .await;
    // Driving from the page reaches the robot (the SIPs report the speed).
    send(
        &mut ws,
        serde_json::json!({"type": "drive", "robot": 0, "vel": 150.0, "rot": 0.0}),
    )
    .await;
    wait_for(&mut ws, "state", 200, |v| {
        v["vel"].as_f64().is_some_and(|x| (x - 150.0).abs() < 30.0)
    })
    .await;
    // And on again: a behaviour moves the robot once more.
    send(
        &mut ws,
        serde_json::json!({"type": "wall_follow", "robot": 0, "on": true}),
    )
    .await;
    wait_for(&mut ws, "state", 200, |v| {
        v["behaviour"].as_str().is_some_and(|b| b != "paused")
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connect_view_without_a_controller_says_wall_following_needs_one() {
    let (_sim, addr) = sim(&[]);
    let (_client, mut ws) = connect_view(&addr, &[]).await;
    wait_for(&mut ws, "state", 200, |v| v["behaviour"].is_null()).await;
    send(
        &mut ws,
        serde_json::json!({"type": "wall_follow", "robot": 0, "on": true}),
    )
    .await;
    let info = wait_for(&mut ws, "info", 200, |_| true).await;
    assert!(
        info["text"]
            .as_str()
            .unwrap()
            .contains("--behave wallfollow"),
        "{info}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn demo_view_shows_the_world_the_robot_and_the_map() {
    let out = std::env::temp_dir().join(format!("p3d-demo-view-{}", std::process::id()));
    let (_demo, line) = spawn(
        &[
            "demo",
            "--world",
            "world1",
            "--minutes",
            "1",
            "--speed",
            "20",
            "--view",
            "127.0.0.1:0",
            "--out",
            out.to_str().unwrap(),
        ],
        "live view at",
    );
    let view = url_in(&line);
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{view}/ws"))
        .await
        .unwrap();
    let scene = wait_for(&mut ws, "scene", 50, |_| true).await;
    assert!(
        scene["walls"].as_array().is_some_and(|w| w.len() == 4),
        "{scene}"
    );
    wait_for(&mut ws, "state", 400, |v| v["sonar"].as_array().is_some()).await;
    wait_for(&mut ws, "map", 2000, |v| {
        v["cells"].as_array().is_some_and(|c| !c.is_empty())
    })
    .await;
    // The page cannot drive the demo; it says so instead of failing.
    send(&mut ws, serde_json::json!({"type": "stop", "robot": 0})).await;
    wait_for(&mut ws, "info", 2000, |v| {
        v["text"]
            .as_str()
            .is_some_and(|t| t.contains("drives itself"))
    })
    .await;
    let _ = std::fs::remove_dir_all(&out);
}
