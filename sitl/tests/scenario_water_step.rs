//! Issue 3, Section 5.2 in closed loop (simulated time): from floating at O on the surface to
//! T(-1, -1, -1) underwater: the target below the surface starts the arm flip on its own; within
//! 0.1 m of T by t = 10 s and held there to the end of the run.

use firmware_core::flight::MediumMode;
use sitl::plant::VehicleParams;
use sitl::scenario::{run, RunOptions, Scenario};

#[test]
fn water_step_within_0_1_m_of_t_by_10_s_and_held() {
    let sc = Scenario::bundled("water-step").unwrap();
    assert!(
        sc.duration_s >= 15.0,
        "the hold is checked for 5 s after t = 10 s"
    );
    let r = run(
        &sc,
        &VehicleParams::chen2019(),
        RunOptions {
            record: true,
            progress: false,
        },
    )
    .unwrap();
    let t = [-1.0, -1.0, -1.0];
    let mut worst = 0.0f64;
    for s in r.samples.iter().filter(|s| s.t_s >= 10.0) {
        let d = (0..3)
            .map(|i| (s.position_enu_m[i] - t[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        worst = worst.max(d);
        assert_eq!(s.mode, MediumMode::Water, "t = {:.2}", s.t_s);
    }
    assert!(worst <= 0.1, "farthest from T after 10 s: {worst:.3} m");
    // it got there through the Figure 5 sequence, arms flipped to pi
    let modes: Vec<MediumMode> = r.summary.modes.iter().map(|m| m.1).collect();
    for m in [
        MediumMode::EntryFlip,
        MediumMode::EntryDive,
        MediumMode::Water,
    ] {
        assert!(modes.contains(&m), "{modes:?}");
    }
    assert!((r.summary.arm_max_rad - std::f64::consts::PI).abs() < 0.05);
}
