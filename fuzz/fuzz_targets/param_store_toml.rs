//! The persisted firmware parameters (`sitl::sim::param_store::ParamFile`, `<data-dir>/params.toml`)
//! on any file content, through the public file API. The first byte picks the files the rest
//! becomes: 0: `params.toml` as it is (mostly damaged: the store is sealed by a checksum line);
//! 1: `params.toml` sealed (a whole store, so the fuzzer reaches the entries); 2: a damaged
//! `params.toml` beside a sealed last good copy `params.toml.bak`; 3: a sealed store and a leftover
//! `params.toml.tmp`. No panic; a damaged store is never read as "no values" (load fails unless
//! a whole copy was loaded, and then it is restored in place and the damaged one kept aside); a
//! leftover temporary file is removed with a notice; every entry loaded is a persisted
//! parameter inside its range; the file written for the loaded values loads back to the same
//! values.
#![no_main]

use firmware_core::params::ParamStore;
use libfuzzer_sys::fuzz_target;
use sitl::sim::param_store::{
    parse_store, persisted, seal, ParamFile, Source, BACKUP_NAME, DAMAGED_NAME, TMP_NAME,
};
use std::path::PathBuf;
use std::sync::OnceLock;

/// One data directory per fuzzing process (tmpfs when there is one).
fn data_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let root = if std::path::Path::new("/dev/shm").is_dir() {
            PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        };
        let dir = root.join(format!("uauv-fuzz-param-store-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("data directory");
        dir
    })
}

/// The store after applying `file`'s entries to the defaults, and where they came from.
fn apply(file: &mut ParamFile) -> Option<(ParamStore, Source)> {
    let loaded = file.load().ok()?;
    let mut store = ParamStore::new();
    for e in &loaded.entries {
        assert!(persisted(e.param), "{} loaded", e.param.name());
        assert!(
            e.param.def().accepts(e.value),
            "{} = {}",
            e.param.name(),
            e.value
        );
        store.set(e.param, e.value).expect("an accepted value sets");
    }
    Some((store, loaded.source))
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, body)) = data.split_first() else {
        return;
    };
    let dir = data_dir();
    let mut file = ParamFile::new(dir, ParamStore::new());
    file.wipe().expect("wipe");
    let text = String::from_utf8_lossy(body);
    let sealed = seal(&text);
    let (primary, backup): (&[u8], Option<&str>) = match mode % 4 {
        0 => (body, None),
        1 | 3 => (sealed.as_bytes(), None),
        _ => (body, Some(&sealed)),
    };
    std::fs::write(file.path(), primary).expect("write params.toml");
    if let Some(b) = backup {
        std::fs::write(file.sibling(BACKUP_NAME), b).expect("write params.toml.bak");
    }
    if mode % 4 == 3 {
        std::fs::write(file.sibling(TMP_NAME), body).expect("write params.toml.tmp");
    }
    let primary_whole = std::str::from_utf8(primary).is_ok_and(|t| parse_store(t).is_ok());
    let backup_whole = backup.is_some_and(|b| parse_store(b).is_ok());
    let got = apply(&mut file);
    assert!(
        !file.sibling(TMP_NAME).exists(),
        "a leftover temporary file stays"
    );
    match &got {
        Some((_, Source::Store)) => assert!(primary_whole, "a damaged store was read"),
        Some((_, Source::Backup)) => {
            assert!(!primary_whole && backup_whole, "the last good copy read");
            assert_eq!(
                std::fs::read(file.path()).expect("restored store"),
                backup.unwrap().as_bytes(),
                "the last good copy restored in place"
            );
            assert_eq!(
                std::fs::read(file.sibling(DAMAGED_NAME)).expect("damaged store kept"),
                primary,
                "the damaged store kept aside"
            );
        }
        Some((_, Source::Fresh)) => panic!("a store file exists but none was read"),
        None => assert!(!primary_whole && !backup_whole, "a whole store refused"),
    }
    let Some((store, _)) = got else {
        return;
    };
    let text = file.render(&store);
    file.write(&text).expect("write params.toml");
    let mut again = ParamFile::new(dir, ParamStore::new());
    let (back, source) = apply(&mut again).unwrap_or_else(|| panic!("written file loads:\n{text}"));
    assert_eq!(source, Source::Store);
    assert_eq!(back, store, "round trip:\n{text}");
});
