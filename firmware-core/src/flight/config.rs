//! The controller's configuration: the vehicle model, one gain set per medium and the mode and
//! crossing settings, read from the parameters in one place ([`FlightConfig::from_params`]).

use crate::control::altitude::AltitudeGains;
use crate::control::attitude::AttitudeGains;
use crate::control::integral::IntegralGains;
use crate::control::position::PositionGains;
use crate::crossing::Crossing;
use crate::mixer::RotorCoefficients;
use crate::modes::ModeConfig;
use crate::params::{Param, ParamStore};

/// The vehicle model the controller uses (the `VEH_*` parameters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleModel {
    /// m [kg].
    pub mass_kg: f32,
    /// V [m^3].
    pub volume_m3: f32,
    /// g [m/s^2].
    pub gravity_m_s2: f32,
    /// rho_w [kg/m^3].
    pub rho_water_kg_m3: f32,
    /// Rotor coefficients in air.
    pub air: RotorCoefficients,
    /// Rotor coefficients in water.
    pub water: RotorCoefficients,
    /// Jx, Jy, Jz [kg m^2].
    pub inertia_kg_m2: [f32; 3],
    /// Jr [kg m^2].
    pub rotor_inertia_kg_m2: f32,
    /// Buoyancy centre in the body frame [m].
    pub buoyancy_centre_m: [f32; 3],
    /// Added mass m_u, m_v, m_w (full) [kg].
    pub added_mass_kg: [f32; 3],
    /// Added inertia m_p, m_q, m_r (full) [kg m^2].
    pub added_inertia_kg_m2: [f32; 3],
    /// Cdw [-].
    pub cd_water: f32,
    /// Sx, Sy, Sz [m^2].
    pub area_m2: [f32; 3],
}

/// One medium's gains and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainSet {
    /// Altitude law.
    pub altitude: AltitudeGains,
    /// Horizontal position law.
    pub position: PositionGains,
    /// Roll and pitch.
    pub roll_pitch: AttitudeGains,
    /// Yaw.
    pub yaw: AttitudeGains,
    /// Max tilt [rad].
    pub max_tilt_rad: f32,
    /// Max horizontal speed [m/s].
    pub max_speed_xy_m_s: f32,
    /// Max climb speed [m/s].
    pub max_speed_up_m_s: f32,
    /// Max descent speed [m/s].
    pub max_speed_down_m_s: f32,
    /// The robust laws (issue 8, `docs/control.md`); `None`: the paper's laws as printed.
    pub robust: Option<RobustGains>,
}

/// One medium's robust extension: the integral of each law's integral sliding surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobustGains {
    /// Altitude law [N].
    pub altitude: IntegralGains,
    /// Horizontal position law [m/s^2].
    pub position: IntegralGains,
    /// Roll and pitch [N m].
    pub roll_pitch: IntegralGains,
    /// Yaw [N m].
    pub yaw: IntegralGains,
    /// The x/y law's adaptive drag model (`control::drag_adapt`): the current estimate (gain
    /// [1/s], bound [m/s]) and the drag scale (gain [s^2/m^2], bound of |k - 1|);
    /// [`IntegralGains::OFF`] in air (no drag model there).
    pub current: IntegralGains,
    /// See `current`.
    pub drag_scale: IntegralGains,
    /// Largest change of the catch-up reference's velocity after a crossing [m/s^2] (0: no
    /// catch-up, the laws fly the target itself).
    pub catch_up_accel_m_s2: f32,
}

/// The parameters of one medium's [`GainSet`]: per law [k1, k2, lambda, delta], then the limits
/// [tilt, horizontal speed, climb speed, descent speed], then the robust switch and per law
/// [k_I, bound].
struct GainSetParams {
    altitude: [Param; 4],
    position: [Param; 4],
    roll_pitch: [Param; 4],
    yaw: [Param; 4],
    limits: [Param; 4],
    robust: Param,
    integral: [[Param; 2]; 4],
    /// The drag model's current estimate and scale [gain, bound], if the medium has one.
    drag_adapt: Option<[[Param; 2]; 2]>,
    catch_up_accel: Param,
}

/// The air gain set's parameters (arms at 0).
const AIR_GAINS: GainSetParams = {
    use Param as P;
    GainSetParams {
        altitude: [P::SMC_AZ_K1, P::SMC_AZ_K2, P::SMC_AZ_LAM, P::SMC_AZ_DLT],
        position: [P::SMC_AXY_K1, P::SMC_AXY_K2, P::SMC_AXY_LAM, P::SMC_AXY_DLT],
        roll_pitch: [P::SMC_ARP_K1, P::SMC_ARP_K2, P::SMC_ARP_LAM, P::SMC_ARP_DLT],
        yaw: [P::SMC_AYW_K1, P::SMC_AYW_K2, P::SMC_AYW_LAM, P::SMC_AYW_DLT],
        limits: [P::LIM_TILT_A, P::LIM_VXY_A, P::LIM_VUP_A, P::LIM_VDN_A],
        robust: P::SMC_A_ROBUST,
        integral: [
            [P::SMC_AZ_KI, P::SMC_AZ_IMAX],
            [P::SMC_AXY_KI, P::SMC_AXY_IMAX],
            [P::SMC_ARP_KI, P::SMC_ARP_IMAX],
            [P::SMC_AYW_KI, P::SMC_AYW_IMAX],
        ],
        drag_adapt: None,
        catch_up_accel: P::SMC_ACU_ACC,
    }
};

/// The water gain set's parameters (arms at pi).
const WATER_GAINS: GainSetParams = {
    use Param as P;
    GainSetParams {
        altitude: [P::SMC_WZ_K1, P::SMC_WZ_K2, P::SMC_WZ_LAM, P::SMC_WZ_DLT],
        position: [P::SMC_WXY_K1, P::SMC_WXY_K2, P::SMC_WXY_LAM, P::SMC_WXY_DLT],
        roll_pitch: [P::SMC_WRP_K1, P::SMC_WRP_K2, P::SMC_WRP_LAM, P::SMC_WRP_DLT],
        yaw: [P::SMC_WYW_K1, P::SMC_WYW_K2, P::SMC_WYW_LAM, P::SMC_WYW_DLT],
        limits: [P::LIM_TILT_W, P::LIM_VXY_W, P::LIM_VUP_W, P::LIM_VDN_W],
        robust: P::SMC_W_ROBUST,
        integral: [
            [P::SMC_WZ_KI, P::SMC_WZ_IMAX],
            [P::SMC_WXY_KI, P::SMC_WXY_IMAX],
            [P::SMC_WRP_KI, P::SMC_WRP_IMAX],
            [P::SMC_WYW_KI, P::SMC_WYW_IMAX],
        ],
        drag_adapt: Some([
            [P::SMC_WCUR_KI, P::SMC_WCUR_MAX],
            [P::SMC_WDRG_KI, P::SMC_WDRG_MAX],
        ]),
        catch_up_accel: P::SMC_WCU_ACC,
    }
};

impl GainSet {
    /// Read one medium's gain set.
    fn from_params(p: &ParamStore, ids: &GainSetParams) -> Self {
        let v = |id: Param| p.get(id);
        let [k1, k2, lam, dlt] = ids.altitude;
        let altitude = AltitudeGains {
            k1: v(k1),
            k2: v(k2),
            lambda_n: v(lam),
            delta_m_s: v(dlt),
        };
        let [k1, k2, lam, dlt] = ids.position;
        let position = PositionGains {
            k1: v(k1),
            k2: v(k2),
            lambda_m_s2: v(lam),
            delta_m_s: v(dlt),
        };
        let att = |[k1, k2, lam, dlt]: [Param; 4]| AttitudeGains {
            k1: v(k1),
            k2: v(k2),
            lambda_n_m: v(lam),
            delta_rad_s: v(dlt),
        };
        let [tilt, vxy, vup, vdn] = ids.limits;
        let int = |[ki, max]: [Param; 2]| IntegralGains {
            ki_1_s: v(ki),
            max: v(max),
        };
        let [iz, ixy, irp, iyw] = ids.integral;
        let robust = (v(ids.robust) != 0.0).then(|| RobustGains {
            altitude: int(iz),
            position: int(ixy),
            roll_pitch: int(irp),
            yaw: int(iyw),
            current: ids.drag_adapt.map_or(IntegralGains::OFF, |[c, _]| int(c)),
            drag_scale: ids.drag_adapt.map_or(IntegralGains::OFF, |[_, k]| int(k)),
            catch_up_accel_m_s2: v(ids.catch_up_accel),
        });
        Self {
            altitude,
            position,
            roll_pitch: att(ids.roll_pitch),
            yaw: att(ids.yaw),
            max_tilt_rad: v(tilt),
            max_speed_xy_m_s: v(vxy),
            max_speed_up_m_s: v(vup),
            max_speed_down_m_s: v(vdn),
            robust,
        }
    }
}

/// Everything the controller reads from the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightConfig {
    /// Vehicle model.
    pub vehicle: VehicleModel,
    /// Rotor speed limit [rad/s].
    pub omega_max_rad_s: f32,
    /// Arm length [m].
    pub arm_length_m: f32,
    /// Gains in air (arms at 0).
    pub air: GainSet,
    /// Gains in water (arms at pi).
    pub water: GainSet,
    /// Mode machine guards and timeouts (includes eps).
    pub modes: ModeConfig,
    /// Vertical speed in the critical phases [m/s].
    pub layer_speed_m_s: f32,
    /// How the surface is crossed (approach, radius, stop over the point).
    pub crossing: Crossing,
}

impl FlightConfig {
    /// Read every control and vehicle-model parameter.
    pub fn from_params(p: &ParamStore) -> Self {
        use Param as P;
        let v = |id: P| p.get(id);
        let vehicle = VehicleModel {
            mass_kg: v(P::VEH_MASS),
            volume_m3: v(P::VEH_VOLUME),
            gravity_m_s2: v(P::VEH_G),
            rho_water_kg_m3: v(P::VEH_RHO_W),
            air: RotorCoefficients {
                kt: v(P::VEH_KT_AIR),
                kq: v(P::VEH_KQ_AIR),
            },
            water: RotorCoefficients {
                kt: v(P::VEH_KT_WAT),
                kq: v(P::VEH_KQ_WAT),
            },
            inertia_kg_m2: [v(P::VEH_JX), v(P::VEH_JY), v(P::VEH_JZ)],
            rotor_inertia_kg_m2: v(P::VEH_JR),
            buoyancy_centre_m: [v(P::VEH_CB_X), v(P::VEH_CB_Y), v(P::VEH_CB_Z)],
            added_mass_kg: [v(P::VEH_ADDM_X), v(P::VEH_ADDM_Y), v(P::VEH_ADDM_Z)],
            added_inertia_kg_m2: [v(P::VEH_ADDJ_X), v(P::VEH_ADDJ_Y), v(P::VEH_ADDJ_Z)],
            cd_water: v(P::VEH_CD_W),
            area_m2: [v(P::VEH_AREA_X), v(P::VEH_AREA_Y), v(P::VEH_AREA_Z)],
        };
        let modes = ModeConfig {
            eps_m: v(P::MED_EPS),
            tilt_ok_rad: v(P::MOD_TILT_OK),
            rate_ok_rad_s: v(P::MOD_RATE_OK),
            rotor_slow_rad_s: v(P::MOD_W_SLOW),
            arm_tol_rad: v(P::MOD_ARM_TOL),
            decel_timeout_s: v(P::MOD_DEC_TMO),
            flip_timeout_s: v(P::MOD_FLIP_TMO),
            dive_timeout_s: v(P::MOD_DIVE_TMO),
            exit_timeout_s: v(P::MOD_EXIT_TMO),
            retry_s: v(P::MOD_RETRY_S),
        };
        Self {
            vehicle,
            omega_max_rad_s: v(P::MOT_OMEGA_MAX),
            arm_length_m: v(P::VEH_ARM_L),
            air: GainSet::from_params(p, &AIR_GAINS),
            water: GainSet::from_params(p, &WATER_GAINS),
            modes,
            layer_speed_m_s: v(P::MOD_LYR_VZ),
            crossing: Crossing::from_params(p),
        }
    }
}

impl From<&FlightConfig> for Crossing {
    /// How the controller configured by `c` crosses (for the navigator, which plans around it).
    fn from(c: &FlightConfig) -> Self {
        c.crossing
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_crossing_and_modes_read_the_same_eps() {
        // GIVEN a changed MED_EPS WHEN the configuration is read THEN the crossing rule and the
        // mode machine use the same layer, and the navigator gets the controller's rule.
        let mut p = ParamStore::new();
        p.set(Param::MED_EPS, 0.4).unwrap();
        p.set(Param::MOD_XY_RAD, 2.5).unwrap();
        let cfg = FlightConfig::from_params(&p);
        assert_eq!(cfg.crossing.eps_m, 0.4);
        assert_eq!(cfg.modes.eps_m, cfg.crossing.eps_m);
        assert_eq!(Crossing::from(&cfg), Crossing::from_params(&p));
        assert_eq!(Crossing::from(&cfg).cross_radius_m, 2.5);
    }
}
