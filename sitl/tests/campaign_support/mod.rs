//! Shared by the `campaign_*` tests: the real `sitl` binary on small campaigns in temporary
//! directories. Waits are bounded by a guard timeout only; nothing asserts how fast anything is.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The workspace root (bundled files are found from there).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("sitl is a workspace member")
        .to_path_buf()
}

/// A 20-run campaign of short water-step flights using every dispersion form.
pub const SMALL: &str = r#"
scenario = "water-step"
runs = 20
seed = 11
[plant]
"vehicle.mass_kg" = { normal = [1.2, 0.03], truncate = [1.1, 1.3] }
"vehicle.volume_m3" = { uniform = [-0.03, 0.03], relative = true }
"medium.rho_water_kg_m3" = { choice = [1000.0, 1025.0] }
"environment.current_enu_m_s" = { speed = { uniform = [0.0, 0.2] }, toward_deg = { uniform = [0.0, 360.0] } }
"environment.current_turbulence_m_s" = 0.02
"environment.seed" = { integer = [1, 1000000] }
[params]
"SMC_WZ_LAM" = { uniform = [3.0, 5.0] }
[start]
position_enu_m = [{ uniform = [-0.2, 0.2] }, { uniform = [-0.2, 0.2] }, 0.0]
"#;

/// Write `text` as `name` in `dir`; returns the path.
pub fn file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `sitl campaign ARGS...` from the workspace root.
pub fn campaign(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sitl"))
        .arg("campaign")
        .args(args)
        .current_dir(root())
        .output()
        .expect("run sitl")
}

/// Like [`campaign`], asserting success; returns stdout.
pub fn ok(args: &[&str]) -> String {
    let o = campaign(args);
    assert!(
        o.status.success(),
        "sitl campaign {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Like [`campaign`], asserting failure; returns stderr.
pub fn refused(args: &[&str]) -> String {
    let o = campaign(args);
    assert!(!o.status.success(), "sitl campaign {args:?} should fail");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `DIR/runs.csv`.
pub fn rows(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("runs.csv")).unwrap()
}

/// A path as an argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
