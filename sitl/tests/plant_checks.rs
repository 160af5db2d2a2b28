//! The five checks at the end of `shared/spec/model.md`, with Table A1 parameters.

use nalgebra::Vector3;
use sitl::plant::{Plant, PlantInput, PlantState, VehicleParams};

fn plant_at(z_m: f64, omega_rad_s: [f64; 4]) -> Plant {
    let mut init = PlantState::at_rest(Vector3::new(0.0, 0.0, z_m), [0.0; 3]);
    init.rotor_omega_rad_s = omega_rad_s;
    Plant::new(VehicleParams::chen2019(), init)
}

fn hold(omega_rad_s: [f64; 4]) -> PlantInput {
    PlantInput {
        rotor_omega_cmd_rad_s: omega_rad_s,
        arm_angle_cmd_rad: 0.0,
    }
}

/// Check 1: air, all rotors at sqrt(m g / (4 kT_air)) ~ 202.4 rad/s, level: no acceleration.
#[test]
fn check1_hover_in_air_has_no_acceleration() {
    let p = VehicleParams::chen2019();
    let omega = p.hover_omega_air_rad_s();
    assert!((omega - 202.4).abs() < 0.05, "hover speed {omega}");
    let mut plant = plant_at(10.0, [omega; 4]);
    let (dv, dw) = plant.accelerations();
    assert!(dv.norm() < 1e-12, "dv/dt = {dv:?}");
    assert!(dw.norm() < 1e-12, "dw/dt = {dw:?}");
    for _ in 0..5000 {
        plant.step(&hold([omega; 4]));
    }
    let s = plant.state();
    assert!(
        (s.position_enu_m - Vector3::new(0.0, 0.0, 10.0)).norm() < 1e-9,
        "{s:?}"
    );
    assert!(s.velocity_body_m_s.norm() < 1e-9);
    assert!(s.rates_body_rad_s.norm() < 1e-12);
}

/// Check 2: air, rotors stopped, from rest at h = 10 m, Cda = 0: h(t) = 10 - g t^2 / 2 until the
/// layer (RK4 is exact on a quadratic, so only rounding remains).
#[test]
fn check2_free_fall_in_air_is_parabolic_until_the_layer() {
    let mut plant = plant_at(10.0, [0.0; 4]);
    let g = 9.81;
    let mut steps = 0;
    loop {
        plant.step(&hold([0.0; 4]));
        steps += 1;
        let s = plant.state();
        if s.position_enu_m.z <= 0.25 {
            break;
        }
        let t = s.t_s;
        let expect = 10.0 - 0.5 * g * t * t;
        assert!(
            (s.position_enu_m.z - expect).abs() < 1e-9,
            "t {t}: h {} expected {expect}",
            s.position_enu_m.z
        );
        assert!((s.velocity_enu_m_s().z + g * t).abs() < 1e-9);
        assert!(s.position_enu_m.xy().norm() == 0.0);
    }
    // Reaches the layer top at t = sqrt(2 (10 - 0.25) / g) = 1.4099 s.
    let t_layer = (2.0 * 9.75 / g).sqrt();
    assert!(
        (plant.state().t_s - t_layer).abs() <= 0.001,
        "{}",
        plant.state().t_s
    );
    assert!(steps > 1400);
}

/// Check 3: deep water (h = -5 m), rotors stopped, level: rises toward the terminal speed
/// sqrt(2 (rho_w g V - m g) / (rho_w Cdw Sz)) ~ 0.644 m/s.
#[test]
fn check3_deep_water_rises_at_terminal_speed() {
    let p = VehicleParams::chen2019();
    let v_term = (2.0 * p.net_buoyancy_n()
        / (p.medium.rho_water_kg_m3 * p.medium.cd_water * p.vehicle.area_z_m2))
        .sqrt();
    assert!((v_term - 0.644).abs() < 0.001, "terminal speed {v_term}");
    let mut plant = plant_at(-5.0, [0.0; 4]);
    for _ in 0..3000 {
        plant.step(&hold([0.0; 4]));
    }
    let s = plant.state();
    assert!(
        s.position_enu_m.z < -0.25 - 1.0,
        "still deep: {}",
        s.position_enu_m.z
    );
    assert!(
        (s.velocity_body_m_s.z - v_term).abs() < 1e-9,
        "w = {}",
        s.velocity_body_m_s.z
    );
    assert!(s.velocity_body_m_s.xy().norm() < 1e-15);
    let e = s.euler_rad();
    assert!(e.iter().all(|a| a.abs() < 1e-15), "stays level: {e:?}");
}

/// Check 4: at rest on the surface, rotors stopped: settles where ks = m / (rho_w V) = 0.6, i.e.
/// h = eps (1 - 2 ks) = -0.05 m. Only the quadratic drag damps the heave, so the oscillation dies
/// slowly (amplitude ~ 1/t): check the static equilibrium exactly, the mean of the motion, and
/// that the amplitude decays.
#[test]
fn check4_floats_at_minus_5_cm() {
    let (_, dv) = plant_at(-0.05, [0.0; 4]).accelerations();
    assert!(dv.norm() < 1e-12, "equilibrium at -0.05 m: dw/dt {dv:?}");
    let (dv_above, _) = plant_at(-0.04, [0.0; 4]).accelerations();
    let (dv_below, _) = plant_at(-0.06, [0.0; 4]).accelerations();
    assert!(dv_above.z < 0.0 && dv_below.z > 0.0, "and it is stable");

    let mut plant = plant_at(0.0, [0.0; 4]);
    let window = 10_000; // 10 s, about 7 heave periods
    let mut amplitude = Vec::new();
    let mut mean = Vec::new();
    for _ in 0..6 {
        let (mut amp, mut sum) = (0.0f64, 0.0);
        for _ in 0..window {
            plant.step(&hold([0.0; 4]));
            let z = plant.state().position_enu_m.z;
            amp = amp.max((z + 0.05).abs());
            sum += z;
        }
        amplitude.push(amp);
        mean.push(sum / window as f64);
    }
    assert!(amplitude[0] > 0.04, "starts 5 cm off: {amplitude:?}");
    assert!(
        amplitude.windows(2).all(|w| w[1] < w[0]),
        "decays: {amplitude:?}"
    );
    assert!(amplitude[5] < 0.002, "{amplitude:?}");
    assert!(
        (mean[5] + 0.05).abs() < 2e-4,
        "mean h over the last 10 s: {}",
        mean[5]
    );
    let s = plant.state();
    assert!(s.position_enu_m.xy().norm() == 0.0 && s.euler_rad() == [0.0; 3]);
}

/// Check 5a: equal rotor speeds give no roll, pitch or yaw moment, in every medium.
#[test]
fn check5_equal_speeds_give_no_moment() {
    for z in [10.0, 0.1, 0.0, -0.1, -5.0] {
        for arm in [0.0, std::f64::consts::PI] {
            let mut init = PlantState::at_rest(Vector3::new(0.0, 0.0, z), [0.0; 3]);
            init.rotor_omega_rad_s = [300.0; 4];
            init.arm_angle_rad = arm;
            let plant = Plant::new(VehicleParams::chen2019(), init);
            let l = plant.loads();
            assert_eq!(l.moments.rotor, Vector3::zeros(), "z {z} arm {arm}");
            assert_eq!(l.moments.gyro, Vector3::zeros());
            assert_eq!(&l.effort[1..], &[0.0; 3]);
            assert!(l.effort[0] > 0.0);
        }
    }
}

/// Check 5b: a roll step from U2 alone gives dp/dt = U2 / Jx at the first step in air.
#[test]
fn check5_roll_step_gives_u2_over_jx() {
    let p = VehicleParams::chen2019();
    // O1 = O4 > O2 = O3: U2 > 0, U3 = U4 = 0 and Omega_r = 0 (no gyroscopic term).
    let (a, b) = (250.0, 150.0);
    let omega = [a, b, b, a];
    let u2 = std::f64::consts::FRAC_1_SQRT_2
        * p.kt_air()
        * p.vehicle.arm_length_m
        * (a * a - b * b - b * b + a * a);
    let mut plant = plant_at(10.0, omega);
    let (_, dw) = plant.accelerations();
    let expect = u2 / p.vehicle.jx_kg_m2;
    assert!(
        ((dw.x - expect) / expect).abs() < 1e-12,
        "{} vs {expect}",
        dw.x
    );
    assert_eq!((dw.y, dw.z), (0.0, 0.0));
    plant.step(&hold(omega));
    let s = plant.state();
    let dt = p.dt_s();
    assert!(((s.rates_body_rad_s.x / dt - expect) / expect).abs() < 1e-9);
    assert_eq!(s.rates_body_rad_s.y, 0.0);
    assert_eq!(s.rates_body_rad_s.z, 0.0);
}
