//! Issue 21: the firmware built for thumbv7em in QEMU's netduinoplus2 (processor in the loop).
//! Needs `qemu-system-arm` and the firmware-pil image (scripts/test.sh installs and builds both;
//! docs/pil.md). Counts under `-icount` are deterministic: the budgets are held exactly.

use firmware_core::pil::{self, Kind, Target};
use sitl::pil::budget::{MEAN_STEP_INSTRUCTIONS, WORST_STEP_INSTRUCTIONS};
use sitl::pil::image::{image_path, Image};
use sitl::plant::VehicleParams;
use sitl::scenario::{RunOptions, Scenario};
use sitl::sim::state_csv::StateCsv;

/// The cross-medium scenario cut after the water entry (AIR, the whole entry, WATER).
fn short_crossing() -> Scenario {
    let mut sc = Scenario::bundled("cross-medium").unwrap();
    sc.duration_s = 17.0;
    sc.log_rate_hz = 1000.0;
    sc
}

#[test]
fn pil_crossing_equals_the_host_build_and_holds_the_budgets() {
    // GIVEN the short crossing scenario
    let sc = short_crossing();
    let p = VehicleParams::chen2019();
    let opts = RunOptions {
        record: true,
        progress: false,
    };
    // WHEN it is flown by the host build and by the image in QEMU
    let mut host_csv = StateCsv::new(Vec::new()).unwrap();
    let host = sitl::scenario::run_to_csv(&sc, &p, opts, &mut host_csv).unwrap();
    let mut pil_csv = StateCsv::new(Vec::new()).unwrap();
    let (pil, budget) =
        sitl::scenario::fly::run_to_csv_pil(&sc, &p, opts, Some(&mut pil_csv)).unwrap();
    // THEN (every step's commands were checked equal on the way) the state CSVs are the same
    // bytes, and the flight crossed into the water
    let (a, b) = (
        host_csv.into_inner().unwrap(),
        pil_csv.into_inner().unwrap(),
    );
    assert!(a.len() > 100_000);
    assert!(a == b, "the state CSVs differ");
    assert_eq!(host.events, pil.events);
    assert!(
        pil.summary.water_entry_s.is_some(),
        "never entered the water"
    );
    // AND the image counted every step, in every mode the scenario flies
    let all = budget.all();
    assert_eq!(all.steps, 17_000);
    for mode in ["AIR", "ENTRY_DECEL", "ENTRY_FLIP", "ENTRY_DIVE", "WATER"] {
        assert!(
            budget.modes.contains_key(mode),
            "{mode} missing: {budget:?}"
        );
    }
    // AND the budgets hold (instructions per step, RAM, flash)
    assert!(all.worst > 1_000, "{all:?}");
    assert!(all.worst <= WORST_STEP_INSTRUCTIONS, "{}", budget.text());
    assert!(
        all.mean() <= MEAN_STEP_INSTRUCTIONS as f64,
        "{}",
        budget.text()
    );
    assert!(budget.violations().is_empty(), "{}", budget.text());
    assert!(
        budget.stack_bytes > 1_000,
        "stack not measured: {}",
        budget.text()
    );
}

/// An image booted as a flight controller, ready for steps.
fn booted() -> Image {
    let mut image = Image::start(&image_path().unwrap()).unwrap();
    let boot = firmware_core::autopilot::BootConfig::new(1, 0.0, 0.0, 0.0);
    image
        .boot(
            Target::FlightController,
            &boot,
            &firmware_core::params::ParamStore::new(),
            None,
        )
        .unwrap();
    image
}

#[test]
fn pil_corrupted_or_out_of_order_frames_end_the_run_with_a_clear_error() {
    // GIVEN a booted image, WHEN a frame arrives with a flipped bit
    let mut image = booted();
    let mut f = [0u8; pil::MAX_FRAME];
    let n = pil::encode(Kind::End, image.next_tx_seq(), &[], &mut f);
    f[5] ^= 0x10;
    image.inject_raw(&f[..n]).unwrap();
    // THEN the image refuses it and says why
    let e = format!("{:#}", image.recv().unwrap_err());
    assert!(e.contains("CRC mismatch"), "{e}");

    // GIVEN another, WHEN a frame arrives out of order (one number skipped)
    let mut image = booted();
    let n = pil::encode(Kind::End, image.next_tx_seq() + 1, &[], &mut f);
    image.inject_raw(&f[..n]).unwrap();
    // THEN likewise
    let e = format!("{:#}", image.recv().unwrap_err());
    assert!(e.contains("lost or out of order"), "{e}");
}
