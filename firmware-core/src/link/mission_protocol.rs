//! The MAVLink mission microservice, vehicle side, as MAVSDK, QGroundControl and MAVProxy use
//! it, for the three plan types this vehicle stores: the mission (MAV_MISSION_TYPE_MISSION),
//! the geofence (FENCE) and the rally points (RALLY).
//!
//! - Upload: MISSION_COUNT -> MISSION_REQUEST_INT (each seq, re-sent on timeout) ->
//!   MISSION_ITEM_INT (or legacy MISSION_ITEM) -> MISSION_ACK. Items are staged apart from
//!   the stored plan and the plan is validated whole before it replaces the stored one; any
//!   error ends the transfer with the matching MAV_MISSION_RESULT (and a STATUSTEXT saying
//!   why) and keeps the old plan. One upload at a time, of any type.
//! - Download: MISSION_REQUEST_LIST -> MISSION_COUNT; MISSION_REQUEST_INT -> MISSION_ITEM_INT
//!   (legacy MISSION_REQUEST -> MISSION_ITEM); the closing MISSION_ACK needs no answer.
//!   Downloads are stateless, so any number of clients may download at once.
//! - MISSION_CLEAR_ALL (one type, or MAV_MISSION_TYPE_ALL for the three) and
//!   MISSION_SET_CURRENT (applied and answered with MISSION_CURRENT by the mission service,
//!   `crate::mission::MissionService`, which owns this protocol).
//! - A MISSION_ITEM(_INT) with current = 2 outside an upload is a guided go-to (ArduPilot's
//!   convention, MAVProxy's `guided`): handed on as [`ProtocolEvent::Guided`] for the
//!   autopilot to fly or refuse, and to answer with MISSION_ACK.
//! - Anything else gets an answer at once: other mission types and partial lists
//!   MAV_MISSION_UNSUPPORTED; frames the dialect cannot parse (an unknown mission type,
//!   command or frame id) through [`MissionProtocol::handle_raw`].
//!
//! Each uploaded item is decoded into local ENU on arrival ([`mission_item::decode`]), so the
//! stores, validation and the sequencer never see a MAVLink frame; a download sends back the
//! item as uploaded. Time is passed in (no clock).

// MISSION_ITEM / MISSION_REQUEST are deprecated in MAVLink but still sent by pymavlink users.
#![allow(deprecated)]

use crate::frames::GeoOrigin;
use crate::link::mission_item;
use crate::link::mission_messages::{
    ack, refusal_text, request_int, statustext, unsupported, Partner,
};
use crate::link::mission_raw::RawMission;
use crate::link::text::Text;
use crate::mission::validate::{validate_plan, validate_plan_count, validate_plan_item};
use crate::mission::{
    Fifo, MissionBuffer, MissionItem, MissionLimits, NavItem, PlanKind, Plans, Refusal,
};
use mavlink::dialects::common::{
    MavCmd, MavMessage, MavMissionResult, MavMissionType, MavSeverity, MISSION_COUNT_DATA,
};
use mavlink::MavHeader;

/// Retry and give-up times of an upload, in the time passed to `handle` / `poll`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProtocolTiming {
    /// Re-send MISSION_REQUEST_INT after this long without the item [us].
    pub retry_us: u64,
    /// Abandon the upload (MISSION_ACK OPERATION_CANCELLED) after this long without any
    /// message from the uploader [us].
    pub timeout_us: u64,
}

impl ProtocolTiming {
    /// 0.5 s retry, 5 s timeout. MAVLink recommends 250 ms for items; twice that halves the
    /// duplicate requests MAVSDK counts against its 5 retries when the simulation runs faster
    /// than real time. PX4's protocol timeout is 5 s.
    pub const DEFAULT: ProtocolTiming = ProtocolTiming {
        retry_us: 500_000,
        timeout_us: 5_000_000,
    };
}

impl Default for ProtocolTiming {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A guided go-to (MISSION_ITEM(_INT) with current = 2): the item decoded, and whom to answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidedGoto {
    /// The sender, to answer with MISSION_ACK.
    pub to: Partner,
    /// The target, decoded (a NAV_WAYPOINT; validated by whoever flies it).
    pub item: NavItem,
}

/// What an incoming message changed, for whoever owns the executor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProtocolEvent {
    /// An upload was accepted: the store of this plan holds new items.
    Replaced(PlanKind),
    /// This plan was cleared (MISSION_CLEAR_ALL or an empty upload).
    Cleared(PlanKind),
    /// MISSION_SET_CURRENT asked for this (valid) item; answer with MISSION_CURRENT once applied.
    SetCurrent(u16),
    /// A guided go-to to fly (or refuse); its MISSION_ACK is the handler's to send.
    Guided(GuidedGoto),
}

/// Upload in progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Upload {
    kind: PlanKind,
    partner: Partner,
    count: u16,
    next: u16,
    start_seq: Option<u16>,
    last_sent_us: u64,
    last_recv_us: u64,
}

/// The last accepted upload, to re-acknowledge a repeated last item (its ACK got lost).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Accepted {
    kind: PlanKind,
    partner: Partner,
    count: u16,
    opaque_id: u32,
}

const EVENT_CAPACITY: usize = 4;

/// The mission protocol state machine (at most one upload at a time).
#[derive(Clone)]
pub struct MissionProtocol {
    upload: Option<Upload>,
    /// The upload so far, as uploaded (decoded again to validate and commit it); shared by the
    /// three plan types (a fence or rally upload is at most the mission's size).
    staging: MissionBuffer<MissionItem>,
    last_accepted: Option<Accepted>,
    timing: ProtocolTiming,
    current_hint: u16,
    events: Fifo<ProtocolEvent, EVENT_CAPACITY>,
}

impl MissionProtocol {
    /// Idle, default timing.
    pub const fn new() -> Self {
        Self {
            upload: None,
            staging: MissionBuffer::new(MissionItem::EMPTY),
            last_accepted: None,
            timing: ProtocolTiming::DEFAULT,
            current_hint: 0,
            events: Fifo::new(),
        }
    }

    /// Idle, default timing, built in `slot` (in place: the staging buffer is large, see
    /// [`MissionBuffer::init`]).
    #[allow(unsafe_code)]
    pub fn init(slot: &mut core::mem::MaybeUninit<Self>) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made (the destructuring in
        // `_every_field_is_initialised` stops the build when a field is added).
        unsafe {
            core::ptr::addr_of_mut!((*p).upload).write(None);
            MissionBuffer::<MissionItem>::init(uninit_field!(p, staging), MissionItem::EMPTY);
            core::ptr::addr_of_mut!((*p).last_accepted).write(None);
            core::ptr::addr_of_mut!((*p).timing).write(ProtocolTiming::DEFAULT);
            core::ptr::addr_of_mut!((*p).current_hint).write(0);
            core::ptr::addr_of_mut!((*p).events).write(Fifo::new());
            &mut *p
        }
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            upload: _,
            staging: _,
            last_accepted: _,
            timing: _,
            current_hint: _,
            events: _,
        } = self;
    }

    /// Change retry / timeout times (e.g. scaled with the simulation speed-up).
    pub fn set_timing(&mut self, timing: ProtocolTiming) {
        self.timing = timing;
    }

    /// True while an upload is in progress.
    pub fn upload_in_progress(&self) -> bool {
        self.upload.is_some()
    }

    /// The executor's current item, flagged `current = 1` in downloaded mission items.
    pub fn note_current(&mut self, seq: u16) {
        self.current_hint = seq;
    }

    /// Next pending [`ProtocolEvent`], oldest first.
    pub fn take_event(&mut self) -> Option<ProtocolEvent> {
        self.events.pop()
    }

    /// Handle one received message from `header`'s sender; uploaded items are decoded relative
    /// to `origin` (the boot home on the surface). Replies go to `reply`, addressed to the
    /// sender. Returns true if it was a mission-protocol message (handled or refused), false
    /// for anything else. Target ids are the caller's to check.
    #[allow(clippy::too_many_arguments)] // plans, limits, origin stay the caller's; MissionService bundles them
    pub fn handle(
        &mut self,
        now_us: u64,
        header: &MavHeader,
        msg: &MavMessage,
        plans: &mut Plans,
        limits: &MissionLimits,
        origin: &GeoOrigin,
        reply: &mut dyn FnMut(MavMessage),
    ) -> bool {
        let from = Partner::of(header);
        match msg {
            MavMessage::MISSION_COUNT(m) => match PlanKind::of(m.mission_type) {
                Some(kind) => self.on_count(now_us, kind, from, m.count, plans, limits, reply),
                None => reply(unsupported(from, m.mission_type)),
            },
            MavMessage::MISSION_ITEM_INT(m) => {
                let item = Ok(mission_item::from_item_int(m));
                let at = Received {
                    from,
                    seq: m.seq,
                    current: m.current,
                    mission_type: m.mission_type,
                };
                self.on_any_item(now_us, at, item, plans, limits, origin, reply);
            }
            MavMessage::MISSION_ITEM(m) => {
                let item = mission_item::from_item_float(m);
                let at = Received {
                    from,
                    seq: m.seq,
                    current: m.current,
                    mission_type: m.mission_type,
                };
                self.on_any_item(now_us, at, item, plans, limits, origin, reply);
            }
            MavMessage::MISSION_REQUEST_LIST(m) => match PlanKind::of(m.mission_type) {
                Some(kind) => reply(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: plans.len(kind),
                    target_system: from.system_id,
                    target_component: from.component_id,
                    mission_type: kind.mission_type(),
                    opaque_id: plans.opaque_id(kind),
                })),
                None => reply(unsupported(from, m.mission_type)),
            },
            MavMessage::MISSION_REQUEST_INT(m) => {
                self.on_request(from, m.seq, m.mission_type, true, plans, reply);
            }
            MavMessage::MISSION_REQUEST(m) => {
                self.on_request(from, m.seq, m.mission_type, false, plans, reply);
            }
            MavMessage::MISSION_ACK(m) => {
                // Closing ACK of a download needs nothing; a cancel from our uploader ends it.
                if let Some(up) = self.upload {
                    if up.partner == from
                        && m.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED
                    {
                        self.upload = None;
                    }
                }
            }
            MavMessage::MISSION_CLEAR_ALL(m) => self.on_clear(from, m.mission_type, plans, reply),
            MavMessage::MISSION_SET_CURRENT(m) => {
                if m.seq < plans.mission.len() {
                    self.push_event(ProtocolEvent::SetCurrent(m.seq));
                } else {
                    // No ACK exists for SET_CURRENT: failures are reported as STATUSTEXT.
                    reply(statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        crate::text!("Mission: no item {} (have {})", m.seq, plans.mission.len()),
                    ));
                }
            }
            MavMessage::MISSION_WRITE_PARTIAL_LIST(m) => {
                reply(unsupported(from, m.mission_type));
            }
            MavMessage::MISSION_REQUEST_PARTIAL_LIST(m) => {
                reply(unsupported(from, m.mission_type));
            }
            _ => return false,
        }
        true
    }

    /// A mission-protocol frame the dialect could not parse (see [`RawMission`]) from `from`.
    /// With a known mission type the answer goes to `reply` (an item with an unknown command
    /// ends its upload with UNSUPPORTED, an unknown frame with UNSUPPORTED_FRAME); with an
    /// unknown one the caller must send MISSION_ACK UNSUPPORTED echoing the returned type byte
    /// (a raw frame: the typed MISSION_ACK cannot carry it). A MISSION_ACK needs no answer.
    pub fn handle_raw(
        &mut self,
        from: Partner,
        raw: &RawMission,
        reply: &mut dyn FnMut(MavMessage),
    ) -> Option<u8> {
        if raw.is_ack() {
            return None;
        }
        let Some(kind) = raw.kind() else {
            if raw.item.is_some() && self.upload.map(|u| u.partner) == Some(from) {
                self.upload = None;
            }
            return Some(raw.mission_type);
        };
        let Some(item) = raw.item else {
            // Only an enum field can fail to parse, and these messages have just the type.
            return Some(raw.mission_type);
        };
        let result = if raw.command_known() {
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
        } else {
            MavMissionResult::MAV_MISSION_UNSUPPORTED
        };
        let text = if raw.command_known() {
            crate::text!(
                "{} refused: item {} frame {} unknown",
                kind.name(),
                item.seq,
                item.frame
            )
        } else {
            crate::text!(
                "{} refused: item {} command {} unknown",
                kind.name(),
                item.seq,
                item.command
            )
        };
        match self.upload {
            Some(up) if up.partner == from && item.current != 2 => {
                self.fail(up.kind, from, result, &[text], reply)
            }
            _ => {
                reply(ack(from, result, kind.mission_type(), 0));
                reply(statustext(MavSeverity::MAV_SEVERITY_WARNING, text));
            }
        }
        None
    }

    /// Retries and timeouts of an upload at time `now_us`.
    pub fn poll(&mut self, now_us: u64, reply: &mut dyn FnMut(MavMessage)) {
        let Some(mut up) = self.upload else { return };
        if now_us.saturating_sub(up.last_recv_us) >= self.timing.timeout_us {
            self.upload = None;
            reply(ack(
                up.partner,
                MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                up.kind.mission_type(),
                0,
            ));
            reply(statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                crate::text!("{} upload timed out at item {}", up.kind.name(), up.next),
            ));
        } else if now_us.saturating_sub(up.last_sent_us) >= self.timing.retry_us {
            up.last_sent_us = now_us;
            self.upload = Some(up);
            reply(request_int(up.partner, up.next, up.kind));
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn on_count(
        &mut self,
        now_us: u64,
        kind: PlanKind,
        from: Partner,
        count: u16,
        plans: &mut Plans,
        limits: &MissionLimits,
        reply: &mut dyn FnMut(MavMessage),
    ) {
        let mission_type = kind.mission_type();
        if let Some(up) = self.upload {
            if up.partner != from {
                // One upload at a time; the other client may retry later.
                reply(ack(
                    from,
                    MavMissionResult::MAV_MISSION_DENIED,
                    mission_type,
                    0,
                ));
                return;
            }
            if up.kind == kind && up.next == 0 && up.count == count {
                // Our first request was lost and the client repeated MISSION_COUNT.
                let up = Upload {
                    last_sent_us: now_us,
                    last_recv_us: now_us,
                    ..up
                };
                self.upload = Some(up);
                reply(request_int(from, 0, kind));
                return;
            }
            // Otherwise the client restarted: the new COUNT replaces the partial upload.
        }
        self.upload = None;
        if let Err(result) = validate_plan_count(kind, count, limits) {
            reply(ack(from, result, mission_type, 0));
            reply(statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                crate::text!(
                    "{} refused: {} items, room for {}",
                    kind.name(),
                    count,
                    kind.capacity(limits)
                ),
            ));
            return;
        }
        if count == 0 {
            // An empty upload clears the plan (MAVLink mission protocol).
            self.clear_and_ack(from, &[kind], mission_type, plans, reply);
            return;
        }
        self.staging.clear();
        self.upload = Some(Upload {
            kind,
            partner: from,
            count,
            next: 0,
            start_seq: None,
            last_sent_us: now_us,
            last_recv_us: now_us,
        });
        reply(request_int(from, 0, kind));
    }

    /// An item of any type: a guided go-to, an item of the upload in progress, or a stray one.
    #[allow(clippy::too_many_arguments)]
    fn on_any_item(
        &mut self,
        now_us: u64,
        at: Received,
        item: Result<MissionItem, MavMissionResult>,
        plans: &mut Plans,
        limits: &MissionLimits,
        origin: &GeoOrigin,
        reply: &mut dyn FnMut(MavMessage),
    ) {
        let Some(kind) = PlanKind::of(at.mission_type) else {
            if self.upload.map(|u| u.partner) == Some(at.from) {
                self.upload = None;
            }
            reply(unsupported(at.from, at.mission_type));
            return;
        };
        match (kind, at.current) {
            (PlanKind::Mission, 2) => self.on_guided(at.from, item, origin, reply),
            (PlanKind::Mission, 3) => {
                // ArduPilot's altitude-only change of the guided target.
                reply(unsupported(at.from, at.mission_type));
                reply(statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    Text::of("Guided altitude change (current 3) unsupported"),
                ));
            }
            _ => self.on_item(now_us, kind, at, item, plans, limits, origin, reply),
        }
    }

    /// A guided go-to: decoded and handed on (NAV_WAYPOINT only).
    fn on_guided(
        &mut self,
        from: Partner,
        item: Result<MissionItem, MavMissionResult>,
        origin: &GeoOrigin,
        reply: &mut dyn FnMut(MavMessage),
    ) {
        let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
        match item {
            Ok(item) if item.command == MavCmd::MAV_CMD_NAV_WAYPOINT => {
                let item = mission_item::decode(&item, origin);
                self.push_event(ProtocolEvent::Guided(GuidedGoto { to: from, item }));
            }
            Ok(_) => {
                reply(ack(
                    from,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    mission,
                    0,
                ));
                reply(statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    Text::of("Guided: only NAV_WAYPOINT (current 2)"),
                ));
            }
            Err(result) => reply(ack(from, result, mission, 0)),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn on_item(
        &mut self,
        now_us: u64,
        kind: PlanKind,
        at: Received,
        item: Result<MissionItem, MavMissionResult>,
        plans: &mut Plans,
        limits: &MissionLimits,
        origin: &GeoOrigin,
        reply: &mut dyn FnMut(MavMessage),
    ) {
        let (from, seq, mission_type) = (at.from, at.seq, kind.mission_type());
        let mut up = match self.upload {
            Some(up) if up.partner == from && up.kind == kind => up,
            Some(up) if up.partner == from => {
                let text = crate::text!("{} refused: got a {} item", up.kind.name(), kind.name());
                self.fail(
                    up.kind,
                    from,
                    MavMissionResult::MAV_MISSION_ERROR,
                    &[text],
                    reply,
                );
                return;
            }
            Some(_) => return, // another client's stray item; the upload goes on
            None => {
                match self.last_accepted {
                    // The last item again: our ACK was lost, say it again.
                    Some(a)
                        if a.partner == from
                            && a.kind == kind
                            && seq.checked_add(1) == Some(a.count) =>
                    {
                        reply(ack(
                            from,
                            MavMissionResult::MAV_MISSION_ACCEPTED,
                            mission_type,
                            a.opaque_id,
                        ));
                    }
                    _ => reply(ack(
                        from,
                        MavMissionResult::MAV_MISSION_ERROR,
                        mission_type,
                        0,
                    )),
                }
                return;
            }
        };
        up.last_recv_us = now_us;
        if seq < up.next {
            // A repeat of an item we already have (the client answered a retried request).
            self.upload = Some(up);
            return;
        }
        if seq != up.next {
            // Beyond the announced count, or an item nobody asked for: a conforming client only
            // sends what was requested, so this is reported rather than silently re-requested.
            let text = crate::text!(
                "{} refused: got item {}, expected {}",
                kind.name(),
                seq,
                up.next
            );
            self.fail(
                kind,
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                &[text],
                reply,
            );
            return;
        }
        let item = match item {
            Ok(item) => item,
            Err(result) => {
                let texts = refusal_text(kind, seq, result, None, limits);
                self.fail(kind, from, result, &texts, reply);
                return;
            }
        };
        let nav = mission_item::decode(&item, origin);
        if let Err(result) = validate_plan_item(kind, &nav, seq, up.count, limits) {
            let texts = refusal_text(kind, seq, result, Some(&nav), limits);
            self.fail(kind, from, result, &texts, reply);
            return;
        }
        // validate_plan_count kept count within capacity, so this push always fits.
        if !self.staging.push(item) {
            let result = MavMissionResult::MAV_MISSION_NO_SPACE;
            let texts = refusal_text(kind, seq, result, None, limits);
            self.fail(kind, from, result, &texts, reply);
            return;
        }
        if at.current != 0 && up.start_seq.is_none() {
            up.start_seq = Some(seq);
        }
        up.next += 1;
        if up.next < up.count {
            up.last_sent_us = now_us;
            self.upload = Some(up);
            reply(request_int(from, up.next, kind));
            return;
        }
        // All items in: validate the plan whole, then swap it in.
        self.upload = None;
        let staged = self.staging.items().iter();
        match validate_plan(
            kind,
            staged.clone().map(|i| mission_item::decode(i, origin)),
            limits,
        ) {
            Ok(()) => {
                let items = staged.map(|i| mission_item::stored(i, origin));
                plans.commit(kind, items, up.start_seq.unwrap_or(0));
                let opaque_id = plans.opaque_id(kind);
                self.last_accepted = Some(Accepted {
                    kind,
                    partner: from,
                    count: up.count,
                    opaque_id,
                });
                self.push_event(ProtocolEvent::Replaced(kind));
                reply(ack(
                    from,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                    mission_type,
                    opaque_id,
                ));
            }
            Err(Refusal { seq, result }) => {
                let item = self
                    .staging
                    .get(seq)
                    .map(|i| mission_item::decode(i, origin));
                let texts = refusal_text(kind, seq, result, item.as_ref(), limits);
                self.fail(kind, from, result, &texts, reply);
            }
        }
    }

    /// End the upload of `kind` with an error (MISSION_ACK, then each text as a WARNING); the
    /// stored plan is untouched.
    fn fail(
        &mut self,
        kind: PlanKind,
        to: Partner,
        result: MavMissionResult,
        texts: &[Text],
        reply: &mut dyn FnMut(MavMessage),
    ) {
        self.upload = None;
        self.staging.clear();
        reply(ack(to, result, kind.mission_type(), 0));
        for t in texts.iter().filter(|t| !t.as_str().is_empty()) {
            reply(statustext(MavSeverity::MAV_SEVERITY_WARNING, *t));
        }
    }

    fn on_request(
        &mut self,
        from: Partner,
        seq: u16,
        mission_type: MavMissionType,
        int: bool,
        plans: &Plans,
        reply: &mut dyn FnMut(MavMessage),
    ) {
        let Some(kind) = PlanKind::of(mission_type) else {
            reply(unsupported(from, mission_type));
            return;
        };
        match plans.get(kind, seq) {
            Some(item) => {
                let current = kind == PlanKind::Mission && seq == self.current_hint;
                let (item, sys, comp) = (&item.uploaded, from.system_id, from.component_id);
                reply(if int {
                    let mut m = mission_item::to_item_int(item, seq, sys, comp, current);
                    m.mission_type = mission_type;
                    MavMessage::MISSION_ITEM_INT(m)
                } else {
                    let mut m = mission_item::to_item_float(item, seq, sys, comp, current);
                    m.mission_type = mission_type;
                    MavMessage::MISSION_ITEM(m)
                });
            }
            None => reply(ack(
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                mission_type,
                0,
            )),
        }
    }

    fn on_clear(
        &mut self,
        from: Partner,
        mission_type: MavMissionType,
        plans: &mut Plans,
        reply: &mut dyn FnMut(MavMessage),
    ) {
        let kinds: &[PlanKind] = match mission_type {
            MavMissionType::MAV_MISSION_TYPE_ALL => {
                &[PlanKind::Mission, PlanKind::Fence, PlanKind::Rally]
            }
            t => match PlanKind::of(t) {
                Some(PlanKind::Mission) => &[PlanKind::Mission],
                Some(PlanKind::Fence) => &[PlanKind::Fence],
                Some(PlanKind::Rally) => &[PlanKind::Rally],
                None => {
                    reply(unsupported(from, mission_type));
                    return;
                }
            },
        };
        if let Some(up) = self.upload {
            if up.partner != from {
                reply(ack(
                    from,
                    MavMissionResult::MAV_MISSION_DENIED,
                    mission_type,
                    0,
                ));
                return;
            }
            self.upload = None;
        }
        self.clear_and_ack(from, kinds, mission_type, plans, reply);
    }

    fn push_event(&mut self, e: ProtocolEvent) {
        self.events.push(e);
    }

    /// Empty every plan of `kinds` and acknowledge it (MISSION_CLEAR_ALL, an empty upload).
    fn clear_and_ack(
        &mut self,
        to: Partner,
        kinds: &[PlanKind],
        mission_type: MavMissionType,
        plans: &mut Plans,
        reply: &mut dyn FnMut(MavMessage),
    ) {
        for &kind in kinds {
            plans.clear(kind);
            self.push_event(ProtocolEvent::Cleared(kind));
        }
        self.last_accepted = None;
        let accepted = MavMissionResult::MAV_MISSION_ACCEPTED;
        reply(ack(to, accepted, mission_type, 0));
    }
}

/// Where a received item came from and what it said about itself.
#[derive(Clone, Copy, Debug)]
struct Received {
    from: Partner,
    seq: u16,
    current: u8,
    mission_type: MavMissionType,
}

impl Default for MissionProtocol {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::mission_item::{command_item, to_item_float, to_item_int, waypoint_relative};
    use crate::mission::{ExecState, MissionService, NavCommand, StoredItem};
    use mavlink::dialects::common::{
        MavCmd, MavFrame, MissionState, MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA,
        MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
        MISSION_REQUEST_LIST_DATA, MISSION_SET_CURRENT_DATA,
    };
    use mavlink::{MavlinkReader, MavlinkVersion};
    use std::vec::Vec;

    /// Fences, rally points, guided go-tos, unparsable frames and the refusal texts.
    mod plans;

    const HOME: GeoOrigin = crate::frames::test_origin(0.0);
    const GCS: MavHeader = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    const OTHER: MavHeader = MavHeader {
        system_id: 245,
        component_id: 190,
        sequence: 0,
    };
    const VEHICLE: MavHeader = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

    /// Through real MAVLink 2 bytes and back, as the link layer would see it.
    fn over_wire(header: MavHeader, msg: &MavMessage) -> MavMessage {
        let mut bytes = Vec::new();
        mavlink::write_v2_msg(&mut bytes, header, msg).unwrap();
        let (h, m) = MavlinkReader::new(&bytes[..])
            .read_message::<MavMessage>(MavlinkVersion::V2)
            .unwrap();
        assert_eq!(h.system_id, header.system_id);
        m
    }

    /// The vehicle side under test: a service with a 6 m depth limit and 30 m ceiling.
    struct Vehicle {
        svc: MissionService,
        now_us: u64,
    }

    impl Vehicle {
        fn new() -> Self {
            let mut svc = MissionService::new();
            svc.set_limits(MissionLimits {
                max_depth_m: 6.0,
                ceiling_m: 30.0,
                ..MissionLimits::DEFAULT
            });
            Vehicle { svc, now_us: 0 }
        }

        /// Deliver `msg` from `from`; returns the replies as decoded from their bytes.
        fn send(&mut self, from: MavHeader, msg: MavMessage) -> Vec<MavMessage> {
            self.now_us += 10_000;
            let msg = over_wire(from, &msg);
            let mut out = Vec::new();
            let handled = self
                .svc
                .handle(self.now_us, &from, &msg, &HOME, &mut |m| out.push(m));
            assert!(handled, "{msg:?} not recognised");
            out.iter().map(|m| over_wire(VEHICLE, m)).collect()
        }

        /// Deliver `msg` from `from`; the MISSION_ACK it was answered with (result, mission
        /// type, opaque id).
        fn acked(
            &mut self,
            from: MavHeader,
            msg: MavMessage,
        ) -> (MavMissionResult, MavMissionType, u32) {
            let r = self.send(from, msg);
            ack_of(&r).unwrap_or_else(|| panic!("no MISSION_ACK in {r:?}"))
        }

        /// The result of [`Self::acked`].
        fn ack_result(&mut self, from: MavHeader, msg: MavMessage) -> MavMissionResult {
            self.acked(from, msg).0
        }

        fn poll_at(&mut self, now_us: u64) -> Vec<MavMessage> {
            self.now_us = now_us;
            let mut out = Vec::new();
            self.svc.poll(now_us, &mut |m| out.push(m));
            out
        }

        /// The stored items as uploaded.
        fn items(&self) -> Vec<MissionItem> {
            self.svc
                .store()
                .items()
                .iter()
                .map(|i| i.uploaded)
                .collect()
        }
    }

    fn item_msg(seq: u16, it: &MissionItem) -> MavMessage {
        MavMessage::MISSION_ITEM_INT(to_item_int(it, seq, 1, 1, seq == 0))
    }

    fn count_msg(count: u16, mission_type: MavMissionType) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count,
            target_system: 1,
            target_component: 1,
            mission_type,
            opaque_id: 0,
        })
    }

    fn request_list_msg(mission_type: MavMissionType) -> MavMessage {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type,
        })
    }

    fn request_int_msg(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        })
    }

    fn clear_all_msg(mission_type: MavMissionType) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type,
        })
    }

    fn set_current_msg(seq: u16) -> MavMessage {
        MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
        })
    }

    /// The MISSION_ACK a ground station sends (closing a download, or cancelling).
    fn gcs_ack_msg(result: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 1,
            target_component: 1,
            mavtype: result,
            ..Default::default()
        })
    }

    fn wp(dn_m: f32, de_m: f32, up_m: f32) -> MissionItem {
        let (lat, lon, _) = HOME.to_global([de_m, dn_m, 0.0]);
        MissionItem {
            param1: 0.5,
            param2: 1.0,
            param4: f32::NAN,
            ..waypoint_relative(lat, lon, up_m)
        }
    }

    fn lat_deg(it: &MissionItem) -> f64 {
        it.x as f64 / crate::link::mission_item::DEG_E7
    }

    /// A MAVSDK-shaped cross-surface mission: waypoints, a speed change (NaN z), 3-5 m deep
    /// legs, and a final RTL (NaN params).
    fn dive_mission() -> Vec<MissionItem> {
        std::vec![
            wp(0.0, 0.0, 3.0),
            MissionItem {
                z: f32::NAN,
                ..command_item(MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, 1.0, -1.0, 0.0])
            },
            wp(5.0, 0.0, -3.0),
            wp(10.0, 0.0, -5.0),
            wp(10.0, 5.0, -4.0),
            wp(0.0, 5.0, 2.0),
            command_item(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [f32::NAN; 4]),
        ]
    }

    fn ack_of(replies: &[MavMessage]) -> Option<(MavMissionResult, MavMissionType, u32)> {
        replies.iter().find_map(|m| match m {
            MavMessage::MISSION_ACK(a) => Some((a.mavtype, a.mission_type, a.opaque_id)),
            _ => None,
        })
    }

    fn requested(replies: &[MavMessage]) -> Option<u16> {
        replies.iter().find_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        })
    }

    /// Upload as MAVSDK does: COUNT, then answer every request; returns the final replies.
    fn upload(v: &mut Vehicle, from: MavHeader, items: &[MissionItem]) -> Vec<MavMessage> {
        let replies = v.send(from, count_msg(items.len() as u16, MISSION));
        answer_requests(v, from, items, replies)
    }

    /// Answer every MISSION_REQUEST_INT in `replies` (and those that follow) with its item.
    fn answer_requests(
        v: &mut Vehicle,
        from: MavHeader,
        items: &[MissionItem],
        mut replies: Vec<MavMessage>,
    ) -> Vec<MavMessage> {
        while let Some(seq) = requested(&replies) {
            replies = v.send(from, item_msg(seq, &items[seq as usize]));
        }
        replies
    }

    /// Send item `from` of `items` and then every item requested after it.
    fn upload_rest(v: &mut Vehicle, items: &[MissionItem], from: u16) -> Vec<MavMessage> {
        let r = v.send(GCS, item_msg(from, &items[from as usize]));
        answer_requests(v, GCS, items, r)
    }

    /// A vehicle already holding the dive mission.
    fn vehicle_with_mission() -> (Vehicle, Vec<MissionItem>, u32) {
        let mut v = Vehicle::new();
        let items = dive_mission();
        let r = upload(&mut v, GCS, &items);
        let (res, _, id) = ack_of(&r).unwrap();
        assert_eq!(res, MavMissionResult::MAV_MISSION_ACCEPTED);
        (v, items, id)
    }

    fn assert_old_kept(v: &Vehicle, items: &[MissionItem], id: u32) {
        assert_eq!(v.items().len(), items.len());
        for (a, b) in v.items().iter().zip(items) {
            assert!(same_bits(a, b), "{a:?} != {b:?}");
        }
        assert_eq!(v.svc.store().opaque_id(), id);
        assert!(!v.svc.protocol().upload_in_progress());
    }

    /// Field-by-field bit equality (NaN == NaN).
    fn same_bits(a: &MissionItem, b: &MissionItem) -> bool {
        let f = |i: &MissionItem| [i.param1, i.param2, i.param3, i.param4, i.z].map(f32::to_bits);
        (a.command, a.frame, a.x, a.y, a.autocontinue, f(a))
            == (b.command, b.frame, b.x, b.y, b.autocontinue, f(b))
    }

    /// The STATUSTEXTs among `r`.
    fn texts_of(r: &[MavMessage]) -> Vec<std::string::String> {
        r.iter()
            .filter_map(|m| match m {
                MavMessage::STATUSTEXT(t) => {
                    let bytes: [u8; 50] = t.text.into();
                    let end = bytes.iter().position(|b| *b == 0).unwrap_or(50);
                    Some(std::string::String::from_utf8_lossy(&bytes[..end]).into_owned())
                }
                _ => None,
            })
            .collect()
    }

    /// Upload `bad` over the stored dive mission; returns the refusal result and its text.
    fn refused_with_text(bad: &[MissionItem]) -> (MavMissionResult, std::string::String) {
        let (mut v, items, id) = vehicle_with_mission();
        let r = upload(&mut v, GCS, bad);
        let (res, ty, _) = ack_of(&r).expect("an ACK");
        assert_eq!(ty, MISSION);
        let text = texts_of(&r)
            .into_iter()
            .next()
            .expect("refusal explained in a STATUSTEXT");
        assert_old_kept(&v, &items, id);
        (res, text)
    }

    fn refused(bad: &[MissionItem]) -> MavMissionResult {
        refused_with_text(bad).0
    }

    /// The dive mission with one edit.
    fn dive_mission_with(edit: impl FnOnce(&mut Vec<MissionItem>)) -> Vec<MissionItem> {
        let mut items = dive_mission();
        edit(&mut items);
        items
    }

    #[test]
    fn test_idle_upload_then_download_round_trip() {
        let (mut v, items, id) = vehicle_with_mission();
        assert_ne!(id, 0);
        assert_eq!(v.svc.executor().state(), ExecState::NotStarted);
        // Download as MAVSDK does: REQUEST_LIST, COUNT, REQUEST_INT each, final ACK.
        let r = v.send(GCS, request_list_msg(MISSION));
        let MavMessage::MISSION_COUNT(c) = &r[0] else {
            panic!("{r:?}")
        };
        assert_eq!(
            (c.count, c.opaque_id, c.target_system, c.target_component),
            (7, id, 255, 190)
        );
        for seq in 0..c.count {
            let r = v.send(GCS, request_int_msg(seq));
            let MavMessage::MISSION_ITEM_INT(got) = &r[0] else {
                panic!("{r:?}")
            };
            let sent = to_item_int(&items[seq as usize], seq, 255, 190, seq == 0);
            // Bit-exact, NaN fields included.
            assert_eq!(
                (
                    got.seq,
                    got.command,
                    got.frame,
                    got.x,
                    got.y,
                    got.current,
                    got.autocontinue,
                    got.target_system
                ),
                (
                    sent.seq,
                    sent.command,
                    sent.frame,
                    sent.x,
                    sent.y,
                    sent.current,
                    sent.autocontinue,
                    255
                )
            );
            for (a, b) in [
                (got.param1, sent.param1),
                (got.param2, sent.param2),
                (got.param3, sent.param3),
                (got.param4, sent.param4),
                (got.z, sent.z),
            ] {
                assert_eq!(a.to_bits(), b.to_bits(), "seq {seq}");
            }
        }
        let r = v.send(GCS, gcs_ack_msg(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(r.is_empty());
    }

    #[test]
    fn test_idle_legacy_request_gets_mission_item_and_legacy_upload_accepted() {
        let (mut v, items, _) = vehicle_with_mission();
        let r = v.send(
            GCS,
            MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq: 2,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
        );
        let MavMessage::MISSION_ITEM(f) = &r[0] else {
            panic!("{r:?}")
        };
        assert!((f.x as f64 - lat_deg(&items[2])).abs() < 1e-5);
        // Upload the same mission with float MISSION_ITEMs (pymavlink's waypoint_* helpers).
        let mut r = v.send(GCS, count_msg(2, MISSION));
        while let Some(seq) = requested(&r) {
            let it = to_item_float(&items[seq as usize + 2], seq, 1, 1, false);
            r = v.send(
                GCS,
                MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
                    frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                    ..it
                }),
            );
        }
        assert_eq!(
            ack_of(&r).unwrap().0,
            MavMissionResult::MAV_MISSION_ACCEPTED
        );
        assert_eq!(v.items().len(), 2);
        // f32 degrees carry ~1 m at this latitude: why MISSION_ITEM is deprecated.
        assert!((lat_deg(&v.items()[0]) - lat_deg(&items[2])).abs() < 1e-5);
    }

    #[test]
    fn test_receiving_too_deep_refused_param7_old_kept() {
        let bad = dive_mission_with(|m| m[3] = wp(10.0, 0.0, -6.5));
        let (res, text) = refused_with_text(&bad);
        assert_eq!(res, MavMissionResult::MAV_MISSION_INVALID_PARAM7);
        assert_eq!(text, "Mission refused: item 3 depth 6.5 > 6.0 m");
    }

    #[test]
    fn test_receiving_above_ceiling_refused_param7_old_kept() {
        let bad = dive_mission_with(|m| m[5] = wp(0.0, 0.0, 31.0));
        let (res, text) = refused_with_text(&bad);
        assert_eq!(res, MavMissionResult::MAV_MISSION_INVALID_PARAM7);
        assert_eq!(text, "Mission refused: item 5 alt 31.0 > 30.0 m");
    }

    #[test]
    fn test_receiving_latitude_out_of_range_refused_param5_old_kept() {
        let bad = dive_mission_with(|m| m[2].x = 950_000_000);
        assert_eq!(
            refused(&bad),
            MavMissionResult::MAV_MISSION_INVALID_PARAM5_X
        );
    }

    #[test]
    fn test_receiving_longitude_out_of_range_refused_param6_old_kept() {
        let bad = dive_mission_with(|m| m[4].y = 1_850_000_000);
        assert_eq!(
            refused(&bad),
            MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y
        );
    }

    #[test]
    fn test_receiving_unsupported_frame_refused_old_kept() {
        let bad = dive_mission_with(|m| m[2].frame = MavFrame::MAV_FRAME_BODY_FRD);
        assert_eq!(
            refused(&bad),
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
        );
    }

    #[test]
    fn test_receiving_bad_jump_target_refused_param1_old_kept() {
        let jump = command_item(MavCmd::MAV_CMD_DO_JUMP, [42.0, 1.0, 0.0, 0.0]);
        let bad = dive_mission_with(|m| m.push(jump));
        assert_eq!(refused(&bad), MavMissionResult::MAV_MISSION_INVALID_PARAM1);
    }

    #[test]
    fn test_idle_count_beyond_limit_refused_no_space_old_kept() {
        let (mut v, items, id) = vehicle_with_mission();
        assert_eq!(
            v.ack_result(GCS, count_msg(257, MISSION)),
            MavMissionResult::MAV_MISSION_NO_SPACE
        );
        assert_old_kept(&v, &items, id);
        // The parameter limit lowers the capacity.
        v.svc.set_limits(MissionLimits {
            max_items: 5,
            ..*v.svc.limits()
        });
        assert_eq!(
            v.ack_result(GCS, count_msg(6, MISSION)),
            MavMissionResult::MAV_MISSION_NO_SPACE
        );
        assert_old_kept(&v, &items, id);
    }

    /// Over the stored dive mission, announce `count` items and send items `seqs` (contents
    /// from the dive mission); the result the last one is acknowledged with, once the old
    /// mission is checked to be kept.
    fn upload_in_order(count: u16, seqs: &[u16]) -> MavMissionResult {
        let (mut v, items, id) = vehicle_with_mission();
        let r = v.send(GCS, count_msg(count, MISSION));
        assert_eq!(requested(&r), Some(0));
        let (last, before) = seqs.split_last().expect("an item to send");
        for &seq in before {
            v.send(GCS, item_msg(seq, &items[seq as usize]));
        }
        let result = v.ack_result(GCS, item_msg(*last, &items[*last as usize]));
        assert_old_kept(&v, &items, id);
        result
    }

    #[test]
    fn test_receiving_item_beyond_count_refused_invalid_sequence_old_kept() {
        assert_eq!(
            upload_in_order(2, &[0, 5]),
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
        );
    }

    #[test]
    fn test_receiving_item_out_of_order_refused_invalid_sequence_old_kept() {
        assert_eq!(
            upload_in_order(3, &[1]),
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
        );
    }

    #[test]
    fn test_receiving_timeout_cancels_old_kept() {
        let (mut v, items, id) = vehicle_with_mission();
        let r = v.send(GCS, count_msg(3, MISSION));
        assert_eq!(requested(&r), Some(0));
        let t0 = v.now_us;
        v.send(GCS, item_msg(0, &items[0]));
        let t1 = v.now_us;
        // Quiet link: request re-sent every retry period ...
        assert!(v.poll_at(t1 + 400_000).is_empty());
        assert_eq!(requested(&v.poll_at(t1 + 500_000)), Some(1));
        assert!(v.poll_at(t1 + 600_000).is_empty());
        assert_eq!(requested(&v.poll_at(t1 + 1_000_000)), Some(1));
        // ... until the protocol timeout cancels the upload.
        let r = v.poll_at(t1 + 5_000_000);
        assert_eq!(
            ack_of(&r).unwrap().0,
            MavMissionResult::MAV_MISSION_OPERATION_CANCELLED
        );
        assert!(t1 > t0);
        assert_old_kept(&v, &items, id);
        assert!(v.poll_at(t1 + 9_000_000).is_empty());
    }

    #[test]
    fn test_receiving_gcs_cancel_old_kept() {
        let (mut v, items, id) = vehicle_with_mission();
        v.send(GCS, count_msg(3, MISSION));
        v.send(GCS, item_msg(0, &items[0]));
        v.send(
            GCS,
            gcs_ack_msg(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED),
        );
        assert_old_kept(&v, &items, id);
        // A late item after the cancel gets an error, and changes nothing.
        assert_eq!(
            v.ack_result(GCS, item_msg(1, &items[1])),
            MavMissionResult::MAV_MISSION_ERROR
        );
        assert_old_kept(&v, &items, id);
    }

    #[test]
    fn test_receiving_duplicate_item_ignored_and_upload_completes() {
        let mut v = Vehicle::new();
        let items = dive_mission();
        v.send(GCS, count_msg(items.len() as u16, MISSION));
        let r = v.send(GCS, item_msg(0, &items[0]));
        assert_eq!(requested(&r), Some(1));
        assert!(
            v.send(GCS, item_msg(0, &items[0])).is_empty(),
            "a repeated item is dropped"
        );
        let r = upload_rest(&mut v, &items, 1);
        assert_eq!(
            ack_of(&r).unwrap().0,
            MavMissionResult::MAV_MISSION_ACCEPTED
        );
        assert_eq!(v.items().len(), items.len());
    }

    #[test]
    fn test_idle_repeated_last_item_reacked() {
        let (mut v, items, id) = vehicle_with_mission();
        let last = items.len() as u16 - 1;
        assert_eq!(
            v.acked(GCS, item_msg(last, &items[last as usize])),
            (MavMissionResult::MAV_MISSION_ACCEPTED, MISSION, id)
        );
        assert_old_kept(&v, &items, id);
    }

    #[test]
    fn test_receiving_count_from_other_client_denied() {
        let (mut v, items, _) = vehicle_with_mission();
        v.send(GCS, count_msg(2, MISSION));
        assert_eq!(
            v.ack_result(OTHER, count_msg(4, MISSION)),
            MavMissionResult::MAV_MISSION_DENIED
        );
        // The first client's upload is unaffected, and the other may download meanwhile.
        let r = v.send(OTHER, request_list_msg(MISSION));
        assert!(matches!(&r[0], MavMessage::MISSION_COUNT(c) if c.count == 7));
        let r = upload_rest(&mut v, &items[..2], 0);
        assert_eq!(
            ack_of(&r).unwrap().0,
            MavMissionResult::MAV_MISSION_ACCEPTED
        );
        assert_eq!(v.items().len(), 2);
    }

    #[test]
    fn test_receiving_repeated_count_resends_first_request() {
        let mut v = Vehicle::new();
        v.send(GCS, count_msg(2, MISSION));
        let r = v.send(GCS, count_msg(2, MISSION));
        assert_eq!(requested(&r), Some(0));
        let items = dive_mission();
        let r = upload_rest(&mut v, &items[..2], 0);
        assert_eq!(
            ack_of(&r).unwrap().0,
            MavMissionResult::MAV_MISSION_ACCEPTED
        );
    }

    #[test]
    fn test_idle_clear_all_and_empty_upload_clear() {
        let (mut v, items, _) = vehicle_with_mission();
        assert_eq!(
            v.ack_result(GCS, clear_all_msg(MISSION)),
            MavMissionResult::MAV_MISSION_ACCEPTED
        );
        assert!(v.items().is_empty());
        assert_eq!(v.svc.executor().state(), ExecState::NoMission);
        assert_eq!(v.svc.mission_current().total, u16::MAX);
        upload(&mut v, GCS, &items);
        assert_eq!(v.items().len(), items.len());
        assert_eq!(
            v.ack_result(GCS, count_msg(0, MISSION)),
            MavMissionResult::MAV_MISSION_ACCEPTED
        );
        assert!(v.items().is_empty());
    }

    #[test]
    fn test_idle_request_beyond_count_invalid_sequence() {
        let (mut v, _, _) = vehicle_with_mission();
        assert_eq!(
            v.ack_result(GCS, request_int_msg(7)),
            MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
        );
    }

    #[test]
    fn test_idle_set_current_answers_mission_current_or_statustext() {
        let (mut v, _, id) = vehicle_with_mission();
        let r = v.send(GCS, set_current_msg(3));
        let MavMessage::MISSION_CURRENT(c) = &r[0] else {
            panic!("{r:?}")
        };
        assert_eq!(
            (c.seq, c.total, c.mission_id, c.mission_state),
            (3, 7, id, MissionState::MISSION_STATE_NOT_STARTED)
        );
        assert_eq!(v.svc.executor().current_seq(), 3);
        let r = v.send(GCS, set_current_msg(9));
        assert!(matches!(&r[0], MavMessage::STATUSTEXT(_)), "{r:?}");
        assert_eq!(v.svc.executor().current_seq(), 3);
        // Downloads flag the current item.
        let r = v.send(GCS, request_int_msg(3));
        assert!(matches!(&r[0], MavMessage::MISSION_ITEM_INT(i) if i.current == 1));
        // DO_SET_MISSION_CURRENT through the service.
        let mut out = Vec::new();
        assert!(v.svc.set_current(Some(1), true, &mut |m| out.push(m)));
        assert!(matches!(&out[0], MavMessage::MISSION_CURRENT(c) if c.seq == 1));
        assert!(!v.svc.set_current(Some(7), false, &mut |m| out.push(m)));
    }

    #[test]
    fn test_idle_other_messages_not_handled() {
        let mut v = Vehicle::new();
        let hb = MavMessage::HEARTBEAT(Default::default());
        assert!(!v.svc.handle(0, &GCS, &hb, &HOME, &mut |_| {}));
    }

    #[test]
    fn test_active_events_become_reached_current_and_statustext() {
        let mut v = Vehicle::new();
        let items: Vec<StoredItem> = [
            wp(0.0, 0.0, 0.0),
            command_item(
                MavCmd::MAV_CMD_IMAGE_START_CAPTURE,
                [0.0, 0.0, 1.0, f32::NAN],
            ),
        ]
        .iter()
        .map(|it| mission_item::stored(it, &HOME))
        .collect();
        assert_eq!(v.svc.load(&items, 0), Ok(()));
        assert!(v.svc.start(0, 0));
        assert_eq!(
            v.svc.update(0, [0.0; 3], [0.0; 3]),
            NavCommand::Goto {
                position_enu_m: [0.0, 0.0, 0.0],
                speed_m_s: None,
                yaw_rad: None
            }
        );
        assert_eq!(v.svc.update(600_000, [0.0; 3], [0.0; 3]), NavCommand::Done);
        let mut out = Vec::new();
        while let Some(e) = v.svc.take_event() {
            v.svc.report(&e, &mut |m| out.push(m));
        }
        let reached: Vec<u16> = out
            .iter()
            .filter_map(|m| match m {
                MavMessage::MISSION_ITEM_REACHED(r) => Some(r.seq),
                _ => None,
            })
            .collect();
        assert_eq!(reached, [0, 1]);
        let texts = out
            .iter()
            .filter(|m| matches!(m, MavMessage::STATUSTEXT(_)))
            .count();
        assert_eq!(texts, 2, "skipped + complete");
        let last_current = out
            .iter()
            .rev()
            .find_map(|m| match m {
                MavMessage::MISSION_CURRENT(c) => Some(c.clone()),
                _ => None,
            })
            .unwrap();
        assert_eq!(
            (last_current.seq, last_current.mission_state),
            (1, MissionState::MISSION_STATE_COMPLETE)
        );
    }

    #[test]
    fn test_idle_garbage_values_never_panic() {
        // Extreme field values in every mission message: no panic, the old mission survives.
        let (mut v, items, id) = vehicle_with_mission();
        let extreme = MISSION_ITEM_INT_DATA {
            param1: f32::INFINITY,
            param2: f32::NAN,
            param3: -f32::MAX,
            param4: f32::MIN_POSITIVE,
            x: i32::MIN,
            y: i32::MAX,
            z: f32::NEG_INFINITY,
            seq: u16::MAX,
            command: MavCmd::MAV_CMD_DO_JUMP,
            frame: MavFrame::MAV_FRAME_LOCAL_ENU,
            ..Default::default()
        };
        v.send(GCS, MavMessage::MISSION_ITEM_INT(extreme.clone()));
        v.send(
            GCS,
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq: u16::MAX,
                ..Default::default()
            }),
        );
        v.send(
            GCS,
            MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                seq: u16::MAX,
                ..Default::default()
            }),
        );
        v.send(GCS, count_msg(u16::MAX, MISSION));
        v.send(GCS, count_msg(1, MISSION));
        assert_eq!(
            v.ack_result(
                GCS,
                MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA { seq: 0, ..extreme })
            ),
            MavMissionResult::MAV_MISSION_INVALID_PARAM1
        );
        assert_old_kept(&v, &items, id);
        v.poll_at(u64::MAX);
    }
}
