//! Persisted plans: the mission, the geofence and the rally points a ground station uploaded and
//! the vehicle acknowledged, in `<data-dir>/mission.toml`, `fence.toml` and `rally.toml`, with the
//! guarantees of the parameter store (`sim::param_store`): each file is sealed with its checksum
//! line, written durably (temporary file, fsync, the previous store kept as `<name>.bak`, rename,
//! fsync of the directory: [`param_store::write_durably`]), and the loop sends a plan's
//! MISSION_ACK only once that write returned. At start a damaged store is moved aside to
//! `<name>.damaged` and its last good copy is loaded (and put back in place), with a notice naming
//! both; with no good copy either the start stops with an error naming the files. A leftover
//! `<name>.tmp` (a write never completed, so never acknowledged) is removed. `-w` wipes them.
//!
//! Each item is kept exactly as uploaded (the MISSION_ITEM_INT fields, what a download gives
//! back) and decoded again at start against the boot home, as an upload is; a stored plan the
//! firmware refuses (another firmware's limits) is not loaded, with a warning naming the file.

use super::param_store::{self, read_store, remove_if_present, seal, Damage};
use firmware_core::autopilot::Autopilot;
use firmware_core::mission::{MissionItem, PlanKind};
use mavlink::dialects::common::{MavCmd, MavFrame};
use num_traits::{FromPrimitive, ToPrimitive};
use std::fmt::Write as _;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// The three plans, in the order they are loaded and reported.
pub const KINDS: [PlanKind; 3] = [PlanKind::Mission, PlanKind::Fence, PlanKind::Rally];

/// File name of a plan's store inside the data directory.
pub fn file_name(kind: PlanKind) -> &'static str {
    match kind {
        PlanKind::Mission => "mission.toml",
        PlanKind::Fence => "fence.toml",
        PlanKind::Rally => "rally.toml",
    }
}

/// A plan store could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PlanFileError {
    /// A file exists but cannot be read (or moved).
    #[error("cannot use the stored plan {path}: {source}; start with -w to wipe it")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The store is damaged and there is no good copy to load instead.
    #[error(
        "stored plan {path} is damaged ({why}); {backup}\n  \
         fix or remove the file, or start with -w to wipe the stores (nothing was changed)"
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        why: Damage,
        /// What is wrong with the last good copy (or that there is none).
        backup: String,
    },
    /// Whole, but not a plan store.
    #[error("stored plan {path} is not a plan store: {why}; start with -w to wipe it")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// What [`PlanFile::load`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadedPlan {
    /// Items as uploaded, in order (empty: no stored plan).
    pub items: Vec<MissionItem>,
    /// The mission's start item.
    pub start_seq: u16,
    /// What was repaired: a leftover temporary file removed, a damaged store moved aside.
    pub notices: Vec<String>,
    /// The items came from the last good copy.
    pub from_backup: bool,
}

/// One plan's store.
#[derive(Clone, Debug)]
pub struct PlanFile {
    kind: PlanKind,
    path: PathBuf,
}

impl PlanFile {
    /// The store of `kind` in `data_dir`.
    pub fn new(data_dir: &Path, kind: PlanKind) -> Self {
        Self {
            kind,
            path: data_dir.join(file_name(kind)),
        }
    }

    /// The plan.
    pub fn kind(&self) -> PlanKind {
        self.kind
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn sibling(&self, suffix: &str) -> PathBuf {
        let mut name = self.path.file_name().unwrap_or_default().to_os_string();
        name.push(suffix);
        self.path.with_file_name(name)
    }

    /// Delete the store and its siblings (`-w`); true if there was any.
    pub fn wipe(&self) -> io::Result<bool> {
        let mut any = false;
        for p in [
            self.path.clone(),
            self.sibling(".bak"),
            self.sibling(".tmp"),
            self.sibling(".bak.tmp"),
            self.sibling(".damaged"),
        ] {
            any |= remove_if_present(&p)?;
        }
        Ok(any)
    }

    /// The file's text for `items` (and the mission's `start_seq`), sealed.
    pub fn render<'a>(
        &self,
        items: impl Iterator<Item = &'a MissionItem>,
        start_seq: u16,
    ) -> String {
        let mut text = format!(
            "# The {} uploaded over MAVLink and acknowledged, loaded by `sitl run` at start.\n\
             # Written by the SITL (the last line checks the rest: a file that does not match it\n\
             # is treated as damaged); `sitl run -w` deletes it. Items as uploaded\n\
             # (MISSION_ITEM_INT fields: command and frame numbers, params 1-4, x, y, z).\n\
             kind = \"{}\"\nstart_seq = {start_seq}\n",
            plan_words(self.kind),
            self.kind.name().to_ascii_lowercase(),
        );
        for i in items {
            let _ = write!(
                text,
                "\n[[item]]\ncommand = {}\nframe = {}\nparams = [{}, {}, {}, {}]\nx = {}\ny = {}\nz = {}\nautocontinue = {}\n",
                i.command.to_u32().unwrap_or(0),
                i.frame.to_u32().unwrap_or(0),
                float(i.param1),
                float(i.param2),
                float(i.param3),
                float(i.param4),
                i.x,
                i.y,
                float(i.z),
                i.autocontinue
            );
        }
        seal(&text)
    }

    /// Write `text` durably (see the module doc).
    pub fn write(&self, text: &str) -> io::Result<()> {
        param_store::write_durably(&self.path, text)
    }

    /// Read the store: the file if whole, else its last good copy (see the module doc); none at
    /// all is no plan.
    pub fn load(&self) -> Result<LoadedPlan, PlanFileError> {
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| PlanFileError::Io { path, source }
        };
        let mut loaded = LoadedPlan::default();
        let tmp = self.sibling(".tmp");
        if tmp.exists() {
            fs::remove_file(&tmp).map_err(io_err(&tmp))?;
            loaded.notices.push(format!(
                "removed {}: a save that never completed (never acknowledged)",
                tmp.display()
            ));
        }
        let _ = remove_if_present(&self.sibling(".bak.tmp"));
        let backup = self.sibling(".bak");
        let (table, from) = match read_store(&self.path).map_err(io_err(&self.path))? {
            Some(Ok(t)) => (t, self.path.clone()),
            None if !backup.exists() => return Ok(loaded),
            primary => match read_store(&backup).map_err(io_err(&backup))? {
                Some(Ok(t)) => {
                    let why = match primary {
                        Some(Err(damage)) => {
                            let aside = self.sibling(".damaged");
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
                    let text = fs::read_to_string(&backup).map_err(io_err(&backup))?;
                    self.write(&text).map_err(io_err(&self.path))?;
                    loaded.notices.push(format!(
                        "{why}; loaded the last good copy {} (restored as {})",
                        backup.display(),
                        self.path.display()
                    ));
                    loaded.from_backup = true;
                    (t, backup.clone())
                }
                bad_backup => {
                    let backup_says = match &bad_backup {
                        Some(Err(d)) => {
                            format!(
                                "the last good copy {} is damaged too ({d})",
                                backup.display()
                            )
                        }
                        _ => format!("there is no last good copy {}", backup.display()),
                    };
                    return Err(match primary {
                        Some(Err(why)) => PlanFileError::Damaged {
                            path: self.path.clone(),
                            why,
                            backup: backup_says,
                        },
                        _ => PlanFileError::Damaged {
                            path: backup.clone(),
                            why: match bad_backup {
                                Some(Err(d)) => d,
                                _ => Damage::Empty,
                            },
                            backup: format!("{} is missing", self.path.display()),
                        },
                    });
                }
            },
        };
        let malformed = |why: String| PlanFileError::Malformed {
            path: from.clone(),
            why,
        };
        loaded.start_seq = table
            .get("start_seq")
            .and_then(|v| v.as_integer())
            .and_then(|v| u16::try_from(v).ok())
            .unwrap_or(0);
        let items = match table.get("item") {
            None => &Vec::new(),
            Some(toml::Value::Array(a)) => a,
            Some(_) => return Err(malformed("`item` is not an array of tables".into())),
        };
        for (seq, v) in items.iter().enumerate() {
            loaded
                .items
                .push(item_of(v).map_err(|why| malformed(format!("item {seq}: {why}")))?);
        }
        Ok(loaded)
    }
}

fn plan_words(kind: PlanKind) -> &'static str {
    match kind {
        PlanKind::Mission => "mission items",
        PlanKind::Fence => "geofence items",
        PlanKind::Rally => "rally points",
    }
}

/// A float as TOML (NaN and the infinities included; f32 -> f64 is exact, so it reads back
/// bit for bit but for a NaN's payload).
fn float(v: f32) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{:?}", f64::from(v))
    }
}

fn item_of(v: &toml::Value) -> Result<MissionItem, String> {
    let t = v.as_table().ok_or("not a table")?;
    let int = |k: &str| {
        t.get(k)
            .and_then(toml::Value::as_integer)
            .ok_or(format!("no integer `{k}`"))
    };
    let num = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f as f32),
        toml::Value::Integer(i) => Some(*i as f32),
        _ => None,
    };
    let params: Vec<f32> = t
        .get("params")
        .and_then(toml::Value::as_array)
        .map(|a| a.iter().filter_map(num).collect())
        .unwrap_or_default();
    let [param1, param2, param3, param4] = params[..] else {
        return Err("`params` is not 4 numbers".into());
    };
    let command = u32::try_from(int("command")?)
        .ok()
        .and_then(MavCmd::from_u32)
        .ok_or("unknown `command`")?;
    let frame = u32::try_from(int("frame")?)
        .ok()
        .and_then(MavFrame::from_u32)
        .ok_or("unknown `frame`")?;
    Ok(MissionItem {
        command,
        frame,
        param1,
        param2,
        param3,
        param4,
        x: i32::try_from(int("x")?).map_err(|_| "`x` out of range")?,
        y: i32::try_from(int("y")?).map_err(|_| "`y` out of range")?,
        z: t.get("z").and_then(num).ok_or("no number `z`")?,
        autocontinue: u8::try_from(int("autocontinue")?).map_err(|_| "bad `autocontinue`")?,
    })
}

/// What `sitl run` restored, one per plan.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Restored {
    /// (plan, items restored) for the plans found.
    pub counts: Vec<(PlanKind, usize)>,
    /// Notices (repairs) and warnings (a plan the firmware refused), one line each.
    pub notes: Vec<String>,
}

impl Restored {
    /// One line: "restored mission 6 items, fence 5, rally 2" (None: nothing stored).
    pub fn summary(&self) -> Option<String> {
        let found: Vec<String> = self
            .counts
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(k, n)| format!("{} {n}", k.name().to_ascii_lowercase()))
            .collect();
        (!found.is_empty()).then(|| format!("Restored {}", found.join(", ")))
    }
}

/// Load every plan store of `data_dir` into `autopilot` (each validated by the firmware as an
/// upload is). A damaged store with no good copy stops the start.
pub fn restore(data_dir: &Path, autopilot: &mut Autopilot) -> Result<Restored, PlanFileError> {
    let mut out = Restored::default();
    for kind in KINDS {
        let file = PlanFile::new(data_dir, kind);
        let loaded = file.load()?;
        out.notes.extend(loaded.notices.iter().cloned());
        if loaded.items.is_empty() {
            continue;
        }
        match autopilot.restore_plan(kind, &loaded.items, loaded.start_seq) {
            Ok(()) => out.counts.push((kind, loaded.items.len())),
            Err(r) => out.notes.push(format!(
                "{}: refused by the firmware ({:?} at item {}), not loaded",
                file.path().display(),
                r.result,
                r.seq
            )),
        }
    }
    // Loading is not a change a ground station made.
    let _ = autopilot.take_plans_dirty();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn items() -> Vec<MissionItem> {
        vec![
            MissionItem {
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                param1: 0.0,
                param2: 0.5,
                param3: 0.0,
                param4: f32::NAN,
                x: 388_670_000,
                y: 1_215_310_000,
                z: -2.25,
                autocontinue: 1,
            },
            MissionItem {
                command: MavCmd::MAV_CMD_NAV_LAND,
                z: 0.1,
                ..MissionItem::EMPTY
            },
        ]
    }

    fn same(a: &MissionItem, b: &MissionItem) -> bool {
        let bits = |i: &MissionItem| {
            [i.param1, i.param2, i.param3, i.param4, i.z].map(|v| {
                if v.is_nan() {
                    u32::MAX
                } else {
                    v.to_bits()
                }
            })
        };
        a.command == b.command
            && a.frame == b.frame
            && (a.x, a.y, a.autocontinue) == (b.x, b.y, b.autocontinue)
            && bits(a) == bits(b)
    }

    #[test]
    fn test_written_plan_loads_back_equal() {
        let dir = tempfile::tempdir().unwrap();
        let f = PlanFile::new(dir.path(), PlanKind::Mission);
        assert_eq!(f.load().unwrap(), LoadedPlan::default());
        f.write(&f.render(items().iter(), 1)).unwrap();
        let l = f.load().unwrap();
        assert_eq!(l.start_seq, 1);
        assert!(!l.from_backup && l.notices.is_empty());
        assert_eq!(l.items.len(), 2);
        assert!(
            l.items.iter().zip(&items()).all(|(a, b)| same(a, b)),
            "{l:?}"
        );
    }

    #[test]
    fn test_damaged_store_loads_the_last_good_copy_and_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let f = PlanFile::new(dir.path(), PlanKind::Fence);
        f.write(&f.render(items()[..1].iter(), 0)).unwrap();
        f.write(&f.render(items().iter(), 0)).unwrap();
        // GIVEN the store cut short
        let text = fs::read_to_string(f.path()).unwrap();
        fs::write(f.path(), &text[..text.len() / 2]).unwrap();
        // WHEN loaded: THEN the last good copy (one item), moved aside, named
        let l = f.load().unwrap();
        assert!(l.from_backup);
        assert_eq!(l.items.len(), 1);
        assert!(
            l.notices[0].contains("fence.toml is damaged"),
            "{:?}",
            l.notices
        );
        assert!(dir.path().join("fence.toml.damaged").exists());
        // AND the store is whole again
        assert_eq!(f.load().unwrap().items.len(), 1);
    }

    #[test]
    fn test_damaged_store_without_good_copy_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let f = PlanFile::new(dir.path(), PlanKind::Rally);
        fs::write(f.path(), "kind = \"rally\"\n").unwrap();
        let e = f.load().unwrap_err().to_string();
        assert!(
            e.contains("rally.toml is damaged") && e.contains("no last good copy"),
            "{e}"
        );
        // AND -w wipes it
        assert!(f.wipe().unwrap());
        assert_eq!(f.load().unwrap(), LoadedPlan::default());
    }
}
