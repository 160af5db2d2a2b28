//! The mission run: the glue around the [`MissionService`]. In Mission mode its sequencer says
//! what to do now ([`NavCommand`]), which becomes a navigator task ([`MissionRun::update`]);
//! its events become MISSION_ITEM_REACHED, MISSION_CURRENT and STATUSTEXT, and its completion
//! ends the mode ([`MissionRun::on_event`]: disarm at the surface, finish a final landing or
//! return in its own mode, or hold). After completion the last MISSION_ITEM_REACHED is repeated
//! with MISSION_CURRENT ([`MissionRun::reached_repeat`]).
//!
//! What a mission-protocol message asks of the vehicle is here too (`Autopilot::on_mission_*`):
//! a mission cleared while in MISSION leaves it for HOLD (the clear is accepted, as the MAVLink
//! protocol and PX4 do; the funnel says `Mode HOLD: mission cleared`); a guided go-to
//! (MISSION_ITEM with current = 2, MAVProxy's `guided`) is flown in HOLD, as DO_REPOSITION,
//! or refused, and answered with MISSION_ACK.

use super::flight_mode::FlightMode;
use super::guidance::{check_target, Situation};
use super::mode_arming::Change;
use super::navigator::Task;
use super::Autopilot;
use crate::frames::GeoOrigin;
use crate::link::command::Sender;
use crate::link::mission_messages::{ack, refusal_text, Partner};
use crate::link::mission_protocol::{GuidedGoto, ProtocolTiming};
use crate::link::mission_raw::{self, RawMission};
use crate::link::outbox::Outbox;
use crate::link::text::Text;
use crate::mission::validate::validate_item;
use crate::mission::{
    fence, ExecState, MissionEvent, MissionLimits, MissionService, NavCommand, Notice, PlanKind,
};
use crate::params::nav::NavConfig;
use crate::text;
use mavlink::dialects::common::{MavMessage, MavMissionResult, MavMissionType, MavSeverity};
use mavlink::MavHeader;

/// Times the last MISSION_ITEM_REACHED is repeated (with MISSION_CURRENT, 1 Hz) after a
/// mission completes: MAVSDK decides "finished" from it, and a datagram can be lost.
const REACHED_REPEATS: u8 = 10;

/// What the navigator is told.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum NavUpdate {
    /// Start a new task.
    Set(Task),
    /// Move the target of the task in progress.
    Update(Task),
}

/// The mission service and the run's own bookkeeping.
#[derive(Clone)]
pub(super) struct MissionRun {
    service: MissionService,
    /// A hold was started for the sequencer's current Hold / Done (started once, not every step).
    holding: bool,
    /// MISSION_ITEM_REACHED repeats sent since the mission completed.
    reached_repeats: u8,
}

impl MissionRun {
    /// No mission (tests; the autopilot builds it in place, [`Self::init`]).
    #[cfg(test)]
    pub(super) const fn new() -> Self {
        Self {
            service: MissionService::new(),
            holding: false,
            reached_repeats: 0,
        }
    }

    /// No mission, built in `slot` (in place, see [`MissionService::init`]).
    #[allow(unsafe_code)]
    pub(super) fn init(slot: &mut core::mem::MaybeUninit<Self>) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made (the destructuring in
        // `_every_field_is_initialised` stops the build when a field is added).
        unsafe {
            MissionService::init(uninit_field!(p, service));
            core::ptr::addr_of_mut!((*p).holding).write(false);
            core::ptr::addr_of_mut!((*p).reached_repeats).write(0);
            &mut *p
        }
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            service: _,
            holding: _,
            reached_repeats: _,
        } = self;
    }

    /// The service (store, executor, protocol), read-only.
    pub(super) fn service(&self) -> &MissionService {
        &self.service
    }

    /// The service, for the host's persistence (restore at boot, the changed plans).
    pub(super) fn service_mut(&mut self) -> &mut MissionService {
        &mut self.service
    }

    /// New limits from the parameter table (and the protocol's timing).
    pub(super) fn set_limits(&mut self, limits: MissionLimits) {
        self.service.set_limits(limits);
        self.service.set_timing(ProtocolTiming::DEFAULT);
    }

    /// A mission-protocol message at link time `link_now`; replies go out through `tx`.
    pub(super) fn handle(
        &mut self,
        link_now: u64,
        header: &MavHeader,
        msg: &MavMessage,
        origin: &GeoOrigin,
        tx: &mut Outbox,
    ) {
        self.service
            .handle(link_now, header, msg, origin, &mut |m| tx.send(&m));
    }

    /// A mission frame the dialect could not parse, from `to`: answered at once (MISSION_ACK
    /// UNSUPPORTED, a raw frame when its mission type is unknown).
    pub(super) fn handle_raw(&mut self, to: Partner, raw: &RawMission, tx: &mut Outbox) {
        let echo = self.service.handle_raw(to, raw, &mut |m| tx.send(&m));
        if let Some(mission_type) = echo {
            let h = tx.header();
            let result = MavMissionResult::MAV_MISSION_UNSUPPORTED;
            tx.push(mission_raw::raw_ack(h, to, result, mission_type));
        }
    }

    /// Next notice of the mission service (a cleared mission, a guided go-to).
    pub(super) fn take_notice(&mut self) -> Option<Notice> {
        self.service.take_notice()
    }

    /// Upload retries and timeouts at link time `link_now`.
    pub(super) fn poll(&mut self, link_now: u64, tx: &mut Outbox) {
        self.service.poll(link_now, &mut |m| tx.send(&m));
    }

    /// DO_SET_MISSION_CURRENT / MISSION_START's item (see [`MissionService::set_current`]).
    pub(super) fn set_current(&mut self, seq: Option<u16>, reset: bool, tx: &mut Outbox) -> bool {
        self.service.set_current(seq, reset, &mut |m| tx.send(&m))
    }

    /// Restart at item `seq` (MISSION_START while in Mission mode).
    pub(super) fn restart_at(&mut self, now_us: u64, seq: u16) {
        self.service.start(now_us, seq);
    }

    /// Mission mode entered (armed): resume at the current item, or from the first when the
    /// mission was complete.
    pub(super) fn enter(&mut self, now_us: u64) {
        let ex = self.service.executor();
        let from = match ex.state() {
            ExecState::Complete => 0,
            _ => ex.current_seq(),
        };
        self.service.start(now_us, from);
    }

    /// A mode's task started: the next Hold / Done starts its own hold.
    pub(super) fn forget_hold(&mut self) {
        self.holding = false;
    }

    /// Mission mode left: pause (entering it again resumes).
    pub(super) fn pause(&mut self) {
        self.service.pause();
    }

    /// One sequencer step in Mission mode (armed) at `now_us`, with the vehicle's situation
    /// `sit` and the navigator's `task`: what the navigator is told, if anything.
    pub(super) fn update(
        &mut self,
        now_us: u64,
        sit: &Situation,
        task: Task,
        cfg: &NavConfig,
    ) -> Option<NavUpdate> {
        let fb = sit.feedback();
        let cmd = self
            .service
            .update(now_us, fb.position_enu_m, sit.home_enu_m);
        let yaw_now = fb.euler_rad[2];
        let p = fb.position_enu_m;
        let xy = [p[0], p[1]];
        if !matches!(cmd, NavCommand::Hold | NavCommand::Done) {
            self.holding = false;
        }
        match cmd {
            NavCommand::Goto {
                position_enu_m,
                speed_m_s,
                yaw_rad,
            } => {
                let current_yaw = match task {
                    Task::Goto { yaw_rad, .. } => yaw_rad,
                    _ => yaw_now,
                };
                Some(NavUpdate::Update(Task::Goto {
                    target_enu_m: position_enu_m,
                    yaw_rad: yaw_rad.unwrap_or(current_yaw),
                    speed_m_s: speed_m_s.or(sit.speed_m_s),
                }))
            }
            NavCommand::Takeoff { altitude_m } => {
                let same = matches!(task, Task::Takeoff { altitude_m: a, .. } if a == altitude_m);
                (!same).then_some(NavUpdate::Set(Task::Takeoff {
                    xy,
                    altitude_m,
                    yaw_rad: yaw_now,
                }))
            }
            NavCommand::Land => {
                (!matches!(task, Task::Land { .. })).then_some(NavUpdate::Set(Task::Land {
                    xy,
                    yaw_rad: yaw_now,
                }))
            }
            NavCommand::ReturnToLaunch => {
                (!matches!(task, Task::Rtl { .. })).then(|| NavUpdate::Set(sit.rtl_task(cfg)))
            }
            // The last item done: a landing or return in progress finishes (see on_event),
            // anything else holds.
            NavCommand::Done if matches!(task, Task::Land { .. } | Task::Rtl { .. }) => None,
            NavCommand::Hold | NavCommand::Done => {
                if self.holding {
                    return None;
                }
                self.holding = true;
                Some(NavUpdate::Set(sit.hold_here()))
            }
        }
    }

    /// Next sequencer event.
    pub(super) fn take_event(&mut self) -> Option<MissionEvent> {
        self.service.take_event()
    }

    /// Report a sequencer event (MISSION_ITEM_REACHED, MISSION_CURRENT, STATUSTEXT) and, when
    /// it completes the mission flown in `mode`, the change that ends it: disarm at the surface;
    /// a final landing or return (the navigator's `task`) goes on in LAND or RTL, which disarm
    /// at the surface; anything else holds where it ended.
    pub(super) fn on_event(
        &mut self,
        e: &MissionEvent,
        mode: FlightMode,
        sit: &Situation,
        task: Task,
        tx: &mut Outbox,
    ) -> Option<Change> {
        self.service.report(e, &mut |m| tx.send(&m));
        if *e != MissionEvent::Complete || mode != FlightMode::Mission {
            return None;
        }
        self.reached_repeats = 0;
        if sit.armed && sit.at_surface() {
            return Some(Change::Disarm("mission complete, on the surface"));
        }
        Some(match task {
            Task::Land { .. } => {
                Change::ModeKeepTask(FlightMode::Land, "mission complete, landing")
            }
            Task::Rtl { .. } => {
                Change::ModeKeepTask(FlightMode::Rtl, "mission complete, returning")
            }
            _ => Change::Mode(FlightMode::Hold, "mission complete"),
        })
    }

    /// With MISSION_CURRENT after completion: the item to repeat MISSION_ITEM_REACHED for, the
    /// first [`REACHED_REPEATS`] times.
    pub(super) fn reached_repeat(&mut self) -> Option<u16> {
        let ex = self.service.executor();
        if ex.state() != ExecState::Complete || self.reached_repeats >= REACHED_REPEATS {
            return None;
        }
        self.reached_repeats += 1;
        ex.last_reached()
    }
}

/// The host's persistence of the plans (mission, fence, rally; `sitl::sim::plan_store`).
impl Autopilot {
    /// The plans a ground station replaced or cleared since the last call
    /// (`mission::service::plan_bit`s): the host stores them before it sends this step's
    /// frames, so their MISSION_ACK goes out only once they are on disk.
    pub fn take_plans_dirty(&mut self) -> u8 {
        self.mission.service_mut().take_dirty()
    }

    /// A plan's items, as uploaded (what the host stores).
    pub fn plan_items(&self, kind: PlanKind) -> impl Iterator<Item = &crate::mission::MissionItem> {
        self.mission
            .service()
            .plan_items(kind)
            .iter()
            .map(|i| &i.uploaded)
    }

    /// Restore a stored plan at boot: each item decoded against the boot origin as an upload
    /// is, then validated whole (the mission starting at `start_seq`); a refused plan changes
    /// nothing. Not a change to persist.
    pub fn restore_plan(
        &mut self,
        kind: PlanKind,
        items: &[crate::mission::MissionItem],
        start_seq: u16,
    ) -> Result<(), crate::mission::Refusal> {
        let mut stored = [crate::mission::StoredItem::EMPTY; crate::mission::MAX_ITEMS];
        let n = items.len();
        if n > stored.len() {
            return Err(crate::mission::Refusal {
                seq: stored.len() as u16,
                result: MavMissionResult::MAV_MISSION_NO_SPACE,
            });
        }
        for (slot, item) in stored.iter_mut().zip(items) {
            *slot = crate::link::mission_item::stored(item, &self.origin);
        }
        let service = self.mission.service_mut();
        match kind {
            PlanKind::Mission => service.load(&stored[..n], start_seq),
            _ => service.load_plan(kind, &stored[..n]),
        }
    }

    /// A STATUSTEXT from the host (what it restored at boot).
    pub fn say(&mut self, severity: MavSeverity, text: &str) {
        self.tx.statustext(severity, Text::of(text));
    }

    /// A mission-protocol message (any plan type) at link time `link_now`.
    pub(super) fn on_mission_message(
        &mut self,
        link_now: u64,
        header: &MavHeader,
        msg: &MavMessage,
    ) {
        self.mission
            .handle(link_now, header, msg, &self.origin, &mut self.tx);
        self.on_mission_notices();
    }

    /// A mission frame the dialect could not parse, from `from`.
    pub(super) fn on_mission_raw(&mut self, from: Sender, raw: &RawMission) {
        let to = Partner {
            system_id: from.sysid,
            component_id: from.compid,
        };
        self.mission.handle_raw(to, raw, &mut self.tx);
        self.on_mission_notices();
    }

    fn on_mission_notices(&mut self) {
        while let Some(n) = self.mission.take_notice() {
            match n {
                Notice::MissionCleared => {
                    if self.modes.mode() == FlightMode::Mission {
                        self.change(Change::Mode(FlightMode::Hold, "mission cleared"));
                    }
                }
                Notice::Guided(g) => self.fly_guided(&g),
            }
        }
    }

    /// A guided go-to: checked as a mission waypoint (MIS_* limits), armed, inside the fence;
    /// then flown in HOLD as DO_REPOSITION is. Answered with MISSION_ACK (ACCEPTED, or the
    /// refusal's result and a STATUSTEXT).
    fn fly_guided(&mut self, g: &GuidedGoto) {
        let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
        match self.guided_target(g) {
            Ok(target) => {
                let yaw_now = self.vehicle.feedback().euler_rad[2];
                self.change(Change::Mode(FlightMode::Hold, "guided"));
                self.guidance.set_task(Task::Goto {
                    target_enu_m: target,
                    yaw_rad: g.item.yaw_rad.unwrap_or(yaw_now),
                    speed_m_s: self.guidance.speed_override_m_s(),
                });
                let result = MavMissionResult::MAV_MISSION_ACCEPTED;
                self.tx.send(&ack(g.to, result, mission, 0));
            }
            Err((result, why)) => {
                self.tx.send(&ack(g.to, result, mission, 0));
                self.tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, why);
            }
        }
    }

    /// The target of a guided go-to, or why not (MISSION_ACK result, STATUSTEXT).
    // No heap to box the reason in; it is built once per guided request, and the result goes
    // straight into the MISSION_ACK and STATUSTEXT.
    #[allow(clippy::result_large_err)]
    fn guided_target(&self, g: &GuidedGoto) -> Result<[f32; 3], (MavMissionResult, Text)> {
        let limits = self.mission.service().limits();
        if let Err(r) = validate_item(&g.item, 0, 1, limits) {
            let [why, _] = refusal_text(PlanKind::Mission, 0, r, Some(&g.item), limits);
            return Err((r, why));
        }
        let denied = |why| Err((MavMissionResult::MAV_MISSION_DENIED, why));
        let Some(target) = g.item.position_enu_m() else {
            return denied(Text::of("Guided denied: no position"));
        };
        if !self.modes.armed() {
            return denied(Text::of("Guided denied: not armed"));
        }
        let cfg = self.settings.nav();
        if let Err(why) = check_target(target, cfg) {
            return denied(text!("Guided denied: {}", why.as_str()));
        }
        let fence = self.mission.service().fence();
        if cfg.fence_enabled && fence::breach(fence, &cfg.fence_vertical, target).is_some() {
            return denied(Text::of("Guided denied: target outside the fence"));
        }
        Ok(target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feedback::Feedback;
    use crate::flight::MediumMode;
    use crate::mission::item::test_items::{stored_all, waypoint};
    use crate::params::ParamStore;

    fn hovering_at(p: [f32; 3]) -> Situation {
        Situation {
            fb: Some(Feedback {
                position_enu_m: p,
                ..Feedback::at_rest()
            }),
            medium: MediumMode::Air,
            armed: true,
            motors_on: true,
            home_enu_m: [0.0; 3],
            speed_m_s: None,
        }
    }

    /// Two waypoints 2 m up, loaded and started.
    fn running() -> MissionRun {
        let mut run = MissionRun::new();
        let items = stored_all(&[waypoint(0.0, 0.0, 2.0), waypoint(4.0, 0.0, 2.0)]);
        run.service.load(&items, 0).unwrap();
        run.enter(0);
        run
    }

    #[test]
    fn test_running_first_waypoint_update_moves_the_target() {
        // GIVEN a started mission, hovering at the first waypoint's start
        let mut run = running();
        let c = NavConfig::from_params(&ParamStore::new());
        // WHEN the sequencer steps
        let u = run.update(10_000, &hovering_at([0.0, 0.0, 2.0]), Task::Idle, &c);
        // THEN the navigator flies to an item of the mission
        assert!(
            matches!(u, Some(NavUpdate::Update(Task::Goto { target_enu_m, .. })) if target_enu_m[2] == 2.0),
            "{u:?}"
        );
    }

    #[test]
    fn test_paused_update_holds_once() {
        // GIVEN a paused mission
        let mut run = running();
        run.pause();
        let c = NavConfig::from_params(&ParamStore::new());
        let sit = hovering_at([1.0, 0.0, 2.0]);
        // WHEN the sequencer steps twice
        let first = run.update(10_000, &sit, Task::Idle, &c);
        let second = run.update(20_000, &sit, Task::Idle, &c);
        // THEN the hold starts once, where the vehicle is
        assert_eq!(first, Some(NavUpdate::Set(sit.hold_here())));
        assert_eq!(second, None);
        // AND a new mode's task makes the next hold start again
        run.forget_hold();
        assert!(run.update(30_000, &sit, Task::Idle, &c).is_some());
    }

    #[test]
    fn test_mission_mode_complete_event_ends_the_mode() {
        let mut run = running();
        let mut tx = Outbox::new(1, 1);
        let air = hovering_at([4.0, 0.0, 2.0]);
        let done = MissionEvent::Complete;
        // GIVEN in the air holding: THEN HOLD
        assert_eq!(
            run.on_event(&done, FlightMode::Mission, &air, Task::Idle, &mut tx),
            Some(Change::Mode(FlightMode::Hold, "mission complete"))
        );
        // GIVEN a final landing in progress: THEN it goes on in LAND
        let land = Task::Land {
            xy: [4.0, 0.0],
            yaw_rad: 0.0,
        };
        assert_eq!(
            run.on_event(&done, FlightMode::Mission, &air, land, &mut tx),
            Some(Change::ModeKeepTask(
                FlightMode::Land,
                "mission complete, landing"
            ))
        );
        // GIVEN at the surface: THEN disarm
        let floating = hovering_at([4.0, 0.0, -0.05]);
        assert_eq!(
            run.on_event(&done, FlightMode::Mission, &floating, land, &mut tx),
            Some(Change::Disarm("mission complete, on the surface"))
        );
        // GIVEN another mode: THEN reported only
        assert_eq!(
            run.on_event(&done, FlightMode::Hold, &air, Task::Idle, &mut tx),
            None
        );
        assert!(tx
            .drain_texts()
            .iter()
            .all(|t| t.as_str() == "Mission complete"));
    }

    #[test]
    fn test_not_complete_reached_repeat_is_none() {
        let mut run = running();
        assert_eq!(run.reached_repeat(), None);
    }
}
