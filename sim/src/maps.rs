//! SIM_CTRL map loads (protocol.md §3.4): which files a client may load, and the loading
//! itself, which [`crate::server`] runs on a blocking thread so the robots keep moving on the
//! old map until the new one is ready.
//!
//! Any TCP client may send SIM_CTRL, so a request is treated as hostile: the file must be a
//! regular file inside one of the folders the operator allowed (`--map-dir`, by default the
//! folder of the starting map; none for a bundled world), it is read with the map size limits
//! of [`crate::limits`], and what goes to the log and back to the client never quotes the
//! file, only says what was wrong with it.

use std::path::{Path, PathBuf};

use crate::core::RobotIndex;
use crate::world::{MapFile, World};

/// A load a client asked for, waiting for [`crate::core::SimCore::finish_map_load`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapRequest {
    /// The robot whose client asked; it gets SIM_MAP_CHANGED.
    pub requester: RobotIndex,
    /// The file name as sent.
    pub path: String,
    /// SIM_CTRL 2 (master load) rather than 1.
    pub master: bool,
}

/// Why a requested map was not loaded. The messages never contain the file's text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MapLoadError {
    /// Outside every allowed folder (or no folder is allowed).
    #[error("{path:?} is outside the map folders this simulator allows (--map-dir)")]
    NotAllowed {
        /// As requested.
        path: String,
    },
    /// A device, FIFO or folder.
    #[error("{path:?} is not a regular file")]
    NotAFile {
        /// As requested.
        path: String,
    },
    /// It could not be opened or read.
    #[error("{path:?}: {reason}")]
    Io {
        /// As requested.
        path: String,
        /// The system's reason.
        reason: String,
    },
    /// It is not a map p3d loads (see [`crate::world::MapError::summary`]).
    #[error("{path:?}: {summary}")]
    Map {
        /// As requested.
        path: String,
        /// What is wrong, without the file's text.
        summary: String,
    },
    /// Another load has not finished.
    #[error("{path:?}: another map is still loading")]
    Busy {
        /// As requested.
        path: String,
    },
}

/// Loads the map a client asked for, if it lies inside one of `allowed` (folders; relative
/// request paths are taken from the simulator's working folder, as MobileSim does). Blocking:
/// run it off the simulation thread.
pub fn load_requested(path: &str, allowed: &[PathBuf]) -> Result<World, MapLoadError> {
    let io = |e: std::io::Error| MapLoadError::Io {
        path: path.to_owned(),
        reason: e.to_string(),
    };
    let real = Path::new(path).canonicalize().map_err(io)?;
    let inside = allowed
        .iter()
        .filter_map(|d| d.canonicalize().ok())
        .any(|d| real.starts_with(d));
    if !inside {
        return Err(MapLoadError::NotAllowed {
            path: path.to_owned(),
        });
    }
    if !real.metadata().map_err(io)?.is_file() {
        return Err(MapLoadError::NotAFile {
            path: path.to_owned(),
        });
    }
    let map = MapFile::load(&real).map_err(|e| MapLoadError::Map {
        path: path.to_owned(),
        summary: e.summary(),
    })?;
    Ok(World::from_map(&map))
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Dir(PathBuf);

    impl Dir {
        fn new(name: &str) -> Dir {
            let d = std::env::temp_dir().join(format!("p3d-maps-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            std::fs::create_dir_all(&d).unwrap();
            Dir(d)
        }
    }

    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn only_regular_files_in_allowed_folders_load() {
        let d = Dir::new("allow");
        let maps = d.0.join("maps");
        std::fs::create_dir_all(&maps).unwrap();
        let good = maps.join("room.map");
        std::fs::write(&good, "2D-Map\nLINES\n0 0 1000 0\n").unwrap();
        let outside = d.0.join("other.map");
        std::fs::write(&outside, "2D-Map\nLINES\n0 0 1000 0\n").unwrap();
        let allowed = [maps.clone()];
        let p = |x: &Path| x.to_str().unwrap().to_owned();
        assert_eq!(
            load_requested(&p(&good), &allowed)
                .unwrap()
                .segments()
                .len(),
            1
        );
        // `..` and symbolic links are resolved before the check.
        let sneaky = format!("{}/../other.map", maps.display());
        assert!(matches!(
            load_requested(&sneaky, &allowed),
            Err(MapLoadError::NotAllowed { .. })
        ));
        std::os::unix::fs::symlink(&outside, maps.join("link.map")).unwrap();
        assert!(matches!(
            load_requested(&p(&maps.join("link.map")), &allowed),
            Err(MapLoadError::NotAllowed { .. })
        ));
        for f in ["/etc/passwd", "/dev/zero"] {
            assert!(matches!(
                load_requested(f, &allowed),
                Err(MapLoadError::NotAllowed { .. })
            ));
        }
        assert!(matches!(
            load_requested(&p(&good), &[]),
            Err(MapLoadError::NotAllowed { .. })
        ));
        assert!(matches!(
            load_requested("/dev/zero", &[PathBuf::from("/dev")]),
            Err(MapLoadError::NotAFile { .. })
        ));
        assert!(matches!(
            load_requested(&p(&maps.join("none.map")), &allowed),
            Err(MapLoadError::Io { .. })
        ));
    }

    #[test]
    fn refusals_state_the_limit_and_never_quote_the_file() {
        let d = Dir::new("limits");
        let secret = d.0.join("secret.map");
        std::fs::write(&secret, "root:$6$hash:19000:0:99999:7:::\n").unwrap();
        let e = load_requested(secret.to_str().unwrap(), std::slice::from_ref(&d.0)).unwrap_err();
        assert!(!e.to_string().contains("hash"), "{e}");
        assert!(e.to_string().contains("not an ARIA map"), "{e}");
        let big = d.0.join("big.map");
        let mut text = String::from("2D-Map\nDATA\n");
        text.push_str(&"0 0\n".repeat(crate::limits::MAX_MAP_LINES));
        std::fs::write(&big, text).unwrap();
        let e = load_requested(big.to_str().unwrap(), std::slice::from_ref(&d.0)).unwrap_err();
        assert!(e.to_string().contains("more than 2000000 lines"), "{e}");
    }
}
