//! `p3d import BAG --out SESSION.jsonl`: a RosAria bag (ROS 1 or ROS 2 MCAP) as a p3d
//! capture; and the bag side of `p3d map BAG` (import in memory, then map).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;
use p3d_protocol::capture::{data_line, Capture, Record};
use p3d_protocol::params::RobotParams;

use super::CliError;
use crate::bags::{self, synth, Topics};

/// Options that say how to read a bag.
#[derive(Debug, Args, Clone)]
pub struct BagOptions {
    /// RosAria's node name, the prefix of its topics (pose, sonar, bumper_state).
    #[arg(long, default_value = "/RosAria")]
    pub topic_prefix: String,
    /// The robot's model (an ARIA parameter set p3d bundles): its sonar geometry recovers
    /// the ranges from the points, and `p3d map` reads the capture with it.
    #[arg(long, default_value = "p3dx")]
    pub model: String,
    /// An ARIA parameter file (.p): for a bag, the sonar geometry and units (over the
    /// model's); for any recording, the parameters the map is read with, as given to
    /// `p3d connect --params` for the session (default: those of the subclass the robot
    /// named).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

impl BagOptions {
    fn robot_params(&self) -> Result<RobotParams, CliError> {
        let base = RobotParams::embedded(&self.model).ok_or_else(|| {
            let names: Vec<&str> = RobotParams::embedded_names().collect();
            CliError::Other(format!(
                "unknown --model {:?}; known: {}",
                self.model,
                names.join(", ")
            ))
        })?;
        match &self.params {
            None => Ok(base),
            Some(p) => {
                let text =
                    crate::fsutil::read_text_io(p, 1 << 20).map_err(|source| CliError::Read {
                        path: p.clone(),
                        source,
                    })?;
                base.overlay(&text).map_err(|e| CliError::BadFile {
                    path: p.clone(),
                    reason: e.to_string(),
                })
            }
        }
    }
}

/// Arguments of `p3d import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// A ROS 1 bag (.bag, format 2.0, any chunk compression) or a ROS 2 MCAP bag (.mcap).
    pub bag: PathBuf,
    /// The capture to write (JSON lines, as `p3d connect --record` writes).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub bag_options: BagOptions,
}

/// Imports a bag: the capture's records and one summary line.
pub(crate) fn import(path: &Path, o: &BagOptions) -> Result<(Capture, String), CliError> {
    let params = o.robot_params()?;
    let (msgs, read) = bags::read(path, &Topics::with_prefix(&o.topic_prefix))
        .map_err(|e| CliError::Other(e.to_string()))?;
    let (records, s) = synth::synthesise(&msgs, &params, &o.model);
    let summary = format!(
        "{}: {} poses -> SIPs, {} sonar messages ({} new readings, {} stale, {} empty points, \
         {} unmatched), {} bumper messages, rear sonar {}; skipped: {} messages on other \
         topics, {} undecodable, {} out of log-time order (reordered), {} pose jumps clamped",
        path.display(),
        s.sips,
        s.sonar_msgs,
        s.new_readings,
        s.stale_readings,
        s.empty_points,
        s.unmatched_points,
        s.bumper_msgs,
        if s.rear_array { "yes" } else { "no" },
        read.other_topics,
        read.undecodable,
        read.out_of_order,
        s.pose_jumps,
    );
    let cap = Capture {
        records: records.into_iter().map(Record::Data).collect(),
        bad_lines: Vec::new(),
    };
    Ok((cap, summary))
}

/// Whether `path` is a bag rather than a capture (a .db3 is said to be unreadable here).
pub(crate) fn is_bag(path: &Path) -> Result<bool, CliError> {
    bags::sniff(path)
        .map(|f| f.is_some())
        .map_err(|e| CliError::Other(e.to_string()))
}

/// Runs `p3d import`.
pub(super) fn run_import(a: ImportArgs) -> Result<(), CliError> {
    let (cap, summary) = import(&a.bag, &a.bag_options)?;
    let werr = |source| CliError::Write {
        what: a.out.display().to_string(),
        source,
    };
    let tmp = a.out.with_extension("jsonl.part");
    {
        let f = std::fs::File::create(&tmp).map_err(werr)?;
        let mut w = std::io::BufWriter::new(f);
        for r in &cap.records {
            if let Record::Data(d) = r {
                writeln!(w, "{}", data_line(d.t, d.dir, d.conn, &d.bytes)).map_err(werr)?;
            }
        }
        w.flush().map_err(werr)?;
    }
    std::fs::rename(&tmp, &a.out).map_err(werr)?;
    say!("{summary}");
    say!("wrote {}", a.out.display());
    Ok(())
}

/// Arguments of `p3d export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A recording (`p3d connect --record`, `p3d demo`'s session.jsonl, `p3d import`'s output).
    pub recording: PathBuf,
    /// The ROS 2 bag to write (MCAP; opens in Foxglove, plays with `ros2 bag play`).
    #[arg(long, value_name = "OUT.mcap")]
    pub mcap: PathBuf,
    /// The namespace of the topics (RosAria's node name).
    #[arg(long, default_value = "RosAria")]
    pub ros_namespace: String,
}

/// Runs `p3d export`.
pub(super) fn run_export(a: ExportArgs) -> Result<(), CliError> {
    let cap = super::replay::load_capture(&a.recording, super::replay::RawDir::S2c)?;
    let records: Vec<_> = cap
        .records
        .into_iter()
        .filter_map(|r| match r {
            Record::Data(d) => Some(d),
            Record::Event(_) => None,
        })
        .collect();
    let werr = |source| CliError::Write {
        what: a.mcap.display().to_string(),
        source,
    };
    let tmp = a.mcap.with_extension("mcap.part");
    let file = std::fs::File::create(&tmp).map_err(werr)?;
    let stats = match bags::export::export(&records, &a.ros_namespace, file) {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(CliError::Other(format!("{}: {e}", a.recording.display())));
        }
    };
    std::fs::rename(&tmp, &a.mcap).map_err(werr)?;
    say!(
        "{}: {} SIPs -> {} messages in {}",
        a.recording.display(),
        stats.sips,
        stats.messages,
        a.mcap.display()
    );
    Ok(())
}
