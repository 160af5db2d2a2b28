//! Altitude sliding-mode control, eqs. (22)-(26): the thrust U1 that keeps the vertical error on
//! the manifold sigma_z = k1 z_e + k2 z_e_dot of eq. (23).
//!
//! Error dynamics (eq. 22, z row): z_e_ddot = A U1 + B - z_d_ddot with A = cos(phi) cos(theta) / m_k
//! and B the known acceleration of everything but thrust (gravity; underwater also buoyancy and
//! drag: the compound multi-model's water terms, blended by ks). U1 here is the force along the
//! body z axis; the mixer turns it into rotor speeds and handles the arm flip (thrust along -z_b).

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
    /// False when the inputs were refused (non-finite or tilt too large); outputs are then 0.
    pub valid: bool,
}

/// The altitude SMC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AltitudeControl {
    surface: SlidingSurface,
    lambda_n: f32,
    delta_m_s: f32,
    last: AltitudeOutput,
}

impl Default for AltitudeControl {
    fn default() -> Self {
        Self {
            surface: SlidingSurface::default(),
            lambda_n: 1.0,
            delta_m_s: 1.0,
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
        Ok(())
    }

    /// The sliding surface in use.
    pub fn surface(&self) -> &SlidingSurface {
        &self.surface
    }

    /// One step. `z_err_m` = z - z_d [m], `z_err_rate_m_s` = z_dot - z_d_dot [m/s],
    /// `z_ref_accel_m_s2` = z_d_ddot [m/s^2] (feed-forward, 0 for a fixed target).
    ///
    /// eq. (26): U1 = -(1/k2) A^-1 (k1 z_e_dot + k2 (B - z_d_ddot)) - lambda_z sat(sigma_z),
    /// the equivalent control of eq. (24) plus the switching term.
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
        let thrust_n = u_eq - self.lambda_n * sat(sigma, self.delta_m_s); // eq. (26)
        self.last = AltitudeOutput {
            thrust_n,
            vertical_force_n: thrust_n * model.tilt_cos,
            sigma,
            valid: true,
        };
        self.last
    }

    /// Forget the last output.
    pub fn reset(&mut self) {
        self.last = AltitudeOutput::default();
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
}
