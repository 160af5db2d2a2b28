//! Mission bases: a QGroundControl `.plan` file or the `gcs-scripts` waypoint list, read into the
//! MISSION_ITEM_INT items a ground station uploads. The same file gives the same items as
//! `gcs-scripts/uauv/mission.py` (`load_plan`, `read_waypoint_list`; the rules of plans are
//! gcs-scripts/README.md's "QGroundControl plans") and `fly_mission.py`'s additions (a
//! NAV_TAKEOFF first when the first waypoint is in the air and there is none).
//!
//! - [`qgc`]: the `.plan` reader (the file, SimpleItems, survey and corridor scans, DO_JUMP);
//! - [`structure_scan`]: a StructureScan's items, generated as QGroundControl does;
//! - [`fence_rally`]: the plan's geofence and rally points;
//! - [`waypoints`]: the waypoint list; [`values`]: JSON values read as mission.py reads them.

pub mod fence_rally;
pub mod qgc;
pub mod structure_scan;
pub mod values;
pub mod waypoints;

pub use qgc::{read_plan, Plan};
pub use waypoints::read_waypoint_list;

use anyhow::bail;
use mavlink::dialects::common::MavCmd;

/// The MAV_CMDs the readers and the ground station name.
pub const NAV_WAYPOINT: u16 = MavCmd::MAV_CMD_NAV_WAYPOINT as u16;
pub const NAV_RTL: u16 = MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH as u16;
pub const NAV_LAND: u16 = MavCmd::MAV_CMD_NAV_LAND as u16;
pub const NAV_TAKEOFF: u16 = MavCmd::MAV_CMD_NAV_TAKEOFF as u16;
const NAV_DELAY: u16 = MavCmd::MAV_CMD_NAV_DELAY as u16;
const DO_CHANGE_SPEED: u16 = MavCmd::MAV_CMD_DO_CHANGE_SPEED as u16;
pub const DO_JUMP: u16 = MavCmd::MAV_CMD_DO_JUMP as u16;
/// MAV_FRAME_GLOBAL, MAV_FRAME_MISSION, MAV_FRAME_GLOBAL_RELATIVE_ALT and their _INT twins.
pub const FRAME_GLOBAL: u8 = 0;
pub const FRAME_MISSION: u8 = 2;
pub const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
pub const FRAME_GLOBAL_INT: u8 = 5;
pub const FRAME_GLOBAL_RELATIVE_ALT_INT: u8 = 6;
pub const FRAME_GLOBAL_TERRAIN_ALT: u8 = 10;
pub const FRAME_GLOBAL_TERRAIN_ALT_INT: u8 = 11;
/// MAV_MISSION_TYPE of the three plans a vehicle stores.
pub const MISSION_TYPE_MISSION: u8 = 0;
pub const MISSION_TYPE_FENCE: u8 = 1;
pub const MISSION_TYPE_RALLY: u8 = 2;
/// Flat-earth radius of the firmware's frames (and mission.py) [m].
const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// One MISSION_ITEM_INT as uploaded (x, y are 1e7 degrees in global frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Item {
    /// MAV_CMD.
    pub command: u16,
    /// MAV_FRAME.
    pub frame: u8,
    /// param1..param4 (NaN = not set).
    pub params: [f32; 4],
    /// Latitude [1e-7 deg] (or a raw integer in other frames).
    pub x: i32,
    /// Longitude [1e-7 deg].
    pub y: i32,
    /// Altitude [m] (relative frames: above the surface; negative = depth).
    pub z: f32,
    /// Continue to the next item.
    pub autocontinue: u8,
    /// MAV_MISSION_TYPE: [`MISSION_TYPE_MISSION`], [`MISSION_TYPE_FENCE`] or
    /// [`MISSION_TYPE_RALLY`].
    pub mission_type: u8,
}

/// Home: latitude, longitude [deg], surface altitude AMSL [m].
pub type Home = (f64, f64, f32);

/// A mission to fly: its items, the plan's geofence and rally items (None: the base has no such
/// section, nothing is uploaded) and where it is planned (home on the water surface).
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Items in upload order.
    pub items: Vec<Item>,
    /// Geofence items (MAV_MISSION_TYPE_FENCE), uploaded before the mission.
    pub fence: Option<Vec<Item>>,
    /// Rally points (MAV_MISSION_TYPE_RALLY), uploaded before the mission.
    pub rally: Option<Vec<Item>>,
    /// Home on the water surface.
    pub home: Home,
}

/// Frames whose x, y are latitude and longitude (1e7-scaled on the wire).
fn global(frame: u8) -> bool {
    matches!(
        frame,
        FRAME_GLOBAL
            | FRAME_GLOBAL_RELATIVE_ALT
            | FRAME_GLOBAL_INT
            | FRAME_GLOBAL_RELATIVE_ALT_INT
            | FRAME_GLOBAL_TERRAIN_ALT
            | FRAME_GLOBAL_TERRAIN_ALT_INT
    )
}

/// `int(round(v))` as mission.py's `Item.encode` computes it (Python rounds half to even), or
/// None when it does not fit the int32 of MISSION_ITEM_INT.
fn py_round(v: f64) -> Option<i32> {
    let r = v.round_ties_even();
    (r >= f64::from(i32::MIN) && r <= f64::from(i32::MAX)).then_some(r as i32)
}

impl Item {
    /// A mission item from plan / list values (lat, lon in degrees in global frames), encoded
    /// as mission.py's `Item.encode` does; an error when x or y does not fit MISSION_ITEM_INT.
    pub fn new(
        command: u16,
        frame: u8,
        params: [f64; 4],
        lat: f64,
        lon: f64,
        z: f64,
    ) -> anyhow::Result<Item> {
        let scale = if global(frame) { 1e7 } else { 1.0 };
        let (Some(x), Some(y)) = (py_round(lat * scale), py_round(lon * scale)) else {
            bail!("x, y = {lat}, {lon} do not fit MISSION_ITEM_INT");
        };
        Ok(Item {
            command,
            frame,
            params: params.map(|p| p as f32),
            x,
            y,
            z: z as f32,
            autocontinue: 1,
            mission_type: MISSION_TYPE_MISSION,
        })
    }

    /// Whether x, y, z are a position (mission.py's `has_position`: not the MISSION frame, not
    /// one of its NON_POSITION_COMMANDS).
    pub fn has_position(&self) -> bool {
        self.frame != FRAME_MISSION
            && !matches!(
                self.command,
                DO_CHANGE_SPEED | DO_JUMP | NAV_DELAY | NAV_RTL
            )
    }
}

/// lat/lon of a point `north_m`, `east_m` from home (flat earth, as the firmware and mission.py).
fn offset_to_latlon(home: (f64, f64), north_m: f64, east_m: f64) -> (f64, f64) {
    let lat = home.0 + (north_m / EARTH_RADIUS_M).to_degrees();
    let lon = home.1 + (east_m / (EARTH_RADIUS_M * home.0.to_radians().cos())).to_degrees();
    (lat, lon)
}

/// (north_m, east_m) of `lat`, `lon` from home (mission.py's `latlon_to_offset`).
fn latlon_to_offset(home: (f64, f64), lat: f64, lon: f64) -> (f64, f64) {
    let north = (lat - home.0).to_radians() * EARTH_RADIUS_M;
    let east = (lon - home.1).to_radians() * EARTH_RADIUS_M * home.0.to_radians().cos();
    (north, east)
}

/// fly_mission.py's addition: a NAV_TAKEOFF to the first position item's altitude, at home,
/// when that item is in the air and the mission has no takeoff (the vehicle starts floating).
pub fn with_takeoff(mut items: Vec<Item>, home: (f64, f64)) -> anyhow::Result<Vec<Item>> {
    let has_takeoff = items.iter().any(|i| i.command == NAV_TAKEOFF);
    if let Some(first) = items.iter().find(|i| i.has_position()).copied() {
        if !has_takeoff && first.z > 0.0 {
            items.insert(
                0,
                Item::new(
                    NAV_TAKEOFF,
                    FRAME_GLOBAL_RELATIVE_ALT_INT,
                    [0.0, 0.0, 0.0, f64::NAN],
                    home.0,
                    home.1,
                    f64::from(first.z),
                )?,
            );
        }
    }
    Ok(items)
}

impl Mission {
    /// Whether the mission ends by itself on the surface (a last NAV_LAND or RTL); otherwise the
    /// ground station lands the vehicle after it completes, as fly_mission.py does.
    pub fn ends_itself(&self) -> bool {
        self.items
            .last()
            .is_some_and(|i| matches!(i.command, NAV_LAND | NAV_RTL))
    }

    /// The waypoints' ENU positions relative to home (position items in global frames), for
    /// the plots' reference path; starts at home.
    pub fn path_enu_m(&self) -> Vec<[f64; 3]> {
        let (lat0, lon0, _) = self.home;
        let mut out = vec![[0.0, 0.0, 0.0]];
        for it in self
            .items
            .iter()
            .filter(|i| i.has_position() && global(i.frame))
        {
            let (lat, lon) = (f64::from(it.x) * 1e-7, f64::from(it.y) * 1e-7);
            let (lat, lon) = if it.x == 0 && it.y == 0 {
                (lat0, lon0) // "here"
            } else {
                (lat, lon)
            };
            let (north, east) = latlon_to_offset((lat0, lon0), lat, lon);
            out.push([east, north, f64::from(it.z)]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAN: &str = include_str!("../../../../gcs-scripts/cross_surface.plan");

    #[test]
    fn the_bundled_mission_needs_no_takeoff_and_ends_itself() {
        let plan = read_plan(PLAN, "cross_surface.plan").unwrap();
        let home = (38.867, 121.531);
        let m = Mission {
            items: with_takeoff(plan.mission.clone(), home).unwrap(),
            fence: plan.fence,
            rally: plan.rally,
            home: (home.0, home.1, 0.0),
        };
        // Nothing added (NaN params: compare lengths, not items).
        assert_eq!(m.items.len(), plan.mission.len());
        assert!(m.ends_itself());
        let p = m.path_enu_m();
        assert!((p[3][1] - 8.999).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn items_in_the_mission_frame_are_no_position_for_the_takeoff() {
        // A first item in the MISSION frame (a structure scan's ROI carries 90 in z) does not
        // set the takeoff altitude: the first waypoint does, as fly_mission.py reads it.
        let roi = Item::new(196, FRAME_MISSION, [0.0; 4], 13.0, 0.0, 90.0).unwrap();
        let wp = Item::new(16, 6, [0.0; 4], 47.0, 8.0, 4.0).unwrap();
        let items = with_takeoff(vec![roi, wp], (47.0, 8.0)).unwrap();
        assert_eq!((items[0].command, items[0].z), (NAV_TAKEOFF, 4.0));
        assert!(!roi.has_position() && wp.has_position());
        assert!(Item::new(16, 6, [0.0; 4], 250.0, 8.0, 1.0).is_err());
        assert_eq!(Item::new(16, 2, [0.0; 4], 2.5, 3.5, 0.0).unwrap().x, 2);
    }
}
