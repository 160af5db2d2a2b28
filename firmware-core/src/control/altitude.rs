//! Altitude sliding-mode control, eqs. (22)-(26): the thrust U1 that keeps the vertical error on
//! the manifold sigma_z = k1 z_e + k2 z_e_dot of eq. (23).
//!
//! Error dynamics (eq. 22, z row): z_e_ddot = A U1 + B - z_d_ddot with A = cos(phi) cos(theta) / m_k
//! and B the known acceleration of everything but thrust (gravity; underwater also buoyancy and
//! drag: the compound multi-model's water terms, blended by ks). U1 here is the force along the
//! body z axis; the mixer turns it into rotor speeds and handles the arm flip (thrust along -z_b).
//!
//! Robust extension (issue 8, [`super::integral`]): the integral surface s = sigma + k_I int(sigma)
//! adds -d / (cos(phi) cos(theta)) to U1, d the vertical force [N] the model misses (estimated by
//! the conditional integrator; 0 with the integral off, which is eq. 26 exactly).

use super::integral::{IntegralGains, SurfaceIntegral};
use super::saturation::sat;
use super::sliding_surface::SlidingSurface;
use super::{all_finite, check_positive, GainError};

/// Smallest cos(phi) cos(theta) the law accepts: beyond ~84 degrees of tilt thrust cannot hold altitude.
pub const MIN_TILT_COS: f32 = 0.1;

/// Gains of eqs. (23)-(27).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AltitudeGains {
    /// k1 of eq. (23) [1/s].
    pub k1: f32,
    /// k2 of eq. (23) [-].
    pub k2: f32,
    /// lambda_z of eq. (26), switching gain [N].
    pub lambda_n: f32,
    /// delta of eq. (27), boundary layer of sigma_z [m/s].
    pub delta_m_s: f32,
}

/// The model terms of eq. (22) at this instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AltitudeModel {
    /// cos(phi) cos(theta) of the current attitude [-].
    pub tilt_cos: f32,
    /// Effective mass along z, m + ks m_w [kg].
    pub mass_kg: f32,
    /// B: known vertical acceleration without thrust [m/s^2] (-g in air).
    pub accel_m_s2: f32,
}

impl AltitudeModel {
    /// A of eq. (22), z row: cos(phi) cos(theta) / m [1/kg].
    pub fn a(&self) -> f32 {
        self.tilt_cos / self.mass_kg
    }
}

/// What one update produced.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AltitudeOutput {
    /// U1 of eq. (26): thrust force along the body z axis [N] (may be negative: the caller clamps).
    pub thrust_n: f32,
    /// The vertical (inertial z) part of that thrust, A m U1 = cos(phi) cos(theta) U1 [N].
    pub vertical_force_n: f32,
    /// sigma_z of eq. (23) [m/s].
    pub sigma: f32,
    /// d: the integral's vertical force, part of `thrust_n` as -d / cos(phi) cos(theta) [N].
    pub integral_n: f32,
    /// False when the inputs were refused (non-finite or tilt too large); outputs are then 0.
    pub valid: bool,
}

/// The altitude SMC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AltitudeControl {
    surface: SlidingSurface,
    lambda_n: f32,
    delta_m_s: f32,
    integral_gains: IntegralGains,
    integral: SurfaceIntegral,
    integrate_dt_s: f32,
    last: AltitudeOutput,
}

impl Default for AltitudeControl {
    fn default() -> Self {
        Self {
            surface: SlidingSurface::default(),
            lambda_n: 1.0,
            delta_m_s: 1.0,
            integral_gains: IntegralGains::OFF,
            integral: SurfaceIntegral::default(),
            integrate_dt_s: 0.0,
            last: AltitudeOutput::default(),
        }
    }
}

impl AltitudeControl {
    /// Set every gain (all finite and > 0); on error the old gains stay.
    pub fn set_gains(&mut self, g: &AltitudeGains) -> Result<(), GainError> {
        check_positive(&[g.k1, g.k2, g.lambda_n, g.delta_m_s])?;
        self.surface.set_gains(g.k1, g.k2)?;
        self.lambda_n = g.lambda_n;
        self.delta_m_s = g.delta_m_s;
        let ig = self.integral_gains;
        self.integral.configure(&ig, g.lambda_n, g.delta_m_s)
    }

    /// Set the integral's k_I [1/s] and bound [N] (both finite and >= 0; [`IntegralGains::OFF`]:
    /// eq. 26 as printed); on error nothing changes.
    pub fn set_integral(&mut self, g: &IntegralGains) -> Result<(), GainError> {
        self.integral.configure(g, self.lambda_n, self.delta_m_s)?;
        self.integral_gains = *g;
        Ok(())
    }

    /// The sliding surface in use.
    pub fn surface(&self) -> &SlidingSurface {
        &self.surface
    }

    /// One step. `z_err_m` = z - z_d [m], `z_err_rate_m_s` = z_dot - z_d_dot [m/s],
    /// `z_ref_accel_m_s2` = z_d_ddot [m/s^2] (feed-forward, 0 for a fixed target). Afterwards the
    /// integral takes this step's sigma over the time [`Self::set_integration`] gave.
    ///
    /// eq. (26): U1 = -(1/k2) A^-1 (k1 z_e_dot + k2 (B - z_d_ddot)) - lambda_z sat(sigma_z),
    /// the equivalent control of eq. (24) plus the switching term.
    #[inline]
    pub fn update(
        &mut self,
        z_err_m: f32,
        z_err_rate_m_s: f32,
        z_ref_accel_m_s2: f32,
        model: &AltitudeModel,
    ) -> AltitudeOutput {
        let ok = all_finite(&[
            z_err_m,
            z_err_rate_m_s,
            z_ref_accel_m_s2,
            model.tilt_cos,
            model.mass_kg,
            model.accel_m_s2,
        ]) && model.tilt_cos >= MIN_TILT_COS
            && model.mass_kg > 0.0;
        if !ok {
            self.last = AltitudeOutput::default();
            return self.last;
        }
        let (k1, k2) = (self.surface.k1(), self.surface.k2());
        let sigma = self.surface.sigma(z_err_m, z_err_rate_m_s); // eq. (23)
        let a_inv = 1.0 / model.a();
        // eq. (24): equivalent control, with the reference acceleration kept inside B.
        let u_eq = -(1.0 / k2)
            * a_inv
            * (k1 * z_err_rate_m_s + k2 * (model.accel_m_s2 - z_ref_accel_m_s2));
        let mut thrust_n = u_eq - self.lambda_n * sat(sigma, self.delta_m_s); // eq. (26)
        let mut d = 0.0;
        if self.integral.enabled() {
            // the integral surface's term: d is an inertial vertical force. The output uses the
            // integral so far; this step's sigma goes into the next one's.
            d = self.integral.value();
            thrust_n -= d / model.tilt_cos;
            self.integral
                .integrate(sigma, self.delta_m_s, self.integrate_dt_s);
        }
        self.last = AltitudeOutput {
            thrust_n,
            vertical_force_n: thrust_n * model.tilt_cos,
            sigma,
            integral_n: d,
            valid: true,
        };
        self.last
    }

    /// How long each following [`Self::update`] integrates its sigma [s]: the step's time, or 0
    /// to hold the integral (thrust or speed limited, a mode that forbids it). Starts at 0.
    #[inline]
    pub fn set_integration(&mut self, dt_s: f32) {
        self.integrate_dt_s = dt_s;
    }

    /// The integral's vertical force d [N].
    pub fn integral_n(&self) -> f32 {
        self.integral.value()
    }

    /// Forget the last output and the integral.
    pub fn reset(&mut self) {
        self.last = AltitudeOutput::default();
        self.integral.reset();
    }

    /// The last output.
    pub fn status(&self) -> &AltitudeOutput {
        &self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn air_hover_model() -> AltitudeModel {
        AltitudeModel {
            tilt_cos: 1.0,
            mass_kg: 1.2,
            accel_m_s2: -9.81,
        }
    }

    fn law() -> AltitudeControl {
        let mut c = AltitudeControl::default();
        c.set_gains(&AltitudeGains {
            k1: 2.0,
            k2: 1.0,
            lambda_n: 6.0,
            delta_m_s: 0.5,
        })
        .unwrap();
        c
    }

    #[test]
    fn test_on_target_level_gives_weight() {
        // GIVEN zero error, level, air (B = -g) THEN U1 = -(1/k2) m (k2 (-g)) = m g = 11.772 N
        let mut c = law();
        let out = c.update(0.0, 0.0, 0.0, &air_hover_model());
        assert!(out.valid);
        assert!((out.thrust_n - 11.772).abs() < 1e-4, "{out:?}");
        assert_eq!(out.sigma, 0.0);
    }

    #[test]
    fn test_equivalent_control_and_switching_hand_computed() {
        // z_e = -0.1 m (below target), z_e_dot = 0.2 m/s, tilt cos 0.9, m = 1.2, B = -9.81:
        // sigma = 2 (-0.1) + 1 (0.2) = 0  -> no switching
        // U_eq = -(1/1) (1.2/0.9) (2 * 0.2 + 1 * (-9.81)) = 12.5467 N
        let mut c = law();
        let m = AltitudeModel {
            tilt_cos: 0.9,
            ..air_hover_model()
        };
        let out = c.update(-0.1, 0.2, 0.0, &m);
        assert!((out.thrust_n - 12.546_667).abs() < 1e-3, "{out:?}");
        // z_e = -1 m, z_e_dot = 0: sigma = -2 < -delta -> sat = -1, U1 = m g + lambda = 17.772
        let out = c.update(-1.0, 0.0, 0.0, &air_hover_model());
        assert!((out.thrust_n - 17.772).abs() < 1e-4);
        // inside the boundary layer: z_e = 0.1, sigma = 0.2, sat = 0.4 -> U1 = 11.772 - 2.4
        let out = c.update(0.1, 0.0, 0.0, &air_hover_model());
        assert!((out.thrust_n - 9.372).abs() < 1e-4);
        assert!((out.vertical_force_n - out.thrust_n).abs() < 1e-6);
    }

    #[test]
    fn test_water_model_compensates_buoyancy() {
        // Underwater, fully submerged: m_k = 2.2 kg, B = (1000*9.81*2e-3 - 1.2*9.81)/2.2 = 3.5673
        // On target: U1 = -(2.2)(3.5673) = -7.848 N: push DOWN with 7.85 N (buoyancy excess).
        let mut c = law();
        let b = (1000.0 * 9.81 * 2e-3 - 1.2 * 9.81) / 2.2;
        let m = AltitudeModel {
            tilt_cos: 1.0,
            mass_kg: 2.2,
            accel_m_s2: b,
        };
        let out = c.update(0.0, 0.0, 0.0, &m);
        assert!((out.thrust_n + 7.848).abs() < 1e-3, "{out:?}");
    }

    #[test]
    fn test_reference_acceleration_feeds_forward() {
        // z_d_ddot = 1 m/s^2: U1 = m (g + 1) = 12.972 N
        let mut c = law();
        let out = c.update(0.0, 0.0, 1.0, &air_hover_model());
        assert!((out.thrust_n - 12.972).abs() < 1e-4);
    }

    #[test]
    fn test_non_finite_inputs_refused() {
        let mut c = law();
        for (e, ed, m) in [
            (f32::NAN, 0.0, air_hover_model()),
            (0.0, f32::INFINITY, air_hover_model()),
            (
                0.0,
                0.0,
                AltitudeModel {
                    tilt_cos: f32::NAN,
                    ..air_hover_model()
                },
            ),
            (
                0.0,
                0.0,
                AltitudeModel {
                    tilt_cos: 0.05,
                    ..air_hover_model()
                },
            ),
            (
                0.0,
                0.0,
                AltitudeModel {
                    mass_kg: 0.0,
                    ..air_hover_model()
                },
            ),
        ] {
            let out = c.update(e, ed, 0.0, &m);
            assert!(!out.valid);
            assert_eq!(out.thrust_n, 0.0);
        }
    }

    #[test]
    fn test_bad_gains_keep_old() {
        let mut c = law();
        let before = c;
        let bad = AltitudeGains {
            k1: 1.0,
            k2: 1.0,
            lambda_n: -1.0,
            delta_m_s: 1.0,
        };
        assert_eq!(c.set_gains(&bad), Err(GainError::NotPositive));
        assert_eq!(c, before);
    }

    #[test]
    fn test_closed_loop_on_a_point_mass_converges() {
        // GIVEN a 1.2 kg point mass under gravity, starting 2 m below the target
        // WHEN the law flies it for 6 s at 1 kHz THEN it ends within 1 cm, without overshoot > 5 %.
        let mut c = law();
        let (mut z, mut v) = (-2.0f32, 0.0f32);
        let mut max_z = z;
        for _ in 0..6000 {
            let out = c.update(z, v, 0.0, &air_hover_model());
            let a = out.thrust_n / 1.2 - 9.81;
            v += a * 1e-3;
            z += v * 1e-3;
            max_z = max_z.max(z);
        }
        assert!(z.abs() < 0.01, "z = {z}");
        assert!(max_z < 0.1, "overshoot {max_z}");
    }

    /// Fly a point mass whose real mass is `real_kg` with the law's model of 1.2 kg for `secs`
    /// from 1 m below the target; the law integrates every step when `integral` is set.
    /// Returns the final error [m] and the integral [N].
    fn fly_heavier(integral: Option<IntegralGains>, real_kg: f32, secs: usize) -> (f32, f32) {
        let mut c = law();
        if let Some(g) = integral {
            c.set_integral(&g).unwrap();
            c.set_integration(1e-3);
        }
        let (mut z, mut v) = (-1.0f32, 0.0f32);
        for _ in 0..secs * 1000 {
            let out = c.update(z, v, 0.0, &air_hover_model());
            let a = out.thrust_n / real_kg - 9.81;
            v += a * 1e-3;
            z += v * 1e-3;
        }
        (z, c.integral_n())
    }

    const INTEGRAL: IntegralGains = IntegralGains {
        ki_1_s: 1.0,
        max: 5.0,
    };

    #[test]
    fn test_integral_surface_removes_the_steady_error_of_a_wrong_mass() {
        // GIVEN a vehicle 10 % heavier than the law's model (1.32 kg, 1.18 N more weight)
        // WHEN the paper's law (no integral) flies it THEN it hangs below the target at
        // sigma = delta (m_real - m) g / lambda, e = sigma / k1 = 0.5 * 1.1772 / 6 / 2 = 4.9 cm
        let (z, d) = fly_heavier(None, 1.32, 20);
        assert!((z + 0.049).abs() < 2e-3, "paper law: z = {z}");
        assert_eq!(d, 0.0);
        // WHEN the integral surface flies it THEN no error is left and d is the weight it missed
        let (z, d) = fly_heavier(Some(INTEGRAL), 1.32, 20);
        assert!(z.abs() < 1e-3, "integral: z = {z}");
        assert!((d + 0.12 * 9.81).abs() < 0.01, "d = {d}");
    }

    #[test]
    fn test_integral_bound_and_hold() {
        // GIVEN a bound of 0.5 N below the 1.18 N missed: d stops at -0.5 N, an error is left
        let (z, d) = fly_heavier(
            Some(IntegralGains {
                ki_1_s: 1.0,
                max: 0.5,
            }),
            1.32,
            20,
        );
        assert_eq!(d, -0.5);
        assert!(z < -0.02, "z = {z}");
        // GIVEN a hold (dt 0): nothing integrates, the output is the paper law's
        let mut c = law();
        c.set_integral(&INTEGRAL).unwrap();
        let paper = law().update(-0.1, 0.05, 0.0, &air_hover_model());
        c.set_integration(0.0);
        for _ in 0..100 {
            assert_eq!(c.update(-0.1, 0.05, 0.0, &air_hover_model()), paper);
        }
        assert_eq!(c.integral_n(), 0.0);
        // integrating, then a reset forgets it; switched off, the bound 0 clears it
        c.set_integration(1e-3);
        for _ in 0..100 {
            c.update(-0.1, 0.05, 0.0, &air_hover_model());
        }
        assert!(c.integral_n() < 0.0);
        let before = c.integral_n();
        c.update(-3.0, 0.0, 0.0, &air_hover_model()); // sigma = -6: outside the layer
        assert_eq!(c.integral_n(), before);
        c.reset();
        assert_eq!(c.integral_n(), 0.0);
        c.update(-0.1, 0.05, 0.0, &air_hover_model());
        c.set_integral(&IntegralGains::OFF).unwrap();
        assert_eq!(c.integral_n(), 0.0);
        assert!(c
            .set_integral(&IntegralGains {
                ki_1_s: -1.0,
                max: 1.0
            })
            .is_err());
    }

    #[test]
    fn test_integral_is_a_vertical_force() {
        // GIVEN d = -1 N (1 N of weight missed), tilted to cos 0.8 THEN U1 gets 1 / 0.8 N more
        let mut c = law();
        c.set_integral(&INTEGRAL).unwrap();
        c.set_integration(1e-3);
        let m = AltitudeModel {
            tilt_cos: 0.8,
            ..air_hover_model()
        };
        // sigma = -0.125 for 1 s: d = k_I lambda / delta * sigma * t = 1 * 12 * -0.125 * 1 = -1.5
        for _ in 0..1000 {
            c.update(-0.0625, 0.0, 0.0, &m);
        }
        let d = c.integral_n();
        assert!((d + 1.5).abs() < 1e-3, "{d}");
        let with = c.update(0.0, 0.0, 0.0, &m);
        let without = law().update(0.0, 0.0, 0.0, &m);
        assert!((with.thrust_n - without.thrust_n + d / 0.8).abs() < 1e-4);
        assert!((with.vertical_force_n - without.vertical_force_n + d).abs() < 1e-4);
        assert_eq!(with.integral_n, d);
    }
}
