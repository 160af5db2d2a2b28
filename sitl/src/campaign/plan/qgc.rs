//! The QGroundControl `.plan` reader, following gcs-scripts/README.md's "QGroundControl plans"
//! (the reference for every reader of plans for this vehicle) as `uauv.mission.load_plan` does:
//! the same items, the same refusals, errors naming the file and the item.

use std::collections::HashMap;

use anyhow::{bail, Context};
use mavlink::dialects::common::MavCmd;
use num_traits::FromPrimitive;
use serde_json::{Map, Value};

use super::values::{equals, list_or_empty, num, object_or_empty, opt, repr, text, truthy};
use super::{fence_rally, structure_scan, Home, Item};
use super::{
    DO_JUMP, FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT,
};

/// MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_ENU: positions in metres.
const LOCAL_FRAMES: [u8; 2] = [1, 4];

/// What a `.plan` file holds, as the vehicle is to be given it (mission.py's `Plan`).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Mission items, complex items expanded, DO_JUMP targets as sequence numbers.
    pub mission: Vec<Item>,
    /// Geofence items (None: the file has no geoFence, the vehicle's is left alone).
    pub fence: Option<Vec<Item>>,
    /// Rally points (None: the file has no rallyPoints).
    pub rally: Option<Vec<Item>>,
    /// plannedHomePosition (lat, lon, alt AMSL).
    pub home: Option<Home>,
    /// What was read but has no equivalent on this vehicle.
    pub notes: Vec<String>,
}

impl Plan {
    /// The items as text (`sitl campaign --print-plan`): `home LAT LON ALT` (or `home none`),
    /// per section `section NAME COUNT` (or `none` when the file has no such section) and its
    /// items as `item MISSION_TYPE SEQ COMMAND FRAME P1 P2 P3 P4 X Y Z AUTOCONTINUE` (numbers as
    /// uploaded: f32 parameters and z, int32 x and y), then `note TEXT` lines.
    pub fn listing(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        match self.home {
            Some((lat, lon, alt)) => writeln!(out, "home {lat} {lon} {alt}"),
            None => writeln!(out, "home none"),
        }
        .ok();
        let sections = [
            ("mission", Some(&self.mission)),
            ("fence", self.fence.as_ref()),
            ("rally", self.rally.as_ref()),
        ];
        for (name, items) in sections {
            let Some(items) = items else {
                writeln!(out, "section {name} none").ok();
                continue;
            };
            writeln!(out, "section {name} {}", items.len()).ok();
            for (seq, i) in items.iter().enumerate() {
                let [p1, p2, p3, p4] = i.params;
                writeln!(
                    out,
                    "item {} {seq} {} {} {p1} {p2} {p3} {p4} {} {} {} {}",
                    i.mission_type, i.command, i.frame, i.x, i.y, i.z, i.autocontinue
                )
                .ok();
            }
        }
        for n in &self.notes {
            writeln!(out, "note {n}").ok();
        }
        out
    }
}

/// A MAV_CMD's name without its prefix, as mission.py names it in messages.
fn cmd_name(cmd: u16) -> String {
    match MavCmd::from_u16(cmd) {
        Some(c) => format!("{c:?}").trim_start_matches("MAV_CMD_").to_string(),
        None => format!("command {cmd}"),
    }
}

/// `int(v)` of a whole-number field that must fit `T` (a command, a frame).
fn whole<T: TryFrom<i64>>(v: f64, what: &str) -> anyhow::Result<T> {
    let n = v.trunc();
    match T::try_from(n as i64) {
        Ok(t) if n.abs() < 9e18 => Ok(t),
        _ => bail!("{what}: {v} is out of range"),
    }
}

/// The frame an item is uploaded in: QGroundControl stores 3 / 0 / 10, the upload uses the _INT
/// twin with the same meaning.
fn int_twin(frame: u8) -> u8 {
    match frame {
        FRAME_GLOBAL_RELATIVE_ALT => FRAME_GLOBAL_RELATIVE_ALT_INT,
        FRAME_GLOBAL => FRAME_GLOBAL_INT,
        FRAME_GLOBAL_TERRAIN_ALT => FRAME_GLOBAL_TERRAIN_ALT_INT,
        f => f,
    }
}

fn position_frame(frame: u8) -> bool {
    super::global(frame) || LOCAL_FRAMES.contains(&frame)
}

/// One SimpleItem (`params` of 7, or the older `coordinate` + 4 params) and its doJumpId.
fn simple_item(
    origin: &str,
    place: &str,
    it: &Map<String, Value>,
) -> anyhow::Result<(Item, Option<i64>)> {
    for key in ["command", "frame"] {
        if !it.contains_key(key) {
            bail!("{origin}: {place} has no '{key}'");
        }
    }
    let cmd = num(it.get("command"), &format!("{origin}: {place} command"))?;
    let cmd: u16 = whole(cmd, &format!("{origin}: {place} command"))?;
    let frame = num(it.get("frame"), &format!("{origin}: {place} frame"))?;
    let frame: u8 = whole(frame, &format!("{origin}: {place} frame"))?;
    let what = format!("{origin}: {place} ({}, frame {frame})", cmd_name(cmd));
    let Some(Value::Array(params)) = it.get("params") else {
        bail!("{what} has no params list");
    };
    let p: Vec<Option<&Value>> = if let Some(coord) = it.get("coordinate") {
        // The older format: params 1-4, the position in "coordinate" [lat, lon, alt].
        let Some(c) = coord.as_array().filter(|c| c.len() == 3) else {
            bail!(
                "{what}: coordinate must be [lat, lon, alt], got {}",
                repr(Some(coord))
            );
        };
        (0..4)
            .map(|k| params.get(k))
            .chain(c.iter().map(Some))
            .collect()
    } else {
        if params.len() != 7 {
            bail!("{what}: params must have 7 entries, got {}", params.len());
        }
        params.iter().map(Some).collect()
    };
    let mut p1_4 = [0.0; 4];
    for (k, v) in p1_4.iter_mut().enumerate() {
        *v = opt(p[k], &format!("{what} param{}", k + 1))?;
    }
    let null = |v: Option<&Value>| matches!(v, None | Some(Value::Null));
    let (x, y, z) = (p[4], p[5], p[6]);
    let (x, y, z) = if position_frame(frame) {
        if null(x) || null(y) {
            bail!("{what}: latitude/longitude (x, y) is null");
        }
        if null(z) {
            let mode = it.get("AltitudeMode").map_or("?".into(), |m| text(Some(m)));
            bail!(
                "{what}: altitude is null. QGroundControl writes null when the altitude was to \
                 come from terrain data it did not have (AltitudeMode {mode}); set the altitude \
                 in QGroundControl and save the plan again"
            );
        }
        (
            num(x, &format!("{what} x"))?,
            num(y, &format!("{what} y"))?,
            num(z, &format!("{what} z"))?,
        )
    } else {
        // No position (the MISSION frame): x, y are whole parameters, z a float one.
        let zero_or = |v: Option<&Value>, k: u8| {
            if null(v) {
                Ok(0.0)
            } else {
                num(v, &format!("{what} param{k}"))
            }
        };
        (
            zero_or(x, 5)?,
            zero_or(y, 6)?,
            opt(z, &format!("{what} param7"))?,
        )
    };
    let mut item = Item::new(cmd, int_twin(frame), p1_4, x, y, z).with_context(|| what.clone())?;
    if it.contains_key("autoContinue") && !truthy(it.get("autoContinue")) {
        item.autocontinue = 0;
    }
    let jump_id = match it.get("doJumpId") {
        Some(Value::Number(n)) => n.as_f64().map(|v| v.trunc() as i64),
        Some(Value::Bool(b)) => Some(i64::from(*b)),
        _ => None,
    };
    Ok((item, jump_id))
}

/// A survey or corridor scan: the items QGroundControl expanded and stored with it.
fn transect_items(origin: &str, place: &str, it: &Map<String, Value>) -> anyhow::Result<Vec<Item>> {
    let kind = text(it.get("complexItemType"));
    let raw = object_or_empty(it, "TransectStyleComplexItem").and_then(|t| t.get("Items"));
    if !truthy(raw) {
        bail!(
            "{origin}: {place} ({kind}) has no expanded items (TransectStyleComplexItem.Items is \
             missing or empty); open the plan in QGroundControl and save it again"
        );
    }
    let Some(Value::Array(raw)) = raw else {
        bail!("{origin}: {place} ({kind}) TransectStyleComplexItem.Items is not a list");
    };
    let mut out = Vec::with_capacity(raw.len());
    for (j, sub) in raw.iter().enumerate() {
        let sub_type = sub.get("type");
        let (Some(obj), true) = (
            sub.as_object(),
            sub_type.and_then(Value::as_str) == Some("SimpleItem"),
        ) else {
            bail!(
                "{origin}: {place} ({kind}) item {j} is a {}, not a SimpleItem",
                text(sub_type)
            );
        };
        out.push(simple_item(origin, &format!("{place} ({kind}) item {j}"), obj)?.0);
    }
    Ok(out)
}

/// The plan in `text` (`origin` names it in errors), read as `mission.load_plan` reads it.
pub fn read_plan(text_: &str, origin: &str) -> anyhow::Result<Plan> {
    let doc: Value = serde_json::from_str(text_)
        .map_err(|e| anyhow::anyhow!("{origin}: cannot read the plan: {e}"))?;
    let Some(doc) = doc
        .as_object()
        .filter(|d| d.get("fileType").and_then(Value::as_str) == Some("Plan"))
    else {
        bail!(
            "{origin}: not a QGroundControl plan (fileType {})",
            repr(doc.get("fileType"))
        );
    };
    if !equals(doc.get("version"), 1.0) {
        bail!(
            "{origin}: plan version {} (1 is read)",
            repr(doc.get("version"))
        );
    }
    let Some(mission) = doc
        .get("mission")
        .and_then(Value::as_object)
        .filter(|m| equals(m.get("version"), 2.0))
    else {
        let v = doc.get("mission").and_then(|m| m.get("version"));
        bail!("{origin}: mission version {} (2 is read)", repr(v));
    };
    let Some(raw) = list_or_empty(mission, "items") else {
        bail!("{origin}: mission items is not a list");
    };
    let mut items: Vec<Item> = Vec::new();
    let mut jump_ids: HashMap<i64, usize> = HashMap::new();
    for (i, it) in raw.iter().enumerate() {
        let place = format!("item {i}");
        let Some(it) = it.as_object() else {
            bail!("{origin}: {place} is not an object");
        };
        match it.get("type").and_then(Value::as_str) {
            Some("SimpleItem") => {
                let (item, jump_id) = simple_item(origin, &place, it)?;
                if let Some(id) = jump_id {
                    // DO_JUMP targets are top-level simple items (as QGroundControl resolves them).
                    jump_ids.insert(id, items.len());
                }
                items.push(item);
            }
            Some("ComplexItem") => match it.get("complexItemType").and_then(Value::as_str) {
                Some("survey" | "CorridorScan") => {
                    items.extend(transect_items(origin, &place, it)?);
                }
                Some("StructureScan") => {
                    items.extend(structure_scan::items(origin, &place, it)?);
                }
                _ => bail!(
                    "{origin}: {place} is a {} complex item; read are survey, CorridorScan, \
                     StructureScan",
                    repr(it.get("complexItemType"))
                ),
            },
            _ => bail!(
                "{origin}: {place} has type {} (SimpleItem or ComplexItem)",
                repr(it.get("type"))
            ),
        }
    }
    for item in items.iter_mut().filter(|i| i.command == DO_JUMP) {
        let target = f64::from(item.params[0]);
        if !target.is_finite() {
            bail!("{origin}: DO_JUMP to doJumpId {target} (param1 must be a number)");
        }
        let target = target.trunc() as i64;
        let Some(seq) = jump_ids.get(&target) else {
            bail!("{origin}: DO_JUMP to unknown doJumpId {target}");
        };
        item.params[0] = *seq as f32;
    }
    if items.is_empty() {
        bail!("{origin}: the plan has no mission items");
    }
    let mut notes = Vec::new();
    let fence = match doc.get("geoFence") {
        Some(Value::Object(geo)) => Some(fence_rally::fence_items(origin, geo, &mut notes)?),
        _ => None,
    };
    let rally = match doc.get("rallyPoints") {
        Some(Value::Object(r)) => Some(fence_rally::rally_items(origin, r)?),
        _ => None,
    };
    let home = mission
        .get("plannedHomePosition")
        .and_then(Value::as_array)
        .and_then(|h| {
            let v: Vec<f64> = h.iter().filter_map(Value::as_f64).collect();
            (h.len() == 3 && v.len() == 3).then(|| (v[0], v[1], v[2] as f32))
        });
    Ok(Plan {
        mission: items,
        fence,
        rally,
        home,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAN: &str = include_str!("../../../../gcs-scripts/cross_surface.plan");

    fn plan(items: &str) -> String {
        format!(
            "{{\"fileType\": \"Plan\", \"version\": 1, \"mission\": {{\"version\": 2, \
             \"items\": [{items}]}}}}"
        )
    }

    #[test]
    fn the_bundled_plan_reads_as_mission_py_reads_it() {
        let p = read_plan(PLAN, "cross_surface.plan").unwrap();
        assert_eq!(p.home, Some((38.867, 121.531, 0.0)));
        let cmds: Vec<u16> = p.mission.iter().map(|i| i.command).collect();
        assert_eq!(cmds, [22, 16, 16, 16, 16, 21]);
        assert!(p
            .mission
            .iter()
            .all(|i| i.frame == 6 && i.autocontinue == 1));
        let i2 = p.mission[2];
        assert_eq!((i2.x, i2.y, i2.z), (388_670_808, 1_215_310_000, -2.0));
        assert!(p.mission[0].params[3].is_nan() && p.mission[0].params[0] == 0.0);
        // Empty sections: nothing to fence, no rally points, but both uploaded (cleared).
        assert_eq!((p.fence, p.rally), (Some(vec![]), Some(vec![])));
    }

    #[test]
    fn legacy_items_null_params_twins_and_jumps() {
        let text = plan(
            "{\"type\": \"SimpleItem\", \"command\": 16, \"frame\": 0, \"doJumpId\": 4, \
              \"params\": [1, null, 0, null], \"coordinate\": [47.5, 8.25, 20], \
              \"autoContinue\": false}, \
             {\"type\": \"SimpleItem\", \"command\": 177, \"frame\": 2, \
              \"params\": [4, 3, null, null, null, null, null]}, \
             {\"type\": \"SimpleItem\", \"command\": 16, \"frame\": 10, \
              \"params\": [0, 0, 0, 0, 47.5, 8.25, 5]}",
        );
        let p = read_plan(&text, "p").unwrap();
        let [wp, jump, terrain] = p.mission[..] else {
            panic!("{:?}", p.mission)
        };
        assert_eq!(
            (wp.frame, wp.x, wp.y, wp.z),
            (5, 475_000_000, 82_500_000, 20.0)
        );
        assert_eq!((wp.params[0], wp.autocontinue), (1.0, 0));
        assert!(wp.params[1].is_nan() && wp.params[3].is_nan());
        // DO_JUMP: doJumpId 4 is sequence 0; MISSION frame nulls: 0, 0, NaN.
        assert_eq!(
            (jump.params[0], jump.params[1], jump.x, jump.y),
            (0.0, 3.0, 0, 0)
        );
        assert!(jump.z.is_nan());
        assert_eq!(terrain.frame, 11);
        assert_eq!((p.fence, p.rally, p.home), (None, None, None));
    }

    #[test]
    fn bad_plans_are_refused_naming_the_file_and_item() {
        let simple = |params: &str| {
            plan(&format!(
                "{{\"type\": \"SimpleItem\", \"command\": 16, \"frame\": 3, \
                  \"AltitudeMode\": 3, \"params\": {params}}}"
            ))
        };
        for (text, why) in [
            ("{".to_string(), "p: cannot read the plan"),
            ("{\"fileType\": \"Mission\"}".into(), "p: not a QGroundControl plan (fileType 'Mission')"),
            ("{\"fileType\": \"Plan\", \"version\": 2}".into(), "p: plan version 2 (1 is read)"),
            (
                "{\"fileType\": \"Plan\", \"version\": 1, \"mission\": {}}".into(),
                "p: mission version None (2 is read)",
            ),
            (plan(""), "p: the plan has no mission items"),
            (
                plan("{\"type\": \"SimpleItem\", \"frame\": 3, \"params\": []}"),
                "p: item 0 has no 'command'",
            ),
            (simple("[0, 0, 0]"), "p: item 0 (NAV_WAYPOINT, frame 3): params must have 7 entries, got 3"),
            (
                simple("[0, 0, 0, 0, 47, 8, null]"),
                "p: item 0 (NAV_WAYPOINT, frame 3): altitude is null. QGroundControl writes null \
                 when the altitude was to come from terrain data it did not have (AltitudeMode 3)",
            ),
            (simple("[0, 0, 0, 0, null, 8, 1]"), "latitude/longitude (x, y) is null"),
            (simple("[0, 0, 0, \"a\", 1, 8, 1]"), "frame 3) param4: expected a number, got 'a'"),
            (
                plan("{\"type\": \"ComplexItem\", \"complexItemType\": \"fw_landing\"}"),
                "p: item 0 is a 'fw_landing' complex item; read are survey, CorridorScan, StructureScan",
            ),
            (
                plan("{\"type\": \"ComplexItem\", \"complexItemType\": \"survey\", \
                      \"TransectStyleComplexItem\": {\"Items\": []}}"),
                "p: item 0 (survey) has no expanded items",
            ),
            (plan("{\"type\": \"Other\"}"), "p: item 0 has type 'Other' (SimpleItem or ComplexItem)"),
            (
                plan("{\"type\": \"SimpleItem\", \"command\": 177, \"frame\": 2, \
                      \"params\": [9, 1, 0, 0, 0, 0, 0]}"),
                "p: DO_JUMP to unknown doJumpId 9",
            ),
        ] {
            let e = format!("{:#}", read_plan(&text, "p").unwrap_err());
            assert!(e.contains(why), "{text}:\n{e}");
        }
    }
}
