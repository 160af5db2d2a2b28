//! Bounds on a data directory's logs, so that a SITL left up all day never fills the disk its
//! durable state needs (issue 22). A run is one `<stamp>.tlog` + `<stamp>.csv` pair in the log
//! directory. At start and while running, the oldest runs are removed (never the current one)
//! until at most `--log-max-runs` remain and they take at most `--log-max-mb` together
//! ([`prune`]); if the current run alone reaches 90 % of the size bound (the writes until the
//! next check must still fit), or the file system's free space
//! falls below `--log-min-free-mb`, the run stops writing its logs (the runner says so). The
//! stores (parameters, plans, signing key) are a few kB each, so stopping the logs at that free
//! space keeps the room their saves need: the reserve is the log threshold itself, not a
//! pre-allocated file.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogBounds {
    /// Most runs kept, the current one included.
    pub max_runs: usize,
    /// Most bytes all runs take together.
    pub max_bytes: u64,
    /// The run stops writing its logs below this much free space.
    pub min_free_bytes: u64,
}

/// One run's files.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Run {
    stem: String,
    files: Vec<PathBuf>,
    bytes: u64,
    modified: SystemTime,
}

/// The runs in `dir` (pairs of `<stem>.tlog` / `<stem>.csv`), oldest first.
fn runs(dir: &Path) -> io::Result<Vec<Run>> {
    let mut out: Vec<Run> = Vec::new();
    for e in fs::read_dir(dir)? {
        let e = e?;
        let path = e.path();
        let (Some(stem), Some(ext)) = (path.file_stem(), path.extension()) else {
            continue;
        };
        if ext != "tlog" && ext != "csv" {
            continue;
        }
        let Ok(meta) = e.metadata() else { continue };
        if !meta.is_file() {
            continue;
        }
        let stem = stem.to_string_lossy().into_owned();
        let modified = meta.modified().unwrap_or(SystemTime::UNIX_EPOCH);
        match out.iter_mut().find(|r| r.stem == stem) {
            Some(r) => {
                r.files.push(path);
                r.bytes += meta.len();
                r.modified = r.modified.min(modified);
            }
            None => out.push(Run {
                stem,
                files: vec![path],
                bytes: meta.len(),
                modified,
            }),
        }
    }
    out.sort_by(|a, b| a.modified.cmp(&b.modified).then(a.stem.cmp(&b.stem)));
    Ok(out)
}

/// What [`prune`] found and did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Pruned {
    /// Runs removed, oldest first (their stems).
    pub removed: Vec<String>,
    /// Bytes freed.
    pub freed_bytes: u64,
    /// Runs left, the current one included.
    pub runs_left: usize,
    /// Bytes the runs left take.
    pub bytes_left: u64,
    /// Bytes of the current run.
    pub current_bytes: u64,
}

/// Remove the oldest runs of `dir` until the bounds hold, never the run `current` (its stem).
pub fn prune(dir: &Path, bounds: &LogBounds, current: &str) -> io::Result<Pruned> {
    let all = runs(dir)?;
    let mut out = Pruned {
        runs_left: all.len(),
        bytes_left: all.iter().map(|r| r.bytes).sum(),
        current_bytes: all
            .iter()
            .find(|r| r.stem == current)
            .map_or(0, |r| r.bytes),
        ..Pruned::default()
    };
    for r in all.iter().filter(|r| r.stem != current) {
        if out.runs_left <= bounds.max_runs.max(1) && out.bytes_left <= bounds.max_bytes {
            break;
        }
        for f in &r.files {
            match fs::remove_file(f) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
        out.removed.push(r.stem.clone());
        out.freed_bytes += r.bytes;
        out.runs_left -= 1;
        out.bytes_left -= r.bytes;
    }
    Ok(out)
}

/// Free space of the file system holding `dir`, for an unprivileged user [bytes].
pub fn free_bytes(dir: &Path) -> io::Result<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes())
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e))?;
    // SAFETY: `c` is a valid NUL-terminated path; `st` is written by statvfs before it is read.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(st.f_bavail.saturating_mul(st.f_frsize))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(dir: &Path, stem: &str, bytes: usize) {
        fs::write(dir.join(format!("{stem}.tlog")), vec![0u8; bytes]).unwrap();
        fs::write(dir.join(format!("{stem}.csv")), vec![0u8; bytes]).unwrap();
        // Distinct modification times, oldest first.
        std::thread::sleep(std::time::Duration::from_millis(5));
    }

    #[test]
    fn test_oldest_runs_go_first_never_the_current_one() {
        let dir = tempfile::tempdir().unwrap();
        for s in ["a", "b", "c", "d"] {
            run(dir.path(), s, 100);
        }
        fs::write(dir.path().join("notes.txt"), "kept").unwrap();
        // GIVEN at most 2 runs: THEN the two oldest go
        let b = LogBounds {
            max_runs: 2,
            max_bytes: u64::MAX,
            min_free_bytes: 0,
        };
        let p = prune(dir.path(), &b, "d").unwrap();
        assert_eq!(p.removed, ["a", "b"]);
        assert_eq!((p.runs_left, p.bytes_left, p.current_bytes), (2, 400, 200));
        // GIVEN at most 300 bytes: THEN c goes, the current run stays even when too big
        let b = LogBounds {
            max_runs: 10,
            max_bytes: 100,
            ..b
        };
        let p = prune(dir.path(), &b, "d").unwrap();
        assert_eq!(p.removed, ["c"]);
        assert_eq!(p.bytes_left, 200);
        assert!(dir.path().join("d.csv").exists() && dir.path().join("notes.txt").exists());
    }

    #[test]
    fn test_free_space_is_known() {
        let dir = tempfile::tempdir().unwrap();
        assert!(free_bytes(dir.path()).unwrap() > 0);
        assert!(free_bytes(&dir.path().join("absent")).is_err());
    }
}
