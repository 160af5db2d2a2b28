//! Body-frame moments about the CG (spec "Moments"; paper eqs. 16-18 with the spec's deviations,
//! plus the waterplane restoring moment, our deviation from the spec: docs/model.md).

use nalgebra::Vector3;

use super::coefficients::Coefficients;
use super::medium::{acting, waterplane_weight};

/// Each moment on the vehicle, body frame, about the CG [N m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    /// M_b = r_b x F_b, r_b in the body frame (eq. 16, body-frame arm: spec deviation).
    pub buoyancy: Vector3<f64>,
    /// M_wp = k_wp 4 ks (1 - ks) (e_z x u_b): the waterplane's hydrostatic restoring moment while
    /// the surface crosses the body (not in the paper or spec: our deviation, docs/model.md).
    pub waterplane: Vector3<f64>,
    /// M_d = -ks (kx |p| p, ky |q| q, kz |r| r) (eqs. 18, 21 with drag opposing rotation).
    pub rot_drag: Vector3<f64>,
    /// M_m = cos(alpha) (U2, U3, U4) (eqs. 4, 18).
    pub rotor: Vector3<f64>,
    /// M_gyro = w_b x (0, 0, cos(alpha) Jr Omega_r) (eqs. 11, 17 with the spec's sign).
    pub gyro: Vector3<f64>,
    /// d_M, eq. (8).
    pub disturbance: Vector3<f64>,
}

impl Moments {
    /// The resultant.
    #[inline]
    pub fn total(&self) -> Vector3<f64> {
        self.buoyancy + self.waterplane + self.rot_drag + self.rotor + self.gyro + self.disturbance
    }
}

/// M_wp = k_wp w(ks) (e_z x u_b), u_b = R_eb (0, 0, 1): -k_wp w sin(phi) cos(theta) in roll,
/// -k_wp w sin(theta) in pitch, nothing in yaw. Like rho_w g I_wp sin(tilt) of a wall-sided floating
/// body, it turns the "up" axis of the body toward the inertial up.
#[inline]
pub fn waterplane_moment(c: &Coefficients, ks: f64, up_body: &Vector3<f64>) -> Vector3<f64> {
    let k = c.waterplane_stiffness_n_m_rad * waterplane_weight(ks);
    // e_z x u = (-u_y, u_x, 0).
    Vector3::new(-k * up_body.y, k * up_body.x, 0.0)
}

/// All moments; `up_body` is R_eb (0, 0, 1), `buoyancy_force` is F_b in the body frame (already
/// ks-scaled). The water's terms are not computed in air (ks = 0, [`acting`]).
#[allow(clippy::too_many_arguments)] // one input per named moment; a bundle would only rename them
#[inline(always)] // once per derivative: a call would cost more than the body
pub fn body_moments(
    c: &Coefficients,
    ks: f64,
    up_body: &Vector3<f64>,
    buoyancy_force: &Vector3<f64>,
    rates_body_rad_s: &Vector3<f64>,
    rotor: Vector3<f64>,
    gyro: Vector3<f64>,
    disturbance: Vector3<f64>,
) -> Moments {
    let w = rates_body_rad_s;
    let (buoyancy, rot_drag) = acting(ks, || {
        (
            c.buoyancy_centre_m.cross(buoyancy_force),
            -ks * c.rot_drag_n_m_s2.component_mul(&w.abs().component_mul(w)),
        )
    });
    Moments {
        buoyancy,
        waterplane: waterplane_moment(c, ks, up_body),
        rot_drag,
        rotor,
        gyro,
        disturbance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::VehicleParams;

    #[test]
    fn buoyancy_below_cg_destabilises() {
        // r_b = (0, 0, -0.02): a body rolled by +phi sees "up" tilted toward -y_b... the moment
        // r_b x F_b must push the roll further (same sign as phi).
        let c = Coefficients::new(&VehicleParams::chen2019());
        let phi: f64 = 0.1;
        // R_eb (0,0,1) for roll phi: (0, sin phi, cos phi).
        let up = Vector3::new(0.0, phi.sin(), phi.cos());
        let fb = c.buoyancy_full_n * up;
        let z = Vector3::zeros();
        let m = body_moments(&c, 1.0, &up, &fb, &z, z, z, z);
        assert!(m.buoyancy.x > 0.0, "{:?}", m.buoyancy);
        assert!((m.buoyancy.x - 0.02 * c.buoyancy_full_n * phi.sin()).abs() < 1e-12);
    }

    #[test]
    fn rotational_drag_opposes_rates_and_scales_with_ks() {
        let c = Coefficients::new(&VehicleParams::chen2019());
        let z = Vector3::zeros();
        let w = Vector3::new(1.0, -2.0, 0.5);
        let m = body_moments(&c, 0.5, &Vector3::z(), &z, &w, z, z, z);
        assert_eq!(
            m.rot_drag,
            Vector3::new(-0.5 * 0.8, 0.5 * 4.0, -0.5 * 0.8 * 0.25)
        );
        let m = body_moments(&c, 0.0, &Vector3::z(), &z, &w, z, z, z);
        assert_eq!(m.rot_drag.norm(), 0.0);
    }

    #[test]
    fn waterplane_restores_roll_and_pitch_only_at_the_surface() {
        let c = Coefficients::new(&VehicleParams::chen2019());
        let k = c.waterplane_stiffness_n_m_rad;
        let z = Vector3::zeros();
        let (phi, theta): (f64, f64) = (0.3, -0.2);
        // R_eb (0, 0, 1) for roll phi, pitch theta (eq. 1, third column).
        let up = Vector3::new(
            -theta.sin(),
            phi.sin() * theta.cos(),
            phi.cos() * theta.cos(),
        );
        let m = body_moments(&c, 0.5, &up, &z, &z, z, z, z);
        let want = Vector3::new(-k * phi.sin() * theta.cos(), -k * theta.sin(), 0.0);
        assert!((m.waterplane - want).norm() < 1e-15, "{:?}", m.waterplane);
        assert!(
            m.waterplane.x < 0.0 && m.waterplane.y > 0.0,
            "opposes the tilt"
        );
        assert_eq!(m.total(), m.waterplane);
        // At the floating depth (ks = 0.6) the weight is 0.96; level there is no moment.
        let m = body_moments(&c, 0.6, &up, &z, &z, z, z, z);
        assert!((m.waterplane - 0.96 * want).norm() < 1e-15);
        let m = body_moments(&c, 0.6, &Vector3::z(), &z, &z, z, z, z);
        assert_eq!(m.waterplane, z);
        // No waterplane in air (ks = 0) or fully submerged (ks = 1).
        for ks in [0.0, 1.0] {
            assert_eq!(
                body_moments(&c, ks, &up, &z, &z, z, z, z).waterplane.norm(),
                0.0
            );
        }
    }
}
