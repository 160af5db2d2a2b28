//! Mission bases: a QGroundControl `.plan` file or the `gcs-scripts` waypoint list, read into the
//! MISSION_ITEM_INT items a ground station uploads. The same file gives the same items as
//! `gcs-scripts/uauv/mission.py` (`read_plan`, `read_waypoint_list`) and `fly_mission.py`'s
//! additions (a NAV_TAKEOFF first when the first waypoint is in the air and there is none).

use anyhow::{bail, Context};
use serde_json::Value;

/// MAV_CMD_NAV_WAYPOINT.
pub const NAV_WAYPOINT: u16 = 16;
/// MAV_CMD_NAV_RETURN_TO_LAUNCH.
pub const NAV_RTL: u16 = 20;
/// MAV_CMD_NAV_LAND.
pub const NAV_LAND: u16 = 21;
/// MAV_CMD_NAV_TAKEOFF.
pub const NAV_TAKEOFF: u16 = 22;
/// MAV_CMD_NAV_DELAY.
const NAV_DELAY: u16 = 93;
/// MAV_CMD_DO_CHANGE_SPEED.
const DO_CHANGE_SPEED: u16 = 178;
/// MAV_CMD_DO_JUMP.
pub const DO_JUMP: u16 = 177;
/// MAV_FRAME_GLOBAL, MAV_FRAME_MISSION, MAV_FRAME_GLOBAL_RELATIVE_ALT and their _INT twins.
const FRAME_GLOBAL: u8 = 0;
const FRAME_MISSION: u8 = 2;
const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
const FRAME_GLOBAL_INT: u8 = 5;
const FRAME_GLOBAL_RELATIVE_ALT_INT: u8 = 6;
const FRAME_GLOBAL_TERRAIN_ALT: u8 = 10;
const FRAME_GLOBAL_TERRAIN_ALT_INT: u8 = 11;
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
}

/// Home: latitude, longitude [deg], surface altitude AMSL [m].
pub type Home = (f64, f64, f32);

/// A mission to fly: its items and where it is planned (home on the water surface).
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Items in upload order.
    pub items: Vec<Item>,
    /// Home on the water surface.
    pub home: Home,
}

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

/// Round half to even, as Python's `round` (mission.py's `int(round(lat * 1e7))`).
fn py_round(v: f64) -> i32 {
    v.round_ties_even() as i32
}

impl Item {
    /// An item from plan / list values (lat, lon in degrees in global frames), encoded as
    /// mission.py's `Item.encode` does.
    fn new(command: u16, frame: u8, params: [f64; 4], lat: f64, lon: f64, z: f64) -> Item {
        let (x, y) = if global(frame) {
            (py_round(lat * 1e7), py_round(lon * 1e7))
        } else {
            (py_round(lat), py_round(lon))
        };
        Item {
            command,
            frame,
            params: params.map(|p| p as f32),
            x,
            y,
            z: z as f32,
            autocontinue: 1,
        }
    }

    /// Whether x, y, z are a position (mission.py's NON_POSITION_COMMANDS are not).
    pub fn has_position(&self) -> bool {
        !matches!(
            self.command,
            DO_CHANGE_SPEED | DO_JUMP | NAV_DELAY | NAV_RTL
        )
    }
}

/// The items of a QGroundControl plan (JSON text; `origin` names it in errors), as
/// `mission.read_plan` reads them, and its plannedHomePosition.
pub fn read_plan(text: &str, origin: &str) -> anyhow::Result<(Vec<Item>, Option<Home>)> {
    let doc: Value =
        serde_json::from_str(text).with_context(|| format!("{origin}: not valid JSON"))?;
    if doc.get("fileType").and_then(Value::as_str) != Some("Plan") {
        bail!("{origin}: not a QGroundControl plan (fileType is not \"Plan\")");
    }
    let mission = doc.get("mission");
    let raw = mission
        .and_then(|m| m.get("items"))
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let mut items = Vec::new();
    let mut jump_ids = std::collections::BTreeMap::new();
    for (i, it) in raw.iter().enumerate() {
        let kind = it.get("type").and_then(Value::as_str).unwrap_or("");
        if kind != "SimpleItem" {
            bail!(
                "{origin}: item {i} is a {kind}; only SimpleItem is supported (save the plan after \
                 QGC has converted complex items)"
            );
        }
        let Some(command) = it.get("command").and_then(Value::as_u64) else {
            bail!("{origin}: item {i} has no command");
        };
        let frame = it
            .get("frame")
            .and_then(Value::as_u64)
            .unwrap_or(u64::from(FRAME_GLOBAL_RELATIVE_ALT));
        let (Ok(command), Ok(frame)) = (u16::try_from(command), u8::try_from(frame)) else {
            bail!("{origin}: item {i}: command or frame out of range");
        };
        // QGC stores frame 3/0 in plans; upload uses the _INT twin with the same meaning.
        let frame = match frame {
            FRAME_GLOBAL_RELATIVE_ALT => FRAME_GLOBAL_RELATIVE_ALT_INT,
            FRAME_GLOBAL => FRAME_GLOBAL_INT,
            f => f,
        };
        let p: Vec<Option<f64>> = it
            .get("params")
            .and_then(Value::as_array)
            .map(|a| a.iter().map(Value::as_f64).collect())
            .unwrap_or_default();
        let at = |k: usize| p.get(k).copied().flatten();
        let nan = |k: usize| at(k).unwrap_or(f64::NAN);
        let zero = |k: usize| at(k).unwrap_or(0.0);
        if let Some(id) = it.get("doJumpId").and_then(Value::as_i64) {
            jump_ids.insert(id, items.len());
        }
        let mut item = Item::new(
            command,
            frame,
            [nan(0), nan(1), nan(2), nan(3)],
            zero(4),
            zero(5),
            zero(6),
        );
        if it.get("autoContinue").and_then(Value::as_bool) == Some(false) {
            item.autocontinue = 0;
        }
        items.push(item);
    }
    for item in items.iter_mut().filter(|i| i.command == DO_JUMP) {
        let target = item.params[0] as i64;
        let Some(seq) = jump_ids.get(&target) else {
            bail!("{origin}: DO_JUMP to unknown doJumpId {target}");
        };
        item.params[0] = *seq as f32;
    }
    if items.is_empty() {
        bail!("{origin}: the plan has no mission items");
    }
    let home = mission
        .and_then(|m| m.get("plannedHomePosition"))
        .and_then(Value::as_array)
        .and_then(|h| {
            let v: Vec<f64> = h.iter().filter_map(Value::as_f64).collect();
            (v.len() == 3).then(|| (v[0], v[1], v[2] as f32))
        });
    Ok((items, home))
}

/// lat/lon of a point `north_m`, `east_m` from home (flat earth, as the firmware and mission.py).
fn offset_to_latlon(home: (f64, f64), north_m: f64, east_m: f64) -> (f64, f64) {
    let lat = home.0 + (north_m / EARTH_RADIUS_M).to_degrees();
    let lon = home.1 + (east_m / (EARTH_RADIUS_M * home.0.to_radians().cos())).to_degrees();
    (lat, lon)
}

fn waypoint(lat: f64, lon: f64, alt: f64, hold_s: f64) -> Item {
    Item::new(
        NAV_WAYPOINT,
        FRAME_GLOBAL_RELATIVE_ALT_INT,
        [hold_s, 0.0, 0.0, f64::NAN],
        lat,
        lon,
        alt,
    )
}

/// The items of a waypoint list (mission.py's `read_waypoint_list`): one waypoint per line,
/// `north_m, east_m, alt_m[, hold_s]` from `home`, or `lat, lon, alt[, hold]` after a `latlon`
/// line (`offsets` switches back); `land` and `rtl` lines add those items; `#` comments.
pub fn read_waypoint_list(text: &str, origin: &str, home: (f64, f64)) -> anyhow::Result<Vec<Item>> {
    let mut items = Vec::new();
    let mut latlon = false;
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        match line.to_lowercase().as_str() {
            "latlon" => latlon = true,
            "offsets" => latlon = false,
            "land" => items.push(Item::new(
                NAV_LAND,
                FRAME_GLOBAL_RELATIVE_ALT_INT,
                [0.0, 0.0, 0.0, f64::NAN],
                0.0,
                0.0,
                0.0,
            )),
            "rtl" => items.push(Item::new(NAV_RTL, FRAME_MISSION, [0.0; 4], 0.0, 0.0, 0.0)),
            _ => {
                let nums = line
                    .replace(',', " ")
                    .split_whitespace()
                    .map(str::parse::<f64>)
                    .collect::<Result<Vec<f64>, _>>()
                    .map_err(|_| {
                        anyhow::anyhow!("{origin}:{}: expected numbers, got {raw:?}", n + 1)
                    })?;
                if !(3..=4).contains(&nums.len()) {
                    bail!(
                        "{origin}:{}: expected 3 or 4 numbers (x, y, alt[, hold]), got {}",
                        n + 1,
                        nums.len()
                    );
                }
                if !nums.iter().all(|v| v.is_finite()) {
                    bail!("{origin}:{}: numbers must be finite", n + 1);
                }
                let hold = nums.get(3).copied().unwrap_or(0.0);
                let (lat, lon) = if latlon {
                    (nums[0], nums[1])
                } else {
                    offset_to_latlon(home, nums[0], nums[1])
                };
                items.push(waypoint(lat, lon, nums[2], hold));
            }
        }
    }
    if items.is_empty() {
        bail!("{origin}: no waypoints");
    }
    Ok(items)
}

/// fly_mission.py's addition: a NAV_TAKEOFF to the first position item's altitude, at home,
/// when that item is in the air and the mission has no takeoff (the vehicle starts floating).
pub fn with_takeoff(mut items: Vec<Item>, home: (f64, f64)) -> Vec<Item> {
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
                ),
            );
        }
    }
    items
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
            let north = (lat - lat0).to_radians() * EARTH_RADIUS_M;
            let east = (lon - lon0).to_radians() * EARTH_RADIUS_M * lat0.to_radians().cos();
            out.push([east, north, f64::from(it.z)]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAN: &str = include_str!("../../../gcs-scripts/cross_surface.plan");

    #[test]
    fn the_bundled_plan_reads_as_mission_py_reads_it() {
        let (items, home) = read_plan(PLAN, "cross_surface.plan").unwrap();
        assert_eq!(home, Some((38.867, 121.531, 0.0)));
        let cmds: Vec<u16> = items.iter().map(|i| i.command).collect();
        assert_eq!(cmds, [22, 16, 16, 16, 16, 21]);
        assert!(items.iter().all(|i| i.frame == 6 && i.autocontinue == 1));
        assert_eq!(
            (items[2].x, items[2].y, items[2].z),
            (388_670_808, 1_215_310_000, -2.0)
        );
        assert!(items[0].params[3].is_nan() && items[0].params[0] == 0.0);
        // Ends with a landing; already has a takeoff.
        let m = Mission {
            items: with_takeoff(items.clone(), (38.867, 121.531)),
            home: (38.867, 121.531, 0.0),
        };
        assert_eq!(m.items.len(), items.len()); // nothing added (NaN params: no ==)
        assert!(m.ends_itself());
        let p = m.path_enu_m();
        assert!((p[3][1] - 8.999).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn bad_plans_are_refused() {
        for (text, why) in [
            ("{", "not valid JSON"),
            ("{\"fileType\": \"Mission\"}", "not a QGroundControl plan"),
            (
                "{\"fileType\": \"Plan\", \"mission\": {\"items\": []}}",
                "no mission items",
            ),
            (
                "{\"fileType\": \"Plan\", \"mission\": {\"items\": [{\"type\": \"ComplexItem\"}]}}",
                "only SimpleItem",
            ),
            (
                "{\"fileType\": \"Plan\", \"mission\": {\"items\": [{\"type\": \"SimpleItem\", \
                 \"command\": 177, \"params\": [9, 1]}]}}",
                "unknown doJumpId 9",
            ),
        ] {
            let e = read_plan(text, "p").unwrap_err().to_string();
            assert!(e.contains(why), "{text}: {e}");
        }
    }

    #[test]
    fn waypoint_lists_read_as_mission_py_reads_them() {
        let home = (38.867, 121.531);
        let items = read_waypoint_list(
            "# dive\n0, 0, 2\n10 0 -2 5\nlatlon\n38.8671,121.531,1\nland\n",
            "w",
            home,
        )
        .unwrap();
        assert_eq!(items.len(), 4);
        // 10 m north: 10 / R in degrees.
        let lat = 38.867 + (10.0f64 / 6_378_137.0).to_degrees();
        assert_eq!(items[1].x, (lat * 1e7).round_ties_even() as i32);
        assert_eq!((items[1].params[0], items[1].z), (5.0, -2.0));
        assert_eq!(items[2].x, 388_671_000);
        assert_eq!(items[3].command, NAV_LAND);
        let with = with_takeoff(items, home);
        assert_eq!((with[0].command, with[0].z), (NAV_TAKEOFF, 2.0));
        assert!(read_waypoint_list("1 2\n", "w", home)
            .unwrap_err()
            .to_string()
            .contains("w:1: expected 3 or 4"));
        assert!(read_waypoint_list("# nothing\n", "w", home).is_err());
    }
}
