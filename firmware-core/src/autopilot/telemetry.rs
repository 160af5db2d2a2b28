//! Telemetry: the schedule of what the vehicle sends unasked ([`Telemetry`]: HEARTBEAT, each
//! followed by CURRENT_MODE, at 1 Hz and at once after a mode or arming change; the streams at
//! their intervals), the vehicle state as the message builders of [`crate::link::telemetry`]
//! read it ([`Snapshot`]), messages built on request (AVAILABLE_MODES among them), and the
//! STATUSTEXT of medium changes.

use super::flight_mode::FlightMode;
use super::mode_arming::prearm_check;
use super::navigator::Activity;
use super::{Autopilot, HEARTBEAT_INTERVAL_US};
use crate::flight::{MediumMode, ModeEvent};
use crate::link::outbox::Outbox;
use crate::link::streams::{id, IntervalError, StreamScheduler, STREAMS};
use crate::link::telemetry::{self, Snapshot, TargetSnapshot};
use crate::link::text::Text;
use crate::modes::{Cause, Refusal};
use crate::text;
use mavlink::dialects::common::*;
use mavlink::MessageData;

/// Most messages due at once: HEARTBEAT and every stream.
pub(super) const MAX_DUE: usize = STREAMS.len() + 1;
/// Average interval of link time between periodic sends of one message, at least [us]: 250 a
/// second. The rates are in simulated time, so far above real time they would flood ground
/// stations with more than they can read (their sockets overflow and replies are lost); beyond
/// this a stream is thinned. Up to 25x no stream of the default table (10 Hz at most) reaches
/// it; a host without a link clock (link time = simulated time, streams at most 100 Hz) never
/// does.
pub(super) const LINK_INTERVAL_US: u64 = 4_000;
/// Sends of one message that may come faster than that in a burst (a host catching up after a
/// stall runs many steps in little wall time).
pub(super) const LINK_BURST: u64 = 10;

/// Generic cell rate algorithm over link time: true (and the allowance used) if a send at
/// `now_us` keeps to one per [`LINK_INTERVAL_US`] on average with bursts of [`LINK_BURST`].
/// `tat_us` is the theoretical arrival time of the next send.
fn admit(tat_us: &mut u64, now_us: u64) -> bool {
    // Saturating: a link clock near u64::MAX (a host's time jump) must not wrap and flood.
    if *tat_us > now_us.saturating_add(LINK_BURST * LINK_INTERVAL_US) {
        return false;
    }
    *tat_us = (*tat_us).max(now_us).saturating_add(LINK_INTERVAL_US);
    true
}
/// AVAILABLE_MODES (435).
pub(super) const AVAILABLE_MODES_ID: u32 = AVAILABLE_MODES_DATA::ID;
/// CURRENT_MODE (436).
pub(super) const CURRENT_MODE_ID: u32 = CURRENT_MODE_DATA::ID;
/// AVAILABLE_MODES_MONITOR (437).
pub(super) const AVAILABLE_MODES_MONITOR_ID: u32 = AVAILABLE_MODES_MONITOR_DATA::ID;

/// When HEARTBEAT and each stream are due.
#[derive(Clone, Debug)]
pub(super) struct Telemetry {
    streams: StreamScheduler,
    /// Next HEARTBEAT by simulated time [us].
    next_heartbeat_us: u64,
    /// Next HEARTBEAT by link time [us]: ground stations declare a vehicle lost after a few
    /// seconds of their own clock without one, so a simulation slower than real time still
    /// sends one every second of link time.
    next_heartbeat_link_us: u64,
    /// AVAILABLE_MODES asked for by MAV_CMD_REQUEST_MESSAGE, sent with the next step (after the
    /// request's COMMAND_ACK): 0 every mode, else that index (from 1).
    modes_requested: Option<u8>,
    /// A HEARTBEAT was asked for now (a mode or arming change): exempt from the link-time rate.
    heartbeat_forced: bool,
    /// [`admit`]'s state of each stream (in [`STREAMS`] order) and of the HEARTBEAT [us].
    stream_tat_us: [u64; STREAMS.len()],
    heartbeat_tat_us: u64,
}

impl Telemetry {
    /// Default rates; the first HEARTBEAT with the first step.
    pub(super) fn new() -> Self {
        Self {
            streams: StreamScheduler::new(),
            next_heartbeat_us: 0,
            next_heartbeat_link_us: 0,
            modes_requested: None,
            heartbeat_forced: false,
            stream_tat_us: [0; STREAMS.len()],
            heartbeat_tat_us: 0,
        }
    }

    /// AVAILABLE_MODES `index` (0: every mode) goes out with the next step.
    pub(super) fn request_modes(&mut self, index: u8) {
        // A request for every mode covers one for a single mode.
        self.modes_requested = match self.modes_requested {
            Some(0) => Some(0),
            Some(i) if i != index => Some(0),
            _ => Some(index),
        };
    }

    /// Send a HEARTBEAT with the step at `now_us` (a mode or arming change shows at once).
    pub(super) fn heartbeat_now(&mut self, now_us: u64) {
        self.next_heartbeat_us = now_us;
        self.heartbeat_forced = true;
    }

    /// Message ids due at simulated time `now_us`, link time `link_us`, written to `out` (0,
    /// HEARTBEAT, first: once a second of either; then the streams in table order, by simulated
    /// time); returns how many. Each is rescheduled. A periodic message over its rate in link
    /// time ([`admit`]) is skipped this time.
    pub(super) fn due(&mut self, now_us: u64, link_us: u64, out: &mut [u32; MAX_DUE]) -> usize {
        let mut n = 0;
        if now_us >= self.next_heartbeat_us || link_us >= self.next_heartbeat_link_us {
            self.next_heartbeat_us = now_us.saturating_add(HEARTBEAT_INTERVAL_US);
            self.next_heartbeat_link_us = link_us.saturating_add(HEARTBEAT_INTERVAL_US);
            let admitted = admit(&mut self.heartbeat_tat_us, link_us);
            if self.heartbeat_forced || admitted {
                out[0] = 0;
                n = 1;
            }
            self.heartbeat_forced = false;
        }
        let mut streams = [0u32; STREAMS.len()];
        let k = self.streams.due(now_us, &mut streams);
        for &msg_id in &streams[..k] {
            let Some(i) = StreamScheduler::index_of(msg_id) else {
                continue;
            };
            if admit(&mut self.stream_tat_us[i], link_us) {
                out[n] = msg_id;
                n += 1;
            }
        }
        n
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
            sensors: self.vehicle.sensors,
            origin: &self.origin,
            home_enu_m: self.guidance.home_enu_m(),
            armed,
            custom_mode: mode.custom_mode(),
            mode_flags: mode.base_flags(),
            standard_mode: mode.standard_mode(),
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
        match msg_id {
            id::AUTOPILOT_VERSION => Some(telemetry::autopilot_version(self.boot.system_id)),
            0 => Some(telemetry::heartbeat(&self.snapshot())),
            CURRENT_MODE_ID => Some(telemetry::current_mode(&self.snapshot())),
            AVAILABLE_MODES_MONITOR_ID => Some(telemetry::available_modes_monitor()),
            _ => telemetry::build(msg_id, &self.snapshot()),
        }
    }

    /// Whether MAV_CMD_REQUEST_MESSAGE can answer `msg_id` (HEARTBEAT, the streams and the
    /// messages built on request).
    pub(super) fn can_request(msg_id: u32) -> bool {
        matches!(
            msg_id,
            0 | AVAILABLE_MODES_ID | CURRENT_MODE_ID | AVAILABLE_MODES_MONITOR_ID
        ) || StreamScheduler::index_of(msg_id).is_some()
    }

    /// MAV_CMD_REQUEST_MESSAGE of AVAILABLE_MODES: param2 0 (or unset) every mode, else the
    /// index (from 1) of one. Sent with the next step; false for an index out of range.
    pub(super) fn request_available_modes(&mut self, param2: Option<f32>) -> bool {
        let index = param2.unwrap_or(0.0);
        let n = FlightMode::ALL.len() as f32;
        if !(0.0..=n).contains(&index) || libm::truncf(index) != index {
            return false;
        }
        self.telemetry.request_modes(index as u8);
        true
    }

    /// AVAILABLE_MODES of mode `index` (from 1).
    fn available_mode(index: u8) -> Option<MavMessage> {
        let m = *FlightMode::ALL.get(usize::from(index).checked_sub(1)?)?;
        let info = telemetry::ModeInfo {
            custom_mode: m.custom_mode(),
            standard_mode: m.standard_mode(),
            properties: m.properties(),
            name: m.custom_name(),
        };
        Some(telemetry::available_mode(
            &info,
            index,
            FlightMode::ALL.len() as u8,
        ))
    }

    /// HEARTBEAT (and CURRENT_MODE) and every stream that is due at `now_us`; with
    /// MISSION_CURRENT after a mission completed, its last MISSION_ITEM_REACHED again; the
    /// AVAILABLE_MODES asked for.
    pub(super) fn emit_telemetry(&mut self, now_us: u64) {
        if let Some(index) = self.telemetry.modes_requested.take() {
            let range = if index == 0 {
                1..=FlightMode::ALL.len() as u8
            } else {
                index..=index
            };
            for i in range {
                if let Some(m) = Self::available_mode(i) {
                    self.tx.send(&m);
                }
            }
        }
        let mut due = [0u32; MAX_DUE];
        let n = self.telemetry.due(now_us, self.link.now_us(), &mut due);
        for &msg_id in &due[..n] {
            if let Some(m) = self.build_message(msg_id) {
                self.tx.send(&m);
            }
            if msg_id == 0 {
                if let Some(m) = self.build_message(CURRENT_MODE_ID) {
                    self.tx.send(&m);
                }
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
        // Waiting for level is normal before a crossing: info, not a warning.
        ModeEvent::Refused {
            why: Refusal::Tilted,
            ..
        } => (MavSeverity::MAV_SEVERITY_INFO, text!("{}", e)),
        ModeEvent::Refused { .. } => (MavSeverity::MAV_SEVERITY_WARNING, text!("{}", e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn due_at(t: &mut Telemetry, now_us: u64) -> std::vec::Vec<u32> {
        due_at_link(t, now_us, now_us)
    }

    fn due_at_link(t: &mut Telemetry, now_us: u64, link_us: u64) -> std::vec::Vec<u32> {
        let mut out = [0; MAX_DUE];
        let n = t.due(now_us, link_us, &mut out);
        out[..n].to_vec()
    }

    /// ATTITUDE (10 Hz simulated) and HEARTBEAT sent over `sim_s` of simulated time in 10 ms
    /// steps, link time running `link_per_sim` as fast.
    fn attitude_and_heartbeats(sim_s: u64, link_per_sim: f64) -> (usize, usize) {
        let mut t = Telemetry::new();
        let mut sent = std::vec::Vec::new();
        for k in 0..=sim_s * 100 {
            let sim = k * 10_000;
            sent.extend(due_at_link(&mut t, sim, (sim as f64 * link_per_sim) as u64));
        }
        let count = |id: u32| sent.iter().filter(|&&m| m == id).count();
        (count(id::ATTITUDE), count(0))
    }

    #[test]
    fn test_far_above_real_time_periodic_messages_are_thinned_to_their_link_rate() {
        // GIVEN a host at 1000x: 100 s of simulated time in 100 ms of link time
        // WHEN ATTITUDE is due 1000 times and HEARTBEAT 100 times by simulated time
        let (att, hb) = attitude_and_heartbeats(100, 1e-3);
        // THEN each goes out at most once per LINK_INTERVAL_US of link time, plus a burst
        let most = (100_000 / LINK_INTERVAL_US + LINK_BURST + 1) as usize;
        assert!(att <= most && att >= most - 2, "{att} of at most {most}");
        assert!(hb <= most, "{hb}");
        // AND at 20x (ATTITUDE 200 a second of link time) nothing is skipped
        let all = attitude_and_heartbeats(100, 1.0);
        assert_eq!(all, (1000, 101));
        assert_eq!(attitude_and_heartbeats(100, 1.0 / 20.0), all);
        // AND a forced HEARTBEAT (a mode change) goes at once, over the rate or not
        let mut t = Telemetry::new();
        for k in 0..100u64 {
            due_at_link(&mut t, k * 1_000_000, k);
        }
        t.heartbeat_now(100_000_000);
        assert_eq!(due_at_link(&mut t, 100_000_000, 100)[0], 0);
    }

    #[test]
    fn test_slower_than_real_time_heartbeat_once_a_second_of_link_time() {
        // GIVEN a simulation at a tenth of real time: HEARTBEAT sent at 0
        let mut t = Telemetry::new();
        assert_eq!(due_at_link(&mut t, 0, 0)[0], 0);
        // WHEN 0.1 s of simulated time is 1 s of link time
        // THEN the next HEARTBEAT goes then, not after 1 s simulated
        assert!(!due_at_link(&mut t, 50_000, 500_000).contains(&0));
        assert_eq!(due_at_link(&mut t, 100_000, 1_000_000)[0], 0);
        // AND at a speedup the simulated second comes first, as before
        assert!(!due_at_link(&mut t, 1_099_999, 1_010_000).contains(&0));
        assert_eq!(due_at_link(&mut t, 1_100_000, 1_010_000)[0], 0);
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
