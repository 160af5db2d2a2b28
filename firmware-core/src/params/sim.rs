//! Parameter group: SIM_*, the simulated world and injected faults (issue 5). The firmware does
//! not read these to fly (it must not know what the world does to it); it only carries them, so
//! a ground station can change the simulation over MAVLink (PARAM_SET or MAV_CMD_INJECT_FAILURE),
//! and hands them to the host as plain data ([`SimSettings`]), which applies them to the plant's
//! environment and to its MAVLink link. The exception is SIM_BAT_*: the simulated battery is the
//! firmware's own model (`autopilot/battery.rs`, as PX4's battery simulator runs inside PX4).
//! Nothing here is persisted by design: the host should not store SIM_* values across restarts.

use super::{Param, ParamStore};

/// This group's rows, handed on by `next_group!` (see [`super`]).
macro_rules! sim_rows {
    ([$($rest:ident),*] $($rows:tt)*) => {
        next_group! { [$($rest),*] $($rows)* Sim {
            SIM_WIND_E: real(0.0, -30.0, 30.0, "m/s", "Mean wind toward east (ENU)"),
            SIM_WIND_N: real(0.0, -30.0, 30.0, "m/s", "Mean wind toward north (ENU)"),
            SIM_WIND_U: real(0.0, -10.0, 10.0, "m/s", "Mean wind upward (ENU)"),
            SIM_WIND_TURB: real(0.0, 0.0, 10.0, "m/s", "Wind gust standard deviation per axis"),
            SIM_CUR_E: real(0.0, -5.0, 5.0, "m/s", "Mean water current toward east (ENU)"),
            SIM_CUR_N: real(0.0, -5.0, 5.0, "m/s", "Mean water current toward north (ENU)"),
            SIM_CUR_U: real(0.0, -2.0, 2.0, "m/s", "Mean water current upward (ENU)"),
            SIM_CUR_TURB: real(0.0, 0.0, 3.0, "m/s",
                "Current fluctuation standard deviation per axis"),
            SIM_TURB_TAU: real(1.0, 0.05, 60.0, "s", "Correlation time of the gust processes"),
            SIM_SEED: int(1, 0, 16_777_215, "", "Seed of the turbulence random source"),
            SIM_DF_X: real(0.0, -50.0, 50.0, "N", "Disturbance force d_F, body x (eq. 7)"),
            SIM_DF_Y: real(0.0, -50.0, 50.0, "N", "Disturbance force d_F, body y (eq. 7)"),
            SIM_DF_Z: real(0.0, -50.0, 50.0, "N", "Disturbance force d_F, body z (eq. 7)"),
            SIM_DM_X: real(0.0, -10.0, 10.0, "N m", "Disturbance moment d_M, body x (eq. 8)"),
            SIM_DM_Y: real(0.0, -10.0, 10.0, "N m", "Disturbance moment d_M, body y (eq. 8)"),
            SIM_DM_Z: real(0.0, -10.0, 10.0, "N m", "Disturbance moment d_M, body z (eq. 8)"),
            SIM_MOT1_FACT: real(1.0, 0.0, 1.0, "",
                "Thrust factor of motor 1 (1 healthy, 0 failed)"),
            SIM_MOT2_FACT: real(1.0, 0.0, 1.0, "",
                "Thrust factor of motor 2 (1 healthy, 0 failed)"),
            SIM_MOT3_FACT: real(1.0, 0.0, 1.0, "",
                "Thrust factor of motor 3 (1 healthy, 0 failed)"),
            SIM_MOT4_FACT: real(1.0, 0.0, 1.0, "",
                "Thrust factor of motor 4 (1 healthy, 0 failed)"),
            SIM_ARM_STUCK: int(0, 0, 1, "", "Arm servo stuck where it is (1) or healthy (0)"),
            SIM_ARM_RATE: real(1.0, 0.0, 1.0, "",
                "Factor on the arm servo rate (1 healthy, below 1 slow)"),
            SIM_LINK_LOSS: real(0.0, 0.0, 100.0, "%",
                "MAVLink datagrams lost at random, each direction"),
            SIM_LINK_OUT_S: real(30.0, 1.0, 3600.0, "s",
                "Length of an injected link blackout (wall-clock)"),
            SIM_LINK_OUT: int(0, 0, 1, "",
                "1 starts a link blackout of SIM_LINK_OUT_S; back to 0 when over"),
            SIM_FAIL_EN: int(1, 0, 1, "", "Accept MAV_CMD_INJECT_FAILURE (1) or refuse it (0)"),
            SIM_BAT_MIN_PCT: real(50.0, 0.0, 100.0, "%",
                "The simulated battery does not drain below this charge (PX4's meaning and default)"),
            SIM_BAT_RESET: int(0, 0, 1, "",
                "1 refills the simulated battery (charge used back to 0); back to 0 once done"),
            SIM_GPS_OFF: int(0, 0, 1, "", "GNSS receiver failed: no fix (1) or healthy (0)"),
        } }
    };
}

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
    /// The GNSS receiver has failed: the host reports no fix to the firmware.
    pub gps_off: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self::from_params(&ParamStore::new(), false)
    }
}

impl SimSettings {
    /// Read this group from the store; `link_blackout` is the autopilot's blackout state (it
    /// times the blackout).
    pub fn from_params(store: &ParamStore, link_blackout: bool) -> Self {
        let v = |p: Param| store.get(p);
        Self {
            wind_enu_m_s: [
                v(Param::SIM_WIND_E),
                v(Param::SIM_WIND_N),
                v(Param::SIM_WIND_U),
            ],
            current_enu_m_s: [
                v(Param::SIM_CUR_E),
                v(Param::SIM_CUR_N),
                v(Param::SIM_CUR_U),
            ],
            wind_turbulence_m_s: v(Param::SIM_WIND_TURB),
            current_turbulence_m_s: v(Param::SIM_CUR_TURB),
            turbulence_time_s: v(Param::SIM_TURB_TAU),
            seed: v(Param::SIM_SEED) as u32,
            force_body_n: [v(Param::SIM_DF_X), v(Param::SIM_DF_Y), v(Param::SIM_DF_Z)],
            moment_body_n_m: [v(Param::SIM_DM_X), v(Param::SIM_DM_Y), v(Param::SIM_DM_Z)],
            motor_thrust_factor: MOTOR_THRUST_FACTOR.map(v),
            arm_stuck: v(Param::SIM_ARM_STUCK) != 0.0,
            arm_rate_factor: v(Param::SIM_ARM_RATE),
            link_loss_pct: v(Param::SIM_LINK_LOSS),
            link_blackout,
            gps_off: v(Param::SIM_GPS_OFF) != 0.0,
        }
    }

    /// True when nothing is disturbed or failed (the default world).
    pub fn is_nominal(&self) -> bool {
        *self == Self::from_params(&ParamStore::new(), false)
    }
}

/// The thrust factor parameter of each motor, motor 1 first.
pub const MOTOR_THRUST_FACTOR: [Param; 4] = [
    Param::SIM_MOT1_FACT,
    Param::SIM_MOT2_FACT,
    Param::SIM_MOT3_FACT,
    Param::SIM_MOT4_FACT,
];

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
        store.set(Param::SIM_MOT3_FACT, 0.0).unwrap();
        store.set(Param::SIM_CUR_N, 0.4).unwrap();
        store.set(Param::SIM_ARM_STUCK, 1.0).unwrap();
        let s = SimSettings::from_params(&store, true);
        assert_eq!(s.motor_thrust_factor, [1.0, 1.0, 0.0, 1.0]);
        assert_eq!(s.current_enu_m_s, [0.0, 0.4, 0.0]);
        assert!(s.arm_stuck && s.link_blackout && !s.is_nominal());
        for p in super::super::Group::Sim.params() {
            assert!(p.name().starts_with("SIM_"), "{p}");
        }
    }
}
