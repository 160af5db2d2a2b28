// TEMPORARY scratch check (CONTROL helper): the real navigator + controller + plant. Deleted after use.
use firmware_core::autopilot::navigator::{Crossing, Navigator, Task};
use firmware_core::flight::FlightController;
use firmware_core::params::nav::NavConfig;
use sitl::bridge;
use sitl::plant::{Plant, VehicleParams};
use sitl::scenario::floating_altitude_m;
use nalgebra::Vector3;

#[test]
fn scratch_dive_then_legs() {
    let vp = VehicleParams::chen2019();
    let mut store = firmware_core::params::ParamStore::new();
    bridge::apply_vehicle_params(&mut store, &vp).unwrap();
    let cfg = NavConfig::from_params(&store);
    let mut fc = FlightController::new(&store);
    let init = sitl::plant::PlantState::at_rest(Vector3::new(0.0, 0.0, floating_altitude_m(&vp)), [0.0; 3]);
    let mut plant = Plant::new(vp.clone(), init);
    let mut nav = Navigator::new();
    let yaw = std::f32::consts::FRAC_PI_2;
    let wps = [[0.0f32, 0.0, -3.0], [0.0, 20.0, -3.0], [0.0, 24.0, -3.0], [15.0, 9.0, -5.0]];
    let mut wi = 0;
    nav.set_task(Task::Goto { target_enu_m: wps[0], yaw_rad: yaw, speed_m_s: None });
    let mut worst = [0.0f32; 4];
    let mut tilt = 0.0f32;
    for n in 0..200_000u64 {
        let fb = bridge::feedback(plant.state());
        let now = n * 1000;
        let out = nav.update(now, &fb, fc.medium(), &cfg, &Crossing::default(), [0.0; 3]);
        let act = fc.step(now, &fb, &out.setpoint, true);
        plant.step(&bridge::plant_input(&act));
        let p = fb.position_enu_m;
        let w = wps[wi];
        let d = ((p[0]-w[0]).powi(2)+(p[1]-w[1]).powi(2)+(p[2]-w[2]).powi(2)).sqrt();
        tilt = tilt.max((fb.euler_rad[0].cos()*fb.euler_rad[1].cos()).acos());
        if wi > 0 {
            let a = wps[wi-1];
            let dir = [w[0]-a[0], w[1]-a[1], w[2]-a[2]];
            let l = (dir[0]*dir[0]+dir[1]*dir[1]+dir[2]*dir[2]).sqrt();
            let along = ((p[0]-w[0])*dir[0]+(p[1]-w[1])*dir[1]+(p[2]-w[2])*dir[2])/l;
            worst[wi] = worst[wi].max(along);
        }
        if d < cfg.acceptance_radius_m && wi + 1 < wps.len() && n % 1000 == 0 {
            // accept, like the mission executor
            eprintln!("t {:.1} reached wp {wi} {:?} mode {:?} tilt so far {tilt:.3}", now as f64*1e-6, p, fc.medium());
            wi += 1;
            nav.set_task(Task::Goto { target_enu_m: wps[wi], yaw_rad: yaw, speed_m_s: None });
        }
        if n % 5000 == 0 { eprintln!("t {:.0} p {:.2?} sp {:.2?} mode {:?}", now as f64 *1e-6, p, out.setpoint.position_enu_m, fc.medium()); }
    }
    eprintln!("overshoot per leg {worst:?} peak tilt {tilt}");
}
