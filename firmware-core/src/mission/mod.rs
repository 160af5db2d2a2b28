//! Missions, geofences and rally points (the three plans of the MAVLink mission protocol):
//! fixed-capacity storage, whole-plan validation, the sequencer, the fence geometry, and the
//! service the autopilot drives. Everything here is in the firmware's frame: local ENU metres
//! from the origin, heights above the home water surface, ENU headings.
//!
//! - [`item`]: one item as uploaded ([`MissionItem`], for downloads) and as flown ([`NavItem`],
//!   decoded once at upload by the link layer, `crate::link::mission_item`).
//! - [`store`]: the stores ([`MAX_ITEMS`] mission items, [`MAX_FENCE_ITEMS`] fence items,
//!   [`MAX_RALLY_POINTS`] rally points) and the staging buffer; [`plan`]: the three together.
//! - [`validate`]: the checks a plan passes before it may replace the stored one; [`fence`]
//!   and [`rally`] add the geofence's and the rally points' own, and [`fence`] the breach test.
//! - [`executor`]: walks the items and produces a [`NavCommand`] for the flight controller.
//! - [`service`]: [`MissionService`], stores + executor + the link's mission protocol
//!   (`crate::link::mission_protocol`), what the autopilot calls.
//!
//! Item 0 is an ordinary item (PX4 semantics, which MAVSDK and QGroundControl use for a
//! non-ArduPilot autopilot): home is not stored in the mission.

pub mod executor;
pub mod fence;
pub mod item;
pub mod plan;
pub mod rally;
pub mod service;
pub mod store;
pub mod validate;

pub use executor::{ExecState, MissionEvent, MissionExecutor, NavCommand};
pub use item::{BadCoordinate, Location, MissionItem, NavItem, Place, StoredItem};
pub use plan::{PlanKind, Plans};
pub use service::{GuidedGoto, MissionService, Notice};
pub use store::{
    FenceStore, Fifo, ItemStore, MissionBuffer, MissionStore, RallyStore, MAX_FENCE_ITEMS,
    MAX_ITEMS, MAX_RALLY_POINTS,
};
pub use validate::Refusal;

/// Limits a mission must respect, and the executor's defaults. The link layer fills it from
/// the parameter table (nav group) whenever parameters change; nothing here reads parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionLimits {
    /// Most items accepted (MISSION_COUNT above it: MAV_MISSION_NO_SPACE); at most [`MAX_ITEMS`].
    pub max_items: u16,
    /// Deepest allowed point below the water surface [m, positive].
    pub max_depth_m: f32,
    /// Highest allowed point above the water surface [m].
    pub ceiling_m: f32,
    /// Farthest allowed horizontal distance from home [m] (also keeps the flat-earth map valid).
    pub max_distance_m: f32,
    /// Acceptance radius for items that do not set one [m].
    pub acceptance_radius_m: f32,
}

impl MissionLimits {
    /// Defaults (as the nav parameter rows): 256 items, 10 m depth, 50 m ceiling, 1 km from
    /// home, 0.5 m acceptance radius.
    pub const DEFAULT: MissionLimits = MissionLimits {
        max_items: MAX_ITEMS as u16,
        max_depth_m: 10.0,
        ceiling_m: 50.0,
        max_distance_m: 1_000.0,
        acceptance_radius_m: executor::DEFAULT_ACCEPTANCE_RADIUS_M,
    };

    /// Item limit actually enforced: `max_items` capped by the storage capacity.
    pub fn item_capacity(&self) -> u16 {
        self.max_items.min(MAX_ITEMS as u16)
    }

    /// The same limits with every non-finite or negative value replaced by its default, so a
    /// bad value can never switch a check off (NaN compares false).
    pub fn sanitized(self) -> MissionLimits {
        let pick = |v: f32, d: f32| if v >= 0.0 && v.is_finite() { v } else { d };
        let d = MissionLimits::DEFAULT;
        MissionLimits {
            max_items: self.max_items,
            max_depth_m: pick(self.max_depth_m, d.max_depth_m),
            ceiling_m: pick(self.ceiling_m, d.ceiling_m),
            max_distance_m: pick(self.max_distance_m, d.max_distance_m),
            acceptance_radius_m: pick(self.acceptance_radius_m, d.acceptance_radius_m),
        }
    }
}

impl Default for MissionLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_limits_sanitized_replaces_bad_values() {
        let l = MissionLimits {
            max_items: 1000,
            max_depth_m: f32::NAN,
            ceiling_m: -1.0,
            max_distance_m: f32::INFINITY,
            acceptance_radius_m: 2.0,
        }
        .sanitized();
        assert_eq!(l.max_depth_m, MissionLimits::DEFAULT.max_depth_m);
        assert_eq!(l.ceiling_m, MissionLimits::DEFAULT.ceiling_m);
        assert_eq!(l.max_distance_m, MissionLimits::DEFAULT.max_distance_m);
        assert_eq!(l.acceptance_radius_m, 2.0);
        assert_eq!(l.item_capacity(), MAX_ITEMS as u16);
    }
}
