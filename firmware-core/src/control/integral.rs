//! The integral part of an integral sliding surface (eq. 23 extended), one axis: the robust laws'
//! only state.
//!
//! The paper's surface sigma = k1 e + k2 e_dot (eq. 23) gets an integral, s = sigma + k_I int(sigma)
//! = k2 e_dot + (k1 + k_I k2) e + k_I k1 int(e): on s = 0 the error obeys (k2 p + k1)(p + k_I) e = 0,
//! the paper's pole k1/k2 and one more at k_I. Inside the boundary layer of eq. (27), where
//! lambda sat(s/delta) = (lambda/delta) s, the law's switching term on s is the paper's term on sigma
//! plus
//!
//!   d = (lambda/delta) k_I int(sigma) dt,
//!
//! which this type keeps, in the law's output unit (N, m/s^2, N m). It is a conditional integrator
//! (Seshagiri and Khalil): it integrates only while |sigma| < delta, so a large error (the reaching
//! phase, where sat() is +-1 and s would not act linearly) never winds it up, and never beyond
//! +-`max`. In steady state sigma -> 0 and d holds the constant force the model misses: no steady
//! error is left. The caller says when the output d feeds is saturated or the mode forbids
//! integration (a time step of 0 to [`SurfaceIntegral::integrate`]: hold).

use super::GainError;

/// k_I and the bound of one integral.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IntegralGains {
    /// k_I, the integral's pole on the surface [1/s] (>= 0; 0: no integral).
    pub ki_1_s: f32,
    /// Largest |d| [the law's output unit] (>= 0; 0: no integral).
    pub max: f32,
}

impl IntegralGains {
    /// No integral: the paper's law.
    pub const OFF: IntegralGains = IntegralGains {
        ki_1_s: 0.0,
        max: 0.0,
    };
}

/// One axis' integral d of an integral sliding surface.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceIntegral {
    /// k_I lambda / delta: d's rate per unit of sigma [output unit / (sigma unit s)].
    rate: f32,
    /// Bound of |d| [output unit].
    max: f32,
    /// d [output unit].
    value: f32,
}

impl SurfaceIntegral {
    /// Set k_I and the bound for a law with switching gain `lambda` and boundary layer `delta`
    /// (both > 0, checked by the law). k_I and the bound must be finite and >= 0; on error
    /// nothing changes. A value beyond a lowered bound is cut to it.
    pub fn configure(
        &mut self,
        g: &IntegralGains,
        lambda: f32,
        delta: f32,
    ) -> Result<(), GainError> {
        check_non_negative(&[g.ki_1_s, g.max])?;
        // a bound of 0 switches the integral off as k_I = 0 does: one test in enabled()
        self.rate = if g.max > 0.0 {
            g.ki_1_s * lambda / delta
        } else {
            0.0
        };
        self.max = g.max;
        self.value = self.value.clamp(-self.max, self.max);
        Ok(())
    }

    /// d [output unit]: what the law subtracts from its output.
    #[inline]
    pub fn value(&self) -> f32 {
        self.value
    }

    /// Whether the integral can act at all (k_I and the bound both > 0).
    #[inline]
    pub fn enabled(&self) -> bool {
        self.rate > 0.0
    }

    /// Integrate `sigma` over `dt_s` [s] (0: hold, the caller's anti-windup) if sigma is inside
    /// the boundary layer |sigma| < `delta`; keep within the bound. A non-finite sigma or dt, or a
    /// dt outside (0, 1) s, changes nothing.
    #[inline(always)]
    pub fn integrate(&mut self, sigma: f32, delta: f32, dt_s: f32) {
        // NaN fails the comparisons; a hold (dt 0) is skipped.
        if dt_s > 0.0 && dt_s < 1.0 && sigma.abs() < delta {
            let v = self.value + self.rate * sigma * dt_s;
            let m = self.max;
            self.value = if v > m {
                m
            } else if v < -m {
                -m
            } else {
                v
            };
        }
    }

    /// Forget d.
    pub fn reset(&mut self) {
        self.value = 0.0;
    }
}

fn check_non_negative(values: &[f32]) -> Result<(), GainError> {
    for v in values {
        if !v.is_finite() {
            return Err(GainError::NotFinite);
        }
        if *v < 0.0 {
            return Err(GainError::NotPositive);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integral(ki: f32, max: f32) -> SurfaceIntegral {
        let mut i = SurfaceIntegral::default();
        i.configure(&IntegralGains { ki_1_s: ki, max }, 4.0, 0.5)
            .unwrap();
        i
    }

    #[test]
    fn test_integrates_inside_the_layer_at_ki_lambda_over_delta() {
        // GIVEN k_I = 1, lambda = 4, delta = 0.5: rate 8 per unit sigma per s
        // WHEN sigma = 0.1 for 0.5 s THEN d = 8 * 0.1 * 0.5 = 0.4
        let mut i = integral(1.0, 10.0);
        for _ in 0..500 {
            i.integrate(0.1, 0.5, 1e-3);
        }
        assert!((i.value() - 0.4).abs() < 1e-4, "{}", i.value());
    }

    #[test]
    fn test_frozen_outside_the_layer_on_hold_and_on_bad_input() {
        let mut i = integral(1.0, 10.0);
        i.integrate(0.5, 0.5, 1e-3); // |sigma| = delta: outside
        i.integrate(-3.0, 0.5, 1e-3);
        i.integrate(0.1, 0.5, 0.0); // hold: saturated output or mode
        i.integrate(f32::NAN, 0.5, 1e-3);
        for bad in [f32::NAN, -1e-3, 1.5, f32::INFINITY] {
            i.integrate(0.1, 0.5, bad);
        }
        assert_eq!(i.value(), 0.0);
    }

    #[test]
    fn test_bound_holds_and_a_lowered_bound_cuts() {
        let mut i = integral(10.0, 0.3);
        for _ in 0..10_000 {
            i.integrate(0.4, 0.5, 1e-3);
        }
        assert_eq!(i.value(), 0.3);
        for _ in 0..10_000 {
            i.integrate(-0.4, 0.5, 1e-3);
        }
        assert_eq!(i.value(), -0.3);
        i.configure(
            &IntegralGains {
                ki_1_s: 10.0,
                max: 0.1,
            },
            4.0,
            0.5,
        )
        .unwrap();
        assert_eq!(i.value(), -0.1);
        // switched off: the bound 0 cuts it to nothing and it stays there
        i.configure(&IntegralGains::OFF, 4.0, 0.5).unwrap();
        assert!(!i.enabled());
        i.integrate(0.4, 0.5, 1e-3);
        assert_eq!(i.value(), 0.0);
        i = integral(1.0, 1.0);
        i.integrate(0.4, 0.5, 1e-3);
        i.reset();
        assert_eq!(i.value(), 0.0);
    }

    #[test]
    fn test_bad_gains_refused_and_kept() {
        let mut i = integral(1.0, 1.0);
        let before = i;
        for g in [
            IntegralGains {
                ki_1_s: -1.0,
                max: 1.0,
            },
            IntegralGains {
                ki_1_s: 1.0,
                max: f32::NAN,
            },
        ] {
            assert!(i.configure(&g, 4.0, 0.5).is_err());
        }
        assert_eq!(i, before);
    }
}
