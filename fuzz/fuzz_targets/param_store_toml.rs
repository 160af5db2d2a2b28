//! The persisted firmware parameters (`sitl::sim::param_store::ParamFile`, `<data-dir>/params.toml`)
//! on any file content, through the public file API. No panic; every entry loaded is a persisted
//! parameter inside its range; the file written for the loaded values loads back to the same
//! values.
#![no_main]

use firmware_core::params::ParamStore;
use libfuzzer_sys::fuzz_target;
use sitl::sim::param_store::{persisted, ParamFile};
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

/// The store after applying `file`'s entries to the defaults.
fn apply(file: &mut ParamFile) -> Option<ParamStore> {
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
    Some(store)
}

fuzz_target!(|data: &[u8]| {
    let dir = data_dir();
    let mut file = ParamFile::new(dir, ParamStore::new());
    std::fs::write(file.path(), data).expect("write params.toml");
    let Some(store) = apply(&mut file) else {
        return;
    };
    let text = file.render(&store);
    std::fs::write(file.path(), &text).expect("write params.toml");
    let mut again = ParamFile::new(dir, ParamStore::new());
    let back = apply(&mut again).unwrap_or_else(|| panic!("written file loads:\n{text}"));
    assert_eq!(back, store, "round trip:\n{text}");
});
