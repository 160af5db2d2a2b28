//! The equations of motion: the derivative of the rigid-body state (spec "Equations of motion";
//! paper eqs. 5, 6, 12, 19, 21 in body-frame form).

use nalgebra::{Matrix3, Quaternion, Vector3};

use super::coefficients::Coefficients;
use super::forces::{body_forces, relative_velocity, Forces};
use super::medium::{blend, ks};
use super::moments::{body_moments, Moments};
use super::rotors::{control_effort, gyro_moment, rotor_wrench};

/// The integrated rigid-body state. The attitude is a quaternion that may drift off unit length
/// inside an RK4 step; it is normalised where it is used and after each step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// xi [m], ENU.
    pub position_enu_m: Vector3<f64>,
    /// q, body -> ENU.
    pub attitude: Quaternion<f64>,
    /// v_b = (u, v, w) [m/s].
    pub velocity_body_m_s: Vector3<f64>,
    /// w_b = (p, q, r) [rad/s].
    pub rates_body_rad_s: Vector3<f64>,
}

impl RigidBody {
    /// self + s * d (one RK4 stage).
    #[inline(always)]
    pub fn add_scaled(&self, d: &RigidBody, s: f64) -> RigidBody {
        RigidBody {
            position_enu_m: self.position_enu_m + d.position_enu_m * s,
            attitude: self.attitude + d.attitude * s,
            velocity_body_m_s: self.velocity_body_m_s + d.velocity_body_m_s * s,
            rates_body_rad_s: self.rates_body_rad_s + d.rates_body_rad_s * s,
        }
    }
}

/// Rotor speeds and arm angle during one RK4 stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// Omega_i [rad/s], actual (after lag and saturation).
    pub omega_rad_s: [f64; 4],
    /// alpha [rad], 0 air configuration, pi water configuration.
    pub arm_angle_rad: f64,
    /// cos(alpha): the axial share of thrust and torque (computed once per angle).
    pub cos_arm: f64,
}

impl Actuation {
    /// Rotor speeds and arm angle, with cos(alpha) computed.
    #[inline]
    pub fn new(omega_rad_s: [f64; 4], arm_angle_rad: f64) -> Self {
        Actuation {
            omega_rad_s,
            arm_angle_rad,
            cos_arm: arm_angle_rad.cos(),
        }
    }
}

/// What the surroundings contribute during one step (held constant over its RK4 stages).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surroundings {
    /// Air velocity [m/s], ENU (wind + gust).
    pub air_enu_m_s: Vector3<f64>,
    /// Water velocity [m/s], ENU (current + fluctuation).
    pub water_enu_m_s: Vector3<f64>,
    /// d_F [N], body frame.
    pub force_body_n: Vector3<f64>,
    /// d_M [N m], body frame.
    pub moment_body_n_m: Vector3<f64>,
    /// Per-motor factor on thrust and reaction torque.
    pub motor_thrust_factor: [f64; 4],
}

impl Default for Surroundings {
    fn default() -> Self {
        Surroundings {
            air_enu_m_s: Vector3::zeros(),
            water_enu_m_s: Vector3::zeros(),
            force_body_n: Vector3::zeros(),
            moment_body_n_m: Vector3::zeros(),
            motor_thrust_factor: [1.0; 4],
        }
    }
}

/// Everything acting on the vehicle at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loads {
    /// ks at the CG altitude, eq. (20).
    pub ks: f64,
    /// U1..U4 of eq. (3) before the arm reversal.
    pub effort: [f64; 4],
    /// The forces, body frame.
    pub forces: Forces,
    /// The moments about the CG, body frame.
    pub moments: Moments,
}

/// Forces and moments at a state.
#[inline]
pub fn loads(c: &Coefficients, body: &RigidBody, act: &Actuation, sur: &Surroundings) -> Loads {
    loads_in(c, body, &attitude_matrix(body), act, sur)
}

/// R_be of the normalised stage quaternion q / |q|, without a square root: the rotation
/// matrix of any non-zero q is the unit formula with 2 replaced by s = 2 / |q|^2.
#[inline(always)]
pub fn attitude_matrix(body: &RigidBody) -> Matrix3<f64> {
    let q = &body.attitude;
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let s = 2.0 / (w * w + x * x + y * y + z * z);
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    Matrix3::new(
        1.0 - yy - zz,
        xy - wz,
        xz + wy,
        xy + wz,
        1.0 - xx - zz,
        yz - wx,
        xz - wy,
        yz + wx,
        1.0 - xx - yy,
    )
}

#[inline(always)]
pub(crate) fn loads_in(
    c: &Coefficients,
    body: &RigidBody,
    r_be: &Matrix3<f64>,
    act: &Actuation,
    sur: &Surroundings,
) -> Loads {
    let r_eb = r_be.transpose();
    let k = ks(body.position_enu_m.z, c.eps_m); // eq. (20)
    let kt = blend(c.kt_air, c.kt_water, k);
    let kq = blend(c.kq_air, c.kq_water, k);
    let o = &act.omega_rad_s;
    let f = &sur.motor_thrust_factor;
    let omega_sq = [
        f[0] * o[0] * o[0],
        f[1] * o[1] * o[1],
        f[2] * o[2] * o[2],
        f[3] * o[3] * o[3],
    ];
    let effort = control_effort(kt, kq, c.moment_arm_m, &omega_sq); // eqs. (3)-(4)
    let (thrust, rotor_moment) = rotor_wrench(&effort, act.cos_arm); // eq. (18)
                                                                     // R_eb (0, 0, 1) is the third row of R_be (R_eb = R_be^T).
    let up_body = Vector3::new(r_be[(2, 0)], r_be[(2, 1)], r_be[(2, 2)]);
    let v = &body.velocity_body_m_s;
    let forces = body_forces(
        c,
        k,
        &up_body,
        || relative_velocity(&r_eb, v, &sur.water_enu_m_s),
        || relative_velocity(&r_eb, v, &sur.air_enu_m_s),
        thrust,
        sur.force_body_n,
    );
    let gyro = gyro_moment(&body.rates_body_rad_s, c.jr_kg_m2, o, act.cos_arm);
    let moments = body_moments(
        c,
        k,
        &up_body,
        &forces.buoyancy,
        &body.rates_body_rad_s,
        rotor_moment,
        gyro,
        sur.moment_body_n_m,
    );
    Loads {
        ks: k,
        effort,
        forces,
        moments,
    }
}

/// d/dt of the rigid-body state:
/// dv_b = m_k^-1 F - w x v,  dw_b = J_k^-1 (M - w x J_k w),  dxi = R_be v_b,  dq = q (0, w) / 2,
/// with m_k = m + ks (m_u, m_v, m_w) and J_k = J + ks (m_p, m_q, m_r) (eq. 12, ks-scaled).
#[inline(always)]
pub fn derivative(
    c: &Coefficients,
    body: &RigidBody,
    act: &Actuation,
    sur: &Surroundings,
) -> RigidBody {
    let r_be = attitude_matrix(body);
    let l = loads_in(c, body, &r_be, act, sur);
    accelerate(c, body, &r_be, &l)
}

/// The derivative of the state under the loads `l` (ks = `l.ks` scales the added mass).
#[inline(always)]
pub fn accelerate(c: &Coefficients, body: &RigidBody, r_be: &Matrix3<f64>, l: &Loads) -> RigidBody {
    let v = &body.velocity_body_m_s;
    let w = &body.rates_body_rad_s;
    // m_k^-1 and J_k^-1 are constants outside the layer (ks = 0 or 1): no divisions there.
    let layer: (Vector3<f64>, Vector3<f64>, Vector3<f64>);
    let (j_k, inv_m_k, inv_j_k) = if l.ks == 0.0 {
        (&c.inertia_kg_m2, &c.inv_mass_air, &c.inv_inertia_air)
    } else if l.ks == 1.0 {
        (
            &c.inertia_water_kg_m2,
            &c.inv_mass_water,
            &c.inv_inertia_water,
        )
    } else {
        let m_k = Vector3::repeat(c.mass_kg) + l.ks * c.added_mass_kg;
        let j_k = c.inertia_kg_m2 + l.ks * c.added_inertia_kg_m2;
        layer = (j_k, m_k.map(|x| 1.0 / x), j_k.map(|x| 1.0 / x));
        (&layer.0, &layer.1, &layer.2)
    };
    let dv = l.forces.total().component_mul(inv_m_k) - w.cross(v);
    let dw = (l.moments.total() - w.cross(&j_k.component_mul(w))).component_mul(inv_j_k);
    let dxi = r_be * v;
    let dq = body.attitude * Quaternion::from_imag(*w) * 0.5;
    RigidBody {
        position_enu_m: dxi,
        attitude: dq,
        velocity_body_m_s: dv,
        rates_body_rad_s: dw,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn attitude_matrix_is_the_rotation_of_the_normalised_quaternion() {
        let u = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.5);
        for scale in [1.0, 1.001, 0.97] {
            let body = RigidBody {
                position_enu_m: Vector3::zeros(),
                attitude: u.into_inner() * scale,
                velocity_body_m_s: Vector3::zeros(),
                rates_body_rad_s: Vector3::zeros(),
            };
            let m = attitude_matrix(&body);
            assert!(
                (m - u.to_rotation_matrix().into_inner()).abs().max() < 1e-15,
                "{scale}"
            );
        }
    }
}
