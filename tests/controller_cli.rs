//! `p3d connect --behave` as a user runs it, against `p3d sim` in a child process (at ten
//! times real time): the trace's JSON lines, Ctrl-C stopping the robot before anything
//! else, and clear errors for bad behaviour options.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command as Proc, Stdio};
use std::time::Duration;

use p3d_protocol::capture::{Capture, Direction};
use p3d_protocol::{Command, FrameRef};

struct Sim(Child);

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn sim() -> (Sim, String) {
    let mut child = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args(["sim", "--port", "0", "--speed", "10", "--map", "world1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start p3d sim");
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("listening on ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    (Sim(child), addr)
}

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("p3d-ctrl-cli-{}-{name}", std::process::id()))
}

fn connect(args: &[&str]) -> std::process::Output {
    Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .arg("connect")
        .args(args)
        .output()
        .unwrap()
}

/// The commands the client sent, from its `--record` capture.
fn sent(capture: &std::path::Path) -> Vec<Command> {
    let text = std::fs::read_to_string(capture).unwrap();
    let cap = Capture::parse_jsonl(&text);
    let (frames, _) = p3d_protocol::decode_all(&cap.stream(Direction::C2s, None));
    frames
        .iter()
        .map(|f| {
            Command::parse(FrameRef {
                id: f.id,
                payload: &f.payload,
            })
        })
        .collect()
}

#[test]
fn wallfollow_for_five_seconds_writes_one_trace_line_per_cycle() {
    let (_sim, addr) = sim();
    let trace = tmp("trace.jsonl");
    let out = connect(&[
        &addr,
        "--behave",
        "wallfollow",
        "--duration",
        "5",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("running wallfollow (fixed preset)"), "{err}");
    assert!(err.contains("robot stopped, motors disabled"), "{err}");
    let text = std::fs::read_to_string(&trace).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect();
    // The simulator runs ten times faster than the client's clock: about 100 SIPs a second.
    assert!(lines.len() > 100, "{} cycles", lines.len());
    let sips: Vec<u64> = lines.iter().map(|l| l["sip"].as_u64().unwrap()).collect();
    assert!(
        sips.windows(2).all(|w| w[1] > w[0]),
        "one cycle per new SIP"
    );
    let fired = |name: &str| {
        lines.iter().any(|l| {
            l["fired"]
                .as_array()
                .unwrap()
                .iter()
                .any(|f| f["name"] == name)
        })
    };
    // World 1 starts 400 mm from the wall: wall following is in charge.
    assert!(fired("follow") && fired("find_wall"));
    let won_vel = lines.iter().any(|l| {
        l["resolved"].as_array().unwrap().iter().any(|w| {
            w["channel"] == "vel" && w["by"].as_array().unwrap().first() == Some(&"follow".into())
        })
    });
    assert!(won_vel, "the trace says who won the speed");
    let orders: usize = lines
        .iter()
        .map(|l| l["orders"].as_array().unwrap().len())
        .sum();
    assert!(orders > 10 && orders < 4 * lines.len(), "{orders} orders");
    let _ = std::fs::remove_file(&trace);
}

#[test]
fn ctrl_c_stops_the_robot_then_disables_the_motors_then_closes() {
    let (_sim, addr) = sim();
    let rec = tmp("record.jsonl");
    let mut child = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args([
            "connect",
            &addr,
            "--behave",
            "wallfollow",
            "--record",
            rec.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the controller runs, then let it drive a moment.
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    while !line.contains("running wallfollow") {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "p3d connect ended early"
        );
    }
    std::thread::sleep(Duration::from_millis(1500));
    let ok = Proc::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let status = child.wait().unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    assert_eq!(status.code(), Some(0), "{rest}");
    assert!(rest.contains("robot stopped, motors disabled"), "{rest}");
    let cmds = sent(&rec);
    // It drove; after its last motion command come the stop (VEL 0 then RVEL 0), then
    // ENABLE 0, then CLOSE, and nothing that moves the robot.
    let moving = |c: &Command| match c {
        Command::Vel(v) | Command::RVel(v) => *v != 0,
        Command::Head(_) | Command::Enable(true) => true,
        _ => false,
    };
    let last = cmds.iter().rposition(moving).expect("it drove");
    let tail = &cmds[last + 1..];
    let stop = tail
        .iter()
        .position(|c| *c == Command::Vel(0))
        .unwrap_or_else(|| panic!("no VEL 0 after the last motion: {tail:?}"));
    assert_eq!(tail.get(stop + 1), Some(&Command::RVel(0)), "{tail:?}");
    let off = tail
        .iter()
        .position(|c| *c == Command::Enable(false))
        .expect("ENABLE 0");
    let close = tail
        .iter()
        .position(|c| *c == Command::Close)
        .expect("CLOSE");
    assert!(stop < off && off < close, "{tail:?}");
    let _ = std::fs::remove_file(&rec);
}

#[test]
fn monitor_only_never_enables_the_motors() {
    let (_sim, addr) = sim();
    let rec = tmp("monitor.jsonl");
    let out = connect(&[&addr, "--duration", "1", "--record", rec.to_str().unwrap()]);
    assert!(out.status.success());
    let cmds = sent(&rec);
    assert!(!cmds.contains(&Command::Enable(true)), "{cmds:?}");
    assert!(
        !cmds.iter().any(|c| matches!(c, Command::Vel(v) if *v != 0)),
        "{cmds:?}"
    );
    let _ = std::fs::remove_file(&rec);
}

#[test]
fn behaviour_options_are_checked_before_connecting() {
    // No robot at this address is needed: the options fail first.
    let out = connect(&["127.0.0.1:9", "--trace", "/tmp/x"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("need --behave wallfollow"));
    let out = connect(&[
        "127.0.0.1:9",
        "--behave",
        "wallfollow",
        "--param",
        "parallel.speed=3",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        err.contains("unknown parameter \"parallel.speed\""),
        "{err}"
    );
    assert!(err.contains("parallel.max_speed_mm_s"), "{err}");
    let out = connect(&["127.0.0.1:9", "--behave", "wallfollow", "--preset", "best"]);
    assert_eq!(out.status.code(), Some(2), "clap rejects the value");
    let bad = tmp("bad.toml");
    std::fs::write(&bad, "[parallel]\ntarget_mm = \"far\"\n").unwrap();
    let out = connect(&[
        "127.0.0.1:9",
        "--behave",
        "wallfollow",
        "--param-file",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("parameter parallel.target_mm"), "{err}");
    let _ = std::fs::remove_file(&bad);
}

#[test]
fn print_params_gives_a_file_that_reads_back() {
    let out = connect(&[
        "-",
        "--print-params",
        "--preset",
        "thesis",
        "--param",
        "parallel.target_mm=420",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let p =
        p3d::controller::Params::from_toml(&text, p3d::controller::Preset::Fixed, false).unwrap();
    assert_eq!(p.preset, p3d::controller::Preset::Thesis);
    assert_eq!(p.parallel.target_mm, 420.0);
}

#[test]
fn live_mapping_writes_snapshots_and_equals_the_recording() {
    let (_sim, addr) = sim();
    let dir = tmp("live-map");
    let rec = tmp("live-map.jsonl");
    let out = connect(&[
        &addr,
        "--behave",
        "wallfollow",
        "--duration",
        "5",
        "--map-out",
        dir.to_str().unwrap(),
        "--map-every",
        "1",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("map written"));
    for f in [
        "map.png",
        "map.pgm",
        "map.yaml",
        "map.map",
        "trajectory.csv",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    // The live map is the map of its own recording.
    let again = tmp("live-map-again");
    let o = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args([
            "map",
            rec.to_str().unwrap(),
            "--out",
            again.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(dir.join("map.pgm")).unwrap(),
        std::fs::read(again.join("map.pgm")).unwrap()
    );
}

#[test]
fn live_mapping_from_the_true_pose_equals_the_recording_mapped_so() {
    let (_sim, addr) = sim();
    let dir = tmp("live-map-true");
    let rec = tmp("live-map-true.jsonl");
    let out = connect(&[
        &addr,
        "--behave",
        "wallfollow",
        "--duration",
        "4",
        "--map-out",
        dir.to_str().unwrap(),
        "--pose",
        "true",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // `--pose true` asked the simulator for SIMSTAT, and the client asked for SIMINFO,
    // whose sonar device says which model runs.
    let text = std::fs::read_to_string(&rec).unwrap();
    let cap = p3d_protocol::capture::Capture::parse_jsonl(&text);
    let mut dec = p3d_protocol::FrameDecoder::new();
    let (mut simstat, mut beam) = (0, false);
    for r in &cap.records {
        if let p3d_protocol::capture::Record::Data(d) = r {
            if d.dir == p3d_protocol::capture::Direction::S2c {
                dec.push(&d.bytes);
                while let Some(f) = dec.next_frame() {
                    match p3d_protocol::ServerPacket::parse(f) {
                        Ok(p3d_protocol::ServerPacket::SimStat(_)) => simstat += 1,
                        Ok(p3d_protocol::ServerPacket::SimInfo(i)) => {
                            beam |= i.devices.iter().any(|d| d.kind == "sonar/beam")
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    assert!(simstat > 10, "{simstat} SIMSTAT packets");
    assert!(beam, "no SIMINFO announcing the beam sonar");
    let again = tmp("live-map-true-again");
    let o = Proc::new(env!("CARGO_BIN_EXE_p3d"))
        .args([
            "map",
            rec.to_str().unwrap(),
            "--pose",
            "true",
            "--out",
            again.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("beam model"));
    assert_eq!(
        std::fs::read(dir.join("map.pgm")).unwrap(),
        std::fs::read(again.join("map.pgm")).unwrap()
    );
}
