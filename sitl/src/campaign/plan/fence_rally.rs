//! A plan's `geoFence` and `rallyPoints` as QGroundControl uploads them (mission.py's
//! `_fence_items`, `_rally_items`): fence vertices and circles (MAV_MISSION_TYPE_FENCE), rally
//! points (MAV_MISSION_TYPE_RALLY).

use anyhow::bail;
use mavlink::dialects::common::MavCmd;
use serde_json::{Map, Value};

use super::values::{equals, list_or_empty, num, object_or_empty, repr, truthy};
use super::{Item, FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT_INT};
use super::{MISSION_TYPE_FENCE, MISSION_TYPE_RALLY};

const FENCE_POLYGON_INCLUSION: u16 = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION as u16;
const FENCE_POLYGON_EXCLUSION: u16 = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION as u16;
const FENCE_CIRCLE_INCLUSION: u16 = MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION as u16;
const FENCE_CIRCLE_EXCLUSION: u16 = MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION as u16;
const RALLY_POINT: u16 = MavCmd::MAV_CMD_NAV_RALLY_POINT as u16;

/// One fence item at `v` ([lat, lon]): frame GLOBAL, altitude 0, param1 `p1`.
fn vertex(origin: &str, cmd: u16, p1: f64, v: Option<&Value>, what: &str) -> anyhow::Result<Item> {
    let pair = v
        .and_then(Value::as_array)
        .filter(|a| a.len() >= 2 && !a[0].is_null() && !a[1].is_null());
    let Some(pair) = pair else {
        bail!("{origin}: {what}: vertex {} is not [lat, lon]", repr(v));
    };
    let what = format!("{origin}: {what}");
    let (lat, lon) = (num(pair.first(), &what)?, num(pair.get(1), &what)?);
    let mut item = Item::new(cmd, FRAME_GLOBAL, [p1, 0.0, 0.0, 0.0], lat, lon, 0.0)?;
    item.autocontinue = 0;
    item.mission_type = MISSION_TYPE_FENCE;
    Ok(item)
}

/// One polygon's vertex items (3 or more, param1 the count).
fn polygon(
    origin: &str,
    cmd: u16,
    poly: Option<&[Value]>,
    what: &str,
) -> anyhow::Result<Vec<Item>> {
    let Some(poly) = poly else {
        bail!("{origin}: {what} is not a list of [lat, lon]");
    };
    if poly.len() < 3 {
        bail!("{origin}: {what} has {} vertices (3 or more)", poly.len());
    }
    let n = poly.len() as f64;
    poly.iter()
        .map(|v| vertex(origin, cmd, n, Some(v), what))
        .collect()
}

/// A shape's `inclusion` (true when not given).
fn inclusion(shape: &Map<String, Value>) -> bool {
    !shape.contains_key("inclusion") || truthy(shape.get("inclusion"))
}

/// The `geoFence` section: version 2 polygons (vertices consecutive, param1 the count) then
/// circles (param1 the radius); version 1's single polygon is an inclusion one. `breachReturn`
/// is not uploaded and goes to `notes`.
pub fn fence_items(
    origin: &str,
    geo: &Map<String, Value>,
    notes: &mut Vec<String>,
) -> anyhow::Result<Vec<Item>> {
    let version = geo.get("version");
    if equals(version, 1.0) {
        let poly = list_or_empty(geo, "polygon");
        if poly.is_some_and(<[Value]>::is_empty) {
            return Ok(Vec::new());
        }
        // QGroundControl itself drops version 1 fences; this reader keeps the polygon.
        return polygon(origin, FENCE_POLYGON_INCLUSION, poly, "geoFence polygon");
    }
    if !equals(version, 2.0) {
        bail!(
            "{origin}: geoFence version {} (1 or 2 are read)",
            repr(version)
        );
    }
    let mut out = Vec::new();
    let Some(polygons) = list_or_empty(geo, "polygons") else {
        bail!("{origin}: geoFence polygons is not a list");
    };
    for (i, pg) in polygons.iter().enumerate() {
        let what = format!("geoFence polygon {i}");
        let Some(pg) = pg.as_object() else {
            bail!("{origin}: {what} is not an object");
        };
        let cmd = if inclusion(pg) {
            FENCE_POLYGON_INCLUSION
        } else {
            FENCE_POLYGON_EXCLUSION
        };
        out.extend(polygon(origin, cmd, list_or_empty(pg, "polygon"), &what)?);
    }
    let Some(circles) = list_or_empty(geo, "circles") else {
        bail!("{origin}: geoFence circles is not a list");
    };
    for (i, c) in circles.iter().enumerate() {
        let what = format!("geoFence circle {i}");
        let Some(c) = c.as_object() else {
            bail!("{origin}: {what} is not an object");
        };
        let circle = object_or_empty(c, "circle");
        let radius = circle.and_then(|o| o.get("radius"));
        let r = match radius {
            None | Some(Value::Null) => f64::NAN,
            _ => num(radius, &format!("{origin}: {what}"))?,
        };
        if r.is_nan() || r <= 0.0 {
            bail!("{origin}: {what} radius {}", repr(radius));
        }
        let cmd = if inclusion(c) {
            FENCE_CIRCLE_INCLUSION
        } else {
            FENCE_CIRCLE_EXCLUSION
        };
        out.push(vertex(
            origin,
            cmd,
            r,
            circle.and_then(|o| o.get("center")),
            &what,
        )?);
    }
    if truthy(geo.get("breachReturn")) {
        notes.push(format!(
            "geoFence breachReturn {} not uploaded: this vehicle returns to the nearest rally \
             point or home",
            repr(geo.get("breachReturn"))
        ));
    }
    Ok(out)
}

/// The `rallyPoints` section: each [lat, lon, alt] a NAV_RALLY_POINT at a relative altitude.
pub fn rally_items(origin: &str, rally: &Map<String, Value>) -> anyhow::Result<Vec<Item>> {
    let Some(points) = list_or_empty(rally, "points") else {
        bail!("{origin}: rallyPoints points is not a list");
    };
    let mut out = Vec::with_capacity(points.len());
    for (i, pt) in points.iter().enumerate() {
        let what = format!("{origin}: rally point {i}");
        let Some(p) = pt.as_array().filter(|p| p.len() == 3) else {
            bail!("{what}: expected [lat, lon, alt], got {}", repr(Some(pt)));
        };
        if p[2].is_null() {
            bail!("{what}: altitude is null");
        }
        let (lat, lon, alt) = (
            num(p.first(), &what)?,
            num(p.get(1), &what)?,
            num(p.get(2), &what)?,
        );
        let mut item = Item::new(
            RALLY_POINT,
            FRAME_GLOBAL_RELATIVE_ALT_INT,
            [0.0; 4],
            lat,
            lon,
            alt,
        )?;
        item.autocontinue = 0;
        item.mission_type = MISSION_TYPE_RALLY;
        out.push(item);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn obj(v: Value) -> Map<String, Value> {
        v.as_object().unwrap().clone()
    }

    #[test]
    fn polygons_then_circles_and_rally_points() {
        let mut notes = Vec::new();
        let geo = obj(json!({
            "version": 2, "breachReturn": [47.0, 8.0, 10],
            "polygons": [
                {"polygon": [[47.0, 8.0], [47.001, 8.0], [47.001, 8.001]]},
                {"inclusion": false, "polygon": [[47.0, 8.0], [47.0005, 8.0], [47.0005, 8.0005]]}],
            "circles": [{"inclusion": false, "circle": {"center": [47.0002, 8.0003], "radius": 7.5}}],
        }));
        let f = fence_items("p", &geo, &mut notes).unwrap();
        let cmds: Vec<u16> = f.iter().map(|i| i.command).collect();
        assert_eq!(cmds, [5001, 5001, 5001, 5002, 5002, 5002, 5004]);
        assert!(f
            .iter()
            .all(|i| i.frame == 0 && i.mission_type == 1 && i.autocontinue == 0));
        assert_eq!((f[0].params[0], f[6].params[0]), (3.0, 7.5));
        assert_eq!((f[6].x, f[6].y, f[6].z), (470_002_000, 80_003_000, 0.0));
        assert_eq!(notes.len(), 1);
        assert!(
            notes[0].contains("breachReturn [47.0, 8.0, 10] not uploaded"),
            "{notes:?}"
        );
        let v1 = obj(json!({"version": 1, "polygon": [[47.0, 8.0], [47.1, 8.0], [47.1, 8.1]]}));
        let f = fence_items("p", &v1, &mut notes).unwrap();
        assert!(f.len() == 3 && f.iter().all(|i| i.command == 5001));
        assert_eq!(
            fence_items("p", &obj(json!({"version": 1})), &mut notes).unwrap(),
            []
        );
        let r = rally_items("p", &obj(json!({"points": [[47.0, 8.0, -2.5]]}))).unwrap();
        assert_eq!(
            (r[0].command, r[0].frame, r[0].mission_type, r[0].z),
            (5100, 6, 2, -2.5)
        );
    }

    #[test]
    fn bad_fences_and_rally_points_are_refused_by_name() {
        let mut notes = Vec::new();
        for (geo, why) in [
            (
                json!({"version": 3}),
                "p: geoFence version 3 (1 or 2 are read)",
            ),
            (
                json!({"version": 1, "polygon": [[47, 8]]}),
                "p: geoFence polygon has 1 vertices",
            ),
            (
                json!({"version": 2, "polygons": [{"polygon": [[47, 8], [47, 9]]}]}),
                "p: geoFence polygon 0 has 2 vertices (3 or more)",
            ),
            (
                json!({"version": 2, "circles": [{"circle": {"center": [47, 8], "radius": 0}}]}),
                "p: geoFence circle 0 radius 0",
            ),
            (
                json!({"version": 2, "circles": [{"circle": {"radius": 5}}]}),
                "p: geoFence circle 0: vertex None is not [lat, lon]",
            ),
        ] {
            let e = fence_items("p", &obj(geo.clone()), &mut notes)
                .unwrap_err()
                .to_string();
            assert!(e.contains(why), "{geo}: {e}");
        }
        for (pts, why) in [
            (json!([[47, 8, null]]), "p: rally point 0: altitude is null"),
            (
                json!([[47, 8]]),
                "p: rally point 0: expected [lat, lon, alt], got [47, 8]",
            ),
        ] {
            let e = rally_items("p", &obj(json!({"points": pts})))
                .unwrap_err()
                .to_string();
            assert!(e.contains(why), "{e}");
        }
    }
}
