//! Flight modes and their PX4 custom_mode encoding (main << 16 | sub << 24), the encoding
//! MAVSDK and QGroundControl use to read and set modes of a MAV_AUTOPILOT_GENERIC vehicle.

use core::fmt;
use mavlink::dialects::common::MavModeFlag;

/// PX4 main mode AUTO.
pub const PX4_MAIN_AUTO: u8 = 4;
/// PX4 main mode OFFBOARD.
pub const PX4_MAIN_OFFBOARD: u8 = 6;

/// The autopilot's flight modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlightMode {
    /// Hold position where the mode was entered (PX4 AUTO.LOITER, 4/3).
    Hold,
    /// Fly the stored mission (AUTO.MISSION, 4/4).
    Mission,
    /// Return to launch (AUTO.RTL, 4/5).
    Rtl,
    /// Go to the surface and disarm (AUTO.LAND, 4/6).
    Land,
    /// Climb to the takeoff altitude, then Hold (AUTO.TAKEOFF, 4/2).
    Takeoff,
    /// Follow SET_POSITION_TARGET_* setpoints (OFFBOARD, 6/0).
    Offboard,
}

impl FlightMode {
    /// Every mode.
    pub const ALL: [FlightMode; 6] = [
        FlightMode::Hold,
        FlightMode::Mission,
        FlightMode::Rtl,
        FlightMode::Land,
        FlightMode::Takeoff,
        FlightMode::Offboard,
    ];

    /// PX4 (main, sub) mode numbers.
    pub const fn px4_main_sub(self) -> (u8, u8) {
        match self {
            FlightMode::Hold => (PX4_MAIN_AUTO, 3),
            FlightMode::Mission => (PX4_MAIN_AUTO, 4),
            FlightMode::Rtl => (PX4_MAIN_AUTO, 5),
            FlightMode::Land => (PX4_MAIN_AUTO, 6),
            FlightMode::Takeoff => (PX4_MAIN_AUTO, 2),
            FlightMode::Offboard => (PX4_MAIN_OFFBOARD, 0),
        }
    }

    /// HEARTBEAT.custom_mode.
    pub const fn custom_mode(self) -> u32 {
        let (main, sub) = self.px4_main_sub();
        ((main as u32) << 16) | ((sub as u32) << 24)
    }

    /// Mode of PX4 (main, sub) numbers.
    pub fn from_main_sub(main: u8, sub: u8) -> Option<FlightMode> {
        FlightMode::ALL
            .iter()
            .copied()
            .find(|m| m.px4_main_sub() == (main, sub))
    }

    /// Mode of a full custom_mode value.
    pub fn from_custom_mode(custom_mode: u32) -> Option<FlightMode> {
        if custom_mode & 0xFFFF != 0 {
            return None;
        }
        FlightMode::from_main_sub((custom_mode >> 16) as u8, (custom_mode >> 24) as u8)
    }

    /// Mode of MAV_CMD_DO_SET_MODE's param2 (main mode, or a full custom_mode) and param3 (sub
    /// mode; NaN is 0).
    pub fn from_command(param2: f32, param3: f32) -> Option<FlightMode> {
        if !(param2.is_finite() && param2 >= 0.0 && param2 <= u32::MAX as f32) {
            return None;
        }
        if param2 > 255.0 {
            return FlightMode::from_custom_mode(param2 as u32);
        }
        let sub = if param3.is_finite() { param3 } else { 0.0 };
        if !(0.0..=255.0).contains(&sub)
            || libm::truncf(param2) != param2
            || libm::truncf(sub) != sub
        {
            return None;
        }
        FlightMode::from_main_sub(param2 as u8, sub as u8)
    }

    /// Base-mode flags PX4 reports for the mode (besides CUSTOM_MODE_ENABLED and armed).
    pub fn base_flags(self) -> MavModeFlag {
        match self {
            FlightMode::Offboard => {
                MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            }
            _ => {
                MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED
            }
        }
    }

    /// Name (as MAVSDK's flight modes and QGroundControl's PX4 names).
    pub const fn name(self) -> &'static str {
        match self {
            FlightMode::Hold => "HOLD",
            FlightMode::Mission => "MISSION",
            FlightMode::Rtl => "RTL",
            FlightMode::Land => "LAND",
            FlightMode::Takeoff => "TAKEOFF",
            FlightMode::Offboard => "OFFBOARD",
        }
    }
}

impl fmt::Display for FlightMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_px4_encoding_round_trips() {
        assert_eq!(FlightMode::Mission.custom_mode(), 0x0404_0000);
        assert_eq!(FlightMode::Offboard.custom_mode(), 0x0006_0000);
        for m in FlightMode::ALL {
            assert_eq!(FlightMode::from_custom_mode(m.custom_mode()), Some(m));
            let (main, sub) = m.px4_main_sub();
            assert_eq!(FlightMode::from_command(main as f32, sub as f32), Some(m));
            // A full custom_mode in param2 survives the float.
            assert_eq!(
                FlightMode::from_command(m.custom_mode() as f32, f32::NAN),
                Some(m)
            );
        }
        assert_eq!(
            FlightMode::from_command(6.0, f32::NAN),
            Some(FlightMode::Offboard)
        );
    }

    #[test]
    fn test_unknown_modes_are_refused() {
        for (p2, p3) in [
            (1.0, 0.0),
            (4.0, 9.0),
            (f32::NAN, 0.0),
            (-1.0, 0.0),
            (4.5, 3.0),
            (4.0, 3.5),
        ] {
            assert_eq!(FlightMode::from_command(p2, p3), None, "{p2} {p3}");
        }
        assert_eq!(FlightMode::from_custom_mode(0x0403_0001), None);
    }
}
