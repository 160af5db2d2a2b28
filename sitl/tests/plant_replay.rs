//! `sitl replay` through the real binary: the interface, full precision, every CSV error path,
//! and no output file left behind on failure.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sitl::plant::{Plant, VehicleParams};
use sitl::replay::{format_state, initial_state, parse_inputs, simulate, OUTPUT_HEADER};

const DEMO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../params/demo/hover-then-dive.csv"
);

fn sitl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args(args)
        .output()
        .unwrap()
}

fn replay(input: &Path, output: &Path, extra: &[&str]) -> Output {
    let mut a = vec![
        "replay",
        "--input",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    sitl(&a)
}

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn dir_entries(dir: &tempfile::TempDir) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn test_demo_replay_matches_the_library_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("states.csv");
    let o = replay(Path::new(DEMO), &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();

    // The same run in process, formatted the same way.
    let rows = parse_inputs(&std::fs::read_to_string(DEMO).unwrap(), "demo").unwrap();
    let mut plant = Plant::new(VehicleParams::chen2019(), initial_state([0.0; 6], &rows[0]));
    let mut expect = format!("{OUTPUT_HEADER}\n");
    let mut states = Vec::new();
    simulate(&mut plant, &rows, 26_000, |s| {
        format_state(&mut expect, s);
        states.push(*s);
    });
    assert_eq!(text, expect);

    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "t,x,y,z,roll,pitch,yaw,u,v,w,p,q,r,omega1,omega2,omega3,omega4,arm"
    );
    assert_eq!(
        lines.len(),
        1 + 26_001,
        "one row at t = 0 and one per step up to the last row's t"
    );
    assert_eq!(lines[1], "0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0");
    // Full precision: every field parses back to the exact f64 of the state.
    for (line, s) in lines[1..].iter().zip(&states).step_by(997) {
        let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(f.len(), 18);
        assert_eq!(f[0].to_bits(), s.t_s.to_bits());
        assert_eq!(f[3].to_bits(), s.position_enu_m.z.to_bits());
        assert_eq!(f[9].to_bits(), s.velocity_body_m_s.z.to_bits());
        assert_eq!(f[17].to_bits(), s.arm_angle_rad.to_bits());
    }
    let last: Vec<f64> = lines
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!((last[0] - 26.0).abs() < 1e-9);
    // The demo's story: it climbed above 10 m, dived below -3 m with the arms turned, floats again.
    let max_z = states
        .iter()
        .map(|s| s.position_enu_m.z)
        .fold(f64::MIN, f64::max);
    let min_z = states
        .iter()
        .map(|s| s.position_enu_m.z)
        .fold(f64::MAX, f64::min);
    assert!(max_z > 10.0 && min_z < -3.0, "{max_z} {min_z}");
    assert!(last[3].abs() < 0.25 && last[17] == 0.0);
    assert_eq!(
        dir_entries(&dir),
        vec!["states.csv"],
        "no temporary file left"
    );
}

#[test]
fn test_replay_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    assert!(replay(Path::new(DEMO), &a, &["--duration", "12"])
        .status
        .success());
    assert!(replay(Path::new(DEMO), &b, &["--duration", "12"])
        .status
        .success());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn test_init_dt_duration_and_first_row_state() {
    let dir = tempfile::tempdir().unwrap();
    let input = write(
        &dir,
        "in.csv",
        "t,omega1,omega2,omega3,omega4,arm\n0,100,110,120,130,3.125\n1,0,0,0,0,0\n",
    );
    let out = dir.path().join("s.csv");
    let o = replay(
        &input,
        &out,
        &[
            "--init",
            "1.5,-2,3,0.1,-0.2,0.3",
            "--dt",
            "0.002",
            "--duration",
            "0.5",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + 251);
    let f: Vec<f64> = lines[1].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(&f[0..4], &[0.0, 1.5, -2.0, 3.0]);
    for (got, want) in f[4..7].iter().zip([0.1, -0.2, 0.3]) {
        assert!((got - want).abs() < 1e-15, "{got} {want}");
    }
    assert_eq!(&f[7..13], &[0.0; 6]);
    assert_eq!(&f[13..18], &[100.0, 110.0, 120.0, 130.0, 3.125]);
    let f: Vec<f64> = lines[2].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(f[0], 0.002);
    let f: Vec<f64> = lines
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!((f[0] - 0.5).abs() < 1e-12);
}

/// Each malformed input: non-zero exit, the line and column named, no output file, an existing
/// output untouched.
#[test]
fn test_malformed_inputs_are_refused_with_line_and_column() {
    let cases = [
        (
            "t,omega1,omega2,omega3,arm\n0,1,2,3,0\n",
            "line 1: missing column `omega4`",
        ),
        (
            "t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4,0\n0.5,1,2,abc,4,0\n",
            "line 3, column 4 (`omega3`): `abc` is not a number",
        ),
        (
            "t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4,0\n2,1,2,3,4,0\n1,1,2,3,4,0\n",
            "line 4, column 1 (`t`): t decreases (1 after 2)",
        ),
        (
            "t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4,0\n1,-5,2,3,4,0\n",
            "line 3, column 2 (`omega1`): negative rotor speed -5",
        ),
        (
            "t,omega1,omega2,omega3,omega4,arm\n0,1,2,3,4\n",
            "line 2, column 6 (`arm`): missing value",
        ),
    ];
    for (text, expect) in cases {
        let dir = tempfile::tempdir().unwrap();
        let input = write(&dir, "in.csv", text);
        let out = dir.path().join("states.csv");
        let o = replay(&input, &out, &[]);
        assert!(!o.status.success(), "{text}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("error: {}: {expect}", input.display())),
            "{err}"
        );
        assert_eq!(
            dir_entries(&dir),
            vec!["in.csv"],
            "no output left for {text:?}"
        );

        let old = write(&dir, "old.csv", "previous results\n");
        assert!(!replay(&input, &old, &[]).status.success());
        assert_eq!(std::fs::read_to_string(&old).unwrap(), "previous results\n");
    }
}

#[test]
fn test_bad_flags_and_parameters_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("states.csv");
    let demo = Path::new(DEMO);
    for (extra, expect) in [
        (
            &["--dt", "0"][..],
            "--dt 0: parameters: key `integration.dt_s` = 0: must be finite and > 0",
        ),
        (
            &["--duration", "-1"][..],
            "--duration -1: must be finite and >= 0",
        ),
        (
            &["--set", "vehicle.mass_kg=-1"][..],
            "--set vehicle.mass_kg=-1: key `vehicle.mass_kg` = -1",
        ),
        (
            &["--init", "1,2,3"][..],
            "expected 6 comma-separated numbers",
        ),
    ] {
        let o = replay(demo, &out, extra);
        assert!(!o.status.success(), "{extra:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "{extra:?}: {err}");
        assert!(dir_entries(&dir).is_empty(), "{extra:?}");
    }
    let o = replay(&dir.path().join("missing.csv"), &out, &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.csv: cannot read"));
    // A missing output directory is made (`--output out/states.csv` in a fresh clone); one that
    // cannot be made (a file in the way) is refused, and nothing is left behind.
    let blocked = tempfile::tempdir().unwrap();
    std::fs::write(blocked.path().join("file"), "x").unwrap();
    let o = replay(
        demo,
        &blocked.path().join("file/s.csv"),
        &["--duration", "0.01"],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot write"));
    assert!(dir_entries(&dir).is_empty());
    let nested = dir.path().join("no/such/dir/s.csv");
    let o = replay(demo, &nested, &["--duration", "0.01"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(nested.is_file());
}
