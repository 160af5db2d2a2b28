//! The three plans a vehicle holds, named by their MAVLink mission type (MISSION, FENCE,
//! RALLY): one fixed-capacity store each, transferred by the same mission protocol and each
//! replaced only whole, after validation ([`super::validate::validate_plan`]).

use super::item::StoredItem;
use super::store::{FenceStore, MissionStore, RallyStore};
use super::MissionLimits;
use mavlink::dialects::common::MavMissionType;

/// Which plan: the MAVLink mission types this vehicle stores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanKind {
    /// MAV_MISSION_TYPE_MISSION: the items flown in MISSION mode.
    Mission,
    /// MAV_MISSION_TYPE_FENCE: inclusion / exclusion polygons and circles.
    Fence,
    /// MAV_MISSION_TYPE_RALLY: RTL destinations.
    Rally,
}

impl PlanKind {
    /// The plan of a MAVLink mission type (None for ALL and anything else).
    pub fn of(t: MavMissionType) -> Option<PlanKind> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(PlanKind::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(PlanKind::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(PlanKind::Rally),
            _ => None,
        }
    }

    /// The MAVLink mission type.
    pub fn mission_type(self) -> MavMissionType {
        match self {
            PlanKind::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            PlanKind::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            PlanKind::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
        }
    }

    /// Capitalised name, the first word of the plan's STATUSTEXTs ("Fence refused: ...").
    pub fn name(self) -> &'static str {
        match self {
            PlanKind::Mission => "Mission",
            PlanKind::Fence => "Fence",
            PlanKind::Rally => "Rally",
        }
    }

    /// Most items an upload of this plan may announce: MIS_MAX_ITEMS for missions, the store's
    /// capacity otherwise.
    pub fn capacity(self, limits: &MissionLimits) -> u16 {
        match self {
            PlanKind::Mission => limits.item_capacity(),
            PlanKind::Fence => FenceStore::CAPACITY as u16,
            PlanKind::Rally => RallyStore::CAPACITY as u16,
        }
    }
}

/// The stores of the three plans.
#[derive(Clone)]
pub struct Plans {
    /// The mission.
    pub mission: MissionStore,
    /// The geofence.
    pub fence: FenceStore,
    /// The rally points.
    pub rally: RallyStore,
}

impl Plans {
    /// All three empty.
    pub const fn new() -> Self {
        Self {
            mission: MissionStore::new(),
            fence: FenceStore::new(),
            rally: RallyStore::new(),
        }
    }

    /// All three empty, built in `slot` (in place, see [`super::store::MissionBuffer::init`]).
    #[allow(unsafe_code)]
    pub fn init(slot: &mut core::mem::MaybeUninit<Self>) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made (the destructuring in
        // `_every_field_is_initialised` stops the build when a field is added).
        unsafe {
            MissionStore::init(uninit_field!(p, mission));
            FenceStore::init(uninit_field!(p, fence));
            RallyStore::init(uninit_field!(p, rally));
            &mut *p
        }
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            mission: _,
            fence: _,
            rally: _,
        } = self;
    }

    /// Number of items of `kind`.
    pub fn len(&self, kind: PlanKind) -> u16 {
        match kind {
            PlanKind::Mission => self.mission.len(),
            PlanKind::Fence => self.fence.len(),
            PlanKind::Rally => self.rally.len(),
        }
    }

    /// Checksum of `kind` (MISSION_COUNT / MISSION_ACK `opaque_id`; 0 when empty).
    pub fn opaque_id(&self, kind: PlanKind) -> u32 {
        match kind {
            PlanKind::Mission => self.mission.opaque_id(),
            PlanKind::Fence => self.fence.opaque_id(),
            PlanKind::Rally => self.rally.opaque_id(),
        }
    }

    /// Item `seq` of `kind`, if present.
    pub fn get(&self, kind: PlanKind, seq: u16) -> Option<&StoredItem> {
        match kind {
            PlanKind::Mission => self.mission.get(seq),
            PlanKind::Fence => self.fence.get(seq),
            PlanKind::Rally => self.rally.get(seq),
        }
    }

    /// Replace `kind` with already validated items.
    pub(crate) fn commit(
        &mut self,
        kind: PlanKind,
        items: impl IntoIterator<Item = StoredItem>,
        start_seq: u16,
    ) {
        match kind {
            PlanKind::Mission => self.mission.commit(items, start_seq),
            PlanKind::Fence => self.fence.commit(items, 0),
            PlanKind::Rally => self.rally.commit(items, 0),
        }
    }

    /// Empty `kind`.
    pub fn clear(&mut self, kind: PlanKind) {
        match kind {
            PlanKind::Mission => self.mission.clear(),
            PlanKind::Fence => self.fence.clear(),
            PlanKind::Rally => self.rally.clear(),
        }
    }
}

impl Default for Plans {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_kinds_round_trip_their_mission_type() {
        for k in [PlanKind::Mission, PlanKind::Fence, PlanKind::Rally] {
            assert_eq!(PlanKind::of(k.mission_type()), Some(k));
        }
        assert_eq!(PlanKind::of(MavMissionType::MAV_MISSION_TYPE_ALL), None);
        let l = MissionLimits {
            max_items: 10,
            ..MissionLimits::DEFAULT
        };
        assert_eq!(PlanKind::Mission.capacity(&l), 10);
        assert_eq!(PlanKind::Fence.capacity(&l) as usize, FenceStore::CAPACITY);
    }
}
