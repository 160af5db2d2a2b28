//! The attitude's kinematics the step needs: the rotation matrix body -> ENU of the quaternion,
//! its sines and cosines without libm ([`AttitudeTrig`]) and the Euler angle rates of eq. (6).

use libm::{cosf, sinf, sqrtf};

/// Rotation matrix body -> ENU of the unit quaternion (w, x, y, z).
pub fn rotation_body_to_enu(q: [f32; 4]) -> [[f32; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Sines and cosines of the attitude, from the rotation matrix instead of libm: for ZYX Euler
/// angles R = Rz(psi) Ry(theta) Rx(phi), so R31 = -sin(theta), R32 = cos(theta) sin(phi),
/// R33 = cos(theta) cos(phi), (R11, R21) = cos(theta) (cos(psi), sin(psi)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeTrig {
    /// sin(phi), cos(phi).
    pub sin_roll: f32,
    /// cos(phi).
    pub cos_roll: f32,
    /// sin(theta).
    pub sin_pitch: f32,
    /// cos(theta) (>= 0: ZYX pitch is within +-90 degrees).
    pub cos_pitch: f32,
    /// sin(psi).
    pub sin_yaw: f32,
    /// cos(psi).
    pub cos_yaw: f32,
    /// cos(phi) cos(theta) = R33.
    pub tilt_cos: f32,
}

impl AttitudeTrig {
    /// From the rotation matrix body -> ENU; within 0.1 degree of pitch +-90 degrees (where roll
    /// and yaw are not defined by R alone) from the Euler angles `euler_rad` with libm.
    #[inline]
    pub fn new(rot: &[[f32; 3]; 3], euler_rad: [f32; 3]) -> Self {
        let ct = sqrtf(rot[2][1] * rot[2][1] + rot[2][2] * rot[2][2]);
        if ct < 2e-3 {
            return Self::from_euler(euler_rad);
        }
        let inv = 1.0 / ct;
        Self {
            sin_roll: rot[2][1] * inv,
            cos_roll: rot[2][2] * inv,
            sin_pitch: -rot[2][0],
            cos_pitch: ct,
            sin_yaw: rot[1][0] * inv,
            cos_yaw: rot[0][0] * inv,
            tilt_cos: rot[2][2],
        }
    }

    /// With libm, from the Euler angles.
    #[cold]
    pub fn from_euler(euler_rad: [f32; 3]) -> Self {
        let [phi, theta, psi] = euler_rad;
        Self {
            sin_roll: sinf(phi),
            cos_roll: cosf(phi),
            sin_pitch: sinf(theta),
            cos_pitch: cosf(theta),
            sin_yaw: sinf(psi),
            cos_yaw: cosf(psi),
            tilt_cos: cosf(phi) * cosf(theta),
        }
    }
}

/// Euler angle rates from body rates, eq. (6): eta_dot = W(eta) w_b.
pub fn euler_rates(euler_rad: [f32; 3], rates_body_rad_s: [f32; 3]) -> [f32; 3] {
    euler_rates_sc(&AttitudeTrig::from_euler(euler_rad), rates_body_rad_s)
}

/// [`euler_rates`] with the attitude's sines and cosines given.
pub fn euler_rates_sc(trig: &AttitudeTrig, rates_body_rad_s: [f32; 3]) -> [f32; 3] {
    let [p, q, r] = rates_body_rad_s;
    let (sp, cp) = (trig.sin_roll, trig.cos_roll);
    // Keep W finite near theta = +-90 degrees (the attitude loop never asks for that).
    let c = trig.cos_pitch;
    let ct = c.abs().max(0.05) * if c < 0.0 { -1.0 } else { 1.0 };
    let tt = trig.sin_pitch / ct;
    [
        p + (q * sp + r * cp) * tt,
        q * cp - r * sp,
        (q * sp + r * cp) / ct,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_euler_rates_level_equal_body_rates() {
        let r = euler_rates([0.0; 3], [0.1, -0.2, 0.3]);
        assert!(
            (r[0] - 0.1).abs() < 1e-7 && (r[1] + 0.2).abs() < 1e-7 && (r[2] - 0.3).abs() < 1e-7
        );
    }

    #[test]
    fn test_trig_from_the_rotation_matches_libm() {
        // GIVEN an attitude away from pitch +-90 deg WHEN the trigonometry comes from R THEN it
        // matches libm's of the Euler angles, and near +-90 deg it falls back to them.
        let e = [0.3f32, -0.2, 1.1];
        let q = crate::frames::quaternion_from_euler(e);
        let t = AttitudeTrig::new(&rotation_body_to_enu(q), e);
        let want = AttitudeTrig::from_euler(e);
        for (a, b) in [
            (t.sin_roll, want.sin_roll),
            (t.cos_roll, want.cos_roll),
            (t.sin_pitch, want.sin_pitch),
            (t.cos_pitch, want.cos_pitch),
            (t.sin_yaw, want.sin_yaw),
            (t.cos_yaw, want.cos_yaw),
            (t.tilt_cos, want.tilt_cos),
        ] {
            assert!((a - b).abs() < 1e-5, "{t:?} vs {want:?}");
        }
        let up = [0.0f32, core::f32::consts::FRAC_PI_2, 0.4];
        let q = crate::frames::quaternion_from_euler(up);
        assert_eq!(
            AttitudeTrig::new(&rotation_body_to_enu(q), up),
            AttitudeTrig::from_euler(up)
        );
    }
}
