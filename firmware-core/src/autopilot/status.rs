//! Status and telemetry glue: the vehicle state as the telemetry builders see it
//! ([`Snapshot`]), HEARTBEAT and the streams on their schedule, messages built on request, and
//! the STATUSTEXT of medium changes.

use super::flight_mode::FlightMode;
use super::navigator::Activity;
use super::{Autopilot, HEARTBEAT_INTERVAL_US, REACHED_REPEATS};
use crate::flight::{MediumMode, ModeEvent};
use crate::link::streams::{id, STREAMS};
use crate::link::telemetry::{self, Snapshot, TargetSnapshot};
use crate::link::text::Text;
use crate::modes::Cause;
use crate::text;
use mavlink::dialects::common::*;

impl Autopilot {
    /// Send a HEARTBEAT with the next step (a mode or arming change shows at once).
    pub(super) fn send_heartbeat_now(&mut self) {
        self.next_heartbeat_us = self.now_us;
    }

    /// The vehicle state as the telemetry builders read it.
    pub(super) fn snapshot(&self) -> Snapshot<'_> {
        let system_status = if !self.armed {
            MavState::MAV_STATE_STANDBY
        } else if self.link_lost || self.fc.medium() == MediumMode::Surface {
            MavState::MAV_STATE_CRITICAL
        } else {
            MavState::MAV_STATE_ACTIVE
        };
        let landed_state = match (self.armed, self.activity) {
            (false, _) | (true, Activity::OnSurface) => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            (true, Activity::TakingOff) => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
            (true, Activity::Landing) => MavLandedState::MAV_LANDED_STATE_LANDING,
            (true, Activity::Moving) => MavLandedState::MAV_LANDED_STATE_IN_AIR,
        };
        let mut mission = self.mission.mission_current();
        mission.mission_mode = if self.mode == FlightMode::Mission {
            1
        } else {
            2
        };
        let target = if self.motors_on {
            self.navigator.last_setpoint().map(|s| TargetSnapshot {
                position_enu_m: s.position_enu_m,
                velocity_enu_m_s: s.velocity_enu_m_s,
                yaw_rad: s.yaw_rad,
            })
        } else {
            None
        };
        Snapshot {
            now_us: self.now_us,
            unix_time_at_boot_us: self.boot.unix_time_at_boot_us,
            fb: self.fb.as_ref(),
            origin: &self.origin,
            home_enu_m: self.home_enu_m,
            armed: self.armed,
            custom_mode: self.mode.custom_mode(),
            mode_flags: self.mode.base_flags(),
            system_status,
            landed_state,
            armable: self.prearm_check().is_ok(),
            battery: self.battery.state(
                self.nav_cfg.battery_capacity_mah,
                self.nav_cfg.battery_cells,
            ),
            actuators: self.actuators,
            mission,
            target,
            frames_received: self.rx_received,
            frames_dropped: self.rx_dropped,
        }
    }

    /// Build message `msg_id` as it is now (streams and REQUEST_MESSAGE).
    pub(super) fn build_message(&self, msg_id: u32) -> Option<MavMessage> {
        if msg_id == id::AUTOPILOT_VERSION {
            return Some(telemetry::autopilot_version(self.boot.system_id));
        }
        if msg_id == 0 {
            return Some(telemetry::heartbeat(&self.snapshot()));
        }
        telemetry::build(msg_id, &self.snapshot())
    }

    /// HEARTBEAT and every stream that is due at `now_us`.
    pub(super) fn emit_streams(&mut self, now_us: u64) {
        if now_us >= self.next_heartbeat_us {
            let hb = telemetry::heartbeat(&self.snapshot());
            self.tx.send(&hb);
            self.next_heartbeat_us = now_us.saturating_add(HEARTBEAT_INTERVAL_US);
        }
        let mut due = [0u32; STREAMS.len()];
        let n = self.streams.due(now_us, &mut due);
        for &msg_id in &due[..n] {
            if let Some(m) = self.build_message(msg_id) {
                self.tx.send(&m);
            }
            if msg_id == id::MISSION_CURRENT
                && self.mission.executor().state() == crate::mission::ExecState::Complete
            {
                // Repeat the last MISSION_ITEM_REACHED for a while: MAVSDK decides "finished"
                // from it, and a datagram can be lost.
                if self.reached_repeats < REACHED_REPEATS {
                    self.reached_repeats += 1;
                } else {
                    continue;
                }
                if let Some(seq) = self.mission.executor().last_reached() {
                    self.tx.send(&MavMessage::MISSION_ITEM_REACHED(
                        MISSION_ITEM_REACHED_DATA { seq },
                    ));
                }
            }
        }
    }

    /// A medium change: the plain-words STATUSTEXT ("entering water: arms flipping"), then the
    /// flight controller's own "Mode A -> B: cause" line (DEBUG), which scripts parse for the
    /// Figure 5 mode.
    pub(super) fn report_medium_event(&mut self, e: &ModeEvent) {
        let (severity, t) = medium_event_text(e);
        let line = text!("{}", e);
        self.tx.statustext(severity, t);
        if matches!(e, ModeEvent::Changed { .. }) && line != t {
            self.tx.statustext(MavSeverity::MAV_SEVERITY_DEBUG, line);
        }
        self.on_medium_event(e);
    }
}

/// STATUSTEXT of a medium event ("entering water: arms flipping").
pub fn medium_event_text(e: &ModeEvent) -> (MavSeverity, Text) {
    use MediumMode as M;
    match *e {
        ModeEvent::Changed { from, to, cause } => {
            let phrase = match (from, to) {
                // Motors off (disarmed, or a hold floating after a failed crossing): the mode
                // follows the arms.
                (M::Surface, M::Air | M::Water) if cause == Cause::Disarmed => {
                    Some("floating at surface: motors off")
                }
                (M::Air, M::EntryDecel) => Some("entering water: slowing rotors"),
                (M::EntryDecel, M::EntryFlip) => Some("entering water: arms flipping"),
                (M::EntryFlip, M::EntryDive) => Some("entering water: diving"),
                (_, M::Water) if from.is_critical() => Some("underwater"),
                (M::Water, M::ExitFlip) => Some("leaving water: arms flipping"),
                (M::ExitFlip, M::ExitAccel) => Some("leaving water: climbing out"),
                (M::ExitAccel, M::Air) => Some("in air"),
                (M::EntryDecel, M::Air) => Some("water entry cancelled: in air"),
                _ => None,
            };
            match (phrase, to) {
                (_, M::Surface) => (
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("crossing failed in {}: floating at surface", from),
                ),
                (Some(p), _) => (MavSeverity::MAV_SEVERITY_INFO, Text::of(p)),
                (None, _) => (MavSeverity::MAV_SEVERITY_INFO, text!("{}", e)),
            }
        }
        ModeEvent::Refused { .. } => (MavSeverity::MAV_SEVERITY_WARNING, text!("{}", e)),
    }
}
