//! The mission sequencer: walks the stored items one at a time and turns the current one into
//! a [`NavCommand`] for the flight controller, advancing only once the vehicle has really done
//! it (inside the acceptance sphere, hold time counted after arrival, settled on the surface
//! after a landing). No clock: time and position are passed in; items are read decoded (local
//! ENU, ENU headings).

use super::item::NavItem;
use super::store::{MissionStore, MAX_ITEMS};
use super::MissionLimits;
use crate::params::{Param, TABLE};
use core::fmt;
use mavlink::dialects::common::{MavCmd, MissionState};

/// Acceptance radius used when an item does not set one [m] (MissionLimits default): the default
/// of NAV_ACC_RAD, read from the parameter table.
pub const DEFAULT_ACCEPTANCE_RADIUS_M: f32 = TABLE[Param::NAV_ACC_RAD as usize].default;
/// A landing is over once the vehicle is this close to the surface [m] ...
pub const SURFACE_TOLERANCE_M: f32 = 0.3;
/// ... and has stayed there this long [us].
pub const SURFACE_SETTLE_US: u64 = 1_000_000;
/// Items finished within one update (DO items take no time); bounds the work of a DO_JUMP
/// loop without a NAV item, which then advances over several updates instead of hanging.
const MAX_STEPS_PER_UPDATE: usize = 16;
/// Pending events; the oldest is dropped when the caller does not drain them.
const EVENT_CAPACITY: usize = 32;

/// What the flight controller should do now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NavCommand {
    /// Fly to a local ENU position [m] (may be on the other side of the surface: the flight
    /// controller runs the arm-flip on its own), at `speed_m_s` if set, facing `yaw_rad`
    /// (paper ENU yaw) if set.
    Goto {
        /// Target position, ENU from home [m].
        position_enu_m: [f32; 3],
        /// Cruise speed set by DO_CHANGE_SPEED [m/s]; None: the controller's default.
        speed_m_s: Option<f32>,
        /// Heading (ENU, from east counter-clockwise) [rad]; None: controller's choice.
        yaw_rad: Option<f32>,
    },
    /// Climb vertically to `altitude_m` above the home surface.
    Takeoff {
        /// Target height above the surface [m].
        altitude_m: f32,
    },
    /// Descend (or rise) to the surface where the vehicle is.
    Land,
    /// Return home and land on the surface there.
    ReturnToLaunch,
    /// Hold the current position (mission paused, waiting, or between items).
    Hold,
    /// No mission to fly, or the mission is complete.
    Done,
}

/// Something the link layer reports (MISSION_ITEM_REACHED, MISSION_CURRENT, STATUSTEXT).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissionEvent {
    /// Item `seq` is done (sent for every finished item, DO and stepped-over ones included:
    /// MAVSDK decides "finished" from the last item's MISSION_ITEM_REACHED).
    ItemReached(u16),
    /// The current item is now `seq`.
    CurrentChanged(u16),
    /// The last item is done.
    Complete,
    /// Item `seq` was stepped over because this vehicle does not execute `command`.
    Skipped {
        /// Sequence number of the skipped item.
        seq: u16,
        /// Its command.
        command: MavCmd,
    },
}

/// Mission execution state (MISSION_CURRENT.mission_state).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExecState {
    /// No mission stored.
    NoMission,
    /// A mission is stored but has not been started.
    NotStarted,
    /// Executing items.
    Active,
    /// Paused (mode left Mission, or an item with autocontinue = 0 finished).
    Paused,
    /// Every item executed.
    Complete,
}

impl ExecState {
    /// The MAVLink MISSION_STATE value.
    pub fn mission_state(self) -> MissionState {
        match self {
            ExecState::NoMission => MissionState::MISSION_STATE_NO_MISSION,
            ExecState::NotStarted => MissionState::MISSION_STATE_NOT_STARTED,
            ExecState::Active => MissionState::MISSION_STATE_ACTIVE,
            ExecState::Paused => MissionState::MISSION_STATE_PAUSED,
            ExecState::Complete => MissionState::MISSION_STATE_COMPLETE,
        }
    }
}

impl fmt::Display for ExecState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ExecState::NoMission => "no mission",
            ExecState::NotStarted => "not started",
            ExecState::Active => "active",
            ExecState::Paused => "paused",
            ExecState::Complete => "complete",
        })
    }
}

/// Progress within the current item.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Not started yet: the next update initialises it.
    Begin,
    /// Flying to a waypoint / loiter point.
    Travel { target: [f32; 3] },
    /// Inside the acceptance sphere, holding until `until_us`.
    Holding { target: [f32; 3], until_us: u64 },
    /// Climbing to the takeoff altitude.
    Climb { altitude_m: f32 },
    /// Flying level to the landing point before descending.
    LandApproach { target: [f32; 3] },
    /// Descending to the surface; `since_us` when it first got there.
    Descend { since_us: Option<u64> },
    /// Return to launch; `since_us` when it was first settled at home on the surface.
    Return { since_us: Option<u64> },
    /// NAV_DELAY until `until_us`.
    Wait { until_us: u64 },
}

/// Outcome of working on the current item in one update.
enum Step {
    /// Keep flying this.
    Fly(NavCommand),
    /// The item is finished: advance.
    Finished,
    /// DO_JUMP taken: continue at this item.
    Jump(u16),
}

/// The sequencer.
#[derive(Clone)]
pub struct MissionExecutor {
    state: ExecState,
    current: u16,
    phase: Phase,
    generation: u32,
    speed_m_s: Option<f32>,
    acceptance_radius_m: f32,
    last_reached: Option<u16>,
    jumps_done: [u16; MAX_ITEMS],
    events: [MissionEvent; EVENT_CAPACITY],
    event_head: usize,
    event_len: usize,
}

impl MissionExecutor {
    /// An executor with no mission.
    pub const fn new() -> Self {
        Self {
            state: ExecState::NoMission,
            current: 0,
            phase: Phase::Begin,
            generation: 0,
            speed_m_s: None,
            acceptance_radius_m: DEFAULT_ACCEPTANCE_RADIUS_M,
            last_reached: None,
            jumps_done: [0; MAX_ITEMS],
            events: [MissionEvent::Complete; EVENT_CAPACITY],
            event_head: 0,
            event_len: 0,
        }
    }

    /// Take the executor's settings from the limits (default acceptance radius).
    pub fn apply_limits(&mut self, limits: &MissionLimits) {
        let r = limits.acceptance_radius_m;
        self.acceptance_radius_m = if r > 0.0 && r.is_finite() {
            r
        } else {
            DEFAULT_ACCEPTANCE_RADIUS_M
        };
    }

    /// Current item (the last item once complete).
    pub fn current_seq(&self) -> u16 {
        self.current
    }

    /// Execution state.
    pub fn state(&self) -> ExecState {
        self.state
    }

    /// The last item reported reached, for repeating MISSION_ITEM_REACHED on a lossy link.
    pub fn last_reached(&self) -> Option<u16> {
        self.last_reached
    }

    /// Notice a replaced or cleared mission (called by `start` and `update`; call it after an
    /// upload to refresh [`Self::state`] at once). A changed mission starts over: not started,
    /// current item = the one flagged current at upload, jump counters and speed reset.
    pub fn sync(&mut self, store: &MissionStore) {
        if store.generation() == self.generation {
            return;
        }
        self.generation = store.generation();
        self.reset_run();
        self.last_reached = None;
        self.current = store.start_seq();
        self.phase = Phase::Begin;
        if store.is_empty() {
            self.state = ExecState::NoMission;
        } else {
            self.state = ExecState::NotStarted;
            self.push_event(MissionEvent::CurrentChanged(self.current));
        }
    }

    /// Start (or resume) executing at `from_seq`. A fresh run (not started, or complete before)
    /// resets DO_JUMP counters and speed; resuming from pause keeps them and redoes the item
    /// (its hold time counts again). Returns false, changing nothing, if there is no mission or
    /// `from_seq` is out of range.
    pub fn start(&mut self, _now_us: u64, store: &MissionStore, from_seq: u16) -> bool {
        self.sync(store);
        if store.is_empty() || from_seq >= store.len() {
            return false;
        }
        if matches!(self.state, ExecState::NotStarted | ExecState::Complete) {
            self.reset_run();
        }
        self.state = ExecState::Active;
        self.current = from_seq;
        self.phase = Phase::Begin;
        self.push_event(MissionEvent::CurrentChanged(from_seq));
        true
    }

    /// Pause an active mission (mode changed away from Mission); `start` resumes it.
    pub fn pause(&mut self) {
        if self.state == ExecState::Active {
            self.state = ExecState::Paused;
        }
    }

    /// MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT: make `seq` the current item. An active
    /// mission flies to it at once; a complete one becomes startable again. False if out of
    /// range (nothing changes).
    pub fn set_current(&mut self, store: &MissionStore, seq: u16) -> bool {
        self.sync(store);
        if seq >= store.len() {
            return false;
        }
        self.current = seq;
        self.phase = Phase::Begin;
        if self.state == ExecState::Complete {
            self.state = ExecState::NotStarted;
        }
        self.push_event(MissionEvent::CurrentChanged(seq));
        true
    }

    /// The flight controller has landed on the surface (and may disarm): a current NAV_LAND
    /// or NAV_RETURN_TO_LAUNCH item is done now, without waiting for the settle time, so the
    /// mission still reports it reached (and completes if it was the last item). True if an
    /// item was finished.
    pub fn landed(&mut self, store: &MissionStore) -> bool {
        self.sync(store);
        if self.state != ExecState::Active {
            return false;
        }
        match store.get(self.current) {
            Some(item)
                if matches!(
                    item.nav.command,
                    MavCmd::MAV_CMD_NAV_LAND | MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH
                ) =>
            {
                let item = item.nav;
                self.advance(store, &item);
                true
            }
            _ => false,
        }
    }

    /// Zero every DO_JUMP counter (DO_SET_MISSION_CURRENT with param2 = 1).
    pub fn reset_jump_counters(&mut self) {
        self.jumps_done = [0; MAX_ITEMS];
    }

    /// Next pending event, oldest first.
    pub fn take_event(&mut self) -> Option<MissionEvent> {
        if self.event_len == 0 {
            return None;
        }
        let e = self.events[self.event_head];
        self.event_head = (self.event_head + 1) % EVENT_CAPACITY;
        self.event_len -= 1;
        Some(e)
    }

    /// One sequencer step at `now_us` with the vehicle at `position_enu_m` (local ENU from the
    /// origin [m], as the items' positions); `home_enu_m` is where an RTL item returns to (the
    /// current home, which DO_SET_HOME may have moved off the origin).
    pub fn update(
        &mut self,
        now_us: u64,
        position_enu_m: [f32; 3],
        store: &MissionStore,
        home_enu_m: [f32; 3],
    ) -> NavCommand {
        self.sync(store);
        match self.state {
            ExecState::NoMission | ExecState::Complete => return NavCommand::Done,
            ExecState::NotStarted | ExecState::Paused => return NavCommand::Hold,
            ExecState::Active => {}
        }
        for _ in 0..MAX_STEPS_PER_UPDATE {
            let item = match store.get(self.current) {
                Some(item) => item.nav,
                None => {
                    self.finish();
                    return NavCommand::Done;
                }
            };
            match self.step(now_us, position_enu_m, &item, home_enu_m) {
                Step::Fly(cmd) => return cmd,
                Step::Jump(target) => {
                    self.current = target;
                    self.phase = Phase::Begin;
                    self.push_event(MissionEvent::CurrentChanged(target));
                }
                Step::Finished => {
                    if !self.advance(store, &item) {
                        return if self.state == ExecState::Complete {
                            NavCommand::Done
                        } else {
                            NavCommand::Hold
                        };
                    }
                }
            }
        }
        NavCommand::Hold
    }

    /// Work on `item` (the current one).
    fn step(&mut self, now_us: u64, pos: [f32; 3], item: &NavItem, home_enu_m: [f32; 3]) -> Step {
        let seq = self.current;
        match item.command {
            MavCmd::MAV_CMD_NAV_WAYPOINT | MavCmd::MAV_CMD_NAV_LOITER_TIME => {
                let is_wp = item.command == MavCmd::MAV_CMD_NAV_WAYPOINT;
                if self.phase == Phase::Begin {
                    let target = if item.horizontal_unset() && !is_wp {
                        item.up_m().map(|up| [pos[0], pos[1], up])
                    } else {
                        item.position_enu_m()
                    };
                    match target {
                        Some(target) => self.phase = Phase::Travel { target },
                        None => return self.skip(seq, item.command),
                    }
                }
                let radius = if is_wp {
                    self.radius(item.param2)
                } else {
                    self.acceptance_radius_m
                };
                let yaw = if is_wp { item.yaw_rad } else { None };
                if let Phase::Travel { target } = self.phase {
                    if distance_sq(pos, target) <= radius * radius {
                        // Hold time counts from arrival (param1 [s]; NaN: none).
                        let until_us = now_us.saturating_add(seconds_to_us(item.param1));
                        self.phase = Phase::Holding { target, until_us };
                    }
                }
                match self.phase {
                    Phase::Holding { until_us, .. } if now_us >= until_us => Step::Finished,
                    Phase::Travel { target } | Phase::Holding { target, .. } => {
                        Step::Fly(NavCommand::Goto {
                            position_enu_m: target,
                            speed_m_s: self.speed_m_s,
                            yaw_rad: yaw,
                        })
                    }
                    _ => self.skip(seq, item.command),
                }
            }
            MavCmd::MAV_CMD_NAV_TAKEOFF => {
                if self.phase == Phase::Begin {
                    match item.up_m() {
                        Some(altitude_m) if altitude_m.is_finite() => {
                            self.phase = Phase::Climb { altitude_m }
                        }
                        _ => return self.skip(seq, item.command),
                    }
                }
                match self.phase {
                    // Done once within the acceptance radius of the altitude (or above it).
                    Phase::Climb { altitude_m }
                        if pos[2] >= altitude_m - self.acceptance_radius_m =>
                    {
                        Step::Finished
                    }
                    Phase::Climb { altitude_m } => Step::Fly(NavCommand::Takeoff { altitude_m }),
                    _ => self.skip(seq, item.command),
                }
            }
            MavCmd::MAV_CMD_NAV_LAND => {
                if self.phase == Phase::Begin {
                    self.phase = match item.horizontal_enu_m() {
                        Some(h) if !item.horizontal_unset() => Phase::LandApproach {
                            target: [h[0], h[1], pos[2]],
                        },
                        _ => Phase::Descend { since_us: None },
                    };
                }
                if let Phase::LandApproach { target } = self.phase {
                    let r = self.acceptance_radius_m;
                    if distance_sq([pos[0], pos[1], 0.0], [target[0], target[1], 0.0]) > r * r {
                        return Step::Fly(NavCommand::Goto {
                            position_enu_m: target,
                            speed_m_s: self.speed_m_s,
                            yaw_rad: None,
                        });
                    }
                    self.phase = Phase::Descend { since_us: None };
                }
                if let Phase::Descend { since_us } = self.phase {
                    let since_us =
                        settled(since_us, now_us, libm::fabsf(pos[2]) <= SURFACE_TOLERANCE_M);
                    self.phase = Phase::Descend { since_us };
                    if matches!(since_us, Some(t) if now_us.saturating_sub(t) >= SURFACE_SETTLE_US)
                    {
                        return Step::Finished;
                    }
                }
                Step::Fly(NavCommand::Land)
            }
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH => {
                let since_us = match self.phase {
                    Phase::Return { since_us } => since_us,
                    _ => None,
                };
                let r = self.acceptance_radius_m;
                let home_xy = [home_enu_m[0], home_enu_m[1], 0.0];
                let home_now = distance_sq([pos[0], pos[1], 0.0], home_xy) <= r * r
                    && libm::fabsf(pos[2]) <= SURFACE_TOLERANCE_M;
                let since_us = settled(since_us, now_us, home_now);
                self.phase = Phase::Return { since_us };
                if matches!(since_us, Some(t) if now_us.saturating_sub(t) >= SURFACE_SETTLE_US) {
                    Step::Finished
                } else {
                    Step::Fly(NavCommand::ReturnToLaunch)
                }
            }
            MavCmd::MAV_CMD_NAV_DELAY => {
                if self.phase == Phase::Begin {
                    if item.param1.is_nan() || item.param1 < 0.0 {
                        // Time-of-day delays need a clock this vehicle does not have.
                        return self.skip(seq, item.command);
                    }
                    self.phase = Phase::Wait {
                        until_us: now_us.saturating_add(seconds_to_us(item.param1)),
                    };
                }
                match self.phase {
                    Phase::Wait { until_us } if now_us < until_us => Step::Fly(NavCommand::Hold),
                    _ => Step::Finished,
                }
            }
            MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
                // param1 speed type: 0 airspeed, 1 ground speed (both: cruise speed here);
                // 2 / 3 climb / descent speed are not separate on this vehicle.
                if !(item.param1 == 0.0 || item.param1 == 1.0) {
                    return self.skip(seq, item.command);
                }
                let s = item.param2;
                if s == -2.0 {
                    self.speed_m_s = None;
                } else if s > 0.0 && s.is_finite() {
                    self.speed_m_s = Some(s);
                }
                Step::Finished
            }
            MavCmd::MAV_CMD_DO_JUMP => {
                let target = item.param1;
                let repeat = item.param2;
                let done = self
                    .jumps_done
                    .get(seq as usize)
                    .copied()
                    .unwrap_or(u16::MAX);
                let valid = target >= 0.0 && (target as usize) < MAX_ITEMS;
                if valid && (repeat < 0.0 || (done as f32) < repeat) {
                    if let Some(d) = self.jumps_done.get_mut(seq as usize) {
                        *d = d.saturating_add(1);
                    }
                    // No MISSION_ITEM_REACHED for a jump taken: MAVSDK would read a final
                    // DO_JUMP as the end of the mission.
                    Step::Jump(target as u16)
                } else {
                    Step::Finished
                }
            }
            command => self.skip(seq, command),
        }
    }

    /// Step over an item this vehicle does not execute.
    fn skip(&mut self, seq: u16, command: MavCmd) -> Step {
        self.push_event(MissionEvent::Skipped { seq, command });
        Step::Finished
    }

    /// Report the current item done and move on; false when the run stops here (complete, or
    /// paused by autocontinue = 0).
    fn advance(&mut self, store: &MissionStore, item: &NavItem) -> bool {
        let seq = self.current;
        self.last_reached = Some(seq);
        self.push_event(MissionEvent::ItemReached(seq));
        let next = seq.saturating_add(1);
        if next >= store.len() {
            self.finish();
            return false;
        }
        self.current = next;
        self.phase = Phase::Begin;
        self.push_event(MissionEvent::CurrentChanged(next));
        if !item.autocontinue {
            self.state = ExecState::Paused;
            return false;
        }
        true
    }

    fn finish(&mut self) {
        self.state = ExecState::Complete;
        self.phase = Phase::Begin;
        self.push_event(MissionEvent::Complete);
    }

    fn reset_run(&mut self) {
        self.reset_jump_counters();
        self.speed_m_s = None;
    }

    /// Acceptance radius of a waypoint: its param2 if positive, else the default.
    fn radius(&self, param2: f32) -> f32 {
        if param2 > 0.0 && param2.is_finite() {
            param2
        } else {
            self.acceptance_radius_m
        }
    }

    fn push_event(&mut self, e: MissionEvent) {
        if self.event_len == EVENT_CAPACITY {
            self.event_head = (self.event_head + 1) % EVENT_CAPACITY;
            self.event_len -= 1;
        }
        let tail = (self.event_head + self.event_len) % EVENT_CAPACITY;
        self.events[tail] = e;
        self.event_len += 1;
    }
}

impl Default for MissionExecutor {
    fn default() -> Self {
        Self::new()
    }
}

impl fmt::Debug for MissionExecutor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MissionExecutor")
            .field("state", &self.state)
            .field("current", &self.current)
            .field("phase", &self.phase)
            .finish()
    }
}

fn distance_sq(a: [f32; 3], b: [f32; 3]) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Seconds (NaN or negative: none) -> microseconds, saturating.
fn seconds_to_us(s: f32) -> u64 {
    if s > 0.0 {
        (s as f64 * 1e6) as u64
    } else {
        0
    }
}

/// Track since when a condition has held continuously.
fn settled(since_us: Option<u64>, now_us: u64, holds: bool) -> Option<u64> {
    if holds {
        Some(since_us.unwrap_or(now_us))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::item::test_items::{at, command, here, stored_all, waypoint};
    use std::vec::Vec;

    /// Home where it booted: the origin.
    const HOME_ENU: [f32; 3] = [0.0; 3];
    const STEP_US: u64 = 100_000;

    /// A waypoint at local ENU [m] with hold time [s] and acceptance radius [m] (0: default).
    fn wp(e: f32, n: f32, up: f32, hold_s: f32, radius_m: f32) -> NavItem {
        NavItem {
            param1: hold_s,
            param2: radius_m,
            ..waypoint(e, n, up)
        }
    }

    fn store(items: &[NavItem]) -> MissionStore {
        let mut s = MissionStore::new();
        s.load(&stored_all(items), 0, &MissionLimits::default())
            .unwrap();
        s
    }

    fn active(items: &[NavItem]) -> (MissionExecutor, MissionStore) {
        let s = store(items);
        let mut x = MissionExecutor::new();
        assert!(x.start(0, &s, 0));
        drain(&mut x);
        (x, s)
    }

    fn drain(x: &mut MissionExecutor) -> Vec<MissionEvent> {
        core::iter::from_fn(|| x.take_event()).collect()
    }

    /// Toy vehicle: moves 0.5 m per step toward the commanded point, lands at 0.5 m/step.
    fn fly(
        x: &mut MissionExecutor,
        s: &MissionStore,
        pos: &mut [f32; 3],
        t: &mut u64,
        steps: usize,
    ) -> Vec<MissionEvent> {
        let mut events = Vec::new();
        for _ in 0..steps {
            let target = match x.update(*t, *pos, s, HOME_ENU) {
                NavCommand::Goto { position_enu_m, .. } => Some(position_enu_m),
                NavCommand::Takeoff { altitude_m } => Some([pos[0], pos[1], altitude_m]),
                NavCommand::Land => Some([pos[0], pos[1], 0.0]),
                NavCommand::ReturnToLaunch => Some(HOME_ENU),
                NavCommand::Hold => None,
                NavCommand::Done => {
                    events.extend(drain(x));
                    break;
                }
            };
            if let Some(tg) = target {
                let d = [tg[0] - pos[0], tg[1] - pos[1], tg[2] - pos[2]];
                let n = libm::sqrtf(distance_sq(d, [0.0; 3]));
                let k = if n > 0.5 { 0.5 / n } else { 1.0 };
                for i in 0..3 {
                    pos[i] += d[i] * k;
                }
            }
            *t += STEP_US;
            events.extend(drain(x));
        }
        events
    }

    fn reached(events: &[MissionEvent]) -> Vec<u16> {
        events
            .iter()
            .filter_map(|e| match e {
                MissionEvent::ItemReached(s) => Some(*s),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn test_no_mission_update_is_done_and_start_refused() {
        let s = MissionStore::new();
        let mut x = MissionExecutor::new();
        assert_eq!(x.update(0, [0.0; 3], &s, HOME_ENU), NavCommand::Done);
        assert!(!x.start(0, &s, 0));
        assert_eq!(x.state(), ExecState::NoMission);
        assert_eq!(
            x.state().mission_state(),
            MissionState::MISSION_STATE_NO_MISSION
        );
    }

    #[test]
    fn test_not_started_update_holds_and_start_out_of_range_refused() {
        let s = store(&[wp(1.0, 0.0, 1.0, 0.0, 0.0)]);
        let mut x = MissionExecutor::new();
        assert_eq!(x.update(0, [0.0; 3], &s, HOME_ENU), NavCommand::Hold);
        assert_eq!(x.state(), ExecState::NotStarted);
        assert!(!x.start(0, &s, 1));
        assert_eq!(x.state(), ExecState::NotStarted);
    }

    #[test]
    fn test_active_waypoint_not_reached_does_not_advance() {
        // GIVEN a waypoint 4 m below the surface
        let (mut x, s) = active(&[wp(10.0, 0.0, -4.0, 0.0, 0.5), wp(0.0, 0.0, 1.0, 0.0, 0.5)]);
        // WHEN the vehicle is right above it, on the surface (horizontally there, 4 m off)
        for k in 0..50 {
            let cmd = x.update(k * STEP_US, [10.0, 0.0, 0.0], &s, HOME_ENU);
            // THEN it keeps being sent there: acceptance is 3D
            assert_eq!(
                cmd,
                NavCommand::Goto {
                    position_enu_m: [10.0, 0.0, -4.0],
                    speed_m_s: None,
                    yaw_rad: None
                }
            );
        }
        assert_eq!(x.current_seq(), 0);
        assert!(reached(&drain(&mut x)).is_empty());
        // WHEN it gets within the radius, THEN the item is reached
        x.update(6_000_000, [10.0, 0.0, -3.6], &s, HOME_ENU);
        assert_eq!(reached(&drain(&mut x)), [0]);
        assert_eq!(x.current_seq(), 1);
    }

    #[test]
    fn test_active_waypoint_hold_time_counted_after_arrival() {
        let (mut x, s) = active(&[wp(5.0, 0.0, 2.0, 3.0, 0.0), wp(0.0, 0.0, 2.0, 0.0, 0.0)]);
        // Far away for 10 s: the hold time must not run while travelling.
        for k in 0..100 {
            x.update(k * STEP_US, [0.0, 0.0, 2.0], &s, HOME_ENU);
        }
        assert_eq!(x.current_seq(), 0);
        // Arrive at t = 10 s (default radius 0.5 m): still held until t = 13 s.
        let t0 = 10_000_000;
        x.update(t0, [5.2, 0.0, 2.0], &s, HOME_ENU);
        x.update(t0 + 2_900_000, [5.2, 0.0, 2.0], &s, HOME_ENU);
        assert_eq!(x.current_seq(), 0);
        let cmd = x.update(t0 + 3_000_000, [5.2, 0.0, 2.0], &s, HOME_ENU);
        assert_eq!(x.current_seq(), 1);
        assert!(matches!(
            cmd,
            NavCommand::Goto {
                position_enu_m: [0.0, 0.0, 2.0],
                ..
            }
        ));
    }

    #[test]
    fn test_active_do_jump_repeats_then_falls_through() {
        // 0: wp A, 1: wp B, 2: jump to 0 twice, 3: wp C -> A B A B A B C
        let items = [
            wp(2.0, 0.0, 1.0, 0.0, 0.0),
            wp(0.0, 2.0, 1.0, 0.0, 0.0),
            command(MavCmd::MAV_CMD_DO_JUMP, 0.0, 2.0),
            wp(0.0, 0.0, 1.0, 0.0, 0.0),
        ];
        let (mut x, s) = active(&items);
        let (mut pos, mut t) = ([0.0, 0.0, 1.0], 0);
        let ev = fly(&mut x, &s, &mut pos, &mut t, 2000);
        assert_eq!(reached(&ev), [0, 1, 0, 1, 0, 1, 2, 3]);
        assert_eq!(ev.last(), Some(&MissionEvent::Complete));
        assert_eq!(x.state(), ExecState::Complete);
        assert_eq!(x.current_seq(), 3);
        // A fresh start resets the counters: the loop runs again.
        assert!(x.start(t, &s, 0));
        let ev = fly(&mut x, &s, &mut pos, &mut t, 2000);
        assert_eq!(reached(&ev), [0, 1, 0, 1, 0, 1, 2, 3]);
    }

    #[test]
    fn test_active_endless_do_jump_loop_stays_bounded() {
        // A DO-only loop never takes time; each update must still return.
        let items = [
            command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, 1.0, 2.0),
            command(MavCmd::MAV_CMD_DO_JUMP, 0.0, -1.0),
        ];
        let (mut x, s) = active(&items);
        for k in 0..100 {
            assert_eq!(
                x.update(k * STEP_US, [0.0; 3], &s, HOME_ENU),
                NavCommand::Hold
            );
        }
        assert_eq!(x.state(), ExecState::Active);
    }

    #[test]
    fn test_active_unsupported_item_skipped_with_event() {
        let items = [
            wp(1.0, 0.0, 1.0, 0.0, 0.0),
            command(MavCmd::MAV_CMD_IMAGE_START_CAPTURE, 0.0, 0.0),
            wp(0.0, 0.0, 1.0, 0.0, 0.0),
        ];
        let (mut x, s) = active(&items);
        let (mut pos, mut t) = ([0.0, 0.0, 1.0], 0);
        let ev = fly(&mut x, &s, &mut pos, &mut t, 200);
        assert!(ev.contains(&MissionEvent::Skipped {
            seq: 1,
            command: MavCmd::MAV_CMD_IMAGE_START_CAPTURE
        }));
        assert_eq!(reached(&ev), [0, 1, 2]);
        assert_eq!(x.state(), ExecState::Complete);
    }

    #[test]
    fn test_active_change_speed_reaches_goto_with_yaw() {
        let mut w = wp(3.0, 0.0, 1.0, 0.0, 0.0);
        w.yaw_rad = Some(0.25);
        let items = [command(MavCmd::MAV_CMD_DO_CHANGE_SPEED, 1.0, 1.5), w];
        let (mut x, s) = active(&items);
        match x.update(0, [0.0; 3], &s, HOME_ENU) {
            NavCommand::Goto {
                speed_m_s,
                yaw_rad: Some(yaw),
                ..
            } => {
                assert_eq!(speed_m_s, Some(1.5));
                assert_eq!(yaw, 0.25);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(reached(&drain(&mut x)), [0]);
    }

    #[test]
    fn test_active_takeoff_then_land_waits_for_surface() {
        let takeoff = here(MavCmd::MAV_CMD_NAV_TAKEOFF, 3.0);
        let land = command(MavCmd::MAV_CMD_NAV_LAND, 0.0, 0.0);
        let (mut x, s) = active(&[takeoff, land]);
        assert_eq!(
            x.update(0, [0.0; 3], &s, HOME_ENU),
            NavCommand::Takeoff { altitude_m: 3.0 }
        );
        assert_eq!(x.update(1, [0.0, 0.0, 2.6], &s, HOME_ENU), NavCommand::Land);
        // On the surface, but only just: the landing completes after the settle time.
        assert_eq!(
            x.update(10, [0.0, 0.0, 0.1], &s, HOME_ENU),
            NavCommand::Land
        );
        assert_eq!(
            x.update(10 + SURFACE_SETTLE_US - 1, [0.0, 0.0, 0.0], &s, HOME_ENU),
            NavCommand::Land
        );
        assert_eq!(
            x.update(10 + SURFACE_SETTLE_US, [0.0, 0.0, 0.0], &s, HOME_ENU),
            NavCommand::Done
        );
        assert_eq!(reached(&drain(&mut x)), [0, 1]);
    }

    #[test]
    fn test_active_land_landed_notice_finishes_item() {
        let land = command(MavCmd::MAV_CMD_NAV_LAND, 0.0, 0.0);
        let (mut x, s) = active(&[wp(0.0, 0.0, 2.0, 0.0, 0.0), land]);
        // Not on a Land item yet: nothing happens.
        assert!(!x.landed(&s));
        assert_eq!(x.update(0, [0.0, 0.0, 2.0], &s, HOME_ENU), NavCommand::Land);
        // The controller landed and disarms before the settle time: the item still completes.
        assert!(x.landed(&s));
        assert_eq!(x.state(), ExecState::Complete);
        assert_eq!(reached(&drain(&mut x)), [0, 1]);
        assert!(!x.landed(&s));
    }

    #[test]
    fn test_active_land_with_position_flies_there_first() {
        let land = at(MavCmd::MAV_CMD_NAV_LAND, [4.0, 0.0, 0.0]);
        let (mut x, s) = active(&[land]);
        assert_eq!(
            x.update(0, [0.0, 0.0, 2.0], &s, HOME_ENU),
            NavCommand::Goto {
                position_enu_m: [4.0, 0.0, 2.0],
                speed_m_s: None,
                yaw_rad: None
            }
        );
        assert_eq!(x.update(1, [4.0, 0.1, 2.0], &s, HOME_ENU), NavCommand::Land);
    }

    #[test]
    fn test_active_rtl_completes_at_home_on_surface() {
        let rtl = command(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, f32::NAN, f32::NAN);
        let (mut x, s) = active(&[rtl]);
        assert_eq!(
            x.update(0, [5.0, 0.0, 0.0], &s, HOME_ENU),
            NavCommand::ReturnToLaunch
        );
        assert_eq!(
            x.update(SURFACE_SETTLE_US * 3, [5.0, 0.0, 0.0], &s, HOME_ENU),
            NavCommand::ReturnToLaunch
        );
        let t = SURFACE_SETTLE_US * 4;
        assert_eq!(
            x.update(t, [0.1, 0.0, -0.1], &s, HOME_ENU),
            NavCommand::ReturnToLaunch
        );
        assert_eq!(
            x.update(t + SURFACE_SETTLE_US, [0.1, 0.0, -0.1], &s, HOME_ENU),
            NavCommand::Done
        );
    }

    #[test]
    fn test_active_rtl_completes_at_a_moved_home_not_the_origin() {
        let rtl = command(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, f32::NAN, f32::NAN);
        let (mut x, s) = active(&[rtl]);
        let home = [20.0, -10.0, 0.0];
        // Settled at the origin (the boot home): not done, home has moved.
        for k in 0..4 {
            assert_eq!(
                x.update(k * SURFACE_SETTLE_US, [0.0, 0.0, 0.0], &s, home),
                NavCommand::ReturnToLaunch
            );
        }
        let t = SURFACE_SETTLE_US * 5;
        assert_eq!(
            x.update(t, [19.9, -10.1, -0.1], &s, home),
            NavCommand::ReturnToLaunch
        );
        assert_eq!(
            x.update(t + SURFACE_SETTLE_US, [19.9, -10.1, -0.1], &s, home),
            NavCommand::Done
        );
    }

    #[test]
    fn test_active_delay_holds_for_its_time() {
        let delay = command(MavCmd::MAV_CMD_NAV_DELAY, 2.0, -1.0);
        let (mut x, s) = active(&[delay, wp(0.0, 0.0, 0.0, 0.0, 0.0)]);
        assert_eq!(
            x.update(1_000_000, [0.0; 3], &s, HOME_ENU),
            NavCommand::Hold
        );
        assert_eq!(
            x.update(2_900_000, [0.0; 3], &s, HOME_ENU),
            NavCommand::Hold
        );
        // Reached at 3 s; the zero-hold waypoint at the vehicle's position follows at once.
        assert_eq!(
            x.update(3_000_000, [0.0; 3], &s, HOME_ENU),
            NavCommand::Done
        );
        assert_eq!(reached(&drain(&mut x)), [0, 1]);
    }

    #[test]
    fn test_active_loiter_time_here_when_position_unset() {
        let loiter = NavItem {
            param1: 1.0,
            ..here(MavCmd::MAV_CMD_NAV_LOITER_TIME, -2.0)
        };
        let (mut x, s) = active(&[loiter]);
        let cmd = x.update(0, [7.0, 8.0, 0.0], &s, HOME_ENU);
        assert_eq!(
            cmd,
            NavCommand::Goto {
                position_enu_m: [7.0, 8.0, -2.0],
                speed_m_s: None,
                yaw_rad: None
            }
        );
        x.update(100, [7.0, 8.0, -2.0], &s, HOME_ENU);
        assert_eq!(x.update(100 + 999_999, [7.0, 8.0, -2.0], &s, HOME_ENU), cmd);
        assert_eq!(
            x.update(100 + 1_000_000, [7.0, 8.0, -2.0], &s, HOME_ENU),
            NavCommand::Done
        );
    }

    #[test]
    fn test_active_autocontinue_zero_pauses_after_item() {
        let mut first = wp(0.0, 0.0, 0.0, 0.0, 0.0);
        first.autocontinue = false;
        let (mut x, s) = active(&[first, wp(1.0, 0.0, 0.0, 0.0, 0.0)]);
        assert_eq!(x.update(0, [0.0; 3], &s, HOME_ENU), NavCommand::Hold);
        assert_eq!((x.state(), x.current_seq()), (ExecState::Paused, 1));
        assert!(x.start(1, &s, x.current_seq()));
        assert!(matches!(
            x.update(2, [0.0; 3], &s, HOME_ENU),
            NavCommand::Goto { .. }
        ));
    }

    #[test]
    fn test_paused_start_resumes_same_item_and_restarts_hold() {
        let (mut x, s) = active(&[wp(0.0, 0.0, 0.0, 5.0, 0.0), wp(1.0, 0.0, 0.0, 0.0, 0.0)]);
        x.update(0, [0.0; 3], &s, HOME_ENU); // arrived, holding until 5 s
        x.pause();
        assert_eq!(
            x.update(6_000_000, [0.0; 3], &s, HOME_ENU),
            NavCommand::Hold
        );
        assert_eq!(
            x.state().mission_state(),
            MissionState::MISSION_STATE_PAUSED
        );
        assert!(x.start(6_000_000, &s, x.current_seq()));
        x.update(6_000_000, [0.0; 3], &s, HOME_ENU);
        x.update(10_000_000, [0.0; 3], &s, HOME_ENU);
        assert_eq!(x.current_seq(), 0, "hold restarted at resume");
        x.update(11_000_000, [0.0; 3], &s, HOME_ENU);
        assert_eq!(x.current_seq(), 1);
    }

    #[test]
    fn test_active_mission_replaced_starts_over() {
        let (mut x, mut s) = active(&[wp(5.0, 0.0, 0.0, 0.0, 0.0), wp(6.0, 0.0, 0.0, 0.0, 0.0)]);
        x.update(0, [5.0, 0.0, 0.0], &s, HOME_ENU);
        assert_eq!(x.current_seq(), 1);
        s.load(
            &stored_all(&[wp(9.0, 0.0, 0.0, 0.0, 0.0)]),
            0,
            &MissionLimits::default(),
        )
        .unwrap();
        assert_eq!(x.update(1, [5.0, 0.0, 0.0], &s, HOME_ENU), NavCommand::Hold);
        assert_eq!((x.state(), x.current_seq()), (ExecState::NotStarted, 0));
        s.clear();
        assert_eq!(x.update(2, [5.0, 0.0, 0.0], &s, HOME_ENU), NavCommand::Done);
        assert_eq!(x.state(), ExecState::NoMission);
    }

    #[test]
    fn test_complete_set_current_makes_it_startable() {
        let (mut x, s) = active(&[wp(0.0, 0.0, 0.0, 0.0, 0.0), wp(0.0, 0.0, 0.0, 0.0, 0.0)]);
        assert_eq!(x.update(0, [0.0; 3], &s, HOME_ENU), NavCommand::Done);
        assert_eq!((x.state(), x.current_seq()), (ExecState::Complete, 1));
        assert!(!x.set_current(&s, 2));
        assert!(x.set_current(&s, 1));
        assert_eq!(x.state(), ExecState::NotStarted);
        assert!(x.start(1, &s, x.current_seq()));
        assert_eq!(x.update(1, [0.0; 3], &s, HOME_ENU), NavCommand::Done);
    }

    #[test]
    fn test_active_nan_position_never_reaches() {
        let (mut x, s) = active(&[wp(0.0, 0.0, 0.0, 0.0, 0.0)]);
        for k in 0..10 {
            assert!(matches!(
                x.update(k, [f32::NAN; 3], &s, HOME_ENU),
                NavCommand::Goto { .. }
            ));
        }
        assert_eq!(x.current_seq(), 0);
    }

    #[test]
    fn test_active_event_queue_overflow_keeps_newest() {
        let mut x = MissionExecutor::new();
        for k in 0..(EVENT_CAPACITY as u16 + 5) {
            x.push_event(MissionEvent::ItemReached(k));
        }
        let ev = drain(&mut x);
        assert_eq!(ev.len(), EVENT_CAPACITY);
        assert_eq!(ev[0], MissionEvent::ItemReached(5));
    }
}
