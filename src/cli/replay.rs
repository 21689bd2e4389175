//! `p3d replay FILE`: decode a capture and print a summary or every packet.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use p3d_protocol::capture::{Capture, Direction};

use super::CliError;
use crate::replay::{packets, summarize};

/// Arguments of `p3d replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Capture file: JSON lines (`.jsonl`, as `p3d connect --record` writes and the shared
    /// fixtures use) or a raw byte stream of one direction (`.bin`).
    pub file: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long, conflicts_with = "packets_json")]
    pub summary_json: bool,
    /// Print one JSON object per decoded packet.
    #[arg(long)]
    pub packets_json: bool,
    /// Feed the recorded robot side into the client's own state machines with the recorded
    /// timing and compare what the client would send with the recorded client side.
    #[arg(long, conflicts_with = "packets_json")]
    pub verify: bool,
    /// Direction of a raw `.bin` stream.
    #[arg(long, value_enum, default_value_t = RawDir::S2c)]
    pub raw_dir: RawDir,
}

/// Direction of a raw stream.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum RawDir {
    /// Robot to client.
    S2c,
    /// Client to robot.
    C2s,
}

/// Loads a capture file, telling the user about skipped lines on stderr.
pub(super) fn load_capture(path: &Path, raw_dir: RawDir) -> Result<Capture, CliError> {
    let bytes =
        crate::fsutil::read_bytes_io(path, crate::fsutil::MAX_CAPTURE_BYTES).map_err(|source| {
            CliError::Read {
                path: path.to_path_buf(),
                source,
            }
        })?;
    let is_bin = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bin"));
    if is_bin {
        let dir = match raw_dir {
            RawDir::S2c => Direction::S2c,
            RawDir::C2s => Direction::C2s,
        };
        return Ok(Capture::from_raw(dir, &bytes));
    }
    let text = String::from_utf8(bytes).map_err(|e| CliError::BadFile {
        path: path.to_path_buf(),
        reason: format!(
            "not a JSON-lines capture (byte {} is not UTF-8 text); use a .bin name for raw bytes",
            e.utf8_error().valid_up_to()
        ),
    })?;
    let cap = Capture::parse_jsonl(&text);
    if cap.records.is_empty() {
        let reason = match cap.bad_lines.first() {
            Some(b) => format!("no capture records ({b})"),
            None => "the file is empty".to_string(),
        };
        return Err(CliError::BadFile {
            path: path.to_path_buf(),
            reason,
        });
    }
    // A few examples and a count: a damaged file must not bury the output in warnings.
    const SHOWN: usize = 5;
    for b in cap.bad_lines.iter().take(SHOWN) {
        note!("p3d: warning: {}: skipped {b}", path.display());
    }
    if cap.bad_lines.len() > SHOWN {
        note!(
            "p3d: warning: {}: {} lines skipped in all ({} more not shown)",
            path.display(),
            cap.bad_lines.len(),
            cap.bad_lines.len() - SHOWN
        );
    }
    Ok(cap)
}

/// Runs `p3d replay`. A closed pipe (`p3d replay … | head`) ends the output quietly.
pub(super) fn run(a: ReplayArgs) -> Result<(), CliError> {
    match print(a) {
        Err(CliError::Write { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => {
            Ok(())
        }
        r => r,
    }
}

fn print(a: ReplayArgs) -> Result<(), CliError> {
    let cap = load_capture(&a.file, a.raw_dir)?;
    let out = std::io::stdout();
    let mut out = out.lock();
    let write_err = |source| CliError::Write {
        what: "to standard output".into(),
        source,
    };
    if a.verify {
        let report =
            crate::client::verify::verify(&cap, crate::client::verify::VerifyOptions::default());
        if a.summary_json {
            let s = serde_json::to_string(&report).map_err(CliError::from)?;
            writeln!(out, "{s}").map_err(write_err)?;
        } else {
            writeln!(out, "{report}").map_err(write_err)?;
        }
        out.flush().map_err(write_err)?;
        if !report.passed() {
            return Err(CliError::Other(
                "the client's commands differ from the recording".into(),
            ));
        }
        return Ok(());
    }
    if a.packets_json {
        for p in packets(&cap) {
            let line = serde_json::to_string(&p).map_err(CliError::from)?;
            writeln!(out, "{line}").map_err(write_err)?;
        }
    } else if a.summary_json {
        let s = serde_json::to_string(&summarize(&cap)).map_err(CliError::from)?;
        writeln!(out, "{s}").map_err(write_err)?;
    } else {
        write!(out, "{}", summarize(&cap)).map_err(write_err)?;
    }
    out.flush().map_err(write_err)
}
