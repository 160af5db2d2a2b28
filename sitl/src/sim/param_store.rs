//! Persisted user parameters: the values a ground station set that differ from the boot defaults,
//! in `<data-dir>/params.toml`, loaded at start and rewritten durably whenever the firmware says
//! a parameter changed. Like ArduPilot's eeprom.bin, `-w` wipes it.
//!
//! SIM_* parameters (the simulated world and injected faults) are never persisted: a fault
//! injected in one run must not greet the next one.
//!
//! Durability. [`ParamFile::write`] writes `params.toml.tmp` and fsyncs it, makes the current
//! `params.toml` the last good copy `params.toml.bak` (hard-linked, or copied where links are not
//! supported, under `params.toml.bak.tmp`, then renamed over the old copy), renames the new file
//! over `params.toml` and fsyncs the directory. `params.toml` is never absent: a crash (SIGKILL,
//! power loss) at any point leaves it whole, the old store or the new one. The loop sends a
//! PARAM_SET's PARAM_VALUE only once that write returned (`sim::param_writer`).
//!
//! Damage is never "no values". Every store ends in a line with the FNV-1a 64 checksum of what
//! precedes it ([`seal`]), so a 0-byte file, a file cut short (mid-number too) or one changed
//! bit is recognised. A damaged `params.toml` is moved aside to `params.toml.damaged`, the last
//! good copy `params.toml.bak` is loaded (and copied back into place), and the start says which
//! file was loaded and why; with no good copy either, the start stops with an error naming the
//! files (nothing is changed). A leftover `params.toml.tmp` (a save that never completed, whose
//! values were therefore never acknowledged) is removed with a notice.
//!
//! Inside a whole store, a single bad entry (unknown name, wrong type, out of range: another
//! firmware version's table) is skipped with a warning; unknown names are kept in the file; a
//! bad value of a known parameter is replaced the next time the store is written.

use firmware_core::params::{Group, Param, ParamDef, ParamKind, ParamStore};
use std::collections::BTreeMap;
use std::fmt;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// File name of the store inside the data directory.
pub const FILE_NAME: &str = "params.toml";
/// The last good copy (the store before the latest write).
pub const BACKUP_NAME: &str = "params.toml.bak";
/// A write in progress.
pub const TMP_NAME: &str = "params.toml.tmp";
/// The last good copy in progress.
pub const BACKUP_TMP_NAME: &str = "params.toml.bak.tmp";
/// Where a damaged store is moved when the last good copy is loaded instead.
pub const DAMAGED_NAME: &str = "params.toml.damaged";

const HEADER: &str = "\
# Parameters set over MAVLink that differ from the defaults (params/ and the vehicle model),
# loaded by `sitl run` at start. Written by the SITL (the last line checks the rest: a file that
# does not match it is treated as damaged); `sitl run -w` deletes it.
";

/// Start of the last line of every store; the 16 hex digits of [`fnv1a64`] follow.
const END_PREFIX: &str = "# end of store, fnv1a64 ";

/// FNV-1a, 64 bits: enough to tell a cut or damaged file from a whole one (not an adversary).
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// `body` with its end line (`body` ends in a newline or is empty).
pub fn seal(body: &str) -> String {
    format!("{body}{END_PREFIX}{:016x}\n", fnv1a64(body.as_bytes()))
}

/// Why a store file is not a whole store.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Damage {
    /// 0 bytes.
    Empty,
    /// No end line: cut short (or not written by the SITL).
    NoEndLine,
    /// The end line does not match the text before it.
    Checksum,
    /// Whole, but not TOML.
    NotToml(String),
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Damage::Empty => write!(f, "0 bytes"),
            Damage::NoEndLine => write!(f, "no end line: cut short, or not written by the SITL"),
            Damage::Checksum => write!(f, "its end line does not match its text"),
            Damage::NotToml(m) => write!(f, "not valid TOML: {m}"),
        }
    }
}

/// The body of a sealed store, or why it is damaged.
pub fn unseal(text: &str) -> Result<&str, Damage> {
    if text.is_empty() {
        return Err(Damage::Empty);
    }
    let without_nl = text.strip_suffix('\n').ok_or(Damage::NoEndLine)?;
    let start = without_nl.rfind('\n').map_or(0, |i| i + 1);
    let (body, last) = text.split_at(start);
    let hex = last
        .strip_prefix(END_PREFIX)
        .map(str::trim_end)
        .ok_or(Damage::NoEndLine)?;
    match u64::from_str_radix(hex, 16) {
        Ok(sum) if hex.len() == 16 && sum == fnv1a64(body.as_bytes()) => Ok(body),
        _ => Err(Damage::Checksum),
    }
}

/// The persisted store could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ParamFileError {
    /// A file exists but cannot be read (or moved).
    #[error("cannot use persisted parameters {path}: {source}; start with -w to wipe them")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The store is damaged and there is no good copy to load instead.
    #[error(
        "persisted parameters {path} are damaged ({why}); {backup}\n  \
         fix or remove the file, or start with -w to wipe the store (nothing was changed)"
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        why: Damage,
        /// What is wrong with the last good copy (or that there is none).
        backup: String,
    },
}

/// One entry read from the file, valid against the parameter table.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Parameter.
    pub param: Param,
    /// Value.
    pub value: f32,
}

/// Which file [`ParamFile::load`] read.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum Source {
    /// None existed: a fresh store.
    #[default]
    Fresh,
    /// `params.toml`.
    Store,
    /// `params.toml.bak`, the last good copy (the notices say why).
    Backup,
}

/// What [`ParamFile::load`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Loaded {
    /// Entries to apply, in file order (sorted by name).
    pub entries: Vec<Entry>,
    /// One line per skipped entry, naming the file, the entry and why.
    pub warnings: Vec<String>,
    /// What was repaired: a leftover temporary file removed, a damaged store moved aside.
    pub notices: Vec<String>,
    /// The file the entries came from.
    pub source: Source,
}

/// The store at `<data-dir>/params.toml`.
#[derive(Clone, Debug)]
pub struct ParamFile {
    path: PathBuf,
    baseline: ParamStore,
    foreign: BTreeMap<String, toml::Value>,
}

impl ParamFile {
    /// The store in `data_dir`; `baseline` is the parameter set at boot before any persisted
    /// value (defaults + params/ + vehicle model): only values that differ from it are written.
    pub fn new(data_dir: &Path, baseline: ParamStore) -> Self {
        Self {
            path: data_dir.join(FILE_NAME),
            baseline,
            foreign: BTreeMap::new(),
        }
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A sibling of the store (`BACKUP_NAME`, `TMP_NAME`, `DAMAGED_NAME`).
    pub fn sibling(&self, name: &str) -> PathBuf {
        self.path.with_file_name(name)
    }

    /// Delete the store, its last good copy, a damaged one moved aside and a leftover temporary
    /// file (`-w`); true if there was any.
    pub fn wipe(&self) -> io::Result<bool> {
        let mut any = false;
        for p in [
            self.path.clone(),
            self.sibling(BACKUP_NAME),
            self.sibling(TMP_NAME),
            self.sibling(BACKUP_TMP_NAME),
            self.sibling(DAMAGED_NAME),
        ] {
            any |= remove_if_present(&p)?;
        }
        Ok(any)
    }

    /// Read the store: `params.toml` if whole, else the last good copy (see the module doc);
    /// none at all is an empty store.
    pub fn load(&mut self) -> Result<Loaded, ParamFileError> {
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ParamFileError::Io { path, source }
        };
        let mut loaded = Loaded::default();
        let tmp = self.sibling(TMP_NAME);
        if tmp.exists() {
            fs::remove_file(&tmp).map_err(io_err(&tmp))?;
            loaded.notices.push(format!(
                "removed {}: a save that never completed (its values were never acknowledged)",
                tmp.display()
            ));
        }
        let backup_tmp = self.sibling(BACKUP_TMP_NAME);
        if backup_tmp.exists() {
            // A copy of the store as it still is: nothing is lost with it.
            fs::remove_file(&backup_tmp).map_err(io_err(&backup_tmp))?;
        }
        let backup = self.sibling(BACKUP_NAME);
        let table = match read_store(&self.path).map_err(io_err(&self.path))? {
            Some(Ok(t)) => {
                loaded.source = Source::Store;
                t
            }
            primary => match read_store(&backup).map_err(io_err(&backup))? {
                Some(Ok(t)) => {
                    let why = match primary {
                        Some(Err(damage)) => {
                            let aside = self.sibling(DAMAGED_NAME);
                            fs::rename(&self.path, &aside).map_err(io_err(&self.path))?;
                            format!(
                                "{} is damaged ({damage}), moved to {}",
                                self.path.display(),
                                aside.display()
                            )
                        }
                        _ => format!(
                            "{} is missing (a save was interrupted)",
                            self.path.display()
                        ),
                    };
                    // Put the good copy back in place, so the store is whole again.
                    let text = fs::read_to_string(&backup).map_err(io_err(&backup))?;
                    self.write(&text).map_err(io_err(&self.path))?;
                    loaded.notices.push(format!(
                        "{why}; loaded the last good copy {} (restored as {})",
                        backup.display(),
                        self.path.display()
                    ));
                    loaded.source = Source::Backup;
                    t
                }
                bad_backup => {
                    let backup_says = match &bad_backup {
                        None => format!("there is no last good copy {}", backup.display()),
                        Some(Err(d)) => format!(
                            "the last good copy {} is damaged too ({d})",
                            backup.display()
                        ),
                        Some(Ok(_)) => unreachable!(),
                    };
                    match primary {
                        Some(Err(why)) => {
                            return Err(ParamFileError::Damaged {
                                path: self.path.clone(),
                                why,
                                backup: backup_says,
                            })
                        }
                        _ => match bad_backup {
                            Some(Err(why)) => {
                                return Err(ParamFileError::Damaged {
                                    path: backup.clone(),
                                    why,
                                    backup: format!("{} is missing", self.path.display()),
                                })
                            }
                            _ => return Ok(loaded),
                        },
                    }
                }
            },
        };
        let from = if loaded.source == Source::Backup {
            backup
        } else {
            self.path.clone()
        };
        for (name, value) in table {
            let Some(param) = Param::from_name(&name) else {
                loaded.warnings.push(format!(
                    "{}: unknown parameter {name} skipped (kept in the file)",
                    from.display()
                ));
                self.foreign.insert(name, value);
                continue;
            };
            if !persisted(param) {
                loaded.warnings.push(format!(
                    "{}: {name} skipped: SIM_* parameters are not persisted",
                    from.display()
                ));
                continue;
            }
            match entry_value(param.def(), &value) {
                Ok(v) => loaded.entries.push(Entry { param, value: v }),
                Err(why) => loaded.warnings.push(format!(
                    "{}: {name} = {value} skipped: {why}",
                    from.display()
                )),
            }
        }
        Ok(loaded)
    }

    /// The file's text for `current`: every parameter whose value differs from the baseline,
    /// then the unknown names read at load, each sorted by name; sealed with its end line.
    pub fn render(&self, current: &ParamStore) -> String {
        let mut changed: Vec<(&str, String)> = Vec::new();
        for p in Param::ALL {
            let (now, base) = (current.get(p), self.baseline.get(p));
            if now.to_bits() != base.to_bits() && persisted(p) {
                changed.push((p.name(), format_value(p.def(), now)));
            }
        }
        changed.sort();
        let mut text = String::from(HEADER);
        for (name, value) in changed {
            text.push_str(&format!("{name} = {value}\n"));
        }
        if !self.foreign.is_empty() {
            text.push_str("\n# Not parameters of this firmware; kept as found.\n");
            let foreign: toml::Table = self.foreign.clone().into_iter().collect();
            text.push_str(&toml::to_string(&foreign).unwrap_or_default());
        }
        seal(&text)
    }

    /// Write the store for `current` durably ([`Self::render`], then [`Self::write`]).
    pub fn save(&self, current: &ParamStore) -> io::Result<()> {
        self.write(&self.render(current))
    }

    /// Write `text` (a rendered store) durably: the temporary file beside it, fsync, the current
    /// store linked (or copied) as the last good copy, the new one renamed over the store, fsync
    /// of the directory. When this returns Ok the text survives a crash (SIGKILL or power loss);
    /// at no point is the store missing.
    pub fn write(&self, text: &str) -> io::Result<()> {
        write_durably(&self.path, text)
    }
}

/// The durable write of [`ParamFile::write`] for any store at `path` (its siblings are `path`
/// plus `.tmp`, `.bak`, `.bak.tmp`: for `params.toml` exactly [`TMP_NAME`], [`BACKUP_NAME`],
/// [`BACKUP_TMP_NAME`]); the plan stores (`sim::plan_store`) share it.
pub fn write_durably(path: &Path, text: &str) -> io::Result<()> {
    let sibling = |suffix: &str| {
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(suffix);
        path.with_file_name(name)
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(dir)?;
    let tmp = sibling(".tmp");
    {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
    }
    if path.exists() {
        let copy = sibling(".bak.tmp");
        remove_if_present(&copy)?;
        if fs::hard_link(path, &copy).is_err() {
            fs::copy(path, &copy)?;
            fs::File::open(&copy)?.sync_all()?;
        }
        fs::rename(&copy, sibling(".bak"))?;
    }
    // rename(2) replaces the store atomically: the old one or the new one, never none.
    fs::rename(&tmp, path)?;
    // Make the renames durable; not every platform can open a directory.
    if let Ok(d) = fs::File::open(dir) {
        d.sync_all()?;
    }
    Ok(())
}

/// Delete `p` if it is there; true if it was.
pub fn remove_if_present(p: &Path) -> io::Result<bool> {
    match fs::remove_file(p) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e),
    }
}

/// A store file: None when absent, else its table or why it is damaged.
pub fn read_store(path: &Path) -> io::Result<Option<Result<toml::Table, Damage>>> {
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) if e.kind() == io::ErrorKind::InvalidData => {
            return Ok(Some(Err(Damage::NotToml(String::from("not UTF-8")))))
        }
        Err(e) => return Err(e),
    };
    Ok(Some(parse_store(&text)))
}

/// The table of a store's text, or why it is damaged (pure: what [`ParamFile::load`] reads each
/// file with; a fuzz target can call it directly).
pub fn parse_store(text: &str) -> Result<toml::Table, Damage> {
    unseal(text).and_then(|body| {
        body.parse::<toml::Table>()
            .map_err(|e| Damage::NotToml(e.to_string().trim_end().replace('\n', " ")))
    })
}

/// Whether a parameter belongs in the store (everything but the SIM_* group).
pub fn persisted(p: Param) -> bool {
    p.group() != Group::Sim
}

fn entry_value(def: &ParamDef, value: &toml::Value) -> Result<f32, String> {
    let v = match value {
        toml::Value::Float(f) => *f as f32,
        toml::Value::Integer(i) => *i as f32,
        toml::Value::Boolean(b) if def.kind == ParamKind::Int32 => f32::from(u8::from(*b)),
        other => return Err(format!("expected a number, found a {}", other.type_str())),
    };
    if def.accepts(v) {
        Ok(v)
    } else {
        Err(format!(
            "outside [{}, {}]{}",
            def.min,
            def.max,
            if def.kind == ParamKind::Int32 {
                " or not a whole number"
            } else {
                ""
            }
        ))
    }
}

/// TOML text of a value: whole numbers for INT32, the shortest text that reads back as the same
/// f32 for REAL32.
fn format_value(def: &ParamDef, v: f32) -> String {
    match def.kind {
        ParamKind::Int32 => format!("{}", v as i64),
        ParamKind::Real32 => format!("{v:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real_def() -> Option<(usize, &'static ParamDef)> {
        firmware_core::params::TABLE
            .iter()
            .enumerate()
            .find(|(_, d)| d.kind == ParamKind::Real32 && d.min < d.max)
    }

    #[test]
    fn test_missing_file_is_empty_store() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = ParamFile::new(dir.path(), ParamStore::new());
        assert_eq!(f.load().unwrap(), Loaded::default());
        assert!(!f.wipe().unwrap());
    }

    #[test]
    fn test_broken_file_is_an_error_naming_it_and_left_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(FILE_NAME);
        fs::write(&path, "this is = = not toml\n").unwrap();
        let mut f = ParamFile::new(dir.path(), ParamStore::new());
        let err = f.load().unwrap_err().to_string();
        assert!(err.contains(&path.display().to_string()), "{err}");
        assert!(err.contains("-w"), "{err}");
        assert_eq!(fs::read_to_string(&path).unwrap(), "this is = = not toml\n");
    }

    #[test]
    fn test_unknown_and_mistyped_entries_are_skipped_with_warnings() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(
            dir.path().join(FILE_NAME),
            seal("NO_SUCH_PARAM_X = 1.0\nANOTHER_ONE = \"text\"\n"),
        )
        .unwrap();
        let mut f = ParamFile::new(dir.path(), ParamStore::new());
        let loaded = f.load().unwrap();
        assert!(loaded.entries.is_empty());
        assert_eq!(loaded.warnings.len(), 2, "{:?}", loaded.warnings);
        assert!(loaded.warnings.iter().all(|w| w.contains(FILE_NAME)));
        // Unknown names survive a rewrite.
        let text = f.render(&ParamStore::new());
        assert!(text.contains("NO_SUCH_PARAM_X = 1.0"), "{text}");
    }

    #[test]
    fn test_out_of_range_entry_is_skipped() {
        let Some((_, def)) = real_def() else { return };
        let dir = tempfile::tempdir().unwrap();
        let too_big = if def.max < f32::MAX / 4.0 {
            def.max as f64 * 2.0 + 1.0
        } else {
            f64::MAX
        };
        fs::write(
            dir.path().join(FILE_NAME),
            seal(&format!("{} = {too_big:?}\n", def.name)),
        )
        .unwrap();
        let mut f = ParamFile::new(dir.path(), ParamStore::new());
        let loaded = f.load().unwrap();
        assert!(loaded.entries.is_empty());
        assert_eq!(loaded.warnings.len(), 1);
        assert!(loaded.warnings[0].contains(def.name));
    }

    #[test]
    fn test_save_load_round_trip_only_changed_values() {
        let dir = tempfile::tempdir().unwrap();
        let baseline = ParamStore::new();
        let mut current = baseline.clone();
        let mut expected = Vec::new();
        for (i, p) in Param::ALL.into_iter().enumerate() {
            let def = p.def();
            // A value inside the range that differs from the default, for every other entry.
            if i % 2 == 1 || def.min == def.max || !persisted(p) {
                continue;
            }
            let v = if def.kind == ParamKind::Int32 {
                if def.default < def.max {
                    def.default + 1.0
                } else {
                    def.default - 1.0
                }
            } else {
                def.min + (def.max - def.min) * 0.3137
            };
            if v.to_bits() != def.default.to_bits() && current.set(p, v).is_ok() {
                expected.push(Entry { param: p, value: v });
            }
        }
        let f = ParamFile::new(dir.path().join("nested").as_path(), baseline.clone());
        f.save(&current).unwrap();
        assert!(!dir.path().join("nested/params.toml.tmp").exists());
        let mut again = ParamFile::new(dir.path().join("nested").as_path(), baseline);
        let loaded = again.load().unwrap();
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        expected.sort_by(|a, b| a.param.name().cmp(b.param.name()));
        // Bit-exact: the text form reads back as the same f32.
        assert_eq!(loaded.entries, expected);
        assert!(f.wipe().unwrap());
        assert!(!f.path().exists());
    }

    #[test]
    fn test_sim_parameters_are_never_persisted() {
        let Some(p) = Group::Sim
            .params()
            .find(|p| p.def().kind == ParamKind::Real32 && p.def().min < p.def().max)
        else {
            return;
        };
        let def = p.def();
        let dir = tempfile::tempdir().unwrap();
        let mut current = ParamStore::new();
        let v = def.min + (def.max - def.min) * 0.5;
        current.set(p, v).unwrap();
        let f = ParamFile::new(dir.path(), ParamStore::new());
        assert!(!f.render(&current).contains(def.name));
        fs::write(f.path(), seal(&format!("{} = {v:?}\n", def.name))).unwrap();
        let mut again = ParamFile::new(dir.path(), ParamStore::new());
        let loaded = again.load().unwrap();
        assert!(loaded.entries.is_empty());
        assert_eq!(loaded.warnings.len(), 1);
        assert!(!again.render(&current).contains(def.name));
    }

    /// A store whose one entry is MIS_CEILING = 45.5 (differs from the default 50).
    fn ceiling_store(dir: &Path) -> ParamFile {
        let f = ParamFile::new(dir, ParamStore::new());
        let mut current = ParamStore::new();
        current.set(Param::MIS_CEILING, 45.5).unwrap();
        f.save(&current).unwrap();
        f
    }

    fn values(loaded: &Loaded) -> Vec<(Param, f32)> {
        loaded.entries.iter().map(|e| (e.param, e.value)).collect()
    }

    #[test]
    fn test_seal_detects_empty_cut_and_changed_text() {
        let text = seal("A = 1.5\nB = 2\n");
        assert_eq!(unseal(&text), Ok("A = 1.5\nB = 2\n"));
        assert_eq!(unseal(""), Err(Damage::Empty));
        // Cut anywhere, mid-number too, the end line is gone or wrong.
        for cut in 1..text.len() {
            assert!(
                unseal(&text[..cut]).is_err(),
                "cut at {cut}: {:?}",
                &text[..cut]
            );
        }
        let flipped = text.replace("1.5", "1.6");
        assert_eq!(unseal(&flipped), Err(Damage::Checksum));
        // A file written by hand has no end line.
        assert_eq!(unseal("A = 1.5\n"), Err(Damage::NoEndLine));
    }

    #[test]
    fn test_write_keeps_the_previous_store_as_the_last_good_copy() {
        let dir = tempfile::tempdir().unwrap();
        let f = ceiling_store(dir.path());
        let first = fs::read_to_string(f.path()).unwrap();
        let ino = |p: &Path| std::os::unix::fs::MetadataExt::ino(&fs::metadata(p).unwrap());
        let first_inode = ino(f.path());
        let mut current = ParamStore::new();
        current.set(Param::MIS_CEILING, 40.0).unwrap();
        f.save(&current).unwrap();
        assert_eq!(fs::read_to_string(f.sibling(BACKUP_NAME)).unwrap(), first);
        assert!(fs::read_to_string(f.path())
            .unwrap()
            .contains("MIS_CEILING = 40.0"));
        // The new store replaced the old by rename (so the store was never absent), and the
        // old file itself became the last good copy; nothing is left over.
        assert_ne!(ino(f.path()), first_inode);
        assert_eq!(ino(&f.sibling(BACKUP_NAME)), first_inode);
        assert!(!f.sibling(TMP_NAME).exists() && !f.sibling(BACKUP_TMP_NAME).exists());
        // A copy left by a crash is removed at load, silently: the store itself is whole.
        fs::write(f.sibling(BACKUP_TMP_NAME), "partial").unwrap();
        let loaded = ParamFile::new(dir.path(), ParamStore::new())
            .load()
            .unwrap();
        assert_eq!(loaded.source, Source::Store);
        assert_eq!(values(&loaded), [(Param::MIS_CEILING, 40.0)]);
        assert!(loaded.notices.is_empty(), "{:?}", loaded.notices);
        assert!(!f.sibling(BACKUP_TMP_NAME).exists());
    }

    #[test]
    fn test_damaged_store_loads_the_last_good_copy_and_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let f = ceiling_store(dir.path());
        let good = fs::read_to_string(f.path()).unwrap();
        // A later value, whose file is then damaged: 0 bytes, or cut mid-number ("MIS_CEILING
        // = 4"), which is valid TOML and would load the wrong value without the end line.
        let mut current = ParamStore::new();
        current.set(Param::MIS_CEILING, 40.0).unwrap();
        f.save(&current).unwrap();
        let newer = fs::read_to_string(f.path()).unwrap();
        let cut = &newer[..newer.find("40.0").unwrap() + 1];
        for damaged in ["", cut] {
            fs::write(f.path(), damaged).unwrap();
            fs::write(f.sibling(BACKUP_NAME), &good).unwrap();
            let mut again = ParamFile::new(dir.path(), ParamStore::new());
            let loaded = again.load().unwrap();
            // THEN the last good copy is loaded, said, the damaged file kept aside, the store
            // whole again
            assert_eq!(loaded.source, Source::Backup);
            assert_eq!(values(&loaded), [(Param::MIS_CEILING, 45.5)]);
            let notice = loaded.notices.join("\n");
            assert!(
                notice.contains("is damaged") && notice.contains(BACKUP_NAME),
                "{notice}"
            );
            assert_eq!(
                fs::read_to_string(f.sibling(DAMAGED_NAME)).unwrap(),
                damaged
            );
            assert_eq!(fs::read_to_string(f.path()).unwrap(), good);
        }
    }

    #[test]
    fn test_damaged_store_without_a_good_copy_refuses_naming_both() {
        let dir = tempfile::tempdir().unwrap();
        let f = ParamFile::new(dir.path(), ParamStore::new());
        for (store, backup) in [("", None), ("MIS_CEILING = 4", Some("MIS_CEILING = 4"))] {
            fs::write(f.path(), store).unwrap();
            if let Some(b) = backup {
                fs::write(f.sibling(BACKUP_NAME), b).unwrap();
            }
            let err = ParamFile::new(dir.path(), ParamStore::new())
                .load()
                .unwrap_err()
                .to_string();
            assert!(err.contains(&f.path().display().to_string()), "{err}");
            assert!(err.contains(BACKUP_NAME) && err.contains("-w"), "{err}");
            // Nothing changed.
            assert_eq!(fs::read_to_string(f.path()).unwrap(), store);
        }
    }

    #[test]
    fn test_leftover_temporary_file_removed_with_a_notice() {
        let dir = tempfile::tempdir().unwrap();
        let f = ceiling_store(dir.path());
        fs::write(f.sibling(TMP_NAME), "MIS_CEILING = 3").unwrap();
        let mut again = ParamFile::new(dir.path(), ParamStore::new());
        let loaded = again.load().unwrap();
        assert_eq!(loaded.source, Source::Store);
        assert_eq!(values(&loaded), [(Param::MIS_CEILING, 45.5)]);
        assert!(loaded.notices[0].contains(TMP_NAME), "{:?}", loaded.notices);
        assert!(!f.sibling(TMP_NAME).exists());
        // No store beside the last good copy and a new file (deleted by hand, or so left by an
        // interrupted save of an earlier version, which renamed the store away first).
        fs::rename(f.path(), f.sibling(BACKUP_NAME)).unwrap();
        fs::write(f.sibling(TMP_NAME), "x").unwrap();
        let loaded = ParamFile::new(dir.path(), ParamStore::new())
            .load()
            .unwrap();
        assert_eq!(loaded.source, Source::Backup);
        assert_eq!(values(&loaded), [(Param::MIS_CEILING, 45.5)]);
        assert!(f.path().exists() && !f.sibling(TMP_NAME).exists());
    }

    #[test]
    fn test_wipe_removes_every_file_of_the_store() {
        let dir = tempfile::tempdir().unwrap();
        let f = ceiling_store(dir.path());
        f.save(&ParamStore::new()).unwrap();
        fs::write(f.sibling(TMP_NAME), "x").unwrap();
        fs::write(f.sibling(DAMAGED_NAME), "x").unwrap();
        assert!(f.wipe().unwrap());
        for n in [FILE_NAME, BACKUP_NAME, TMP_NAME, DAMAGED_NAME] {
            assert!(!f.sibling(n).exists(), "{n}");
        }
        assert!(!f.wipe().unwrap());
    }

    #[test]
    fn test_f32_text_round_trips_exactly() {
        for v in [
            0.1f32,
            1.0,
            -2.5e-7,
            3.4e38,
            f32::MIN_POSITIVE,
            123456.79,
            0.3137,
        ] {
            let text = format!("X = {v:?}\n");
            let t: toml::Table = text.parse().unwrap();
            let back = t["X"].as_float().unwrap() as f32;
            assert_eq!(back.to_bits(), v.to_bits(), "{text}");
        }
    }
}
