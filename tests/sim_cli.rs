//! `p3d sim` as a user runs it: it prints where it listens, serves an ARIA-style client,
//! exits with the SIM_EXIT code, shuts down cleanly on Ctrl-C, and rejects bad arguments.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command as Proc, Stdio};
use std::time::Duration;

use p3d_protocol::{Command, FrameDecoder, ServerPacket};

fn spawn(args: &[&str]) -> (Child, String) {
    let mut child = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .arg("sim")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start p3d sim");
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    (child, line)
}

fn addr_of(line: &str) -> String {
    line.split("listening on ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string()
}

/// Sends commands and reads packets for a while (real time: the process runs at real time
/// here, and this is one of the few tests that must drive a separate process).
fn talk(s: &mut TcpStream, cmds: &[Command], read_ms: u64) -> Vec<ServerPacket> {
    for c in cmds {
        s.write_all(&c.to_bytes().unwrap()).unwrap();
    }
    s.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    let mut d = FrameDecoder::new();
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = std::time::Instant::now() + Duration::from_millis(read_ms);
    while std::time::Instant::now() < deadline {
        if let Ok(n) = s.read(&mut buf) {
            if n == 0 {
                break;
            }
            d.push(&buf[..n]);
            while let Some(f) = d.next_frame() {
                out.push(ServerPacket::parse(f).unwrap());
            }
        }
    }
    out
}

#[test]
fn serves_a_client_and_exits_with_the_sim_exit_code() {
    let (mut child, line) = spawn(&["--port", "0", "--speed", "10", "--map", "world1"]);
    assert!(
        line.contains("robot 1 (p3dx) listening on 127.0.0.1:"),
        "{line}"
    );
    let mut s = TcpStream::connect(addr_of(&line)).unwrap();
    let p = talk(
        &mut s,
        &[Command::Pulse, Command::Sync1, Command::Sync2],
        300,
    );
    assert!(matches!(p.last(), Some(ServerPacket::RobotId(id)) if id.name == "MobileSim"));
    let p = talk(&mut s, &[Command::Open], 400);
    assert!(p.iter().any(|p| matches!(p, ServerPacket::Sip(_))));
    let _ = talk(&mut s, &[Command::SimExit(7)], 100);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(7));
}

#[test]
fn serves_a_generated_world() {
    let (mut child, line) = spawn(&["--port", "0", "--map", "random:5"]);
    assert!(line.contains("listening on 127.0.0.1:"), "{line}");
    let mut s = TcpStream::connect(addr_of(&line)).unwrap();
    let p = talk(
        &mut s,
        &[
            Command::Pulse,
            Command::Sync1,
            Command::Sync2,
            Command::Open,
        ],
        400,
    );
    assert!(p.iter().any(|p| matches!(p, ServerPacket::Sip(_))));
    let _ = talk(&mut s, &[Command::SimExit(0)], 100);
    assert_eq!(child.wait().unwrap().code(), Some(0));
}

#[test]
fn ctrl_c_shuts_down_cleanly() {
    let (mut child, line) = spawn(&["--port", "0", "--robots", "2"]);
    assert!(line.contains("robot 1"), "{line}");
    // SIGINT, as Ctrl-C sends.
    let ok = Proc::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(err.contains("interrupted, shutting down"), "{err}");
}

#[test]
fn bad_arguments_and_files_are_clear_errors() {
    let run = |args: &[&str]| {
        Proc::new(env!("CARGO_BIN_EXE_p3d"))
            .arg("sim")
            .args(args)
            .output()
            .unwrap()
    };
    let out = run(&["--map", "/no/such/world.map"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read map file"));
    let out = run(&["--map", "random:x"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("random:SEED with SEED a whole number"),
        "{err}"
    );
    let out = run(&["--model", "roomba"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown robot model \"roomba\""));
    let out = run(&["--speed", "-3"]);
    assert!(!out.status.success());
    let out = run(&["--robots", "2", "--factory"]);
    assert_eq!(out.status.code(), Some(2), "clap rejects the combination");
    let bad = std::env::temp_dir().join(format!("p3d-bad-{}.map", std::process::id()));
    std::fs::write(&bad, "2D-Map\nLINES\n0 0 10\n").unwrap();
    let out = run(&["--map", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 3"), "{err}");
}

#[test]
fn a_fleet_that_does_not_fit_is_refused_before_listening() {
    let out = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args(["sim", "--map", "world1", "--robots", "200", "--port", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--robots 200: only") && err.contains("fit in world1"),
        "{err}"
    );
    assert!(out.stdout.is_empty(), "nothing listened");
    let out = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args(["sim", "--robots", "5000"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--robots"));
}

#[test]
fn each_start_is_its_robots() {
    // Two robots, each at its own --start; SIMSTAT tells each client its robot's true pose.
    let mut child = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args(["sim", "--robots", "2", "--port", "0"])
        .args(["--start", "-2000,1000,90", "--start", "1500,-2000,0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start p3d sim");
    // One reader for both lines: a reader dropped after the first may hold the second.
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let (mut first, mut second) = (String::new(), String::new());
    out.read_line(&mut first).unwrap();
    out.read_line(&mut second).unwrap();
    for (line, want) in [(&first, (-2000, 1000, 90)), (&second, (1500, -2000, 0))] {
        let mut s = TcpStream::connect(addr_of(line)).unwrap();
        let got = talk(
            &mut s,
            &[
                Command::Pulse,
                Command::Sync1,
                Command::Sync2,
                Command::Open,
                Command::SimStat(1),
            ],
            500,
        );
        let stat = got
            .iter()
            .find_map(|p| match p {
                ServerPacket::SimStat(s) => Some((s.true_x_mm, s.true_y_mm, s.true_th_deg)),
                _ => None,
            })
            .expect("SIMSTAT");
        assert_eq!(stat, want, "{line}");
    }
    child.kill().unwrap();
    let _ = child.wait();
}
