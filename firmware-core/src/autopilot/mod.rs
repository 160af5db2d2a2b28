//! The aggregate the host drives, as a flight controller's main loop would: one control step per
//! call, MAVLink datagrams in, MAVLink frames out. No clock and no I/O: time is passed in.
//!
//! Per [`Autopilot::step`]: battery model, failsafes (link loss, offboard setpoint loss, loss of
//! control), the mission sequencer in Mission mode, the navigator (mode -> setpoint), the flight
//! controller (setpoint -> actuators), medium-change STATUSTEXTs, telemetry streams. Per
//! [`Autopilot::handle_datagram`]: frames checked and dispatched to the microservices
//! (commands, parameters, missions, offboard, TIMESYNC/PING); replies are queued for
//! [`Autopilot::poll_transmit`].
//!
//! This file holds the state and the step; each job has its own submodule:
//! [`flight_mode`] (modes and their PX4 encoding), [`navigator`] (tasks -> setpoints),
//! [`battery`] (the battery model), `receive` (datagrams in, dispatch), `tx` (frames out),
//! `commands` (the command microservice), `parameters` (the parameter microservice and the
//! store), `offboard` (SET_POSITION_TARGET_*), `arming` (pre-arm checks, arm, disarm),
//! `mode_switch` (mode changes and their tasks), `home` (home and RTL), `mission_run` (the
//! mission sequencer in Mission mode), `failsafe` (the firmware's answers to link loss, failed
//! crossings, loss of control), `faults` (SIM_* fault injection), `status` (telemetry glue),
//! `link_clock` (link time).

// Ground stations still send the legacy commands, frames and messages (SET_MODE, PING,
// GET_HOME_POSITION, *_INT frames); they must be understood.
#![allow(deprecated)]

mod arming;
pub mod battery;
mod commands;
mod failsafe;
mod faults;
pub mod flight_mode;
mod home;
mod link_clock;
mod mission_run;
mod mode_switch;
pub mod navigator;
mod offboard;
mod parameters;
mod receive;
mod status;
#[cfg(test)]
mod tests;
mod tx;

pub use status::medium_event_text;

use crate::feedback::{Actuators, Feedback};
use crate::flight::{FlightController, MediumMode, Setpoint};
use crate::frames::GeoOrigin;
use crate::link::param_protocol::ParamList;
use crate::link::peers::PeerTable;
use crate::link::streams::StreamScheduler;
use crate::mission::MissionService;
use crate::params::nav::NavConfig;
use crate::params::ParamStore;
use battery::Battery;
use flight_mode::FlightMode;
use navigator::{Activity, Crossing, Navigator, Task};
use tx::Tx;

/// MAV_COMP_ID_AUTOPILOT1: the only component id this autopilot uses.
pub const COMPONENT_ID: u8 = 1;
/// Interval of HEARTBEAT [us] (1 Hz, simulated time).
pub const HEARTBEAT_INTERVAL_US: u64 = 1_000_000;
/// force value of MAV_CMD_COMPONENT_ARM_DISARM param2 that skips the checks.
pub const ARM_FORCE_MAGIC: f32 = 21196.0;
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
            tx: Tx::new(boot.system_id),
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

    /// Link-layer counters.
    pub fn link_stats(&self) -> LinkStats {
        LinkStats {
            frames_received: self.rx_received,
            frames_dropped: self.rx_dropped,
            frames_sent: self.tx.counts().0,
            frames_not_sent: self.tx.counts().1,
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

    /// How the flight controller crosses the surface, for the navigator.
    fn crossing(&self) -> Crossing {
        Crossing::from(self.fc.config())
    }

    /// The last feedback (at rest before the first step).
    pub(super) fn feedback(&self) -> Feedback {
        self.fb.unwrap_or(Feedback::at_rest())
    }

    /// Heading now, paper ENU convention [rad].
    pub(super) fn yaw_now(&self) -> f32 {
        self.feedback().euler_rad[2]
    }
}
