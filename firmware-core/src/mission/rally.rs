//! Rally points (MAV_MISSION_TYPE_RALLY, MAV_CMD_NAV_RALLY_POINT): RTL destinations. An RTL
//! returns to the nearest of home and the rally points (ArduPilot's choice with RALLY_INCL_HOME
//! on); a rally point may be in the air, on the surface or under water, within the limits every
//! mission waypoint keeps.

use super::item::NavItem;
use super::store::RallyStore;
use super::validate::{check_altitude, check_position};
use super::MissionLimits;
use mavlink::dialects::common::{MavCmd, MavMissionResult};

/// Check one rally item (its place in the upload is checked by the caller): NAV_RALLY_POINT
/// with a position within MIS_MAX_DIST, MIS_MAX_DEPTH and MIS_CEILING.
pub fn validate_item(item: &NavItem, limits: &MissionLimits) -> Result<(), MavMissionResult> {
    if item.command != MavCmd::MAV_CMD_NAV_RALLY_POINT {
        return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
    }
    check_position(item, false, limits)?;
    check_altitude(item, limits)
}

/// The RTL destination from `position_enu_m`: the horizontally nearest rally point if it is
/// nearer than home (`home_enu_m`), else None (home).
pub fn nearest(
    rally: &RallyStore,
    position_enu_m: [f32; 3],
    home_enu_m: [f32; 3],
) -> Option<[f32; 3]> {
    let d = |q: [f32; 3]| libm::hypotf(q[0] - position_enu_m[0], q[1] - position_enu_m[1]);
    let mut best: Option<([f32; 3], f32)> = None;
    for p in rally.items().iter().filter_map(|i| i.nav.position_enu_m()) {
        let dp = d(p);
        if best.is_none_or(|(_, db)| dp < db) {
            best = Some((p, dp));
        }
    }
    match best {
        Some((p, dp)) if dp < d(home_enu_m) => Some(p),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::item::test_items::{at, command, stored_all, waypoint};

    fn rally(points: &[[f32; 3]]) -> RallyStore {
        let items: std::vec::Vec<NavItem> = points
            .iter()
            .map(|p| at(MavCmd::MAV_CMD_NAV_RALLY_POINT, *p))
            .collect();
        let mut s = RallyStore::new();
        s.commit(stored_all(&items), 0);
        s
    }

    #[test]
    fn test_nearest_of_home_and_rally_points() {
        let r = rally(&[[50.0, 0.0, 5.0], [0.0, 40.0, -2.0]]);
        let home = [0.0; 3];
        // Near home: home.
        assert_eq!(nearest(&r, [1.0, 1.0, 3.0], home), None);
        // Near the underwater point: that one, depth and all.
        assert_eq!(nearest(&r, [0.0, 35.0, 3.0], home), Some([0.0, 40.0, -2.0]));
        assert_eq!(nearest(&r, [45.0, 5.0, 3.0], home), Some([50.0, 0.0, 5.0]));
        // Without rally points: home.
        assert_eq!(nearest(&RallyStore::new(), [45.0, 5.0, 3.0], home), None);
        // Home moved next to the vehicle wins.
        assert_eq!(nearest(&r, [45.0, 5.0, 3.0], [44.0, 5.0, 0.0]), None);
    }

    #[test]
    fn test_items_refused_with_the_matching_result() {
        let l = MissionLimits {
            max_depth_m: 6.0,
            ..MissionLimits::DEFAULT
        };
        let check = |item: NavItem| validate_item(&item, &l);
        use MavMissionResult as R;
        let rp = MavCmd::MAV_CMD_NAV_RALLY_POINT;
        assert_eq!(check(at(rp, [10.0, 0.0, -3.0])), Ok(()));
        assert_eq!(
            check(at(rp, [10.0, 0.0, -7.0])),
            Err(R::MAV_MISSION_INVALID_PARAM7)
        );
        assert_eq!(
            check(at(rp, [0.0, 5_000.0, 3.0])),
            Err(R::MAV_MISSION_INVALID)
        );
        assert_eq!(
            check(command(rp, 0.0, 0.0)),
            Err(R::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        assert_eq!(
            check(waypoint(1.0, 1.0, 1.0)),
            Err(R::MAV_MISSION_UNSUPPORTED)
        );
    }
}
