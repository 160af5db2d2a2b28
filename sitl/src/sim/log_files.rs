//! The host's side of the log-download protocol (`firmware_core::link::log_protocol`): the
//! run's tlogs in the log directory, listed oldest first (their names are UTC stamps) and read
//! by range. The firmware runs the protocol; this only lists and reads files, as a flight
//! controller's SD card driver would.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use firmware_core::link::log_protocol::{LogInfo, MAX_LOGS};

/// The tlogs of one directory, as last listed.
#[derive(Debug, Clone)]
pub struct LogFiles {
    dir: PathBuf,
    listed: Vec<PathBuf>,
}

impl LogFiles {
    /// The tlogs in `dir`.
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            listed: Vec::new(),
        }
    }

    /// List the `*.tlog` files now, oldest first (the newest [`MAX_LOGS`]); an unreadable
    /// directory lists none (warned).
    pub fn list(&mut self) -> Vec<LogInfo> {
        let mut paths: Vec<PathBuf> = match std::fs::read_dir(&self.dir) {
            Ok(rd) => rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "tlog"))
                .collect(),
            Err(e) => {
                tracing::warn!("log download: cannot list {}: {e}", self.dir.display());
                Vec::new()
            }
        };
        paths.sort();
        let skip = paths.len().saturating_sub(MAX_LOGS);
        self.listed = paths.split_off(skip);
        self.listed
            .iter()
            .map(|p| {
                let meta = std::fs::metadata(p).ok();
                let size = meta.as_ref().map_or(0, |m| m.len());
                let time = meta
                    .and_then(|m| m.modified().ok())
                    .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                    .map_or(0, |d| d.as_secs());
                LogInfo {
                    size_bytes: u32::try_from(size).unwrap_or(u32::MAX),
                    time_utc_s: u32::try_from(time).unwrap_or(0),
                }
            })
            .collect()
    }

    /// Up to `len` bytes of listed log `id` from `ofs` (fewer at its end); None if there is no
    /// such log or it cannot be read (warned).
    pub fn read(&self, id: u16, ofs: u32, len: u32) -> Option<Vec<u8>> {
        let path = self.listed.get(id as usize)?;
        let r = (|| {
            let mut f = File::open(path)?;
            f.seek(SeekFrom::Start(u64::from(ofs)))?;
            let mut buf = Vec::with_capacity(len as usize);
            f.take(u64::from(len)).read_to_end(&mut buf)?;
            Ok::<_, std::io::Error>(buf)
        })();
        match r {
            Ok(b) => Some(b),
            Err(e) => {
                tracing::warn!("log download: cannot read {}: {e}", path.display());
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_lists_tlogs_oldest_first_and_reads_ranges() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("20240102-000000.tlog"), b"second").unwrap();
        std::fs::write(dir.path().join("20240101-000000.tlog"), b"first log").unwrap();
        std::fs::write(dir.path().join("20240101-000000.csv"), b"not a log").unwrap();
        let mut logs = LogFiles::new(dir.path());
        let l = logs.list();
        assert_eq!(l.iter().map(|i| i.size_bytes).collect::<Vec<_>>(), [9, 6]);
        assert_eq!(logs.read(0, 6, 100).unwrap(), b"log");
        assert_eq!(logs.read(1, 0, 3).unwrap(), b"sec");
        assert_eq!(logs.read(1, 50, 3).unwrap(), b"");
        assert_eq!(logs.read(2, 0, 3), None);
    }
}
