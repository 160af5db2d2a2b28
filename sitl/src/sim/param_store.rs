//! Persisted user parameters: the values a ground station set that differ from the boot defaults,
//! in `<data-dir>/params.toml`, loaded at start and rewritten atomically when the firmware says a
//! parameter changed. Like ArduPilot's eeprom.bin, `-w` wipes it.
//!
//! SIM_* parameters (the simulated world and injected faults) are never persisted: a fault
//! injected in one run must not greet the next one.
//!
//! Bad input loses nothing: a file that is not TOML stops the start with an error naming it (the
//! file is left as it is); a single bad entry (unknown name, wrong type, out of range) is skipped
//! with a warning. Unknown names are kept in the file (they may belong to another firmware
//! version); a bad value of a known parameter is replaced the next time the store is written.

use firmware_core::params::{Group, Param, ParamDef, ParamKind, ParamStore};
use std::collections::BTreeMap;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// File name of the store inside the data directory.
pub const FILE_NAME: &str = "params.toml";

const HEADER: &str = "\
# Parameters set over MAVLink that differ from the defaults (params/ and the vehicle model),
# loaded by `sitl run` at start. Written atomically by the SITL; `sitl run -w` deletes it.
";

/// The persisted store could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ParamFileError {
    /// The file exists but cannot be read.
    #[error("cannot read persisted parameters {path}: {source}; start with -w to wipe them")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The file is not valid TOML.
    #[error(
        "persisted parameters {path} are not valid TOML: {message}\n  \
         fix the file, or start with -w to wipe it (the file was not changed)"
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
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

/// What [`ParamFile::load`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Loaded {
    /// Entries to apply, in file order (sorted by name).
    pub entries: Vec<Entry>,
    /// One line per skipped entry, naming the file, the entry and why.
    pub warnings: Vec<String>,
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

    /// Delete the file (`-w`); true if there was one.
    pub fn wipe(&self) -> io::Result<bool> {
        match fs::remove_file(&self.path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// Read the file; a missing file is an empty store.
    pub fn load(&mut self) -> Result<Loaded, ParamFileError> {
        let text = match fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Loaded::default()),
            Err(source) => {
                return Err(ParamFileError::Read {
                    path: self.path.clone(),
                    source,
                })
            }
        };
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ParamFileError::Parse {
                    path: self.path.clone(),
                    message: e.to_string().trim_end().to_string(),
                })?;
        let mut loaded = Loaded::default();
        for (name, value) in table {
            let Some(param) = Param::from_name(&name) else {
                loaded.warnings.push(format!(
                    "{}: unknown parameter {name} skipped (kept in the file)",
                    self.path.display()
                ));
                self.foreign.insert(name, value);
                continue;
            };
            if !persisted(param) {
                loaded.warnings.push(format!(
                    "{}: {name} skipped: SIM_* parameters are not persisted",
                    self.path.display()
                ));
                continue;
            }
            match entry_value(param.def(), &value) {
                Ok(v) => loaded.entries.push(Entry { param, value: v }),
                Err(why) => loaded.warnings.push(format!(
                    "{}: {name} = {value} skipped: {why}",
                    self.path.display()
                )),
            }
        }
        Ok(loaded)
    }

    /// The file's text for `current`: every parameter whose value differs from the baseline,
    /// then the unknown names read at load, each sorted by name.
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
        text
    }

    /// Write the store for `current` atomically: a temporary file beside it, fsync, rename, fsync
    /// of the directory. A crash leaves either the old file or the new one, never half of one.
    pub fn save(&self, current: &ParamStore) -> io::Result<()> {
        let dir = self.path.parent().unwrap_or(Path::new("."));
        fs::create_dir_all(dir)?;
        let tmp = self.path.with_extension("toml.tmp");
        {
            let mut f = fs::File::create(&tmp)?;
            f.write_all(self.render(current).as_bytes())?;
            f.sync_all()?;
        }
        fs::rename(&tmp, &self.path)?;
        // Make the rename itself durable; not every platform can open a directory.
        if let Ok(d) = fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }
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
            "NO_SUCH_PARAM_X = 1.0\nANOTHER_ONE = \"text\"\n",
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
            format!("{} = {too_big:?}\n", def.name),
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
        fs::write(f.path(), format!("{} = {v:?}\n", def.name)).unwrap();
        let mut again = ParamFile::new(dir.path(), ParamStore::new());
        let loaded = again.load().unwrap();
        assert!(loaded.entries.is_empty());
        assert_eq!(loaded.warnings.len(), 1);
        assert!(!again.render(&current).contains(def.name));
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
