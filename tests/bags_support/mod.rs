//! Shared by the bag tests: a simulated session, its RosAria view as JSON for
//! tests/bags/rosaria_bag.py, the `rosbags` interpreter, and map comparison.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use p3d::map_pipeline::{MapBuildConfig, MapBuilder};
use p3d::mapping::Method;
use p3d_protocol::capture::{Capture, DataRecord, Direction, Record};
use p3d_protocol::odometry::{Odometry, PoseMm};
use p3d_protocol::packet::{ConfigPacket, RobotId, Sip};
use p3d_protocol::params::RobotParams;
use p3d_protocol::{FrameDecoder, ServerPacket};

/// Log time of the first message: a plausible epoch time in ns.
pub const BASE_NS: u64 = 1_700_000_000_000_000_000;

pub fn p3d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_p3d"))
        .args(args)
        .output()
        .expect("run p3d")
}

pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("p3d-bags-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The Python that has `rosbags`: `P3D_ROSBAGS_PYTHON`, else .ci/run's virtual
/// environment, else `python3`. `None` (and a line saying so) when none has it, unless
/// `P3D_REQUIRE_ROSBAGS=1` (CI), which makes that a failure.
pub fn rosbags_python() -> Option<PathBuf> {
    let tmp = std::env::var_os("TMPDIR").map_or_else(|| PathBuf::from("/tmp"), PathBuf::from);
    let candidates = [
        std::env::var_os("P3D_ROSBAGS_PYTHON").map(PathBuf::from),
        Some(tmp.join("p3d-ros2-venv/bin/python")),
        Some(PathBuf::from("python3")),
    ];
    for py in candidates.into_iter().flatten() {
        let ok = Command::new(&py)
            .args(["-c", "import rosbags, numpy"])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return Some(py);
        }
    }
    assert!(
        std::env::var("P3D_REQUIRE_ROSBAGS").as_deref() != Ok("1"),
        "rosbags not installed, and P3D_REQUIRE_ROSBAGS=1"
    );
    eprintln!("skipped: rosbags not installed (pip install rosbags, or set P3D_ROSBAGS_PYTHON)");
    None
}

/// Writes a bag from `data` with tests/bags/rosaria_bag.py; returns the bag file's path.
pub fn make_bag(py: &Path, data: &Path, out: &Path, format: &str, compression: &str) -> PathBuf {
    let _ = std::fs::remove_dir_all(out);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bags/rosaria_bag.py");
    let o = Command::new(py)
        .arg(script)
        .args([
            "write",
            s(data),
            s(out),
            "--format",
            format,
            "--compression",
            compression,
        ])
        .output()
        .expect("run python");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    PathBuf::from(String::from_utf8_lossy(&o.stdout).trim())
}

pub fn load(path: &Path) -> Vec<DataRecord> {
    let text = std::fs::read_to_string(path).unwrap();
    let cap = Capture::parse_jsonl(&text);
    assert!(cap.bad_lines.is_empty(), "{:?}", cap.bad_lines);
    cap.records
        .into_iter()
        .filter_map(|r| match r {
            Record::Data(d) if d.dir == Direction::S2c => Some(d),
            _ => None,
        })
        .collect()
}

fn packets(records: &[DataRecord]) -> Vec<(f64, ServerPacket)> {
    let mut dec = FrameDecoder::new();
    let mut out = Vec::new();
    for r in records {
        dec.push(&r.bytes);
        while let Some(f) = dec.next_frame() {
            if let Ok(p) = ServerPacket::parse(f) {
                out.push((r.t, p));
            }
        }
    }
    out
}

pub fn sips_of(records: &[DataRecord]) -> Vec<(f64, Sip)> {
    packets(records)
        .into_iter()
        .filter_map(|(t, p)| match p {
            ServerPacket::Sip(s) => Some((t, s)),
            _ => None,
        })
        .collect()
}

pub fn configs_of(records: &[DataRecord]) -> Vec<ConfigPacket> {
    packets(records)
        .into_iter()
        .filter_map(|(_, p)| match p {
            ServerPacket::Config(c) => Some(c),
            _ => None,
        })
        .collect()
}

/// One SIP of the original session and what a RosAria bag shows of it.
pub struct OrigSip {
    pub t: f64,
    pub sip: Sip,
    /// The readings whose range differs from the transducer's previous one, in SIP order.
    pub new: Vec<(u8, u16)>,
    /// The pose `p3d map` integrates (mm, deg).
    pub pose: PoseMm,
    /// Every transducer's latest range after this SIP, mm.
    pub latest: [Option<f64>; 16],
}

pub struct Session {
    pub params: RobotParams,
    pub sips: Vec<OrigSip>,
}

/// A 2-minute `p3d demo` session (the bundled simulator, realistic sonar, both arrays).
pub fn demo_session(dir: &Path) -> Session {
    let out = dir.join("demo");
    let o = p3d(&["demo", "--minutes", "2", "--out", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let records = load(&out.join("session.jsonl"));
    let mut params = RobotParams::p3dx();
    let mut sips = Vec::new();
    for (t, p) in packets(&records) {
        match p {
            ServerPacket::RobotId(RobotId { subclass, .. }) => {
                params = RobotParams::for_subclass(&subclass);
            }
            ServerPacket::Sip(sip) => sips.push((t, sip)),
            _ => {}
        }
    }
    let mut s = Session {
        params,
        sips: sips
            .into_iter()
            .map(|(t, sip)| OrigSip {
                t,
                sip,
                new: Vec::new(),
                pose: PoseMm::default(),
                latest: [None; 16],
            })
            .collect(),
    };
    s.recompute();
    s
}

impl Session {
    fn recompute(&mut self) {
        let conv = self.params.conversions();
        let mut odo = Odometry::new(conv);
        let mut latest: [Option<u16>; 16] = [None; 16];
        for o in &mut self.sips {
            odo.on_sip(o.sip.x_raw, o.sip.y_raw, o.sip.th_raw);
            o.pose = odo.pose();
            o.new.clear();
            for r in &o.sip.sonar {
                let Some(slot) = latest.get_mut(usize::from(r.number)) else {
                    continue;
                };
                if *slot != Some(r.range_raw) {
                    o.new.push((r.number, r.range_raw));
                }
                *slot = Some(r.range_raw);
            }
            for (l, raw) in o.latest.iter_mut().zip(latest) {
                *l = raw.map(|r| conv.range_mm(r));
            }
        }
    }

    /// The session as a robot with its front array only.
    pub fn drop_rear(&mut self) {
        for o in &mut self.sips {
            o.sip.sonar.retain(|r| r.number < 8);
        }
        self.recompute();
    }

    pub fn t_ns(&self, k: usize) -> u64 {
        let t0 = self.sips.first().map_or(0.0, |o| o.t);
        BASE_NS + ((self.sips[k].t - t0) * 1e9).round() as u64
    }

    /// The JSON that rosaria_bag.py makes a bag of: per SIP the pose (m, rad), all 16
    /// transducers' latest echo points (m, robot frame; the origin when none yet), bumpers.
    pub fn bag_data_json(&self) -> String {
        let frames: Vec<serde_json::Value> = (0..self.sips.len())
            .map(|k| {
                let o = &self.sips[k];
                let points: Vec<[f32; 3]> = self
                    .params
                    .sonar
                    .iter()
                    .map(|u| match o.latest.get(usize::from(u.number)).copied().flatten() {
                        Some(r) => {
                            let (sn, cs) = u.heading_deg.to_radians().sin_cos();
                            [
                                ((u.x_mm + r * cs) / 1000.0) as f32,
                                ((u.y_mm + r * sn) / 1000.0) as f32,
                                0.0,
                            ]
                        }
                        None => [0.0; 3],
                    })
                    .collect();
                let front: Vec<bool> = (0..5).map(|i| o.sip.front_bumpers() & (1 << i) != 0).collect();
                let rear: Vec<bool> = (0..5).map(|i| o.sip.rear_bumpers() & (1 << i) != 0).collect();
                serde_json::json!({
                    "t_ns": self.t_ns(k),
                    "pose": [o.pose.x_mm / 1000.0, o.pose.y_mm / 1000.0, o.pose.th_deg.to_radians()],
                    "points": points,
                    "front": front,
                    "rear": rear,
                })
            })
            .collect();
        serde_json::json!({ "frames": frames }).to_string()
    }

    /// The original session as the importer would show it if it were perfect: the
    /// imported SYNC2 and CONFIG (`header`), then the original SIPs at the imported times
    /// with only the reproducible readings.
    pub fn reference_records(&self, header: &[DataRecord]) -> Vec<DataRecord> {
        let mut out: Vec<DataRecord> = header.to_vec();
        for (k, o) in self.sips.iter().enumerate() {
            let mut sip = o.sip.clone();
            sip.sonar
                .retain(|r| o.new.contains(&(r.number, r.range_raw)));
            let mut b = bytes::BytesMut::new();
            ServerPacket::Sip(sip).encode(&mut b).unwrap();
            out.push(DataRecord {
                t: (self.t_ns(k) - BASE_NS) as f64 * 1e-9,
                dir: Direction::S2c,
                conn: 1,
                bytes: b.to_vec(),
                line: 0,
            });
        }
        out
    }
}

/// The records before the first SIP (SYNC2, CONFIG) of an imported capture.
pub fn header_of(records: &[DataRecord]) -> Vec<DataRecord> {
    records
        .iter()
        .take_while(|r| {
            !matches!(
                packets(std::slice::from_ref(r)).first(),
                Some((_, ServerPacket::Sip(_)))
            )
        })
        .cloned()
        .collect()
}

/// Every method's map from `a` and from `b` has the same known cells with the same
/// occupancy, bit for bit.
pub fn assert_same_maps(a: &[DataRecord], b: &[DataRecord], label: &str) {
    for method in Method::ALL {
        let build = |recs: &[DataRecord]| {
            let mut m = MapBuilder::new(MapBuildConfig {
                method,
                ..MapBuildConfig::default()
            })
            .unwrap();
            for r in recs {
                m.on_record(r);
            }
            let _ = m.finish();
            m
        };
        let (ma, mb) = (build(a), build(b));
        let ca: Vec<_> = ma
            .map()
            .known_occupancy()
            .map(|(c, v)| (c, v.to_bits()))
            .collect();
        let cb: Vec<_> = mb
            .map()
            .known_occupancy()
            .map(|(c, v)| (c, v.to_bits()))
            .collect();
        assert!(!ca.is_empty(), "{method}: empty map from the session");
        assert_eq!(ca.len(), cb.len(), "{method} on {label}: known cells");
        assert!(ca == cb, "{method} on {label}: cells differ");
        assert_eq!(
            ma.stats().readings,
            mb.stats().readings,
            "{method} on {label}"
        );
    }
}
