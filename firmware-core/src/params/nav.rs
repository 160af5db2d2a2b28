//! Parameter group: navigation, failsafes, mission and fence limits and the battery model (LINK
//! helper).
//! See [`super`] for the table these rows join; [`NavConfig::from_params`] is the one place that
//! turns them into typed values for the autopilot.

use super::{Param, ParamStore};
use crate::mission::fence::VerticalLimits;

/// This group's rows, handed on by `next_group!` (see [`super`]).
macro_rules! nav_rows {
    ([$($rest:ident),*] $($rows:tt)*) => {
        next_group! { [$($rest),*] $($rows)* Nav {
            NAV_TKO_ALT: real(2.5, 0.5, 100.0, "m",
                "Takeoff altitude above the water surface when NAV_TAKEOFF gives none"),
            NAV_RTL_ALT: real(5.0, 1.0, 100.0, "m",
                "Altitude above the surface at which RTL flies home"),
            NAV_CRUISE_SPD: real(1.0, 0.1, 10.0, "m/s",
                "Horizontal speed in air (RTL, Land repositioning, offboard and hold targets)"),
            NAV_WATER_SPD: real(0.5, 0.05, 3.0, "m/s", "Horizontal speed underwater"),
            NAV_CLIMB_SPD: real(1.0, 0.1, 5.0, "m/s",
                "Vertical speed of takeoff, climbs and dives"),
            NAV_LAND_SPD: real(0.5, 0.1, 3.0, "m/s",
                "Vertical speed of the last approach to the surface when landing or surfacing"),
            NAV_ACC_RAD: real(0.5, 0.05, 20.0, "m",
                "Distance at which a navigation target counts as reached (also the mission items' default)"),
            NAV_LAND_TIME: real(1.0, 0.1, 10.0, "s",
                "Time still at the surface before Land or RTL disarms"),
            COM_ARM_TILT: real(30.0, 1.0, 90.0, "deg",
                "Pre-arm check: largest roll or pitch at which arming is allowed"),
            COM_ARM_BAT: real(10.0, 0.0, 100.0, "%",
                "Pre-arm check: smallest battery charge at which arming is allowed"),
            FS_LINK_ACT: int(2, 0, 3, "",
                "Action when every ground station is lost while armed: 0 none, 1 Hold, 2 RTL, 3 surface and disarm"),
            FS_LINK_TIMEOUT: real(10.0, 1.0, 300.0, "s",
                "Time without a ground-station HEARTBEAT before the link counts as lost (wall-clock)"),
            FS_OFFB_ACT: int(1, 1, 3, "",
                "Action when offboard setpoints stop while armed in Offboard: 1 Hold, 2 RTL, 3 surface and disarm"),
            FS_OFFB_TIMEOUT: real(1.0, 0.1, 60.0, "s",
                "Time without an offboard setpoint before the offboard failsafe acts (wall-clock)"),
            NAV_YAWR_MAX: real(45.0, 1.0, 360.0, "deg/s",
                "Heading rate of offboard velocity and position+velocity setpoints (turns toward a yaw, largest yaw rate)"),
            NAV_CROSS_TRIES: int(2, 1, 10, "",
                "Failed surface crossings (flip timeouts) in a row before the crossing is abandoned (Hold)"),
            FS_ATT_MAX: real(60.0, 10.0, 180.0, "deg",
                "Loss of control: roll or pitch beyond this for FS_ATT_TIME stops the motors"),
            FS_ATT_TIME: real(0.5, 0.05, 10.0, "s",
                "How long the attitude must stay beyond FS_ATT_MAX"),
            MIS_MAX_DEPTH: real(10.0, 0.0, 100.0, "m",
                "Deepest target accepted below the surface (missions, commands, offboard)"),
            MIS_CEILING: real(50.0, 1.0, 500.0, "m",
                "Highest target accepted above the surface (missions, commands, offboard)"),
            MIS_MAX_DIST: real(1000.0, 10.0, 10000.0, "m",
                "Largest horizontal distance of a target or home from the local origin"),
            MIS_MAX_ITEMS: int(256, 1, 256, "",
                "Most mission items accepted; a larger MISSION_COUNT is refused with MAV_MISSION_NO_SPACE"),
            FENCE_ENABLE: int(1, 0, 1, "",
                "Geofence enforced (1) or only stored (0): the uploaded fence, FENCE_ALT_MAX, FENCE_DEPTH_MAX; DO_FENCE_ENABLE sets it"),
            FENCE_ACTION: int(2, 0, 3, "",
                "Action on a fence breach while armed: 0 report only, 1 Hold, 2 RTL, 3 surface and disarm"),
            FENCE_ALT_MAX: real(0.0, 0.0, 500.0, "m",
                "Fence ceiling above the home water surface; 0: off"),
            FENCE_DEPTH_MAX: real(0.0, 0.0, 100.0, "m",
                "Fence floor: deepest allowed depth below the surface; 0: off"),
            BAT_CAPACITY: real(5000.0, 100.0, 100000.0, "mAh",
                "Battery capacity of the simple battery model"),
            BAT_N_CELLS: int(4, 1, 14, "",
                "Series cells of the battery model (4.2 V full, 3.5 V empty per cell)"),
            BAT_LOW_THR: real(0.15, 0.12, 0.5, "norm",
                "Battery low: charge fraction at which a warning is said (PX4's meaning and default)"),
            BAT_CRIT_THR: real(0.07, 0.05, 0.25, "norm",
                "Battery critical: charge fraction at which COM_LOW_BAT_ACT 2 lands and 3 returns (PX4's)"),
            BAT_EMERGEN_THR: real(0.05, 0.03, 0.1, "norm",
                "Battery emergency: charge fraction at which COM_LOW_BAT_ACT 2 and 3 land (PX4's)"),
            COM_LOW_BAT_ACT: int(3, 0, 3, "",
                "Battery failsafe while armed: 0 warn only, 2 land at critical, 3 return at critical and land at emergency (1 as 3); under water it surfaces instead"),
        } }
    };
}

/// What the autopilot does when a failsafe fires.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailsafeAction {
    /// Do nothing (link loss only).
    None,
    /// Hold position where the failsafe fired.
    Hold,
    /// Return to launch.
    Rtl,
    /// Go straight to the surface and disarm there.
    SurfaceAndDisarm,
}

impl FailsafeAction {
    fn from_code(code: f32) -> Self {
        match code as i32 {
            1 => Self::Hold,
            2 => Self::Rtl,
            3 => Self::SurfaceAndDisarm,
            _ => Self::None,
        }
    }
}

/// What the battery failsafe does while armed (COM_LOW_BAT_ACT, PX4's values; PX4's retired 1
/// "return" reads as 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LowBatteryAction {
    /// 0: say each threshold, do nothing.
    Warn,
    /// 2: land at critical.
    Land,
    /// 3: return at critical, land at emergency.
    ReturnOrLand,
}

/// Typed values of this group, converted once whenever a parameter changes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavConfig {
    /// Default takeoff altitude above the surface [m].
    pub takeoff_alt_m: f32,
    /// RTL return altitude above the surface [m].
    pub rtl_alt_m: f32,
    /// Horizontal speed in air [m/s].
    pub cruise_speed_air_m_s: f32,
    /// Horizontal speed underwater [m/s].
    pub cruise_speed_water_m_s: f32,
    /// Vertical speed of climbs and dives [m/s].
    pub climb_speed_m_s: f32,
    /// Vertical speed of the last approach to the surface [m/s].
    pub land_speed_m_s: f32,
    /// Acceptance radius of navigation targets [m].
    pub acceptance_radius_m: f32,
    /// Time still at the surface before an automatic disarm [s].
    pub land_disarm_time_s: f32,
    /// Pre-arm tilt limit [rad].
    pub arm_max_tilt_rad: f32,
    /// Pre-arm battery limit [%].
    pub arm_min_battery_pct: f32,
    /// Link-loss action.
    pub link_loss_action: FailsafeAction,
    /// Link-loss timeout, wall-clock [s].
    pub link_loss_timeout_s: f32,
    /// Offboard-loss action.
    pub offboard_loss_action: FailsafeAction,
    /// Offboard setpoint timeout, wall-clock [s].
    pub offboard_timeout_s: f32,
    /// Failed crossings in a row before giving up.
    pub cross_tries: u8,
    /// Loss-of-control tilt [rad].
    pub loc_tilt_rad: f32,
    /// Loss-of-control time [s].
    pub loc_time_s: f32,
    /// Deepest accepted target below the surface [m] (positive number).
    pub max_depth_m: f32,
    /// Highest accepted target above the surface [m].
    pub ceiling_m: f32,
    /// Largest horizontal distance of a target from the local origin [m].
    pub max_distance_m: f32,
    /// Most mission items accepted.
    pub max_mission_items: u16,
    /// The geofence is enforced.
    pub fence_enabled: bool,
    /// What a fence breach does while armed.
    pub fence_action: FailsafeAction,
    /// The fence's vertical limits (FENCE_ALT_MAX, FENCE_DEPTH_MAX; 0 is off).
    pub fence_vertical: VerticalLimits,
    /// Battery capacity [mAh].
    pub battery_capacity_mah: f32,
    /// Battery series cells.
    pub battery_cells: u8,
    /// Battery thresholds: low, critical, emergency, as charge fractions (PX4's BAT_*_THR).
    pub battery_thresholds: [f32; 3],
    /// What the battery failsafe does (COM_LOW_BAT_ACT).
    pub low_battery_action: LowBatteryAction,
    /// The simulated battery does not drain below this charge [%] (SIM_BAT_MIN_PCT).
    pub battery_floor_pct: f32,
    /// Offboard velocity and position+velocity setpoints' limits.
    pub velocity_limits: VelocityLimits,
}

/// What offboard velocity setpoints are held to, per side of the surface (index 0 air, 1
/// water): the flight controller's speed limits, and the reference's acceleration, half of
/// what the thrust gives horizontally at the tilt limit (g tan `LIM_TILT_*` / 2: 2.1 m/s^2 in
/// air, 2.4 under water at the defaults), so the laws keep the other half to follow it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityLimits {
    /// Horizontal speed, LIM_VXY_A / LIM_VXY_W [m/s].
    pub speed_xy_m_s: [f32; 2],
    /// Climb (rise) speed, LIM_VUP_A / LIM_VUP_W [m/s].
    pub speed_up_m_s: [f32; 2],
    /// Descent (dive) speed, LIM_VDN_A / LIM_VDN_W [m/s].
    pub speed_down_m_s: [f32; 2],
    /// Largest change of the reference velocity, horizontal (as a vector) and vertical [m/s^2].
    pub accel_m_s2: [f32; 2],
    /// Heading rate, NAV_YAWR_MAX [rad/s].
    pub yaw_rate_rad_s: f32,
}

/// Standard gravity for the acceleration limit [m/s^2] (VEH_G's default).
const G_M_S2: f32 = 9.81;

impl VelocityLimits {
    fn from_params(store: &ParamStore) -> Self {
        let v = |p: Param| store.get(p);
        let accel = |tilt: Param| 0.5 * G_M_S2 * libm::tanf(v(tilt));
        Self {
            speed_xy_m_s: [v(Param::LIM_VXY_A), v(Param::LIM_VXY_W)],
            speed_up_m_s: [v(Param::LIM_VUP_A), v(Param::LIM_VUP_W)],
            speed_down_m_s: [v(Param::LIM_VDN_A), v(Param::LIM_VDN_W)],
            accel_m_s2: [accel(Param::LIM_TILT_A), accel(Param::LIM_TILT_W)],
            yaw_rate_rad_s: v(Param::NAV_YAWR_MAX).to_radians(),
        }
    }

    /// The largest of the two sides' limits, horizontal, up, down [m/s] (what a setpoint is
    /// clamped to anywhere; under water the water limits cut further).
    pub fn widest_m_s(&self) -> [f32; 3] {
        [
            self.speed_xy_m_s[0].max(self.speed_xy_m_s[1]),
            self.speed_up_m_s[0].max(self.speed_up_m_s[1]),
            self.speed_down_m_s[0].max(self.speed_down_m_s[1]),
        ]
    }
}

impl NavConfig {
    /// Read this group from the store.
    pub fn from_params(store: &ParamStore) -> Self {
        let v = |p: Param| store.get(p);
        Self {
            takeoff_alt_m: v(Param::NAV_TKO_ALT),
            rtl_alt_m: v(Param::NAV_RTL_ALT),
            cruise_speed_air_m_s: v(Param::NAV_CRUISE_SPD),
            cruise_speed_water_m_s: v(Param::NAV_WATER_SPD),
            climb_speed_m_s: v(Param::NAV_CLIMB_SPD),
            land_speed_m_s: v(Param::NAV_LAND_SPD),
            acceptance_radius_m: v(Param::NAV_ACC_RAD),
            land_disarm_time_s: v(Param::NAV_LAND_TIME),
            arm_max_tilt_rad: v(Param::COM_ARM_TILT).to_radians(),
            arm_min_battery_pct: v(Param::COM_ARM_BAT),
            link_loss_action: FailsafeAction::from_code(v(Param::FS_LINK_ACT)),
            link_loss_timeout_s: v(Param::FS_LINK_TIMEOUT),
            offboard_loss_action: match FailsafeAction::from_code(v(Param::FS_OFFB_ACT)) {
                FailsafeAction::None => FailsafeAction::Hold,
                a => a,
            },
            offboard_timeout_s: v(Param::FS_OFFB_TIMEOUT),
            cross_tries: v(Param::NAV_CROSS_TRIES) as u8,
            loc_tilt_rad: v(Param::FS_ATT_MAX).to_radians(),
            loc_time_s: v(Param::FS_ATT_TIME),
            max_depth_m: v(Param::MIS_MAX_DEPTH),
            ceiling_m: v(Param::MIS_CEILING),
            max_distance_m: v(Param::MIS_MAX_DIST),
            max_mission_items: v(Param::MIS_MAX_ITEMS) as u16,
            fence_enabled: v(Param::FENCE_ENABLE) != 0.0,
            fence_action: FailsafeAction::from_code(v(Param::FENCE_ACTION)),
            fence_vertical: VerticalLimits {
                alt_max_m: Some(v(Param::FENCE_ALT_MAX)).filter(|m| *m > 0.0),
                depth_max_m: Some(v(Param::FENCE_DEPTH_MAX)).filter(|m| *m > 0.0),
            },
            battery_capacity_mah: v(Param::BAT_CAPACITY),
            battery_cells: v(Param::BAT_N_CELLS) as u8,
            battery_thresholds: [
                v(Param::BAT_LOW_THR),
                v(Param::BAT_CRIT_THR),
                v(Param::BAT_EMERGEN_THR),
            ],
            low_battery_action: match v(Param::COM_LOW_BAT_ACT) as i32 {
                0 => LowBatteryAction::Warn,
                2 => LowBatteryAction::Land,
                _ => LowBatteryAction::ReturnOrLand,
            },
            battery_floor_pct: v(Param::SIM_BAT_MIN_PCT),
            velocity_limits: VelocityLimits::from_params(store),
        }
    }
}

impl Default for NavConfig {
    fn default() -> Self {
        Self::from_params(&ParamStore::new())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_defaults_reach_the_config() {
        let cfg = NavConfig::default();
        assert_eq!(cfg.takeoff_alt_m, Param::NAV_TKO_ALT.default_value());
        assert_eq!(cfg.link_loss_action, FailsafeAction::Rtl);
        assert_eq!(cfg.offboard_loss_action, FailsafeAction::Hold);
        assert_eq!(cfg.battery_cells, 4);
        assert_eq!(cfg.battery_thresholds, [0.15, 0.07, 0.05]);
        assert_eq!(cfg.low_battery_action, LowBatteryAction::ReturnOrLand);
        assert_eq!(cfg.battery_floor_pct, 50.0);
        assert!((cfg.arm_max_tilt_rad - 30f32.to_radians()).abs() < 1e-6);
        // The item limit cannot exceed the storage.
        assert_eq!(
            Param::MIS_MAX_ITEMS.def().max as usize,
            crate::mission::MAX_ITEMS
        );
        assert_eq!(cfg.max_mission_items as usize, crate::mission::MAX_ITEMS);
        // The fence is on, with RTL, and no vertical limit until one is set.
        assert!(cfg.fence_enabled);
        assert_eq!(cfg.fence_action, FailsafeAction::Rtl);
        assert!(!cfg.fence_vertical.any());
        // Offboard velocities: the controller's limits, half the tilt limit's acceleration.
        let l = cfg.velocity_limits;
        assert_eq!(l.speed_xy_m_s, [3.5, 0.6]);
        assert_eq!((l.speed_up_m_s, l.speed_down_m_s), ([3.5, 0.5], [1.5, 0.6]));
        assert!((l.accel_m_s2[0] - 0.5 * 9.81 * 0.4f32.tan()).abs() < 1e-5);
        assert!((l.yaw_rate_rad_s - 45f32.to_radians()).abs() < 1e-6);
        assert_eq!(l.widest_m_s(), [3.5, 3.5, 1.5]);
    }

    #[test]
    fn test_changed_values_reach_the_config() {
        let mut store = ParamStore::new();
        store.set(Param::FS_LINK_ACT, 3.0).unwrap();
        store.set(Param::MIS_MAX_DEPTH, 4.5).unwrap();
        store.set(Param::FS_OFFB_ACT, 2.0).unwrap();
        let cfg = NavConfig::from_params(&store);
        assert_eq!(cfg.link_loss_action, FailsafeAction::SurfaceAndDisarm);
        assert_eq!(cfg.offboard_loss_action, FailsafeAction::Rtl);
        assert_eq!(cfg.max_depth_m, 4.5);
        store.set(Param::FENCE_DEPTH_MAX, 3.0).unwrap();
        store.set(Param::FENCE_ACTION, 0.0).unwrap();
        let cfg = NavConfig::from_params(&store);
        assert_eq!(cfg.fence_vertical.depth_max_m, Some(3.0));
        assert_eq!(cfg.fence_vertical.alt_max_m, None);
        assert_eq!(cfg.fence_action, FailsafeAction::None);
    }
}
