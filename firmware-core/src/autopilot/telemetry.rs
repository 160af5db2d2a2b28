//! Telemetry: the schedule of what the vehicle sends unasked ([`Telemetry`]: HEARTBEAT at 1 Hz,
//! and at once after a mode or arming change; the streams at their intervals), the vehicle state
//! as the message builders of [`crate::link::telemetry`] read it ([`Snapshot`]), messages built
//! on request, and the STATUSTEXT of medium changes.

use super::flight_mode::FlightMode;
use super::mode_arming::prearm_check;
use super::navigator::Activity;
use super::{Autopilot, HEARTBEAT_INTERVAL_US};
use crate::flight::{MediumMode, ModeEvent};
use crate::link::outbox::Outbox;
use crate::link::streams::{id, IntervalError, StreamScheduler, STREAMS};
use crate::link::telemetry::{self, Snapshot, TargetSnapshot};
use crate::link::text::Text;
use crate::modes::Cause;
use crate::text;
use mavlink::dialects::common::*;

/// Most messages due at once: HEARTBEAT and every stream.
pub(super) const MAX_DUE: usize = STREAMS.len() + 1;

/// When HEARTBEAT and each stream are due.
#[derive(Clone, Debug)]
pub(super) struct Telemetry {
    streams: StreamScheduler,
    next_heartbeat_us: u64,
}

impl Telemetry {
    /// Default rates; the first HEARTBEAT with the first step.
    pub(super) fn new() -> Self {
        Self {
            streams: StreamScheduler::new(),
            next_heartbeat_us: 0,
        }
    }

    /// Send a HEARTBEAT with the step at `now_us` (a mode or arming change shows at once).
    pub(super) fn heartbeat_now(&mut self, now_us: u64) {
        self.next_heartbeat_us = now_us;
    }

    /// Message ids due at `now_us` written to `out` (0, HEARTBEAT, first; then the streams in
    /// table order); returns how many. Each is rescheduled.
    pub(super) fn due(&mut self, now_us: u64, out: &mut [u32; MAX_DUE]) -> usize {
        let mut n = 0;
        if now_us >= self.next_heartbeat_us {
            out[0] = 0;
            n = 1;
            self.next_heartbeat_us = now_us.saturating_add(HEARTBEAT_INTERVAL_US);
        }
        let mut streams = [0u32; STREAMS.len()];
        let k = self.streams.due(now_us, &mut streams);
        out[n..n + k].copy_from_slice(&streams[..k]);
        n + k
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL (see [`StreamScheduler::set_interval`]).
    pub(super) fn set_interval(
        &mut self,
        now_us: u64,
        msg_id: u32,
        interval_us: f32,
    ) -> Result<(), IntervalError> {
        self.streams.set_interval(now_us, msg_id, interval_us)
    }

    /// MESSAGE_INTERVAL.interval_us of `msg_id`: the interval, -1 when off, 0 when not sent.
    pub(super) fn message_interval_us(&self, msg_id: u32) -> i32 {
        if msg_id == 0 {
            return HEARTBEAT_INTERVAL_US as i32;
        }
        match self.streams.interval_us(msg_id) {
            Some(0) => -1,
            Some(i) => i as i32,
            None => 0,
        }
    }
}

impl Autopilot {
    /// The vehicle state as the telemetry builders read it.
    pub(super) fn snapshot(&self) -> Snapshot<'_> {
        let armed = self.modes.armed();
        let mode = self.modes.mode();
        let system_status = if !armed {
            MavState::MAV_STATE_STANDBY
        } else if self.link.is_lost() || self.fc.medium() == MediumMode::Surface {
            MavState::MAV_STATE_CRITICAL
        } else {
            MavState::MAV_STATE_ACTIVE
        };
        let landed_state = match (armed, self.guidance.activity()) {
            (false, _) | (true, Activity::OnSurface) => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            (true, Activity::TakingOff) => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
            (true, Activity::Landing) => MavLandedState::MAV_LANDED_STATE_LANDING,
            (true, Activity::Moving) => MavLandedState::MAV_LANDED_STATE_IN_AIR,
        };
        let mut mission = self.mission.service().mission_current();
        mission.mission_mode = if mode == FlightMode::Mission { 1 } else { 2 };
        let target = if self.guidance.motors_on() {
            self.guidance.last_setpoint().map(|s| TargetSnapshot {
                position_enu_m: s.position_enu_m,
                velocity_enu_m_s: s.velocity_enu_m_s,
                yaw_rad: s.yaw_rad,
            })
        } else {
            None
        };
        let battery = self.battery_state();
        let (frames_received, frames_dropped) = self.link.rx_counts();
        Snapshot {
            now_us: self.vehicle.now_us,
            unix_time_at_boot_us: self.boot.unix_time_at_boot_us,
            fb: self.vehicle.fb.as_ref(),
            origin: &self.origin,
            home_enu_m: self.guidance.home_enu_m(),
            armed,
            custom_mode: mode.custom_mode(),
            mode_flags: mode.base_flags(),
            system_status,
            landed_state,
            armable: prearm_check(self.vehicle.fb.as_ref(), self.settings.nav(), &battery).is_ok(),
            battery,
            actuators: self.vehicle.actuators,
            mission,
            target,
            frames_received,
            frames_dropped,
            fence: self.fence_telemetry(),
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

    /// HEARTBEAT and every stream that is due at `now_us`; with MISSION_CURRENT after a
    /// mission completed, its last MISSION_ITEM_REACHED again.
    pub(super) fn emit_telemetry(&mut self, now_us: u64) {
        let mut due = [0u32; MAX_DUE];
        let n = self.telemetry.due(now_us, &mut due);
        for &msg_id in &due[..n] {
            if let Some(m) = self.build_message(msg_id) {
                self.tx.send(&m);
            }
            if msg_id == id::MISSION_CURRENT {
                if let Some(seq) = self.mission.reached_repeat() {
                    self.tx.send(&MavMessage::MISSION_ITEM_REACHED(
                        MISSION_ITEM_REACHED_DATA { seq },
                    ));
                }
            }
        }
    }
}

/// A medium change: the plain-words STATUSTEXT ("entering water: arms flipping"), then the
/// flight controller's own "Mode A -> B: cause" line (DEBUG), which scripts parse for the
/// Figure 5 mode.
pub(super) fn say_medium_event(e: &ModeEvent, tx: &mut Outbox) {
    let (severity, t) = medium_event_text(e);
    let line = text!("{}", e);
    tx.statustext(severity, t);
    if matches!(e, ModeEvent::Changed { .. }) && line != t {
        tx.statustext(MavSeverity::MAV_SEVERITY_DEBUG, line);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn due_at(t: &mut Telemetry, now_us: u64) -> std::vec::Vec<u32> {
        let mut out = [0; MAX_DUE];
        let n = t.due(now_us, &mut out);
        out[..n].to_vec()
    }

    #[test]
    fn test_boot_first_step_heartbeat_first_then_once_a_second() {
        // GIVEN a fresh schedule
        let mut t = Telemetry::new();
        // WHEN the first step comes: THEN HEARTBEAT leads
        assert_eq!(due_at(&mut t, 0)[0], 0);
        // AND the next one only a second later
        assert!(!due_at(&mut t, 999_999).contains(&0));
        assert_eq!(due_at(&mut t, 1_000_000)[0], 0);
    }

    #[test]
    fn test_between_heartbeats_heartbeat_now_sends_with_the_next_step() {
        // GIVEN a HEARTBEAT just sent
        let mut t = Telemetry::new();
        due_at(&mut t, 0);
        // WHEN a change asks for one at 0.3 s
        t.heartbeat_now(300_000);
        // THEN it goes with that step, and the 1 Hz rhythm restarts from there
        assert_eq!(due_at(&mut t, 300_000)[0], 0);
        assert!(!due_at(&mut t, 1_000_000).contains(&0));
        assert!(due_at(&mut t, 1_300_000).contains(&0));
    }

    #[test]
    fn test_default_streams_message_interval_reports_each() {
        let mut t = Telemetry::new();
        assert_eq!(t.message_interval_us(0), 1_000_000);
        assert_eq!(t.message_interval_us(id::ATTITUDE), 100_000);
        assert_eq!(t.message_interval_us(id::AUTOPILOT_VERSION), -1);
        assert_eq!(t.message_interval_us(9999), 0);
        t.set_interval(0, id::ATTITUDE, -1.0).unwrap();
        assert_eq!(t.message_interval_us(id::ATTITUDE), -1);
    }

    #[test]
    fn test_crossing_step_medium_event_says_it_twice_in_plain_words_then_debug() {
        let mut tx = Outbox::new(1, 1);
        say_medium_event(
            &ModeEvent::Changed {
                from: MediumMode::EntryDecel,
                to: MediumMode::EntryFlip,
                cause: Cause::RotorsSlowed,
            },
            &mut tx,
        );
        assert_eq!(
            tx.drain_texts(),
            [
                "entering water: arms flipping",
                "Mode ENTRY_DECEL -> ENTRY_FLIP: rotors slowed"
            ]
        );
    }
}
