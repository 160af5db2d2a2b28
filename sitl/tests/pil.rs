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

#[test]
fn pil_autopilot_flies_disarmed_and_in_the_air_within_its_budgets() {
    use firmware_core::autopilot::{Autopilot, BootConfig};
    use firmware_core::link::wire::gcs;
    use mavlink::dialects::common as mav;
    use sitl::pil::budget::AUTOPILOT_WORST_STEP_NOW;
    use sitl::plant::Plant;
    use sitl::sim::vehicle::{floating_at_home, Vehicle};
    // GIVEN the whole autopilot in the image beside its host twin, floating at home
    let params = VehicleParams::chen2019();
    let plant = Plant::new(params.clone(), floating_at_home(&params));
    let ap = Autopilot::new(BootConfig::new(1, 38.867, 121.531, 0.0));
    let mut v = Vehicle::new(plant, ap).unwrap();
    v.attach_pil().unwrap();
    let frame = |seq, m: &mav::MavMessage| gcs::frame(seq, m).raw_bytes().to_vec();
    // WHEN a ground station greets, arms (forced) and takes off to 2 m, over 4 s of steps
    let mut out = [0u8; 300];
    for k in 0..4000u64 {
        v.set_link_time(v.now_us());
        match k {
            100 => v.receive(0, &frame(0, &gcs::heartbeat())),
            300 => v.receive(
                0,
                &frame(
                    1,
                    &gcs::command_long(
                        mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                        [1.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                        1,
                        1,
                    ),
                ),
            ),
            350 => v.receive(
                0,
                &frame(
                    2,
                    &gcs::command_long(
                        mav::MavCmd::MAV_CMD_NAV_TAKEOFF,
                        [f32::NAN, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 2.0],
                        1,
                        1,
                    ),
                ),
            ),
            _ => {}
        }
        let a = v.control();
        while v.poll_transmit(&mut out).is_some() {}
        assert_eq!(v.pil_failed(), None);
        v.advance(&a);
    }
    // THEN the image agreed with the host build all along, and flew
    assert!(v.autopilot().is_armed());
    assert!(v.plant().state().position_enu_m.z > 0.5);
    let b = v.finish_pil().unwrap().unwrap();
    assert!(
        b.modes.contains_key("disarmed") && b.modes.contains_key("AIR"),
        "{b:?}"
    );
    // AND its budgets hold: the mean, RAM and flash; the worst step within today's count
    let all = b.all();
    assert!(all.mean() <= MEAN_STEP_INSTRUCTIONS as f64, "{}", b.text());
    assert!(all.worst <= AUTOPILOT_WORST_STEP_NOW, "{}", b.text());
    assert!(
        b.ram_bytes() <= sitl::pil::budget::RAM_BYTES,
        "{}",
        b.text()
    );
    assert!(u64::from(b.hello.flash_bytes) <= sitl::pil::budget::FLASH_BYTES);
    print!("{}", b.text());
}
