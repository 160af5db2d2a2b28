//! Horizontal position control: "the desired attitude is calculated from the position errors".
//!
//! Each of x and y gets the sliding-mode structure of eqs. (23)-(27) at acceleration level
//! (a_d = x_d_ddot - (k1/k2) x_e_dot - lambda sat(sigma)); the desired thrust vector
//! (m a_x, m a_y, F_z), with F_z from the altitude law, is rotated by the yaw and turned into the
//! roll and pitch that point the thrust axis along it (eq. 7's A_xi rows), limited to a maximum tilt.
//! With the arms flipped the thrust acts along -z_b, so the body axis points against the force.

use libm::{atan2f, cosf, sinf, sqrtf, tanf};

use super::saturation::sat;
use super::sliding_surface::SlidingSurface;
use super::{all_finite, check_positive, GainError};

/// Gains of the horizontal sliding-mode law (shared by x and y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGains {
    /// k1 of the surface [1/s].
    pub k1: f32,
    /// k2 of the surface [-].
    pub k2: f32,
    /// Switching gain [m/s^2].
    pub lambda_m_s2: f32,
    /// Boundary layer of sigma [m/s].
    pub delta_m_s: f32,
}

/// Inputs of one update beyond the errors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustContext {
    /// Vertical thrust force the altitude law asks for [N] (inertial z).
    pub vertical_force_n: f32,
    /// Effective mass along x and y (m + ks m_u, m + ks m_v) [kg].
    pub mass_kg: [f32; 2],
    /// Known horizontal force that is not thrust (e.g. water drag), inertial x, y [N].
    pub known_force_n: [f32; 2],
    /// Yaw of the vehicle [rad].
    pub yaw_rad: f32,
    /// +1 when thrust acts along +z_b (arms at 0), -1 when along -z_b (arms at pi).
    pub thrust_sign: f32,
}

/// What one update produced.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionOutput {
    /// Desired horizontal acceleration, inertial x, y [m/s^2].
    pub accel_m_s2: [f32; 2],
    /// Desired roll [rad].
    pub roll_rad: f32,
    /// Desired pitch [rad].
    pub pitch_rad: f32,
    /// True when the tilt limit cut the horizontal force.
    pub tilt_limited: bool,
    /// False when the inputs were refused; the output is then level.
    pub valid: bool,
}

/// The horizontal position law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionControl {
    surface: SlidingSurface,
    lambda_m_s2: f32,
    delta_m_s: f32,
    max_tilt_rad: f32,
    last: PositionOutput,
}

impl Default for PositionControl {
    fn default() -> Self {
        Self {
            surface: SlidingSurface::default(),
            lambda_m_s2: 1.0,
            delta_m_s: 1.0,
            max_tilt_rad: 0.35,
            last: PositionOutput::default(),
        }
    }
}

impl PositionControl {
    /// Set the gains (all finite and > 0); on error the old gains stay.
    pub fn set_gains(&mut self, g: &PositionGains) -> Result<(), GainError> {
        check_positive(&[g.k1, g.k2, g.lambda_m_s2, g.delta_m_s])?;
        self.surface.set_gains(g.k1, g.k2)?;
        self.lambda_m_s2 = g.lambda_m_s2;
        self.delta_m_s = g.delta_m_s;
        Ok(())
    }

    /// Largest tilt of the thrust axis from the vertical [rad], in (0, 1.4].
    pub fn set_max_tilt(&mut self, max_tilt_rad: f32) -> Result<(), GainError> {
        check_positive(&[max_tilt_rad])?;
        self.max_tilt_rad = max_tilt_rad.min(1.4);
        Ok(())
    }

    /// The sliding surface in use.
    pub fn surface(&self) -> &SlidingSurface {
        &self.surface
    }

    /// One step. `err_m` = (x - x_d, y - y_d) [m], `err_rate_m_s` = velocity error [m/s],
    /// `ref_accel_m_s2` = (x_d_ddot, y_d_ddot) feed-forward [m/s^2].
    pub fn update(
        &mut self,
        err_m: [f32; 2],
        err_rate_m_s: [f32; 2],
        ref_accel_m_s2: [f32; 2],
        ctx: &ThrustContext,
    ) -> PositionOutput {
        let ok = all_finite(&[
            err_m[0],
            err_m[1],
            err_rate_m_s[0],
            err_rate_m_s[1],
            ref_accel_m_s2[0],
            ref_accel_m_s2[1],
            ctx.vertical_force_n,
            ctx.mass_kg[0],
            ctx.mass_kg[1],
            ctx.known_force_n[0],
            ctx.known_force_n[1],
            ctx.yaw_rad,
            ctx.thrust_sign,
        ]) && ctx.mass_kg[0] > 0.0
            && ctx.mass_kg[1] > 0.0;
        if !ok {
            self.last = PositionOutput::default();
            return self.last;
        }
        let c = self.surface.slope();
        let mut accel = [0.0f32; 2];
        for i in 0..2 {
            let sigma = self.surface.sigma(err_m[i], err_rate_m_s[i]); // eq. (23) form
                                                                       // equivalent control (eq. 24 form, A = 1 at acceleration level) + switching (eq. 26 form)
            accel[i] = ref_accel_m_s2[i]
                - c * err_rate_m_s[i]
                - self.lambda_m_s2 * sat(sigma, self.delta_m_s);
        }
        let force = [
            ctx.mass_kg[0] * accel[0] - ctx.known_force_n[0],
            ctx.mass_kg[1] * accel[1] - ctx.known_force_n[1],
            ctx.vertical_force_n,
        ];
        let (roll_rad, pitch_rad, tilt_limited) =
            attitude_from_force(force, ctx.yaw_rad, ctx.thrust_sign, self.max_tilt_rad);
        self.last = PositionOutput {
            accel_m_s2: accel,
            roll_rad,
            pitch_rad,
            tilt_limited,
            valid: true,
        };
        self.last
    }

    /// Forget the last output.
    pub fn reset(&mut self) {
        self.last = PositionOutput::default();
    }

    /// The last output.
    pub fn status(&self) -> &PositionOutput {
        &self.last
    }
}

/// Roll and pitch [rad] that point the thrust (along `thrust_sign` * z_b) along the inertial force
/// `force_n`, for yaw `yaw_rad`, with the axis at most `max_tilt_rad` from the vertical; also whether
/// the limit cut the horizontal part. A force whose vertical part the thrust cannot produce
/// (thrust_sign * F_z <= 0) gives a level attitude.
///
/// From eq. (1), z_b in the yaw-rotated frame is (sin(theta) cos(phi), -sin(phi), cos(theta) cos(phi)).
pub fn attitude_from_force(
    force_n: [f32; 3],
    yaw_rad: f32,
    thrust_sign: f32,
    max_tilt_rad: f32,
) -> (f32, f32, bool) {
    let s = if thrust_sign < 0.0 { -1.0 } else { 1.0 };
    let v = [s * force_n[0], s * force_n[1], s * force_n[2]];
    if !all_finite(&v) || v[2] <= 0.0 {
        return (0.0, 0.0, v[0] != 0.0 || v[1] != 0.0);
    }
    let (sy, cy) = (sinf(yaw_rad), cosf(yaw_rad));
    let mut v1 = cy * v[0] + sy * v[1];
    let mut v2 = -sy * v[0] + cy * v[1];
    let v3 = v[2];
    let h = sqrtf(v1 * v1 + v2 * v2);
    let h_max = tanf(max_tilt_rad) * v3;
    let limited = h > h_max;
    if limited {
        let k = h_max / h;
        v1 *= k;
        v2 *= k;
    }
    let pitch = atan2f(v1, v3);
    let roll = atan2f(-v2, sqrtf(v1 * v1 + v3 * v3));
    (roll, pitch, limited)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx(fz: f32, yaw: f32, sign: f32) -> ThrustContext {
        ThrustContext {
            vertical_force_n: fz,
            mass_kg: [1.2, 1.2],
            known_force_n: [0.0, 0.0],
            yaw_rad: yaw,
            thrust_sign: sign,
        }
    }

    fn law() -> PositionControl {
        let mut p = PositionControl::default();
        p.set_gains(&PositionGains {
            k1: 1.0,
            k2: 1.0,
            lambda_m_s2: 2.0,
            delta_m_s: 1.0,
        })
        .unwrap();
        p.set_max_tilt(0.5).unwrap();
        p
    }

    #[test]
    fn test_forward_force_pitches_nose_down_in_air() {
        // F = (1, 0, 10) N, yaw 0, air: pitch = atan(0.1) = 0.0997 rad, roll 0 (+pitch tilts z_b to +x)
        let (r, p, lim) = attitude_from_force([1.0, 0.0, 10.0], 0.0, 1.0, 0.5);
        assert!((p - 0.099_669).abs() < 1e-5 && r.abs() < 1e-7 && !lim);
        // F = (0, 1, 10): roll = -atan(0.1) (z_b = (0, -sin phi, ..) must point to +y)
        let (r, p, _) = attitude_from_force([0.0, 1.0, 10.0], 0.0, 1.0, 0.5);
        assert!((r + 0.099_669).abs() < 1e-5 && p.abs() < 1e-7);
    }

    #[test]
    fn test_yaw_rotates_the_force() {
        // yaw = 90 deg: an east force is to the body's right -> positive roll
        let (r, p, _) =
            attitude_from_force([1.0, 0.0, 10.0], core::f32::consts::FRAC_PI_2, 1.0, 0.5);
        assert!((r - 0.099_669).abs() < 1e-4 && p.abs() < 1e-4, "{r} {p}");
    }

    #[test]
    fn test_flipped_arms_point_the_body_against_the_force() {
        // water: F = (1, 0, -10) (down, thrust along -z_b) -> z_b along (-1, 0, 10): pitch -0.0997
        let (r, p, _) = attitude_from_force([1.0, 0.0, -10.0], 0.0, -1.0, 0.5);
        assert!((p + 0.099_669).abs() < 1e-5 && r.abs() < 1e-7);
    }

    #[test]
    fn test_tilt_limit_and_unreachable_vertical() {
        // F = (10, 0, 10): 45 deg wanted, limited to 0.5 rad
        let (r, p, lim) = attitude_from_force([10.0, 0.0, 10.0], 0.0, 1.0, 0.5);
        assert!(lim && (p - 0.5).abs() < 1e-5 && r.abs() < 1e-6);
        // the diagonal: total tilt limited, each angle below it
        let (r, p, lim) = attitude_from_force([10.0, 10.0, 10.0], 0.0, 1.0, 0.5);
        assert!(lim && p.abs() < 0.5 && r.abs() < 0.5);
        let c = libm::cosf(r) * libm::cosf(p);
        assert!((c - libm::cosf(0.5)).abs() < 1e-4, "tilt cos {c}");
        // air, downward force wanted: thrust cannot -> level
        assert_eq!(
            attitude_from_force([3.0, 0.0, -1.0], 0.0, 1.0, 0.5),
            (0.0, 0.0, true)
        );
    }

    #[test]
    fn test_update_hand_computed() {
        // e = (-1, 0) m, e_dot = (0, 0): sigma_x = -1 -> sat = -1 -> a_x = 0 - 0 + 2 = 2 m/s^2
        // F = (2.4, 0, 11.772) -> pitch = atan(2.4 / 11.772) = 0.20107 rad
        let mut p = law();
        let out = p.update([-1.0, 0.0], [0.0, 0.0], [0.0, 0.0], &ctx(11.772, 0.0, 1.0));
        assert!(out.valid);
        assert!((out.accel_m_s2[0] - 2.0).abs() < 1e-6 && out.accel_m_s2[1] == 0.0);
        assert!((out.pitch_rad - 0.201_07).abs() < 1e-4, "{out:?}");
        // inside the boundary layer: e = (0, 0.2), e_dot = (0, 0.3): sigma = 0.5, sat 0.5
        // a_y = -1 * 0.3 - 2 * 0.5 = -1.3
        let out = p.update([0.0, 0.2], [0.0, 0.3], [0.0, 0.0], &ctx(11.772, 0.0, 1.0));
        assert!((out.accel_m_s2[1] + 1.3).abs() < 1e-6);
        assert!(out.roll_rad > 0.0);
    }

    #[test]
    fn test_non_finite_refused_level() {
        let mut p = law();
        for c in [ctx(f32::NAN, 0.0, 1.0), ctx(10.0, f32::INFINITY, 1.0)] {
            let out = p.update([1.0, 1.0], [0.0, 0.0], [0.0, 0.0], &c);
            assert!(!out.valid && out.roll_rad == 0.0 && out.pitch_rad == 0.0);
        }
        let out = p.update(
            [f32::NAN, 0.0],
            [0.0, 0.0],
            [0.0, 0.0],
            &ctx(10.0, 0.0, 1.0),
        );
        assert!(!out.valid);
        assert!(p.set_max_tilt(f32::NAN).is_err());
    }
}
