//! Parameters: the store with what is read from it ([`Settings`]: the navigation config, the
//! dirty flag the host persists by, the paced PARAM_REQUEST_LIST), the PARAM_REQUEST_READ /
//! PARAM_SET microservice, and the host's interface (defaults, persisted values). A changed
//! store is handed to every part that reads it by `Autopilot::params_changed`.

use super::Autopilot;
use crate::link::command::Sender;
use crate::link::outbox::Outbox;
use crate::link::param_protocol::{self, ParamList, SetOutcome};
use crate::mission::{MissionLimits, MAX_ITEMS};
use crate::params::aliases;
use crate::params::nav::NavConfig;
use crate::params::{Group, Param, ParamError, ParamStore};
use crate::text;
use mavlink::dialects::common::*;

/// The parameter store and what is derived from it.
#[derive(Clone, Debug)]
pub(super) struct Settings {
    store: ParamStore,
    nav: NavConfig,
    /// A ground station changed a parameter the host should persist.
    dirty: bool,
    /// PARAM_REQUEST_LIST in progress.
    list: ParamList,
}

impl Settings {
    /// Every parameter at its default.
    pub(super) fn new() -> Self {
        let store = ParamStore::new();
        Self {
            nav: NavConfig::from_params(&store),
            store,
            dirty: false,
            list: ParamList::default(),
        }
    }

    /// The store.
    pub(super) fn store(&self) -> &ParamStore {
        &self.store
    }

    /// Set a parameter without the derived values (call [`Self::refresh`] after a change
    /// that may concern them).
    pub(super) fn set(&mut self, p: Param, value: f32) -> Result<(), ParamError> {
        self.store.set(p, value)
    }

    /// Navigation, failsafe and mission-limit settings.
    pub(super) fn nav(&self) -> &NavConfig {
        &self.nav
    }

    /// Re-read the derived values after a change.
    pub(super) fn refresh(&mut self) {
        self.nav = NavConfig::from_params(&self.store);
    }

    /// The mission limits of the nav group.
    pub(super) fn mission_limits(&self) -> MissionLimits {
        MissionLimits {
            max_items: self.nav.max_mission_items.min(MAX_ITEMS as u16),
            max_depth_m: self.nav.max_depth_m,
            ceiling_m: self.nav.ceiling_m,
            max_distance_m: self.nav.max_distance_m,
            acceptance_radius_m: self.nav.acceptance_radius_m,
        }
    }

    /// True once after a ground station changed a parameter.
    pub(super) fn take_dirty(&mut self) -> bool {
        core::mem::replace(&mut self.dirty, false)
    }

    /// PARAM_REQUEST_LIST: start pacing every PARAM_VALUE out behind the queue.
    pub(super) fn start_list(&mut self) {
        self.list.start();
    }

    /// The next PARAM_VALUE of a list in progress.
    pub(super) fn next_listed(&mut self) -> Option<MavMessage> {
        self.list.next(&self.store)
    }

    /// PARAM_REQUEST_READ from `from`: by index, or by name (or PX4 alias) with index -1; an
    /// unknown one gets PARAM_ERROR and a STATUSTEXT.
    pub(super) fn on_request_read(
        &self,
        r: &PARAM_REQUEST_READ_DATA,
        from: Sender,
        tx: &mut Outbox,
    ) {
        let name = r.param_id.to_str().unwrap_or("");
        let found = if r.param_index >= 0 {
            Param::from_index(r.param_index as usize).map(|p| (p, p.name()))
        } else {
            aliases::resolve(name)
        };
        match found {
            Some((p, as_name)) => tx.send(&param_protocol::param_value_as(&self.store, p, as_name)),
            None => {
                tx.send(&param_protocol::param_error(
                    name,
                    r.param_index,
                    MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                    (from.sysid, from.compid),
                ));
                tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!(
                        "PARAM_REQUEST_READ: no parameter {} / {}",
                        name,
                        r.param_index
                    ),
                );
            }
        }
    }

    /// PARAM_SET from `from`: the new value echoed; or PARAM_ERROR, the old value and a
    /// STATUSTEXT saying why not (PARAM_ERROR first: MAVSDK ends the request on it, instead of
    /// retrying on the old value until it reports a timeout). True when the store changed (the
    /// caller applies it).
    pub(super) fn on_set(&mut self, p: &PARAM_SET_DATA, from: Sender, tx: &mut Outbox) -> bool {
        let name = p.param_id.to_str().unwrap_or("");
        let to = (from.sysid, from.compid);
        match param_protocol::handle_set(&mut self.store, name, p.param_value, p.param_type) {
            SetOutcome::Changed(param, m) => {
                tx.send(&m);
                // SIM_* describe the simulated world, not the vehicle: not persisted.
                if param.group() != Group::Sim {
                    self.dirty = true;
                }
                true
            }
            SetOutcome::Refused(m, error, why) => {
                tx.send(&param_protocol::param_error(name, -1, error, to));
                tx.send(&m);
                tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why);
                false
            }
            SetOutcome::Unknown(why) => {
                tx.send(&param_protocol::param_error(
                    name,
                    -1,
                    MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                    to,
                ));
                tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why);
                false
            }
        }
    }
}

impl Autopilot {
    /// Set a parameter (used by the host to load defaults from `params/` and the persisted
    /// store). Refused values leave the old value in place. Does not mark the store dirty.
    pub fn set_param(&mut self, p: Param, value: f32) -> Result<(), ParamError> {
        self.settings.set(p, value)?;
        self.params_changed();
        Ok(())
    }

    /// Current parameter values.
    pub fn params(&self) -> &ParamStore {
        self.settings.store()
    }

    /// True once after a ground station changed a parameter, so the host can persist the store.
    pub fn take_params_dirty(&mut self) -> bool {
        self.settings.take_dirty()
    }

    /// Hand a changed store to everything that reads it (navigation, flight controller, mission
    /// limits, the blackout fault).
    pub(super) fn params_changed(&mut self) {
        self.settings.refresh();
        self.fc.apply_params(self.settings.store());
        self.mission.set_limits(self.settings.mission_limits());
        self.link.sync_blackout(self.settings.store(), &mut self.tx);
        if self.settings.store().get(Param::SIM_BAT_RESET) == 1.0 {
            // A one-shot: refill, and read 0 again.
            self.vehicle.battery.reset();
            let _ = self.settings.set(Param::SIM_BAT_RESET, 0.0);
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_INFO,
                crate::link::text::Text::of("Battery reset: full"),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GCS: Sender = Sender {
        sysid: 255,
        compid: 190,
        peer: 0,
    };

    impl Settings {
        fn on_set_test(&mut self, p: &PARAM_SET_DATA, tx: &mut Outbox) -> bool {
            self.on_set(p, GCS, tx)
        }
    }

    fn param_set(name: &str, value: f32) -> PARAM_SET_DATA {
        let mut id = [0u8; 16];
        id[..name.len()].copy_from_slice(name.as_bytes());
        PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 1,
            param_id: id.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }
    }

    #[test]
    fn test_defaults_param_set_in_range_echoes_marks_dirty_and_refreshes() {
        // GIVEN defaults
        let mut s = Settings::new();
        let mut tx = Outbox::new(1, 1);
        // WHEN NAV_RTL_ALT is set to 12
        assert!(s.on_set_test(&param_set("NAV_RTL_ALT", 12.0), &mut tx));
        // THEN the value is echoed, the store is dirty once, and refresh reads it
        assert!(matches!(
            tx.drain_messages()[..],
            [MavMessage::PARAM_VALUE(ref v)] if v.param_value == 12.0
        ));
        assert!(s.take_dirty() && !s.take_dirty());
        s.refresh();
        assert_eq!(s.nav().rtl_alt_m, 12.0);
    }

    #[test]
    fn test_defaults_param_set_out_of_range_or_sim_changes_nothing_persisted() {
        let mut s = Settings::new();
        let mut tx = Outbox::new(1, 1);
        // WHEN a value out of range is set: THEN refused: PARAM_ERROR to the sender, the old
        // value echoed, a reason said
        assert!(!s.on_set_test(&param_set("NAV_RTL_ALT", -5.0), &mut tx));
        let out = tx.drain_messages();
        assert_eq!(out.len(), 3, "{out:?}");
        assert!(matches!(&out[0], MavMessage::PARAM_ERROR(e)
            if e.error == MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
                && (e.target_system, e.target_component) == (255, 190)
                && e.param_id.to_str() == Ok("NAV_RTL_ALT")));
        assert!(matches!(&out[1], MavMessage::PARAM_VALUE(v) if v.param_value == 5.0));
        assert!(matches!(&out[2], MavMessage::STATUSTEXT(_)));
        assert!(!s.take_dirty());
        // WHEN a SIM_* parameter is set: THEN changed but not to be persisted
        assert!(s.on_set_test(&param_set("SIM_LINK_LOSS", 5.0), &mut tx));
        assert!(!s.take_dirty());
    }

    #[test]
    fn test_defaults_refusal_longer_than_one_statustext_arrives_whole() {
        let mut s = Settings::new();
        let mut tx = Outbox::new(1, 1);
        let mut set = param_set("FS_LINK_ACT", 7.0);
        set.param_type = MavParamType::MAV_PARAM_TYPE_INT32;
        set.param_value = f32::from_bits(7);
        assert!(!s.on_set_test(&set, &mut tx));
        assert_eq!(
            tx.drain_texts(),
            ["FS_LINK_ACT refused: 7 not a whole number in [0, 3]"]
        );
    }

    #[test]
    fn test_defaults_param_request_read_unknown_name_says_so() {
        let s = Settings::new();
        let mut tx = Outbox::new(1, 1);
        let mut id = [0u8; 16];
        id[..4].copy_from_slice(b"NOPE");
        s.on_request_read(
            &PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: 1,
                target_component: 1,
                param_id: id.into(),
            },
            GCS,
            &mut tx,
        );
        let out = tx.drain_messages();
        assert!(matches!(&out[0], MavMessage::PARAM_ERROR(e)
            if e.error == MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST && e.param_index == -1));
        assert!(matches!(&out[1], MavMessage::STATUSTEXT(t)
            if t.text.to_str().unwrap().starts_with("PARAM_REQUEST_READ: no parameter NOPE")));
    }

    #[test]
    fn test_defaults_px4_alias_reads_under_its_own_name_and_sets_the_target() {
        let mut s = Settings::new();
        let mut tx = Outbox::new(1, 1);
        let mut id = [0u8; 16];
        id[..15].copy_from_slice(b"MIS_TAKEOFF_ALT");
        s.on_request_read(
            &PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: 1,
                target_component: 1,
                param_id: id.into(),
            },
            GCS,
            &mut tx,
        );
        assert!(
            matches!(&tx.drain_messages()[..], [MavMessage::PARAM_VALUE(v)]
            if v.param_id.to_str() == Ok("MIS_TAKEOFF_ALT") && v.param_value == 2.5)
        );
        assert!(s.on_set_test(&param_set("MIS_TAKEOFF_ALT", 4.0), &mut tx));
        assert!(s.take_dirty());
        s.refresh();
        assert_eq!(s.nav().takeoff_alt_m, 4.0);
    }
}
