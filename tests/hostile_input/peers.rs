//! `p3d sim` and `p3d connect` as processes: what a dropped session (SIGHUP) and a hostile
//! simulator client (SIM_EXIT, SIM_CTRL map loads) do to them.

use super::*;

// 6. SIGHUP (a dropped ssh session) killed `connect --behave` at once: no stop, no `closed`
// event in the recording, no final map; the simulator lost its --trajectory.

struct Child(std::process::Child);

impl Child {
    /// Everything the process wrote to stderr (read to its end: call after it exited).
    fn stderr_text(&mut self) -> String {
        use std::io::Read;
        let mut err = String::new();
        self.0
            .stderr
            .take()
            .expect("stderr piped")
            .read_to_string(&mut err)
            .unwrap();
        err
    }
}

impl Drop for Child {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `p3d sim` at ten times real time on a free port; its first stdout line says where.
fn sim(extra: &[&str]) -> (Child, String) {
    use std::io::BufRead;
    let map: &[&str] = if extra.contains(&"--map") {
        &[]
    } else {
        &["--map", "world1"]
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args(["sim", "--port", "0", "--speed", "10"])
        .args(map)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start p3d sim");
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("listening on ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    (Child(child), addr)
}

fn hangup(pid: u32) {
    let ok = Command::new("kill")
        .args(["-HUP", &pid.to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// The commands a client sent, from its recording.
fn sent(capture: &Path) -> Vec<p3d_protocol::Command> {
    use p3d_protocol::capture::{Capture, Direction};
    let cap = Capture::parse_jsonl(&std::fs::read_to_string(capture).unwrap());
    let (frames, _) = p3d_protocol::decode_all(&cap.stream(Direction::C2s, None));
    frames
        .iter()
        .map(|f| {
            p3d_protocol::Command::parse(p3d_protocol::FrameRef {
                id: f.id,
                payload: &f.payload,
            })
        })
        .collect()
}

#[test]
fn sighup_stops_the_robot_closes_the_recording_and_writes_the_map() {
    use std::io::BufRead;
    let d = TempDir::new("sighup");
    let traj = d.path("truth.jsonl");
    let (sim, addr) = sim(&["--trajectory", s(&traj)]);
    let rec = d.path("rec.jsonl");
    let maps = d.path("maps");
    let mut child = Child(
        Command::new(env!("CARGO_BIN_EXE_p3d"))
            .args([
                "connect",
                &addr,
                "--behave",
                "wallfollow",
                "--record",
                s(&rec),
            ])
            .args(["--map-out", s(&maps)])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // The status line (once a second without a terminal) shows when the robot drives.
    let mut out = std::io::BufReader::new(child.0.stdout.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        assert!(
            out.read_line(&mut line).unwrap() > 0,
            "p3d connect ended early"
        );
        let v = line
            .split("| v ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse::<f64>().ok());
        if v.is_some_and(|v| v.abs() > 50.0) {
            break;
        }
    }
    hangup(child.0.id());
    let status = child.0.wait().unwrap();
    let err = child.stderr_text();
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(err.contains("robot stopped, motors disabled"), "{err}");
    assert!(
        err.contains("map written") && maps.join("map.png").exists(),
        "{err}"
    );
    let text = std::fs::read_to_string(&rec).unwrap();
    assert!(text.contains("\"ev\": \"closed\""), "no closed event");
    let cmds = sent(&rec);
    use p3d_protocol::Command as C;
    let tail: Vec<&C> = cmds
        .iter()
        .rev()
        .take_while(|c| !matches!(c, C::Vel(v) if *v != 0))
        .collect();
    let pos = |want: &C| tail.iter().rposition(|c| *c == want);
    let (stop, off, close) = (pos(&C::Vel(0)), pos(&C::Enable(false)), pos(&C::Close));
    assert!(
        stop.is_some() && off.is_some() && close.is_some() && stop > off && off > close,
        "VEL 0, ENABLE 0, CLOSE in that order at the end: {tail:?}"
    );
    // The simulator: SIGHUP too ends it cleanly, with its trajectory.
    let mut sim = sim;
    hangup(sim.0.id());
    let status = sim.0.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let truth = std::fs::read_to_string(&traj).unwrap();
    assert!(
        truth.lines().count() > 10,
        "{} lines",
        truth.lines().count()
    );
}

/// Connects to a simulator and completes the handshake (blocking reads; the read timeout is
/// only a guard against a hang, nothing waits on it).
fn handshake(addr: &str) -> std::net::TcpStream {
    use std::io::Write;
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    for c in [
        p3d_protocol::Command::Pulse,
        p3d_protocol::Command::Sync1,
        p3d_protocol::Command::Sync2,
    ] {
        s.write_all(&c.to_bytes().unwrap()).unwrap();
    }
    read_until(&mut s, |p| {
        matches!(p, p3d_protocol::ServerPacket::RobotId(_)).then_some(())
    });
    s
}

/// Reads the simulator's packets (blocking) until `want` takes one.
fn read_until<T>(
    s: &mut std::net::TcpStream,
    want: impl Fn(p3d_protocol::ServerPacket) -> Option<T>,
) -> T {
    use std::io::Read;
    let mut d = p3d_protocol::FrameDecoder::new();
    let mut buf = [0u8; 4096];
    loop {
        let n = s.read(&mut buf).unwrap();
        assert!(n > 0, "the simulator closed the connection");
        d.push(&buf[..n]);
        while let Some(f) = d.next_frame() {
            if let Some(t) = p3d_protocol::ServerPacket::parse(f).ok().and_then(&want) {
                return t;
            }
        }
    }
}

#[test]
fn sim_exit_from_a_factory_client_is_logged() {
    use std::io::Write;
    let (mut sim, addr) = sim(&["--factory"]);
    let _bystander = handshake(&addr);
    let mut s = handshake(&addr);
    s.write_all(&p3d_protocol::Command::SimExit(3).to_bytes().unwrap())
        .unwrap();
    let status = sim.0.wait().unwrap();
    assert_eq!(status.code(), Some(3));
    let err = sim.stderr_text();
    assert!(
        err.contains("sent SIM_EXIT 3; exiting with code 3"),
        "{err}"
    );
    // Where the two robots were placed is in the log too.
    assert_eq!(err.matches("robot placed").count(), 2, "{err}");
}

// 4. SIM_CTRL map loads: only from the allowed folders, and the log never shows the file.

/// Sends SIM_CTRL load map and returns SIM_MAP_CHANGED's `loaded`.
fn load_map(s: &mut std::net::TcpStream, path: &str) -> i8 {
    use std::io::Write;
    let c = p3d_protocol::Command::SimCtrl(p3d_protocol::SimCtrl::LoadMap { path: path.into() });
    s.write_all(&c.to_bytes().unwrap()).unwrap();
    read_until(s, |p| match p {
        p3d_protocol::ServerPacket::SimMapChanged(m) => Some(m.loaded),
        _ => None,
    })
}

#[test]
fn sim_ctrl_loads_only_from_the_starting_maps_folder() {
    let d = TempDir::new("map-dir");
    let maps = d.path("maps");
    std::fs::create_dir_all(&maps).unwrap();
    let start = maps.join("start.map");
    std::fs::write(&start, bundled_world1()).unwrap();
    std::fs::write(maps.join("other.map"), bundled_world1()).unwrap();
    let secret = d.path("secret.txt");
    std::fs::write(&secret, "root:$6$TOPSECRET:19000\n").unwrap();
    let inside_secret = maps.join("notes.map");
    std::fs::write(&inside_secret, "TOPSECRET line one\n").unwrap();
    let (mut sim, addr) = sim(&["--map", s(&start)]);
    let mut c = handshake(&addr);
    assert_eq!(load_map(&mut c, s(&maps.join("other.map"))), 1);
    assert_eq!(load_map(&mut c, s(&secret)), 0, "outside the folder");
    assert_eq!(load_map(&mut c, "/dev/zero"), 0);
    assert_eq!(load_map(&mut c, s(&inside_secret)), 0, "not a map");
    drop(c);
    hangup(sim.0.id());
    sim.0.wait().unwrap();
    let err = sim.stderr_text();
    assert!(err.contains("map load refused"), "{err}");
    assert!(
        !err.contains("TOPSECRET"),
        "file contents in the log: {err}"
    );
}

fn bundled_world1() -> &'static str {
    p3d_sim::world::bundled("world1").unwrap()
}
