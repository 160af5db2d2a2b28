//! Body-frame forces (spec "Forces"; paper eqs. 13-15 with the spec's deviations).

use nalgebra::{Matrix3, Vector3};

use super::coefficients::Coefficients;
use super::medium::acting;

/// Each force on the vehicle, body frame [N].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// F_g = R_eb (0, 0, -m g); weighs m, not m_k (spec deviation from eq. 13).
    pub gravity: Vector3<f64>,
    /// F_b = ks R_eb (0, 0, rho_w g V) (eq. 13, ks-scaled: spec deviation from eq. 21).
    pub buoyancy: Vector3<f64>,
    /// F_d = -ks 0.5 rho_w Cdw S |v_rel| v_rel, per axis (eqs. 14, 21 with drag opposing motion).
    pub water_drag: Vector3<f64>,
    /// F_da = -(1 - ks) 0.5 rho_air Cda S |v_rel| v_rel (spec; Cda = 0 by default).
    pub air_drag: Vector3<f64>,
    /// F_m = cos(alpha) (0, 0, U1) (eqs. 3, 15).
    pub thrust: Vector3<f64>,
    /// The moving water's inertia at the CG (`shared/spec/waves.md`): Froude-Krylov and added
    /// mass, ks R_eb (rho_w V a_w) + ks M_a R_eb a_w (vehicle model; elements: the added mass
    /// only, the pods carry their own Froude-Krylov in `buoyancy`). Zero on still water.
    pub waves: Vector3<f64>,
    /// d_F, eq. (7).
    pub disturbance: Vector3<f64>,
}

impl Forces {
    /// The resultant.
    #[inline]
    pub fn total(&self) -> Vector3<f64> {
        self.gravity
            + self.buoyancy
            + self.water_drag
            + self.air_drag
            + self.thrust
            + self.waves
            + self.disturbance
    }
}

/// Quadratic drag per axis: -k_i |v_i| v_i.
#[inline]
pub fn quadratic_drag(k: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    -k.component_mul(&v.abs().component_mul(v))
}

/// The body's velocity relative to a medium moving at `medium_enu_m_s`, body frame:
/// v_b - R_eb v_medium; v_b itself in a still medium (no rotation of a zero vector; equal but
/// for the sign of zero components).
#[inline]
pub fn relative_velocity(
    r_eb: &Matrix3<f64>,
    velocity_body_m_s: &Vector3<f64>,
    medium_enu_m_s: &Vector3<f64>,
) -> Vector3<f64> {
    let m = medium_enu_m_s;
    if m.x == 0.0 && m.y == 0.0 && m.z == 0.0 {
        *velocity_body_m_s
    } else {
        velocity_body_m_s - r_eb * medium_enu_m_s
    }
}

/// All forces. `up_body` is the inertial z axis in the body frame, R_eb (0, 0, 1); the relative
/// velocities ([`relative_velocity`]) are asked for only where their drag acts (water: ks > 0;
/// air: ks < 1 with Cda > 0).
#[inline(always)] // once per derivative: a call would cost more than the body
pub fn body_forces(
    c: &Coefficients,
    ks: f64,
    up_body: &Vector3<f64>,
    rel_water_body_m_s: impl FnOnce() -> Vector3<f64>,
    rel_air_body_m_s: impl FnOnce() -> Vector3<f64>,
    thrust: Vector3<f64>,
    disturbance: Vector3<f64>,
) -> Forces {
    let (buoyancy, water_drag) = acting(ks, || {
        (
            (ks * c.buoyancy_full_n) * up_body,
            ks * quadratic_drag(&c.water_drag_kg_m, &rel_water_body_m_s()),
        )
    });
    let air_share = if c.air_drag { 1.0 - ks } else { 0.0 };
    Forces {
        gravity: -c.weight_n * up_body,
        buoyancy,
        water_drag,
        air_drag: acting(air_share, || {
            (1.0 - ks) * quadratic_drag(&c.air_drag_kg_m, &rel_air_body_m_s())
        }),
        thrust,
        waves: Vector3::zeros(),
        disturbance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::VehicleParams;

    #[test]
    fn drag_opposes_motion_per_axis() {
        let k = Vector3::new(1.0, 2.0, 3.0);
        let d = quadratic_drag(&k, &Vector3::new(2.0, -1.0, 0.0));
        assert_eq!(d, Vector3::new(-4.0, 2.0, 0.0));
    }

    #[test]
    fn water_drag_uses_sx_sy_sz() {
        let c = Coefficients::new(&VehicleParams::chen2019());
        let v = Vector3::new(1.0, 1.0, 1.0);
        let f = body_forces(
            &c,
            1.0,
            &Vector3::z(),
            || v,
            || v,
            Vector3::zeros(),
            Vector3::zeros(),
        );
        let q = 0.5 * 1000.0 * 0.9;
        assert!((f.water_drag.x + q * 1.05e-2).abs() < 1e-12);
        assert!((f.water_drag.y + q * 1.96e-2).abs() < 1e-12);
        assert!((f.water_drag.z + q * 4.2e-2).abs() < 1e-12);
        assert_eq!(f.air_drag, Vector3::zeros(), "Cda = 0 by default");
    }

    #[test]
    fn gravity_uses_m_and_buoyancy_scales_with_ks() {
        let c = Coefficients::new(&VehicleParams::chen2019());
        let z = Vector3::zeros();
        let f = body_forces(&c, 0.5, &Vector3::z(), || z, || z, z, z);
        assert!((f.gravity.z + 1.2 * 9.81).abs() < 1e-12);
        assert!((f.buoyancy.z - 0.5 * 1000.0 * 9.81 * 2e-3).abs() < 1e-12);
    }
}
