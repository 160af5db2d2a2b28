//! Mission items in the two forms the store keeps: [`MissionItem`], exactly as MISSION_ITEM_INT
//! carried it (given back bit for bit when a ground station downloads the mission), and
//! [`NavItem`], the same item decoded into local ENU metres from the origin, heights above the
//! home water surface and ENU headings: what validation and the sequencer read. The link layer
//! decodes one into the other once, at upload (`link::mission_item`); nothing in `mission/`
//! reads the uploaded item's coordinates.

use mavlink::dialects::common::{MavCmd, MavFrame};

/// One mission item as uploaded: the defining fields of MISSION_ITEM_INT (no addressing, no
/// seq), kept for downloads and the mission checksum only.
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
}

/// One mission item as the vehicle flies it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavItem {
    /// The command (MAV_CMD).
    pub command: MavCmd,
    /// Param 1: hold / loiter time [s] (NaN: none), delay [s], speed type, jump target.
    pub param1: f32,
    /// Param 2: acceptance radius [m] (0 or NaN: the default), speed [m/s], jump repeat count.
    pub param2: f32,
    /// Heading of a NAV_WAYPOINT (paper ENU yaw, from east counter-clockwise) [rad]; None when
    /// not set (or not a waypoint).
    pub yaw_rad: Option<f32>,
    /// Where x, y, z point.
    pub place: Place,
    /// False: pause the mission after this item.
    pub autocontinue: bool,
}

/// What an item's x, y, z are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Place {
    /// A frame this vehicle does not fly (body, terrain, offset ...): refused at upload.
    UnsupportedFrame,
    /// No position (the MISSION frame): x, y, z are plain parameters.
    NoPosition,
    /// A position.
    At(Location),
}

/// A decoded position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Location {
    /// East and north of the origin [m], or which coordinate is out of range.
    pub horizontal_enu_m: Result<[f32; 2], BadCoordinate>,
    /// Height above the home water surface [m] (negative: depth). NaN passes through
    /// (validation refuses it).
    pub up_m: f32,
    /// Given as x = y = 0 in a global frame: by PX4's convention "where the vehicle is" for
    /// TAKEOFF, LAND and LOITER_TIME items (for others a real, far away, place).
    pub horizontal_unset: bool,
}

/// A latitude or longitude out of range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BadCoordinate {
    /// Latitude (x) beyond +-90 degrees.
    Latitude,
    /// Longitude (y) beyond +-180 degrees.
    Longitude,
}

impl NavItem {
    /// The decoded [`MissionItem::EMPTY`].
    pub const EMPTY: NavItem = NavItem {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        param1: 0.0,
        param2: 0.0,
        yaw_rad: None,
        place: Place::NoPosition,
        autocontinue: true,
    };

    /// The position, if the item has one.
    pub fn location(&self) -> Option<&Location> {
        match &self.place {
            Place::At(l) => Some(l),
            Place::UnsupportedFrame | Place::NoPosition => None,
        }
    }

    /// Height above the home water surface [m] (negative: depth), or None without a position.
    pub fn up_m(&self) -> Option<f32> {
        self.location().map(|l| l.up_m)
    }

    /// East and north of the origin [m], or None without a (valid) position.
    pub fn horizontal_enu_m(&self) -> Option<[f32; 2]> {
        self.location().and_then(|l| l.horizontal_enu_m.ok())
    }

    /// Local ENU position [m] from the origin, or None without a (valid) position.
    pub fn position_enu_m(&self) -> Option<[f32; 3]> {
        let h = self.horizontal_enu_m()?;
        Some([h[0], h[1], self.up_m()?])
    }

    /// See [`Location::horizontal_unset`]; false without a position.
    pub fn horizontal_unset(&self) -> bool {
        self.location().is_some_and(|l| l.horizontal_unset)
    }
}

/// A stored item: as uploaded, for downloads, and as decoded, for flying.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StoredItem {
    /// As uploaded.
    pub uploaded: MissionItem,
    /// As flown.
    pub nav: NavItem,
}

impl StoredItem {
    /// An empty slot.
    pub const EMPTY: StoredItem = StoredItem {
        uploaded: MissionItem::EMPTY,
        nav: NavItem::EMPTY,
    };
}

/// Decoded items for the tests of `mission/` (which never see MAVLink coordinates).
#[cfg(test)]
pub(crate) mod test_items {
    use super::*;

    /// A NAV_WAYPOINT at local ENU `e`, `n`, `up` [m], hold time 0, default radius, no yaw.
    pub fn waypoint(e: f32, n: f32, up: f32) -> NavItem {
        at(MavCmd::MAV_CMD_NAV_WAYPOINT, [e, n, up])
    }

    /// `command` at local ENU `p` [m] (given, not unset).
    pub fn at(command: MavCmd, p: [f32; 3]) -> NavItem {
        NavItem {
            command,
            place: Place::At(Location {
                horizontal_enu_m: Ok([p[0], p[1]]),
                up_m: p[2],
                horizontal_unset: false,
            }),
            ..NavItem::EMPTY
        }
    }

    /// `command` at height `up` [m] with x = y = 0 in a global frame ("here").
    pub fn here(command: MavCmd, up: f32) -> NavItem {
        let mut item = at(command, [0.0, 0.0, up]);
        if let Place::At(l) = &mut item.place {
            // Where latitude/longitude 0/0 really is: far from any home.
            l.horizontal_enu_m = Ok([-5.0e6, -4.0e6]);
            l.horizontal_unset = true;
        }
        item
    }

    /// A command without position (MISSION frame) with params 1 and 2.
    pub fn command(command: MavCmd, param1: f32, param2: f32) -> NavItem {
        NavItem {
            command,
            param1,
            param2,
            ..NavItem::EMPTY
        }
    }

    /// Stored with an uploaded form that differs per item (for the checksum).
    pub fn stored(nav: NavItem) -> StoredItem {
        let up_bits = nav.up_m().unwrap_or(0.0);
        StoredItem {
            uploaded: MissionItem {
                command: nav.command,
                param1: nav.param1,
                param2: nav.param2,
                z: up_bits,
                ..MissionItem::EMPTY
            },
            nav,
        }
    }

    /// [`stored`] of each item.
    pub fn stored_all(items: &[NavItem]) -> std::vec::Vec<StoredItem> {
        items.iter().copied().map(stored).collect()
    }
}
