//! The plant: the hybrid aerial-underwater quadrotor's physics (`shared/spec/model.md`), f64.
//!
//! One step reads as a recipe: limit the commands, advance the turbulence (the only random part,
//! drawn once per step), solve the motor lag and arm servo over the step, RK4 the rigid body,
//! normalise, advance the clock.
//!
//! - [`params`]: `VehicleParams` from TOML, overlays, `section.key=value` sets ([`ParamSources`]),
//!   validation.
//! - [`coefficients`]: the derived constants of one parameter set.
//! - [`medium`]: ks of eq. (20) and the air/water blend.
//! - [`rotors`]: eqs. (2)-(4), thrust/torque reversal, gyroscopic moment, motor lag, arm servo.
//! - [`forces`], [`moments`]: the body-frame loads.
//! - [`dynamics`]: the derivative; [`rk4`]: the integrator.
//! - [`environment`]: wind, current, turbulence, d_F / d_M, faults (issue 5).
//!
//! Speed (docs/performance.md): the functions of one step are inlined into `Plant::step` by
//! `#[inline(always)]`, not left to the inliner, whose choices move with unrelated code; terms a
//! medium's share makes zero are not computed (`medium::acting`).

pub mod coefficients;
pub mod dynamics;
pub mod environment;
pub mod forces;
pub mod medium;
pub mod moments;
pub mod params;
pub mod rk4;
pub mod rotors;
pub mod surface;
pub mod waves;

use nalgebra::{UnitQuaternion, Vector3};

pub use coefficients::Coefficients;
pub use dynamics::Loads;
pub use environment::Environment;
pub use params::{ImmersionModel, ParamSources, ParamsError, SurfaceModel, VehicleParams};
pub use surface::WaveComponent;

use dynamics::{Actuation, RigidBody, Surroundings};
use environment::Turbulence;

/// The plant's state. ENU position, body (FLU) velocities and rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Simulated time [s].
    pub t_s: f64,
    /// xi [m], ENU; z is the altitude h of the CG above the water surface.
    pub position_enu_m: Vector3<f64>,
    /// Attitude, body -> ENU.
    pub attitude: UnitQuaternion<f64>,
    /// v_b = (u, v, w) [m/s], body frame.
    pub velocity_body_m_s: Vector3<f64>,
    /// w_b = (p, q, r) [rad/s], body frame.
    pub rates_body_rad_s: Vector3<f64>,
    /// Omega_1..4 [rad/s], >= 0.
    pub rotor_omega_rad_s: [f64; 4],
    /// alpha [rad] in [0, pi]; 0 air configuration, pi water configuration.
    pub arm_angle_rad: f64,
}

impl PlantState {
    /// At rest at `position_enu_m` with attitude (roll, pitch, yaw) [rad] (ZYX, paper eq. 1),
    /// rotors stopped, arms in the air configuration, t = 0.
    pub fn at_rest(position_enu_m: Vector3<f64>, euler_rad: [f64; 3]) -> Self {
        PlantState {
            t_s: 0.0,
            position_enu_m,
            attitude: euler_to_quaternion(euler_rad),
            velocity_body_m_s: Vector3::zeros(),
            rates_body_rad_s: Vector3::zeros(),
            rotor_omega_rad_s: [0.0; 4],
            arm_angle_rad: 0.0,
        }
    }

    /// (roll, pitch, yaw) [rad], ZYX as the paper's eq. (1): R_eb = C_phi C_theta C_psi.
    pub fn euler_rad(&self) -> [f64; 3] {
        quaternion_to_euler(&self.attitude)
    }

    /// Velocity in ENU [m/s], R_be v_b (eq. 6).
    pub fn velocity_enu_m_s(&self) -> Vector3<f64> {
        self.attitude * self.velocity_body_m_s
    }
}

/// (roll, pitch, yaw) -> body->ENU quaternion: R_be = Rz(yaw) Ry(pitch) Rx(roll) = R_eb^T (eq. 1).
pub fn euler_to_quaternion(euler_rad: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(euler_rad[0], euler_rad[1], euler_rad[2])
}

/// Body->ENU quaternion -> (roll, pitch, yaw) with pitch in [-pi/2, pi/2] (eq. 1).
pub fn quaternion_to_euler(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = q.euler_angles();
    // + 0.0 turns -0.0 into 0.0 so a level vehicle prints as 0 (no other value changes).
    [r + 0.0, p + 0.0, y + 0.0]
}

/// Where the vehicle floats at rest: buoyancy ks rho_w g V = m g with ks of eq. (20), so
/// ks = m / (rho_w V) and h = eps (1 - 2 ks), clamped to the layer.
pub fn floating_altitude_m(p: &VehicleParams) -> f64 {
    let ks = (p.vehicle.mass_kg / (p.medium.rho_water_kg_m3 * p.vehicle.volume_m3)).clamp(0.0, 1.0);
    p.medium.eps_m * (1.0 - 2.0 * ks)
}

/// The simulated time [`Plant::state`] reports after `n` steps of `h` from `t0_s`: for what is
/// computed ahead of a run (`scenario::SetpointTable`).
pub fn time_after_steps_s(t0_s: f64, h: f64, n: u64) -> f64 {
    t0_s + step_time_s(n, h, whole_rate_hz(h))
}

/// n h, computed as n / rate when the rate 1/h is a whole number of hertz (1 kHz: 16141 steps
/// give 16.141 s, not 16.141000000000002): the correctly rounded time for the usual steps.
/// `rate_hz` is [`whole_rate_hz`] of h, found once per plant.
fn step_time_s(n: u64, h: f64, rate_hz: Option<f64>) -> f64 {
    match rate_hz {
        Some(rate_hz) => n as f64 / rate_hz,
        None => n as f64 * h,
    }
}

/// 1/h when it is a whole number of hertz (to 1e-12), else `None`.
fn whole_rate_hz(h: f64) -> Option<f64> {
    let rate_hz = (1.0 / h).round();
    ((rate_hz * h - 1.0).abs() < 1e-12).then_some(rate_hz)
}

/// What the firmware commands: rotor speeds and the arm angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantInput {
    /// Commanded rotor speeds [rad/s]; limited to [0, Omega_max] by the plant.
    pub rotor_omega_cmd_rad_s: [f64; 4],
    /// Commanded arm angle [rad]; limited to [0, pi] by the plant.
    pub arm_angle_cmd_rad: f64,
}

/// The vehicle's physics, stepped with fixed-step RK4.
#[derive(Debug, Clone)]
pub struct Plant {
    params: VehicleParams,
    coeffs: Coefficients,
    env: Environment,
    turbulence: Turbulence,
    state: PlantState,
    steps: u64,
    t0_s: f64,
    /// [`whole_rate_hz`] of the step.
    rate_hz: Option<f64>,
    /// (alpha, cos alpha) of the last step: the arms rest most of the time.
    cos_arm_cache: (f64, f64),
    /// The sea and the immersion model; `None` = flat and one body (today's plant, no wave code).
    waves: Option<Box<SeaState>>,
}

/// The plant's sea: the model and a scratch buffer for sampling (no allocation per step).
#[derive(Debug, Clone)]
struct SeaState {
    model: waves::WaveModel,
    scratch: Vec<(f64, f64)>,
}

/// The sea at the vehicle now, for logs and the firmware's clearance (spec section 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeaReport {
    /// eta [m] at the CG's (x, y).
    pub eta_m: f64,
    /// d(CG) = z - eta [m].
    pub clear_m: f64,
    /// The submerged share (ks of the CG, or ks_v of the elements).
    pub ks_v: f64,
    /// Each rotor's share (elements model).
    pub kr: Option<[f64; 4]>,
}

impl Plant {
    /// A plant with these parameters in state `init`. Rotor speeds are limited to [0, Omega_max],
    /// the arm angle to [0, pi]; the environment starts as `params.environment`.
    pub fn new(params: VehicleParams, init: PlantState) -> Plant {
        let coeffs = Coefficients::new(&params);
        let rate_hz = whole_rate_hz(coeffs.dt_s);
        let env = params.environment.sanitized();
        let mut state = init;
        state.attitude = UnitQuaternion::new_normalize(init.attitude.into_inner());
        for o in state.rotor_omega_rad_s.iter_mut() {
            *o = rotors::clamp_omega(*o, coeffs.omega_max_rad_s);
        }
        state.arm_angle_rad = rotors::clamp_arm(init.arm_angle_rad, 0.0);
        let waves = (!params.is_flat_vehicle()).then(|| {
            let model = waves::WaveModel::new(&params, env.seed);
            let scratch = model.sea.as_ref().map(|s| s.scratch()).unwrap_or_default();
            Box::new(SeaState { model, scratch })
        });
        Plant {
            waves,
            turbulence: Turbulence::new(env.seed),
            params,
            coeffs,
            env,
            state,
            steps: 0,
            t0_s: init.t_s,
            rate_hz,
            cos_arm_cache: (state.arm_angle_rad, state.arm_angle_rad.cos()),
        }
    }

    /// Advance one fixed RK4 step of `params.integration.dt_s`.
    pub fn step(&mut self, input: &PlantInput) {
        let c = &self.coeffs;
        let h = c.dt_s;
        let s0 = &self.state;

        // 1. Commands, limited (eqs. 2-4 assume 0 <= Omega <= Omega_max).
        let o = &input.rotor_omega_cmd_rad_s;
        let cmd = [
            rotors::clamp_omega(o[0], c.omega_max_rad_s),
            rotors::clamp_omega(o[1], c.omega_max_rad_s),
            rotors::clamp_omega(o[2], c.omega_max_rad_s),
            rotors::clamp_omega(o[3], c.omega_max_rad_s),
        ];
        let arm_cmd = rotors::clamp_arm(input.arm_angle_cmd_rad, s0.arm_angle_rad);

        // 2. Turbulence: drawn once per step, outside the force computation.
        self.turbulence.advance(&self.env, h);
        let sur = Surroundings {
            air_enu_m_s: self.turbulence.air_velocity_enu_m_s(&self.env),
            water_enu_m_s: self.turbulence.water_velocity_enu_m_s(&self.env),
            force_body_n: Vector3::from(self.env.force_body_n),
            moment_body_n_m: Vector3::from(self.env.moment_body_n_m),
            motor_thrust_factor: self.env.motor_thrust_factor,
        };

        // 3. Motor lag and arm servo, solved exactly over the step at the RK4 stage times
        //    0, h/2, h (the decays exp(-t / tau_m) are the coefficients' `motor_decay`).
        let o0 = &s0.rotor_omega_rad_s;
        let omega_at = |d: f64| {
            if d == 0.0 {
                // tau_m = 0: lagged_omega(o0, cmd, 0) is cmd exactly (cmd in [0, Omega_max]).
                cmd
            } else {
                let lag = |i: usize| {
                    rotors::clamp_omega(rotors::lagged_omega(o0[i], cmd[i], d), c.omega_max_rad_s)
                };
                [lag(0), lag(1), lag(2), lag(3)]
            }
        };
        let [d0, d_mid, d_end] = c.motor_decay;
        let arm_rate = if self.env.arm_stuck {
            0.0
        } else {
            c.arm_rate_rad_s * self.env.arm_rate_factor
        };
        let arm_at = |t: f64| rotors::arm_toward(s0.arm_angle_rad, arm_cmd, arm_rate * t);
        let (arm_mid, arm_end) = (arm_at(0.5 * h), arm_at(h));
        let act = if arm_end == s0.arm_angle_rad {
            // Arms at rest (the usual case): cos(alpha) is the one of the last step.
            if self.cos_arm_cache.0 != s0.arm_angle_rad {
                self.cos_arm_cache = (s0.arm_angle_rad, s0.arm_angle_rad.cos());
            }
            let a = Actuation {
                omega_rad_s: omega_at(d0),
                arm_angle_rad: s0.arm_angle_rad,
                cos_arm: self.cos_arm_cache.1,
            };
            [
                a,
                Actuation {
                    omega_rad_s: omega_at(d_mid),
                    ..a
                },
                Actuation {
                    omega_rad_s: omega_at(d_end),
                    ..a
                },
            ]
        } else {
            [
                Actuation::new(omega_at(d0), s0.arm_angle_rad),
                Actuation::new(omega_at(d_mid), arm_mid),
                Actuation::new(omega_at(d_end), arm_end),
            ]
        };

        // 4. RK4 of the rigid body.
        let y0 = RigidBody {
            position_enu_m: s0.position_enu_m,
            attitude: s0.attitude.into_inner(),
            velocity_body_m_s: s0.velocity_body_m_s,
            rates_body_rad_s: s0.rates_body_rad_s,
        };
        let y1 = match &mut self.waves {
            None => rk4::rk4_step(c, &y0, &act, &sur, h),
            Some(w) => {
                // The sea at the step's start, held over the stages (spec section 1).
                let held = waves::sample(&w.model, &y0, s0.t_s, &mut w.scratch);
                let m = &w.model;
                rk4::rk4_step_with(&y0, &act, h, |b, a| {
                    waves::derivative(c, m, b, a, &sur, &held)
                })
            }
        };

        // 5. Normalise, store, advance the clock (t = t0 + n h, no accumulated rounding).
        self.steps += 1;
        self.state = PlantState {
            t_s: self.t0_s + step_time_s(self.steps, h, self.rate_hz),
            position_enu_m: y1.position_enu_m,
            attitude: UnitQuaternion::new_normalize(y1.attitude),
            velocity_body_m_s: y1.velocity_body_m_s,
            rates_body_rad_s: y1.rates_body_rad_s,
            rotor_omega_rad_s: act[2].omega_rad_s,
            arm_angle_rad: act[2].arm_angle_rad,
        };
    }

    /// The current state.
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// The parameters this plant runs with.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The derived constants this plant runs with.
    pub fn coefficients(&self) -> &Coefficients {
        &self.coeffs
    }

    /// The environment in effect.
    pub fn environment(&self) -> &Environment {
        &self.env
    }

    /// Change disturbances and faults from the next step on. Invalid values are replaced by their
    /// healthy defaults (see `Environment::sanitized`); check with `Environment::check` first to
    /// report them. A changed seed restarts the random source; the same seed continues it.
    pub fn set_environment(&mut self, env: Environment) {
        self.env = env.sanitized();
        self.turbulence.reseed_if_changed(self.env.seed);
    }

    /// ks of eq. (20) at the current altitude (in a sea or with elements: [`SeaReport::ks_v`]).
    pub fn medium_ks(&self) -> f64 {
        match self.sea_report() {
            None => medium::ks(self.state.position_enu_m.z, self.coeffs.eps_m),
            Some(r) => r.ks_v,
        }
    }

    /// The state CSV's medium columns now: ks, and the sea at the vehicle if there is one.
    pub fn medium_columns(&self) -> crate::sim::state_csv::MediumColumns {
        match self.sea_report() {
            None => medium::ks(self.state.position_enu_m.z, self.coeffs.eps_m).into(),
            Some(r) => crate::sim::state_csv::MediumColumns {
                ks: r.ks_v,
                sea: Some(r),
            },
        }
    }

    /// The components of the sea this plant flies (empty when flat): what `waves.csv` holds.
    pub fn wave_components(&self) -> &[WaveComponent] {
        match self.waves.as_deref().and_then(|w| w.model.sea.as_ref()) {
            Some(sea) => sea.components(),
            None => &[],
        }
    }

    /// The clearance of the CG above the local surface, d(CG) = z - eta(x, y, t) [m] (negative
    /// under water): what the firmware's pressure sensor and range finder give. z itself on a
    /// flat surface.
    pub fn clearance_m(&self) -> f64 {
        let p = &self.state.position_enu_m;
        match self.waves.as_deref().and_then(|w| w.model.sea.as_ref()) {
            None => p.z,
            Some(sea) => p.z - sea.eta(p.x, p.y, self.state.t_s),
        }
    }

    /// The sea at the vehicle now (spec section 4); `None` for today's flat one-body plant.
    pub fn sea_report(&self) -> Option<SeaReport> {
        let w = self.waves.as_deref()?;
        let body = self.rigid_body();
        let mut scratch = w
            .model
            .sea
            .as_ref()
            .map(|s| s.scratch())
            .unwrap_or_default();
        let held = waves::sample(&w.model, &body, self.state.t_s, &mut scratch);
        let eta_m = held.cg.eta_m;
        let clear_m = body.position_enu_m.z - eta_m;
        if w.model.elements {
            let r_be = dynamics::attitude_matrix(&body);
            let (ks_v, _, _, kr) = waves::element_shares(&w.model, &body, &r_be, &held);
            Some(SeaReport {
                eta_m,
                clear_m,
                ks_v,
                kr: Some(kr),
            })
        } else {
            Some(SeaReport {
                eta_m,
                clear_m,
                ks_v: medium::ks(clear_m, self.coeffs.eps_m),
                kr: None,
            })
        }
    }

    fn rigid_body(&self) -> RigidBody {
        let s = &self.state;
        RigidBody {
            position_enu_m: s.position_enu_m,
            attitude: s.attitude.into_inner(),
            velocity_body_m_s: s.velocity_body_m_s,
            rates_body_rad_s: s.rates_body_rad_s,
        }
    }

    /// Forces and moments now, with the rotor speeds and arm angle of the state and the current
    /// mean wind/current (without the gust of the last step): for logs and tests.
    pub fn loads(&self) -> Loads {
        let (body, act, sur) = self.instant();
        match self.waves.as_deref() {
            None => dynamics::loads(&self.coeffs, &body, &act, &sur),
            Some(w) => {
                let held = self.held_now(w, &body);
                let r_be = dynamics::attitude_matrix(&body);
                waves::loads(&self.coeffs, &w.model, &body, &r_be, &act, &sur, &held)
            }
        }
    }

    /// (dv_b/dt, dw_b/dt) now, under the same conditions as [`Plant::loads`].
    pub fn accelerations(&self) -> (Vector3<f64>, Vector3<f64>) {
        let (body, act, sur) = self.instant();
        let d = match self.waves.as_deref() {
            None => dynamics::derivative(&self.coeffs, &body, &act, &sur),
            Some(w) => {
                let held = self.held_now(w, &body);
                waves::derivative(&self.coeffs, &w.model, &body, &act, &sur, &held)
            }
        };
        (d.velocity_body_m_s, d.rates_body_rad_s)
    }

    fn held_now(&self, w: &SeaState, body: &RigidBody) -> waves::Held {
        let mut scratch = w
            .model
            .sea
            .as_ref()
            .map(|s| s.scratch())
            .unwrap_or_default();
        waves::sample(&w.model, body, self.state.t_s, &mut scratch)
    }

    fn instant(&self) -> (RigidBody, Actuation, Surroundings) {
        let s = &self.state;
        let body = RigidBody {
            position_enu_m: s.position_enu_m,
            attitude: s.attitude.into_inner(),
            velocity_body_m_s: s.velocity_body_m_s,
            rates_body_rad_s: s.rates_body_rad_s,
        };
        let act = Actuation::new(s.rotor_omega_rad_s, s.arm_angle_rad);
        let sur = Surroundings {
            air_enu_m_s: Vector3::from(self.env.wind_enu_m_s),
            water_enu_m_s: Vector3::from(self.env.current_enu_m_s),
            force_body_n: Vector3::from(self.env.force_body_n),
            moment_body_n_m: Vector3::from(self.env.moment_body_n_m),
            motor_thrust_factor: self.env.motor_thrust_factor,
        };
        (body, act, sur)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_time_is_correctly_rounded_on_whole_rates() {
        let t = |n: u64, h: f64| step_time_s(n, h, whole_rate_hz(h));
        assert_eq!(t(16141, 0.001), 16.141);
        assert_eq!(t(3, 0.002), 0.006);
        assert_eq!(t(60_000, 0.001), 60.0);
        // Not a whole rate: plain n h.
        assert_eq!(whole_rate_hz(0.0015), None);
        assert_eq!(t(3, 0.0015), 3.0 * 0.0015);
    }

    #[test]
    fn time_after_steps_is_the_plants_clock() {
        // What a table computed ahead of a run (scenario::SetpointTable) relies on to be used.
        for (dt_s, t0_s) in [(1e-3, 0.0), (1.5e-3, 0.0), (1e-3, 2.5)] {
            let mut params = VehicleParams::chen2019();
            params.integration.dt_s = dt_s;
            let mut init = PlantState::at_rest(Vector3::new(0.0, 0.0, 1.0), [0.0; 3]);
            init.t_s = t0_s;
            let mut plant = Plant::new(params, init);
            let input = PlantInput {
                rotor_omega_cmd_rad_s: [0.0; 4],
                arm_angle_cmd_rad: 0.0,
            };
            for n in 0..5000 {
                assert_eq!(
                    plant.state().t_s.to_bits(),
                    time_after_steps_s(t0_s, dt_s, n).to_bits(),
                    "dt {dt_s}, t0 {t0_s}, step {n}"
                );
                plant.step(&input);
            }
        }
    }
}
