//! Control benchmarks: one FlightController step (air hover, water cruise), the plant -> firmware
//! feedback conversion, and the cross-medium scenario end to end (plant + controller, no
//! logging), whose simulated 36 s divided by the measured time is the factor faster than real
//! time (issue 3 target: >= 2000x on one core).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use firmware_core::feedback::Feedback;
use firmware_core::flight::{FlightController, Setpoint};
use firmware_core::params::ParamStore;
use nalgebra::Vector3;
use sitl::plant::{PlantState, VehicleParams};
use sitl::scenario::{run, RunOptions, Scenario};

fn controller_step(c: &mut Criterion) {
    let params = ParamStore::new();
    let mut g = c.benchmark_group("controller_step");
    let air = Feedback {
        position_enu_m: [4.9, 5.1, 5.0],
        velocity_enu_m_s: [0.2, -0.1, 0.05],
        euler_rad: [0.02, -0.03, 0.01],
        attitude_q: firmware_core::frames::quaternion_from_euler([0.02, -0.03, 0.01]),
        rates_body_rad_s: [0.1, -0.05, 0.02],
        rotor_omega_rad_s: [202.0; 4],
        arm_angle_rad: 0.0,
        surface_height_m: 0.0,
    };
    let water = Feedback {
        position_enu_m: [-0.9, -1.1, -1.0],
        arm_angle_rad: std::f32::consts::PI,
        rotor_omega_rad_s: [498.0; 4],
        ..air
    };
    for (name, fb, sp) in [
        ("air", air, Setpoint::hold([5.0, 5.0, 5.0])),
        ("water", water, Setpoint::hold([-1.0, -1.0, -1.0])),
    ] {
        let mut fc = FlightController::new(&params);
        let mut now_us = 0u64;
        g.bench_function(name, |b| {
            b.iter(|| {
                now_us += 1000;
                black_box(fc.step(now_us, black_box(&fb), black_box(&sp), true))
            })
        });
    }
    g.finish();
}

/// The plant -> firmware conversion of every control step (Euler angles, ENU velocity, f32).
fn feedback_conversion(c: &mut Criterion) {
    let mut s = PlantState::at_rest(Vector3::new(0.3, -0.2, 1.0), [0.05, -0.04, 2.9]);
    s.velocity_body_m_s = Vector3::new(0.4, -0.1, 0.2);
    s.rates_body_rad_s = Vector3::new(0.1, -0.05, 0.02);
    s.rotor_omega_rad_s = [202.0; 4];
    c.bench_function("bridge_feedback", |b| {
        b.iter(|| black_box(sitl::bridge::feedback(black_box(&s))))
    });
}

fn cross_medium_scenario(c: &mut Criterion) {
    let sc = Scenario::bundled("cross-medium").unwrap();
    let p = VehicleParams::chen2019();
    let opts = RunOptions {
        record: false,
        progress: false,
    };
    // The factor faster than real time, printed once (criterion reports the time per run).
    let t0 = Instant::now();
    let n = 5;
    for _ in 0..n {
        black_box(run(&sc, &p, opts).unwrap());
    }
    let per_run = t0.elapsed().as_secs_f64() / n as f64;
    eprintln!(
        "cross-medium: {:.1} s simulated in {:.2} ms -> {:.0}x real time",
        sc.duration_s,
        per_run * 1e3,
        sc.duration_s / per_run
    );
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("cross_medium_36s", |b| {
        b.iter(|| black_box(run(&sc, &p, opts).unwrap()))
    });
    g.finish();
}

criterion_group!(
    benches,
    controller_step,
    feedback_conversion,
    cross_medium_scenario
);
criterion_main!(benches);
