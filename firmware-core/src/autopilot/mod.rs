//! The aggregate the host drives, as a flight controller's main loop would: one control step per
//! call, MAVLink datagrams in, MAVLink frames out. No clock and no I/O: time is passed in.
//!
//! [`Autopilot`] composes parts that own their state and logic, each in its own file:
//!
//! - `link_health` (with `link_clock`, the one owner of link time): ground-station liveness,
//!   the injected blackout's timing, the receive counters;
//! - `mode_arming`: the flight mode and the armed state, the pre-arm checks, and the state
//!   machine of every change; `mode_switch` holds the one funnel, `Autopilot::change`, that
//!   applies a change to the other parts (STATUSTEXT, HEARTBEAT at once, the mission paused on
//!   leaving Mission, the mode's task) and the task each mode starts with;
//! - `failsafe`: link loss, offboard setpoint loss, loss of control, failed crossings; each asks
//!   the funnel for a change and never sets a mode itself;
//! - `mission_run`: the sequencer glue around the [`MissionService`], and what a mission message
//!   asks of the vehicle (a guided go-to, a mission cleared in flight);
//! - `geofence`: the fence check of every step (a breach asks the funnel for FENCE_ACTION),
//!   the fence telemetry, DO_FENCE_ENABLE, and the RTL destination (nearest rally point or
//!   home);
//! - `guidance`: the [`navigator`] and what it is told (home, speed override, takeoff
//!   altitude), the tasks a situation calls for, the target limits;
//! - `offboard`: SET_POSITION_TARGET_* into tasks, and the stream's timing;
//! - `telemetry`: the HEARTBEAT and stream schedule, the state the telemetry builders read,
//!   the STATUSTEXT of medium changes;
//! - `parameters`: the store, what is derived from it, the PARAM microservice;
//! - `link_signing`: MAVLink 2 signing (the check before dispatch, SETUP_SIGNING, the host's
//!   API to persist the key and timestamps);
//! - [`battery`], [`flight_mode`] (modes and their PX4 encoding), the flight controller
//!   ([`crate::flight`]).
//!
//! Every outgoing frame goes through one [`Outbox`], which the parts receive as an argument.
//! Glue that reads several parts: `receive` (datagrams in, frame checks, dispatch), `commands`
//! (the command microservice), `faults` (SIM_* fault injection). MAVLink FTP is
//! [`crate::link::ftp`]'s server, over the parameter store.
//!
//! [`Autopilot::step`] is the recipe: sense (time, feedback, battery model), link health,
//! failsafes, the geofence, the mission sequencer in Mission mode, the navigator (task -> setpoint), the
//! flight controller (setpoint -> actuators) and its medium events, the mission's events and
//! transfers, telemetry. [`Autopilot::handle_datagram`] dispatches; replies wait in the outbox
//! for [`Autopilot::poll_transmit`].

// Ground stations still send the legacy commands, frames and messages (SET_MODE, PING,
// GET_HOME_POSITION, *_INT frames); they must be understood.
#![allow(deprecated)]

pub mod battery;
mod commands;
mod failsafe;
mod faults;
pub mod flight_mode;
mod geofence;
mod guidance;
#[cfg(any(test, feature = "std"))]
pub mod invariants;
mod link_clock;
mod link_health;
mod link_signing;
mod mission_run;
mod mode_arming;
mod mode_switch;
pub mod navigator;
mod offboard;
mod parameters;
mod receive;
mod telemetry;
#[cfg(test)]
mod tests;

pub use telemetry::medium_event_text;

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use crate::feedback::{Actuators, Feedback};
use crate::flight::{FlightController, MediumMode, Setpoint};
use crate::frames::GeoOrigin;
use crate::link::ftp::FtpServer;
use crate::link::log_protocol::{LogInfo, LogService, LogWant};
use crate::link::outbox::Outbox;
use crate::link::signing::SigningCounts;
use crate::link::telemetry::BatteryState;
use crate::mission::MissionService;
use crate::params::nav::NavConfig;
use crate::params::Param;
use crate::sensors::Sensors;
use battery::Battery;
use failsafe::{BatteryContext, BatteryResponse, Failsafes};
use flight_mode::FlightMode;
use geofence::FenceMonitor;
use guidance::{Guidance, Situation};
use link_health::LinkHealth;
use link_signing::LinkSigning;
use mission_run::{MissionRun, NavUpdate};
use mode_arming::{Change, ModeArming, PreArmNotice};
use navigator::{Crossing, Task};
use offboard::Offboard;
use parameters::Settings;
use telemetry::Telemetry;

/// MAV_COMP_ID_AUTOPILOT1: the only component id this autopilot uses.
pub const COMPONENT_ID: u8 = 1;
/// Interval of HEARTBEAT [us] (1 Hz, simulated time).
pub const HEARTBEAT_INTERVAL_US: u64 = 1_000_000;
/// force value of MAV_CMD_COMPONENT_ARM_DISARM param2 that skips the checks.
pub const ARM_FORCE_MAGIC: f32 = 21196.0;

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
        }
    }
}

/// Counters of the link layer, for the host's log and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Frames parsed and accepted.
    pub frames_received: u32,
    /// Datagram bytes or frames dropped: garbage, truncated, bad CRC, unknown id, wrong target,
    /// refused by the signing check (a run of unreadable bytes between good frames counts once).
    pub frames_dropped: u32,
    /// Frames queued for sending.
    pub frames_sent: u32,
    /// Frames not sent because the transmit queue was full or the host's buffer too small.
    pub frames_not_sent: u32,
    /// Of the dropped frames, those the signing check refused, per reason (and the allow-listed
    /// frames it let through).
    pub signing: SigningCounts,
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

/// What the last step saw and commanded.
#[derive(Clone, Copy, Debug)]
struct VehicleState {
    /// Simulated time of the last step or datagram [us].
    now_us: u64,
    /// The last feedback (None before the first step).
    fb: Option<Feedback>,
    /// The battery model.
    battery: Battery,
    /// The last actuator commands.
    actuators: Actuators,
    /// The last sensor readings the host handed in ([`Autopilot::sense`]).
    sensors: Sensors,
}

impl VehicleState {
    /// Time and feedback of a step; the battery drained by the last step's commands.
    fn sense(&mut self, now_us: u64, fb: &Feedback, cfg: &NavConfig) {
        self.now_us = now_us;
        self.fb = Some(*fb);
        self.battery.update(
            now_us,
            &self.actuators.rotor_omega_cmd_rad_s,
            cfg.battery_capacity_mah,
            cfg.battery_floor_pct,
        );
    }

    /// The last feedback (at rest before the first step).
    fn feedback(&self) -> Feedback {
        self.fb.unwrap_or(Feedback::at_rest())
    }
}

/// The autopilot.
pub struct Autopilot {
    /// Identity and home at boot.
    boot: BootConfig,
    /// The local frame's origin: the boot home on the surface (never moves).
    origin: GeoOrigin,
    /// Parameters and what is derived from them.
    settings: Settings,
    /// Link clock, liveness, blackout, receive counters.
    link: LinkHealth,
    /// The one way out.
    tx: Outbox,
    /// MAVLink 2 signing: key, timestamps, drop counts.
    signing: LinkSigning,
    /// Flight mode and armed state.
    modes: ModeArming,
    /// Failed crossings, the tilt timer.
    failsafes: Failsafes,
    /// The geofence's breach state.
    fence: FenceMonitor,
    /// The offboard setpoint stream.
    offboard: Offboard,
    /// The mission service and its run.
    mission: MissionRun,
    /// The navigator and its inputs.
    guidance: Guidance,
    /// The flight controller (setpoint -> actuators).
    fc: FlightController,
    /// HEARTBEAT and stream schedule.
    telemetry: Telemetry,
    /// MAVLink FTP: the read-only `@PARAM/param.pck`.
    ftp: FtpServer,
    /// Log download: the protocol; the host reads the logs.
    logs: LogService,
    /// Time, feedback, battery, actuators.
    vehicle: VehicleState,
    /// The pre-arm reason said while disarmed and not armable.
    prearm_notice: PreArmNotice,
}

impl Autopilot {
    /// A disarmed autopilot in Hold with every parameter at its default (the host's API; a
    /// flight controller calls [`Self::init`] on a static slot instead).
    pub fn new(boot: BootConfig) -> Self {
        let mut slot = MaybeUninit::uninit();
        Self::init(&mut slot, boot);
        // SAFETY: `init` wrote every field.
        #[allow(unsafe_code)]
        unsafe {
            slot.assume_init()
        }
    }

    /// [`Self::new`], built in `slot`: the autopilot is ~57 KB, and returned by value it would
    /// need two or three times that on the stack (an STM32F405 has 128 KB of SRAM). The large
    /// members (the mission stores and the upload's staging buffer, the transmit queue) are
    /// built in place by their own `init`; the small rest by value.
    #[allow(unsafe_code)]
    pub fn init(slot: &mut MaybeUninit<Self>, boot: BootConfig) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made (the destructuring in
        // `_every_field_is_initialised` stops the build when a field is added); `settings` is
        // written before `fc` reads it.
        let ap = unsafe {
            addr_of_mut!((*p).boot).write(boot);
            addr_of_mut!((*p).origin).write(GeoOrigin {
                lat_deg: boot.home_lat_deg,
                lon_deg: boot.home_lon_deg,
                alt_amsl_m: boot.home_alt_amsl_m,
            });
            addr_of_mut!((*p).settings).write(Settings::new());
            addr_of_mut!((*p).fc).write(FlightController::new((*p).settings.store()));
            addr_of_mut!((*p).link).write(LinkHealth::new());
            Outbox::init(uninit_field!(p, tx), boot.system_id, COMPONENT_ID);
            addr_of_mut!((*p).signing).write(LinkSigning::new());
            addr_of_mut!((*p).modes).write(ModeArming::new());
            addr_of_mut!((*p).failsafes).write(Failsafes::new());
            addr_of_mut!((*p).fence).write(FenceMonitor::new());
            addr_of_mut!((*p).offboard).write(Offboard::new());
            MissionRun::init(uninit_field!(p, mission));
            addr_of_mut!((*p).guidance).write(Guidance::new());
            addr_of_mut!((*p).telemetry).write(Telemetry::new());
            addr_of_mut!((*p).ftp).write(FtpServer::new());
            addr_of_mut!((*p).logs).write(LogService::new());
            addr_of_mut!((*p).vehicle).write(VehicleState {
                now_us: 0,
                fb: None,
                battery: Battery::new(),
                actuators: Actuators::idle(0.0),
                sensors: Sensors::at_rest(),
            });
            addr_of_mut!((*p).prearm_notice).write(PreArmNotice::new());
            &mut *p
        };
        ap.params_changed();
        ap
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            boot: _,
            origin: _,
            settings: _,
            link: _,
            tx: _,
            signing: _,
            modes: _,
            failsafes: _,
            fence: _,
            offboard: _,
            mission: _,
            guidance: _,
            fc: _,
            telemetry: _,
            ftp: _,
            logs: _,
            vehicle: _,
            prearm_notice: _,
        } = self;
    }

    /// Bytes of each part, for the RAM budget (docs/pil.md; the PIL image prints them).
    pub fn part_sizes() -> [(&'static str, usize); 19] {
        use core::mem::size_of;
        [
            ("Autopilot", size_of::<Self>()),
            ("settings", size_of::<Settings>()),
            ("link", size_of::<LinkHealth>()),
            ("tx", size_of::<Outbox>()),
            ("signing", size_of::<LinkSigning>()),
            ("modes", size_of::<ModeArming>()),
            ("failsafes", size_of::<Failsafes>()),
            ("fence", size_of::<FenceMonitor>()),
            ("offboard", size_of::<Offboard>()),
            ("mission", size_of::<MissionRun>()),
            ("mission.stores", size_of::<crate::mission::Plans>()),
            (
                "mission.staging",
                size_of::<crate::mission::MissionBuffer<crate::mission::MissionItem>>(),
            ),
            ("guidance", size_of::<Guidance>()),
            ("fc", size_of::<FlightController>()),
            ("telemetry", size_of::<Telemetry>()),
            ("ftp", size_of::<FtpServer>()),
            ("logs", size_of::<LogService>()),
            ("vehicle", size_of::<VehicleState>()),
            ("prearm_notice", size_of::<PreArmNotice>()),
        ]
    }

    /// Boot configuration.
    pub fn boot_config(&self) -> &BootConfig {
        &self.boot
    }

    /// The sensor readings of the next steps (specific force, GNSS fix): the host hands them in
    /// with each feedback; until it does, at rest with a fix.
    pub fn sense(&mut self, sensors: &Sensors) {
        self.vehicle.sensors = *sensors;
    }

    /// What the log-download protocol wants the host to read now (the list of logs, or bytes of
    /// one), if anything; the host answers with [`Autopilot::log_list`] or
    /// [`Autopilot::log_data`] at the same step boundary.
    pub fn log_want(&self) -> Option<LogWant> {
        self.logs.want()
    }

    /// The host's logs, oldest first, for a LOG_REQUEST_LIST.
    pub fn log_list(&mut self, logs: &[LogInfo]) {
        self.logs.on_list(logs, &mut self.tx);
    }

    /// Bytes of log `id` from `ofs` (None: no such log), for a LOG_REQUEST_DATA.
    pub fn log_data(&mut self, id: u16, ofs: u32, bytes: Option<&[u8]>) {
        self.logs.on_data(id, ofs, bytes, &mut self.tx);
    }

    /// One control step at time `now_us` (simulated microseconds since boot).
    pub fn step(&mut self, now_us: u64, fb: &Feedback) -> Actuators {
        self.vehicle.sense(now_us, fb, self.settings.nav());
        let link_now = self.link.advance(now_us);
        if self.link.poll_blackout(link_now, &mut self.tx) {
            let _ = self.settings.set(Param::SIM_LINK_OUT, 0.0);
        }
        self.run_failsafes(link_now);
        self.run_battery_failsafe();
        self.run_fence();
        if self.modes.flying(FlightMode::Mission) {
            self.run_mission();
        }
        if !self.modes.armed() {
            self.guidance.set_task(Task::Idle);
            let battery = self.battery_state();
            self.prearm_notice.poll(
                now_us,
                link_now,
                self.vehicle.fb.as_ref(),
                self.settings.nav(),
                &battery,
                &mut self.tx,
            );
        } else {
            self.prearm_notice.on_armed();
        }
        self.fly(now_us, fb);
        self.end_mission_events();
        self.mission.poll(link_now, &mut self.tx);
        self.logs.poll(&mut self.tx);
        self.emit_telemetry(now_us);
        self.vehicle.actuators
    }

    /// Link loss, offboard setpoint loss, loss of control, each through the funnel.
    fn run_failsafes(&mut self, link_now: u64) {
        let cfg = self.settings.nav();
        if self.link.poll_loss(link_now, cfg.link_loss_timeout_s) {
            let c =
                Failsafes::on_link_lost(self.modes.mode(), self.modes.armed(), cfg, &mut self.tx);
            if let Some(c) = c {
                self.change(c);
            }
        }
        let c = Failsafes::check_offboard(
            self.modes.mode(),
            self.modes.armed(),
            link_now,
            self.offboard.fed_since_us(),
            self.settings.nav(),
            &mut self.tx,
        );
        if let Some(c) = c {
            self.change(c);
        }
        let c = self.failsafes.check_gps(
            self.vehicle.sensors.gps_fix,
            self.fc.medium() == MediumMode::Water,
            self.modes.mode(),
            self.modes.armed(),
            &mut self.tx,
        );
        if let Some(c) = c {
            self.change(c);
        }
        let c = self.failsafes.check_loss_of_control(
            self.vehicle.now_us,
            self.vehicle.fb.as_ref(),
            self.guidance.motors_on(),
            self.modes.armed(),
            self.settings.nav(),
            &mut self.tx,
        );
        if let Some(c) = c {
            self.change(c);
        }
    }

    /// The battery levels (said once each) and COM_LOW_BAT_ACT through the funnel; under water
    /// a LAND that rises to just below the surface (no crossing), then a disarm afloat.
    fn run_battery_failsafe(&mut self) {
        let fb = self.vehicle.feedback();
        let state = BatteryContext {
            armed: self.modes.armed(),
            mode: self.modes.mode(),
            under_water: navigator::water_side(self.fc.medium()),
            depth_m: -fb.altitude_m(),
        };
        let charge = self.battery_state().remaining_pct / 100.0;
        match self
            .failsafes
            .check_battery(charge, state, self.settings.nav(), &mut self.tx)
        {
            Some(BatteryResponse::Change(c)) => self.change(c),
            Some(BatteryResponse::Surface) => {
                let p = fb.position_enu_m;
                self.guidance.set_task(Task::Goto {
                    target_enu_m: navigator::clamp_to_side([p[0], p[1], 0.0], true),
                    yaw_rad: fb.euler_rad[2],
                    speed_m_s: None,
                });
                self.change(Change::ModeKeepTask(
                    FlightMode::Land,
                    "battery low under water, surfacing",
                ));
            }
            None => {}
        }
    }

    /// The mission sequencer's step (armed in Mission mode), into the navigator.
    fn run_mission(&mut self) {
        let sit = self.situation();
        let update = self.mission.update(
            self.vehicle.now_us,
            &sit,
            self.guidance.task(),
            self.settings.nav(),
        );
        match update {
            Some(NavUpdate::Set(t)) => self.guidance.set_task(t),
            Some(NavUpdate::Update(t)) => self.guidance.update_task(t),
            None => {}
        }
    }

    /// The navigator (task -> setpoint; its events may end the mode), then the flight
    /// controller (setpoint -> actuators) and its medium events (STATUSTEXT, failed crossings).
    fn fly(&mut self, now_us: u64, fb: &Feedback) {
        let crossing = Crossing::from(self.fc.config());
        let (setpoint, event) = self.guidance.step(
            now_us,
            fb,
            self.fc.medium(),
            self.settings.nav(),
            &crossing,
            self.modes.armed(),
        );
        if let Some(e) = event {
            self.on_nav_event(e);
        }
        let attitude = self
            .offboard
            .attitude()
            .filter(|_| self.modes.flying(FlightMode::Offboard));
        self.fc.set_attitude_target(attitude);
        self.vehicle.actuators = self
            .fc
            .step(now_us, fb, &setpoint, self.guidance.motors_on());
        while let Some(e) = self.fc.take_event() {
            telemetry::say_medium_event(&e, &mut self.tx);
            let c = self.failsafes.on_medium_event(
                &e,
                self.modes.armed(),
                self.settings.nav(),
                &mut self.tx,
            );
            if let Some(c) = c {
                self.change(c);
            }
        }
    }

    /// The mission's events: reported, and a completed mission ends the mode.
    fn end_mission_events(&mut self) {
        while let Some(e) = self.mission.take_event() {
            let sit = self.situation();
            let c = self.mission.on_event(
                &e,
                self.modes.mode(),
                &sit,
                self.guidance.task(),
                &mut self.tx,
            );
            if let Some(c) = c {
                self.change(c);
            }
        }
    }

    /// Next outgoing MAVLink frame, written into `out` (at least 280 bytes); returns its length.
    /// The host sends every frame to every known peer. A requested parameter list is paced out
    /// behind the queue. While signing is on the frame is signed for link 0; a host with more
    /// links signs it again for each ([`Self::sign_for_link`]).
    pub fn poll_transmit(&mut self, out: &mut [u8]) -> Option<usize> {
        self.poll_signed(out)
    }

    /// The host's link clock reads `link_us` [us]: the clock ground stations live in (the wall
    /// clock in the SITL, at any speedup), which times the link protocols (link loss, offboard
    /// setpoint loss, transfer timeouts, the injected blackout, a HEARTBEAT at least once a
    /// second). Call it before the datagrams and the step of each step boundary. A host that
    /// never calls it has link time = the time passed to `step` and `handle_datagram` (a
    /// flight controller whose control loop runs on the wall clock). Never backwards.
    pub fn set_link_time(&mut self, link_us: u64) {
        self.link.set_link_time(link_us);
    }

    /// Link-layer counters.
    pub fn link_stats(&self) -> LinkStats {
        let (frames_received, frames_dropped) = self.link.rx_counts();
        let (frames_sent, frames_not_sent) = self.tx.counts();
        LinkStats {
            frames_received,
            frames_dropped,
            frames_sent,
            frames_not_sent,
            signing: self.signing_counts(),
        }
    }

    /// Flight mode, armed state, medium and setpoint, for the host's logs.
    pub fn status(&self) -> AutopilotStatus {
        AutopilotStatus {
            mode: self.modes.mode(),
            armed: self.modes.armed(),
            motors_on: self.guidance.motors_on(),
            medium: self.fc.medium(),
            setpoint: self.guidance.last_setpoint(),
            link_lost: self.link.is_lost(),
        }
    }

    /// The flight controller (U1..U4, mode, status for logs and plots).
    pub fn flight_controller(&self) -> &FlightController {
        &self.fc
    }

    /// The mission service (store, executor state).
    pub fn mission(&self) -> &MissionService {
        self.mission.service()
    }

    /// Flight mode.
    pub fn flight_mode(&self) -> FlightMode {
        self.modes.mode()
    }

    /// Armed.
    pub fn is_armed(&self) -> bool {
        self.modes.armed()
    }

    /// Home, local ENU [m].
    pub fn home_enu_m(&self) -> [f32; 3] {
        self.guidance.home_enu_m()
    }

    /// Where the vehicle is and how it flies, for the task builders.
    fn situation(&self) -> Situation {
        self.guidance
            .situation(self.vehicle.fb, self.fc.medium(), self.modes.armed())
    }

    /// The battery model's state for the configured pack.
    fn battery_state(&self) -> BatteryState {
        let cfg = self.settings.nav();
        self.vehicle
            .battery
            .state(cfg.battery_capacity_mah, cfg.battery_cells)
    }
}
