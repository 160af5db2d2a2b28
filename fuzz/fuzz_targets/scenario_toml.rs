//! The scenario loader (`sitl::scenario::file::Scenario::from_toml_str`) on any text. No panic;
//! whatever loads has its parameters in range, builds its plant and firmware parameters or says
//! why not, starts from a finite state (also as the firmware's f32 feedback) and asks for finite setpoints over its whole duration.
#![no_main]

use firmware_core::flight::Setpoint;
use libfuzzer_sys::fuzz_target;
use sitl::plant::params::VehicleParams;
use sitl::scenario::file::Scenario;
use std::sync::OnceLock;

fn chen2019() -> &'static VehicleParams {
    static P: OnceLock<VehicleParams> = OnceLock::new();
    P.get_or_init(VehicleParams::chen2019)
}

fn finite(sp: &Setpoint) -> bool {
    sp.position_enu_m
        .iter()
        .chain(sp.velocity_enu_m_s.iter())
        .chain([sp.yaw_rad].iter())
        .all(|v| v.is_finite())
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(sc) = Scenario::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    assert!(sc.duration_s.is_finite() && sc.duration_s > 0.0);
    let Ok(vehicle) = sc.vehicle(chen2019()) else {
        return;
    };
    vehicle.validate().expect("the scenario's plant is valid");
    if let Ok(store) = sc.firmware_params(&vehicle) {
        for (k, v) in &sc.params {
            let p = firmware_core::params::Param::from_name(k).expect("a known parameter");
            assert_eq!(store.get(p), *v as f32, "{k}");
        }
    }
    let s = sc.start_state(&vehicle);
    assert!(
        s.position_enu_m.iter().all(|v| v.is_finite()),
        "start {s:?}"
    );
    assert!(s.arm_angle_rad.is_finite(), "start {s:?}");
    // What the firmware is handed of it (f32).
    let fb = sitl::bridge::feedback(&s);
    let fb_finite = fb
        .position_enu_m
        .iter()
        .chain(fb.velocity_enu_m_s.iter())
        .chain(fb.attitude_q.iter())
        .chain(fb.euler_rad.iter())
        .chain([fb.arm_angle_rad].iter())
        .all(|v| v.is_finite());
    assert!(fb_finite, "start feedback {fb:?}");
    for k in 0..=8 {
        let t = sc.duration_s * k as f64 / 8.0;
        for z in [-2.0, -0.05, 0.0, 0.05, 2.0] {
            let (sp, ideal) = sc.trajectory.setpoint(t, z, 0.1);
            assert!(finite(&sp), "t {t} z {z}: {sp:?}");
            assert!(
                ideal.iter().all(|v| v.is_finite()),
                "t {t} z {z}: {ideal:?}"
            );
        }
    }
    for leg in sc.trajectory.legs() {
        assert!(leg.length_m().is_finite(), "{leg:?}");
    }
});
