//! Disturbances and faults acting on the plant (issue 5): wind and current, turbulence from a seeded
//! random source, the additive d_F / d_M of eqs. (7)-(8), motor thrust loss, a stuck or slow arm servo.
//!
//! The noise is drawn once per step, before the RK4 stages, and held over the step: the force
//! computation itself is a pure function, so runs are bit-identical for the same seed.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// What the world does to the vehicle besides its own physics. Zero / healthy by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// Mean air velocity [m/s], ENU. Acts through the air drag, so only when `medium.cd_air` > 0.
    pub wind_enu_m_s: [f64; 3],
    /// Mean water velocity [m/s], ENU. Acts through the water drag.
    pub current_enu_m_s: [f64; 3],
    /// Gust standard deviation per axis [m/s] added to the wind.
    pub wind_turbulence_m_s: f64,
    /// Fluctuation standard deviation per axis [m/s] added to the current.
    pub current_turbulence_m_s: f64,
    /// Correlation time of the first-order Gauss-Markov gust processes [s].
    pub turbulence_time_s: f64,
    /// Seed of the turbulence random source.
    pub seed: u64,
    /// d_F [N], additive force in the body frame, eq. (7).
    pub force_body_n: [f64; 3],
    /// d_M [N m], additive moment in the body frame, eq. (8).
    pub moment_body_n_m: [f64; 3],
    /// Per-motor factor on thrust and reaction torque [-]: 1 healthy, 0 = motor out.
    pub motor_thrust_factor: [f64; 4],
    /// The arm servo holds its angle whatever the command.
    pub arm_stuck: bool,
    /// Factor on the arm servo rate [-]: 1 healthy, below 1 slow.
    pub arm_rate_factor: f64,
}

impl Default for Environment {
    fn default() -> Self {
        Environment {
            wind_enu_m_s: [0.0; 3],
            current_enu_m_s: [0.0; 3],
            wind_turbulence_m_s: 0.0,
            current_turbulence_m_s: 0.0,
            turbulence_time_s: 1.0,
            seed: 1,
            force_body_n: [0.0; 3],
            moment_body_n_m: [0.0; 3],
            motor_thrust_factor: [1.0; 4],
            arm_stuck: false,
            arm_rate_factor: 1.0,
        }
    }
}

impl Environment {
    /// Check every value; on failure return (key inside `[environment]`, value, rule).
    pub fn check(&self) -> Result<(), (String, f64, &'static str)> {
        fn finite3(name: &str, v: &[f64]) -> Result<(), (String, f64, &'static str)> {
            for (i, x) in v.iter().enumerate() {
                if !x.is_finite() {
                    return Err((format!("{name}[{i}]"), *x, "must be finite"));
                }
            }
            Ok(())
        }
        finite3("wind_enu_m_s", &self.wind_enu_m_s)?;
        finite3("current_enu_m_s", &self.current_enu_m_s)?;
        finite3("force_body_n", &self.force_body_n)?;
        finite3("moment_body_n_m", &self.moment_body_n_m)?;
        let nonneg = [
            ("wind_turbulence_m_s", self.wind_turbulence_m_s),
            ("current_turbulence_m_s", self.current_turbulence_m_s),
        ];
        for (name, x) in nonneg {
            if !(x.is_finite() && x >= 0.0) {
                return Err((name.into(), x, "must be finite and >= 0"));
            }
        }
        if !(self.turbulence_time_s.is_finite() && self.turbulence_time_s > 0.0) {
            return Err((
                "turbulence_time_s".into(),
                self.turbulence_time_s,
                "must be finite and > 0",
            ));
        }
        for (i, f) in self.motor_thrust_factor.iter().enumerate() {
            if !(0.0..=1.0).contains(f) {
                return Err((format!("motor_thrust_factor[{i}]"), *f, "must be in [0, 1]"));
            }
        }
        if !(0.0..=1.0).contains(&self.arm_rate_factor) {
            return Err((
                "arm_rate_factor".into(),
                self.arm_rate_factor,
                "must be in [0, 1]",
            ));
        }
        Ok(())
    }

    /// A copy with every invalid value replaced by its healthy default, so a bad runtime setting
    /// can never poison the integration with NaN (`Plant::set_environment` uses this).
    pub fn sanitized(&self) -> Environment {
        let d = Environment::default();
        let fin = |x: f64| if x.is_finite() { x } else { 0.0 };
        let nonneg = |x: f64| if x.is_finite() && x >= 0.0 { x } else { 0.0 };
        let unit = |x: f64, healthy: f64| {
            if (0.0..=1.0).contains(&x) {
                x
            } else {
                healthy
            }
        };
        Environment {
            wind_enu_m_s: self.wind_enu_m_s.map(fin),
            current_enu_m_s: self.current_enu_m_s.map(fin),
            wind_turbulence_m_s: nonneg(self.wind_turbulence_m_s),
            current_turbulence_m_s: nonneg(self.current_turbulence_m_s),
            turbulence_time_s: if self.turbulence_time_s.is_finite() && self.turbulence_time_s > 0.0
            {
                self.turbulence_time_s
            } else {
                d.turbulence_time_s
            },
            seed: self.seed,
            force_body_n: self.force_body_n.map(fin),
            moment_body_n_m: self.moment_body_n_m.map(fin),
            motor_thrust_factor: self.motor_thrust_factor.map(|f| unit(f, 1.0)),
            arm_stuck: self.arm_stuck,
            arm_rate_factor: unit(self.arm_rate_factor, 1.0),
        }
    }
}

/// SplitMix64: a tiny, well-known, seedable generator (Steele et al. 2014). Deterministic and
/// allocation-free; quality is ample for gusts.
#[derive(Debug, Clone)]
struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1]: never 0, so ln() in Box-Muller is finite.
    fn next_unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }

    /// Three independent standard normal draws (Box-Muller, one pair and a half).
    fn normal3(&mut self) -> Vector3<f64> {
        let (a, b) = self.normal_pair();
        let (c, _) = self.normal_pair();
        Vector3::new(a, b, c)
    }

    fn normal_pair(&mut self) -> (f64, f64) {
        let u1 = self.next_unit();
        let u2 = self.next_unit();
        let r = (-2.0 * u1.ln()).sqrt();
        let th = std::f64::consts::TAU * u2;
        (r * th.cos(), r * th.sin())
    }
}

/// The gust states of air and water, advanced once per plant step.
#[derive(Debug, Clone)]
pub(crate) struct Turbulence {
    rng: SplitMix64,
    seed: u64,
    gust_air_enu_m_s: Vector3<f64>,
    gust_water_enu_m_s: Vector3<f64>,
    /// (dt, T, a, sqrt(1 - a^2)) of the last step: the same for every step of a run.
    decay: (f64, f64, f64, f64),
}

impl Turbulence {
    pub(crate) fn new(seed: u64) -> Self {
        Turbulence {
            rng: SplitMix64::new(seed),
            seed,
            gust_air_enu_m_s: Vector3::zeros(),
            gust_water_enu_m_s: Vector3::zeros(),
            decay: (f64::NAN, f64::NAN, 0.0, 0.0),
        }
    }

    /// A new seed restarts the random source; the same seed continues it.
    pub(crate) fn reseed_if_changed(&mut self, seed: u64) {
        if seed != self.seed {
            *self = Turbulence::new(seed);
        }
    }

    /// Advance both gust processes by dt: g' = a g + sigma sqrt(1 - a^2) n, a = exp(-dt / T), which
    /// keeps the stationary standard deviation at sigma. Zero intensity resets the gust to zero and
    /// draws nothing.
    pub(crate) fn advance(&mut self, env: &Environment, dt_s: f64) {
        if env.wind_turbulence_m_s <= 0.0 && env.current_turbulence_m_s <= 0.0 {
            self.gust_air_enu_m_s = Vector3::zeros();
            self.gust_water_enu_m_s = Vector3::zeros();
            return;
        }
        let (dt, time_s, _, _) = self.decay;
        if dt != dt_s || time_s != env.turbulence_time_s {
            let a = (-dt_s / env.turbulence_time_s).exp();
            self.decay = (dt_s, env.turbulence_time_s, a, (1.0 - a * a).sqrt());
        }
        let (_, _, a, b) = self.decay;
        if env.wind_turbulence_m_s > 0.0 {
            let n = self.rng.normal3();
            self.gust_air_enu_m_s = a * self.gust_air_enu_m_s + (env.wind_turbulence_m_s * b) * n;
        } else {
            self.gust_air_enu_m_s = Vector3::zeros();
        }
        if env.current_turbulence_m_s > 0.0 {
            let n = self.rng.normal3();
            self.gust_water_enu_m_s =
                a * self.gust_water_enu_m_s + (env.current_turbulence_m_s * b) * n;
        } else {
            self.gust_water_enu_m_s = Vector3::zeros();
        }
    }

    /// Air velocity now [m/s], ENU: mean wind plus gust.
    pub(crate) fn air_velocity_enu_m_s(&self, env: &Environment) -> Vector3<f64> {
        Vector3::from(env.wind_enu_m_s) + self.gust_air_enu_m_s
    }

    /// Water velocity now [m/s], ENU: mean current plus fluctuation.
    pub(crate) fn water_velocity_enu_m_s(&self, env: &Environment) -> Vector3<f64> {
        Vector3::from(env.current_enu_m_s) + self.gust_water_enu_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_healthy_and_valid() {
        let e = Environment::default();
        assert!(e.check().is_ok());
        assert_eq!(e.motor_thrust_factor, [1.0; 4]);
        assert!(!e.arm_stuck);
    }

    #[test]
    fn check_refuses_bad_values() {
        let mut e = Environment::default();
        e.motor_thrust_factor[2] = 1.5;
        assert_eq!(e.check().unwrap_err().0, "motor_thrust_factor[2]");
        let mut e = Environment::default();
        e.wind_enu_m_s[1] = f64::NAN;
        assert_eq!(e.check().unwrap_err().0, "wind_enu_m_s[1]");
        let e = Environment {
            turbulence_time_s: 0.0,
            ..Environment::default()
        };
        assert_eq!(e.check().unwrap_err().0, "turbulence_time_s");
    }

    #[test]
    fn sanitized_replaces_only_bad_values() {
        let e = Environment {
            wind_enu_m_s: [f64::INFINITY, 2.0, 0.0],
            motor_thrust_factor: [0.5, -1.0, f64::NAN, 1.0],
            arm_rate_factor: 0.25,
            ..Environment::default()
        };
        let s = e.sanitized();
        assert_eq!(s.wind_enu_m_s, [0.0, 2.0, 0.0]);
        assert_eq!(s.motor_thrust_factor, [0.5, 1.0, 1.0, 1.0]);
        assert_eq!(s.arm_rate_factor, 0.25);
        assert!(s.check().is_ok());
    }

    #[test]
    fn turbulence_is_deterministic_and_has_the_set_spread() {
        let env = Environment {
            wind_turbulence_m_s: 2.0,
            turbulence_time_s: 0.05,
            ..Environment::default()
        };
        let mut a = Turbulence::new(7);
        let mut b = Turbulence::new(7);
        let mut c = Turbulence::new(8);
        let (mut sum_sq, mut n, mut differs) = (0.0, 0usize, false);
        for k in 0..200_000 {
            a.advance(&env, 0.001);
            b.advance(&env, 0.001);
            c.advance(&env, 0.001);
            assert_eq!(a.gust_air_enu_m_s, b.gust_air_enu_m_s);
            differs |= a.gust_air_enu_m_s != c.gust_air_enu_m_s;
            if k > 1000 {
                sum_sq += a.gust_air_enu_m_s.norm_squared();
                n += 3;
            }
        }
        assert!(differs, "another seed gives another sequence");
        let sd = (sum_sq / n as f64).sqrt();
        // 200 s of a 0.05 s process: ~4000 independent samples per axis, so ~2% statistical spread.
        assert!((sd - 2.0).abs() < 0.1, "stationary sd {sd}");
        assert_eq!(a.gust_water_enu_m_s, Vector3::zeros());
    }
}
