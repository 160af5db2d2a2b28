//! Properties the physics must keep: determinism, continuity across the layer, the flip,
//! attitude conventions, conservation where nothing dissipates, motor and servo dynamics.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};
use sitl::plant::{
    euler_to_quaternion, quaternion_to_euler, Environment, Loads, Plant, PlantInput, PlantState,
    VehicleParams,
};

fn input(omega: [f64; 4], arm: f64) -> PlantInput {
    PlantInput {
        rotor_omega_cmd_rad_s: omega,
        arm_angle_cmd_rad: arm,
    }
}

/// A varied command schedule: climb, roll and yaw unbalance, drop, flip, dive.
fn schedule(k: u64) -> PlantInput {
    let t = k as f64 * 0.001;
    if t < 1.0 {
        input([260.0, 255.0, 262.0, 250.0], 0.0)
    } else if t < 2.5 {
        input([195.0, 205.0, 198.0, 210.0], 0.0)
    } else if t < 5.0 {
        input([0.0; 4], PI)
    } else {
        input([650.0, 640.0, 660.0, 655.0], PI)
    }
}

fn run(params: VehicleParams, steps: u64) -> Vec<PlantState> {
    let mut plant = Plant::new(
        params,
        PlantState::at_rest(Vector3::new(0.0, 0.0, 0.3), [0.02, -0.01, 0.5]),
    );
    (0..steps)
        .map(|k| {
            plant.step(&schedule(k));
            *plant.state()
        })
        .collect()
}

fn bits(s: &PlantState) -> Vec<u64> {
    let q = s.attitude.quaternion();
    let mut v: Vec<f64> = vec![s.t_s, q.w, q.i, q.j, q.k, s.arm_angle_rad];
    v.extend(s.position_enu_m.iter());
    v.extend(s.velocity_body_m_s.iter());
    v.extend(s.rates_body_rad_s.iter());
    v.extend(s.rotor_omega_rad_s.iter());
    v.into_iter().map(f64::to_bits).collect()
}

#[test]
fn test_same_inputs_give_bit_identical_trajectories() {
    let mut p = VehicleParams::chen2019();
    p.rotor.motor_lag_s = 0.03;
    p.medium.cd_air = 1.0;
    p.environment.wind_enu_m_s = [2.0, -1.0, 0.0];
    p.environment.wind_turbulence_m_s = 1.0;
    p.environment.current_turbulence_m_s = 0.2;
    p.environment.seed = 42;
    let a = run(p.clone(), 9000);
    let b = run(p.clone(), 9000);
    assert!(a.iter().zip(&b).all(|(x, y)| bits(x) == bits(y)));
    // The turbulence is really in it: another seed gives another trajectory.
    p.environment.seed = 43;
    let c = run(p, 9000);
    assert_ne!(bits(a.last().unwrap()), bits(c.last().unwrap()));
    // And the run went through air, the layer and the water.
    assert!(a.iter().any(|s| s.position_enu_m.z > 1.0));
    assert!(
        a.iter().any(|s| s.position_enu_m.z < -0.25),
        "below the layer"
    );
}

fn loads_at(z: f64) -> Loads {
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, z), [0.2, -0.15, 0.4]);
    s.velocity_body_m_s = Vector3::new(0.7, -0.4, -1.2);
    s.rates_body_rad_s = Vector3::new(0.5, -0.3, 0.8);
    s.rotor_omega_rad_s = [400.0, 350.0, 420.0, 380.0];
    s.arm_angle_rad = 0.6;
    let mut p = VehicleParams::chen2019();
    p.medium.cd_air = 1.0; // so the air drag term takes part in the blend
    Plant::new(p, s).loads()
}

fn components(l: &Loads) -> Vec<(String, f64)> {
    let f = &l.forces;
    let m = &l.moments;
    let named = [
        ("gravity", f.gravity),
        ("buoyancy", f.buoyancy),
        ("water_drag", f.water_drag),
        ("air_drag", f.air_drag),
        ("thrust", f.thrust),
        ("buoyancy_moment", m.buoyancy),
        ("waterplane", m.waterplane),
        ("rot_drag", m.rot_drag),
        ("rotor_moment", m.rotor),
        ("gyro", m.gyro),
    ];
    let mut out = Vec::new();
    for (n, v) in named {
        for (i, x) in v.iter().enumerate() {
            out.push((format!("{n}[{i}]"), *x));
        }
    }
    out
}

/// Across h = -eps, 0, +eps every force and moment changes by at most its slope times the step
/// in h: no jump. (A jump, e.g. full buoyancy switching on, would be ~20 N.)
#[test]
fn test_no_jump_in_any_load_across_the_layer() {
    let eps = 0.25;
    // The steepest slope in h: buoyancy rho g V / (2 eps) ~ 39 N/m, thrust (kT_air - kT_water)
    // sum(O^2) / (2 eps) ~ 85 N/m, drag and moments below that. 200 N/m bounds them all.
    let slope_bound = 200.0;
    for h0 in [-eps, 0.0, eps] {
        for d in [1e-6, 1e-9] {
            let (below, above) = (components(&loads_at(h0 - d)), components(&loads_at(h0 + d)));
            for ((name, a), (_, b)) in below.iter().zip(&above) {
                assert!(
                    (a - b).abs() <= slope_bound * 2.0 * d + 1e-12,
                    "h {h0} d {d}: {name} jumps {a} -> {b}"
                );
            }
        }
    }
    // A sweep through the whole layer: consecutive samples never differ by more than the slope.
    let dh = 1e-4;
    let mut prev = components(&loads_at(-0.4));
    let mut moved = 0.0f64;
    for i in 1..=8000 {
        let cur = components(&loads_at(-0.4 + i as f64 * dh));
        for ((name, a), (_, b)) in prev.iter().zip(&cur) {
            assert!(
                (a - b).abs() <= slope_bound * dh,
                "at h {}: {name} {a} -> {b}",
                -0.4 + i as f64 * dh
            );
            moved = moved.max((a - b).abs());
        }
        prev = cur;
    }
    assert!(moved > 1e-3, "the sweep really crosses the blend");
    // And the blend is complete outside the layer.
    let (air, water) = (loads_at(0.3), loads_at(-0.3));
    assert_eq!((air.ks, water.ks), (0.0, 1.0));
    assert_eq!(air.forces.buoyancy, Vector3::zeros());
    assert_eq!(water.forces.air_drag, Vector3::zeros());
    assert_eq!(air.moments.waterplane, Vector3::zeros());
    assert_eq!(water.moments.waterplane, Vector3::zeros());
}

/// A full flip reverses thrust and yaw torque (and the roll/pitch moments) exactly.
#[test]
fn test_full_flip_reverses_thrust_and_yaw_torque() {
    let omega = [300.0, 200.0, 320.0, 180.0]; // yaw-unbalanced
    for z in [5.0, 0.0, -2.0] {
        let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, z), [0.0; 3]);
        s.rotor_omega_rad_s = omega;
        let air = Plant::new(VehicleParams::chen2019(), s).loads();
        s.arm_angle_rad = PI;
        let water = Plant::new(VehicleParams::chen2019(), s).loads();
        assert!(air.forces.thrust.z > 0.0 && air.moments.rotor.z != 0.0);
        assert_eq!(water.forces.thrust, -air.forces.thrust, "z {z}");
        assert_eq!(water.moments.rotor, -air.moments.rotor, "z {z}");
        assert_eq!(
            water.effort, air.effort,
            "U itself does not change, its direction does"
        );
    }
}

/// The servo turns at pi / flip_time, ends exactly on the command, and the thrust axis follows.
#[test]
fn test_flip_at_constant_servo_rate() {
    let p = VehicleParams::chen2019();
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, -3.0), [0.0; 3]);
    s.rotor_omega_rad_s = [500.0; 4];
    let mut plant = Plant::new(p, s);
    let mut last = 0.0;
    for k in 1..=1200 {
        plant.step(&input([500.0; 4], PI));
        let a = plant.state().arm_angle_rad;
        if k <= 1000 {
            assert!((a - PI * k as f64 / 1000.0).abs() < 1e-12, "step {k}: {a}");
        }
        if k == 500 {
            assert!(
                plant.loads().forces.thrust.z.abs() < 1e-9,
                "arms sideways: no axial thrust"
            );
        }
        assert!(a >= last);
        last = a;
    }
    assert_eq!(plant.state().arm_angle_rad, PI);
    assert!(plant.loads().forces.thrust.z < 0.0);
    // And back.
    for _ in 0..1000 {
        plant.step(&input([500.0; 4], 0.0));
    }
    assert_eq!(plant.state().arm_angle_rad, 0.0);
}

/// Paper eq. (1), R_eb = C_phi C_theta C_psi, printed element by element.
fn r_eb_eq1(phi: f64, th: f64, psi: f64) -> Matrix3<f64> {
    let (sf, cf, st, ct, sp, cp) = (
        phi.sin(),
        phi.cos(),
        th.sin(),
        th.cos(),
        psi.sin(),
        psi.cos(),
    );
    Matrix3::new(
        ct * cp,
        ct * sp,
        -st,
        st * sf * cp - cf * sp,
        st * sf * sp + cf * cp,
        sf * ct,
        st * cf * cp + sf * sp,
        st * cf * sp - sf * cp,
        cf * ct,
    )
}

#[test]
fn test_euler_quaternion_round_trip_and_eq1_convention() {
    let n = 24;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let roll = -PI + 2.0 * PI * (i as f64 + 0.5) / n as f64;
                let pitch = -1.55 + 3.1 * j as f64 / (n - 1) as f64;
                let yaw = -PI + 2.0 * PI * (k as f64 + 0.5) / n as f64;
                let q = euler_to_quaternion([roll, pitch, yaw]);
                let back = quaternion_to_euler(&q);
                for (a, b) in back.iter().zip([roll, pitch, yaw]) {
                    assert!((a - b).abs() < 1e-9, "{:?} -> {back:?}", [roll, pitch, yaw]);
                }
                // The quaternion is body -> ENU, so its matrix transposed is eq. (1)'s R_eb.
                let r_eb = q.to_rotation_matrix().matrix().transpose();
                assert!((r_eb - r_eb_eq1(roll, pitch, yaw)).abs().max() < 1e-14);
            }
        }
    }
    // velocity_enu = R_be v_b (eq. 6): a body moving forward while yawed 90 degrees goes north.
    let mut s = PlantState::at_rest(Vector3::zeros(), [0.0, 0.0, PI / 2.0]);
    s.velocity_body_m_s = Vector3::new(1.0, 0.0, 0.0);
    assert!((s.velocity_enu_m_s() - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-15);
}

/// Rotors off in air, nothing dissipates: the angular momentum in the inertial frame is
/// constant while the body tumbles (checks w x Jw and the quaternion kinematics), and the
/// quaternion stays unit.
#[test]
fn test_torque_free_tumble_conserves_angular_momentum() {
    let p = VehicleParams::chen2019();
    let j = Vector3::new(p.vehicle.jx_kg_m2, p.vehicle.jy_kg_m2, p.vehicle.jz_kg_m2);
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, 1000.0), [0.3, 0.2, 0.1]);
    s.rates_body_rad_s = Vector3::new(1.0, 4.0, -2.0);
    let mut plant = Plant::new(p, s);
    let l0 = plant.state().attitude * j.component_mul(&plant.state().rates_body_rad_s);
    let e0 = 0.5
        * plant
            .state()
            .rates_body_rad_s
            .dot(&j.component_mul(&plant.state().rates_body_rad_s));
    for _ in 0..3000 {
        plant.step(&input([0.0; 4], 0.0));
    }
    let st = plant.state();
    let l1 = st.attitude * j.component_mul(&st.rates_body_rad_s);
    let e1 = 0.5
        * st.rates_body_rad_s
            .dot(&j.component_mul(&st.rates_body_rad_s));
    assert!((l1 - l0).norm() < 1e-9 * l0.norm(), "{l0:?} -> {l1:?}");
    assert!(((e1 - e0) / e0).abs() < 1e-9);
    assert!((st.attitude.quaternion().norm() - 1.0).abs() < 1e-15);
    assert!(
        (st.rates_body_rad_s - Vector3::new(1.0, 4.0, -2.0)).norm() > 0.1,
        "it really tumbled"
    );
}

/// Motor lag: first-order response, exact at any step; saturation at Omega_max.
#[test]
fn test_motor_lag_and_saturation() {
    let mut p = VehicleParams::chen2019();
    p.rotor.motor_lag_s = 0.05;
    let max = p.omega_max_rad_s();
    let mut plant = Plant::new(
        p,
        PlantState::at_rest(Vector3::new(0.0, 0.0, 50.0), [0.0; 3]),
    );
    for _ in 0..50 {
        plant.step(&input([400.0, 2000.0, -10.0, f64::NAN], 0.0));
    }
    let o = plant.state().rotor_omega_rad_s;
    let frac = 1.0 - (-1.0f64).exp();
    assert!(
        (o[0] - 400.0 * frac).abs() < 1e-9,
        "one time constant: {}",
        o[0]
    );
    assert!(
        (o[1] - max * frac).abs() < 1e-9,
        "command limited to Omega_max"
    );
    assert_eq!((o[2], o[3]), (0.0, 0.0), "negative and NaN commands are 0");
    // Ideal motors follow at once, limited.
    let mut plant = Plant::new(
        VehicleParams::chen2019(),
        PlantState::at_rest(Vector3::new(0.0, 0.0, 50.0), [0.0; 3]),
    );
    plant.step(&input([400.0, 2000.0, 0.0, 0.0], 0.0));
    assert_eq!(plant.state().rotor_omega_rad_s, [400.0, max, 0.0, 0.0]);
}

/// The gyroscopic moment acts in the dynamics with the spec's sign: yaw-unbalanced rotors and a
/// pitch rate give a roll acceleration q Jr Omega_r / Jx.
#[test]
fn test_gyroscopic_moment_in_the_dynamics() {
    let p = VehicleParams::chen2019();
    let jr = p.rotor.jr_kg_m2;
    let jx = p.vehicle.jx_kg_m2;
    // Omega_r = O1 - O2 + O3 - O4 = 100 with equal squares per K row 2: O1 = O2 + 100 etc. would
    // unbalance the moments, so read the gyro term from the loads directly.
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, 10.0), [0.0; 3]);
    s.rotor_omega_rad_s = [300.0, 250.0, 300.0, 250.0];
    s.rates_body_rad_s = Vector3::new(0.0, 0.5, 0.0);
    let plant = Plant::new(p, s);
    let l = plant.loads();
    assert!(
        (l.moments.gyro.x - 0.5 * jr * 100.0).abs() < 1e-12,
        "{:?}",
        l.moments.gyro
    );
    let (_, dw) = plant.accelerations();
    let expect = (l.moments.rotor.x + 0.5 * jr * 100.0) / jx;
    assert!((dw.x - expect).abs() < 1e-12);
}

#[test]
fn test_environment_defaults_from_params_and_set_mid_run() {
    let mut plant = Plant::new(
        VehicleParams::chen2019(),
        PlantState::at_rest(Vector3::new(0.0, 0.0, 10.0), [0.0; 3]),
    );
    assert_eq!(plant.environment(), &Environment::default());
    plant.set_environment(Environment {
        force_body_n: [0.0, 0.0, 2.4],
        ..Environment::default()
    });
    let (dv, _) = plant.accelerations();
    assert!((dv.z - (-9.81 + 2.4 / 1.2)).abs() < 1e-12);
}
