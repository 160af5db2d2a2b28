//! Issue 8 item 3: with the robust switch off (`SMC_A_ROBUST = SMC_W_ROBUST = 0`, what
//! `sitl scenario --paper-laws` sets) every bundled scenario flies the paper's laws as printed:
//! its CSV body is byte for byte the behaviour baseline of main before issue 8 (the hashes in
//! tests/golden/paper_laws.sha256, made with `sitl scenario NAME`, header line removed; the
//! header is left out because columns may be renamed without a change in behaviour).

use sha2::{Digest, Sha256};
use sitl::plant::VehicleParams;
use sitl::scenario::{run_to_csv, RunOptions, Scenario, BUNDLED};
use sitl::sim::state_csv::StateCsv;

const GOLDEN: &str = include_str!("golden/paper_laws.sha256");

/// (hex SHA-256, scenario name) of each golden line.
fn golden() -> Vec<(&'static str, &'static str)> {
    GOLDEN
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split_whitespace();
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect()
}

/// SHA-256 (hex) of the scenario's CSV as `sitl scenario` writes it, the header line removed.
fn body_sha256(sc: &Scenario) -> String {
    let mut csv = StateCsv::new(Vec::new()).unwrap();
    let opts = RunOptions {
        record: true,
        progress: false,
    };
    run_to_csv(sc, &VehicleParams::chen2019(), opts, &mut csv).unwrap();
    let bytes = csv.into_inner().unwrap();
    let body = &bytes[bytes.iter().position(|&b| b == b'\n').unwrap() + 1..];
    Sha256::digest(body)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn switch_off_reproduces_the_paper_laws_baseline_byte_for_byte() {
    let golden = golden();
    let mut names: Vec<&str> = golden.iter().map(|g| g.1).collect();
    names.sort_unstable();
    let mut bundled: Vec<&str> = BUNDLED.iter().map(|b| b.0).collect();
    bundled.sort_unstable();
    assert_eq!(names, bundled, "one golden hash per bundled scenario");
    for (want, name) in golden {
        let mut sc = Scenario::bundled(name).unwrap();
        sc.use_paper_laws();
        assert_eq!(body_sha256(&sc), want, "{name}: the paper-law path drifted");
    }
}

#[test]
fn the_switch_is_what_makes_the_difference() {
    // GIVEN the air step with the defaults (robust laws on) THEN it is not the paper laws' run:
    // the golden test above checks the switch, not a path that ignores it
    let (want, name) = golden()[0];
    let sc = Scenario::bundled(name).unwrap();
    assert_ne!(body_sha256(&sc), want, "{name}");
}
