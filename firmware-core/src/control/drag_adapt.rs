//! The adaptive water drag model of the robust x/y law (issue 8): a current estimate c_hat and a
//! drag scale k_hat, learnt from the law's sigma, per medium (only water has a drag model).
//!
//! The x/y law feeds the drag forward at the commanded velocity v_c ([`super::position`]). A
//! current c and a wrong Cd make the real drag D(v - c) k (k = Cd_real / Cd_model) instead of the
//! model's D(v): a force that changes with the velocity, so along a path that reverses (the
//! Section 5.3 sine) it is no constant the integral d of the integral surface can learn. The law
//! instead feeds
//!
//!   F_drag = k_hat D(v_c - c_hat)
//!
//! and adapts both from sigma = k2 (v - v_c) by gradient laws on the surface (certainty
//! equivalence, Slotine and Li, "Applied Nonlinear Control", 1991, ch. 8.2), per axis i:
//!
//!   dc_hat_i/dt = g_c sigma_i,    dk_hat/dt = g_k sum_i D_i sigma_i / m_i.
//!
//! A vehicle faster than v_c along an axis (sigma > 0) is pushed by a current along it, so c_hat
//! moves along it; where the drag D and sigma agree in sign the model's drag is too strong, so
//! k_hat falls. Like [`SurfaceIntegral`], each integrates only while |sigma| < delta and never
//! beyond its bound (|c_hat| <= `SMC_WCUR_MAX`, |k_hat - 1| <= `SMC_WDRG_MAX`); the caller holds
//! them (dt 0) where the law's output is cut or the mode forbids learning.

use super::integral::{IntegralGains, SurfaceIntegral};
use super::GainError;

/// The drag model's adapted terms (both off: the drag fed forward as modelled).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DragAdaptation {
    /// c_hat per axis (ENU x, y) [m/s].
    current: [SurfaceIntegral; 2],
    /// k_hat - 1 [-].
    scale: SurfaceIntegral,
}

impl DragAdaptation {
    /// Set the current estimate's gain g_c [1/s] and bound [m/s], and the drag scale's gain g_k
    /// [s^2/m^2] and bound of |k_hat - 1| [-] (all finite and >= 0; [`IntegralGains::OFF`]: that
    /// term off); on error nothing changes.
    pub fn configure(
        &mut self,
        current: &IntegralGains,
        scale: &IntegralGains,
    ) -> Result<(), GainError> {
        let mut next = *self;
        for c in next.current.iter_mut() {
            c.configure(current, 1.0, 1.0)?;
        }
        next.scale.configure(scale, 1.0, 1.0)?;
        *self = next;
        Ok(())
    }

    /// Whether the drag model adapts at all.
    #[inline]
    pub fn enabled(&self) -> bool {
        // both axes of the current share their gains
        self.current[0].enabled() || self.scale.enabled()
    }

    /// The velocity the drag is computed at for the command `v_cmd_m_s`: v_c - c_hat [m/s].
    #[inline]
    pub fn relative_velocity(&self, v_cmd_m_s: [f32; 2]) -> [f32; 2] {
        [
            v_cmd_m_s[0] - self.current[0].value(),
            v_cmd_m_s[1] - self.current[1].value(),
        ]
    }

    /// k_hat [-].
    #[inline]
    pub fn scale(&self) -> f32 {
        1.0 + self.scale.value()
    }

    /// Learn from this step's `sigma` [m/s] (the law's boundary layer `delta_m_s`) and the model
    /// drag `drag_n` [N] (before the scale) on masses `mass_kg` over `dt_s` [s] (0: hold).
    #[inline]
    pub fn adapt(
        &mut self,
        sigma: [f32; 2],
        drag_n: [f32; 2],
        mass_kg: [f32; 2],
        delta_m_s: f32,
        dt_s: f32,
    ) {
        for (c, s) in self.current.iter_mut().zip(sigma) {
            c.integrate(s, delta_m_s, dt_s);
        }
        if sigma[0].abs() < delta_m_s && sigma[1].abs() < delta_m_s {
            let phi = drag_n[0] * sigma[0] / mass_kg[0] + drag_n[1] * sigma[1] / mass_kg[1];
            // the scale's own condition is the axes' (checked above)
            self.scale.integrate(phi, f32::INFINITY, dt_s);
        }
    }

    /// c_hat (x, y) [m/s].
    pub fn current_m_s(&self) -> [f32; 2] {
        [self.current[0].value(), self.current[1].value()]
    }

    /// Forget c_hat and k_hat (k_hat = 1).
    pub fn reset(&mut self) {
        for c in self.current.iter_mut() {
            c.reset();
        }
        self.scale.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn adapt_on(g_c: f32, g_k: f32) -> DragAdaptation {
        let mut a = DragAdaptation::default();
        a.configure(
            &IntegralGains {
                ki_1_s: g_c,
                max: 0.5,
            },
            &IntegralGains {
                ki_1_s: g_k,
                max: 0.7,
            },
        )
        .unwrap();
        a
    }

    #[test]
    fn test_off_by_default_and_with_zero_gains() {
        let a = DragAdaptation::default();
        assert!(!a.enabled());
        assert_eq!(a.relative_velocity([0.3, -0.2]), [0.3, -0.2]);
        assert_eq!(a.scale(), 1.0);
        assert!(!adapt_on(0.0, 0.0).enabled());
        assert!(adapt_on(1.0, 0.0).enabled() && adapt_on(0.0, 1.0).enabled());
    }

    #[test]
    fn test_a_vehicle_ahead_of_the_command_learns_a_current_along_it() {
        // GIVEN sigma +0.1 m/s in x, -0.1 in y for 1 s at g_c = 1 THEN c_hat = (0.1, -0.1) and
        // the drag is computed at v_c - c_hat
        let mut a = adapt_on(1.0, 0.0);
        for _ in 0..1000 {
            a.adapt([0.1, -0.1], [0.0; 2], [2.2; 2], 0.5, 1e-3);
        }
        let c = a.current_m_s();
        assert!(
            (c[0] - 0.1).abs() < 1e-4 && (c[1] + 0.1).abs() < 1e-4,
            "{c:?}"
        );
        let v = a.relative_velocity([0.5, 0.0]);
        assert!((v[0] - 0.4).abs() < 1e-4 && (v[1] - 0.1).abs() < 1e-4);
        // bounded at 0.5 m/s, and a hold (dt 0) or a sigma outside the layer changes nothing
        for _ in 0..10_000 {
            a.adapt([0.1, -0.1], [0.0; 2], [2.2; 2], 0.5, 1e-3);
        }
        assert_eq!(a.current_m_s(), [0.5, -0.5]);
        a.adapt([-0.1, 0.1], [0.0; 2], [2.2; 2], 0.5, 0.0);
        a.adapt([-0.6, 0.1], [0.0; 2], [2.2; 2], 0.5, 1e-3);
        assert_eq!(a.current_m_s()[0], 0.5);
        a.reset();
        assert_eq!(a.current_m_s(), [0.0; 2]);
    }

    #[test]
    fn test_drag_stronger_than_real_lowers_the_scale() {
        // GIVEN moving +x: model drag -1 N; the vehicle runs ahead of v_c (sigma > 0): the real
        // drag is weaker THEN k_hat falls, by g_k D sigma / m dt = 2 * 1 * 0.1 / 2 * 1 s = 0.1
        let mut a = adapt_on(0.0, 2.0);
        for _ in 0..1000 {
            a.adapt([0.1, 0.0], [-1.0, 0.0], [2.0; 2], 0.5, 1e-3);
        }
        assert!((a.scale() - 0.9).abs() < 1e-4, "{}", a.scale());
        // the other way (behind v_c): it rises again; bounded at 1 +- 0.7
        for _ in 0..100_000 {
            a.adapt([-0.1, 0.0], [-1.0, 0.0], [2.0; 2], 0.5, 1e-3);
        }
        assert!((a.scale() - 1.7).abs() < 1e-6);
        // one axis outside the boundary layer: no scale update
        let s = a.scale();
        a.adapt([0.1, 0.6], [-1.0, 0.0], [2.0; 2], 0.5, 1e-3);
        assert_eq!(a.scale(), s);
    }
}
