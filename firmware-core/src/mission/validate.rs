//! Whole-plan validation: every check a mission (or geofence, or set of rally points) must pass
//! before it may replace the stored one, each failure named by the MAV_MISSION_RESULT the ground
//! station gets back. It reads the decoded items (local ENU, heights above the surface), never
//! MAVLink coordinates. The geofence's and rally points' own checks are in [`super::fence`] and
//! [`super::rally`]; [`validate_plan_item`] and [`validate_plan`] pick by [`PlanKind`].

use super::item::{BadCoordinate, NavItem, Place};
use super::plan::PlanKind;
use super::{fence, rally, MissionLimits};
use crate::number::within;
use mavlink::dialects::common::{MavCmd, MavMissionResult};

/// Lowest altitude a takeoff (item or command) climbs to [m]: NAV_TKO_ALT's minimum in the
/// parameter table. A takeoff to less "completes" floating at the surface.
pub const MIN_TAKEOFF_ALT_M: f32 = 0.5;
/// Slowest horizontal speed an item or command may set [m/s]: NAV_WATER_SPD's minimum in the
/// parameter table; slower never arrives in practice.
pub const MIN_SPEED_M_S: f32 = 0.05;
/// Fastest speed a DO_CHANGE_SPEED item may set [m/s]: the largest LIM_VXY_A the parameter
/// table allows (the flight controller's LIM_VXY_A / LIM_VXY_W cap it in flight).
pub const MAX_ITEM_SPEED_M_S: f32 = 20.0;
/// Longest hold, loiter or delay time [s]: one day.
pub const MAX_HOLD_S: f32 = 86_400.0;

/// Why a mission was refused: the first offending item and the MISSION_ACK result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refusal {
    /// Sequence number of the first offending item (0 for whole-mission errors).
    pub seq: u16,
    /// The MISSION_ACK result to send.
    pub result: MavMissionResult,
}

/// Check the item count announced by MISSION_COUNT for a mission.
pub fn validate_count(count: u16, limits: &MissionLimits) -> Result<(), MavMissionResult> {
    validate_plan_count(PlanKind::Mission, count, limits)
}

/// Check the item count announced by MISSION_COUNT for a plan of `kind`.
pub fn validate_plan_count(
    kind: PlanKind,
    count: u16,
    limits: &MissionLimits,
) -> Result<(), MavMissionResult> {
    if count > kind.capacity(limits) {
        Err(MavMissionResult::MAV_MISSION_NO_SPACE)
    } else {
        Ok(())
    }
}

/// Check one item at position `seq` of a plan of `kind` and `count` items.
pub fn validate_plan_item(
    kind: PlanKind,
    item: &NavItem,
    seq: u16,
    count: u16,
    limits: &MissionLimits,
) -> Result<(), MavMissionResult> {
    match kind {
        PlanKind::Mission => validate_item(item, seq, count, limits),
        _ if seq >= count => Err(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
        PlanKind::Fence => fence::validate_item(item, limits),
        PlanKind::Rally => rally::validate_item(item, limits),
    }
}

/// Check a whole plan of `kind`; the first failure is reported.
pub fn validate_plan<I>(kind: PlanKind, items: I, limits: &MissionLimits) -> Result<(), Refusal>
where
    I: IntoIterator<Item = NavItem>,
    I::IntoIter: ExactSizeIterator + Clone,
{
    let items = items.into_iter();
    let count = match u16::try_from(items.len()) {
        Ok(c) => c,
        Err(_) => {
            return Err(Refusal {
                seq: 0,
                result: MavMissionResult::MAV_MISSION_NO_SPACE,
            })
        }
    };
    validate_plan_count(kind, count, limits).map_err(|result| Refusal { seq: 0, result })?;
    for (seq, item) in (0u16..).zip(items.clone()) {
        validate_plan_item(kind, &item, seq, count, limits)
            .map_err(|result| Refusal { seq, result })?;
    }
    match kind {
        PlanKind::Fence => fence::validate_polygons(items),
        PlanKind::Mission | PlanKind::Rally => Ok(()),
    }
}

/// Why a command is refused in a mission, if it is: it would disarm the vehicle or change its
/// mode in flight, which only a ground station or a failsafe may do (issue 11). PX4 and
/// ArduPilot skip or run some of them; this vehicle refuses them at upload rather than skip
/// them in the air.
pub fn in_flight_effect(command: MavCmd) -> Option<&'static str> {
    use MavCmd as C;
    match command {
        C::MAV_CMD_COMPONENT_ARM_DISARM
        | C::MAV_CMD_DO_FLIGHTTERMINATION
        | C::MAV_CMD_DO_PARACHUTE
        | C::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN => Some("disarms"),
        C::MAV_CMD_DO_SET_MODE
        | C::MAV_CMD_DO_SET_STANDARD_MODE
        | C::MAV_CMD_DO_PAUSE_CONTINUE
        | C::MAV_CMD_DO_REPOSITION
        | C::MAV_CMD_NAV_GUIDED_ENABLE => Some("changes mode"),
        _ => None,
    }
}

/// Check one item at position `seq` of a mission of `count` items.
pub fn validate_item(
    item: &NavItem,
    seq: u16,
    count: u16,
    limits: &MissionLimits,
) -> Result<(), MavMissionResult> {
    use MavMissionResult as R;
    if seq >= count {
        return Err(R::MAV_MISSION_INVALID_SEQUENCE);
    }
    if item.place == Place::UnsupportedFrame {
        return Err(R::MAV_MISSION_UNSUPPORTED_FRAME);
    }
    // A waypoint's param4 that is no heading (+-Inf, beyond a turn) decodes non-finite.
    if item.yaw_rad.is_some_and(|y| !y.is_finite()) {
        return Err(R::MAV_MISSION_INVALID_PARAM4);
    }
    match item.command {
        MavCmd::MAV_CMD_NAV_WAYPOINT | MavCmd::MAV_CMD_NAV_LOITER_TIME => {
            // param1: hold / loiter time [s]; NaN means none.
            if !(item.param1.is_nan() || within(item.param1, 0.0, MAX_HOLD_S)) {
                return Err(R::MAV_MISSION_INVALID_PARAM1);
            }
            // A waypoint's param2: acceptance radius [m]; NaN or 0 the default.
            let radius = item.param2;
            if item.command == MavCmd::MAV_CMD_NAV_WAYPOINT
                && !(radius.is_nan() || within(radius, 0.0, limits.max_distance_m))
            {
                return Err(R::MAV_MISSION_INVALID_PARAM2);
            }
            // LOITER_TIME at x = y = 0 loiters where the vehicle is (PX4's convention).
            let unset_ok = item.command == MavCmd::MAV_CMD_NAV_LOITER_TIME;
            check_position(item, unset_ok, limits)?;
            check_altitude(item, limits)
        }
        MavCmd::MAV_CMD_NAV_TAKEOFF => {
            check_position(item, true, limits)?;
            check_altitude(item, limits)?;
            // A takeoff must climb out of the water into the air.
            match item.up_m() {
                Some(up) if up >= MIN_TAKEOFF_ALT_M => Ok(()),
                _ => Err(R::MAV_MISSION_INVALID_PARAM7),
            }
        }
        MavCmd::MAV_CMD_NAV_LAND => {
            // Lands on the surface: z is ignored, a position is optional.
            if item.place == Place::NoPosition {
                Ok(())
            } else {
                check_position(item, true, limits)
            }
        }
        MavCmd::MAV_CMD_NAV_DELAY => {
            // param1 delay [s], or -1 for a time of day (stepped over: no clock here).
            if within(item.param1, 0.0, MAX_HOLD_S) || item.param1 == -1.0 {
                Ok(())
            } else {
                Err(R::MAV_MISSION_INVALID_PARAM1)
            }
        }
        MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
            // param1 speed type: 0 airspeed, 1 ground speed (the executor flies no other).
            if !(item.param1 == 0.0 || item.param1 == 1.0) {
                return Err(R::MAV_MISSION_INVALID_PARAM1);
            }
            // param2 speed [m/s]; -1 no change, -2 back to default, NaN no change.
            let s = item.param2;
            if s.is_nan() || s == -1.0 || s == -2.0 || within(s, MIN_SPEED_M_S, MAX_ITEM_SPEED_M_S)
            {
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
        command if in_flight_effect(command).is_some() => Err(R::MAV_MISSION_UNSUPPORTED),
        // Stored, downloaded back and stepped over at run time.
        _ => Ok(()),
    }
}

/// Check a whole mission: every item, in order; the first failure is reported.
pub fn validate_mission<I>(items: I, limits: &MissionLimits) -> Result<(), Refusal>
where
    I: IntoIterator<Item = NavItem>,
    I::IntoIter: ExactSizeIterator + Clone,
{
    validate_plan(PlanKind::Mission, items, limits)
}

/// Latitude / longitude within range (else INVALID_PARAM5_X / PARAM6_Y) and the point within
/// `max_distance_m` of home (else INVALID: the position as a whole is not one this vehicle
/// flies to; the STATUSTEXT gives the distance). `unset_ok`: x = y = 0 in a global frame means
/// "here" (TAKEOFF, LAND, LOITER_TIME).
pub(super) fn check_position(
    item: &NavItem,
    unset_ok: bool,
    limits: &MissionLimits,
) -> Result<(), MavMissionResult> {
    use MavMissionResult as R;
    let loc = match &item.place {
        Place::At(loc) => loc,
        // A position command without a position is ambiguous (MAVLink mission protocol).
        Place::NoPosition | Place::UnsupportedFrame => {
            return Err(R::MAV_MISSION_UNSUPPORTED_FRAME)
        }
    };
    if unset_ok && loc.horizontal_unset {
        return Ok(());
    }
    let h = match loc.horizontal_enu_m {
        Ok(h) => h,
        Err(BadCoordinate::Latitude) => return Err(R::MAV_MISSION_INVALID_PARAM5_X),
        Err(BadCoordinate::Longitude) => return Err(R::MAV_MISSION_INVALID_PARAM6_Y),
    };
    if !at_most(libm::hypotf(h[0], h[1]), limits.max_distance_m) {
        return Err(R::MAV_MISSION_INVALID);
    }
    Ok(())
}

/// `v <= max`, false for NaN (so NaN coordinates are refused).
fn at_most(v: f32, max: f32) -> bool {
    v <= max
}

/// z finite, no deeper than the depth limit and no higher than the ceiling.
pub(super) fn check_altitude(
    item: &NavItem,
    limits: &MissionLimits,
) -> Result<(), MavMissionResult> {
    match item.up_m() {
        Some(up) if up >= -limits.max_depth_m && up <= limits.ceiling_m => Ok(()),
        _ => Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::item::test_items::{at, command, here, waypoint};
    use crate::mission::item::Location;

    fn limits() -> MissionLimits {
        MissionLimits {
            max_depth_m: 6.0,
            ceiling_m: 30.0,
            ..MissionLimits::default()
        }
    }

    /// A waypoint `dn_m` north and `de_m` east of home, `up_m` above the surface.
    fn wp(dn_m: f32, de_m: f32, up_m: f32) -> NavItem {
        waypoint(de_m, dn_m, up_m)
    }

    fn check(item: NavItem) -> Result<(), MavMissionResult> {
        validate_item(&item, 0, 1, &limits())
    }

    fn with_location(item: NavItem, f: impl FnOnce(&mut Location)) -> NavItem {
        let mut item = item;
        if let Place::At(l) = &mut item.place {
            f(l);
        }
        item
    }

    #[test]
    fn test_waypoints_inside_limits_pass() {
        let items = [wp(0.0, 0.0, 5.0), wp(10.0, 5.0, -6.0), wp(-3.0, 2.0, 30.0)];
        assert_eq!(validate_mission(items, &limits()), Ok(()));
    }

    #[test]
    fn test_depth_and_ceiling_refused_as_param7() {
        for up in [-6.5, 31.0, f32::NAN] {
            assert_eq!(
                check(wp(0.0, 0.0, up)),
                Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7),
                "{up}"
            );
        }
        assert_eq!(check(wp(0.0, 0.0, -6.0)), Ok(()));
        // Without a position there is no altitude either.
        assert_eq!(
            check(command(MavCmd::MAV_CMD_NAV_LOITER_TIME, 1.0, 0.0)),
            Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
        );
    }

    #[test]
    fn test_coordinates_out_of_range_refused_as_param5_param6() {
        let bad = |c| with_location(wp(0.0, 0.0, 1.0), |l| l.horizontal_enu_m = Err(c));
        assert_eq!(
            check(bad(BadCoordinate::Latitude)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        assert_eq!(
            check(bad(BadCoordinate::Longitude)),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y)
        );
        // In range but far from home: beyond max_distance_m, the position as a whole is
        // refused (not one coordinate: the STATUSTEXT says how far and the limit).
        for far in [
            wp(5_000.0, 0.0, 1.0),
            wp(0.0, 5_000.0, 1.0),
            // Each axis inside, the diagonal beyond.
            wp(800.0, 800.0, 1.0),
            // A waypoint at latitude/longitude 0/0 is a real (far away) place, not "here".
            here(MavCmd::MAV_CMD_NAV_WAYPOINT, 1.0),
        ] {
            assert_eq!(
                check(far),
                Err(MavMissionResult::MAV_MISSION_INVALID),
                "{far:?}"
            );
        }
        assert_eq!(check(wp(700.0, 700.0, 1.0)), Ok(()));
        assert_eq!(check(here(MavCmd::MAV_CMD_NAV_LOITER_TIME, 1.0)), Ok(()));
    }

    #[test]
    fn test_frames_refused_or_accepted() {
        let unsupported = NavItem {
            place: Place::UnsupportedFrame,
            ..wp(0.0, 0.0, 1.0)
        };
        assert_eq!(
            check(unsupported),
            Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        // Whatever the command.
        assert_eq!(
            check(NavItem {
                place: Place::UnsupportedFrame,
                ..command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, 1.0, 2.0)
            }),
            Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        // A waypoint in the MISSION frame has no position.
        assert_eq!(
            check(command(MavCmd::MAV_CMD_NAV_WAYPOINT, 0.0, 0.0)),
            Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        // DO items without position, as MAVSDK sends DO_CHANGE_SPEED (NaN z).
        assert_eq!(
            check(command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, 1.0, 2.0)),
            Ok(())
        );
        // RTL with NaN params, as MAVSDK appends it.
        let rtl = command(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, f32::NAN, f32::NAN);
        assert_eq!(check(rtl), Ok(()));
        // A landing needs no position, may have one, and "here" is fine.
        let land = MavCmd::MAV_CMD_NAV_LAND;
        assert_eq!(check(command(land, 0.0, 0.0)), Ok(()));
        assert_eq!(check(at(land, [4.0, 0.0, 0.0])), Ok(()));
        assert_eq!(check(here(land, 0.0)), Ok(()));
        assert_eq!(
            check(at(land, [0.0, 5_000.0, 0.0])),
            Err(MavMissionResult::MAV_MISSION_INVALID)
        );
    }

    #[test]
    fn test_command_params_checked() {
        let jump = |target: f32, repeat: f32| command(MavCmd::MAV_CMD_DO_JUMP, target, repeat);
        let items = [wp(0.0, 0.0, 1.0), jump(0.0, 2.0)];
        assert_eq!(validate_mission(items, &limits()), Ok(()));
        let bad_target = [wp(0.0, 0.0, 1.0), jump(2.0, 2.0)];
        assert_eq!(
            validate_mission(bad_target, &limits()),
            Err(Refusal {
                seq: 1,
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM1
            })
        );
        let bad_repeat = [wp(0.0, 0.0, 1.0), jump(0.0, -3.0)];
        assert_eq!(
            validate_mission(bad_repeat, &limits()),
            Err(Refusal {
                seq: 1,
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM2
            })
        );
        assert_eq!(
            check(NavItem {
                param1: -1.0,
                ..wp(0.0, 0.0, 1.0)
            }),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1)
        );
        let takeoff_under = here(MavCmd::MAV_CMD_NAV_TAKEOFF, -1.0);
        assert_eq!(
            check(takeoff_under),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
        );
        let takeoff = here(MavCmd::MAV_CMD_NAV_TAKEOFF, 3.0);
        assert_eq!(check(takeoff), Ok(()));
        let speed = command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, 1.0, -5.0);
        assert_eq!(
            check(speed),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM2)
        );
        let delay = command(MavCmd::MAV_CMD_NAV_DELAY, f32::INFINITY, -1.0);
        assert_eq!(
            check(delay),
            Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1)
        );
        // Unknown-to-the-executor commands are stored, not refused.
        let photo = command(MavCmd::MAV_CMD_IMAGE_START_CAPTURE, 0.0, 0.0);
        assert_eq!(check(photo), Ok(()));
    }

    #[test]
    fn test_items_that_disarm_or_change_mode_refused_unsupported() {
        use MavCmd as C;
        for cmd in [
            C::MAV_CMD_COMPONENT_ARM_DISARM,
            C::MAV_CMD_DO_FLIGHTTERMINATION,
            C::MAV_CMD_DO_PARACHUTE,
            C::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
            C::MAV_CMD_DO_SET_MODE,
            C::MAV_CMD_DO_SET_STANDARD_MODE,
            C::MAV_CMD_DO_PAUSE_CONTINUE,
            C::MAV_CMD_DO_REPOSITION,
            C::MAV_CMD_NAV_GUIDED_ENABLE,
        ] {
            // With or without a position, whatever the params.
            for item in [command(cmd, 0.0, 0.0), at(cmd, [1.0, 1.0, 1.0])] {
                assert_eq!(
                    check(item),
                    Err(MavMissionResult::MAV_MISSION_UNSUPPORTED),
                    "{cmd:?}"
                );
            }
        }
        // A mission with one of them is refused whole, naming it.
        let items = [
            wp(0.0, 0.0, 1.0),
            command(C::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0),
        ];
        assert_eq!(
            validate_mission(items, &limits()),
            Err(Refusal {
                seq: 1,
                result: MavMissionResult::MAV_MISSION_UNSUPPORTED
            })
        );
        // Harmless camera and marker items are still stored.
        for cmd in [
            C::MAV_CMD_DO_SET_CAM_TRIGG_DIST,
            C::MAV_CMD_DO_LAND_START,
            C::MAV_CMD_DO_SET_ROI_NONE,
        ] {
            assert_eq!(check(command(cmd, 0.0, 0.0)), Ok(()), "{cmd:?}");
        }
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
            validate_mission(items, &l),
            Err(Refusal {
                seq: 0,
                result: MavMissionResult::MAV_MISSION_NO_SPACE
            })
        );
    }
}
