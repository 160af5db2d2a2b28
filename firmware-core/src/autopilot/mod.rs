//! The aggregate the host drives, as a flight controller's main loop would: one control step per
//! call, MAVLink datagrams in, MAVLink frames out. No clock and no I/O: time is passed in.
//!
//! Per [`Autopilot::step`]: battery model, failsafes (link loss, offboard setpoint loss), the
//! mission sequencer in Mission mode, the navigator (mode -> setpoint), the flight controller
//! (setpoint -> actuators), medium-change STATUSTEXTs, telemetry streams. Per
//! [`Autopilot::handle_datagram`]: frames checked and dispatched to the microservices
//! (commands, parameters, missions, offboard, TIMESYNC/PING); replies are queued for
//! [`Autopilot::poll_transmit`].
//!
//! Submodules: [`flight_mode`] (modes and their PX4 encoding), [`navigator`] (tasks ->
//! setpoints), [`battery`] (the battery model), `commands` (the command microservice),
//! `offboard` (SET_POSITION_TARGET_*).

// Ground stations still send the legacy commands, frames and messages (SET_MODE, PING,
// GET_HOME_POSITION, *_INT frames); they must be understood.
#![allow(deprecated)]

pub mod battery;
mod commands;
mod faults;
pub mod flight_mode;
pub mod navigator;
mod offboard;
#[cfg(test)]
mod tests;

use crate::feedback::{Actuators, Feedback};
use crate::flight::{FlightController, MediumMode, ModeEvent, Setpoint};
use crate::link::command::{CommandRequest, RawCommand, Sender};
use crate::link::frames::GeoOrigin;
use crate::link::mission_protocol::{MissionService, ProtocolTiming};
use crate::link::outbox::Outbox;
use crate::link::param_protocol::{self, ParamList, SetOutcome};
use crate::link::peers::PeerTable;
use crate::link::streams::{id, StreamScheduler, STREAMS};
use crate::link::telemetry::{self, Snapshot, TargetSnapshot};
use crate::link::text::Text;
use crate::link::wire::{self, Frames, RawFrame};
use crate::mission::{MissionEvent, MissionLimits, NavCommand, MAX_ITEMS};
use crate::params::nav::{FailsafeAction, NavConfig};
use crate::params::{ParamError, ParamStore};
use crate::text;
use battery::Battery;
use flight_mode::FlightMode;
use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};
use navigator::{
    clamp_to_side, water_side, Activity, Crossing, NavEvent, Navigator, RtlPhase, Task,
};

/// MAV_COMP_ID_AUTOPILOT1: the only component id this autopilot uses.
pub const COMPONENT_ID: u8 = 1;
/// Interval of HEARTBEAT [us] (1 Hz, simulated time).
pub const HEARTBEAT_INTERVAL_US: u64 = 1_000_000;
/// force value of MAV_CMD_COMPONENT_ARM_DISARM param2 that skips the checks.
pub const ARM_FORCE_MAGIC: f32 = 21196.0;
/// A vehicle this close to the surface [m] and this slow [m/s] counts as at the surface (may
/// disarm, may idle its motors).
const AT_SURFACE_ALT_M: f32 = 0.3;
const AT_SURFACE_SPEED_M_S: f32 = 0.3;
/// Times the last MISSION_ITEM_REACHED is repeated (1 Hz) after a mission completes.
const REACHED_REPEATS: u8 = 10;

/// Where the vehicle boots: system id and the home position on the water surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BootConfig {
    /// MAVLink system id (component id is always MAV_COMP_ID_AUTOPILOT1).
    pub system_id: u8,
    /// Home latitude [deg].
    pub home_lat_deg: f64,
    /// Home longitude [deg].
    pub home_lon_deg: f64,
    /// Altitude of the water surface above mean sea level at home [m].
    pub home_alt_amsl_m: f32,
    /// UNIX time at boot [us] (SYSTEM_TIME is this plus the simulated time since boot).
    pub unix_time_at_boot_us: u64,
    /// Simulated seconds per wall-clock second (1 = real time). Ground stations pace their
    /// HEARTBEATs, offboard setpoints and mission-transfer retries by the wall clock, so the
    /// timeouts that watch them (FS_LINK_TIMEOUT, FS_OFFB_TIMEOUT, mission upload retries) run
    /// on simulated time divided by this. Everything else is simulated time. Not finite or not
    /// positive: 1. A host running "as fast as possible" passes the measured ratio through
    /// [`Autopilot::set_speedup`] instead.
    pub speedup: f32,
}

impl BootConfig {
    /// A vehicle with system id `system_id` at home (`lat`, `lon`, surface altitude AMSL),
    /// real time, UNIX time 0 at boot.
    pub fn new(system_id: u8, home_lat_deg: f64, home_lon_deg: f64, home_alt_amsl_m: f32) -> Self {
        Self {
            system_id,
            home_lat_deg,
            home_lon_deg,
            home_alt_amsl_m,
            unix_time_at_boot_us: 0,
            speedup: 1.0,
        }
    }
}

/// Counters of the link layer, for the host's log and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Frames parsed and accepted.
    pub frames_received: u32,
    /// Datagram bytes or frames dropped: garbage, truncated, bad CRC, unknown id, wrong target
    /// (a run of unreadable bytes between good frames counts once).
    pub frames_dropped: u32,
    /// Frames queued for sending.
    pub frames_sent: u32,
    /// Frames not sent because the transmit queue was full or the host's buffer too small.
    pub frames_not_sent: u32,
}

/// A snapshot of the autopilot's state for the host's logs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutopilotStatus {
    /// Flight mode.
    pub mode: FlightMode,
    /// Armed.
    pub armed: bool,
    /// Motors allowed to run this step.
    pub motors_on: bool,
    /// Medium mode of the flight controller.
    pub medium: MediumMode,
    /// Setpoint of the last step.
    pub setpoint: Option<Setpoint>,
    /// Ground stations lost while armed.
    pub link_lost: bool,
}

/// Transmit side: sequence numbers, encoding, the queue.
struct Tx {
    outbox: Outbox,
    seq: u8,
    system_id: u8,
    sent: u32,
    not_sent: u32,
}

impl Tx {
    fn header(&mut self) -> MavHeader {
        let h = MavHeader {
            system_id: self.system_id as u32,
            component_id: COMPONENT_ID,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        h
    }

    fn send(&mut self, msg: &MavMessage) {
        let h = self.header();
        self.push(wire::encode(h, msg));
    }

    fn push(&mut self, frame: mavlink::MAVLinkV2MessageRaw) {
        if self.outbox.push(frame) {
            self.sent = self.sent.wrapping_add(1);
        } else {
            self.not_sent = self.not_sent.wrapping_add(1);
        }
    }

    fn statustext(&mut self, severity: MavSeverity, text: Text) {
        self.send(&MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: text.to_field().into(),
            id: 0,
            chunk_seq: 0,
        }));
    }
}

/// Offboard control bookkeeping (link time).
#[derive(Clone, Copy, Debug, Default)]
struct OffboardState {
    /// Link time of the last SET_POSITION_TARGET_* [us].
    last_setpoint_us: Option<u64>,
    /// Link time Offboard mode was entered [us].
    entered_us: u64,
    /// The last target received, to apply on entering Offboard.
    last_task: Option<Task>,
}

/// The autopilot.
pub struct Autopilot {
    boot: BootConfig,
    origin: GeoOrigin,
    params: ParamStore,
    params_dirty: bool,
    nav_cfg: NavConfig,
    rx_received: u32,
    rx_dropped: u32,
    tx: Tx,
    param_list: ParamList,
    streams: StreamScheduler,
    peers: PeerTable,
    fc: FlightController,
    navigator: Navigator,
    mission: MissionService,
    battery: Battery,
    now_us: u64,
    fb: Option<Feedback>,
    armed: bool,
    mode: FlightMode,
    home_enu_m: [f32; 3],
    actuators: Actuators,
    motors_on: bool,
    activity: Activity,
    link_lost: bool,
    offboard: OffboardState,
    speed_override_m_s: Option<f32>,
    next_heartbeat_us: u64,
    mission_hold: Option<[f32; 3]>,
    pending_takeoff_alt_m: Option<f32>,
    speedup: f32,
    link_clock_us: f64,
    link_last_sim_us: u64,
    blackout: faults::Blackout,
    cross_failures: u8,
    tilted_since_us: Option<u64>,
    reached_repeats: u8,
}

impl Autopilot {
    /// A disarmed autopilot in Hold with every parameter at its default.
    pub fn new(boot: BootConfig) -> Self {
        let params = ParamStore::new();
        let nav_cfg = NavConfig::from_params(&params);
        let mut ap = Self {
            boot,
            origin: GeoOrigin {
                lat_deg: boot.home_lat_deg,
                lon_deg: boot.home_lon_deg,
                alt_amsl_m: boot.home_alt_amsl_m,
            },
            fc: FlightController::new(&params),
            params,
            params_dirty: false,
            nav_cfg,
            rx_received: 0,
            rx_dropped: 0,
            tx: Tx {
                outbox: Outbox::new(),
                seq: 0,
                system_id: boot.system_id,
                sent: 0,
                not_sent: 0,
            },
            param_list: ParamList::default(),
            streams: StreamScheduler::new(),
            peers: PeerTable::default(),
            navigator: Navigator::new(),
            mission: MissionService::new(),
            battery: Battery::new(),
            now_us: 0,
            fb: None,
            armed: false,
            mode: FlightMode::Hold,
            home_enu_m: [0.0; 3],
            actuators: Actuators::idle(0.0),
            motors_on: false,
            activity: Activity::OnSurface,
            link_lost: false,
            offboard: OffboardState::default(),
            speed_override_m_s: None,
            next_heartbeat_us: 0,
            mission_hold: None,
            pending_takeoff_alt_m: None,
            speedup: if boot.speedup.is_finite() && boot.speedup > 0.0 {
                boot.speedup
            } else {
                1.0
            },
            link_clock_us: 0.0,
            link_last_sim_us: 0,
            blackout: faults::Blackout::default(),
            cross_failures: 0,
            tilted_since_us: None,
            reached_repeats: 0,
        };
        ap.params_changed();
        ap
    }

    /// Boot configuration.
    pub fn boot_config(&self) -> &BootConfig {
        &self.boot
    }

    // ------------------------------------------------------------------ host interface

    /// One control step at time `now_us` (simulated microseconds since boot).
    pub fn step(&mut self, now_us: u64, fb: &Feedback) -> Actuators {
        self.now_us = now_us;
        self.fb = Some(*fb);
        self.battery
            .update(now_us, &self.actuators.rotor_omega_cmd_rad_s);
        let link_now = self.link_us(now_us);
        self.poll_blackout(link_now);
        self.check_failsafes();
        self.check_loss_of_control();
        if self.mode == FlightMode::Mission && self.armed {
            self.run_mission(fb);
        }
        if !self.armed {
            self.navigator.set_task(Task::Idle);
        }
        let crossing = self.crossing();
        let out = self.navigator.update(
            now_us,
            fb,
            self.fc.medium(),
            &self.nav_cfg,
            &crossing,
            self.home_enu_m,
        );
        self.motors_on = self.armed && out.motors;
        self.activity = if self.armed {
            out.activity
        } else {
            Activity::OnSurface
        };
        if let Some(e) = out.event {
            self.on_nav_event(e);
        }
        self.actuators = self.fc.step(now_us, fb, &out.setpoint, self.motors_on);
        while let Some(e) = self.fc.take_event() {
            self.report_medium_event(&e);
        }
        self.drain_mission_events();
        let tx = &mut self.tx;
        self.mission.poll(link_now, &mut |m| tx.send(&m));
        self.emit_streams(now_us);
        self.actuators
    }

    /// Handle one received UDP datagram (zero or more MAVLink frames) from the host's peer
    /// `peer` (an index into the host's peer table, used for link-loss detection). Malformed
    /// frames are dropped and counted in [`LinkStats`].
    pub fn handle_datagram(&mut self, now_us: u64, peer: u8, bytes: &[u8]) {
        self.now_us = self.now_us.max(now_us);
        self.advance_link_clock(now_us);
        let mut in_bad_run = false;
        for item in Frames::new(bytes) {
            match item {
                Ok(frame) => {
                    in_bad_run = false;
                    self.handle_frame(now_us, peer, &frame);
                }
                Err(_) => {
                    if !in_bad_run {
                        self.rx_dropped = self.rx_dropped.wrapping_add(1);
                    }
                    in_bad_run = true;
                }
            }
        }
    }

    /// Next outgoing MAVLink frame, written into `out` (at least 280 bytes); returns its length.
    /// The host sends every frame to every known peer.
    pub fn poll_transmit(&mut self, out: &mut [u8]) -> Option<usize> {
        loop {
            let frame = match self.tx.outbox.pop() {
                Some(f) => f,
                None => {
                    let msg = self.param_list.next(&self.params)?;
                    let h = self.tx.header();
                    self.tx.sent = self.tx.sent.wrapping_add(1);
                    wire::encode(h, &msg)
                }
            };
            let bytes = frame.raw_bytes();
            if out.len() < bytes.len() {
                self.tx.not_sent = self.tx.not_sent.wrapping_add(1);
                continue;
            }
            out[..bytes.len()].copy_from_slice(bytes);
            return Some(bytes.len());
        }
    }

    /// Set a parameter by name (used by the host to load defaults from `params/` and the
    /// persisted store). Refused values leave the old value in place. Does not mark the store
    /// dirty.
    pub fn set_param(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        self.params.set(name, value)?;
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

    /// Link-layer counters.
    pub fn link_stats(&self) -> LinkStats {
        LinkStats {
            frames_received: self.rx_received,
            frames_dropped: self.rx_dropped,
            frames_sent: self.tx.sent,
            frames_not_sent: self.tx.not_sent.wrapping_add(self.tx.outbox.overflowed()),
        }
    }

    /// Flight mode, armed state, medium and setpoint, for the host's logs.
    pub fn status(&self) -> AutopilotStatus {
        AutopilotStatus {
            mode: self.mode,
            armed: self.armed,
            motors_on: self.motors_on,
            medium: self.fc.medium(),
            setpoint: self.navigator.last_setpoint(),
            link_lost: self.link_lost,
        }
    }

    /// The flight controller (U1..U4, mode, status for logs and plots).
    pub fn flight_controller(&self) -> &FlightController {
        &self.fc
    }

    /// The mission service (store, executor state).
    pub fn mission(&self) -> &MissionService {
        &self.mission
    }

    /// Flight mode.
    pub fn flight_mode(&self) -> FlightMode {
        self.mode
    }

    /// Armed.
    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// Home, local ENU [m].
    pub fn home_enu_m(&self) -> [f32; 3] {
        self.home_enu_m
    }

    // ------------------------------------------------------------------ parameters

    fn params_changed(&mut self) {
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

    // ------------------------------------------------------------------ time

    /// Advance the link clock to simulated time `now_us` (never backwards).
    fn advance_link_clock(&mut self, now_us: u64) {
        if now_us > self.link_last_sim_us {
            let s = self.speedup as f64;
            let s = if s.is_nan() || s <= 0.0 { 1.0 } else { s };
            self.link_clock_us += (now_us - self.link_last_sim_us) as f64 / s;
            self.link_last_sim_us = now_us;
        }
    }

    /// Link time [us]: simulated time divided by the speedup (see [`BootConfig::speedup`]),
    /// integrated so a changed speedup never makes it jump.
    fn link_us(&mut self, now_us: u64) -> u64 {
        self.advance_link_clock(now_us);
        self.link_clock_us as u64
    }

    /// Change the ratio of simulated to wall-clock time (the host may pass the measured ratio
    /// when it runs as fast as it can). Non-finite or non-positive values are ignored.
    pub fn set_speedup(&mut self, speedup: f32) {
        let now = self.now_us;
        self.advance_link_clock(now);
        if speedup.is_finite() && speedup > 0.0 {
            self.speedup = speedup;
        }
    }

    fn crossing(&self) -> Crossing {
        let c = self.fc.config();
        Crossing {
            eps_m: c.modes.eps_m,
            margin_m: c.layer_margin_m,
            cross_radius_m: c.cross_radius_m,
        }
    }

    // ------------------------------------------------------------------ vehicle state helpers

    fn feedback(&self) -> Feedback {
        self.fb.unwrap_or(Feedback::at_rest())
    }

    fn yaw_now(&self) -> f32 {
        self.feedback().euler_rad[2]
    }

    /// Near the surface and slow: may disarm, may idle.
    fn at_surface(&self) -> bool {
        let Some(fb) = self.fb else { return true };
        let v = fb.velocity_enu_m_s;
        let speed = libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        libm::fabsf(fb.altitude_m()) <= AT_SURFACE_ALT_M
            && speed <= AT_SURFACE_SPEED_M_S
            && !self.fc.medium().is_critical()
    }

    /// Pre-arm checks; the reason of the first one that fails.
    fn prearm_check(&self) -> Result<(), Text> {
        let Some(fb) = self.fb else {
            return Err(Text::of("no position yet"));
        };
        let finite = fb
            .position_enu_m
            .iter()
            .chain(fb.velocity_enu_m_s.iter())
            .chain(fb.euler_rad.iter())
            .all(|v| v.is_finite())
            && fb.arm_angle_rad.is_finite();
        if !finite {
            return Err(Text::of("state not valid"));
        }
        let tilt = libm::fabsf(fb.euler_rad[0]).max(libm::fabsf(fb.euler_rad[1]));
        if tilt > self.nav_cfg.arm_max_tilt_rad {
            return Err(text!(
                "tilt {:.0} deg above COM_ARM_TILT {:.0}",
                tilt.to_degrees(),
                self.nav_cfg.arm_max_tilt_rad.to_degrees()
            ));
        }
        let arm = fb.arm_angle_rad;
        if libm::fabsf(arm) > 0.1 && libm::fabsf(arm - core::f32::consts::PI) > 0.1 {
            return Err(Text::of("arms mid-flip"));
        }
        let depth = -fb.altitude_m();
        if depth > self.nav_cfg.max_depth_m {
            return Err(text!(
                "depth {:.1} m beyond MIS_MAX_DEPTH {:.1}",
                depth,
                self.nav_cfg.max_depth_m
            ));
        }
        let bat = self.battery.state(
            self.nav_cfg.battery_capacity_mah,
            self.nav_cfg.battery_cells,
        );
        if bat.remaining_pct < self.nav_cfg.arm_min_battery_pct {
            return Err(text!(
                "battery {:.0}% below COM_ARM_BAT {:.0}%",
                bat.remaining_pct,
                self.nav_cfg.arm_min_battery_pct
            ));
        }
        Ok(())
    }

    // ------------------------------------------------------------------ arming and modes

    fn arm(&mut self) {
        self.armed = true;
        self.fc.reset();
        self.tx
            .statustext(MavSeverity::MAV_SEVERITY_INFO, Text::of("Armed"));
        let mode = self.mode;
        self.enter_mode(mode);
        self.send_heartbeat_now();
    }

    fn disarm(&mut self, why: &str) {
        self.armed = false;
        self.motors_on = false;
        self.navigator.set_task(Task::Idle);
        if self.mode == FlightMode::Mission {
            self.mission.pause();
        }
        self.mode = FlightMode::Hold;
        self.tx
            .statustext(MavSeverity::MAV_SEVERITY_INFO, text!("Disarmed: {}", why));
        self.send_heartbeat_now();
    }

    /// The one mode funnel: switches, reports, and starts the mode's task.
    fn set_mode(&mut self, mode: FlightMode, why: &str) {
        let prev = self.mode;
        if prev == FlightMode::Mission && mode != FlightMode::Mission {
            self.mission.pause();
        }
        self.mode = mode;
        if prev != mode {
            self.cross_failures = 0;
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_INFO,
                text!("Mode {}: {}", mode, why),
            );
        }
        self.enter_mode(mode);
        self.send_heartbeat_now();
    }

    /// Change the mode but keep the navigator's task (a mission's last landing continues).
    fn switch_mode_keep_task(&mut self, mode: FlightMode, why: &str) {
        if self.mode == FlightMode::Mission && mode != FlightMode::Mission {
            self.mission.pause();
        }
        if self.mode != mode {
            self.mode = mode;
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_INFO,
                text!("Mode {}: {}", mode, why),
            );
        }
        self.send_heartbeat_now();
    }

    /// Start the navigator task of `mode` (nothing moves while disarmed).
    fn enter_mode(&mut self, mode: FlightMode) {
        self.mission_hold = None;
        if mode == FlightMode::Offboard {
            let now = self.now_us;
            self.offboard.entered_us = self.link_us(now);
            self.offboard.last_setpoint_us = None;
        }
        if !self.armed {
            self.navigator.set_task(Task::Idle);
            return;
        }
        let fb = self.feedback();
        let pos = fb.position_enu_m;
        let yaw = fb.euler_rad[2];
        let task = match mode {
            FlightMode::Hold => self.hold_here(),
            FlightMode::Mission => {
                let ex = self.mission.executor();
                let from = match ex.state() {
                    crate::mission::ExecState::Complete => 0,
                    _ => ex.current_seq(),
                };
                self.mission.start(self.now_us, from);
                self.hold_here()
            }
            FlightMode::Rtl => self.rtl_task(),
            FlightMode::Land => Task::Land {
                xy: [pos[0], pos[1]],
                yaw_rad: yaw,
            },
            FlightMode::Takeoff => Task::Takeoff {
                xy: [pos[0], pos[1]],
                altitude_m: self
                    .pending_takeoff_alt_m
                    .take()
                    .unwrap_or(self.nav_cfg.takeoff_alt_m),
                yaw_rad: yaw,
            },
            FlightMode::Offboard => match self.offboard.last_task {
                Some(t) if self.offboard.last_setpoint_us.is_some() => t,
                _ => self.hold_here(),
            },
        };
        self.navigator.set_task(task);
    }

    /// Hold where the vehicle is: idle if it floats at the surface with the motors off,
    /// otherwise hover (or hold depth) on the side of the surface it is on.
    fn hold_here(&self) -> Task {
        let fb = self.feedback();
        if !self.armed || (!self.motors_on && self.at_surface()) {
            return Task::Idle;
        }
        Task::Goto {
            target_enu_m: clamp_to_side(fb.position_enu_m, self.bound_for_water()),
            yaw_rad: fb.euler_rad[2],
            speed_m_s: self.speed_override_m_s,
        }
    }

    /// The side of the surface a hold keeps: where the vehicle is, or, mid-crossing, where the
    /// crossing is going (so a hold never turns a half-done flip around).
    fn bound_for_water(&self) -> bool {
        use MediumMode as M;
        match self.fc.medium() {
            M::Water | M::EntryFlip | M::EntryDive => true,
            M::Air | M::EntryDecel | M::ExitFlip | M::ExitAccel => false,
            M::Surface => self.feedback().arm_angle_rad > core::f32::consts::FRAC_PI_2,
        }
    }

    fn rtl_task(&self) -> Task {
        let fb = self.feedback();
        let pos = fb.position_enu_m;
        let yaw = fb.euler_rad[2];
        let under = water_side(self.fc.medium()) || pos[2] < 0.0;
        let dx = pos[0] - self.home_enu_m[0];
        let dy = pos[1] - self.home_enu_m[1];
        let near_home = libm::sqrtf(dx * dx + dy * dy) <= 2.0 * self.nav_cfg.acceptance_radius_m;
        let phase = if !under && near_home {
            RtlPhase::Descend
        } else {
            let alt_m = if under {
                self.nav_cfg.rtl_alt_m
            } else {
                self.nav_cfg.rtl_alt_m.max(pos[2])
            };
            RtlPhase::Climb {
                xy: [pos[0], pos[1]],
                alt_m,
            }
        };
        Task::Rtl {
            phase,
            yaw_rad: yaw,
        }
    }

    fn on_nav_event(&mut self, e: NavEvent) {
        match (self.mode, e) {
            (FlightMode::Takeoff, NavEvent::TakeoffDone) => {
                let task = self.navigator.task();
                self.set_mode(FlightMode::Hold, "takeoff complete");
                if let Task::Takeoff {
                    xy,
                    altitude_m,
                    yaw_rad,
                } = task
                {
                    self.navigator.set_task(Task::Goto {
                        target_enu_m: [xy[0], xy[1], altitude_m],
                        yaw_rad,
                        speed_m_s: None,
                    });
                }
            }
            (FlightMode::Land | FlightMode::Rtl, NavEvent::AtSurface) => {
                self.disarm("landed on the surface");
            }
            _ => {}
        }
    }

    // ------------------------------------------------------------------ missions

    fn run_mission(&mut self, fb: &Feedback) {
        let cmd = self
            .mission
            .update(self.now_us, fb.position_enu_m, &self.origin);
        let yaw_now = fb.euler_rad[2];
        let current_yaw = match self.navigator.task() {
            Task::Goto { yaw_rad, .. } => yaw_rad,
            _ => yaw_now,
        };
        let task = self.navigator.task();
        match cmd {
            NavCommand::Goto {
                position_enu_m,
                speed_m_s,
                yaw_rad,
            } => {
                self.mission_hold = None;
                self.navigator.update_task(Task::Goto {
                    target_enu_m: position_enu_m,
                    yaw_rad: yaw_rad.unwrap_or(current_yaw),
                    speed_m_s: speed_m_s.or(self.speed_override_m_s),
                });
            }
            NavCommand::Takeoff { altitude_m } => {
                self.mission_hold = None;
                if !matches!(task, Task::Takeoff { altitude_m: a, .. } if a == altitude_m) {
                    let p = fb.position_enu_m;
                    self.navigator.set_task(Task::Takeoff {
                        xy: [p[0], p[1]],
                        altitude_m,
                        yaw_rad: yaw_now,
                    });
                }
            }
            NavCommand::Land => {
                self.mission_hold = None;
                if !matches!(task, Task::Land { .. }) {
                    let p = fb.position_enu_m;
                    self.navigator.set_task(Task::Land {
                        xy: [p[0], p[1]],
                        yaw_rad: yaw_now,
                    });
                }
            }
            NavCommand::ReturnToLaunch => {
                self.mission_hold = None;
                if !matches!(task, Task::Rtl { .. }) {
                    let t = self.rtl_task();
                    self.navigator.set_task(t);
                }
            }
            // The last item done: a landing or return in progress finishes (see
            // drain_mission_events), anything else holds.
            NavCommand::Done if matches!(task, Task::Land { .. } | Task::Rtl { .. }) => {}
            NavCommand::Hold | NavCommand::Done => {
                if self.mission_hold.is_none() {
                    let t = self.hold_here();
                    self.mission_hold = Some(match t {
                        Task::Goto { target_enu_m, .. } => target_enu_m,
                        _ => fb.position_enu_m,
                    });
                    self.navigator.set_task(t);
                }
            }
        }
    }

    fn drain_mission_events(&mut self) {
        while let Some(e) = self.mission.take_event() {
            let tx = &mut self.tx;
            self.mission.report(&e, &mut |m| tx.send(&m));
            if e == MissionEvent::Complete && self.mode == FlightMode::Mission {
                self.reached_repeats = 0;
                if self.armed && self.at_surface() {
                    self.disarm("mission complete, on the surface");
                } else {
                    // A final landing or return still settling goes on in its own mode, which
                    // disarms at the surface; anything else holds where it ended.
                    match self.navigator.task() {
                        Task::Land { .. } => self
                            .switch_mode_keep_task(FlightMode::Land, "mission complete, landing"),
                        Task::Rtl { .. } => self
                            .switch_mode_keep_task(FlightMode::Rtl, "mission complete, returning"),
                        _ => self.set_mode(FlightMode::Hold, "mission complete"),
                    }
                }
            }
        }
    }

    // ------------------------------------------------------------------ failsafes

    fn check_failsafes(&mut self) {
        let now = self.now_us;
        let link_now = self.link_us(now);
        // Ground-station link loss.
        let timeout_us = (self.nav_cfg.link_loss_timeout_s as f64 * 1e6) as u64;
        let lost = self.peers.all_lost(link_now, timeout_us);
        if lost && !self.link_lost {
            self.link_lost = true;
            if self.armed {
                let action = self.nav_cfg.link_loss_action;
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    text!("Link lost: failsafe {}", action_name(action)),
                );
                self.apply_failsafe(action, "link lost");
            }
        }
        // Offboard setpoint loss.
        if self.mode == FlightMode::Offboard && self.armed {
            let since = self
                .offboard
                .last_setpoint_us
                .unwrap_or(self.offboard.entered_us);
            let timeout_us = (self.nav_cfg.offboard_timeout_s as f64 * 1e6) as u64;
            if link_now.saturating_sub(since) > timeout_us {
                let action = self.nav_cfg.offboard_loss_action;
                self.tx.statustext(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    text!("Offboard setpoints lost: {}", action_name(action)),
                );
                self.apply_failsafe(action, "offboard setpoints lost");
            }
        }
    }

    fn apply_failsafe(&mut self, action: FailsafeAction, why: &str) {
        let mode = match action {
            FailsafeAction::None => return,
            FailsafeAction::Hold => FlightMode::Hold,
            FailsafeAction::Rtl => FlightMode::Rtl,
            FailsafeAction::SurfaceAndDisarm => FlightMode::Land,
        };
        if self.mode != mode {
            self.set_mode(mode, why);
        }
    }

    // ------------------------------------------------------------------ STATUSTEXT of media

    /// A medium change: the plain-words STATUSTEXT ("entering water: arms flipping"), then the
    /// flight controller's own "Mode A -> B: cause" line (DEBUG), which scripts parse for the
    /// Figure 5 mode.
    fn report_medium_event(&mut self, e: &ModeEvent) {
        let (severity, t) = medium_event_text(e);
        let line = text!("{}", e);
        self.tx.statustext(severity, t);
        if matches!(e, ModeEvent::Changed { .. }) && line != t {
            self.tx.statustext(MavSeverity::MAV_SEVERITY_DEBUG, line);
        }
        self.on_medium_event(e);
    }

    // ------------------------------------------------------------------ receive

    fn handle_frame(&mut self, now_us: u64, peer: u8, frame: &RawFrame<'_>) {
        let from = Sender {
            sysid: frame.sysid,
            compid: frame.compid,
            peer,
        };
        let msg = match frame.parse() {
            Ok(m) => m,
            Err(_) => {
                // A command id (or frame) the dialect lacks: still answered, if for us.
                if let Some(raw) = RawCommand::from_frame(frame) {
                    if self.is_for_us(Some(raw.target_system), Some(raw.target_component)) {
                        self.rx_received = self.rx_received.wrapping_add(1);
                        let result = if raw.is_known() {
                            MavResult::MAV_RESULT_DENIED
                        } else {
                            MavResult::MAV_RESULT_UNSUPPORTED
                        };
                        if raw.is_known() {
                            self.tx.statustext(
                                MavSeverity::MAV_SEVERITY_WARNING,
                                text!("Command {}: invalid frame", raw.command),
                            );
                        }
                        let h = self.tx.header();
                        self.tx
                            .push(crate::link::command::raw_ack(h, raw.command, result, from));
                        return;
                    }
                }
                self.rx_dropped = self.rx_dropped.wrapping_add(1);
                return;
            }
        };
        if !self.is_for_us(msg.target_system_id(), msg.target_component_id()) {
            self.rx_dropped = self.rx_dropped.wrapping_add(1);
            return;
        }
        self.rx_received = self.rx_received.wrapping_add(1);
        if frame.sysid == self.boot.system_id && frame.compid == COMPONENT_ID {
            return; // our own frame looped back
        }
        let header = MavHeader {
            system_id: frame.sysid as u32,
            component_id: frame.compid,
            sequence: frame.seq,
        };
        self.handle_message(now_us, from, &header, &msg);
    }

    fn is_for_us(&self, target_system: Option<u8>, target_component: Option<u8>) -> bool {
        let sys_ok = target_system.is_none_or(|t| t == 0 || t == self.boot.system_id);
        let comp_ok = target_component.is_none_or(|c| c == 0 || c == COMPONENT_ID);
        sys_ok && comp_ok
    }

    fn handle_message(&mut self, now_us: u64, from: Sender, header: &MavHeader, msg: &MavMessage) {
        let link_now = self.link_us(now_us);
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                if hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID {
                    self.peers.heartbeat(from.peer, link_now);
                    if self.link_lost {
                        self.link_lost = false;
                        self.tx.statustext(
                            MavSeverity::MAV_SEVERITY_NOTICE,
                            Text::of("Link regained"),
                        );
                    }
                }
            }
            MavMessage::COMMAND_LONG(c) => {
                let req = CommandRequest::from_long(c, from);
                self.handle_command(&req);
            }
            MavMessage::COMMAND_INT(c) => {
                let req = CommandRequest::from_int(c, from);
                self.handle_command(&req);
            }
            MavMessage::SET_MODE(m) => {
                let req = CommandRequest {
                    command: MavCmd::MAV_CMD_DO_SET_MODE,
                    params: [
                        m.base_mode.bits() as f32,
                        m.custom_mode as f32,
                        f32::NAN,
                        f32::NAN,
                        f32::NAN,
                        f32::NAN,
                        f32::NAN,
                    ],
                    xy_int: None,
                    frame: None,
                    from,
                };
                self.handle_command(&req);
            }
            MavMessage::PARAM_REQUEST_LIST(_) => self.param_list.start(),
            MavMessage::PARAM_REQUEST_READ(r) => {
                let index = if r.param_index >= 0 {
                    Some(r.param_index as usize)
                } else {
                    r.param_id.to_str().ok().and_then(ParamStore::index_of)
                };
                match index.and_then(|i| param_protocol::param_value(&self.params, i)) {
                    Some(m) => self.tx.send(&m),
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
            MavMessage::PARAM_SET(p) => {
                let name = p.param_id.to_str().unwrap_or("");
                match param_protocol::handle_set(
                    &mut self.params,
                    name,
                    p.param_value,
                    p.param_type,
                ) {
                    SetOutcome::Changed(m) => {
                        self.tx.send(&m);
                        // SIM_* describe the simulated world, not the vehicle: not persisted.
                        if !name.starts_with("SIM_") {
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
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => self.on_local_setpoint(link_now, sp),
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(sp) => self.on_global_setpoint(link_now, sp),
            MavMessage::TIMESYNC(t) => {
                if t.tc1 == 0 {
                    self.tx.send(&MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: (self.now_us as i64).saturating_mul(1000),
                        ts1: t.ts1,
                        target_system: from.sysid,
                        target_component: from.compid,
                    }));
                }
            }
            MavMessage::PING(p) => {
                if p.target_system == 0 && p.target_component == 0 {
                    self.tx.send(&MavMessage::PING(PING_DATA {
                        time_usec: p.time_usec,
                        seq: p.seq,
                        target_system: from.sysid,
                        target_component: from.compid,
                    }));
                }
            }
            _ => {
                let tx = &mut self.tx;
                self.mission
                    .handle(link_now, header, msg, &self.origin, &mut |m| tx.send(&m));
            }
        }
    }

    // ------------------------------------------------------------------ transmit

    fn send_heartbeat_now(&mut self) {
        self.next_heartbeat_us = self.now_us;
    }

    fn snapshot(&self) -> Snapshot<'_> {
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
        }
    }

    /// Build message `msg_id` as it is now (streams and REQUEST_MESSAGE).
    fn build_message(&self, msg_id: u32) -> Option<MavMessage> {
        if msg_id == id::AUTOPILOT_VERSION {
            return Some(telemetry::autopilot_version(self.boot.system_id));
        }
        if msg_id == 0 {
            return Some(telemetry::heartbeat(&self.snapshot()));
        }
        telemetry::build(msg_id, &self.snapshot())
    }

    fn emit_streams(&mut self, now_us: u64) {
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
}

fn action_name(a: FailsafeAction) -> &'static str {
    match a {
        FailsafeAction::None => "none",
        FailsafeAction::Hold => "HOLD",
        FailsafeAction::Rtl => "RTL",
        FailsafeAction::SurfaceAndDisarm => "surface and disarm",
    }
}

/// STATUSTEXT of a medium event ("entering water: arms flipping").
pub fn medium_event_text(e: &ModeEvent) -> (MavSeverity, Text) {
    use MediumMode as M;
    match *e {
        ModeEvent::Changed { from, to, .. } => {
            let phrase = match (from, to) {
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
