//! Parameter group: the vehicle model the controller uses (the compound multi-model's air and
//! water terms), read by `flight::FlightConfig::from_params`. See [`super`] for the table these
//! rows join.
//!
//! `params/chen2019.toml` (Table A1) is the one source of these facts: `build.rs` copies its
//! numbers into [`bundled`], the defaults below are those numbers (converted to f32), and the
//! derived ones (kT, kQ of eq. 2, the rotor speed limit) come from the functions here, which the
//! SITL's plant uses too. The SITL sets the rows from its plant's parameters at boot
//! (`sitl::bridge::apply_vehicle_params`), so model and plant agree also for another vehicle file.

/// The numbers of the bundled vehicle file `params/chen2019.toml`, as `SECTION_KEY` (written by
/// `build.rs`).
pub mod bundled {
    include!(concat!(env!("OUT_DIR"), "/chen2019.rs"));
}

use core::f64::consts::{PI, TAU};

/// Rotor thrust coefficient kT = cT rho pi r^4 [N s^2] (eq. 2).
pub const fn thrust_coefficient_n_s2(c_t: f64, rho_kg_m3: f64, radius_m: f64) -> f64 {
    let r2 = radius_m * radius_m;
    c_t * rho_kg_m3 * PI * (r2 * r2) // eq. (2)
}

/// Rotor torque coefficient kQ = cQ rho pi r^5 [N m s^2] (eq. 2).
pub const fn torque_coefficient_n_m_s2(c_q: f64, rho_kg_m3: f64, radius_m: f64) -> f64 {
    let r2 = radius_m * radius_m;
    c_q * rho_kg_m3 * PI * (radius_m * (r2 * r2)) // eq. (2)
}

/// A rotor speed in rpm as rad/s.
pub const fn rad_s_from_rpm(rpm: f64) -> f64 {
    rpm * TAU / 60.0
}

use bundled as a1;

/// kT in air of the bundled vehicle [N s^2].
pub const KT_AIR_N_S2: f64 = thrust_coefficient_n_s2(
    a1::ROTOR_CT_AIR,
    a1::MEDIUM_RHO_AIR_KG_M3,
    a1::ROTOR_RADIUS_M,
);
/// kQ in air of the bundled vehicle [N m s^2].
pub const KQ_AIR_N_M_S2: f64 = torque_coefficient_n_m_s2(
    a1::ROTOR_CQ_AIR,
    a1::MEDIUM_RHO_AIR_KG_M3,
    a1::ROTOR_RADIUS_M,
);
/// kT in water of the bundled vehicle [N s^2].
pub const KT_WATER_N_S2: f64 = thrust_coefficient_n_s2(
    a1::ROTOR_CT_WATER,
    a1::MEDIUM_RHO_WATER_KG_M3,
    a1::ROTOR_RADIUS_M,
);
/// kQ in water of the bundled vehicle [N m s^2].
pub const KQ_WATER_N_M_S2: f64 = torque_coefficient_n_m_s2(
    a1::ROTOR_CQ_WATER,
    a1::MEDIUM_RHO_WATER_KG_M3,
    a1::ROTOR_RADIUS_M,
);
/// Rotor speed limit of the bundled vehicle [rad/s].
pub const OMEGA_MAX_RAD_S: f64 = rad_s_from_rpm(a1::ROTOR_OMEGA_MAX_RPM);

/// This group's rows, handed on by `next_group!` (see [`super`]). Paths are relative to
/// `params`, where the rows are expanded.
macro_rules! vehicle_rows {
    ([$($rest:ident),*] $($rows:tt)*) => {
        next_group! { [$($rest),*] $($rows)* Vehicle {
            VEH_MASS: real(vehicle::bundled::VEHICLE_MASS_KG as f32, 0.01, 100.0, "kg",
                "Vehicle mass m (Table A1)"),
            VEH_VOLUME: real(vehicle::bundled::VEHICLE_VOLUME_M3 as f32, 0.0, 1.0, "m^3",
                "Displaced volume V (Table A1)"),
            VEH_G: real(vehicle::bundled::MEDIUM_GRAVITY_M_S2 as f32, 1.0, 20.0, "m/s^2",
                "Gravity g (Table A1)"),
            VEH_RHO_W: real(vehicle::bundled::MEDIUM_RHO_WATER_KG_M3 as f32, 500.0, 1500.0,
                "kg/m^3", "Water density rho_w (Table A1)"),
            VEH_KT_AIR: real(vehicle::KT_AIR_N_S2 as f32, 1.0e-9, 1.0, "N s^2",
                "Rotor thrust coefficient kT in air (eq. 2)"),
            VEH_KQ_AIR: real(vehicle::KQ_AIR_N_M_S2 as f32, 1.0e-12, 1.0, "N m s^2",
                "Rotor torque coefficient kQ in air (eq. 2)"),
            VEH_KT_WAT: real(vehicle::KT_WATER_N_S2 as f32, 1.0e-9, 1.0, "N s^2",
                "Rotor thrust coefficient kT in water (eq. 2)"),
            VEH_KQ_WAT: real(vehicle::KQ_WATER_N_M_S2 as f32, 1.0e-12, 1.0, "N m s^2",
                "Rotor torque coefficient kQ in water (eq. 2)"),
            VEH_ARM_L: real(vehicle::bundled::VEHICLE_ARM_LENGTH_M as f32, 0.01, 5.0, "m",
                "Arm length l (Table A1)"),
            VEH_JX: real(vehicle::bundled::VEHICLE_JX_KG_M2 as f32, 1.0e-5, 10.0, "kg m^2",
                "Inertia Jx (Table A1)"),
            VEH_JY: real(vehicle::bundled::VEHICLE_JY_KG_M2 as f32, 1.0e-5, 10.0, "kg m^2",
                "Inertia Jy (Table A1)"),
            VEH_JZ: real(vehicle::bundled::VEHICLE_JZ_KG_M2 as f32, 1.0e-5, 10.0, "kg m^2",
                "Inertia Jz (Table A1)"),
            VEH_JR: real(vehicle::bundled::ROTOR_JR_KG_M2 as f32, 0.0, 1.0, "kg m^2",
                "Rotor inertia Jr (Table A1)"),
            VEH_CB_X: real(vehicle::bundled::VEHICLE_BUOYANCY_X_M as f32, -1.0, 1.0, "m",
                "Buoyancy centre x_f, body frame (Table A1)"),
            VEH_CB_Y: real(vehicle::bundled::VEHICLE_BUOYANCY_Y_M as f32, -1.0, 1.0, "m",
                "Buoyancy centre y_f, body frame (Table A1)"),
            VEH_CB_Z: real(vehicle::bundled::VEHICLE_BUOYANCY_Z_M as f32, -1.0, 1.0, "m",
                "Buoyancy centre z_f, body frame (Table A1)"),
            VEH_ADDM_X: real(vehicle::bundled::ADDED_MASS_M_U_KG as f32, 0.0, 100.0, "kg",
                "Added mass m_u, full (spec)"),
            VEH_ADDM_Y: real(vehicle::bundled::ADDED_MASS_M_V_KG as f32, 0.0, 100.0, "kg",
                "Added mass m_v, full (spec)"),
            VEH_ADDM_Z: real(vehicle::bundled::ADDED_MASS_M_W_KG as f32, 0.0, 100.0, "kg",
                "Added mass m_w, full (spec)"),
            VEH_ADDJ_X: real(vehicle::bundled::ADDED_MASS_M_P_KG_M2 as f32, 0.0, 10.0, "kg m^2",
                "Added inertia m_p, full (spec)"),
            VEH_ADDJ_Y: real(vehicle::bundled::ADDED_MASS_M_Q_KG_M2 as f32, 0.0, 10.0, "kg m^2",
                "Added inertia m_q, full (spec)"),
            VEH_ADDJ_Z: real(vehicle::bundled::ADDED_MASS_M_R_KG_M2 as f32, 0.0, 10.0, "kg m^2",
                "Added inertia m_r, full (spec)"),
            VEH_CD_W: real(vehicle::bundled::MEDIUM_CD_WATER as f32, 0.0, 10.0, "",
                "Water drag coefficient Cdw (Table A1)"),
            VEH_AREA_X: real(vehicle::bundled::VEHICLE_AREA_X_M2 as f32, 0.0, 10.0, "m^2",
                "Projected area Sx (Table A1)"),
            VEH_AREA_Y: real(vehicle::bundled::VEHICLE_AREA_Y_M2 as f32, 0.0, 10.0, "m^2",
                "Projected area Sy (Table A1)"),
            VEH_AREA_Z: real(vehicle::bundled::VEHICLE_AREA_Z_M2 as f32, 0.0, 10.0, "m^2",
                "Projected area Sz (Table A1)"),
            MOT_OMEGA_MAX: real(vehicle::OMEGA_MAX_RAD_S as f32, 1.0, 10_000.0, "rad/s",
                "Rotor speed limit Omega_max (paper Sec. 5)"),
            MED_EPS: real(vehicle::bundled::MEDIUM_EPS_M as f32, 0.01, 2.0, "m",
                "Transition layer half-thickness eps (eq. 20)"),
        } }
    };
}
