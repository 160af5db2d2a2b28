//! The campaign loader (`sitl::campaign::Campaign::build`, the validation `sitl campaign` does
//! before any run) on any campaign file and base. No panic; a campaign that builds has a plant
//! that validates and firmware parameters in range, and the draws of a few runs (the first, the
//! last, a few between) are each a valid run setup (plant valid, every firmware parameter in its
//! range, a finite start) or refused with a reason; a draw whose every distribution is bounded
//! (checked at build) is never refused, and draws are a function of (seed, run).
//!
//! Input: the campaign file's text; the base is the text after a line `%%` if there is one
//! (so the fuzzer mutates scenario, plan and waypoint texts too), else the one the first byte
//! picks of the bundled scenarios, `gcs-scripts/cross_surface.plan` and a waypoint list. Which
//! reader it goes to is the file's (`scenario`, `plan` or `waypoints`).
#![no_main]

use firmware_core::params::Param;
use libfuzzer_sys::fuzz_target;
use sitl::campaign::file::MANIFEST_FORMAT;
use sitl::campaign::{Campaign, Inputs};
use sitl::plant::params::VehicleParams;
use sitl::scenario::BUNDLED;
use std::sync::OnceLock;

const PLAN: &str = include_str!("../../gcs-scripts/cross_surface.plan");
const WAYPOINTS: &str = "# north_m east_m up_m\n0 0 2.5\n5 0 2.5\n5 0 -1.5\n0 0 -1.5\n";

fn vehicle_toml() -> &'static str {
    static V: OnceLock<String> = OnceLock::new();
    V.get_or_init(|| VehicleParams::chen2019().to_toml_string())
}

/// The base the first byte picks.
fn base(pick: u8) -> (String, String) {
    let k = pick as usize % (BUNDLED.len() + 2);
    match BUNDLED.get(k) {
        Some((name, text)) => (format!("bundled {name}"), (*text).to_string()),
        None if k == BUNDLED.len() => ("cross_surface.plan".into(), PLAN.into()),
        None => ("waypoints.txt".into(), WAYPOINTS.into()),
    }
}

/// A whole number the file gives for `key`, as `read_inputs` would take it (the file's own
/// parse refuses anything else).
fn file_u64(text: &str, key: &str) -> u64 {
    text.parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get(key).and_then(toml::Value::as_integer))
        .map_or(1, |v| v.max(0) as u64)
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (campaign_text, (base_origin, base_text)) = match text.split_once("\n%%\n") {
        Some((c, b)) => (c.to_string(), ("fuzz.base".to_string(), b.to_string())),
        None => (text.to_string(), base(data.first().copied().unwrap_or(0))),
    };
    let runs = file_u64(&campaign_text, "runs");
    let seed = file_u64(&campaign_text, "seed");
    let inputs = Inputs {
        format: MANIFEST_FORMAT,
        campaign_origin: "fuzz.toml".into(),
        campaign_text,
        base_origin,
        base_text,
        vehicle_origin: "bundled".into(),
        vehicle_toml: vehicle_toml().to_string(),
        runs,
        seed,
    };
    let Ok(c) = Campaign::build(inputs) else {
        return;
    };
    // What builds validates: the nominal plant, the nominal firmware parameters.
    c.vehicle.validate().expect("nominal plant validates");
    let nominal = c.nominal_firmware().expect("nominal firmware parameters");
    for p in Param::ALL {
        assert!(p.def().accepts(nominal.get(p)), "nominal {p}");
    }
    let (pos, euler, _) = c.nominal_start();
    assert!(pos.iter().chain(euler.iter()).all(|v| v.is_finite()));
    let bounded = c.dispersions.iter().all(|d| {
        d.spec.parts().iter().enumerate().all(|(i, p)| {
            p.extremes(d.nominal.get(i).copied().unwrap_or(0.0))
                .is_some()
        })
    });
    let columns = c.columns().len();
    let last = c.inputs.runs - 1;
    for run in [0, 1, last / 2, last.saturating_sub(1), last] {
        let d = c.draw(run);
        assert_eq!(d.values.len(), columns, "run {run}: one value per column");
        assert_eq!(
            d.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            c.draw(run)
                .values
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            "run {run}: a draw is a function of (seed, run)"
        );
        match d.setup {
            Ok(s) => {
                s.vehicle.validate().expect("a drawn plant validates");
                for p in Param::ALL {
                    let v = s.firmware.get(p);
                    assert!(p.def().accepts(v), "run {run}: {p} = {v}");
                }
                for v in s
                    .start_position_enu_m
                    .iter()
                    .chain(s.start_euler_rad.iter())
                {
                    assert!(v.iter().all(|x| x.is_finite()), "run {run}: start {v:?}");
                }
            }
            Err(why) => {
                assert!(!why.is_empty(), "run {run}: refused without a reason");
                assert!(
                    !bounded,
                    "run {run}: bounded draws refused although the build checked them: {why}"
                );
            }
        }
    }
});
