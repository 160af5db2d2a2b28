//! The waterplane restoring moment (our deviation from the spec, docs/model.md): it keeps a
//! vehicle floating on the surface upright, which the spec's buoyancy centre below the CG alone
//! does not (an inverted pendulum), and it vanishes where no surface crosses the body.

use nalgebra::Vector3;
use sitl::plant::params::{BUNDLED_ORIGIN, BUNDLED_TOML};
use sitl::plant::{Loads, Plant, PlantInput, PlantState, VehicleParams};

fn params(k_wp: f64) -> VehicleParams {
    let mut p = VehicleParams::chen2019();
    p.medium.waterplane_stiffness_n_m_rad = k_wp;
    p
}

/// Rotors stopped, arms in the air configuration: a disarmed vehicle.
fn drift(plant: &mut Plant, steps: u64) {
    for _ in 0..steps {
        plant.step(&PlantInput::default());
    }
}

/// Largest |roll| and |pitch| over the next `steps` steps.
fn peak_tilt(plant: &mut Plant, steps: u64) -> (f64, f64) {
    let (mut roll, mut pitch) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        plant.step(&PlantInput::default());
        let e = plant.state().euler_rad();
        roll = roll.max(e[0].abs());
        pitch = pitch.max(e[1].abs());
    }
    (roll, pitch)
}

/// Afloat at -0.05 m, rolled 0.2 rad and rolling at 0.5 rad/s (as after landing from a dive).
fn floating_rolled(k_wp: f64) -> Plant {
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, -0.05), [0.2, 0.0, 0.0]);
    s.rates_body_rad_s = Vector3::new(0.5, 0.0, 0.0);
    Plant::new(params(k_wp), s)
}

#[test]
fn test_floating_vehicle_rights_itself_after_a_roll_disturbance() {
    let p = VehicleParams::chen2019();
    // The bundled stiffness beats the destabilising buoyancy moment z_f ks rho_w g V = z_f m g
    // afloat, even with the waterplane weight 0.96 there.
    let destabilising = -p.vehicle.buoyancy_z_m * p.vehicle.mass_kg * p.medium.gravity_m_s2;
    assert!(0.96 * p.medium.waterplane_stiffness_n_m_rad > destabilising);

    let mut plant = floating_rolled(p.medium.waterplane_stiffness_n_m_rad);
    // Peak |roll|, |pitch| in each 10 s window of 60 s.
    let peaks: Vec<(f64, f64)> = (0..6).map(|_| peak_tilt(&mut plant, 10_000)).collect();
    let (roll, pitch) = peaks[5];
    // Upright over the whole last 10 s, not just at one instant.
    assert!(roll < 0.05 && pitch < 0.05, "{peaks:?}");
    assert!(
        peaks[0].0 > 0.2,
        "the disturbance took it past its start: {peaks:?}"
    );
    assert!(
        peaks.windows(2).all(|w| w[1].0 < w[0].0),
        "decays: {peaks:?}"
    );
    let z = plant.state().position_enu_m.z;
    assert!((z + 0.05).abs() < 0.005, "still afloat at -0.05 m: {z}");
    assert!((plant.state().t_s - 60.0).abs() < 1e-9);
}

#[test]
fn test_without_the_waterplane_term_the_floating_vehicle_capsizes() {
    // 0 restores the spec; the way a user would set it.
    let p = VehicleParams::with_layers(
        BUNDLED_TOML,
        BUNDLED_ORIGIN,
        &[],
        &["medium.waterplane_stiffness_n_m_rad=0".to_string()],
    )
    .unwrap();
    assert_eq!(p, params(0.0));
    let mut plant = floating_rolled(0.0);
    drift(&mut plant, 60_000);
    let [roll, _, _] = plant.state().euler_rad();
    assert!(roll.abs() > 1.0, "capsized: roll {roll}");
    let z = plant.state().position_enu_m.z;
    assert!((z + 0.05).abs() < 0.005, "floating upside down: {z}");
}

/// Rising out of a dive tilted in roll and pitch, with residual rates: the buoyancy moment tilts
/// it further under water (the spec's note), the waterplane rights it on the surface. Without
/// the term the same run ends upside down.
#[test]
fn test_surfacing_tilted_ends_upright_only_with_the_waterplane() {
    let run = |k_wp: f64| {
        let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, -1.0), [0.2, -0.15, 0.3]);
        s.velocity_body_m_s = Vector3::new(0.0, 0.0, 0.6);
        s.rates_body_rad_s = Vector3::new(0.5, -0.3, 0.2);
        let mut plant = Plant::new(params(k_wp), s);
        drift(&mut plant, 50_000);
        let tilt = peak_tilt(&mut plant, 10_000);
        (tilt, plant.state().position_enu_m.z)
    };
    let ((roll, pitch), z) = run(VehicleParams::chen2019()
        .medium
        .waterplane_stiffness_n_m_rad);
    assert!(roll < 0.05 && pitch < 0.05, "upright: {roll} {pitch}");
    assert!((z + 0.05).abs() < 0.005, "afloat: {z}");
    let ((roll, _), _) = run(0.0);
    assert!(roll > 1.0, "capsized without it: {roll}");
}

fn loads(k_wp: f64, z: f64, euler: [f64; 3]) -> Loads {
    let mut s = PlantState::at_rest(Vector3::new(0.0, 0.0, z), euler);
    s.rates_body_rad_s = Vector3::new(0.4, -0.2, 0.3);
    Plant::new(params(k_wp), s).loads()
}

#[test]
fn test_waterplane_moment_only_while_the_surface_crosses_the_body() {
    let k = VehicleParams::chen2019()
        .medium
        .waterplane_stiffness_n_m_rad;
    let tilt = [0.3, -0.2, 1.0];
    // In air (h > eps) and fully submerged (h < -eps): exactly zero, and the total moment is the
    // spec's (k_wp = 0) bit for bit.
    for z in [0.2500001, 0.3, 5.0, -0.2500001, -0.3, -5.0] {
        let l = loads(k, z, tilt);
        assert_eq!(l.moments.waterplane, Vector3::zeros(), "z {z}");
        assert_eq!(
            l.moments.total(),
            loads(0.0, z, tilt).moments.total(),
            "z {z}"
        );
    }
    // In the layer: -k_wp w sin(phi) cos(theta) in roll, -k_wp w sin(theta) in pitch, no yaw,
    // w = 4 ks (1 - ks).
    for z in [-0.2, -0.05, 0.0, 0.1, 0.24] {
        let l = loads(k, z, tilt);
        let w = 4.0 * l.ks * (1.0 - l.ks);
        let want = Vector3::new(
            -k * w * tilt[0].sin() * tilt[1].cos(),
            -k * w * tilt[1].sin(),
            0.0,
        );
        assert!((l.moments.waterplane - want).norm() < 1e-14, "z {z}");
        assert!(w > 0.0);
    }
    // Level, or with k_wp = 0 (the spec exactly), there is none anywhere.
    for z in [-0.2, -0.05, 0.0, 0.1] {
        assert_eq!(loads(k, z, [0.0; 3]).moments.waterplane.norm(), 0.0);
        assert_eq!(loads(0.0, z, tilt).moments.waterplane.norm(), 0.0);
    }
}

/// Through the whole layer the term changes by at most its slope k_wp |dw/dh| <= k_wp 2 / eps
/// times the step in h: it fades in and out without a jump.
#[test]
fn test_waterplane_moment_is_continuous_across_the_layer() {
    let k = VehicleParams::chen2019()
        .medium
        .waterplane_stiffness_n_m_rad;
    let tilt = [0.3, -0.2, 1.0];
    let dh = 1e-4;
    let bound = k * 2.0 / 0.25 * dh * (1.0 + 1e-9);
    let mut prev = loads(k, -0.3, tilt).moments.waterplane;
    let mut largest = 0.0f64;
    for i in 1..=6000 {
        let z = -0.3 + i as f64 * dh;
        let cur = loads(k, z, tilt).moments.waterplane;
        assert!((cur - prev).norm() <= bound, "z {z}: {prev:?} -> {cur:?}");
        largest = largest.max(cur.norm());
        prev = cur;
    }
    assert!(largest > 0.2, "the sweep saw the term: {largest}");
}
