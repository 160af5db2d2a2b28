//! Attitude sliding-mode control, eq. (28): body moments U_eta = (U2, U3, U4) that keep each
//! Euler-angle error on its manifold sigma = k1 e + k2 e_dot.
//!
//! eq. (28): U_eta = -(k1/k2) A_eta^-1 e_dot - lambda sat(sigma), with A_eta^-1 = J (small angles,
//! eq. 8) and J the effective inertia (J + ks added inertia). Moments the model knows (buoyancy
//! moment, rotor gyroscopic moment, w x J w) are cancelled as part of the equivalent control: the
//! water model's buoyancy centre lies below the CG and would otherwise tip the vehicle over.
//! Output moments are body-frame; the mixer handles the arm flip (moments reverse with the arms).
//!
//! Robust extension (issue 8, [`super::integral`]): the integral surface s = sigma + k_I int(sigma)
//! per axis adds -d to the moment, d the moment [N m] the model misses (a buoyancy centre or a
//! rotor that differs); the caller stops it while the mixer cannot give the moment asked.

use libm::floorf;

use super::integral::{IntegralGains, SurfaceIntegral};
use super::saturation::sat;
use super::sliding_surface::SlidingSurface;
use super::{all_finite, check_positive, GainError};

/// Gains of one axis group of eq. (28).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeGains {
    /// k1 of the surface [1/s].
    pub k1: f32,
    /// k2 of the surface [-].
    pub k2: f32,
    /// lambda_eta, switching gain [N m].
    pub lambda_n_m: f32,
    /// delta of eq. (27), boundary layer of sigma [rad/s].
    pub delta_rad_s: f32,
}

/// What one update produced.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AttitudeOutput {
    /// Body moments (roll, pitch, yaw) [N m].
    pub moment_n_m: [f32; 3],
    /// sigma of each axis [rad/s].
    pub sigma: [f32; 3],
    /// d of each axis, part of `moment_n_m` as -d [N m].
    pub integral_n_m: [f32; 3],
    /// False when the inputs were refused; the moments are then 0.
    pub valid: bool,
}

/// The attitude SMC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeControl {
    surface: [SlidingSurface; 3],
    lambda_n_m: [f32; 3],
    delta_rad_s: [f32; 3],
    inertia_kg_m2: [f32; 3],
    integral_gains: [IntegralGains; 2],
    integral: [SurfaceIntegral; 3],
    integrate_dt_s: [f32; 3],
    last: AttitudeOutput,
}

impl Default for AttitudeControl {
    fn default() -> Self {
        Self {
            surface: [SlidingSurface::default(); 3],
            lambda_n_m: [0.1; 3],
            delta_rad_s: [1.0; 3],
            inertia_kg_m2: [0.02; 3],
            integral_gains: [IntegralGains::OFF; 2],
            integral: [SurfaceIntegral::default(); 3],
            integrate_dt_s: [0.0; 3],
            last: AttitudeOutput::default(),
        }
    }
}

/// Wrap an angle to (-pi, pi] [rad] (non-finite stays non-finite).
fn wrap_pi(a: f32) -> f32 {
    use core::f32::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    let r = a - TAU * floorf((a + PI) / TAU);
    if r <= -PI {
        r + TAU
    } else if r > PI {
        r - TAU
    } else {
        r
    }
}

impl AttitudeControl {
    /// Set roll/pitch and yaw gains (all finite and > 0); on error nothing changes.
    pub fn set_gains(
        &mut self,
        roll_pitch: &AttitudeGains,
        yaw: &AttitudeGains,
    ) -> Result<(), GainError> {
        for g in [roll_pitch, yaw] {
            check_positive(&[g.k1, g.k2, g.lambda_n_m, g.delta_rad_s])?;
        }
        for (i, g) in [roll_pitch, roll_pitch, yaw].into_iter().enumerate() {
            self.surface[i].set_gains(g.k1, g.k2)?;
            self.lambda_n_m[i] = g.lambda_n_m;
            self.delta_rad_s[i] = g.delta_rad_s;
        }
        let [rp, yw] = self.integral_gains;
        self.set_integral(&rp, &yw)
    }

    /// Set the integrals' k_I [1/s] and bounds [N m] for roll/pitch and yaw (all finite and
    /// >= 0; [`IntegralGains::OFF`]: eq. 28 as printed); on error nothing changes.
    pub fn set_integral(
        &mut self,
        roll_pitch: &IntegralGains,
        yaw: &IntegralGains,
    ) -> Result<(), GainError> {
        let mut next = self.integral;
        for (i, g) in [roll_pitch, roll_pitch, yaw].into_iter().enumerate() {
            next[i].configure(g, self.lambda_n_m[i], self.delta_rad_s[i])?;
        }
        self.integral = next;
        self.integral_gains = [*roll_pitch, *yaw];
        Ok(())
    }

    /// The effective inertia in use [kg m^2].
    #[inline]
    pub fn inertia_kg_m2(&self) -> [f32; 3] {
        self.inertia_kg_m2
    }

    /// Effective inertia about body x, y, z [kg m^2] (all finite and > 0).
    pub fn set_inertia(&mut self, inertia_kg_m2: [f32; 3]) -> Result<(), GainError> {
        check_positive(&inertia_kg_m2)?;
        self.inertia_kg_m2 = inertia_kg_m2;
        Ok(())
    }

    /// One step. `err_rad` = eta - eta_d (the yaw error is wrapped here), `err_rate_rad_s` =
    /// eta_dot - eta_d_dot, `known_moment_n_m` = modelled body moments other than the rotors' U2-U4.
    #[inline]
    pub fn update(
        &mut self,
        err_rad: [f32; 3],
        err_rate_rad_s: [f32; 3],
        known_moment_n_m: [f32; 3],
    ) -> AttitudeOutput {
        let ok =
            all_finite(&err_rad) && all_finite(&err_rate_rad_s) && all_finite(&known_moment_n_m);
        if !ok {
            self.last = AttitudeOutput::default();
            return self.last;
        }
        let mut e = err_rad;
        e[2] = wrap_pi(e[2]);
        let mut out = AttitudeOutput {
            valid: true,
            ..AttitudeOutput::default()
        };
        for i in 0..3 {
            let s = &self.surface[i];
            let sigma = s.sigma(e[i], err_rate_rad_s[i]); // eq. (23) form
                                                          // eq. (28), with the known moments cancelled in the equivalent control
            out.moment_n_m[i] = -s.slope() * self.inertia_kg_m2[i] * err_rate_rad_s[i]
                - self.lambda_n_m[i] * sat(sigma, self.delta_rad_s[i])
                - known_moment_n_m[i];
            out.sigma[i] = sigma;
        }
        if self.integral[0].enabled() || self.integral[2].enabled() {
            for i in 0..3 {
                // the integral surface's term; the output uses the integral so far, this step's
                // sigma goes into the next one's
                let d = self.integral[i].value();
                out.moment_n_m[i] -= d;
                out.integral_n_m[i] = d;
                self.integral[i].integrate(
                    out.sigma[i],
                    self.delta_rad_s[i],
                    self.integrate_dt_s[i],
                );
            }
        }
        self.last = out;
        out
    }

    /// How long each following [`Self::update`] integrates each axis' sigma [s]: the step's
    /// time, or 0 to hold that axis' integral (the mixer cut its moment, a mode that forbids it).
    /// Starts at 0.
    #[inline]
    pub fn set_integration(&mut self, dt_s: [f32; 3]) {
        self.integrate_dt_s = dt_s;
    }

    /// The integrals' moments d (roll, pitch, yaw) [N m].
    pub fn integral_n_m(&self) -> [f32; 3] {
        [
            self.integral[0].value(),
            self.integral[1].value(),
            self.integral[2].value(),
        ]
    }

    /// Forget the last output and the integrals.
    pub fn reset(&mut self) {
        self.last = AttitudeOutput::default();
        for i in self.integral.iter_mut() {
            i.reset();
        }
    }

    /// The last output.
    pub fn status(&self) -> &AttitudeOutput {
        &self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::integral::IntegralGains;

    fn law() -> AttitudeControl {
        let mut a = AttitudeControl::default();
        let rp = AttitudeGains {
            k1: 4.0,
            k2: 1.0,
            lambda_n_m: 0.5,
            delta_rad_s: 1.0,
        };
        let yaw = AttitudeGains {
            k1: 2.0,
            k2: 1.0,
            lambda_n_m: 0.05,
            delta_rad_s: 0.5,
        };
        a.set_gains(&rp, &yaw).unwrap();
        a.set_inertia([2.365e-2, 1.318e-2, 1.318e-2]).unwrap();
        a
    }

    #[test]
    fn test_zero_error_gives_zero_moment() {
        let mut a = law();
        let out = a.update([0.0; 3], [0.0; 3], [0.0; 3]);
        assert!(out.valid && out.moment_n_m == [0.0; 3]);
    }

    #[test]
    fn test_hand_computed_moments() {
        // roll: e = 0.1, e_dot = 0.2: sigma = 0.6 -> sat 0.6; M = -4*0.02365*0.2 - 0.5*0.6 = -0.31892
        // pitch: e = -0.5, e_dot = 0: sigma = -2 -> sat -1; M = +0.5
        // yaw: e = 0.1, e_dot = 0: sigma = 0.2 -> sat 0.4; M = -0.02; known moment 0.01 -> -0.03
        let mut a = law();
        let out = a.update([0.1, -0.5, 0.1], [0.2, 0.0, 0.0], [0.0, 0.0, 0.01]);
        assert!((out.moment_n_m[0] + 0.318_92).abs() < 1e-5, "{out:?}");
        assert!((out.moment_n_m[1] - 0.5).abs() < 1e-6);
        assert!((out.moment_n_m[2] + 0.03).abs() < 1e-6);
    }

    #[test]
    fn test_yaw_error_is_wrapped() {
        // yaw error of 2 pi - 0.1 is really -0.1: pushes positive
        let mut a = law();
        let out = a.update(
            [0.0, 0.0, 2.0 * core::f32::consts::PI - 0.1],
            [0.0; 3],
            [0.0; 3],
        );
        assert!((out.moment_n_m[2] - 0.05 * 0.4).abs() < 1e-4, "{out:?}");
    }

    #[test]
    fn test_wrap_pi() {
        use core::f32::consts::PI;
        assert_eq!(wrap_pi(0.3), 0.3);
        assert_eq!(wrap_pi(PI), PI);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-6);
        assert!((wrap_pi(2.0 * PI - 0.1) + 0.1).abs() < 1e-5);
        assert!((wrap_pi(-3.0 * PI + 0.2) - (-PI + 0.2)).abs() < 1e-5);
        assert!((wrap_pi(7.0 * PI - 0.1) - (PI - 0.1)).abs() < 1e-5);
        for i in -40..40 {
            let a = i as f32 * 0.37;
            let w = wrap_pi(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!((libm::sinf(w) - libm::sinf(a)).abs() < 1e-5);
            assert!((libm::cosf(w) - libm::cosf(a)).abs() < 1e-5);
        }
        assert!(wrap_pi(f32::NAN).is_nan());
    }

    #[test]
    fn test_non_finite_refused() {
        let mut a = law();
        for (e, r, k) in [
            ([f32::NAN, 0.0, 0.0], [0.0; 3], [0.0; 3]),
            ([0.0; 3], [0.0, f32::INFINITY, 0.0], [0.0; 3]),
            ([0.0; 3], [0.0; 3], [0.0, 0.0, f32::NAN]),
        ] {
            let out = a.update(e, r, k);
            assert!(!out.valid && out.moment_n_m == [0.0; 3]);
        }
        assert!(a.set_inertia([0.0, 1.0, 1.0]).is_err());
    }

    #[test]
    fn test_closed_loop_holds_against_destabilising_buoyancy() {
        // GIVEN a roll axis with an unstable moment 0.39 sin(phi) (buoyancy 19.6 N, 2 cm below CG)
        // WHEN the law knows it and starts 0.3 rad off THEN roll settles within 1 mrad in 3 s.
        let mut a = law();
        let j = 2.365e-2f32;
        let (mut phi, mut p) = (0.3f32, 0.0f32);
        for _ in 0..3000 {
            let known = [0.392 * libm::sinf(phi), 0.0, 0.0];
            let out = a.update([phi, 0.0, 0.0], [p, 0.0, 0.0], known);
            let m = out.moment_n_m[0] + known[0];
            p += m / j * 1e-3;
            phi += p * 1e-3;
        }
        assert!(phi.abs() < 1e-3, "phi = {phi}");
    }

    #[test]
    fn test_integral_surface_holds_against_an_unknown_moment() {
        // GIVEN a roll axis with 0.02 N m the law does not know (a buoyancy centre 1 mm off)
        // WHEN flown 5 s from level THEN the paper's law is left sigma = delta M / lambda = 0.04,
        // e = sigma / k1 = 10 mrad off; the integral surface ends within 0.1 mrad, d = 0.02 N m.
        let fly = |integral: bool| {
            let mut a = law();
            if integral {
                let g = IntegralGains {
                    ki_1_s: 3.0,
                    max: 0.2,
                };
                a.set_integral(&g, &IntegralGains::OFF).unwrap();
                a.set_integration([1e-3; 3]);
            }
            let j = 2.365e-2f32;
            let (mut phi, mut p) = (0.0f32, 0.0f32);
            for _ in 0..5000 {
                let out = a.update([phi, 0.0, 0.0], [p, 0.0, 0.0], [0.0; 3]);
                p += (out.moment_n_m[0] + 0.02) / j * 1e-3;
                phi += p * 1e-3;
            }
            (phi, a.integral_n_m())
        };
        let (phi, d) = fly(false);
        assert!(
            (phi - 0.01).abs() < 5e-4 && d == [0.0; 3],
            "paper law: {phi} {d:?}"
        );
        let (phi, d) = fly(true);
        assert!(phi.abs() < 1e-4, "integral: {phi}");
        assert!(
            (d[0] - 0.02).abs() < 1e-3 && d[1] == 0.0 && d[2] == 0.0,
            "{d:?}"
        );
    }

    #[test]
    fn test_integral_holds_per_axis() {
        let mut a = law();
        let g = IntegralGains {
            ki_1_s: 1.0,
            max: 0.1,
        };
        a.set_integral(&g, &g).unwrap();
        // yaw held (the mixer cut it), roll and pitch integrate
        a.set_integration([1e-3, 1e-3, 0.0]);
        a.update([0.05, -0.05, 0.05], [0.0; 3], [0.0; 3]);
        let d = a.integral_n_m();
        assert!(d[0] > 0.0 && d[1] < 0.0 && d[2] == 0.0, "{d:?}");
        // the output carries it: the paper law's moments minus d
        let with = a.update([0.0; 3], [0.0; 3], [0.0; 3]);
        assert_eq!(with.moment_n_m, [-d[0], -d[1], 0.0]);
        assert!(a
            .set_integral(
                &g,
                &IntegralGains {
                    ki_1_s: f32::NAN,
                    max: 0.1
                }
            )
            .is_err());
        a.reset();
        assert_eq!(a.integral_n_m(), [0.0; 3]);
    }
}
