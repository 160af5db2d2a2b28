//! Body-frame moments about the CG (spec "Moments"; paper eqs. 16-18 with the spec's deviations).

use nalgebra::Vector3;

use super::coefficients::Coefficients;

/// Each moment on the vehicle, body frame, about the CG [N m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    /// M_b = r_b x F_b, r_b in the body frame (eq. 16, body-frame arm: spec deviation).
    pub buoyancy: Vector3<f64>,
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
        self.buoyancy + self.rot_drag + self.rotor + self.gyro + self.disturbance
    }
}

/// All moments; `buoyancy_force` is F_b in the body frame (already ks-scaled).
#[inline]
pub fn body_moments(
    c: &Coefficients,
    ks: f64,
    buoyancy_force: &Vector3<f64>,
    rates_body_rad_s: &Vector3<f64>,
    rotor: Vector3<f64>,
    gyro: Vector3<f64>,
    disturbance: Vector3<f64>,
) -> Moments {
    let w = rates_body_rad_s;
    Moments {
        buoyancy: c.buoyancy_centre_m.cross(buoyancy_force),
        rot_drag: -ks * c.rot_drag_n_m_s2.component_mul(&w.abs().component_mul(w)),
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
        let m = body_moments(&c, 1.0, &fb, &z, z, z, z);
        assert!(m.buoyancy.x > 0.0, "{:?}", m.buoyancy);
        assert!((m.buoyancy.x - 0.02 * c.buoyancy_full_n * phi.sin()).abs() < 1e-12);
    }

    #[test]
    fn rotational_drag_opposes_rates_and_scales_with_ks() {
        let c = Coefficients::new(&VehicleParams::chen2019());
        let z = Vector3::zeros();
        let w = Vector3::new(1.0, -2.0, 0.5);
        let m = body_moments(&c, 0.5, &z, &w, z, z, z);
        assert_eq!(
            m.rot_drag,
            Vector3::new(-0.5 * 0.8, 0.5 * 4.0, -0.5 * 0.8 * 0.25)
        );
        let m = body_moments(&c, 0.0, &z, &w, z, z, z);
        assert_eq!(m.rot_drag.norm(), 0.0);
    }
}
