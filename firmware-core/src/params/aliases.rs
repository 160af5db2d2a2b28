//! PX4's names for parameters the vehicle has under its own names. The vehicle reports
//! MAV_AUTOPILOT_PX4, so stock tools read and write PX4 parameters by name (MAVSDK's Action
//! `get/set_takeoff_altitude` is MIS_TAKEOFF_ALT, `get/set_return_to_launch_altitude` is
//! RTL_RETURN_ALT; QGroundControl's mission speed is MPC_XY_CRUISE; MAVSDK's failure injection
//! example sets SYS_FAILURE_EN). An alias reads and writes its
//! target: same value, type, range and byte-wise encoding; its PARAM_VALUE carries the alias name
//! (and the target's index, as clients match answers by name). Aliases are not in the parameter
//! list (PARAM_REQUEST_LIST, `@PARAM/param.pck`): a client listing parameters sees each once.

use super::{Param, ParamKind};

/// A PX4 parameter name and the vehicle's parameter it reads and writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Alias {
    /// PX4's name.
    pub name: &'static str,
    /// The vehicle's parameter.
    pub param: Param,
    /// PX4's type of the parameter (the target's must be the same).
    pub px4_kind: ParamKind,
}

/// Every alias. PX4's meaning matches the target's: home is on the water surface, so "above
/// home" is "above the surface".
pub const ALIASES: [Alias; 4] = [
    // Takeoff altitude above home [m] (NAV_TAKEOFF without an altitude).
    Alias {
        name: "MIS_TAKEOFF_ALT",
        param: Param::NAV_TKO_ALT,
        px4_kind: ParamKind::Real32,
    },
    // Return altitude above home [m].
    Alias {
        name: "RTL_RETURN_ALT",
        param: Param::NAV_RTL_ALT,
        px4_kind: ParamKind::Real32,
    },
    // Horizontal cruise speed [m/s].
    Alias {
        name: "MPC_XY_CRUISE",
        param: Param::NAV_CRUISE_SPD,
        px4_kind: ParamKind::Real32,
    },
    // Accept MAV_CMD_INJECT_FAILURE (PX4 SITL: 0 by default; here 1).
    Alias {
        name: "SYS_FAILURE_EN",
        param: Param::SIM_FAIL_EN,
        px4_kind: ParamKind::Int32,
    },
];

/// The alias called `name`, if any.
pub fn find(name: &str) -> Option<&'static Alias> {
    ALIASES.iter().find(|a| a.name == name)
}

/// A parameter by its own name or a PX4 alias; with the name to answer with.
pub fn resolve(name: &str) -> Option<(Param, &'static str)> {
    match Param::from_name(name) {
        Some(p) => Some((p, p.name())),
        None => find(name).map(|a| (a.param, a.name)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_aliases_have_px4_types_unique_names_and_no_clash_with_the_table() {
        for (i, a) in ALIASES.iter().enumerate() {
            assert_eq!(a.param.def().kind, a.px4_kind, "{}", a.name);
            assert!(a.name.len() <= 16 && a.name.is_ascii(), "{}", a.name);
            assert_eq!(
                Param::from_name(a.name),
                None,
                "{} shadows a parameter",
                a.name
            );
            assert!(ALIASES[..i].iter().all(|b| b.name != a.name), "{}", a.name);
        }
    }

    #[test]
    fn test_resolve_own_name_or_alias() {
        assert_eq!(
            resolve("RTL_RETURN_ALT"),
            Some((Param::NAV_RTL_ALT, "RTL_RETURN_ALT"))
        );
        assert_eq!(
            resolve("NAV_RTL_ALT"),
            Some((Param::NAV_RTL_ALT, "NAV_RTL_ALT"))
        );
        assert_eq!(resolve("RTL_ALT"), None);
        assert_eq!(
            resolve("SYS_FAILURE_EN"),
            Some((Param::SIM_FAIL_EN, "SYS_FAILURE_EN"))
        );
    }
}
