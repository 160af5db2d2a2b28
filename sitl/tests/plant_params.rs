//! Every parameter error path: the file, the key and the rule are named; nothing half-read is used.

use std::io::Write;
use std::path::PathBuf;
use std::process::Command;

use sitl::cli::ParamArgs;
use sitl::plant::params::BUNDLED_TOML;
use sitl::plant::{ParamsError, VehicleParams};

/// The bundled file with the line starting `key =` replaced by `replacement` (or removed if empty).
fn edited(key: &str, replacement: &str) -> String {
    let mut found = false;
    let out: Vec<String> = BUNDLED_TOML
        .lines()
        .filter_map(|l| {
            if l.starts_with(&format!("{key} ")) || l.starts_with(&format!("{key}=")) {
                found = true;
                (!replacement.is_empty()).then(|| replacement.to_string())
            } else {
                Some(l.to_string())
            }
        })
        .collect();
    assert!(found, "no line for {key}");
    out.join("\n")
}

fn load_err(text: &str) -> String {
    VehicleParams::from_toml_str(text, "my.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn test_bundled_file_is_complete_and_valid() {
    let p = VehicleParams::chen2019();
    assert!(p.validate().is_ok());
    // The bundled text is the file on disk.
    let disk = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../params/chen2019.toml"
    ))
    .unwrap();
    assert_eq!(disk, BUNDLED_TOML);
}

#[test]
fn test_unknown_key_is_refused() {
    let text = edited("mass_kg", "mass_kg = 1.2\nmass = 1.2");
    assert_eq!(load_err(&text), "my.toml: unknown key `vehicle.mass`");
    let text = format!("{BUNDLED_TOML}\n[extra]\nx = 1\n");
    assert_eq!(load_err(&text), "my.toml: unknown key `extra`");
}

#[test]
fn test_missing_key_is_refused() {
    assert_eq!(
        load_err(&edited("jr_kg_m2", "")),
        "my.toml: missing key `rotor.jr_kg_m2`"
    );
    let no_arm = BUNDLED_TOML.replace("[arm]\nflip_time_s = 1.0", "");
    assert_ne!(no_arm, BUNDLED_TOML);
    assert_eq!(load_err(&no_arm), "my.toml: missing key `arm`");
}

#[test]
fn test_wrong_types_are_refused() {
    assert_eq!(
        load_err(&edited("mass_kg", "mass_kg = \"heavy\"")),
        "my.toml: key `vehicle.mass_kg`: expected a number, found a string"
    );
    assert_eq!(
        load_err(&edited("wind_enu_m_s", "wind_enu_m_s = [0.0, 0.0]")),
        "my.toml: key `environment.wind_enu_m_s`: expected an array of 3 numbers, found an array of 2"
    );
    assert_eq!(
        load_err(&edited("arm_stuck", "arm_stuck = 0")),
        "my.toml: key `environment.arm_stuck`: expected a boolean, found an integer"
    );
    assert_eq!(
        load_err(&edited("seed", "seed = -3")),
        "my.toml: key `environment.seed`: expected a non-negative integer, found an integer"
    );
    assert_eq!(
        load_err(&edited("seed", "seed = 1.5")),
        "my.toml: key `environment.seed`: expected a non-negative integer, found a float"
    );
    assert_eq!(
        load_err(&format!(
            "arm = 3\n{}",
            BUNDLED_TOML.replace("[arm]\nflip_time_s = 1.0", "")
        )),
        "my.toml: key `arm`: expected a table, found an integer"
    );
}

#[test]
fn test_integers_are_accepted_for_numbers() {
    let p = VehicleParams::from_toml_str(&edited("mass_kg", "mass_kg = 2"), "my.toml").unwrap();
    assert_eq!(p.vehicle.mass_kg, 2.0);
}

#[test]
fn test_impossible_values_are_refused_with_the_rule() {
    let cases = [
        ("mass_kg", "mass_kg = 0", "my.toml: key `vehicle.mass_kg` = 0: must be finite and > 0"),
        ("mass_kg", "mass_kg = -1.2", "my.toml: key `vehicle.mass_kg` = -1.2: must be finite and > 0"),
        ("mass_kg", "mass_kg = nan", "my.toml: key `vehicle.mass_kg` = NaN: must be finite and > 0"),
        ("jy_kg_m2", "jy_kg_m2 = 0.0", "my.toml: key `vehicle.jy_kg_m2` = 0: must be finite and > 0"),
        ("jz_kg_m2", "jz_kg_m2 = inf", "my.toml: key `vehicle.jz_kg_m2` = inf: must be finite and > 0"),
        ("eps_m", "eps_m = 0", "my.toml: key `medium.eps_m` = 0: must be finite and > 0"),
        ("area_y_m2", "area_y_m2 = -0.01", "my.toml: key `vehicle.area_y_m2` = -0.01: must be finite and >= 0"),
        ("dt_s", "dt_s = 0", "my.toml: key `integration.dt_s` = 0: must be finite and > 0"),
        ("dt_s", "dt_s = -0.001", "my.toml: key `integration.dt_s` = -0.001: must be finite and > 0"),
        (
            "dt_s",
            "dt_s = 0.5",
            "my.toml: key `integration.dt_s` = 0.5: must be <= 0.1 s (RK4 of the rotor and drag terms is not meaningful above)",
        ),
        ("buoyancy_z_m", "buoyancy_z_m = -inf", "my.toml: key `vehicle.buoyancy_z_m` = -inf: must be finite"),
        ("motor_lag_s", "motor_lag_s = -0.01", "my.toml: key `rotor.motor_lag_s` = -0.01: must be finite and >= 0"),
        ("flip_time_s", "flip_time_s = 0", "my.toml: key `arm.flip_time_s` = 0: must be finite and > 0"),
        ("omega_max_rpm", "omega_max_rpm = 0", "my.toml: key `rotor.omega_max_rpm` = 0: must be finite and > 0"),
        ("m_u_kg", "m_u_kg = -1", "my.toml: key `added_mass.m_u_kg` = -1: must be finite and >= 0"),
        ("cd_water", "cd_water = -0.9", "my.toml: key `medium.cd_water` = -0.9: must be finite and >= 0"),
        (
            "waterplane_stiffness_n_m_rad",
            "waterplane_stiffness_n_m_rad = -0.5",
            "my.toml: key `medium.waterplane_stiffness_n_m_rad` = -0.5: must be finite and >= 0",
        ),
        (
            "waterplane_stiffness_n_m_rad",
            "waterplane_stiffness_n_m_rad = inf",
            "my.toml: key `medium.waterplane_stiffness_n_m_rad` = inf: must be finite and >= 0",
        ),
        (
            "motor_thrust_factor",
            "motor_thrust_factor = [1.0, 1.0, 1.2, 1.0]",
            "my.toml: key `environment.motor_thrust_factor[2]` = 1.2: must be in [0, 1]",
        ),
        (
            "current_enu_m_s",
            "current_enu_m_s = [0.0, nan, 0.0]",
            "my.toml: key `environment.current_enu_m_s[1]` = NaN: must be finite",
        ),
        (
            "turbulence_time_s",
            "turbulence_time_s = 0",
            "my.toml: key `environment.turbulence_time_s` = 0: must be finite and > 0",
        ),
    ];
    for (key, line, expect) in cases {
        assert_eq!(load_err(&edited(key, line)), expect, "{line}");
    }
}

#[test]
fn test_syntax_error_names_the_file() {
    let e = load_err("[vehicle\nmass_kg = 1");
    assert!(e.starts_with("my.toml: not valid TOML: "), "{e}");
    assert!(e.contains("line 1"), "{e}");
}

fn temp_file(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::File::create(&p)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    p
}

fn args(params: Option<PathBuf>, overlays: Vec<PathBuf>, sets: &[&str]) -> ParamArgs {
    ParamArgs {
        params,
        overlays,
        sets: sets.iter().map(|s| s.to_string()).collect(),
    }
}

#[test]
fn test_overlay_and_set_layer_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let a = temp_file(
        &dir,
        "a.toml",
        "[vehicle]\nmass_kg = 1.5\n[rotor]\nmotor_lag_s = 0.02\n",
    );
    let b = temp_file(&dir, "b.toml", "[vehicle]\nmass_kg = 1.6\n");
    let p = VehicleParams::load(&args(
        None,
        vec![a, b],
        &[
            "rotor.motor_lag_s=0.03",
            "environment.wind_enu_m_s=[1, 2, 0]",
            "environment.arm_stuck=true",
        ],
    ))
    .unwrap();
    assert_eq!(p.vehicle.mass_kg, 1.6);
    assert_eq!(p.rotor.motor_lag_s, 0.03);
    assert_eq!(p.environment.wind_enu_m_s, [1.0, 2.0, 0.0]);
    assert!(p.environment.arm_stuck);
    // Everything else untouched.
    let mut expect = VehicleParams::chen2019();
    expect.vehicle.mass_kg = 1.6;
    expect.rotor.motor_lag_s = 0.03;
    expect.environment.wind_enu_m_s = [1.0, 2.0, 0.0];
    expect.environment.arm_stuck = true;
    assert_eq!(p, expect);
}

#[test]
fn test_overlay_errors_name_the_overlay() {
    let dir = tempfile::tempdir().unwrap();
    let bad_key = temp_file(&dir, "k.toml", "[vehicle]\nmass = 1.5\n");
    let e = VehicleParams::load(&args(None, vec![bad_key.clone()], &[])).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{}: unknown key `vehicle.mass`", bad_key.display())
    );
    let bad_value = temp_file(&dir, "v.toml", "[medium]\neps_m = -0.25\n");
    let e = VehicleParams::load(&args(None, vec![bad_value.clone()], &[])).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: key `medium.eps_m` = -0.25: must be finite and > 0",
            bad_value.display()
        )
    );
    let bad_type = temp_file(&dir, "t.toml", "[vehicle]\nmass_kg = true\n");
    let e = VehicleParams::load(&args(None, vec![bad_type.clone()], &[])).unwrap_err();
    assert!(matches!(e, ParamsError::WrongType { .. }), "{e}");
    let missing = dir.path().join("nope.toml");
    let e = VehicleParams::load(&args(None, vec![missing.clone()], &[])).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("{}: cannot read: ", missing.display())),
        "{e}"
    );
}

#[test]
fn test_set_errors_name_the_argument() {
    let e = |s: &str| {
        VehicleParams::load(&args(None, vec![], &[s]))
            .unwrap_err()
            .to_string()
    };
    assert_eq!(
        e("vehicle.mass_kg=0"),
        "--set vehicle.mass_kg=0: key `vehicle.mass_kg` = 0: must be finite and > 0"
    );
    assert_eq!(
        e("vehicle.mas_kg=1"),
        "--set vehicle.mas_kg=1: unknown key `vehicle.mas_kg`"
    );
    assert_eq!(
        e("vehicle.mass_kg=[1]"),
        "--set vehicle.mass_kg=[1]: key `vehicle.mass_kg`: expected a number, found an array of 1"
    );
    assert_eq!(
        e("vehicle.mass_kg"),
        "--set `vehicle.mass_kg`: expected section.key=value"
    );
    assert_eq!(
        e("mass_kg=1"),
        "--set `mass_kg=1`: the key must be section.key, e.g. vehicle.mass_kg"
    );
    assert_eq!(
        e("vehicle.mass_kg=heavy"),
        "--set `vehicle.mass_kg=heavy`: the value is not a TOML value (numbers, true/false, [a, b, c])"
    );
    assert_eq!(
        e("vehicle=1"),
        "--set `vehicle=1`: the key must be section.key, e.g. vehicle.mass_kg"
    );
}

#[test]
fn test_base_file_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let base = temp_file(&dir, "base.toml", &edited("eps_m", "eps_m = 0"));
    let e = VehicleParams::load(&args(Some(base.clone()), vec![], &[])).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: key `medium.eps_m` = 0: must be finite and > 0",
            base.display()
        )
    );
    // A later layer may repair it: the merged result is what is validated.
    let p = VehicleParams::load(&args(Some(base), vec![], &["medium.eps_m=0.3"])).unwrap();
    assert_eq!(p.medium.eps_m, 0.3);
    // A partial base file is refused (only overlays may be partial).
    let partial = temp_file(&dir, "partial.toml", "[vehicle]\nmass_kg = 1.5\n");
    let e = VehicleParams::load(&args(Some(partial.clone()), vec![], &[])).unwrap_err();
    assert!(matches!(e, ParamsError::MissingKey { .. }), "{e}");
}

fn sitl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn test_sitl_params_prints_loadable_effective_parameters() {
    let out = sitl(&[
        "params",
        "--set",
        "vehicle.mass_kg=1.3",
        "--set",
        "rotor.motor_lag_s=0.02",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("# --set vehicle.mass_kg=1.3"), "{text}");
    let p = VehicleParams::from_toml_str(&text, "stdout").unwrap();
    let mut expect = VehicleParams::chen2019();
    expect.vehicle.mass_kg = 1.3;
    expect.rotor.motor_lag_s = 0.02;
    assert_eq!(p, expect);
}

#[test]
fn test_sitl_params_refuses_bad_parameters_and_exits_nonzero() {
    let dir = tempfile::tempdir().unwrap();
    let bad = temp_file(&dir, "bad.toml", &edited("jx_kg_m2", "jx_kg_m2 = -1"));
    let out = sitl(&["params", "--params", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(out.stdout.is_empty(), "nothing printed on failure");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "error: {}: key `vehicle.jx_kg_m2` = -1: must be finite and > 0",
            bad.display()
        )),
        "{err}"
    );
    let out = sitl(&["params", "--set", "medium.eps=1"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown key `medium.eps`"));
}
