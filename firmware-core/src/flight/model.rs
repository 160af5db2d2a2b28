//! The model terms the control laws get: ks of eq. (20) and the compound multi-model blended by
//! it (added mass and inertia, buoyancy, drag, rotor coefficients), the water drag in body axes,
//! the body moments the model knows, and the horizontal speed limit the drag allows.

use libm::sqrtf;

use super::VehicleModel;
use crate::feedback::Feedback;
use crate::geometry::SPIN;
use crate::mixer::RotorCoefficients;

/// ks of eq. (20): 0 above the layer, 1 below it, linear inside.
pub fn medium_ks(altitude_m: f32, eps_m: f32) -> f32 {
    if !(altitude_m.is_finite() && eps_m > 0.0) {
        return 0.0;
    }
    (0.5 * (1.0 - altitude_m / eps_m)).clamp(0.0, 1.0) // eq. (20)
}

/// The compound multi-model at one ks of eq. (20): the air model plus ks times the water terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct MediumTerms {
    /// m + ks m_added per axis (u, v, w) [kg].
    pub mass_kg: [f32; 3],
    /// J + ks J_added per axis [kg m^2].
    pub inertia_kg_m2: [f32; 3],
    /// Buoyancy ks rho_w g V [N].
    pub buoyancy_n: f32,
    /// ks 0.5 rho_w Cd [kg/m^3]: the drag per body axis is this times S |v_b| v_b.
    pub drag_coeff: f32,
    /// kT, kQ blended between air and water.
    pub rotors: RotorCoefficients,
}

impl MediumTerms {
    /// The terms of `veh` at `ks`.
    #[inline]
    pub(super) fn at(veh: &VehicleModel, ks: f32) -> Self {
        let blend = |base: [f32; 3], water: [f32; 3]| {
            [
                base[0] + ks * water[0],
                base[1] + ks * water[1],
                base[2] + ks * water[2],
            ]
        };
        Self {
            mass_kg: blend([veh.mass_kg; 3], veh.added_mass_kg),
            inertia_kg_m2: blend(veh.inertia_kg_m2, veh.added_inertia_kg_m2),
            buoyancy_n: ks * veh.rho_water_kg_m3 * veh.gravity_m_s2 * veh.volume_m3,
            drag_coeff: ks * 0.5 * veh.rho_water_kg_m3 * veh.cd_water,
            rotors: RotorCoefficients::blend(&veh.air, &veh.water, ks),
        }
    }
}

impl VehicleModel {
    /// Vertical force the thrust gives in steady motion [N]: m g in air, the net buoyancy
    /// rho_w g V - m g fully submerged with the arms flipped (pushed down by the reversed thrust).
    pub(super) fn steady_vertical_force_n(&self, water_side: bool) -> f32 {
        let weight = self.mass_kg * self.gravity_m_s2;
        if water_side {
            (self.rho_water_kg_m3 * self.gravity_m_s2 * self.volume_m3 - weight).abs()
        } else {
            weight
        }
    }
}

/// Share of the tilt-limited horizontal force that the drag at the horizontal speed limit may take
/// in steady motion; the rest is kept for accelerating and braking and for the drag on the tilted
/// body's other axes.
pub const CRUISE_FORCE_SHARE: f32 = 0.8;

/// The horizontal speed limit never goes below this [m/s], so a target is always approached.
pub const MIN_SPEED_XY_M_S: f32 = 0.05;

/// The horizontal speed limit [m/s] in direction `dir` (ENU x, y; any length): `max_speed_m_s`,
/// or less where the water drag does not allow it in steady motion: quadratic drag
/// 0.5 rho Cd S |v| v per body axis (yaw `sin_yaw`, `cos_yaw`, level) against
/// [`CRUISE_FORCE_SHARE`] of `force_max_n`, the horizontal force the thrust gives at the tilt
/// limit (U1 tan(tilt), U1 the vertical thrust: with reversed thrust underwater the 7.85 N of net
/// buoyancy). `drag_coeff` = ks 0.5 rho Cd [kg/m^3]. Never below [`MIN_SPEED_XY_M_S`].
pub fn speed_limit_xy_m_s(
    dir: [f32; 2],
    sin_yaw: f32,
    cos_yaw: f32,
    force_max_n: f32,
    drag_coeff: f32,
    area_m2: [f32; 3],
    max_speed_m_s: f32,
) -> f32 {
    // body-frame components of dir (unnormalised): |drag| per unit v^2 along dir / |dir| is
    // c sqrt(Q) / n^4 with Q = (Sx b1^2)^2 + (Sy b2^2)^2, n = |dir|
    let b1 = cos_yaw * dir[0] + sin_yaw * dir[1];
    let b2 = -sin_yaw * dir[0] + cos_yaw * dir[1];
    let (f1, f2) = (area_m2[0] * b1 * b1, area_m2[1] * b2 * b2);
    let q = f1 * f1 + f2 * f2;
    let n2 = dir[0] * dir[0] + dir[1] * dir[1];
    let force = (CRUISE_FORCE_SHARE * force_max_n).max(0.0);
    // v_drag^2 = force n^2 / (c sqrt(Q)); the limit binds if v_drag < v_max, i.e.
    // (force n^2)^2 < (c v_max^2)^2 Q: decided without a root in the common case.
    let lhs = force * n2;
    let rhs = drag_coeff * max_speed_m_s * max_speed_m_s;
    if !(q > 0.0 && drag_coeff > 0.0 && lhs * lhs < rhs * rhs * q) {
        return max_speed_m_s;
    }
    sqrtf(lhs / (drag_coeff * sqrtf(q))).max(MIN_SPEED_XY_M_S)
}

/// Water drag in ENU [N] for ENU velocity `v`: the spec's body-frame drag
/// F_d = -ks 0.5 rho Cd S |v_b| v_b per axis (v_b = R^T v), turned back with R.
/// `drag_coeff` = ks 0.5 rho Cd.
pub fn drag_enu(rot: &[[f32; 3]; 3], v: [f32; 3], drag_coeff: f32, area_m2: [f32; 3]) -> [f32; 3] {
    if drag_coeff == 0.0 {
        return [0.0; 3];
    }
    let mut f_b = [0.0f32; 3];
    for j in 0..3 {
        let vb = rot[0][j] * v[0] + rot[1][j] * v[1] + rot[2][j] * v[2];
        f_b[j] = -drag_coeff * area_m2[j] * vb.abs() * vb;
    }
    let mut f = [0.0f32; 3];
    for i in 0..3 {
        f[i] = rot[i][0] * f_b[0] + rot[i][1] * f_b[1] + rot[i][2] * f_b[2];
    }
    f
}

/// The vertical (ENU z) part of [`drag_enu`] [N].
pub fn drag_enu_z(rot: &[[f32; 3]; 3], v: [f32; 3], drag_coeff: f32, area_m2: [f32; 3]) -> f32 {
    if drag_coeff == 0.0 {
        return 0.0;
    }
    let mut f = 0.0;
    for j in 0..3 {
        let vb = rot[0][j] * v[0] + rot[1][j] * v[1] + rot[2][j] * v[2];
        f += rot[2][j] * (-drag_coeff * area_m2[j] * vb.abs() * vb);
    }
    f
}

/// Body moments the model knows, other than the rotors' U2-U4: buoyancy M_b = r_b x F_b, the
/// rotors' gyroscopic moment w x (0, 0, cos(alpha) Jr Omega_r), and -w x (J w).
pub(super) fn known_moments(
    fb: &Feedback,
    rot: &[[f32; 3]; 3],
    cos_arm: f32,
    veh: &VehicleModel,
    buoyancy_n: f32,
    j_k: [f32; 3],
) -> [f32; 3] {
    // Inertial "up" in body axes: third row of R(q) (body -> ENU).
    let up_b = rot[2];
    let f_b = [
        buoyancy_n * up_b[0],
        buoyancy_n * up_b[1],
        buoyancy_n * up_b[2],
    ];
    let m_b = cross(veh.buoyancy_centre_m, f_b);
    let omega_r: f32 = (0..4).map(|i| SPIN[i] * fb.rotor_omega_rad_s[i]).sum();
    let h_r = [0.0, 0.0, cos_arm * veh.rotor_inertia_kg_m2 * omega_r];
    let wb = fb.rates_body_rad_s;
    let m_gyro = cross(wb, h_r);
    let jw = [j_k[0] * wb[0], j_k[1] * wb[1], j_k[2] * wb[2]];
    let coriolis = cross(wb, jw);
    [
        m_b[0] + m_gyro[0] - coriolis[0],
        m_b[1] + m_gyro[1] - coriolis[1],
        m_b[2] + m_gyro[2] - coriolis[2],
    ]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::super::rotation_body_to_enu;
    use super::*;

    #[test]
    fn test_rotation_and_body_frame_drag() {
        // level, yaw 90 deg (body x north): R maps body x to ENU y
        let h = core::f32::consts::FRAC_PI_4;
        let q = [libm::cosf(h), 0.0, 0.0, libm::sinf(h)];
        let r = rotation_body_to_enu(q);
        assert!(
            (r[1][0] - 1.0).abs() < 1e-6 && (r[0][1] + 1.0).abs() < 1e-6,
            "{r:?}"
        );
        // moving north at 0.5 m/s: drag on body x (Sx), 450 * 1.05e-2 * 0.25 = 1.18125 N south
        let d = drag_enu(&r, [0.0, 0.5, 0.0], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        assert!(
            d[0].abs() < 1e-6 && (d[1] + 1.181_25).abs() < 1e-5 && d[2].abs() < 1e-6,
            "{d:?}"
        );
        // yaw 0: the same motion is along body y (Sy): 450 * 1.96e-2 * 0.25 = 2.205 N
        let r0 = rotation_body_to_enu([1.0, 0.0, 0.0, 0.0]);
        let d = drag_enu(&r0, [0.0, 0.5, 0.0], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        assert!((d[1] + 2.205).abs() < 1e-5, "{d:?}");
        // pitched 0.3 rad, moving along x: part of the speed is along body z (Sz) and the drag
        // gets a vertical part; its x part: 450 (Sx c^2 + Sz s^2) * |..| terms, by hand
        let (c, s) = (libm::cosf(0.15), libm::sinf(0.15));
        let r = rotation_body_to_enu([c, 0.0, s, 0.0]);
        let d = drag_enu(&r, [1.0, 0.0, 0.0], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        let (ct, st) = (libm::cosf(0.3), libm::sinf(0.3));
        let (vbx, vbz) = (ct, st); // v_b = R^T (1, 0, 0) = (cos, 0, sin) for pitch +0.3
        let fbx = -450.0 * 1.05e-2 * vbx * vbx;
        let fbz = -450.0 * 4.2e-2 * vbz * vbz;
        assert!((d[0] - (ct * fbx + st * fbz)).abs() < 1e-4, "{d:?}");
        assert!((d[2] - (-st * fbx + ct * fbz)).abs() < 1e-4, "{d:?}");
        assert_eq!(drag_enu(&r, [1.0, 2.0, 3.0], 0.0, [1.0; 3]), [0.0; 3]);
        let z = drag_enu_z(&r, [0.3, -0.2, 0.1], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        let full = drag_enu(&r, [0.3, -0.2, 0.1], 450.0, [1.05e-2, 1.96e-2, 4.2e-2]);
        assert!((z - full[2]).abs() < 1e-7);
    }

    #[test]
    fn test_speed_limit_from_drag_and_reversed_thrust() {
        // water: 0.8 * tan(0.45) * 7.848 N = 3.0331 N against 450 * S v^2
        let f = libm::tanf(0.45) * 7.848;
        let area = [1.05e-2, 1.96e-2, 4.2e-2];
        let lim = |dir: [f32; 2], sy: f32, cy: f32, c: f32, vmax: f32| {
            speed_limit_xy_m_s(dir, sy, cy, f, c, area, vmax)
        };
        // along body y (yaw 0, moving north): sqrt(3.0331 / (450 * 1.96e-2)) = 0.5864 m/s
        let v = lim([0.0, 3.0], 0.0, 1.0, 450.0, 0.6);
        assert!((v - 0.586_4).abs() < 1e-3, "{v}");
        // along body x (yaw 90 deg, moving north): sqrt(3.0331 / (450 * 1.05e-2)) = 0.8012 m/s,
        // so the 0.6 m/s limit stands; with a 2 m/s limit the drag sets it
        assert_eq!(lim([0.0, 3.0], 1.0, 0.0, 450.0, 0.6), 0.6);
        let v = lim([0.0, 0.2], 1.0, 0.0, 450.0, 2.0);
        assert!((v - 0.801_2).abs() < 1e-3, "{v}");
        // 45 deg between the body axes, yaw 0: |drag| / v^2 = 450 sqrt(Sx^2 + Sy^2) / 4
        let want =
            libm::sqrtf(0.8 * f / (450.0 * libm::sqrtf(1.05e-4 * 1.05 + 1.96e-4 * 1.96) / 2.0));
        let v = lim([1.0, 1.0], 0.0, 1.0, 450.0, 5.0);
        assert!((v - want).abs() < 1e-3, "{v} vs {want}");
        // no drag (air) or no direction: the limit; no thrust: the floor
        assert_eq!(lim([1.0, 0.0], 0.0, 1.0, 0.0, 3.5), 3.5);
        assert_eq!(lim([0.0, 0.0], 0.0, 1.0, 450.0, 0.6), 0.6);
        assert_eq!(
            speed_limit_xy_m_s([1.0, 0.0], 0.0, 1.0, 0.0, 450.0, area, 0.6),
            MIN_SPEED_XY_M_S
        );
    }

    #[test]
    fn test_ks_of_eq_20() {
        assert_eq!(medium_ks(1.0, 0.25), 0.0);
        assert_eq!(medium_ks(-1.0, 0.25), 1.0);
        assert!((medium_ks(-0.05, 0.25) - 0.6).abs() < 1e-6);
        assert_eq!(medium_ks(0.0, 0.25), 0.5);
        assert_eq!(medium_ks(f32::NAN, 0.25), 0.0);
    }
}
