//! One stored mission item, kept exactly as MISSION_ITEM_INT carried it so that a download
//! returns what was uploaded; positions are decoded to local ENU on demand through
//! [`crate::link::frames`], the one place where MAVLink frames meet ours.

// MISSION_ITEM and the *_INT global frames are deprecated in MAVLink, yet QGroundControl,
// MAVSDK and pymavlink scripts still send them; they must be understood.
#![allow(deprecated)]

use crate::link::frames::{ned_to_enu, GeoOrigin};
use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMissionResult, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA,
};

/// MISSION_ITEM_INT encodes latitude and longitude as degrees * 1e7.
pub const DEG_E7: f64 = 1e7;
/// MISSION_ITEM_INT encodes local x and y as metres * 1e4 (MAVLink mission protocol, "Frames").
pub const LOCAL_E4: f64 = 1e4;

/// What an item's frame means for its x, y, z fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// GLOBAL (0) / GLOBAL_INT (5): latitude, longitude, altitude above mean sea level.
    GlobalAmsl,
    /// GLOBAL_RELATIVE_ALT (3) / GLOBAL_RELATIVE_ALT_INT (6): latitude, longitude, altitude above
    /// home (the water surface at home; negative is depth).
    GlobalRelative,
    /// LOCAL_NED (1): north, east, down from home [m].
    LocalNed,
    /// LOCAL_ENU (4): east, north, up from home [m].
    LocalEnu,
    /// MISSION (2): x, y, z are plain parameters, no position.
    Mission,
    /// Any other frame (body, terrain, offset ...): refused at upload.
    Unsupported,
}

impl FrameKind {
    /// Classify a MAVLink frame.
    pub fn of(frame: MavFrame) -> FrameKind {
        match frame {
            MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => FrameKind::GlobalAmsl,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => FrameKind::GlobalRelative,
            MavFrame::MAV_FRAME_LOCAL_NED => FrameKind::LocalNed,
            MavFrame::MAV_FRAME_LOCAL_ENU => FrameKind::LocalEnu,
            MavFrame::MAV_FRAME_MISSION => FrameKind::Mission,
            _ => FrameKind::Unsupported,
        }
    }

    /// True for the two global (latitude/longitude) kinds.
    pub fn is_global(self) -> bool {
        matches!(self, FrameKind::GlobalAmsl | FrameKind::GlobalRelative)
    }
}

/// One mission item as stored: the defining fields of MISSION_ITEM_INT (no addressing, no seq).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionItem {
    /// The command (MAV_CMD).
    pub command: MavCmd,
    /// Frame of x, y, z.
    pub frame: MavFrame,
    /// Param 1 (command specific, e.g. hold time [s] for NAV_WAYPOINT).
    pub param1: f32,
    /// Param 2 (command specific, e.g. acceptance radius [m] for NAV_WAYPOINT).
    pub param2: f32,
    /// Param 3 (command specific).
    pub param3: f32,
    /// Param 4 (command specific, e.g. yaw [deg] for NAV_WAYPOINT).
    pub param4: f32,
    /// Param 5: latitude [deg * 1e7], local x [m * 1e4], or a plain integer parameter.
    pub x: i32,
    /// Param 6: longitude [deg * 1e7], local y [m * 1e4], or a plain integer parameter.
    pub y: i32,
    /// Param 7: altitude / local z [m] (meaning set by `frame`), or a plain parameter.
    pub z: f32,
    /// Autocontinue flag as received (0: pause the mission after this item).
    pub autocontinue: u8,
}

impl MissionItem {
    /// An empty slot (NAV_WAYPOINT at the origin of the MISSION frame); never executed.
    pub const EMPTY: MissionItem = MissionItem {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame: MavFrame::MAV_FRAME_MISSION,
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x: 0,
        y: 0,
        z: 0.0,
        autocontinue: 1,
    };

    /// A NAV_WAYPOINT at a latitude/longitude and an altitude above home (frame 6), as MAVSDK
    /// and QGroundControl send it; hold time and acceptance radius 0 (vehicle defaults).
    pub fn waypoint_relative(lat_deg: f64, lon_deg: f64, rel_alt_m: f32) -> MissionItem {
        MissionItem {
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            x: degrees_to_e7(lat_deg).unwrap_or(i32::MAX),
            y: degrees_to_e7(lon_deg).unwrap_or(i32::MAX),
            z: rel_alt_m,
            ..MissionItem::EMPTY
        }
    }

    /// A command item without position (MISSION frame).
    pub fn command(command: MavCmd, params: [f32; 4]) -> MissionItem {
        MissionItem {
            command,
            frame: MavFrame::MAV_FRAME_MISSION,
            param1: params[0],
            param2: params[1],
            param3: params[2],
            param4: params[3],
            ..MissionItem::EMPTY
        }
    }

    /// The stored form of a received MISSION_ITEM_INT.
    pub fn from_item_int(m: &MISSION_ITEM_INT_DATA) -> MissionItem {
        MissionItem {
            command: m.command,
            frame: m.frame,
            param1: m.param1,
            param2: m.param2,
            param3: m.param3,
            param4: m.param4,
            x: m.x,
            y: m.y,
            z: m.z,
            autocontinue: m.autocontinue,
        }
    }

    /// The stored form of a received legacy MISSION_ITEM (x, y as floats: degrees for global
    /// frames, metres for local frames, raw values otherwise). Values that do not fit the
    /// integer encoding are refused with the matching INVALID_PARAM5_X / PARAM6_Y.
    pub fn from_item_float(m: &MISSION_ITEM_DATA) -> Result<MissionItem, MavMissionResult> {
        let scale = match FrameKind::of(m.frame) {
            FrameKind::GlobalAmsl | FrameKind::GlobalRelative => DEG_E7,
            FrameKind::LocalNed | FrameKind::LocalEnu => LOCAL_E4,
            FrameKind::Mission | FrameKind::Unsupported => 1.0,
        };
        let x = scaled_to_i32(m.x as f64, scale)
            .ok_or(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)?;
        let y = scaled_to_i32(m.y as f64, scale)
            .ok_or(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y)?;
        Ok(MissionItem {
            command: m.command,
            frame: m.frame,
            param1: m.param1,
            param2: m.param2,
            param3: m.param3,
            param4: m.param4,
            x,
            y,
            z: m.z,
            autocontinue: m.autocontinue,
        })
    }

    /// MISSION_ITEM_INT carrying this item as `seq`, addressed to the requester.
    pub fn to_item_int(
        &self,
        seq: u16,
        target_system: u8,
        target_component: u8,
        current: bool,
    ) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            param1: self.param1,
            param2: self.param2,
            param3: self.param3,
            param4: self.param4,
            x: self.x,
            y: self.y,
            z: self.z,
            seq,
            command: self.command,
            target_system,
            target_component,
            frame: self.frame,
            current: current as u8,
            autocontinue: self.autocontinue,
            ..Default::default()
        }
    }

    /// Legacy MISSION_ITEM carrying this item as `seq` (x, y unscaled back to degrees / metres).
    pub fn to_item_float(
        &self,
        seq: u16,
        target_system: u8,
        target_component: u8,
        current: bool,
    ) -> MISSION_ITEM_DATA {
        let scale = match FrameKind::of(self.frame) {
            FrameKind::GlobalAmsl | FrameKind::GlobalRelative => DEG_E7,
            FrameKind::LocalNed | FrameKind::LocalEnu => LOCAL_E4,
            FrameKind::Mission | FrameKind::Unsupported => 1.0,
        };
        MISSION_ITEM_DATA {
            param1: self.param1,
            param2: self.param2,
            param3: self.param3,
            param4: self.param4,
            x: (self.x as f64 / scale) as f32,
            y: (self.y as f64 / scale) as f32,
            z: self.z,
            seq,
            command: self.command,
            target_system,
            target_component,
            frame: self.frame,
            current: current as u8,
            autocontinue: self.autocontinue,
            ..Default::default()
        }
    }

    /// Latitude [deg] (global frames only; not range checked).
    pub fn lat_deg(&self) -> f64 {
        self.x as f64 / DEG_E7
    }

    /// Longitude [deg] (global frames only; not range checked).
    pub fn lon_deg(&self) -> f64 {
        self.y as f64 / DEG_E7
    }

    /// True when x and y are both zero in a global frame: by PX4's convention "use the
    /// current position" for TAKEOFF, LAND and LOITER items.
    pub fn horizontal_unset(&self) -> bool {
        FrameKind::of(self.frame).is_global() && self.x == 0 && self.y == 0
    }

    /// Height of z above the home water surface [m] (negative: depth), or None for frames
    /// without an altitude. NaN passes through (validation refuses it).
    pub fn up_m(&self, home: &GeoOrigin) -> Option<f32> {
        match FrameKind::of(self.frame) {
            FrameKind::GlobalAmsl => Some(self.z - home.alt_amsl_m),
            FrameKind::GlobalRelative | FrameKind::LocalEnu => Some(self.z),
            FrameKind::LocalNed => Some(ned_to_enu([0.0, 0.0, self.z])[2]),
            FrameKind::Mission | FrameKind::Unsupported => None,
        }
    }

    /// East and north of home [m] of x, y, or None for frames without a position.
    pub fn horizontal_enu_m(&self, home: &GeoOrigin) -> Option<[f32; 2]> {
        let local = |v: i32| (v as f64 / LOCAL_E4) as f32;
        match FrameKind::of(self.frame) {
            FrameKind::GlobalAmsl | FrameKind::GlobalRelative => {
                let enu = home.to_local_enu(self.lat_deg(), self.lon_deg(), home.alt_amsl_m);
                Some([enu[0], enu[1]])
            }
            FrameKind::LocalNed => {
                let enu = ned_to_enu([local(self.x), local(self.y), 0.0]);
                Some([enu[0], enu[1]])
            }
            FrameKind::LocalEnu => Some([local(self.x), local(self.y)]),
            FrameKind::Mission | FrameKind::Unsupported => None,
        }
    }

    /// Local ENU position [m] of x, y, z relative to home, or None for frames without one.
    pub fn position_enu_m(&self, home: &GeoOrigin) -> Option<[f32; 3]> {
        let h = self.horizontal_enu_m(home)?;
        let up = self.up_m(home)?;
        Some([h[0], h[1], up])
    }
}

/// Degrees -> degrees * 1e7 as i32, None if not finite or out of i32 range.
pub fn degrees_to_e7(deg: f64) -> Option<i32> {
    scaled_to_i32(deg, DEG_E7)
}

fn scaled_to_i32(v: f64, scale: f64) -> Option<i32> {
    let s = libm::round(v * scale);
    if s.is_finite() && s >= i32::MIN as f64 && s <= i32::MAX as f64 {
        Some(s as i32)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HOME: GeoOrigin = GeoOrigin {
        lat_deg: 38.867,
        lon_deg: 121.531,
        alt_amsl_m: 2.0,
    };

    #[test]
    fn test_item_int_round_trip_is_exact() {
        let m = MISSION_ITEM_INT_DATA {
            param1: 1.5,
            param2: f32::NAN,
            param4: -90.0,
            x: 388_670_123,
            y: 1_215_310_456,
            z: -3.25,
            seq: 4,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            autocontinue: 1,
            ..Default::default()
        };
        let back = MissionItem::from_item_int(&m).to_item_int(4, 0, 0, false);
        assert_eq!(back.x, m.x);
        assert_eq!(back.y, m.y);
        assert_eq!(back.z.to_bits(), m.z.to_bits());
        assert!(back.param2.is_nan());
        assert_eq!(back.command, m.command);
    }

    #[test]
    fn test_frames_decode_to_enu() {
        // Relative altitude: z is the height above the home surface directly.
        let wp = MissionItem::waypoint_relative(HOME.lat_deg, HOME.lon_deg, -4.0);
        assert_eq!(wp.position_enu_m(&HOME), Some([0.0, 0.0, -4.0]));
        // AMSL: 1 m AMSL with the surface at 2 m AMSL is 1 m deep.
        let amsl = MissionItem {
            frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            z: 1.0,
            ..wp
        };
        assert_eq!(amsl.up_m(&HOME), Some(-1.0));
        // LOCAL_NED: x north 10 m, y east 5 m, z down 2 m.
        let ned = MissionItem {
            frame: MavFrame::MAV_FRAME_LOCAL_NED,
            x: 100_000,
            y: 50_000,
            z: 2.0,
            ..wp
        };
        assert_eq!(ned.position_enu_m(&HOME), Some([5.0, 10.0, -2.0]));
        let enu = MissionItem {
            frame: MavFrame::MAV_FRAME_LOCAL_ENU,
            x: 100_000,
            y: 50_000,
            z: 2.0,
            ..wp
        };
        assert_eq!(enu.position_enu_m(&HOME), Some([10.0, 5.0, 2.0]));
        let cmd = MissionItem::command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, 2.0, -1.0, 0.0]);
        assert_eq!(cmd.position_enu_m(&HOME), None);
    }

    #[test]
    fn test_item_float_scales_and_refuses_overflow() {
        let m = MISSION_ITEM_DATA {
            x: 38.5,
            y: 121.25,
            z: 10.0,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            ..Default::default()
        };
        let item = MissionItem::from_item_float(&m).unwrap();
        assert_eq!(item.x, 385_000_000);
        assert_eq!(item.y, 1_212_500_000);
        let back = item.to_item_float(0, 1, 1, true);
        assert_eq!((back.x, back.y, back.current), (38.5, 121.25, 1));
        let bad = MISSION_ITEM_DATA { x: 400.0, ..m };
        assert_eq!(
            MissionItem::from_item_float(&bad),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        let nan = MISSION_ITEM_DATA { y: f32::NAN, ..m };
        assert_eq!(
            MissionItem::from_item_float(&nan),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y)
        );
    }
}
