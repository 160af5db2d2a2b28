//! Horizontal position control: "the desired attitude is calculated from the position errors".
//!
//! x and y get the sliding-mode structure of eqs. (23)-(27) at acceleration level. The surface
//! sigma = k1 e + k2 e_dot is written as a velocity error, sigma = k2 (v - v_c), with the velocity
//! command v_c = v_ff - (k1/k2) e; v_c is limited to a maximum horizontal speed (as a vector, so it
//! keeps its direction). Below the limit this is eq. (23) exactly; at the limit the surface asks
//! for the limited speed, however far away the target is or however fast it moves. The equivalent
//! control is dv_c/dt (eq. 24 form, A = 1 at acceleration level) and the switching term is
//! -lambda sat(sigma) (eq. 26 form), per axis:
//!
//!   a_d = dv_c/dt - lambda sat(sigma, delta).
//!
//! There is no integrator, so nothing winds up while the tilt limit holds the force back: the
//! command stays bounded by the speed limit. The desired thrust vector (m a_x - F_x, m a_y - F_y,
//! F_z), with F the known non-thrust force (water drag) and F_z from the altitude law, is rotated
//! by the yaw and turned into the roll and pitch that point the thrust axis along it (eq. 7's A_xi
//! rows), limited to a maximum tilt. With the arms flipped the thrust acts along -z_b, so the body
//! axis points against the force.
//!
//! Robust extension (issue 8, [`super::integral`]): the integral surface s = sigma + k_I int(sigma)
//! per axis adds -d to a_d, d the acceleration [m/s^2] the model misses (a current, a wind, a
//! wrong mass). It integrates only while neither the speed limit nor the tilt limit cuts (the
//! integral then has no say in what the vehicle does), besides what the caller forbids. The
//! known drag is then fed as k_hat D(v_c - c_hat), a current and a drag scale adapted from sigma
//! under the same rules ([`super::drag_adapt`]; water only: air has no drag model).

use libm::{atanf, cosf, sinf, sqrtf, tanf};

use super::drag_adapt::DragAdaptation;
use super::integral::{IntegralGains, SurfaceIntegral};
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

/// What the horizontal law tracks this step, inertial x, y.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tracking {
    /// Position error x - x_d, y - y_d [m].
    pub err_m: [f32; 2],
    /// Velocity error x_dot - x_d_dot, y_dot - y_d_dot [m/s] (x_d_dot the feed-forward).
    pub err_rate_m_s: [f32; 2],
    /// Feed-forward velocity x_d_dot, y_d_dot [m/s].
    pub ff_velocity_m_s: [f32; 2],
    /// Feed-forward acceleration x_d_ddot, y_d_ddot [m/s^2].
    pub ff_accel_m_s2: [f32; 2],
    /// Largest horizontal speed the velocity command may ask for [m/s] (> 0; infinite: no limit).
    pub max_speed_m_s: f32,
    /// Largest speed the position-error part of the command (-k1/k2 e) may ask for [m/s] (>= 0;
    /// infinite: no limit); the caller slows x/y with it so that they arrive together with z.
    pub max_err_speed_m_s: f32,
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
    /// sin of the vehicle's yaw [-].
    pub sin_yaw: f32,
    /// cos of the vehicle's yaw [-].
    pub cos_yaw: f32,
    /// +1 when thrust acts along +z_b (arms at 0), -1 when along -z_b (arms at pi).
    pub thrust_sign: f32,
}

/// What one update produced.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionOutput {
    /// Velocity command v_c after the speed limit, inertial x, y [m/s].
    pub velocity_cmd_m_s: [f32; 2],
    /// True when the speed limit cut the velocity command.
    pub speed_limited: bool,
    /// Desired horizontal acceleration, inertial x, y [m/s^2].
    pub accel_m_s2: [f32; 2],
    /// Desired roll [rad].
    pub roll_rad: f32,
    /// Desired pitch [rad].
    pub pitch_rad: f32,
    /// True when the tilt limit cut the horizontal force.
    pub tilt_limited: bool,
    /// d of each axis, part of `accel_m_s2` as -d [m/s^2].
    pub integral_m_s2: [f32; 2],
    /// False when the inputs were refused; the output is then level.
    pub valid: bool,
}

/// Limit the 2-vector `v` to length `max` (keeping its direction) and carry its time derivative
/// `dv` through: at the limit the vector is max u (u = v / |v|), whose derivative is
/// (max / |v|) (I - u u^T) dv: only the turning of the direction is left. Returns whether it cut.
fn limit_with_rate(v: &mut [f32; 2], dv: &mut [f32; 2], max: f32) -> bool {
    let n2 = v[0] * v[0] + v[1] * v[1];
    if n2 <= max * max {
        return false;
    }
    let n = sqrtf(n2);
    let k = max / n;
    let u = [v[0] / n, v[1] / n];
    let radial = dv[0] * u[0] + dv[1] * u[1];
    for i in 0..2 {
        dv[i] = k * (dv[i] - radial * u[i]);
        v[i] *= k;
    }
    true
}

/// The velocity command of the surface and its time derivative (for the equivalent control):
/// v_c = v_ff + lim(-slope e, `max_err_speed_m_s`), then the whole limited to `max_speed_m_s`,
/// each limit on the vector's length. Unlimited, dv_c/dt = a_ff - slope e_dot. Returns
/// (v_c, dv_c/dt, limited).
pub fn velocity_command(
    err_m: [f32; 2],
    err_rate_m_s: [f32; 2],
    ff_velocity_m_s: [f32; 2],
    ff_accel_m_s2: [f32; 2],
    slope_1_s: f32,
    max_err_speed_m_s: f32,
    max_speed_m_s: f32,
) -> ([f32; 2], [f32; 2], bool) {
    let mut w = [-slope_1_s * err_m[0], -slope_1_s * err_m[1]];
    let mut dw = [-slope_1_s * err_rate_m_s[0], -slope_1_s * err_rate_m_s[1]];
    let cut_err = limit_with_rate(&mut w, &mut dw, max_err_speed_m_s);
    let mut v = [ff_velocity_m_s[0] + w[0], ff_velocity_m_s[1] + w[1]];
    let mut dv = [ff_accel_m_s2[0] + dw[0], ff_accel_m_s2[1] + dw[1]];
    let cut = limit_with_rate(&mut v, &mut dv, max_speed_m_s);
    (v, dv, cut_err || cut)
}

/// The horizontal position law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionControl {
    surface: SlidingSurface,
    lambda_m_s2: f32,
    delta_m_s: f32,
    max_tilt_rad: f32,
    tan_max_tilt: f32,
    integral_gains: IntegralGains,
    integral: [SurfaceIntegral; 2],
    /// The adaptive drag model (robust, water): fed forward as k_hat D(v_c - c_hat).
    drag: DragAdaptation,
    integrate_dt_s: f32,
    adapt_dt_s: f32,
    last: PositionOutput,
}

impl Default for PositionControl {
    fn default() -> Self {
        Self {
            surface: SlidingSurface::default(),
            lambda_m_s2: 1.0,
            delta_m_s: 1.0,
            max_tilt_rad: 0.35,
            tan_max_tilt: tanf(0.35),
            integral_gains: IntegralGains::OFF,
            integral: [SurfaceIntegral::default(); 2],
            drag: DragAdaptation::default(),
            integrate_dt_s: 0.0,
            adapt_dt_s: 0.0,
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
        let ig = self.integral_gains;
        for i in self.integral.iter_mut() {
            i.configure(&ig, g.lambda_m_s2, g.delta_m_s)?;
        }
        Ok(())
    }

    /// Set the integrals' k_I [1/s] and bound [m/s^2] (both finite and >= 0, shared by x and y;
    /// [`IntegralGains::OFF`]: no integral); on error nothing changes.
    pub fn set_integral(&mut self, g: &IntegralGains) -> Result<(), GainError> {
        let mut next = self.integral;
        for i in next.iter_mut() {
            i.configure(g, self.lambda_m_s2, self.delta_m_s)?;
        }
        self.integral = next;
        self.integral_gains = *g;
        Ok(())
    }

    /// Set the adaptive drag model: the current estimate's gain [1/s] and bound [m/s], the drag
    /// scale's gain [s^2/m^2] and bound [-] ([`DragAdaptation::configure`]; both
    /// [`IntegralGains::OFF`]: the drag fed forward as modelled); on error nothing changes.
    pub fn set_drag_adaptation(
        &mut self,
        current: &IntegralGains,
        scale: &IntegralGains,
    ) -> Result<(), GainError> {
        self.drag.configure(current, scale)
    }

    /// Largest tilt of the thrust axis from the vertical [rad], in (0, 1.4].
    pub fn set_max_tilt(&mut self, max_tilt_rad: f32) -> Result<(), GainError> {
        check_positive(&[max_tilt_rad])?;
        self.max_tilt_rad = max_tilt_rad.min(1.4);
        self.tan_max_tilt = tanf(self.max_tilt_rad);
        Ok(())
    }

    /// Largest tilt [rad].
    pub fn max_tilt_rad(&self) -> f32 {
        self.max_tilt_rad
    }

    /// tan of the largest tilt: the horizontal force the thrust can give per newton of vertical
    /// force [-].
    pub fn tan_max_tilt(&self) -> f32 {
        self.tan_max_tilt
    }

    /// The sliding surface in use.
    pub fn surface(&self) -> &SlidingSurface {
        &self.surface
    }

    /// One step: the tracking errors and feed-forward `t`, the thrust and model context `ctx`
    /// (its `known_force_n` is the non-thrust force to counter).
    pub fn update(&mut self, t: &Tracking, ctx: &ThrustContext) -> PositionOutput {
        let f = ctx.known_force_n;
        self.update_with(t, ctx, |_| f)
    }

    /// [`Self::update`] with the known non-thrust force given as a function of the velocity
    /// command v_c [m/s] -> force [N] (x, y), instead of `ctx.known_force_n`. Water drag is fed
    /// forward this way at the commanded velocity: countering the drag computed from the measured
    /// velocity is positive velocity feedback wherever the model's drag exceeds the real one (an
    /// overestimated Cd makes the vehicle run away at the tilt limit), while drag at v_c only
    /// shifts the steady speed a little and the surface keeps the feedback negative.
    #[inline]
    pub fn update_with(
        &mut self,
        t: &Tracking,
        ctx: &ThrustContext,
        known_force_at: impl FnOnce([f32; 2]) -> [f32; 2],
    ) -> PositionOutput {
        let ok = all_finite(&[
            t.err_m[0],
            t.err_m[1],
            t.err_rate_m_s[0],
            t.err_rate_m_s[1],
            t.ff_velocity_m_s[0],
            t.ff_velocity_m_s[1],
            t.ff_accel_m_s2[0],
            t.ff_accel_m_s2[1],
            ctx.vertical_force_n,
            ctx.mass_kg[0],
            ctx.mass_kg[1],
            ctx.sin_yaw,
            ctx.cos_yaw,
            ctx.thrust_sign,
        ]) && ctx.mass_kg[0] > 0.0
            && ctx.mass_kg[1] > 0.0
            && t.max_speed_m_s > 0.0 // NaN fails too; +inf means no limit
            && t.max_err_speed_m_s >= 0.0;
        if !ok {
            self.last = PositionOutput::default();
            return self.last;
        }
        let k2 = self.surface.k2();
        let (v_cmd, dv_cmd, speed_limited) = velocity_command(
            t.err_m,
            t.err_rate_m_s,
            t.ff_velocity_m_s,
            t.ff_accel_m_s2,
            self.surface.slope(),
            t.max_err_speed_m_s,
            t.max_speed_m_s,
        );
        let adapt_on = self.drag.enabled();
        let (known, drag_model) = if adapt_on {
            // robust: k_hat D(v_c - c_hat) (control::drag_adapt)
            let d = known_force_at(self.drag.relative_velocity(v_cmd));
            let k = self.drag.scale();
            ([k * d[0], k * d[1]], d)
        } else {
            let d = known_force_at(v_cmd);
            (d, d)
        };
        if !all_finite(&known) {
            self.last = PositionOutput::default();
            return self.last;
        }
        let mut accel = [0.0f32; 2];
        let mut sigma = [0.0f32; 2];
        for i in 0..2 {
            // eq. (23) as a velocity error: k2 (v - v_c) = k1 e + k2 e_dot below the limit
            let v = t.ff_velocity_m_s[i] + t.err_rate_m_s[i];
            sigma[i] = k2 * (v - v_cmd[i]);
            // equivalent control (eq. 24 form) + switching (eq. 26 form, eq. 27 sat)
            accel[i] = dv_cmd[i] - self.lambda_m_s2 * sat(sigma[i], self.delta_m_s);
        }
        let integral_on = self.integral[0].enabled();
        let mut d = [0.0f32; 2];
        if integral_on {
            // minus the integral surface's term
            d = [self.integral[0].value(), self.integral[1].value()];
            accel = [accel[0] - d[0], accel[1] - d[1]];
        }
        let force = [
            ctx.mass_kg[0] * accel[0] - known[0],
            ctx.mass_kg[1] * accel[1] - known[1],
            ctx.vertical_force_n,
        ];
        let (roll_rad, pitch_rad, tilt_limited) = attitude_from_force_sc(
            force,
            ctx.sin_yaw,
            ctx.cos_yaw,
            ctx.thrust_sign,
            self.tan_max_tilt,
        );
        self.last = PositionOutput {
            velocity_cmd_m_s: v_cmd,
            speed_limited,
            accel_m_s2: accel,
            roll_rad,
            pitch_rad,
            tilt_limited,
            integral_m_s2: d,
            valid: true,
        };
        // a limit that cuts the output holds what it learns from (the integral then has no say)
        let hold = tilt_limited || speed_limited;
        if integral_on {
            // the output used the integrals so far; this step's sigma goes into the next one's
            let dt = if hold { 0.0 } else { self.integrate_dt_s };
            for (int, sigma) in self.integral.iter_mut().zip(sigma) {
                int.integrate(sigma, self.delta_m_s, dt);
            }
        }
        if adapt_on {
            // the drag model learns under the same anti-windup
            let dt = if hold { 0.0 } else { self.adapt_dt_s };
            self.drag
                .adapt(sigma, drag_model, ctx.mass_kg, self.delta_m_s, dt);
        }
        self.last
    }

    /// How long each following update integrates its sigma [s]: the step's time, or 0 to hold
    /// the integrals (a mode that forbids it). An update whose tilt limit cuts holds them too.
    /// Starts at 0.
    #[inline]
    pub fn set_integration(&mut self, dt_s: f32) {
        self.integrate_dt_s = dt_s;
    }

    /// How long each following update adapts the drag model [s] (as
    /// [`Self::set_integration`]; the catch-up after a crossing holds the integrals but not this).
    #[inline]
    pub fn set_adaptation(&mut self, dt_s: f32) {
        self.adapt_dt_s = dt_s;
    }

    /// The integrals' accelerations d (x, y) [m/s^2].
    pub fn integral_m_s2(&self) -> [f32; 2] {
        [self.integral[0].value(), self.integral[1].value()]
    }

    /// The adaptive drag model.
    pub fn drag_adaptation(&self) -> &DragAdaptation {
        &self.drag
    }

    /// Forget the last output, the integrals and the drag model's adaptation.
    pub fn reset(&mut self) {
        self.last = PositionOutput::default();
        for i in self.integral.iter_mut() {
            i.reset();
        }
        self.drag.reset();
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
    attitude_from_force_sc(
        force_n,
        sinf(yaw_rad),
        cosf(yaw_rad),
        thrust_sign,
        tanf(max_tilt_rad),
    )
}

/// [`attitude_from_force`] with sin and cos of the yaw and tan of the tilt limit given.
pub fn attitude_from_force_sc(
    force_n: [f32; 3],
    sin_yaw: f32,
    cos_yaw: f32,
    thrust_sign: f32,
    tan_max_tilt: f32,
) -> (f32, f32, bool) {
    let s = if thrust_sign < 0.0 { -1.0 } else { 1.0 };
    let v = [s * force_n[0], s * force_n[1], s * force_n[2]];
    if !all_finite(&v) || v[2] <= 0.0 {
        return (0.0, 0.0, v[0] != 0.0 || v[1] != 0.0);
    }
    let (sy, cy) = (sin_yaw, cos_yaw);
    let mut v1 = cy * v[0] + sy * v[1];
    let mut v2 = -sy * v[0] + cy * v[1];
    let v3 = v[2];
    let h2 = v1 * v1 + v2 * v2;
    let h_max = tan_max_tilt * v3;
    let limited = h2 > h_max * h_max;
    if limited {
        let k = h_max / sqrtf(h2);
        v1 *= k;
        v2 *= k;
    }
    // v3 > 0 and the root > 0 here, so atan2(a, b) = atan(a / b)
    let pitch = atanf(v1 / v3);
    let roll = atanf(-v2 / sqrtf(v1 * v1 + v3 * v3));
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
            sin_yaw: libm::sinf(yaw),
            cos_yaw: libm::cosf(yaw),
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

    fn track(e: [f32; 2], e_dot: [f32; 2]) -> Tracking {
        Tracking {
            err_m: e,
            err_rate_m_s: e_dot,
            max_speed_m_s: f32::INFINITY,
            max_err_speed_m_s: f32::INFINITY,
            ..Tracking::default()
        }
    }

    #[test]
    fn test_update_hand_computed() {
        // e = (-1, 0) m, e_dot = (0, 0): sigma_x = -1 -> sat = -1 -> a_x = 0 - 0 + 2 = 2 m/s^2
        // F = (2.4, 0, 11.772) -> pitch = atan(2.4 / 11.772) = 0.20107 rad
        let mut p = law();
        let out = p.update(&track([-1.0, 0.0], [0.0, 0.0]), &ctx(11.772, 0.0, 1.0));
        assert!(out.valid && !out.speed_limited);
        assert!((out.accel_m_s2[0] - 2.0).abs() < 1e-6 && out.accel_m_s2[1] == 0.0);
        assert!((out.pitch_rad - 0.201_07).abs() < 1e-4, "{out:?}");
        assert_eq!(out.velocity_cmd_m_s, [1.0, 0.0]);
        // inside the boundary layer: e = (0, 0.2), e_dot = (0, 0.3): sigma = 0.5, sat 0.5
        // a_y = -1 * 0.3 - 2 * 0.5 = -1.3
        let out = p.update(&track([0.0, 0.2], [0.0, 0.3]), &ctx(11.772, 0.0, 1.0));
        assert!((out.accel_m_s2[1] + 1.3).abs() < 1e-6);
        assert!(out.roll_rad > 0.0);
    }

    #[test]
    fn test_below_the_speed_limit_the_surface_is_eq_23() {
        // GIVEN a moving target (feed-forward) and a limit that does not bite
        // THEN sigma and a_d are those of k1 e + k2 e_dot: the limit changes nothing
        let mut p = law();
        let mut t = track([0.3, -0.2], [0.1, 0.05]);
        t.ff_velocity_m_s = [0.4, 0.1];
        t.ff_accel_m_s2 = [0.05, 0.0];
        let free = p.update(&t, &ctx(11.772, 0.3, 1.0));
        t.max_speed_m_s = 0.8; // |v_c| = |(0.4 - 0.3, 0.1 + 0.2)| = 0.316
        t.max_err_speed_m_s = 0.5; // |slope e| = 0.36
        let limited = p.update(&t, &ctx(11.772, 0.3, 1.0));
        assert_eq!(free, limited);
        // a_x = 0.05 - 1 * 0.1 - 2 * sat(0.3 + 0.1) = -0.05 - 0.8 = -0.85
        assert!((free.accel_m_s2[0] + 0.85).abs() < 1e-6, "{free:?}");
    }

    const INF: f32 = f32::INFINITY;

    #[test]
    fn test_velocity_command_is_limited_as_a_vector() {
        // GIVEN e = (-30, -40) m, slope 1, no feed-forward, limit 0.5 m/s
        // THEN v_c = 0.5 (0.6, 0.8), pointing at the target
        let (v, dv, lim) =
            velocity_command([-30.0, -40.0], [0.0; 2], [0.0; 2], [0.0; 2], 1.0, INF, 0.5);
        assert!(lim);
        assert!(
            (v[0] - 0.3).abs() < 1e-6 && (v[1] - 0.4).abs() < 1e-6,
            "{v:?}"
        );
        assert_eq!(dv, [0.0, 0.0]);
        // moving along the command direction: the radial part of dv_c/dt is removed
        let (_, dv, _) = velocity_command(
            [-30.0, -40.0],
            [0.3, 0.4],
            [0.0; 2],
            [0.0; 2],
            1.0,
            0.5,
            INF,
        );
        assert!(dv[0].abs() < 1e-6 && dv[1].abs() < 1e-6, "{dv:?}");
        // moving across it: the direction turns. Unlimited dv = -(0.4, -0.3); its part across
        // u = (0.6, 0.8) is all of it (it is perpendicular), scaled by 0.5 / 50 = 0.01
        let (_, dv, _) = velocity_command(
            [-30.0, -40.0],
            [0.4, -0.3],
            [0.0; 2],
            [0.0; 2],
            1.0,
            0.5,
            0.5,
        );
        assert!(
            (dv[0] + 0.004).abs() < 1e-6 && (dv[1] - 0.003).abs() < 1e-6,
            "{dv:?}"
        );
        // the error part's limit leaves the feed-forward alone; the total limit then cuts both
        let (v, _, lim) =
            velocity_command([-3.0, 0.0], [0.0; 2], [0.0, 0.5], [0.0; 2], 1.0, 0.1, INF);
        assert!(
            lim && (v[0] - 0.1).abs() < 1e-6 && (v[1] - 0.5).abs() < 1e-6,
            "{v:?}"
        );
        // a feed-forward above the limit is limited too
        let (v, _, lim) = velocity_command([0.0; 2], [0.0; 2], [2.0, 0.0], [0.0; 2], 1.0, 0.0, 0.6);
        assert!(lim && (v[0] - 0.6).abs() < 1e-6 && v[1] == 0.0);
        // no limit: infinity
        let (v, _, lim) =
            velocity_command([-1e6, 0.0], [0.0; 2], [0.0; 2], [0.0; 2], 1.0, INF, INF);
        assert!(!lim && v[0] == 1e6);
    }

    #[test]
    fn test_far_target_asks_only_for_the_limited_speed() {
        // GIVEN a target 20 m ahead (x), limit 0.6 m/s, water (thrust along -z_b, F_z = -7.848)
        let mut p = law();
        let mut t = track([-20.0, 0.0], [0.0, 0.0]);
        t.max_speed_m_s = 0.6;
        t.max_err_speed_m_s = 0.6;
        let c = ctx(-7.848, 0.0, -1.0);
        // at rest: sigma = k2 (0 - 0.6) = -0.6 -> sat -1 (delta 1 -> -0.6): a = 2 * 0.6 = 1.2
        let out = p.update(&t, &c);
        assert!(
            out.speed_limited && (out.accel_m_s2[0] - 1.2).abs() < 1e-5,
            "{out:?}"
        );
        // WHEN moving at the limit THEN no more acceleration is asked: the surface is reached
        t.err_rate_m_s = [0.6, 0.0];
        let out = p.update(&t, &c);
        assert!(out.accel_m_s2[0].abs() < 1e-5, "{out:?}");
        assert!(out.pitch_rad.abs() < 1e-5);
        // and faster than the limit (e.g. from the moving target's feed-forward) it brakes
        t.err_rate_m_s = [0.9, 0.0];
        let out = p.update(&t, &c);
        assert!(out.accel_m_s2[0] < -0.5, "{out:?}");
    }

    #[test]
    fn test_closed_loop_far_target_with_quadratic_drag_does_not_overshoot() {
        // GIVEN a point mass under water (2.2 kg with added mass, drag 0.5 rho Cd Sy |v| v) 20 m
        // from the target, the law knowing the drag exactly, force from a tilt-limited thrust
        // WHEN flown 60 s THEN it never passes the target and ends within 1 cm, at <= 0.6 m/s.
        let mut p = law();
        p.set_gains(&PositionGains {
            k1: 1.0,
            k2: 1.0,
            lambda_m_s2: 1.0,
            delta_m_s: 0.5,
        })
        .unwrap();
        p.set_max_tilt(0.45).unwrap();
        let (m, kd, dt) = (2.2f32, 0.5 * 1000.0 * 0.9 * 1.96e-2, 1e-3f32);
        let (mut x, mut v, mut vmax, mut xmax) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
        for _ in 0..60_000 {
            let drag = -kd * v.abs() * v;
            let mut t = track([x - 20.0, 0.0], [v, 0.0]);
            t.max_speed_m_s = 0.6;
            t.max_err_speed_m_s = 0.6;
            let c = ThrustContext {
                vertical_force_n: -7.848,
                mass_kg: [m, m],
                known_force_n: [drag, 0.0],
                sin_yaw: 0.0,
                cos_yaw: 1.0,
                thrust_sign: -1.0,
            };
            let out = p.update(&t, &c);
            // thrust along -z_b: horizontal force = -F_z tan(pitch), sign: pitch < 0 pushes +x
            let fx = 7.848 * libm::tanf(-out.pitch_rad);
            v += (fx + drag) / m * dt;
            x += v * dt;
            vmax = vmax.max(v);
            xmax = xmax.max(x);
        }
        assert!(xmax <= 20.0 + 1e-3, "overshoot {:.4} m", xmax - 20.0);
        assert!(
            (x - 20.0).abs() < 0.01 && vmax <= 0.6 + 0.01,
            "x {x} vmax {vmax}"
        );
    }

    #[test]
    fn test_drag_fed_forward_at_the_command_tolerates_a_wrong_model() {
        // GIVEN the same point mass, the law's drag model 2x or 0x the real one, fed forward at
        // the velocity command (update_with) WHEN flown 80 s to a target 20 m away
        // THEN no runaway: never past the target by more than 5 cm, ends within 2 cm of it.
        for model in [2.0f32, 0.0] {
            let mut p = law();
            p.set_gains(&PositionGains {
                k1: 1.0,
                k2: 1.0,
                lambda_m_s2: 1.0,
                delta_m_s: 0.5,
            })
            .unwrap();
            p.set_max_tilt(0.45).unwrap();
            let (m, kd, dt) = (2.2f32, 0.5 * 1000.0 * 0.9 * 1.96e-2, 1e-3f32);
            let (mut x, mut v, mut xmax) = (0.0f32, 0.0f32, 0.0f32);
            for _ in 0..80_000 {
                let mut t = track([x - 20.0, 0.0], [v, 0.0]);
                t.max_speed_m_s = 0.6;
                t.max_err_speed_m_s = 0.6;
                let c = ctx(-7.848, 0.0, -1.0);
                let out = p.update_with(&t, &c, |vc| [-model * kd * vc[0].abs() * vc[0], 0.0]);
                let fx = 7.848 * libm::tanf(-out.pitch_rad);
                v += (fx - kd * v.abs() * v) / m * dt;
                x += v * dt;
                xmax = xmax.max(x);
            }
            assert!(
                xmax <= 20.05,
                "model x{model}: overshoot {:.3} m",
                xmax - 20.0
            );
            assert!((x - 20.0).abs() < 0.02, "model x{model}: ends at {x}");
        }
    }

    #[test]
    fn test_non_finite_refused_level() {
        let mut p = law();
        for c in [ctx(f32::NAN, 0.0, 1.0), ctx(10.0, f32::INFINITY, 1.0)] {
            let out = p.update(&track([1.0, 1.0], [0.0, 0.0]), &c);
            assert!(!out.valid && out.roll_rad == 0.0 && out.pitch_rad == 0.0);
        }
        let out = p.update(&track([f32::NAN, 0.0], [0.0, 0.0]), &ctx(10.0, 0.0, 1.0));
        assert!(!out.valid);
        let t = track([1.0, 0.0], [0.0, 0.0]);
        let out = p.update_with(&t, &ctx(10.0, 0.0, 1.0), |_| [f32::NAN, 0.0]);
        assert!(!out.valid && out.pitch_rad == 0.0);
        let mut t = track([1.0, 0.0], [0.0, 0.0]);
        for bad in [f32::NAN, 0.0, -1.0] {
            t.max_speed_m_s = bad;
            assert!(!p.update(&t, &ctx(10.0, 0.0, 1.0)).valid);
        }
        t.max_speed_m_s = 1.0;
        for bad in [f32::NAN, -1.0] {
            t.max_err_speed_m_s = bad;
            assert!(!p.update(&t, &ctx(10.0, 0.0, 1.0)).valid);
        }
        assert!(p.set_max_tilt(f32::NAN).is_err());
    }

    /// Fly a 2.2 kg point mass in x under a constant push `push_n` (a current the law does not
    /// know), reversed thrust 7.848 N as under water, from 0.3 m short of the target, 30 s.
    /// Returns the final error [m] and the integral [m/s^2].
    fn fly_pushed(integral: Option<IntegralGains>, push_n: f32) -> (f32, f32) {
        let mut p = law();
        if let Some(g) = integral {
            p.set_integral(&g).unwrap();
            p.set_integration(1e-3);
        }
        let (m, dt) = (2.2f32, 1e-3f32);
        let (mut x, mut v) = (-0.3f32, 0.0f32);
        let c = ThrustContext {
            mass_kg: [m, m],
            ..ctx(-7.848, 0.0, -1.0)
        };
        for _ in 0..30_000 {
            let out = p.update(&track([x, 0.0], [v, 0.0]), &c);
            let fx = 7.848 * libm::tanf(-out.pitch_rad);
            v += (fx + push_n) / m * dt;
            x += v * dt;
        }
        (x, p.integral_m_s2()[0])
    }

    const INTEGRAL: IntegralGains = IntegralGains {
        ki_1_s: 0.5,
        max: 1.0,
    };

    #[test]
    fn test_integral_surface_holds_against_a_constant_push() {
        // GIVEN 0.8 N along x the law does not know (a 0.3 m/s current on Sy) on 2.2 kg
        // WHEN the paper's law holds THEN sigma = delta a / lambda = 1 * 0.364 / 2 = 0.18 m/s,
        // e = sigma / k1 = 0.18 m downstream
        let (x, d) = fly_pushed(None, 0.8);
        assert!((x - 0.182).abs() < 0.01, "paper law: x = {x}");
        assert_eq!(d, 0.0);
        // WHEN the integral surface holds THEN no error is left and d is the push per kg
        let (x, d) = fly_pushed(Some(INTEGRAL), 0.8);
        assert!(x.abs() < 1e-3, "integral: x = {x}");
        assert!((d - 0.8 / 2.2).abs() < 0.01, "d = {d}");
    }

    #[test]
    fn test_integral_holds_at_the_speed_and_tilt_limits() {
        let mut p = law();
        p.set_integral(&INTEGRAL).unwrap();
        p.set_integration(1e-3);
        // inside the boundary layer, below both limits: it integrates
        let c = ctx(11.772, 0.0, 1.0);
        p.update(&track([0.1, 0.0], [0.2, 0.0]), &c);
        let d = p.integral_m_s2();
        assert!(d[0] != 0.0, "{d:?}");
        // the speed limit cuts the command: held
        let mut t = track([0.1, 0.0], [0.2, 0.0]);
        t.max_speed_m_s = 0.05;
        let out = p.update(&t, &c);
        assert!(out.speed_limited);
        assert_eq!(p.integral_m_s2(), d);
        // the tilt limit cuts the force: held (a tiny vertical force makes any push too much)
        let out = p.update(&track([0.1, 0.0], [0.2, 0.0]), &ctx(0.01, 0.0, 1.0));
        assert!(out.tilt_limited && !out.speed_limited);
        assert_eq!(p.integral_m_s2(), d);
        // the caller's hold
        p.set_integration(0.0);
        p.update(&track([0.1, 0.0], [0.2, 0.0]), &c);
        assert_eq!(p.integral_m_s2(), d);
        // the output carries d: a_d is the paper law's minus d
        let with = p.update(&track([0.1, 0.0], [0.2, 0.0]), &c);
        let paper = law().update(&track([0.1, 0.0], [0.2, 0.0]), &c);
        assert!((with.accel_m_s2[0] - paper.accel_m_s2[0] + d[0]).abs() < 1e-6);
        assert_eq!(with.integral_m_s2, d);
        p.reset();
        assert_eq!(p.integral_m_s2(), [0.0; 2]);
    }
}
