//! Plant speed: one RK4 step (in air, submerged, in the layer with every term), and a 60 s replay
//! at 1 kHz (60,000 steps) without CSV writing.
//! Target (issue 2): the replay in under 30 ms on one core. Figures go to docs/performance.md.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use sitl::plant::{Plant, PlantInput, PlantState, VehicleParams};
use sitl::replay::{initial_state, parse_inputs, simulate, step_count};

const DEMO: &str = include_str!("../../params/demo/hover-then-dive.csv");

fn plant_step(c: &mut Criterion) {
    let p = VehicleParams::chen2019();
    let hover = p.hover_omega_air_rad_s();
    let mut init = PlantState::at_rest(Vector3::new(0.0, 0.0, 10.0), [0.01, -0.02, 0.3]);
    init.rotor_omega_rad_s = [hover; 4];
    let input = PlantInput {
        rotor_omega_cmd_rad_s: [hover + 1.0, hover - 1.0, hover + 0.5, hover - 0.5],
        arm_angle_cmd_rad: 0.0,
    };
    let mut plant = Plant::new(p.clone(), init);
    c.bench_function("plant_step_air", |b| {
        b.iter(|| {
            plant.step(black_box(&input));
            black_box(plant.state().position_enu_m.z)
        })
    });
    // Submerged in the water configuration (arms flipped, thrust reversed): the water terms.
    let hover_w = p.hover_omega_air_rad_s() * 0.5;
    let mut init_w = PlantState::at_rest(Vector3::new(0.0, 0.0, -2.0), [0.01, -0.02, 0.3]);
    init_w.rotor_omega_rad_s = [hover_w; 4];
    init_w.arm_angle_rad = std::f64::consts::PI;
    let input_w = PlantInput {
        rotor_omega_cmd_rad_s: [hover_w + 1.0, hover_w - 1.0, hover_w + 0.5, hover_w - 0.5],
        arm_angle_cmd_rad: std::f64::consts::PI,
    };
    let mut plant = Plant::new(p.clone(), init_w);
    c.bench_function("plant_step_water", |b| {
        b.iter(|| {
            plant.step(black_box(&input_w));
            // Keep it submerged so the benchmark measures the same regime throughout.
            if plant.state().position_enu_m.z > -1.0 || plant.state().position_enu_m.z < -3.0 {
                plant = Plant::new(plant.params().clone(), init_w);
            }
            black_box(plant.state().position_enu_m.z)
        })
    });
    // In the layer with motor lag and turbulence: every term active.
    let mut p = p;
    p.rotor.motor_lag_s = 0.02;
    p.medium.cd_air = 1.0;
    p.environment.wind_turbulence_m_s = 1.0;
    p.environment.current_turbulence_m_s = 0.2;
    let mut init = PlantState::at_rest(Vector3::new(0.0, 0.0, -0.05), [0.01, -0.02, 0.3]);
    init.rotor_omega_rad_s = [hover; 4];
    let mut plant = Plant::new(p, init);
    c.bench_function("plant_step_layer_all_terms", |b| {
        b.iter(|| {
            plant.step(black_box(&input));
            // Keep it in the layer so the benchmark measures the same regime throughout.
            if plant.state().position_enu_m.z.abs() > 0.2 {
                plant = Plant::new(plant.params().clone(), init);
            }
            black_box(plant.state().position_enu_m.z)
        })
    });
}

fn replay_60s(c: &mut Criterion) {
    let rows = parse_inputs(DEMO, "demo").unwrap();
    let params = VehicleParams::chen2019();
    let n = step_count(60.0, params.dt_s());
    assert_eq!(n, 60_000);
    c.bench_function("replay_60s_1khz_no_csv", |b| {
        b.iter(|| {
            let mut plant = Plant::new(params.clone(), initial_state([0.0; 6], &rows[0]));
            let mut z = 0.0;
            simulate(&mut plant, black_box(&rows), n, |s| z = s.position_enu_m.z);
            black_box(z)
        })
    });
}

criterion_group!(benches, plant_step, replay_60s);
criterion_main!(benches);
