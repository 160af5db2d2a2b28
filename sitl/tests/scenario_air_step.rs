//! Issue 3, Section 5.1 in closed loop (simulated time): from floating at O on the surface to
//! T(5, 5, 5): within 0.25 m of T by t = 5 s (and staying), overshoot at most 15 %, steady
//! U1 = m g within 1 %.

use sitl::plant::VehicleParams;
use sitl::scenario::{run, RunOptions, Sample, Scenario};

const T: [f64; 3] = [5.0, 5.0, 5.0];

fn dist(s: &Sample) -> f64 {
    (0..3)
        .map(|i| (s.position_enu_m[i] - T[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn fly() -> sitl::scenario::Run {
    let sc = Scenario::bundled("air-step").unwrap();
    run(
        &sc,
        &VehicleParams::chen2019(),
        RunOptions {
            record: true,
            progress: false,
        },
    )
    .unwrap()
}

#[test]
fn air_step_within_0_25_m_of_t_by_5_s_and_stays() {
    let r = fly();
    let late: Vec<&Sample> = r.samples.iter().filter(|s| s.t_s >= 5.0).collect();
    assert!(!late.is_empty());
    let worst = late.iter().map(|s| dist(s)).fold(0.0, f64::max);
    assert!(worst <= 0.25, "farthest from T after 5 s: {worst:.3} m");
    assert!(
        r.summary.settled_s.unwrap() <= 5.0,
        "{:?}",
        r.summary.settled_s
    );
}

#[test]
fn air_step_overshoot_at_most_15_percent() {
    let r = fly();
    let along = r.summary.overshoot_pct.unwrap();
    let axis = r.summary.axis_overshoot_pct.unwrap();
    assert!(along <= 15.0, "overshoot along O->T {along:.2} %");
    assert!(axis <= 15.0, "largest per-axis overshoot {axis:.2} %");
}

#[test]
fn air_step_steady_u1_is_m_g_within_1_percent() {
    // From the plant's own rotor speeds over the last second: U1 = kT sum(Omega_i^2), eq. (3).
    let p = VehicleParams::chen2019();
    let r = fly();
    let end = r.samples.last().unwrap().t_s;
    let tail: Vec<&Sample> = r.samples.iter().filter(|s| s.t_s >= end - 1.0).collect();
    let mg = p.vehicle.mass_kg * p.medium.gravity_m_s2;
    for s in &tail {
        let u1 = p.kt_air() * s.rotor_omega_rad_s.iter().map(|w| w * w).sum::<f64>();
        assert!(
            (u1 / mg - 1.0).abs() <= 0.01,
            "t = {:.2}: U1 = {u1:.4} N vs m g = {mg:.4} N",
            s.t_s
        );
        // the firmware's own account of U1 agrees
        assert!(
            (s.effort[0] / mg - 1.0).abs() <= 0.01,
            "firmware U1 {:.4}",
            s.effort[0]
        );
    }
}

#[test]
fn air_step_is_deterministic() {
    let a = fly();
    let b = fly();
    assert_eq!(a.samples, b.samples);
}
