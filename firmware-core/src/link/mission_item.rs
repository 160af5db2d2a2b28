//! Mission items on the wire: MISSION_ITEM_INT (and the legacy MISSION_ITEM) to and from the
//! stored [`MissionItem`], and its decoding into the [`NavItem`] the vehicle flies, once, at
//! upload: latitude/longitude through the local tangent plane around the origin, LOCAL_NED to
//! ENU, AMSL to heights above the home surface, MAVLink yaw to the paper's (through
//! [`crate::frames`]).

// MISSION_ITEM and the *_INT global frames are deprecated in MAVLink, yet QGroundControl,
// MAVSDK and pymavlink scripts still send them; they must be understood.
#![allow(deprecated)]

use crate::frames::{ned_to_enu, yaw_ned_to_enu, GeoOrigin};
use crate::mission::{BadCoordinate, Location, MissionItem, NavItem, Place, StoredItem};
use crate::number::heading_ok;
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

    /// Scale of x and y in MISSION_ITEM_INT relative to MISSION_ITEM's floats.
    fn xy_scale(self) -> f64 {
        match self {
            FrameKind::GlobalAmsl | FrameKind::GlobalRelative => DEG_E7,
            FrameKind::LocalNed | FrameKind::LocalEnu => LOCAL_E4,
            FrameKind::Mission | FrameKind::Unsupported => 1.0,
        }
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
    let scale = FrameKind::of(m.frame).xy_scale();
    let x =
        scaled_to_i32(m.x as f64, scale).ok_or(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)?;
    let y =
        scaled_to_i32(m.y as f64, scale).ok_or(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y)?;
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

/// MISSION_ITEM_INT carrying `item` as `seq`, addressed to the requester.
pub fn to_item_int(
    item: &MissionItem,
    seq: u16,
    target_system: u8,
    target_component: u8,
    current: bool,
) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        param1: item.param1,
        param2: item.param2,
        param3: item.param3,
        param4: item.param4,
        x: item.x,
        y: item.y,
        z: item.z,
        seq,
        command: item.command,
        target_system,
        target_component,
        frame: item.frame,
        current: current as u8,
        autocontinue: item.autocontinue,
        ..Default::default()
    }
}

/// Legacy MISSION_ITEM carrying `item` as `seq` (x, y unscaled back to degrees / metres).
pub fn to_item_float(
    item: &MissionItem,
    seq: u16,
    target_system: u8,
    target_component: u8,
    current: bool,
) -> MISSION_ITEM_DATA {
    let int = to_item_int(item, seq, target_system, target_component, current);
    let scale = FrameKind::of(item.frame).xy_scale();
    MISSION_ITEM_DATA {
        param1: int.param1,
        param2: int.param2,
        param3: int.param3,
        param4: int.param4,
        x: (int.x as f64 / scale) as f32,
        y: (int.y as f64 / scale) as f32,
        z: int.z,
        seq,
        command: int.command,
        target_system,
        target_component,
        frame: int.frame,
        current: int.current,
        autocontinue: int.autocontinue,
        ..Default::default()
    }
}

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

/// A command item without position (MISSION frame) with params 1-4.
pub fn command_item(command: MavCmd, params: [f32; 4]) -> MissionItem {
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

/// `item` as flown, positions relative to `origin` (the boot home on the surface).
pub fn decode(item: &MissionItem, origin: &GeoOrigin) -> NavItem {
    let kind = FrameKind::of(item.frame);
    let local = |v: i32| (v as f64 / LOCAL_E4) as f32;
    let place = match kind {
        FrameKind::Unsupported => Place::UnsupportedFrame,
        FrameKind::Mission => Place::NoPosition,
        FrameKind::GlobalAmsl | FrameKind::GlobalRelative => {
            let (lat_deg, lon_deg) = (item.x as f64 / DEG_E7, item.y as f64 / DEG_E7);
            let horizontal_enu_m = if !(-90.0..=90.0).contains(&lat_deg) {
                Err(BadCoordinate::Latitude)
            } else if !(-180.0..=180.0).contains(&lon_deg) {
                Err(BadCoordinate::Longitude)
            } else {
                let enu = origin.to_local_enu(lat_deg, lon_deg, origin.alt_amsl_m);
                Ok([enu[0], enu[1]])
            };
            Place::At(Location {
                horizontal_enu_m,
                up_m: if kind == FrameKind::GlobalAmsl {
                    item.z - origin.alt_amsl_m
                } else {
                    item.z
                },
                horizontal_unset: item.x == 0 && item.y == 0,
            })
        }
        FrameKind::LocalNed => {
            let enu = ned_to_enu([local(item.x), local(item.y), item.z]);
            Place::At(Location {
                horizontal_enu_m: Ok([enu[0], enu[1]]),
                up_m: enu[2],
                horizontal_unset: false,
            })
        }
        FrameKind::LocalEnu => Place::At(Location {
            horizontal_enu_m: Ok([local(item.x), local(item.y)]),
            up_m: item.z,
            horizontal_unset: false,
        }),
    };
    // NAV_WAYPOINT param4: yaw [deg], NED (from north, clockwise); NaN: not set. A value that
    // is no heading (+-Inf, beyond a turn) decodes as +Inf, which upload validation refuses.
    let yaw_rad =
        (item.command == MavCmd::MAV_CMD_NAV_WAYPOINT && !item.param4.is_nan()).then(|| {
            let rad = item.param4.to_radians();
            if heading_ok(rad) {
                yaw_ned_to_enu(rad)
            } else {
                f32::INFINITY
            }
        });
    NavItem {
        command: item.command,
        param1: item.param1,
        param2: item.param2,
        yaw_rad,
        place,
        autocontinue: item.autocontinue != 0,
    }
}

/// `item` kept as uploaded and as flown.
pub fn stored(item: &MissionItem, origin: &GeoOrigin) -> StoredItem {
    StoredItem {
        uploaded: *item,
        nav: decode(item, origin),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::validate::validate_item;
    use crate::mission::MissionLimits;

    const HOME: GeoOrigin = crate::frames::test_origin(2.0);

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
        let back = to_item_int(&from_item_int(&m), 4, 0, 0, false);
        assert_eq!(back.x, m.x);
        assert_eq!(back.y, m.y);
        assert_eq!(back.z.to_bits(), m.z.to_bits());
        assert!(back.param2.is_nan());
        assert_eq!(back.command, m.command);
    }

    #[test]
    fn test_frames_decode_to_enu() {
        let pos = |item: &MissionItem| decode(item, &HOME).position_enu_m();
        // Relative altitude: z is the height above the home surface directly.
        let wp = waypoint_relative(HOME.lat_deg, HOME.lon_deg, -4.0);
        assert_eq!(pos(&wp), Some([0.0, 0.0, -4.0]));
        // AMSL: 1 m AMSL with the surface at 2 m AMSL is 1 m deep.
        let amsl = MissionItem {
            frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            z: 1.0,
            ..wp
        };
        assert_eq!(decode(&amsl, &HOME).up_m(), Some(-1.0));
        // LOCAL_NED: x north 10 m, y east 5 m, z down 2 m.
        let ned = MissionItem {
            frame: MavFrame::MAV_FRAME_LOCAL_NED,
            x: 100_000,
            y: 50_000,
            z: 2.0,
            ..wp
        };
        assert_eq!(pos(&ned), Some([5.0, 10.0, -2.0]));
        let enu = MissionItem {
            frame: MavFrame::MAV_FRAME_LOCAL_ENU,
            x: 100_000,
            y: 50_000,
            z: 2.0,
            ..wp
        };
        assert_eq!(pos(&enu), Some([10.0, 5.0, 2.0]));
        let cmd = command_item(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, 2.0, -1.0, 0.0]);
        assert_eq!(pos(&cmd), None);
        assert_eq!(decode(&cmd, &HOME).place, Place::NoPosition);
        let body = MissionItem {
            frame: MavFrame::MAV_FRAME_BODY_FRD,
            ..wp
        };
        assert_eq!(decode(&body, &HOME).place, Place::UnsupportedFrame);
        // Latitude/longitude 0/0 in a global frame: "here" for the commands that allow it.
        let zero = MissionItem { x: 0, y: 0, ..wp };
        assert!(decode(&zero, &HOME).horizontal_unset());
        assert!(!decode(&wp, &HOME).horizontal_unset());
        // Everything else is carried over as is.
        let d = decode(
            &MissionItem {
                autocontinue: 0,
                param1: 3.0,
                ..wp
            },
            &HOME,
        );
        assert_eq!(
            (d.command, d.param1, d.autocontinue),
            (wp.command, 3.0, false)
        );
    }

    #[test]
    fn test_waypoint_yaw_converted_to_enu() {
        let mut w = waypoint_relative(HOME.lat_deg, HOME.lon_deg, 1.0);
        w.param4 = 90.0; // MAVLink heading east
        let yaw = decode(&w, &HOME).yaw_rad.unwrap();
        assert!(libm::fabsf(yaw) < 1e-6, "east is ENU yaw 0, got {yaw}");
        w.param4 = f32::NAN;
        assert_eq!(decode(&w, &HOME).yaw_rad, None);
        // Only a waypoint's param4 is a heading.
        let loiter = MissionItem {
            command: MavCmd::MAV_CMD_NAV_LOITER_TIME,
            param4: 90.0,
            ..w
        };
        assert_eq!(decode(&loiter, &HOME).yaw_rad, None);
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
        let item = from_item_float(&m).unwrap();
        assert_eq!(item.x, 385_000_000);
        assert_eq!(item.y, 1_212_500_000);
        let back = to_item_float(&item, 0, 1, 1, true);
        assert_eq!((back.x, back.y, back.current), (38.5, 121.25, 1));
        let bad = MISSION_ITEM_DATA { x: 400.0, ..m };
        assert_eq!(
            from_item_float(&bad),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        let nan = MISSION_ITEM_DATA { y: f32::NAN, ..m };
        assert_eq!(
            from_item_float(&nan),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y)
        );
    }

    /// What upload validation says of a MAVLink item (6 m depth limit, 30 m ceiling).
    fn check_at(item: MissionItem, home: &GeoOrigin) -> Result<(), MavMissionResult> {
        let limits = MissionLimits {
            max_depth_m: 6.0,
            ceiling_m: 30.0,
            ..MissionLimits::default()
        };
        validate_item(&decode(&item, home), 0, 1, &limits)
    }

    const SEA_LEVEL: GeoOrigin = crate::frames::test_origin(0.0);

    fn check(item: MissionItem) -> Result<(), MavMissionResult> {
        check_at(item, &SEA_LEVEL)
    }

    /// A relative-altitude waypoint `dn_m` north and `de_m` east of home.
    fn wp(dn_m: f64, de_m: f64, up_m: f32) -> MissionItem {
        let (lat, lon, _) = SEA_LEVEL.to_global([de_m as f32, dn_m as f32, 0.0]);
        waypoint_relative(lat, lon, up_m)
    }

    /// NaN, +Inf, -Inf, 1e38, -1e38, 0, -0, a denormal: the letters of the table below.
    const SPECIAL: [f32; 8] = crate::number::SPECIAL_VALUES;

    #[test]
    fn test_special_values_in_every_float_field_of_the_items_flown() {
        use MavCmd as C;
        let w = wp(1.0, 1.0, 2.0);
        let speed = command_item(C::MAV_CMD_DO_CHANGE_SPEED, [1.0, 2.0, -1.0, 0.0]);
        let delay = command_item(C::MAV_CMD_NAV_DELAY, [5.0, -1.0, -1.0, -1.0]);
        let takeoff = MissionItem {
            command: C::MAV_CMD_NAV_TAKEOFF,
            x: 0,
            y: 0,
            ..w
        };
        let loiter = MissionItem {
            command: C::MAV_CMD_NAV_LOITER_TIME,
            ..w
        };
        type Set = fn(&mut MissionItem, f32);
        // (item, field, setter, A accepted / 1, 2, 4, 7 refused as INVALID_PARAMn)
        let rows: [(&str, MissionItem, Set, &str); 9] = [
            // hold time [s]: NaN none; a day at most; a denormal is no time.
            ("wp hold", w, |m, v| m.param1 = v, "A1111AAA"),
            // acceptance radius [m]: NaN / 0 default; within MIS_MAX_DIST.
            ("wp radius", w, |m, v| m.param2 = v, "A2222AAA"),
            // yaw [deg]: NaN not set; within a turn.
            ("wp yaw", w, |m, v| m.param4 = v, "A4444AAA"),
            // z: required; within MIS_MAX_DEPTH / MIS_CEILING.
            ("wp z", w, |m, v| m.z = v, "77777AAA"),
            ("loiter time", loiter, |m, v| m.param1 = v, "A1111AAA"),
            // takeoff altitude: at least 0.5 m.
            ("takeoff z", takeoff, |m, v| m.z = v, "77777777"),
            // speed type 0/1; speed NaN no change, else 0.05 .. 20 m/s.
            ("speed type", speed, |m, v| m.param1 = v, "11111AA1"),
            ("speed", speed, |m, v| m.param2 = v, "A2222222"),
            // delay [s]: 0 .. a day, or -1.
            ("delay", delay, |m, v| m.param1 = v, "11111AAA"),
        ];
        let mut bad = std::vec::Vec::new();
        for (name, item, set, expect) in rows.iter() {
            assert_eq!(expect.len(), SPECIAL.len(), "{name}");
            for (v, e) in SPECIAL.iter().zip(expect.chars()) {
                let mut m = *item;
                set(&mut m, *v);
                let want = match e {
                    'A' => Ok(()),
                    '1' => Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1),
                    '2' => Err(MavMissionResult::MAV_MISSION_INVALID_PARAM2),
                    '4' => Err(MavMissionResult::MAV_MISSION_INVALID_PARAM4),
                    _ => Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7),
                };
                let got = check(m);
                if got != want {
                    bad.push(std::format!("{name} = {v:?}: {got:?}, expected {want:?}"));
                }
            }
        }
        assert!(bad.is_empty(), "{bad:#?}");
    }

    #[test]
    fn test_validated_altitude_per_frame() {
        assert_eq!(check(wp(10.0, 5.0, -6.0)), Ok(()));
        assert_eq!(
            check(wp(0.0, 0.0, -6.5)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        // AMSL frame: the surface is at home altitude.
        let home2 = GeoOrigin {
            alt_amsl_m: 100.0,
            ..SEA_LEVEL
        };
        let deep = MissionItem {
            frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            z: 93.0,
            ..wp(0.0, 0.0, 0.0)
        };
        assert_eq!(
            check_at(deep, &home2),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        let ok = MissionItem { z: 95.0, ..deep };
        assert_eq!(check_at(ok, &home2), Ok(()));
        // LOCAL_NED: z down, 7 m down is too deep.
        let ned = MissionItem {
            frame: MavFrame::MAV_FRAME_LOCAL_NED,
            x: 0,
            y: 0,
            z: 7.0,
            ..deep
        };
        assert_eq!(
            check(ned),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
    }

    #[test]
    fn test_validated_coordinates_per_frame() {
        let w = wp(0.0, 0.0, 1.0);
        assert_eq!(
            check(MissionItem {
                x: 910_000_000,
                ..w
            }),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        assert_eq!(
            check(MissionItem {
                y: -1_810_000_000,
                ..w
            }),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y)
        );
        // In range but far from home, refused as the field that carried it: x is north in
        // the global and NED frames, east in ENU.
        let local = |frame, x, y| MissionItem {
            frame,
            x,
            y,
            z: 0.0,
            ..w
        };
        let far = 50_000_000; // 5 km
                              // Beyond MIS_MAX_DIST in every frame: the position is refused as a whole (INVALID),
                              // and a waypoint at latitude/longitude 0/0 is a real (far away) place, not "here".
        for item in [
            wp(5_000.0, 0.0, 1.0),
            wp(0.0, 5_000.0, 1.0),
            local(MavFrame::MAV_FRAME_LOCAL_ENU, far, 0),
            local(MavFrame::MAV_FRAME_LOCAL_ENU, 0, far),
            local(MavFrame::MAV_FRAME_LOCAL_NED, 0, far),
            local(MavFrame::MAV_FRAME_LOCAL_NED, far, 0),
            MissionItem { x: 0, y: 0, ..w },
        ] {
            assert_eq!(
                check(item),
                Err(MavMissionResult::MAV_MISSION_INVALID),
                "{item:?}"
            );
        }
    }

    #[test]
    fn test_validated_frames_refused_or_accepted() {
        let w = wp(0.0, 0.0, 1.0);
        for f in [
            MavFrame::MAV_FRAME_BODY_FRD,
            MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
            MavFrame::MAV_FRAME_LOCAL_OFFSET_NED,
        ] {
            assert_eq!(
                check(MissionItem { frame: f, ..w }),
                Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
            );
        }
        // A waypoint in the MISSION frame has no position.
        assert_eq!(
            check(MissionItem {
                frame: MavFrame::MAV_FRAME_MISSION,
                ..w
            }),
            Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        for f in [
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        ] {
            assert_eq!(check(MissionItem { frame: f, ..w }), Ok(()));
        }
        let local = MissionItem {
            x: 10_000,
            y: -20_000,
            z: -2.0,
            ..w
        };
        assert_eq!(
            check(MissionItem {
                frame: MavFrame::MAV_FRAME_LOCAL_ENU,
                ..local
            }),
            Ok(())
        );
        assert_eq!(
            check(MissionItem {
                frame: MavFrame::MAV_FRAME_LOCAL_NED,
                z: 2.0,
                ..local
            }),
            Ok(())
        );
        // DO items in MISSION frame with NaN z, as MAVSDK sends DO_CHANGE_SPEED.
        let speed = MissionItem {
            z: f32::NAN,
            ..command_item(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, 2.0, -1.0, 0.0])
        };
        assert_eq!(check(speed), Ok(()));
        // RTL with NaN params, as MAVSDK appends it.
        let rtl = command_item(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [f32::NAN; 4]);
        assert_eq!(check(rtl), Ok(()));
        // A takeoff at 0/0 takes off where the vehicle is; it must climb.
        let takeoff = MissionItem {
            command: MavCmd::MAV_CMD_NAV_TAKEOFF,
            x: 0,
            y: 0,
            z: -1.0,
            ..w
        };
        assert_eq!(
            check(takeoff),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        assert_eq!(check(MissionItem { z: 3.0, ..takeoff }), Ok(()));
    }
}
