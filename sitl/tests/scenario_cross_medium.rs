//! Issue 3, Section 5.3 in closed loop (simulated time): the sine path through the surface goes
//! down through the layer and back up, with a full arm flip each way, vertically inside the layer,
//! and never beyond 0.6 rad of roll or pitch.

use std::f64::consts::PI;

use firmware_core::flight::MediumMode;
use sitl::plant::VehicleParams;
use sitl::scenario::{run, RunOptions, Scenario};

/// "Vertical inside the layer": the horizontal distance from the point where the vehicle entered
/// the layer stays within 0.1 m (a fifth of the 0.5 m layer: within ~11 degrees of vertical).
const LAYER_DRIFT_MAX_M: f64 = 0.1;

#[test]
fn cross_medium_goes_down_and_back_up_with_full_flips_vertical_in_the_layer() {
    let sc = Scenario::bundled("cross-medium").unwrap();
    let p = VehicleParams::chen2019();
    let eps = p.medium.eps_m;
    let r = run(
        &sc,
        &p,
        RunOptions {
            record: true,
            progress: false,
        },
    )
    .unwrap();
    let s = &r.summary;

    // down through the layer, then back up above it
    let entry = s.water_entry_s.expect("never went below the layer");
    let exit = s.water_exit_s.expect("never came back above the layer");
    assert!(exit > entry);
    assert!(
        r.samples.iter().any(|x| x.position_enu_m[2] < -eps - 0.5),
        "not really underwater"
    );
    assert!(
        r.samples
            .iter()
            .any(|x| x.t_s > exit && x.position_enu_m[2] > eps + 0.5),
        "not really back in the air"
    );

    // the Figure 5 sequence, in order
    use MediumMode::*;
    let modes: Vec<MediumMode> = s.modes.iter().map(|m| m.1).collect();
    let want = [
        Air, EntryDecel, EntryFlip, EntryDive, Water, ExitFlip, ExitAccel, Air,
    ];
    assert_eq!(modes, want, "{:?}", s.modes);

    // a full flip each way: arms measured at pi in the water, back at 0 in the air afterwards
    let at_pi = r
        .samples
        .iter()
        .find(|x| (x.arm_angle_rad - PI).abs() < 0.01)
        .expect("arms never reached pi");
    assert!(
        r.samples
            .iter()
            .any(|x| x.t_s > at_pi.t_s && x.arm_angle_rad < 0.01),
        "arms never came back"
    );
    for x in r.samples.iter().filter(|x| x.mode == Water) {
        assert!(
            (x.arm_angle_rad - PI).abs() < 0.05,
            "t = {:.2}: arms at {:.3} in WATER",
            x.t_s,
            x.arm_angle_rad
        );
    }

    // vertical inside the layer (both crossings; the lift-off from the start is vertical too)
    assert!(
        s.layer_drift_m <= LAYER_DRIFT_MAX_M,
        "horizontal drift in the layer {:.3} m",
        s.layer_drift_m
    );

    // never beyond 0.6 rad of roll or pitch
    assert!(
        s.peak_roll_rad < 0.6,
        "peak roll {:.3} rad",
        s.peak_roll_rad
    );
    assert!(
        s.peak_pitch_rad < 0.6,
        "peak pitch {:.3} rad",
        s.peak_pitch_rad
    );
}
