//! Reading files with a size limit: the one place every file p3d reads goes through (maps,
//! parameter files, ROS YAML and PGM, captures, calibrations, trajectories).
//!
//! A path may name `/dev/zero`, a FIFO or a file that grows while it is read; reading at most
//! `limit + 1` bytes makes every read finish with bounded memory, and the error names the limit
//! so the user knows what was refused. The limits themselves live beside each format.

use std::io::Read;
use std::path::{Path, PathBuf};

/// Largest ARIA `.map` file accepted, bytes (a 63 000-point scanned building is about 1 MB).
pub const MAX_MAP_BYTES: u64 = 64 << 20;
/// Most lines in an ARIA `.map` file.
pub const MAX_MAP_LINES: usize = 2_000_000;
/// Largest |x| or |y| of a world position, mm (10 km: any building or campus; MobileSim's
/// empty world is 200 m across). Wall lengths, and so geometry and scoring costs, stay bounded.
pub const MAX_WORLD_COORD_MM: f64 = 10_000_000.0;

/// Why a bounded read failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than the limit.
    #[error("{path} is larger than {limit} bytes, the most p3d reads for this kind of file")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, bytes.
        limit: u64,
    },
}

/// Reads at most `limit` bytes of `path`; a longer file (or an endless device) is an error.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let hint = file
        .metadata()
        .ok()
        .filter(|m| m.is_file())
        .map_or(0, |m| m.len().min(limit));
    let mut out = Vec::with_capacity(usize::try_from(hint).unwrap_or(0));
    file.take(limit.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(io)?;
    if out.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            path: path.to_path_buf(),
            limit,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endless_devices_stop_at_the_limit() {
        let e = read_bounded(Path::new("/dev/zero"), 1000).unwrap_err();
        assert!(matches!(e, ReadError::TooLarge { limit: 1000, .. }), "{e}");
        assert!(e.to_string().contains("1000 bytes"), "{e}");
    }

    #[test]
    fn files_within_the_limit_read_whole() {
        let p = std::env::temp_dir().join(format!("p3d-limits-{}", std::process::id()));
        std::fs::write(&p, b"12345").unwrap();
        assert_eq!(read_bounded(&p, 5).unwrap(), b"12345");
        assert!(matches!(
            read_bounded(&p, 4),
            Err(ReadError::TooLarge { .. })
        ));
        let _ = std::fs::remove_file(&p);
        assert!(matches!(read_bounded(&p, 4), Err(ReadError::Io { .. })));
    }
}
