//! The mission service: the plans (mission, geofence, rally points), the sequencer and the
//! link's mission protocol together, what the autopilot calls. Per received message
//! [`MissionService::handle`] (or [`MissionService::handle_raw`] for one the dialect could not
//! parse), then drain [`MissionService::take_notice`]; per step [`MissionService::poll`], and
//! in Mission mode [`MissionService::update`]; drain [`MissionService::take_event`] and pass
//! each event to [`MissionService::report`]. The protocol decodes uploaded items (relative to
//! the origin it is handed) before they reach the stores; everything here is local ENU.

use super::executor::{MissionEvent, MissionExecutor, NavCommand};
use super::item::StoredItem;
use super::plan::{PlanKind, Plans};
use super::store::{FenceStore, Fifo, MissionStore, RallyStore};
use super::validate::Refusal;
use super::MissionLimits;
use crate::frames::GeoOrigin;
use crate::link::mission_messages::{self, Partner};
pub use crate::link::mission_protocol::GuidedGoto;
use crate::link::mission_protocol::{MissionProtocol, ProtocolEvent, ProtocolTiming};
use crate::link::mission_raw::RawMission;
use mavlink::dialects::common::{MavMessage, MISSION_CURRENT_DATA};
use mavlink::MavHeader;

/// What a received message asks of the autopilot besides the stores (drained with
/// [`MissionService::take_notice`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Notice {
    /// The mission was cleared (MISSION_CLEAR_ALL or an empty upload).
    MissionCleared,
    /// A guided go-to to fly or refuse, and to answer with MISSION_ACK.
    Guided(GuidedGoto),
}

const NOTICE_CAPACITY: usize = 4;

/// Plans, executor and protocol together. Stream [`Self::mission_current`] (MISSION_CURRENT)
/// at ~1 Hz.
#[derive(Clone)]
pub struct MissionService {
    plans: Plans,
    executor: MissionExecutor,
    protocol: MissionProtocol,
    limits: MissionLimits,
    notices: Fifo<Notice, NOTICE_CAPACITY>,
    /// Plans a ground station replaced or cleared since the host last asked (bit = kind), for
    /// the host to persist.
    dirty: u8,
}

/// The bit of `kind` in [`MissionService::take_dirty`].
pub const fn plan_bit(kind: PlanKind) -> u8 {
    match kind {
        PlanKind::Mission => 1,
        PlanKind::Fence => 2,
        PlanKind::Rally => 4,
    }
}

impl MissionService {
    /// No plans, default limits and timing.
    pub const fn new() -> Self {
        Self {
            plans: Plans::new(),
            executor: MissionExecutor::new(),
            protocol: MissionProtocol::new(),
            limits: MissionLimits::DEFAULT,
            notices: Fifo::new(),
            dirty: 0,
        }
    }

    /// The plans a ground station replaced or cleared since the last call ([`plan_bit`]s);
    /// loading a plan directly ([`Self::load_plan`]) is not a change.
    pub fn take_dirty(&mut self) -> u8 {
        core::mem::replace(&mut self.dirty, 0)
    }

    /// The items of a plan, in order.
    pub fn plan_items(&self, kind: PlanKind) -> &[StoredItem] {
        match kind {
            PlanKind::Mission => self.plans.mission.items(),
            PlanKind::Fence => self.plans.fence.items(),
            PlanKind::Rally => self.plans.rally.items(),
        }
    }

    /// No plans, default limits and timing, built in `slot` (in place: the stores and the
    /// upload's staging buffer are most of the autopilot's RAM, see docs/pil.md).
    #[allow(unsafe_code)]
    pub fn init(slot: &mut core::mem::MaybeUninit<Self>) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made (the destructuring in
        // `_every_field_is_initialised` stops the build when a field is added).
        unsafe {
            Plans::init(uninit_field!(p, plans));
            core::ptr::addr_of_mut!((*p).executor).write(MissionExecutor::new());
            MissionProtocol::init(uninit_field!(p, protocol));
            core::ptr::addr_of_mut!((*p).limits).write(MissionLimits::DEFAULT);
            core::ptr::addr_of_mut!((*p).notices).write(Fifo::new());
            core::ptr::addr_of_mut!((*p).dirty).write(0);
            &mut *p
        }
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            plans: _,
            executor: _,
            protocol: _,
            limits: _,
            notices: _,
            dirty: _,
        } = self;
    }

    /// Set the limits (from the parameter table); bad values fall back to defaults.
    pub fn set_limits(&mut self, limits: MissionLimits) {
        self.limits = limits.sanitized();
        self.executor.apply_limits(&self.limits);
    }

    /// The limits in force.
    pub fn limits(&self) -> &MissionLimits {
        &self.limits
    }

    /// Change the upload retry / timeout times.
    pub fn set_timing(&mut self, timing: ProtocolTiming) {
        self.protocol.set_timing(timing);
    }

    /// The active mission.
    pub fn store(&self) -> &MissionStore {
        &self.plans.mission
    }

    /// The active geofence.
    pub fn fence(&self) -> &FenceStore {
        &self.plans.fence
    }

    /// The active rally points.
    pub fn rally(&self) -> &RallyStore {
        &self.plans.rally
    }

    /// The sequencer (read-only: state, current item, last reached).
    pub fn executor(&self) -> &MissionExecutor {
        &self.executor
    }

    /// The protocol (read-only: upload in progress).
    pub fn protocol(&self) -> &MissionProtocol {
        &self.protocol
    }

    /// Replace the mission directly (host preload, tests) with decoded items
    /// (`crate::link::mission_item::stored`): validated whole, refused missions change nothing.
    pub fn load(&mut self, items: &[StoredItem], start_seq: u16) -> Result<(), Refusal> {
        self.plans.mission.load(items, start_seq, &self.limits)?;
        self.executor.sync(&self.plans.mission);
        self.protocol.note_current(self.executor.current_seq());
        Ok(())
    }

    /// Replace a plan of `kind` directly (host preload, tests) with decoded items: validated
    /// whole, refused plans change nothing.
    pub fn load_plan(&mut self, kind: PlanKind, items: &[StoredItem]) -> Result<(), Refusal> {
        if kind == PlanKind::Mission {
            return self.load(items, 0);
        }
        let navs = items.iter().map(|i| i.nav);
        super::validate::validate_plan(kind, navs, &self.limits)?;
        self.plans.commit(kind, items.iter().copied(), 0);
        Ok(())
    }

    /// Handle one received message (see [`MissionProtocol::handle`]; uploaded items are decoded
    /// relative to `origin`, the boot home on the surface); true if it was a mission message.
    /// MISSION_SET_CURRENT is applied to the executor and answered with MISSION_CURRENT; a
    /// cleared mission and a guided go-to become [`Notice`]s.
    pub fn handle(
        &mut self,
        now_us: u64,
        header: &MavHeader,
        msg: &MavMessage,
        origin: &GeoOrigin,
        reply: &mut dyn FnMut(MavMessage),
    ) -> bool {
        let handled = self.protocol.handle(
            now_us,
            header,
            msg,
            &mut self.plans,
            &self.limits,
            origin,
            reply,
        );
        self.apply_events(reply);
        handled
    }

    /// Handle a mission frame the dialect could not parse (see
    /// [`MissionProtocol::handle_raw`]): Some(type byte) asks the caller to send MISSION_ACK
    /// UNSUPPORTED echoing it.
    pub fn handle_raw(
        &mut self,
        from: Partner,
        raw: &RawMission,
        reply: &mut dyn FnMut(MavMessage),
    ) -> Option<u8> {
        let echo = self.protocol.handle_raw(from, raw, reply);
        self.apply_events(reply);
        echo
    }

    /// Next notice for the autopilot, oldest first.
    pub fn take_notice(&mut self) -> Option<Notice> {
        self.notices.pop()
    }

    /// The protocol's events applied: the executor follows the mission store.
    fn apply_events(&mut self, reply: &mut dyn FnMut(MavMessage)) {
        while let Some(e) = self.protocol.take_event() {
            match e {
                ProtocolEvent::Replaced(PlanKind::Mission) => {
                    self.dirty |= plan_bit(PlanKind::Mission);
                    self.executor.sync(&self.plans.mission)
                }
                ProtocolEvent::Cleared(PlanKind::Mission) => {
                    self.dirty |= plan_bit(PlanKind::Mission);
                    self.executor.sync(&self.plans.mission);
                    self.notices.push(Notice::MissionCleared);
                }
                ProtocolEvent::Replaced(k) | ProtocolEvent::Cleared(k) => self.dirty |= plan_bit(k),
                ProtocolEvent::SetCurrent(seq) => {
                    if self.executor.set_current(&self.plans.mission, seq) {
                        reply(MavMessage::MISSION_CURRENT(self.mission_current()));
                    }
                }
                ProtocolEvent::Guided(g) => self.notices.push(Notice::Guided(g)),
            }
        }
        self.protocol.note_current(self.executor.current_seq());
    }

    /// Upload retries and timeouts.
    pub fn poll(&mut self, now_us: u64, reply: &mut dyn FnMut(MavMessage)) {
        self.protocol.poll(now_us, reply);
    }

    /// MAV_CMD_DO_SET_MISSION_CURRENT: `seq` None keeps the current item; `reset` zeroes the
    /// DO_JUMP counters and makes a complete mission startable. Broadcasts MISSION_CURRENT;
    /// false (send MAV_RESULT_DENIED) when `seq` is out of range.
    pub fn set_current(
        &mut self,
        seq: Option<u16>,
        reset: bool,
        reply: &mut dyn FnMut(MavMessage),
    ) -> bool {
        let seq = seq.unwrap_or(self.executor.current_seq());
        if !self.executor.set_current(&self.plans.mission, seq) {
            return false;
        }
        if reset {
            self.executor.reset_jump_counters();
        }
        self.protocol.note_current(seq);
        reply(MavMessage::MISSION_CURRENT(self.mission_current()));
        true
    }

    /// Start or resume at `from_seq` (MISSION_START, mode change to Mission); false if there
    /// is no mission or `from_seq` is out of range.
    pub fn start(&mut self, now_us: u64, from_seq: u16) -> bool {
        let ok = self.executor.start(now_us, &self.plans.mission, from_seq);
        self.protocol.note_current(self.executor.current_seq());
        ok
    }

    /// Pause (mode left Mission); [`Self::start`] with the current item resumes.
    pub fn pause(&mut self) {
        self.executor.pause();
    }

    /// One sequencer step (see [`MissionExecutor::update`]): positions in local ENU from the
    /// origin, RTL items returning to `home_enu_m`.
    pub fn update(
        &mut self,
        now_us: u64,
        position_enu_m: [f32; 3],
        home_enu_m: [f32; 3],
    ) -> NavCommand {
        let cmd = self
            .executor
            .update(now_us, position_enu_m, &self.plans.mission, home_enu_m);
        self.protocol.note_current(self.executor.current_seq());
        cmd
    }

    /// The vehicle landed on the surface during a Land / RTL item (see
    /// [`MissionExecutor::landed`]); call it before disarming so the item counts as reached.
    pub fn landed(&mut self) -> bool {
        let done = self.executor.landed(&self.plans.mission);
        self.protocol.note_current(self.executor.current_seq());
        done
    }

    /// Next executor event.
    pub fn take_event(&mut self) -> Option<MissionEvent> {
        self.executor.take_event()
    }

    /// The messages an event stands for: MISSION_ITEM_REACHED, MISSION_CURRENT, or STATUSTEXT.
    pub fn report(&self, event: &MissionEvent, reply: &mut dyn FnMut(MavMessage)) {
        mission_messages::report(event, self.mission_current(), reply);
    }

    /// MISSION_CURRENT as it should be streamed now.
    pub fn mission_current(&self) -> MISSION_CURRENT_DATA {
        mission_messages::mission_current(&self.plans.mission, &self.executor)
    }
}

impl Default for MissionService {
    fn default() -> Self {
        Self::new()
    }
}
