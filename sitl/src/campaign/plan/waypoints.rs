//! The `gcs-scripts` waypoint list (mission.py's `read_waypoint_list`).

use anyhow::{bail, Context};

use super::{offset_to_latlon, Item, FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_MISSION, NAV_LAND};
use super::{NAV_RTL, NAV_WAYPOINT};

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
        let here = [0.0, 0.0, 0.0, f64::NAN];
        match line.to_lowercase().as_str() {
            "latlon" => latlon = true,
            "offsets" => latlon = false,
            "land" => items.push(Item::new(
                NAV_LAND,
                FRAME_GLOBAL_RELATIVE_ALT_INT,
                here,
                0.0,
                0.0,
                0.0,
            )?),
            "rtl" => items.push(Item::new(NAV_RTL, FRAME_MISSION, [0.0; 4], 0.0, 0.0, 0.0)?),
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
                let item = Item::new(
                    NAV_WAYPOINT,
                    FRAME_GLOBAL_RELATIVE_ALT_INT,
                    [hold, 0.0, 0.0, f64::NAN],
                    lat,
                    lon,
                    nums[2],
                );
                items.push(item.with_context(|| format!("{origin}:{}", n + 1))?);
            }
        }
    }
    if items.is_empty() {
        bail!("{origin}: no waypoints");
    }
    Ok(items)
}

#[cfg(test)]
mod tests {
    use super::super::{with_takeoff, NAV_TAKEOFF};
    use super::*;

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
        let with = with_takeoff(items, home).unwrap();
        assert_eq!((with[0].command, with[0].z), (NAV_TAKEOFF, 2.0));
        assert!(read_waypoint_list("1 2\n", "w", home)
            .unwrap_err()
            .to_string()
            .contains("w:1: expected 3 or 4"));
        assert!(read_waypoint_list("# nothing\n", "w", home).is_err());
        let e = read_waypoint_list("latlon\n500 0 1\n", "w", home).unwrap_err();
        assert!(
            format!("{e:#}").contains("w:2: x, y = 500, 0 do not fit"),
            "{e:#}"
        );
    }
}
