//! The persisted MAVLink 2 signing state: the firmware's record (secret key, timestamp, the
//! streams it saw; [`firmware_core::link::signing`]) in `<data-dir>/signing.bin`, owner-only
//! (0600), written atomically whenever the firmware says it is due (key changed, or every 10 s of
//! timestamp) and at exit, deleted when signing is turned off. `--signing-key-file` provisions a
//! key at start; `--clear-signing-key` and `-w` delete the file.
//!
//! The key is never printed or logged: messages name the file, never its contents. A file that
//! cannot be read back stops the start: running unsigned would open a vehicle its owner guarded.

use firmware_core::autopilot::Autopilot;
use firmware_core::link::signing::{RecordError, KEY_LEN};
use std::fs::{self, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// File name of the state inside the data directory.
pub const FILE_NAME: &str = "signing.bin";
/// Permissions of the file: owner read and write only.
#[cfg(unix)]
const OWNER_ONLY: u32 = 0o600;

/// The state file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SigningFileError {
    /// The file exists but cannot be read.
    #[error("cannot read the signing state {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The firmware refused the record.
    #[error(
        "the signing state {path} is damaged ({why:?}); the vehicle does not start unguarded: \
         restore the file, or start with --clear-signing-key (or -w) to turn signing off"
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What the firmware found.
        why: RecordError,
    },
    /// The key file given with --signing-key-file is unusable.
    #[error("--signing-key-file {path}: {why}")]
    KeyFile {
        /// The file.
        path: PathBuf,
        /// Why (never its contents).
        why: String,
    },
}

/// `<data-dir>/signing.bin`.
#[derive(Clone, Debug)]
pub struct SigningFile {
    path: PathBuf,
}

impl SigningFile {
    /// The state file in `data_dir`.
    pub fn new(data_dir: &Path) -> Self {
        Self {
            path: data_dir.join(FILE_NAME),
        }
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn tmp_path(&self) -> PathBuf {
        self.path.with_extension("bin.tmp")
    }

    /// Delete the file (and a leftover temporary one); true if there was a file.
    pub fn clear(&self) -> io::Result<bool> {
        let _ = fs::remove_file(self.tmp_path());
        match fs::remove_file(&self.path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// The saved record, None when there is no file. A leftover temporary file (a write cut
    /// short: the file itself is whole, it is replaced by rename) is removed.
    pub fn load(&self) -> Result<Option<Vec<u8>>, SigningFileError> {
        let tmp = self.tmp_path();
        if tmp.exists() {
            tracing::warn!(
                "removing {}, left over from an interrupted save",
                tmp.display()
            );
            let _ = fs::remove_file(&tmp);
        }
        match fs::read(&self.path) {
            Ok(bytes) => {
                restrict(&self.path);
                Ok(Some(bytes))
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(SigningFileError::Read {
                path: self.path.clone(),
                source,
            }),
        }
    }

    /// Write `record` atomically (temporary file, owner-only, synced, renamed), or delete the
    /// file when `record` is None (signing off).
    pub fn store(&self, record: Option<&[u8]>) -> io::Result<()> {
        let Some(record) = record else {
            return self.clear().map(|_| ());
        };
        // A fresh data directory (a new --instance or --data-dir) does not exist yet.
        if let Some(dir) = self.path.parent() {
            fs::create_dir_all(dir)?;
        }
        let tmp = self.tmp_path();
        let mut opts = OpenOptions::new();
        opts.write(true).create(true).truncate(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            opts.mode(OWNER_ONLY);
        }
        let mut f = opts.open(&tmp)?;
        // A temporary file left by someone else keeps its mode on open: set it.
        restrict(&tmp);
        f.write_all(record)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, &self.path)?;
        if let Some(dir) = self.path.parent() {
            if let Ok(d) = fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

/// Make `path` owner-only (warned if it was not, or cannot be).
fn restrict(path: &Path) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let Ok(meta) = fs::metadata(path) else {
            return;
        };
        if meta.permissions().mode() & 0o777 != OWNER_ONLY {
            if let Err(e) = fs::set_permissions(path, fs::Permissions::from_mode(OWNER_ONLY)) {
                tracing::warn!("cannot make {} owner-only: {e}", path.display());
            }
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// The key in a key file: 64 hex digits (surrounding whitespace ignored; for a passphrase, as
/// MAVProxy's `signing setup` uses one, store its SHA-256: `printf %s PASS | sha256sum`). Errors
/// never quote the contents.
pub fn read_key_file(path: &Path) -> Result<[u8; KEY_LEN], SigningFileError> {
    let err = |why: String| SigningFileError::KeyFile {
        path: path.to_path_buf(),
        why,
    };
    let text = fs::read_to_string(path).map_err(|e| err(format!("cannot read it: {e}")))?;
    let hex = text.trim();
    if hex.len() != 2 * KEY_LEN || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(err(format!(
            "expected the key as {} hex digits, found {} characters (contents not shown)",
            2 * KEY_LEN,
            hex.chars().count()
        )));
    }
    let mut key = [0u8; KEY_LEN];
    for (i, k) in key.iter_mut().enumerate() {
        *k = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16)
            .map_err(|_| err("not hex (contents not shown)".into()))?;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        if let Ok(meta) = fs::metadata(path) {
            if meta.permissions().mode() & 0o077 != 0 {
                tracing::warn!(
                    "--signing-key-file {} can be read by other users; chmod 600 it",
                    path.display()
                );
            }
        }
    }
    Ok(key)
}

/// At start: clear the store (`clear`: -w or --clear-signing-key), restore the saved state,
/// then install the key of `key_file` if given (saved at once). Returns the line `sitl run`
/// prints about signing (never the key).
pub fn provision(
    autopilot: &mut Autopilot,
    store: &SigningFile,
    clear: bool,
    key_file: Option<&Path>,
) -> anyhow::Result<String> {
    use anyhow::Context;
    let mut cleared = false;
    if clear {
        cleared = store
            .clear()
            .with_context(|| format!("cannot delete {}", store.path().display()))?;
    }
    let mut from = None;
    if let Some(record) = store.load()? {
        autopilot
            .restore_signing(&record)
            .map_err(|why| SigningFileError::Damaged {
                path: store.path().to_path_buf(),
                why,
            })?;
        from = Some(format!(
            "key and timestamps from {}",
            store.path().display()
        ));
    }
    if let Some(path) = key_file {
        let key = read_key_file(path)?;
        if !autopilot.set_signing_key(&key) {
            anyhow::bail!(
                "--signing-key-file {}: a key of all zeros turns signing off; use \
                 --clear-signing-key for that",
                path.display()
            );
        }
        from = Some(format!("key from {}", path.display()));
    }
    if autopilot.take_signing_due() {
        store
            .store(autopilot.signing_record().as_ref().map(|r| &r[..]))
            .with_context(|| format!("cannot write {}", store.path().display()))?;
    }
    let cleared = if cleared {
        format!("; cleared {}", store.path().display())
    } else {
        String::new()
    };
    Ok(match from {
        Some(from) => format!("signing on ({from}){cleared}"),
        None => format!("signing off{cleared}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware_core::autopilot::BootConfig;

    fn autopilot() -> Autopilot {
        Autopilot::new(BootConfig {
            unix_time_at_boot_us: 1_700_000_000_000_000,
            ..BootConfig::new(1, 38.867, 121.531, 0.0)
        })
    }

    fn key_file(dir: &Path, text: &str) -> PathBuf {
        let p = dir.join("key.hex");
        fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn test_key_file_provisions_saves_owner_only_and_restores() {
        // GIVEN a key file and an empty data directory
        let dir = tempfile::tempdir().unwrap();
        let kf = key_file(dir.path(), &format!("{}\n", "ab".repeat(32)));
        let store = SigningFile::new(dir.path());
        // WHEN the vehicle starts with it
        let mut ap = autopilot();
        let line = provision(&mut ap, &store, false, Some(&kf)).unwrap();
        // THEN signing is on, the state is saved owner-only, and the line shows no key
        assert!(ap.signing_on());
        assert!(line.starts_with("signing on"), "{line}");
        assert!(!line.to_lowercase().contains("abab"), "{line}");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = fs::metadata(store.path()).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
        }
        // AND the next start restores it without the key file
        let mut again = autopilot();
        let line = provision(&mut again, &store, false, None).unwrap();
        assert!(again.signing_on(), "{line}");
        // AND clearing turns it off and deletes the file
        let mut cleared = autopilot();
        let line = provision(&mut cleared, &store, true, None).unwrap();
        assert!(!cleared.signing_on());
        assert!(line.starts_with("signing off; cleared"), "{line}");
        assert!(!store.path().exists());
    }

    #[test]
    fn test_key_file_on_a_data_directory_not_made_yet() {
        // GIVEN a data directory that does not exist (a new --instance or --data-dir)
        let dir = tempfile::tempdir().unwrap();
        let kf = key_file(dir.path(), &"cd".repeat(32));
        let data = dir.path().join("sitl-data").join("8");
        let store = SigningFile::new(&data);
        // WHEN the vehicle starts with a key file
        let mut ap = autopilot();
        let line = provision(&mut ap, &store, false, Some(&kf)).unwrap();
        // THEN the directory is made and the key stored in it
        assert!(ap.signing_on(), "{line}");
        assert!(store.path().exists());
        assert!(store.load().unwrap().is_some());
    }

    #[test]
    fn test_damaged_state_stops_the_start() {
        let dir = tempfile::tempdir().unwrap();
        let store = SigningFile::new(dir.path());
        fs::write(store.path(), b"not a record").unwrap();
        let mut ap = autopilot();
        let e = provision(&mut ap, &store, false, None).unwrap_err();
        assert!(e.to_string().contains("--clear-signing-key"), "{e}");
        assert!(!ap.signing_on());
        // The file is left as it was.
        assert_eq!(fs::read(store.path()).unwrap(), b"not a record");
    }

    #[test]
    fn test_bad_key_files_are_refused_without_quoting_them() {
        let dir = tempfile::tempdir().unwrap();
        for text in ["secret-passphrase", &"zz".repeat(32), &"00".repeat(32), ""] {
            let kf = key_file(dir.path(), text);
            let e = provision(
                &mut autopilot(),
                &SigningFile::new(dir.path()),
                false,
                Some(&kf),
            )
            .unwrap_err()
            .to_string();
            assert!(text.is_empty() || !e.contains(text), "{e}");
        }
    }

    #[test]
    fn test_store_none_deletes_and_leftover_tmp_is_removed() {
        let dir = tempfile::tempdir().unwrap();
        let store = SigningFile::new(dir.path());
        store.store(Some(b"x")).unwrap();
        fs::write(store.tmp_path(), b"half").unwrap();
        assert_eq!(store.load().unwrap().as_deref(), Some(&b"x"[..]));
        assert!(!store.tmp_path().exists());
        store.store(None).unwrap();
        assert!(store.load().unwrap().is_none());
    }
}
