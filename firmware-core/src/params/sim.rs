//! Parameter group: SIM_*, the simulated world and injected faults (issue 5). The firmware does
//! not read these to fly (it must not know what the world does to it); it only carries them, so
//! a ground station can change the simulation over MAVLink (PARAM_SET or MAV_CMD_INJECT_FAILURE),
//! and hands them to the host as plain data ([`SimSettings`]), which applies them to the plant's
//! environment and to its MAVLink link. Nothing here is persisted by design: the host should not
//! store SIM_* values across restarts.

use super::{ParamDef, ParamStore};

/// Rows of this group, in PARAM index order.
pub const DEFS: [ParamDef; 26] = [
    ParamDef::real(
        "SIM_WIND_E",
        0.0,
        -30.0,
        30.0,
        "m/s",
        "Mean wind toward east (ENU)",
    ),
    ParamDef::real(
        "SIM_WIND_N",
        0.0,
        -30.0,
        30.0,
        "m/s",
        "Mean wind toward north (ENU)",
    ),
    ParamDef::real(
        "SIM_WIND_U",
        0.0,
        -10.0,
        10.0,
        "m/s",
        "Mean wind upward (ENU)",
    ),
    ParamDef::real(
        "SIM_WIND_TURB",
        0.0,
        0.0,
        10.0,
        "m/s",
        "Wind gust standard deviation per axis",
    ),
    ParamDef::real(
        "SIM_CUR_E",
        0.0,
        -5.0,
        5.0,
        "m/s",
        "Mean water current toward east (ENU)",
    ),
    ParamDef::real(
        "SIM_CUR_N",
        0.0,
        -5.0,
        5.0,
        "m/s",
        "Mean water current toward north (ENU)",
    ),
    ParamDef::real(
        "SIM_CUR_U",
        0.0,
        -2.0,
        2.0,
        "m/s",
        "Mean water current upward (ENU)",
    ),
    ParamDef::real(
        "SIM_CUR_TURB",
        0.0,
        0.0,
        3.0,
        "m/s",
        "Current fluctuation standard deviation per axis",
    ),
    ParamDef::real(
        "SIM_TURB_TAU",
        1.0,
        0.05,
        60.0,
        "s",
        "Correlation time of the gust processes",
    ),
    ParamDef::int(
        "SIM_SEED",
        1,
        0,
        16_777_215,
        "",
        "Seed of the turbulence random source",
    ),
    ParamDef::real(
        "SIM_DF_X",
        0.0,
        -50.0,
        50.0,
        "N",
        "Disturbance force d_F, body x (eq. 7)",
    ),
    ParamDef::real(
        "SIM_DF_Y",
        0.0,
        -50.0,
        50.0,
        "N",
        "Disturbance force d_F, body y (eq. 7)",
    ),
    ParamDef::real(
        "SIM_DF_Z",
        0.0,
        -50.0,
        50.0,
        "N",
        "Disturbance force d_F, body z (eq. 7)",
    ),
    ParamDef::real(
        "SIM_DM_X",
        0.0,
        -10.0,
        10.0,
        "N m",
        "Disturbance moment d_M, body x (eq. 8)",
    ),
    ParamDef::real(
        "SIM_DM_Y",
        0.0,
        -10.0,
        10.0,
        "N m",
        "Disturbance moment d_M, body y (eq. 8)",
    ),
    ParamDef::real(
        "SIM_DM_Z",
        0.0,
        -10.0,
        10.0,
        "N m",
        "Disturbance moment d_M, body z (eq. 8)",
    ),
    ParamDef::real(
        "SIM_MOT1_FACT",
        1.0,
        0.0,
        1.0,
        "",
        "Thrust factor of motor 1 (1 healthy, 0 failed)",
    ),
    ParamDef::real(
        "SIM_MOT2_FACT",
        1.0,
        0.0,
        1.0,
        "",
        "Thrust factor of motor 2 (1 healthy, 0 failed)",
    ),
    ParamDef::real(
        "SIM_MOT3_FACT",
        1.0,
        0.0,
        1.0,
        "",
        "Thrust factor of motor 3 (1 healthy, 0 failed)",
    ),
    ParamDef::real(
        "SIM_MOT4_FACT",
        1.0,
        0.0,
        1.0,
        "",
        "Thrust factor of motor 4 (1 healthy, 0 failed)",
    ),
    ParamDef::int(
        "SIM_ARM_STUCK",
        0,
        0,
        1,
        "",
        "Arm servo stuck where it is (1) or healthy (0)",
    ),
    ParamDef::real(
        "SIM_ARM_RATE",
        1.0,
        0.0,
        1.0,
        "",
        "Factor on the arm servo rate (1 healthy, below 1 slow)",
    ),
    ParamDef::real(
        "SIM_LINK_LOSS",
        0.0,
        0.0,
        100.0,
        "%",
        "MAVLink datagrams lost at random, each direction",
    ),
    ParamDef::real(
        "SIM_LINK_OUT_S",
        30.0,
        1.0,
        3600.0,
        "s",
        "Length of an injected link blackout (wall-clock)",
    ),
    ParamDef::int(
        "SIM_LINK_OUT",
        0,
        0,
        1,
        "",
        "1 starts a link blackout of SIM_LINK_OUT_S; back to 0 when over",
    ),
    ParamDef::int(
        "SIM_FAIL_EN",
        1,
        0,
        1,
        "",
        "Accept MAV_CMD_INJECT_FAILURE (1) or refuse it (0)",
    ),
];

/// What the host applies to the simulated world: the plant's environment and the link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSettings {
    /// Mean wind, ENU [m/s].
    pub wind_enu_m_s: [f32; 3],
    /// Mean water current, ENU [m/s].
    pub current_enu_m_s: [f32; 3],
    /// Wind gust standard deviation per axis [m/s].
    pub wind_turbulence_m_s: f32,
    /// Current fluctuation standard deviation per axis [m/s].
    pub current_turbulence_m_s: f32,
    /// Correlation time of the gust processes [s].
    pub turbulence_time_s: f32,
    /// Seed of the turbulence random source.
    pub seed: u32,
    /// Additive force d_F, body frame [N] (eq. 7).
    pub force_body_n: [f32; 3],
    /// Additive moment d_M, body frame [N m] (eq. 8).
    pub moment_body_n_m: [f32; 3],
    /// Per-motor thrust factor [-] (1 healthy, 0 failed).
    pub motor_thrust_factor: [f32; 4],
    /// Arm servo stuck.
    pub arm_stuck: bool,
    /// Factor on the arm servo rate [-].
    pub arm_rate_factor: f32,
    /// Probability of losing each MAVLink datagram, each direction [%].
    pub link_loss_pct: f32,
    /// A link blackout is in progress: drop every datagram both ways.
    pub link_blackout: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self::from_params(&ParamStore::new(), false)
    }
}

impl SimSettings {
    /// Read this group from the store (defaults for anything missing); `link_blackout` is the
    /// autopilot's blackout state (it times the blackout).
    pub fn from_params(store: &ParamStore, link_blackout: bool) -> Self {
        let v = |name: &str| -> f32 {
            store
                .get(name)
                .or_else(|| DEFS.iter().find(|d| d.name == name).map(|d| d.default))
                .unwrap_or(0.0)
        };
        Self {
            wind_enu_m_s: [v("SIM_WIND_E"), v("SIM_WIND_N"), v("SIM_WIND_U")],
            current_enu_m_s: [v("SIM_CUR_E"), v("SIM_CUR_N"), v("SIM_CUR_U")],
            wind_turbulence_m_s: v("SIM_WIND_TURB"),
            current_turbulence_m_s: v("SIM_CUR_TURB"),
            turbulence_time_s: v("SIM_TURB_TAU"),
            seed: v("SIM_SEED") as u32,
            force_body_n: [v("SIM_DF_X"), v("SIM_DF_Y"), v("SIM_DF_Z")],
            moment_body_n_m: [v("SIM_DM_X"), v("SIM_DM_Y"), v("SIM_DM_Z")],
            motor_thrust_factor: [
                v("SIM_MOT1_FACT"),
                v("SIM_MOT2_FACT"),
                v("SIM_MOT3_FACT"),
                v("SIM_MOT4_FACT"),
            ],
            arm_stuck: v("SIM_ARM_STUCK") != 0.0,
            arm_rate_factor: v("SIM_ARM_RATE"),
            link_loss_pct: v("SIM_LINK_LOSS"),
            link_blackout,
        }
    }

    /// True when nothing is disturbed or failed (the default world).
    pub fn is_nominal(&self) -> bool {
        *self == Self::from_params(&ParamStore::new(), false)
    }
}

/// Name of the parameter of motor `i` (0-3).
pub fn motor_param(i: usize) -> &'static str {
    match i {
        0 => "SIM_MOT1_FACT",
        1 => "SIM_MOT2_FACT",
        2 => "SIM_MOT3_FACT",
        _ => "SIM_MOT4_FACT",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_default_world_is_nominal_and_reads_every_row() {
        let s = SimSettings::default();
        assert!(s.is_nominal());
        assert_eq!(s.motor_thrust_factor, [1.0; 4]);
        assert_eq!(s.turbulence_time_s, 1.0);
        let mut store = ParamStore::new();
        store.set("SIM_MOT3_FACT", 0.0).unwrap();
        store.set("SIM_CUR_N", 0.4).unwrap();
        store.set("SIM_ARM_STUCK", 1.0).unwrap();
        let s = SimSettings::from_params(&store, true);
        assert_eq!(s.motor_thrust_factor, [1.0, 1.0, 0.0, 1.0]);
        assert_eq!(s.current_enu_m_s, [0.0, 0.4, 0.0]);
        assert!(s.arm_stuck && s.link_blackout && !s.is_nominal());
        for d in DEFS.iter() {
            assert!(d.name.starts_with("SIM_"), "{}", d.name);
        }
    }
}
