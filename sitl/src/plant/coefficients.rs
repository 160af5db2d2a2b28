//! The constants the derivative needs, computed once from [`VehicleParams`] so each RK4 stage does
//! only the state-dependent arithmetic.

use nalgebra::Vector3;

use super::params::VehicleParams;
use super::rotors::lag_decay;

/// Derived, ready-to-use model constants (SI units throughout).
#[derive(Debug, Clone, PartialEq)]
pub struct Coefficients {
    /// m [kg].
    pub mass_kg: f64,
    /// m g [N].
    pub weight_n: f64,
    /// rho_w g V [N], buoyancy fully submerged.
    pub buoyancy_full_n: f64,
    /// (m_u, m_v, m_w) [kg], full added mass.
    pub added_mass_kg: Vector3<f64>,
    /// (Jx, Jy, Jz) [kg m^2].
    pub inertia_kg_m2: Vector3<f64>,
    /// (m_p, m_q, m_r) [kg m^2], full added inertia.
    pub added_inertia_kg_m2: Vector3<f64>,
    /// r_b = (x_f, y_f, z_f) [m], body frame.
    pub buoyancy_centre_m: Vector3<f64>,
    /// 0.5 rho_w Cdw (Sx, Sy, Sz) [kg/m].
    pub water_drag_kg_m: Vector3<f64>,
    /// 0.5 rho_air Cda (Sx, Sy, Sz) [kg/m].
    pub air_drag_kg_m: Vector3<f64>,
    /// Whether there is air drag at all (Cda S > 0 on some axis; Cda = 0 by default).
    pub air_drag: bool,
    /// (kx, ky, kz) [N m s^2].
    pub rot_drag_n_m_s2: Vector3<f64>,
    /// k_wp [N m/rad], waterplane restoring stiffness at the surface.
    pub waterplane_stiffness_n_m_rad: f64,
    /// kT in air [N s^2].
    pub kt_air: f64,
    /// kQ in air [N m s^2].
    pub kq_air: f64,
    /// kT in water [N s^2].
    pub kt_water: f64,
    /// kQ in water [N m s^2].
    pub kq_water: f64,
    /// sqrt(2)/2 l [m], the moment arm of eq. (4).
    pub moment_arm_m: f64,
    /// Jr [kg m^2].
    pub jr_kg_m2: f64,
    /// Omega_max [rad/s].
    pub omega_max_rad_s: f64,
    /// epsilon [m].
    pub eps_m: f64,
    /// tau_m [s].
    pub motor_lag_s: f64,
    /// exp(-t / tau_m) at the RK4 stage times t = 0, h/2, h (`rotors::lag_decay`; all 0 for
    /// tau_m = 0): the motor lag's share of the speed error left at each stage.
    pub motor_decay: [f64; 3],
    /// Arm servo rate [rad/s].
    pub arm_rate_rad_s: f64,
    /// RK4 step [s].
    pub dt_s: f64,
    /// J + (m_p, m_q, m_r) [kg m^2]: J_k fully submerged.
    pub inertia_water_kg_m2: Vector3<f64>,
    /// 1 / m per axis (air, ks = 0) [1/kg].
    pub inv_mass_air: Vector3<f64>,
    /// 1 / (m + m_added) per axis (water, ks = 1) [1/kg].
    pub inv_mass_water: Vector3<f64>,
    /// 1 / J per axis (air) [1/(kg m^2)].
    pub inv_inertia_air: Vector3<f64>,
    /// 1 / (J + J_added) per axis (water) [1/(kg m^2)].
    pub inv_inertia_water: Vector3<f64>,
}

impl Coefficients {
    /// Compute from validated parameters.
    pub fn new(p: &VehicleParams) -> Coefficients {
        let b = &p.vehicle;
        let m = &p.medium;
        let a = &p.added_mass;
        let g = m.gravity_m_s2;
        let s = Vector3::new(b.area_x_m2, b.area_y_m2, b.area_z_m2);
        let inertia = Vector3::new(b.jx_kg_m2, b.jy_kg_m2, b.jz_kg_m2);
        let added_mass = Vector3::new(a.m_u_kg, a.m_v_kg, a.m_w_kg);
        let added_inertia = Vector3::new(a.m_p_kg_m2, a.m_q_kg_m2, a.m_r_kg_m2);
        let inertia_water = inertia + added_inertia;
        let air_drag_kg_m = 0.5 * m.rho_air_kg_m3 * m.cd_air * s;
        Coefficients {
            mass_kg: b.mass_kg,
            weight_n: b.mass_kg * g,
            buoyancy_full_n: m.rho_water_kg_m3 * g * b.volume_m3,
            added_mass_kg: added_mass,
            inertia_kg_m2: inertia,
            added_inertia_kg_m2: added_inertia,
            buoyancy_centre_m: Vector3::new(b.buoyancy_x_m, b.buoyancy_y_m, b.buoyancy_z_m),
            water_drag_kg_m: 0.5 * m.rho_water_kg_m3 * m.cd_water * s,
            air_drag_kg_m,
            air_drag: air_drag_kg_m != Vector3::zeros(),
            rot_drag_n_m_s2: Vector3::new(m.kx_n_m_s2, m.ky_n_m_s2, m.kz_n_m_s2),
            waterplane_stiffness_n_m_rad: m.waterplane_stiffness_n_m_rad,
            kt_air: p.kt_air(),
            kq_air: p.kq_air(),
            kt_water: p.kt_water(),
            kq_water: p.kq_water(),
            moment_arm_m: std::f64::consts::FRAC_1_SQRT_2 * b.arm_length_m,
            jr_kg_m2: p.rotor.jr_kg_m2,
            omega_max_rad_s: p.omega_max_rad_s(),
            eps_m: m.eps_m,
            motor_lag_s: p.rotor.motor_lag_s,
            motor_decay: [0.0, 0.5 * p.dt_s(), p.dt_s()].map(|t| lag_decay(t, p.rotor.motor_lag_s)),
            arm_rate_rad_s: p.arm_rate_rad_s(),
            dt_s: p.dt_s(),
            inertia_water_kg_m2: inertia_water,
            inv_mass_air: Vector3::repeat(1.0 / b.mass_kg),
            inv_mass_water: (Vector3::repeat(b.mass_kg) + added_mass).map(|x| 1.0 / x),
            inv_inertia_air: inertia.map(|x| 1.0 / x),
            inv_inertia_water: inertia_water.map(|x| 1.0 / x),
        }
    }
}
