//! Flight modes and their PX4 custom_mode encoding (main << 16 | sub << 24): the vehicle reports
//! MAV_AUTOPILOT_PX4, so pymavlink, MAVProxy, MAVSDK and QGroundControl name and set its modes as
//! PX4's. Every PX4 mode name maps to exactly one (main, sub) pair, so a name a tool sends selects
//! that mode or is refused ([`requested_name`] says which); the MAVLink standard modes
//! (AVAILABLE_MODES, CURRENT_MODE, MAV_CMD_DO_SET_STANDARD_MODE) map to the same modes.

use core::fmt;
use mavlink::dialects::common::{MavModeFlag, MavModeProperty, MavStandardMode};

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

    /// The MAVLink standard mode (AVAILABLE_MODES, CURRENT_MODE): Hold and Offboard have none
    /// (as PX4's AUTO.LOITER and OFFBOARD).
    pub const fn standard_mode(self) -> MavStandardMode {
        match self {
            FlightMode::Mission => MavStandardMode::MAV_STANDARD_MODE_MISSION,
            FlightMode::Rtl => MavStandardMode::MAV_STANDARD_MODE_SAFE_RECOVERY,
            FlightMode::Land => MavStandardMode::MAV_STANDARD_MODE_LAND,
            FlightMode::Takeoff => MavStandardMode::MAV_STANDARD_MODE_TAKEOFF,
            FlightMode::Hold | FlightMode::Offboard => {
                MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD
            }
        }
    }

    /// Mode of a MAV_CMD_DO_SET_STANDARD_MODE argument (None: not one of ours).
    pub fn from_standard_mode(param1: f32) -> Option<FlightMode> {
        FlightMode::ALL.iter().copied().find(|m| {
            m.standard_mode() != MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD
                && m.standard_mode() as u32 as f32 == param1
        })
    }

    /// AVAILABLE_MODES.mode_name: PX4's name of a mode that is not a standard one, empty for
    /// standard modes (their name is the standard one).
    pub const fn custom_name(self) -> &'static str {
        match self {
            FlightMode::Hold => "Hold",
            FlightMode::Offboard => "Offboard",
            _ => "",
        }
    }

    /// AVAILABLE_MODES.properties: every mode flies itself (none takes stick input).
    pub const fn properties(self) -> MavModeProperty {
        MavModeProperty::MAV_MODE_PROPERTY_AUTO_MODE
    }

    /// Name (as MAVSDK's flight modes and QGroundControl's PX4 names; pymavlink and MAVProxy
    /// show Hold as PX4's LOITER).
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

/// PX4's name of a (main, sub) mode pair as pymavlink's `px4_map` and `interpret_px4_mode` spell
/// it (AUTO sub modes by their own name), or None for a pair PX4 does not have.
pub const fn px4_name(main: u8, sub: u8) -> Option<&'static str> {
    Some(match (main, sub) {
        (1, _) => "MANUAL",
        (2, _) => "ALTCTL",
        (3, _) => "POSCTL",
        (5, _) => "ACRO",
        (6, _) => "OFFBOARD",
        (7, _) => "STABILIZED",
        (8, _) => "RATTITUDE",
        (PX4_MAIN_AUTO, 1) => "READY",
        (PX4_MAIN_AUTO, 2) => "TAKEOFF",
        (PX4_MAIN_AUTO, 3) => "LOITER",
        (PX4_MAIN_AUTO, 4) => "MISSION",
        (PX4_MAIN_AUTO, 5) => "RTL",
        (PX4_MAIN_AUTO, 6) => "LAND",
        (PX4_MAIN_AUTO, 7) => "RTGS",
        (PX4_MAIN_AUTO, 8) => "FOLLOWME",
        (PX4_MAIN_AUTO, 9) => "PRECLAND",
        (PX4_MAIN_AUTO, 10) => "VTOL_TAKEOFF",
        _ => return None,
    })
}

/// What a MAV_CMD_DO_SET_MODE (param2, param3) asked for, for the STATUSTEXT of a refusal:
/// PX4's name, else the numbers.
pub fn requested_name(param2: f32, param3: f32) -> crate::link::text::Text {
    let sub = if param3.is_finite() { param3 } else { 0.0 };
    let (main, sub) = if param2 > 255.0 && param2 <= u32::MAX as f32 {
        let c = param2 as u32;
        (((c >> 16) & 0xFF) as f32, (c >> 24) as f32)
    } else {
        (param2, sub)
    };
    let whole = |v: f32| (0.0..=255.0).contains(&v) && libm::truncf(v) == v;
    match (whole(main) && whole(sub))
        .then(|| px4_name(main as u8, sub as u8))
        .flatten()
    {
        Some(name) => crate::text!("{}", name),
        None => crate::text!("{}/{}", param2, param3),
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
    fn test_every_px4_name_of_pymavlink_selects_its_own_mode_or_none() {
        // pymavlink 2.4.50's px4_map: name -> (main, sub), as MAVProxy and pymavlink send them.
        let px4_map = [
            ("MANUAL", 1, 0),
            ("STABILIZED", 7, 0),
            ("ACRO", 5, 0),
            ("RATTITUDE", 8, 0),
            ("ALTCTL", 2, 0),
            ("POSCTL", 3, 0),
            ("LOITER", 4, 3),
            ("MISSION", 4, 4),
            ("RTL", 4, 5),
            ("LAND", 4, 6),
            ("RTGS", 4, 7),
            ("FOLLOWME", 4, 8),
            ("OFFBOARD", 6, 0),
            ("TAKEOFF", 4, 2),
        ];
        let ours = [
            ("LOITER", FlightMode::Hold),
            ("MISSION", FlightMode::Mission),
            ("RTL", FlightMode::Rtl),
            ("LAND", FlightMode::Land),
            ("TAKEOFF", FlightMode::Takeoff),
            ("OFFBOARD", FlightMode::Offboard),
        ];
        for (name, main, sub) in px4_map {
            let got = FlightMode::from_command(main as f32, sub as f32);
            let want = ours.iter().find(|(n, _)| *n == name).map(|(_, m)| *m);
            assert_eq!(got, want, "{name}");
            assert_eq!(px4_name(main, sub), Some(name));
            assert_eq!(requested_name(main as f32, sub as f32).as_str(), name);
            // The HEARTBEAT of the mode decodes to the same name (interpret_px4_mode).
            if let Some(m) = got {
                let (a, b) = m.px4_main_sub();
                assert_eq!(px4_name(a, b), Some(name));
            }
        }
        assert_eq!(requested_name(9.0, 0.0).as_str(), "9/0");
        assert_eq!(
            requested_name(0x0103_0000 as f32, f32::NAN).as_str(),
            "POSCTL"
        );
    }

    #[test]
    fn test_standard_modes_map_to_ours_and_back() {
        for m in FlightMode::ALL {
            let s = m.standard_mode();
            if s == MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD {
                assert!(!m.custom_name().is_empty());
            } else {
                assert_eq!(FlightMode::from_standard_mode(s as u32 as f32), Some(m));
                assert!(m.custom_name().is_empty());
            }
        }
        // POSITION_HOLD, ORBIT, CRUISE, ALTITUDE_HOLD (manual modes) and nonsense: none.
        for p in [0.0, 1.0, 2.0, 3.0, 4.0, 9.0, 6.5, f32::NAN] {
            assert_eq!(FlightMode::from_standard_mode(p), None, "{p}");
        }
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
