//! Whole-mission validation: every check a mission must pass before it may replace the stored
//! one, each failure named by the MAV_MISSION_RESULT the ground station gets back.

use super::item::{FrameKind, MissionItem};
use super::MissionLimits;
use crate::link::frames::GeoOrigin;
use mavlink::dialects::common::{MavCmd, MavMissionResult};

/// Why a mission was refused: the first offending item and the MISSION_ACK result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refusal {
    /// Sequence number of the first offending item (0 for whole-mission errors).
    pub seq: u16,
    /// The MISSION_ACK result to send.
    pub result: MavMissionResult,
}

/// Check the item count announced by MISSION_COUNT.
pub fn validate_count(count: u16, limits: &MissionLimits) -> Result<(), MavMissionResult> {
    if count > limits.item_capacity() {
        Err(MavMissionResult::MAV_MISSION_NO_SPACE)
    } else {
        Ok(())
    }
}

/// Check one item at position `seq` of a mission of `count` items.
pub fn validate_item(
    item: &MissionItem,
    seq: u16,
    count: u16,
    limits: &MissionLimits,
    home: &GeoOrigin,
) -> Result<(), MavMissionResult> {
    use MavMissionResult as R;
    if seq >= count {
        return Err(R::MAV_MISSION_INVALID_SEQUENCE);
    }
    let kind = FrameKind::of(item.frame);
    if kind == FrameKind::Unsupported {
        return Err(R::MAV_MISSION_UNSUPPORTED_FRAME);
    }
    match item.command {
        MavCmd::MAV_CMD_NAV_WAYPOINT | MavCmd::MAV_CMD_NAV_LOITER_TIME => {
            // param1: hold / loiter time [s]; NaN means none.
            if item.param1 < 0.0 || item.param1.is_infinite() {
                return Err(R::MAV_MISSION_INVALID_PARAM1);
            }
            // LOITER_TIME at x = y = 0 loiters where the vehicle is (PX4's convention).
            let unset_ok = item.command == MavCmd::MAV_CMD_NAV_LOITER_TIME;
            check_position(item, kind, unset_ok, limits, home)?;
            check_altitude(item, limits, home)
        }
        MavCmd::MAV_CMD_NAV_TAKEOFF => {
            check_position(item, kind, true, limits, home)?;
            check_altitude(item, limits, home)?;
            // A takeoff must climb out of the water into the air.
            match item.up_m(home) {
                Some(up) if up > 0.0 => Ok(()),
                _ => Err(R::MAV_MISSION_INVALID_PARAM7),
            }
        }
        MavCmd::MAV_CMD_NAV_LAND => {
            // Lands on the surface: z is ignored, a position is optional.
            if kind == FrameKind::Mission {
                Ok(())
            } else {
                check_position(item, kind, true, limits, home)
            }
        }
        MavCmd::MAV_CMD_NAV_DELAY => {
            // param1 delay [s], or -1 for a time of day (stepped over: no clock here).
            if item.param1 >= 0.0 && item.param1.is_finite() || item.param1 == -1.0 {
                Ok(())
            } else {
                Err(R::MAV_MISSION_INVALID_PARAM1)
            }
        }
        MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
            // param2 speed [m/s]; -1 no change, -2 back to default, NaN no change.
            let s = item.param2;
            if s.is_nan() || s == -1.0 || s == -2.0 || (s >= 0.0 && s.is_finite()) {
                Ok(())
            } else {
                Err(R::MAV_MISSION_INVALID_PARAM2)
            }
        }
        MavCmd::MAV_CMD_DO_JUMP => {
            // param1 target seq, param2 repeat count (-1: forever).
            let t = item.param1;
            if !(t >= 0.0 && t < count as f32 && t == libm::floorf(t)) {
                return Err(R::MAV_MISSION_INVALID_PARAM1);
            }
            let r = item.param2;
            if !(r >= -1.0 && r <= u16::MAX as f32 && r == libm::floorf(r)) {
                return Err(R::MAV_MISSION_INVALID_PARAM2);
            }
            Ok(())
        }
        // Stored, downloaded back and stepped over at run time.
        _ => Ok(()),
    }
}

/// Check a whole mission: every item, in order; the first failure is reported.
pub fn validate_mission(
    items: &[MissionItem],
    limits: &MissionLimits,
    home: &GeoOrigin,
) -> Result<(), Refusal> {
    let count = match u16::try_from(items.len()) {
        Ok(c) => c,
        Err(_) => {
            return Err(Refusal {
                seq: 0,
                result: MavMissionResult::MAV_MISSION_NO_SPACE,
            })
        }
    };
    validate_count(count, limits).map_err(|result| Refusal { seq: 0, result })?;
    for (seq, item) in (0u16..).zip(items.iter()) {
        validate_item(item, seq, count, limits, home).map_err(|result| Refusal { seq, result })?;
    }
    Ok(())
}

/// Latitude / longitude within range and the point within `max_distance_m` of home.
/// `unset_ok`: x = y = 0 in a global frame means "here" (TAKEOFF, LAND, LOITER_TIME).
fn check_position(
    item: &MissionItem,
    kind: FrameKind,
    unset_ok: bool,
    limits: &MissionLimits,
    home: &GeoOrigin,
) -> Result<(), MavMissionResult> {
    use MavMissionResult as R;
    if kind == FrameKind::Mission {
        // A position command without a position is ambiguous (MAVLink mission protocol).
        return Err(R::MAV_MISSION_UNSUPPORTED_FRAME);
    }
    if unset_ok && item.horizontal_unset() {
        return Ok(());
    }
    if kind.is_global() {
        if !(-90.0..=90.0).contains(&item.lat_deg()) {
            return Err(R::MAV_MISSION_INVALID_PARAM5_X);
        }
        if !(-180.0..=180.0).contains(&item.lon_deg()) {
            return Err(R::MAV_MISSION_INVALID_PARAM6_Y);
        }
    }
    let h = match item.horizontal_enu_m(home) {
        Some(h) => h,
        None => return Err(R::MAV_MISSION_UNSUPPORTED_FRAME),
    };
    // x is north for global and NED frames, east for ENU.
    let (along_x, along_y) = match kind {
        FrameKind::LocalEnu => (h[0], h[1]),
        _ => (h[1], h[0]),
    };
    let max = limits.max_distance_m;
    if !at_most(libm::fabsf(along_x), max) {
        return Err(R::MAV_MISSION_INVALID_PARAM5_X);
    }
    if !at_most(libm::fabsf(along_y), max) || !at_most(libm::hypotf(h[0], h[1]), max) {
        return Err(R::MAV_MISSION_INVALID_PARAM6_Y);
    }
    Ok(())
}

/// `v <= max`, false for NaN (so NaN coordinates are refused).
fn at_most(v: f32, max: f32) -> bool {
    v <= max
}

/// z finite, no deeper than the depth limit and no higher than the ceiling.
fn check_altitude(
    item: &MissionItem,
    limits: &MissionLimits,
    home: &GeoOrigin,
) -> Result<(), MavMissionResult> {
    match item.up_m(home) {
        Some(up) if up >= -limits.max_depth_m && up <= limits.ceiling_m => Ok(()),
        _ => Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7),
    }
}

#[cfg(test)]
#[allow(deprecated)] // the *_INT frames QGroundControl and MAVSDK send
mod tests {
    use super::*;
    use mavlink::dialects::common::MavFrame;

    const HOME: GeoOrigin = GeoOrigin {
        lat_deg: 38.867,
        lon_deg: 121.531,
        alt_amsl_m: 0.0,
    };

    fn limits() -> MissionLimits {
        MissionLimits {
            max_depth_m: 6.0,
            ceiling_m: 30.0,
            ..MissionLimits::default()
        }
    }

    fn wp(dn_m: f64, de_m: f64, up_m: f32) -> MissionItem {
        let (lat, lon, _) = HOME.to_global([de_m as f32, dn_m as f32, 0.0]);
        MissionItem::waypoint_relative(lat, lon, up_m)
    }

    fn check(item: MissionItem) -> Result<(), MavMissionResult> {
        validate_item(&item, 0, 1, &limits(), &HOME)
    }

    #[test]
    fn test_waypoints_inside_limits_pass() {
        let items = [wp(0.0, 0.0, 5.0), wp(10.0, 5.0, -6.0), wp(-3.0, 2.0, 30.0)];
        assert_eq!(validate_mission(&items, &limits(), &HOME), Ok(()));
    }

    #[test]
    fn test_depth_and_ceiling_refused_as_param7() {
        assert_eq!(
            check(wp(0.0, 0.0, -6.5)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        assert_eq!(
            check(wp(0.0, 0.0, 31.0)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        assert_eq!(
            check(wp(0.0, 0.0, f32::NAN)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        // AMSL frame: the surface is at home altitude.
        let home2 = GeoOrigin {
            alt_amsl_m: 100.0,
            ..HOME
        };
        let deep = MissionItem {
            frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            z: 93.0,
            ..wp(0.0, 0.0, 0.0)
        };
        assert_eq!(
            validate_item(&deep, 0, 1, &limits(), &home2),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        let ok = MissionItem { z: 95.0, ..deep };
        assert_eq!(validate_item(&ok, 0, 1, &limits(), &home2), Ok(()));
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
    fn test_coordinates_out_of_range_refused_as_param5_param6() {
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
        // In range but far from home: beyond max_distance_m.
        assert_eq!(
            check(wp(5_000.0, 0.0, 1.0)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        assert_eq!(
            check(wp(0.0, 5_000.0, 1.0)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y)
        );
        // A waypoint at latitude/longitude 0/0 is a real (far away) place, not "here".
        assert_eq!(
            check(MissionItem { x: 0, y: 0, ..w }),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
    }

    #[test]
    fn test_frames_refused_or_accepted() {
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
            ..MissionItem::command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, 2.0, -1.0, 0.0])
        };
        assert_eq!(check(speed), Ok(()));
        // RTL with NaN params, as MAVSDK appends it.
        let rtl = MissionItem::command(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [f32::NAN; 4]);
        assert_eq!(check(rtl), Ok(()));
    }

    #[test]
    fn test_command_params_checked() {
        let jump = |target: f32, repeat: f32| {
            MissionItem::command(MavCmd::MAV_CMD_DO_JUMP, [target, repeat, 0.0, 0.0])
        };
        let items = [wp(0.0, 0.0, 1.0), jump(0.0, 2.0)];
        assert_eq!(validate_mission(&items, &limits(), &HOME), Ok(()));
        let bad_target = [wp(0.0, 0.0, 1.0), jump(2.0, 2.0)];
        assert_eq!(
            validate_mission(&bad_target, &limits(), &HOME),
            Err(Refusal {
                seq: 1,
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM1
            })
        );
        let bad_repeat = [wp(0.0, 0.0, 1.0), jump(0.0, -3.0)];
        assert_eq!(
            validate_mission(&bad_repeat, &limits(), &HOME),
            Err(Refusal {
                seq: 1,
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM2
            })
        );
        assert_eq!(
            check(MissionItem {
                param1: -1.0,
                ..wp(0.0, 0.0, 1.0)
            }),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1)
        );
        let takeoff_under = MissionItem {
            command: MavCmd::MAV_CMD_NAV_TAKEOFF,
            x: 0,
            y: 0,
            z: -1.0,
            ..wp(0.0, 0.0, 0.0)
        };
        assert_eq!(
            check(takeoff_under),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        let takeoff = MissionItem {
            z: 3.0,
            ..takeoff_under
        };
        assert_eq!(check(takeoff), Ok(()));
        let speed = MissionItem::command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, -5.0, -1.0, 0.0]);
        assert_eq!(
            check(speed),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM2)
        );
        let delay =
            MissionItem::command(MavCmd::MAV_CMD_NAV_DELAY, [f32::INFINITY, -1.0, -1.0, -1.0]);
        assert_eq!(
            check(delay),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1)
        );
        // Unknown-to-the-executor commands are stored, not refused.
        let photo = MissionItem::command(
            MavCmd::MAV_CMD_IMAGE_START_CAPTURE,
            [0.0, 0.0, 1.0, f32::NAN],
        );
        assert_eq!(check(photo), Ok(()));
    }

    #[test]
    fn test_count_beyond_limit_is_no_space() {
        let l = MissionLimits {
            max_items: 3,
            ..limits()
        };
        assert_eq!(validate_count(3, &l), Ok(()));
        assert_eq!(
            validate_count(4, &l),
            Err(MavMissionResult::MAV_MISSION_NO_SPACE)
        );
        let items = [wp(0.0, 0.0, 1.0); 4];
        assert_eq!(
            validate_mission(&items, &l, &HOME),
            Err(Refusal {
                seq: 0,
                result: MavMissionResult::MAV_MISSION_NO_SPACE
            })
        );
    }
}
