//! Files in and out: every read has a size limit ([`read_bounded`], shared with the
//! simulator), and every write is atomic, so a crash or a failed run never leaves a
//! half-written file or erases an earlier one.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub use p3d_sim::limits::{read_bounded, ReadError, MAX_MAP_BYTES};

/// Largest capture (`.jsonl` or `.bin`) read, bytes: a day of SIPs is under 40 MB.
pub const MAX_CAPTURE_BYTES: u64 = 256 << 20;
/// Largest PGM image read, bytes: the largest image the map reader accepts, 2^28 pixels.
pub const MAX_PGM_BYTES: u64 = (1 << 28) + 4096;
/// Largest small text file read (ROS YAML, `.p` parameters, TOML, calibration JSON), bytes.
pub const MAX_TEXT_BYTES: u64 = 4 << 20;
/// Largest trajectory CSV read, bytes.
pub const MAX_TRAJECTORY_BYTES: u64 = 256 << 20;

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// [`read_bounded`] as UTF-8 text, without a leading byte-order mark (Windows editors add
/// one, and it would otherwise spoil line 1).
pub fn read_text_bounded(path: &Path, limit: u64) -> Result<String, ReadError> {
    let bytes = read_bounded(path, limit)?;
    let text = String::from_utf8(bytes).map_err(|e| ReadError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not a text file (byte {} is not UTF-8)",
                e.utf8_error().valid_up_to()
            ),
        ),
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_owned(),
        None => text,
    })
}

/// [`read_bounded`] for callers whose errors carry an `io::Error` (the path is theirs to add):
/// a file over the limit reads as an `InvalidData` error that states the limit.
pub fn read_bytes_io(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    read_bounded(path, limit).map_err(into_io)
}

/// [`read_text_bounded`] with an `io::Error`, as [`read_bytes_io`].
pub fn read_text_io(path: &Path, limit: u64) -> std::io::Result<String> {
    read_text_bounded(path, limit).map_err(into_io)
}

fn into_io(e: ReadError) -> std::io::Error {
    match e {
        ReadError::Io { source, .. } => source,
        ReadError::TooLarge { limit, .. } => std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {limit} bytes, the most p3d reads for this kind of file"),
        ),
    }
}

/// A name for a temporary file beside `path` (same directory, so a rename is atomic).
fn temp_beside(path: &Path, tag: &str) -> PathBuf {
    let dir = parent_dir(path);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let unique = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{name}.{}.{unique}.{tag}", std::process::id()))
}

fn parent_dir(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Writes `bytes` to `path` atomically: into a new temporary file in the same directory (same
/// file system, so the rename is atomic), fsynced, renamed over `path`, then the directory
/// fsynced so the rename itself survives a crash. Readers see the old file or the new one,
/// never a mix; on error the temporary file is removed and `path` is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = parent_dir(path);
    let tmp = temp_beside(path, "tmp");
    let result = (|| {
        let mut f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Best effort: the temporary may not even exist.
        let _ = fs::remove_file(&tmp);
        return result;
    }
    // Directory fsync makes the rename durable; not every platform can open a directory, and
    // the data is already in place, so a failure here is not worth reporting.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// A file written as it goes under a temporary name beside its destination, and renamed
/// into place by [`StagedFile::commit`] (recordings, traces, calibrations). Until then the
/// destination keeps whatever an earlier run left there; [`StagedFile::discard`] removes the
/// temporary (a run that failed before it began), and a crash leaves it, with everything
/// flushed so far, for the user to look at.
#[derive(Debug)]
pub struct StagedFile {
    tmp: PathBuf,
    dest: PathBuf,
    done: bool,
}

impl StagedFile {
    /// Creates the temporary file (which checks that the destination's folder is writable)
    /// and returns it with a handle to write into.
    pub fn create(dest: &Path) -> std::io::Result<(StagedFile, File)> {
        if dest.file_name().is_none() || dest.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "is a folder, not a file name",
            ));
        }
        let tmp = temp_beside(dest, "partial");
        let f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        Ok((
            StagedFile {
                tmp,
                dest: dest.to_path_buf(),
                done: false,
            },
            f,
        ))
    }

    /// Where the data is until [`StagedFile::commit`].
    pub fn temp_path(&self) -> &Path {
        &self.tmp
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Renames the temporary over the destination (writers must be done with it).
    pub fn commit(mut self) -> std::io::Result<()> {
        self.done = true;
        if let Ok(f) = File::open(&self.tmp) {
            let _ = f.sync_all();
        }
        fs::rename(&self.tmp, &self.dest)?;
        if let Ok(d) = File::open(parent_dir(&self.dest)) {
            let _ = d.sync_all();
        }
        Ok(())
    }

    /// Removes the temporary; the destination stays as it was.
    pub fn discard(mut self) {
        self.done = true;
        let _ = fs::remove_file(&self.tmp);
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if !self.done {
            // Neither committed nor discarded: an unexpected exit. Keep the prefix and say
            // where it is.
            tracing::warn!(path = %self.tmp.display(), dest = %self.dest.display(),
                "output left under its temporary name");
        }
    }
}

/// Name of the list of files a run wrote into its output folder.
pub const MANIFEST: &str = "manifest.json";

/// An output folder written as a whole: a run writes into a fresh staging folder inside it,
/// and [`StagingDir::commit`] moves the files into place, removes the files of the previous
/// run (listed in its [`MANIFEST`]) that this run did not write, and writes the new manifest
/// last. A run that fails before the commit leaves the folder as it was; nothing ever leaves
/// one run's files beside another's. Files p3d did not write are never touched.
#[derive(Debug)]
pub struct StagingDir {
    dir: PathBuf,
    tmp: PathBuf,
    done: bool,
}

impl StagingDir {
    /// Creates `dir` if needed and a staging folder inside it.
    pub fn create(dir: &Path) -> std::io::Result<StagingDir> {
        fs::create_dir_all(dir)?;
        let unique = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".p3d-staging-{}-{unique}", std::process::id()));
        fs::create_dir(&tmp)?;
        Ok(StagingDir {
            dir: dir.to_path_buf(),
            tmp,
            done: false,
        })
    }

    /// Where the run writes.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// `p` (inside the staging folder) as it will be named after the commit.
    pub fn final_path(&self, p: &Path) -> PathBuf {
        match p.strip_prefix(&self.tmp) {
            Ok(rel) => self.dir.join(rel),
            Err(_) => p.to_path_buf(),
        }
    }

    /// Moves the run's files into place (see the type's documentation); returns them,
    /// relative to the folder.
    pub fn commit(mut self, written_by: &str) -> std::io::Result<Vec<PathBuf>> {
        self.done = true;
        let mut files = Vec::new();
        collect_files(&self.tmp, Path::new(""), &mut files)?;
        files.sort();
        for old in previous_manifest(&self.dir) {
            if files.contains(&old) {
                continue;
            }
            let p = self.dir.join(&old);
            if p.is_file() {
                fs::remove_file(&p)?;
                // Folders the previous run made (one per method) go when they are empty.
                let mut d = p.parent();
                while let Some(parent) = d.filter(|d| *d != self.dir && d.starts_with(&self.dir)) {
                    if fs::remove_dir(parent).is_err() {
                        break;
                    }
                    d = parent.parent();
                }
            }
        }
        for rel in &files {
            let to = self.dir.join(rel);
            if let Some(parent) = to.parent() {
                fs::create_dir_all(parent)?;
            }
            fs::rename(self.tmp.join(rel), &to)?;
        }
        let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
        let manifest = serde_json::json!({ "written_by": written_by, "files": names });
        write_atomic(
            &self.dir.join(MANIFEST),
            format!("{manifest:#}\n").as_bytes(),
        )?;
        let _ = fs::remove_dir_all(&self.tmp);
        Ok(files)
    }
}

impl Drop for StagingDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = fs::remove_dir_all(&self.tmp);
        }
    }
}

fn collect_files(root: &Path, rel: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for e in fs::read_dir(root.join(rel))? {
        let e = e?;
        let r = rel.join(e.file_name());
        if e.file_type()?.is_dir() {
            collect_files(root, &r, out)?;
        } else {
            out.push(r);
        }
    }
    Ok(())
}

/// The relative paths the previous run's manifest lists; only plain relative paths inside
/// the folder count, so an edited manifest cannot make p3d delete anything else.
fn previous_manifest(dir: &Path) -> Vec<PathBuf> {
    let Ok(text) = read_text_bounded(&dir.join(MANIFEST), MAX_TEXT_BYTES) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    v.get("files")
        .and_then(|f| f.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str())
                .map(PathBuf::from)
                .filter(|p| {
                    p.components()
                        .all(|c| matches!(c, std::path::Component::Normal(_)))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Makes sure `dir` exists and a file can be created in it, before a long run writes there.
pub fn check_writable_dir(dir: &Path) -> std::io::Result<()> {
    fs::create_dir_all(dir)?;
    let probe = temp_beside(&dir.join("probe"), "probe");
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    fs::remove_file(&probe)
}

#[cfg(test)]
mod tests {
    use std::io::Write;
    #[test]
    fn replaces_atomically_and_cleans_up() {
        let dir = std::env::temp_dir().join(format!("p3d-fsutil-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        super::write_atomic(&p, b"one").unwrap();
        super::write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        assert!(super::write_atomic(&dir.join("no/such/dir/x"), b"x").is_err());
    }

    #[test]
    fn staged_files_keep_the_old_file_until_committed() {
        let dir = std::env::temp_dir().join(format!("p3d-fsutil-staged-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let dest = dir.join("rec.jsonl");
        std::fs::write(&dest, b"old run").unwrap();
        let (staged, mut f) = super::StagedFile::create(&dest).unwrap();
        f.write_all(b"new run").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"old run");
        assert_eq!(std::fs::read(staged.temp_path()).unwrap(), b"new run");
        staged.discard();
        assert_eq!(std::fs::read(&dest).unwrap(), b"old run");
        let (staged, mut f) = super::StagedFile::create(&dest).unwrap();
        f.write_all(b"new run").unwrap();
        drop(f);
        staged.commit().unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"new run");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporaries left");
        assert!(
            super::StagedFile::create(&dir).is_err(),
            "a folder is not a file"
        );
        assert!(super::StagedFile::create(&dir.join("no/such/x")).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn staging_dirs_swap_whole_runs_and_keep_foreign_files() {
        let dir = std::env::temp_dir().join(format!("p3d-fsutil-swap-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
        let run = |files: &[&str], commit: bool| {
            let st = super::StagingDir::create(&dir).unwrap();
            for f in files {
                let p = st.path().join(f);
                std::fs::create_dir_all(p.parent().unwrap()).unwrap();
                std::fs::write(&p, f.as_bytes()).unwrap();
            }
            if commit {
                st.commit("test").unwrap();
            }
        };
        run(&["a/map.png", "b/map.png", "summary.json"], true);
        assert!(dir.join("a/map.png").exists() && dir.join("b/map.png").exists());
        run(&["map.png", "summary.json"], false);
        assert!(
            dir.join("a/map.png").exists(),
            "a failed run changes nothing"
        );
        assert!(!dir.join("map.png").exists());
        run(&["map.png", "summary.json"], true);
        assert!(
            !dir.join("a").exists() && !dir.join("b").exists(),
            "old run gone"
        );
        assert!(dir.join("map.png").exists() && dir.join("notes.txt").exists());
        let m = std::fs::read_to_string(dir.join(super::MANIFEST)).unwrap();
        assert!(m.contains("map.png") && !m.contains("a/map.png"), "{m}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(".p3d-staging"))
            .collect();
        assert!(left.is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn text_reads_drop_a_byte_order_mark_and_refuse_binary() {
        let dir = std::env::temp_dir().join(format!("p3d-fsutil-text-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.yaml");
        std::fs::write(&p, b"\xEF\xBB\xBFimage: m.pgm\n").unwrap();
        assert_eq!(super::read_text_bounded(&p, 100).unwrap(), "image: m.pgm\n");
        std::fs::write(&p, b"\x89PNG\x00\xff").unwrap();
        let e = super::read_text_bounded(&p, 100).unwrap_err();
        assert!(e.to_string().contains("not a text file"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
