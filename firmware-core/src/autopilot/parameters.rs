//! Parameters: the host's interface to the store (defaults, persisted values), the
//! PARAM_REQUEST_READ / PARAM_SET microservice (PARAM_REQUEST_LIST is paced out by
//! [`crate::link::param_protocol::ParamList`] in `poll_transmit`), and applying a changed store
//! to every part that reads it.

use super::Autopilot;
use crate::link::mission_protocol::ProtocolTiming;
use crate::link::param_protocol::{self, SetOutcome};
use crate::mission::{MissionLimits, MAX_ITEMS};
use crate::params::nav::NavConfig;
use crate::params::{Group, Param, ParamError, ParamStore};
use crate::text;
use mavlink::dialects::common::*;

impl Autopilot {
    /// Set a parameter (used by the host to load defaults from `params/` and the persisted
    /// store). Refused values leave the old value in place. Does not mark the store dirty.
    pub fn set_param(&mut self, p: Param, value: f32) -> Result<(), ParamError> {
        self.params.set(p, value)?;
        self.params_changed();
        Ok(())
    }

    /// Current parameter values.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// True once after a ground station changed a parameter, so the host can persist the store.
    pub fn take_params_dirty(&mut self) -> bool {
        core::mem::replace(&mut self.params_dirty, false)
    }

    /// Hand a changed store to everything that reads it (navigation, flight controller, mission
    /// limits, the blackout fault).
    pub(super) fn params_changed(&mut self) {
        self.nav_cfg = NavConfig::from_params(&self.params);
        self.fc.apply_params(&self.params);
        self.mission.set_limits(MissionLimits {
            max_items: self.nav_cfg.max_mission_items.min(MAX_ITEMS as u16),
            max_depth_m: self.nav_cfg.max_depth_m,
            ceiling_m: self.nav_cfg.ceiling_m,
            max_distance_m: self.nav_cfg.max_distance_m,
            acceptance_radius_m: self.nav_cfg.acceptance_radius_m,
        });
        self.mission.set_timing(ProtocolTiming::DEFAULT);
        self.sync_blackout();
    }

    /// PARAM_REQUEST_READ: by index, or by name with index -1.
    pub(super) fn on_param_request_read(&mut self, r: &PARAM_REQUEST_READ_DATA) {
        let p = if r.param_index >= 0 {
            Param::from_index(r.param_index as usize)
        } else {
            r.param_id.to_str().ok().and_then(Param::from_name)
        };
        match p {
            Some(p) => self.tx.send(&param_protocol::param_value(&self.params, p)),
            None => self.tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!(
                    "PARAM_REQUEST_READ: no parameter {} / {}",
                    r.param_id.to_str().unwrap_or("?"),
                    r.param_index
                ),
            ),
        }
    }

    /// PARAM_SET: the new value echoed, or the old one and a STATUSTEXT saying why not.
    pub(super) fn on_param_set(&mut self, p: &PARAM_SET_DATA) {
        let name = p.param_id.to_str().unwrap_or("");
        match param_protocol::handle_set(&mut self.params, name, p.param_value, p.param_type) {
            SetOutcome::Changed(param, m) => {
                self.tx.send(&m);
                // SIM_* describe the simulated world, not the vehicle: not persisted.
                if param.group() != Group::Sim {
                    self.params_dirty = true;
                }
                self.params_changed();
            }
            SetOutcome::Refused(m, why) => {
                self.tx.send(&m);
                self.tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why);
            }
            SetOutcome::Unknown(why) => {
                self.tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why);
            }
        }
    }
}
