//! Disturbances and faults in the plant (issue 5): wind, current, turbulence, d_F / d_M, motor
//! thrust loss, stuck and slow arm servo.

use std::f64::consts::PI;

use nalgebra::Vector3;
use sitl::plant::{Environment, Plant, PlantInput, PlantState, VehicleParams};

fn input(omega: [f64; 4], arm: f64) -> PlantInput {
    PlantInput {
        rotor_omega_cmd_rad_s: omega,
        arm_angle_cmd_rad: arm,
    }
}

fn plant_at(p: VehicleParams, z: f64, omega: [f64; 4], arm: f64) -> Plant {
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, z), [0.0; 3]);
    s.rotor_omega_rad_s = omega;
    s.arm_angle_rad = arm;
    Plant::new(p, s)
}

/// Rotors off deep under water in a current: the drag acts on the relative velocity, so the
/// vehicle is carried along. Level and decoupled per axis, the relative velocity obeys
/// m_k d(dv)/dt = -c |dv| dv, whose solution is dv(t) = dv0 / (1 + c |dv0| t / m_k); vertically it
/// rises at the still-water terminal speed.
#[test]
fn test_current_carries_the_vehicle() {
    let mut p = VehicleParams::chen2019();
    p.environment.current_enu_m_s = [0.3, -0.2, 0.0];
    let m_k = p.vehicle.mass_kg + p.added_mass.m_u_kg;
    let q = 0.5 * p.medium.rho_water_kg_m3 * p.medium.cd_water;
    let (cx, cy) = (q * p.vehicle.area_x_m2, q * p.vehicle.area_y_m2);
    let mut plant = plant_at(p, -8.0, [0.0; 4], 0.0);
    for _ in 0..8000 {
        plant.step(&input([0.0; 4], 0.0));
    }
    let s = plant.state();
    let t = s.t_s;
    let v = s.velocity_enu_m_s();
    assert!(s.position_enu_m.z < -1.0, "still deep");
    let vx = 0.3 - 0.3 / (1.0 + cx * 0.3 * t / m_k);
    let vy = -0.2 + 0.2 / (1.0 + cy * 0.2 * t / m_k);
    assert!((v.x - vx).abs() < 1e-9, "{} vs {vx}", v.x);
    assert!((v.y - vy).abs() < 1e-9, "{} vs {vy}", v.y);
    assert!(v.x > 0.2 && v.y < -0.15, "carried downstream: {v:?}");
    assert!((v.z - 0.644_389_7).abs() < 1e-6, "{v:?}");
}

/// With the spec's default Cda = 0 wind does nothing; with Cda > 0 it pushes a hovering vehicle
/// downwind with the drag force 0.5 rho Cda S |v_rel| v_rel.
#[test]
fn test_wind_acts_through_air_drag_only() {
    let hover = VehicleParams::chen2019().hover_omega_air_rad_s();
    let run = |cd_air: f64, wind: [f64; 3]| {
        let mut p = VehicleParams::chen2019();
        p.medium.cd_air = cd_air;
        p.environment.wind_enu_m_s = wind;
        let mut plant = plant_at(p, 20.0, [hover; 4], 0.0);
        let f0 = plant.loads().forces.air_drag;
        for _ in 0..2000 {
            plant.step(&input([hover; 4], 0.0));
        }
        (f0, *plant.state())
    };
    let (_, calm) = run(0.0, [0.0; 3]);
    let (f, no_drag) = run(0.0, [5.0, 0.0, 0.0]);
    assert_eq!(f, Vector3::zeros());
    assert_eq!(calm, no_drag, "Cda = 0: wind has no effect");
    let (f, windy) = run(1.0, [5.0, 0.0, 0.0]);
    let expect = 0.5 * 1.29 * 1.0 * 1.05e-2 * 25.0;
    assert!((f.x - expect).abs() < 1e-12, "{f:?}");
    assert!(windy.position_enu_m.x > 0.05 && windy.velocity_enu_m_s().x > 0.0);
}

/// Turbulence: zero intensity draws nothing; nonzero intensity moves the vehicle, reproducibly.
#[test]
fn test_turbulence_is_seeded_and_reproducible() {
    let run = |sigma: f64, seed: u64| {
        let mut p = VehicleParams::chen2019();
        p.environment.current_turbulence_m_s = sigma;
        p.environment.seed = seed;
        let mut plant = plant_at(p, -5.0, [0.0; 4], 0.0);
        for _ in 0..3000 {
            plant.step(&input([0.0; 4], 0.0));
        }
        *plant.state()
    };
    assert_eq!(
        run(0.0, 1),
        run(0.0, 99),
        "no turbulence: the seed does not matter"
    );
    let a = run(0.3, 5);
    assert_eq!(a, run(0.3, 5));
    assert_ne!(a, run(0.3, 6));
    assert!(a.position_enu_m.xy().norm() > 1e-3, "gusts push sideways");
}

/// d_F and d_M of eqs. (7)-(8) add straight into the body-frame force and moment.
#[test]
fn test_additive_force_and_moment_disturbance() {
    let p = VehicleParams::chen2019();
    let hover = p.hover_omega_air_rad_s();
    let mut plant = plant_at(p.clone(), 10.0, [hover; 4], 0.0);
    plant.set_environment(Environment {
        force_body_n: [0.6, 0.0, -1.2],
        moment_body_n_m: [0.01, -0.02, 0.005],
        ..Environment::default()
    });
    let (dv, dw) = plant.accelerations();
    assert!((dv - Vector3::new(0.5, 0.0, -1.0)).norm() < 1e-12, "{dv:?}");
    let j = Vector3::new(p.vehicle.jx_kg_m2, p.vehicle.jy_kg_m2, p.vehicle.jz_kg_m2);
    assert!((dw - Vector3::new(0.01, -0.02, 0.005).component_div(&j)).norm() < 1e-12);
}

/// A motor at factor 0 gives neither thrust nor reaction torque; the rest is K of the others.
#[test]
fn test_motor_thrust_factor() {
    let p = VehicleParams::chen2019();
    let mut healthy = plant_at(p.clone(), 10.0, [300.0; 4], 0.0);
    let u = healthy.loads().effort;
    healthy.set_environment(Environment {
        motor_thrust_factor: [0.0, 1.0, 1.0, 1.0],
        ..Environment::default()
    });
    let l = healthy.loads();
    let (kt, kq, a) = (
        p.kt_air(),
        p.kq_air(),
        std::f64::consts::FRAC_1_SQRT_2 * p.vehicle.arm_length_m,
    );
    let o = 300.0f64 * 300.0;
    assert!((l.effort[0] - 0.75 * u[0]).abs() < 1e-12);
    assert!(
        (l.effort[1] - kt * a * (-o - o + o)).abs() < 1e-12,
        "{:?}",
        l.effort
    );
    assert!((l.effort[2] - kt * a * (o - o - o)).abs() < 1e-12);
    assert!((l.effort[3] - kq * (-o + o - o)).abs() < 1e-15);
    // Half thrust on motor 3.
    healthy.set_environment(Environment {
        motor_thrust_factor: [1.0, 1.0, 0.5, 1.0],
        ..Environment::default()
    });
    assert!((healthy.loads().effort[0] - 3.5 * kt * o).abs() < 1e-12);
}

/// Stuck servo holds its angle; a slow one turns at the factor times the rate; healing resumes.
#[test]
fn test_stuck_and_slow_arm_servo() {
    let mut plant = plant_at(VehicleParams::chen2019(), -2.0, [0.0; 4], 0.0);
    plant.set_environment(Environment {
        arm_stuck: true,
        ..Environment::default()
    });
    for _ in 0..1500 {
        plant.step(&input([0.0; 4], PI));
    }
    assert_eq!(plant.state().arm_angle_rad, 0.0);
    plant.set_environment(Environment {
        arm_rate_factor: 0.5,
        ..Environment::default()
    });
    for _ in 0..1000 {
        plant.step(&input([0.0; 4], PI));
    }
    assert!((plant.state().arm_angle_rad - PI / 2.0).abs() < 1e-12);
    plant.set_environment(Environment::default());
    for _ in 0..500 {
        plant.step(&input([0.0; 4], PI));
    }
    assert_eq!(plant.state().arm_angle_rad, PI);
}

/// Invalid runtime settings are replaced by healthy values, never NaN in the state.
#[test]
fn test_invalid_runtime_environment_is_sanitized() {
    let mut plant = plant_at(VehicleParams::chen2019(), 5.0, [0.0; 4], 0.0);
    plant.set_environment(Environment {
        wind_enu_m_s: [f64::NAN, 0.0, 0.0],
        force_body_n: [f64::INFINITY, 0.0, 0.0],
        motor_thrust_factor: [-1.0, 2.0, f64::NAN, 1.0],
        turbulence_time_s: 0.0,
        wind_turbulence_m_s: 1.0,
        ..Environment::default()
    });
    assert!(plant.environment().check().is_ok());
    for _ in 0..100 {
        plant.step(&input([100.0; 4], 0.0));
    }
    let s = plant.state();
    assert!(s.position_enu_m.iter().all(|x| x.is_finite()));
    assert!(s.velocity_body_m_s.iter().all(|x| x.is_finite()));
}
