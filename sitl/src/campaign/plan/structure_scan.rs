//! A StructureScan complex item (version 3): QGroundControl stores no items for it and generates
//! them at upload (`StructureScanComplexItem::appendMissionItems`); so does mission.py
//! (`_structure_scan_items`, `_offset_polygon`), and this is a port of it, step for step.

use anyhow::bail;
use mavlink::dialects::common::MavCmd;
use serde_json::{Map, Value};

use super::values::{equals, num, object_or_empty, repr, truthy};
use super::{latlon_to_offset, offset_to_latlon, Item};
use super::{FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_MISSION, NAV_WAYPOINT};

const DO_SET_ROI_WPNEXT_OFFSET: u16 = MavCmd::MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET as u16;
const DO_SET_ROI_NONE: u16 = MavCmd::MAV_CMD_DO_SET_ROI_NONE as u16;
const DO_SET_CAM_TRIGG_DIST: u16 = MavCmd::MAV_CMD_DO_SET_CAM_TRIGG_DIST as u16;

/// QGroundControl's `QGCMapPolygon::offset`: each edge moved `distance_m` to its left (outward for
/// the clockwise polygons QGC draws), new vertices where neighbouring offset edges meet, on the
/// tangent plane at the first vertex. `what` names the item in errors.
fn offset_polygon(
    poly: &[(f64, f64)],
    distance_m: f64,
    what: &str,
) -> anyhow::Result<Vec<(f64, f64)>> {
    let origin = poly[0];
    // (east, north) of each vertex.
    let pts: Vec<(f64, f64)> = poly
        .iter()
        .map(|&(lat, lon)| {
            let (n, e) = latlon_to_offset(origin, lat, lon);
            (e, n)
        })
        .collect();
    let mut edges = Vec::with_capacity(pts.len());
    for (i, a) in pts.iter().enumerate() {
        let b = pts[(i + 1) % pts.len()];
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let length = dx.hypot(dy);
        if length == 0.0 {
            bail!("{what}: structure scan polygon has two equal vertices ({i})");
        }
        let (ox, oy) = (-dy / length * distance_m, dx / length * distance_m);
        edges.push(((a.0 + ox, a.1 + oy), (b.0 + ox, b.1 + oy)));
    }
    let mut out = Vec::with_capacity(edges.len());
    for (i, cur) in edges.iter().enumerate() {
        let prev_i = (i + edges.len() - 1) % edges.len();
        let ((x1, y1), (x2, y2)) = edges[prev_i];
        let ((x3, y3), (x4, y4)) = *cur;
        let den = (x1 - x2) * (y3 - y4) - (y1 - y2) * (x3 - x4);
        if den.abs() < 1e-12 {
            bail!("{what}: structure scan polygon edges {prev_i} and {i} are parallel");
        }
        let t = ((x1 - x3) * (y3 - y4) - (y1 - y3) * (x3 - x4)) / den;
        let (e, n) = (x1 + t * (x2 - x1), y1 + t * (y2 - y1));
        out.push(offset_to_latlon(origin, n, e));
    }
    Ok(out)
}

/// The items of the StructureScan `it` at `place` of `origin`.
pub fn items(origin: &str, place: &str, it: &Map<String, Value>) -> anyhow::Result<Vec<Item>> {
    let what = format!("{origin}: {place} (StructureScan)");
    if !equals(it.get("version"), 3.0) {
        bail!(
            "{what}: version {}; only version 3 is read",
            repr(it.get("version"))
        );
    }
    let missing = |key: &str| anyhow::anyhow!("{what}: missing or bad field ('{key}')");
    let poly = it
        .get("polygon")
        .and_then(Value::as_array)
        .and_then(|vs| {
            vs.iter()
                .map(|v| Some((v.get(0)?.as_f64()?, v.get(1)?.as_f64()?)))
                .collect::<Option<Vec<_>>>()
        })
        .ok_or_else(|| missing("polygon"))?;
    let cam = object_or_empty(it, "CameraCalc");
    let cam_field = |key: &str| -> anyhow::Result<f64> {
        let v = cam.and_then(|c| c.get(key)).ok_or_else(|| missing(key))?;
        num(Some(v), &format!("{what} {key}"))
    };
    let field = |key: &str| -> anyhow::Result<f64> {
        let v = it.get(key).ok_or_else(|| missing(key))?;
        num(Some(v), &format!("{what} {key}"))
    };
    let dist = cam_field("DistanceToSurface")?;
    let frontal = cam_field("AdjustedFootprintFrontal")?;
    let side = cam_field("AdjustedFootprintSide")?;
    let layers = field("Layers")?.trunc();
    let entrance = field("EntranceAltitude")?;
    let bottom = field("ScanBottomAlt")?;
    let height = field("StructureHeight")?;
    let pitch = field("GimbalPitch")?;
    let from_top = truthy(Some(
        it.get("StartFromTop")
            .ok_or_else(|| missing("StartFromTop"))?,
    ));
    if poly.len() < 3 || layers < 1.0 {
        bail!("{what}: needs a polygon of 3+ vertices and 1+ layers");
    }
    // More than a MISSION_COUNT can carry is refused here rather than generated.
    if layers * (poly.len() as f64 + 2.0) + 4.0 > f64::from(u16::MAX) {
        bail!(
            "{what}: {layers} layers of {} vertices are more items than a mission can hold",
            poly.len()
        );
    }
    let flight = offset_polygon(&poly, dist, &what)?;
    let nan = f64::NAN;
    let wp = |v: (f64, f64), alt: f64| {
        Item::new(
            NAV_WAYPOINT,
            FRAME_GLOBAL_RELATIVE_ALT_INT,
            [0.0, 0.0, 0.0, nan],
            v.0,
            v.1,
            alt,
        )
    };
    let cam_trigger = |distance: f64, start: f64| {
        Item::new(
            DO_SET_CAM_TRIGG_DIST,
            FRAME_MISSION,
            [distance, 0.0, start, 0.0],
            0.0,
            0.0,
            0.0,
        )
    };
    let mut items = vec![
        wp(flight[0], entrance)?,
        // Point the camera at the structure: pitch, roll 0, yaw offset 90 deg.
        Item::new(
            DO_SET_ROI_WPNEXT_OFFSET,
            FRAME_MISSION,
            [0.0; 4],
            pitch,
            0.0,
            90.0,
        )?,
    ];
    let half = frontal / 2.0;
    let mut alt = if from_top {
        height - half
    } else {
        bottom + half
    };
    for _ in 0..layers as u64 {
        for k in 0..=flight.len() {
            items.push(wp(flight[k % flight.len()], alt)?);
            if k == 0 {
                items.push(cam_trigger(side, 1.0)?);
            }
        }
        items.push(cam_trigger(0.0, 0.0)?);
        alt += if from_top { -2.0 * half } else { 2.0 * half };
    }
    items.push(Item::new(
        DO_SET_ROI_NONE,
        FRAME_MISSION,
        [0.0; 4],
        0.0,
        0.0,
        0.0,
    )?);
    items.push(wp(flight[0], entrance)?);
    Ok(items)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A square of side 20 m (clockwise from the south-west corner, as QGC draws it), moved out
    /// by 5 m, two layers from the bottom.
    fn scan() -> Map<String, Value> {
        let (lat0, lon0) = (47.0, 8.0);
        let c = |n: f64, e: f64| {
            let (lat, lon) = offset_to_latlon((lat0, lon0), n, e);
            json!([lat, lon])
        };
        json!({
            "version": 3, "Layers": 2, "EntranceAltitude": 30, "ScanBottomAlt": 10,
            "StructureHeight": 40, "GimbalPitch": 12.6, "StartFromTop": false,
            "CameraCalc": {"DistanceToSurface": 5, "AdjustedFootprintFrontal": 4,
                           "AdjustedFootprintSide": 3},
            "polygon": [c(0.0, 0.0), c(20.0, 0.0), c(20.0, 20.0), c(0.0, 20.0)],
        })
        .as_object()
        .unwrap()
        .clone()
    }

    #[test]
    fn a_square_scan_flies_its_outset_square_layer_by_layer() {
        let items = items("p", "item 1", &scan()).unwrap();
        // Entrance, ROI, 2 x (5 waypoints, 2 triggers), ROI none, exit.
        assert_eq!(items.len(), 2 + 2 * 7 + 2);
        let cmds: Vec<u16> = items.iter().map(|i| i.command).collect();
        assert_eq!(&cmds[..5], [16, 196, 16, 206, 16]);
        assert_eq!(&cmds[items.len() - 3..], [206, 197, 16]);
        // The first vertex moved out by 5 m on both edges: (-5, -5) m from the corner.
        let (n, e) = latlon_to_offset(
            (47.0, 8.0),
            f64::from(items[0].x) * 1e-7,
            f64::from(items[0].y) * 1e-7,
        );
        assert!((n + 5.0).abs() < 0.02 && (e + 5.0).abs() < 0.02, "{n} {e}");
        assert_eq!((items[0].z, items[2].z, items[9].z), (30.0, 12.0, 16.0));
        // The ROI's pitch is param5, a whole number on the wire as mission.py encodes it.
        assert_eq!((items[1].x, items[1].z), (13, 90.0));
        assert_eq!(items[3].params, [3.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn bad_scans_are_refused_naming_the_item_and_field() {
        for (edit, why) in [
            (
                json!({"version": 2}),
                "p: item 1 (StructureScan): version 2; only version 3",
            ),
            (
                json!({"Layers": 0}),
                "needs a polygon of 3+ vertices and 1+ layers",
            ),
            (
                json!({"GimbalPitch": null}),
                "(StructureScan) GimbalPitch: expected a number, got None",
            ),
            (
                json!({"CameraCalc": {}}),
                "missing or bad field ('DistanceToSurface')",
            ),
            (
                json!({"polygon": [[47, 8], [47, 8], [47.1, 8]]}),
                "two equal vertices (0)",
            ),
            (
                json!({"polygon": [[47, 8], [47.1, 8], [47.2, 8]]}),
                "are parallel",
            ),
        ] {
            let mut s = scan();
            s.extend(edit.as_object().unwrap().clone());
            let e = items("p", "item 1", &s).unwrap_err().to_string();
            assert!(e.contains(why), "{edit}: {e}");
        }
        let mut s = scan();
        s.remove("StartFromTop");
        let e = items("p", "item 1", &s).unwrap_err().to_string();
        assert!(e.contains("missing or bad field ('StartFromTop')"), "{e}");
    }
}
