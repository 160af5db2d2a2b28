//! The replay input reader (`sitl::replay::parse_inputs`, `inputs.csv`) on any text. No panic;
//! what loads is at least one row, every value finite, time never decreasing, rotor speeds not
//! negative, arm angles in [0, pi], and the replay's start state finite.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(rows) = sitl::replay::parse_inputs(text, "inputs.csv") else {
        return;
    };
    assert!(!rows.is_empty());
    let mut t = f64::NEG_INFINITY;
    for r in &rows {
        assert!(r.t_s.is_finite() && r.t_s >= t, "t {} after {t}", r.t_s);
        t = r.t_s;
        let w = r.input.rotor_omega_cmd_rad_s;
        assert!(w.iter().all(|x| x.is_finite() && *x >= 0.0), "{w:?}");
        let arm = r.input.arm_angle_cmd_rad;
        assert!((0.0..=std::f64::consts::PI).contains(&arm), "arm {arm}");
    }
    let s = sitl::replay::initial_state([0.0; 6], &rows[0]);
    assert!(s.rotor_omega_rad_s.iter().all(|x| x.is_finite()));
});
