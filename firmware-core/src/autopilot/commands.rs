//! The command microservice: every COMMAND_LONG / COMMAND_INT (and the legacy SET_MODE) gets
//! one COMMAND_ACK. Unknown commands: MAV_RESULT_UNSUPPORTED. ACCEPTED means carried out (or,
//! disarmed, set up to be carried out on arming); anything else is MAV_RESULT_DENIED (or
//! FAILED) plus a STATUSTEXT saying why, and changes nothing. NaN parameters mean "not set"
//! where MAVLink says so; +-Inf is refused in every parameter a command reads ([`SUPPORTED`]);
//! huge, zero and denormal values meet each command's range. Targets come decoded into local
//! ENU by [`CommandRequest`]; nothing here converts a frame.

// Ground stations still send the legacy commands, frames and messages (SET_MODE, PING,
// GET_HOME_POSITION, *_INT frames); they must be understood.
#![allow(deprecated)]

use super::faults::{self, Injected};
use super::flight_mode::{self, FlightMode};
use super::guidance::check_target;
use super::mode_arming::{prearm_check, Change};
use super::navigator::Task;
use super::telemetry::AVAILABLE_MODES_ID;
use super::{Autopilot, ARM_FORCE_MAGIC};
use crate::frames::yaw_ned_to_enu;
use crate::link::command::{AltitudeRef, CommandRequest};
use crate::link::streams::{self, IntervalError, MIN_INTERVAL_US};
use crate::link::text::Text;
use crate::mission::validate::{MIN_SPEED_M_S, MIN_TAKEOFF_ALT_M};
use crate::mission::ExecState;
use crate::number::{heading_ok, whole_in, within, Num};
use crate::params::Param;
use crate::text;
use mavlink::dialects::common::*;

/// Every command this vehicle carries out, with the parameters (numbers 1-7) each reads.
/// A read parameter holding +-Inf is refused before its handler runs; parameters not listed are
/// ignored whatever they hold. `docs/mavlink.md` lists the same; the table-driven test goes
/// through every entry.
pub(super) const SUPPORTED: &[(MavCmd, &[usize])] = {
    use MavCmd as C;
    &[
        (C::MAV_CMD_COMPONENT_ARM_DISARM, &[1, 2]),
        (C::MAV_CMD_DO_SET_MODE, &[1, 2, 3]),
        (C::MAV_CMD_DO_SET_STANDARD_MODE, &[1]),
        (C::MAV_CMD_DO_LAND_START, &[]),
        (C::MAV_CMD_NAV_TAKEOFF, &[7]),
        (C::MAV_CMD_NAV_LAND, &[5, 6]),
        (C::MAV_CMD_NAV_RETURN_TO_LAUNCH, &[]),
        (C::MAV_CMD_MISSION_START, &[1]),
        (C::MAV_CMD_DO_SET_MISSION_CURRENT, &[1, 2]),
        (C::MAV_CMD_DO_PAUSE_CONTINUE, &[1]),
        (C::MAV_CMD_SET_MESSAGE_INTERVAL, &[1, 2]),
        (C::MAV_CMD_GET_MESSAGE_INTERVAL, &[1]),
        (C::MAV_CMD_REQUEST_MESSAGE, &[1]),
        (C::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, &[]),
        (C::MAV_CMD_GET_HOME_POSITION, &[]),
        (C::MAV_CMD_DO_SET_HOME, &[1, 5, 6]),
        (C::MAV_CMD_DO_REPOSITION, &[1, 4, 5, 6, 7]),
        (C::MAV_CMD_DO_CHANGE_SPEED, &[1, 2]),
        (C::MAV_CMD_DO_FENCE_ENABLE, &[1]),
        (C::MAV_CMD_INJECT_FAILURE, &[1, 2, 3]),
        (C::MAV_CMD_PREFLIGHT_CALIBRATION, &[1, 2, 3, 4, 5, 6, 7]),
    ]
};

/// The parameters `command` reads, None when it is not supported.
pub(super) fn reads(command: MavCmd) -> Option<&'static [usize]> {
    SUPPORTED
        .iter()
        .find(|(c, _)| *c == command)
        .map(|(_, slots)| *slots)
}

/// The command's name without `MAV_CMD_`, for STATUSTEXT.
fn short_name(command: MavCmd) -> Text {
    let full = text!("{:?}", command);
    Text::of(full.as_str().trim_start_matches("MAV_CMD_"))
}

/// What a command did.
pub(super) struct Outcome {
    result: MavResult,
    /// Why not (WARNING), or, when ACCEPTED, what was clamped (INFO).
    why: Option<Text>,
    follow_up: Option<MavMessage>,
    /// A calibration completed: its sensor name for PX4's `[cal]` texts after the ACK.
    calibrated: Option<&'static str>,
}

impl Outcome {
    fn accepted() -> Self {
        Self {
            result: MavResult::MAV_RESULT_ACCEPTED,
            why: None,
            follow_up: None,
            calibrated: None,
        }
    }

    fn accepted_noting(note: Text) -> Self {
        Self {
            why: Some(note),
            ..Self::accepted()
        }
    }

    fn with(msg: Option<MavMessage>) -> Self {
        Self {
            follow_up: msg,
            ..Self::accepted()
        }
    }

    fn denied(why: Text) -> Self {
        Self {
            result: MavResult::MAV_RESULT_DENIED,
            why: Some(why),
            follow_up: None,
            calibrated: None,
        }
    }

    fn unsupported() -> Self {
        Self {
            result: MavResult::MAV_RESULT_UNSUPPORTED,
            why: None,
            follow_up: None,
            calibrated: None,
        }
    }

    /// A supported command asking for something this vehicle does not have (a command id it
    /// does not know is answered without a text: a flood of those must not become one).
    fn unsupported_because(why: Text) -> Self {
        Self {
            why: Some(why),
            ..Self::unsupported()
        }
    }
}

/// A whole number in [lo, hi] of a parameter, or None.
fn whole(v: Option<f32>, lo: f32, hi: f32) -> Option<u32> {
    whole_in(v?, lo, hi)
}

/// NaN ("not set") or exactly 0 or 1 (a MAVLink boolean parameter; -0 is 0).
fn unset_or_bool(v: Option<f32>) -> bool {
    matches!(v, None | Some(0.0) | Some(1.0))
}

impl Autopilot {
    /// Run a command and answer it.
    pub(super) fn handle_command(&mut self, req: &CommandRequest) {
        let out = self.run_command(req);
        self.tx.send(&req.ack(out.result));
        if let Some(why) = out.why {
            let severity = if out.result == MavResult::MAV_RESULT_ACCEPTED {
                MavSeverity::MAV_SEVERITY_INFO
            } else {
                MavSeverity::MAV_SEVERITY_WARNING
            };
            self.tx.statustext(severity, why);
        }
        if let Some(m) = out.follow_up {
            self.tx.send(&m);
        }
        if let Some(sensor) = out.calibrated {
            // PX4's calibration texts (QGroundControl and MAVSDK's calibration plugin parse
            // them; "2" is the protocol's version stamp).
            let info = MavSeverity::MAV_SEVERITY_INFO;
            self.tx
                .statustext(info, text!("[cal] calibration started: 2 {}", sensor));
            self.tx.statustext(info, text!("[cal] progress <100>"));
            self.tx
                .statustext(info, text!("[cal] calibration done: {}", sensor));
        }
    }

    fn run_command(&mut self, req: &CommandRequest) -> Outcome {
        use MavCmd as C;
        if let Some((n, v)) = reads(req.command).and_then(|slots| req.first_infinite(slots)) {
            return Outcome::denied(text!(
                "{}: param{} {} not a number",
                short_name(req.command).as_str(),
                n,
                Num(v)
            ));
        }
        match req.command {
            C::MAV_CMD_COMPONENT_ARM_DISARM => self.cmd_arm_disarm(req),
            C::MAV_CMD_DO_SET_MODE => self.cmd_set_mode(req),
            C::MAV_CMD_DO_SET_STANDARD_MODE => self.cmd_set_standard_mode(req),
            C::MAV_CMD_DO_LAND_START => self.cmd_land_start(),
            C::MAV_CMD_NAV_TAKEOFF => self.cmd_takeoff(req),
            C::MAV_CMD_NAV_LAND => self.cmd_land(req),
            C::MAV_CMD_NAV_RETURN_TO_LAUNCH => {
                self.change(Change::Mode(FlightMode::Rtl, "commanded"));
                Outcome::accepted()
            }
            C::MAV_CMD_MISSION_START => self.cmd_mission_start(req),
            C::MAV_CMD_DO_SET_MISSION_CURRENT => self.cmd_set_mission_current(req),
            C::MAV_CMD_DO_PAUSE_CONTINUE => self.cmd_pause_continue(req),
            C::MAV_CMD_SET_MESSAGE_INTERVAL => self.cmd_set_message_interval(req),
            C::MAV_CMD_GET_MESSAGE_INTERVAL => self.cmd_get_message_interval(req),
            C::MAV_CMD_REQUEST_MESSAGE => self.cmd_request_message(req),
            C::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                Outcome::with(self.build_message(streams::id::AUTOPILOT_VERSION))
            }
            C::MAV_CMD_GET_HOME_POSITION => {
                Outcome::with(self.build_message(streams::id::HOME_POSITION))
            }
            C::MAV_CMD_DO_SET_HOME => self.cmd_set_home(req),
            C::MAV_CMD_DO_REPOSITION => self.cmd_reposition(req),
            C::MAV_CMD_DO_CHANGE_SPEED => self.cmd_change_speed(req),
            C::MAV_CMD_DO_FENCE_ENABLE => match self.fence_enable(req.param(1)) {
                Ok(()) => Outcome::accepted(),
                Err(why) => Outcome::denied(why),
            },
            C::MAV_CMD_INJECT_FAILURE => {
                // Unit, type and instance are enumerations: whole numbers (a denormal
                // instance is not motor 0, "all").
                let not_whole = (1..=3).find_map(|n| {
                    let v = req.param(n)?;
                    whole_in(v, 0.0, u32::MAX as f32)
                        .is_none()
                        .then_some((n, v))
                });
                if let Some((n, v)) = not_whole {
                    return Outcome::denied(text!(
                        "INJECT_FAILURE: param{} {} not a whole number",
                        n,
                        Num(v)
                    ));
                }
                match faults::inject_failure(&mut self.settings, req, &mut self.tx) {
                    Injected::Done => {
                        self.link.sync_blackout(self.settings.store(), &mut self.tx);
                        Outcome::accepted()
                    }
                    Injected::Unsupported(why) => Outcome::unsupported_because(why),
                    Injected::Denied(why) => Outcome::denied(why),
                }
            }
            C::MAV_CMD_PREFLIGHT_CALIBRATION => self.cmd_calibration(req),
            _ => Outcome::unsupported(),
        }
    }

    /// MAV_CMD_PREFLIGHT_CALIBRATION, one calibration at a time, disarmed. Gyro (p1 1) and
    /// level horizon (p5 2) complete at once, as in PX4 SITL: the simulated sensors have no
    /// bias to measure (ACCEPTED, then PX4's `[cal]` texts). The others need the vehicle turned
    /// by hand, or hardware it does not have: UNSUPPORTED, saying which. NaN in a slot is 0
    /// (not this calibration).
    fn cmd_calibration(&mut self, req: &CommandRequest) -> Outcome {
        let mut chosen: Option<(usize, u32)> = None;
        for n in 1..=7 {
            let v = req.param(n).unwrap_or(0.0);
            let Some(k) = whole_in(v, 0.0, 255.0) else {
                return Outcome::denied(text!(
                    "PREFLIGHT_CALIBRATION: param{} {} not a whole number",
                    n,
                    Num(v)
                ));
            };
            if k == 0 {
                continue;
            }
            if chosen.is_some() {
                return Outcome::denied(Text::of(
                    "PREFLIGHT_CALIBRATION: one calibration at a time",
                ));
            }
            chosen = Some((n, k));
        }
        let Some((n, k)) = chosen else {
            return Outcome::denied(Text::of("PREFLIGHT_CALIBRATION: no calibration chosen"));
        };
        if self.modes.armed() {
            return Outcome::denied(Text::of("Calibration denied: armed"));
        }
        let sensor = match (n, k) {
            (1, 1) => "gyro",
            (5, 2) => "level",
            (2, _) | (5, 1) | (5, 4) => {
                return Outcome::unsupported_because(text!(
                    "Calibration: {} needs the vehicle turned by hand",
                    if n == 2 {
                        "magnetometer"
                    } else {
                        "accelerometer"
                    }
                ))
            }
            (3, _) => {
                return Outcome::unsupported_because(Text::of(
                    "Calibration: the pressure sensor reads depth from the surface; none needed",
                ))
            }
            (4, _) => return Outcome::unsupported_because(Text::of("Calibration: no RC receiver")),
            _ => {
                return Outcome::unsupported_because(text!(
                    "Calibration: param{} {} not on this vehicle",
                    n,
                    k
                ))
            }
        };
        Outcome {
            calibrated: Some(sensor),
            ..Outcome::accepted()
        }
    }

    fn cmd_arm_disarm(&mut self, req: &CommandRequest) -> Outcome {
        let force = req.param(2) == Some(ARM_FORCE_MAGIC);
        match req.param(1) {
            Some(1.0) => {
                if self.modes.armed() {
                    return Outcome::accepted();
                }
                if !force && !self.vehicle.sensors.gps_fix {
                    return Outcome::denied(Text::of("Arming denied: no GPS fix"));
                }
                if !force {
                    let battery = self.battery_state();
                    if let Err(why) =
                        prearm_check(self.vehicle.fb.as_ref(), self.settings.nav(), &battery)
                    {
                        return Outcome::denied(text!("Arming denied: {}", why.as_str()));
                    }
                }
                self.change(Change::Arm);
                Outcome::accepted()
            }
            Some(0.0) => {
                if !self.modes.armed() {
                    return Outcome::accepted();
                }
                if self.guidance.motors_on() && !self.situation().at_surface() && !force {
                    return Outcome::denied(Text::of("Disarm denied: in flight (land, or force)"));
                }
                self.change(Change::Disarm(if force { "forced" } else { "commanded" }));
                Outcome::accepted()
            }
            _ => Outcome::denied(Text::of("ARM_DISARM: param1 must be 0 or 1")),
        }
    }

    fn cmd_set_mode(&mut self, req: &CommandRequest) -> Outcome {
        // Param 1: base mode flags (CUSTOM_MODE_ENABLED as MAVSDK sends it); read only as
        // "a flag byte or not set".
        if req
            .param(1)
            .is_some_and(|v| whole_in(v, 0.0, 255.0).is_none())
        {
            return Outcome::denied(text!(
                "Mode denied: base mode {} not flags",
                Num(req.params[0])
            ));
        }
        let p2 = req.params[1];
        let p3 = req.params[2];
        let Some(mode) = FlightMode::from_command(p2, p3) else {
            let name = flight_mode::requested_name(p2, p3);
            return Outcome::denied(text!("Mode {} not supported", name.as_str()));
        };
        self.select_mode(mode)
    }

    /// MAV_CMD_DO_SET_STANDARD_MODE: a standard mode we fly, else FAILED (as the standard asks).
    fn cmd_set_standard_mode(&mut self, req: &CommandRequest) -> Outcome {
        match FlightMode::from_standard_mode(req.params[0]) {
            Some(mode) => self.select_mode(mode),
            None => Outcome {
                result: MavResult::MAV_RESULT_FAILED,
                why: Some(text!("Standard mode {} not supported", req.params[0])),
                follow_up: None,
                calibrated: None,
            },
        }
    }

    /// Switch to `mode` as commanded (Mission needs a mission).
    fn select_mode(&mut self, mode: FlightMode) -> Outcome {
        if mode == FlightMode::Mission && self.mission.service().store().is_empty() {
            return Outcome::denied(Text::of("Mission mode denied: no mission"));
        }
        if mode != self.modes.mode() {
            self.change(Change::Mode(mode, "commanded"));
        }
        Outcome::accepted()
    }

    /// MAV_CMD_DO_LAND_START (MAVProxy's `land`): the mission's landing sequence, from its
    /// DO_LAND_START item, if it has one; else Land where the vehicle is.
    fn cmd_land_start(&mut self) -> Outcome {
        let start = self
            .mission
            .service()
            .store()
            .items()
            .iter()
            .position(|i| i.nav.command == MavCmd::MAV_CMD_DO_LAND_START);
        match start {
            Some(seq) => {
                let seq = seq as u16;
                self.mission.set_current(Some(seq), false, &mut self.tx);
                if self.modes.mode() == FlightMode::Mission {
                    self.mission.restart_at(self.vehicle.now_us, seq);
                } else {
                    self.change(Change::Mode(FlightMode::Mission, "landing sequence"));
                }
                Outcome::accepted()
            }
            None => {
                let p = self.vehicle.feedback().position_enu_m;
                self.land_at([p[0], p[1]], "no landing sequence")
            }
        }
    }

    fn cmd_takeoff(&mut self, req: &CommandRequest) -> Outcome {
        // Param 7: above the surface, unless the frame says AMSL.
        let nav = self.settings.nav();
        let alt = req
            .altitude_up_m(&self.origin, AltitudeRef::Relative)
            .unwrap_or(nav.takeoff_alt_m);
        let min_m = MIN_TAKEOFF_ALT_M;
        if alt.is_nan() || alt < min_m {
            return Outcome::denied(text!("Takeoff denied: {} m below {} m", Num(alt), min_m));
        }
        if alt > nav.ceiling_m {
            return Outcome::denied(text!(
                "Takeoff denied: {} m above MIS_CEILING {:.1}",
                Num(alt),
                nav.ceiling_m
            ));
        }
        // A takeoff climbs: one to below where the vehicle already is would descend and call
        // that "takeoff complete".
        let here_m = self.vehicle.feedback().altitude_m();
        if here_m - alt > nav.acceptance_radius_m {
            return Outcome::denied(text!(
                "Takeoff denied: {} m below the vehicle ({:.1} m)",
                Num(alt),
                here_m
            ));
        }
        self.guidance.request_takeoff_alt(alt);
        self.change(Change::Mode(FlightMode::Takeoff, "commanded"));
        Outcome::accepted()
    }

    /// A command's decoded location (east, north [m]) at height `z_up_m`, checked against the
    /// limits.
    fn command_location(
        &self,
        horizontal: Result<[f32; 2], Text>,
        z_up_m: f32,
    ) -> Result<[f32; 3], Text> {
        let h = horizontal?;
        let p = [h[0], h[1], z_up_m];
        check_target(p, self.settings.nav())?;
        Ok(p)
    }

    fn cmd_land(&mut self, req: &CommandRequest) -> Outcome {
        let fb = self.vehicle.feedback();
        let xy = match req.horizontal_enu_m(&self.origin) {
            Some(h) => match self.command_location(h, 0.0) {
                Ok(p) => [p[0], p[1]],
                Err(why) => return Outcome::denied(text!("Land denied: {}", why.as_str())),
            },
            None => [fb.position_enu_m[0], fb.position_enu_m[1]],
        };
        self.land_at(xy, "commanded")
    }

    /// Land mode, to the surface at `xy` (east, north [m]).
    fn land_at(&mut self, xy: [f32; 2], why: &'static str) -> Outcome {
        self.change(Change::Mode(FlightMode::Land, why));
        if self.modes.armed() {
            self.guidance.set_task(Task::Land {
                xy,
                yaw_rad: self.vehicle.feedback().euler_rad[2],
            });
        }
        Outcome::accepted()
    }

    fn cmd_mission_start(&mut self, req: &CommandRequest) -> Outcome {
        let len = self.mission.service().store().len();
        if len == 0 {
            return Outcome::denied(Text::of("Mission start denied: no mission"));
        }
        let from = match req.param(1) {
            None => None,
            Some(v) => match whole(Some(v), 0.0, (len - 1) as f32) {
                Some(s) => Some(s as u16),
                None => {
                    return Outcome::denied(text!(
                        "Mission start denied: item {} not in 0..{}",
                        Num(v),
                        len - 1
                    ))
                }
            },
        };
        if let Some(seq) = from {
            self.mission.set_current(Some(seq), false, &mut self.tx);
        }
        if self.modes.mode() == FlightMode::Mission {
            // Restart at the requested item.
            let seq = from.unwrap_or(self.mission.service().executor().current_seq());
            self.mission.restart_at(self.vehicle.now_us, seq);
        } else {
            self.change(Change::Mode(FlightMode::Mission, "mission start"));
        }
        Outcome::accepted()
    }

    fn cmd_set_mission_current(&mut self, req: &CommandRequest) -> Outcome {
        let len = self.mission.service().store().len();
        let seq = match req.param(1) {
            None => None,
            Some(-1.0) => None,
            Some(v) => match whole(Some(v), 0.0, len.saturating_sub(1) as f32) {
                Some(s) if len > 0 => Some(s as u16),
                _ => {
                    return Outcome::denied(text!("Set mission current denied: no item {}", Num(v)))
                }
            },
        };
        if !unset_or_bool(req.param(2)) {
            return Outcome::denied(text!(
                "Set mission current: param2 {} not 0 or 1",
                Num(req.params[1])
            ));
        }
        let reset = req.param(2) == Some(1.0);
        if self.mission.set_current(seq, reset, &mut self.tx) {
            Outcome::accepted()
        } else {
            Outcome::denied(Text::of("Set mission current denied: no mission"))
        }
    }

    fn cmd_pause_continue(&mut self, req: &CommandRequest) -> Outcome {
        match req.param(1) {
            Some(0.0) => {
                if self.modes.mode() == FlightMode::Mission {
                    self.change(Change::Mode(FlightMode::Hold, "mission paused"));
                }
                Outcome::accepted()
            }
            Some(1.0) => {
                let ex = self.mission.service().executor().state();
                if matches!(
                    ex,
                    ExecState::Paused | ExecState::Active | ExecState::NotStarted
                ) {
                    if self.modes.mode() != FlightMode::Mission {
                        self.change(Change::Mode(FlightMode::Mission, "mission continued"));
                    }
                    Outcome::accepted()
                } else {
                    Outcome::denied(text!("Continue denied: mission {}", ex))
                }
            }
            _ => Outcome::denied(Text::of("PAUSE_CONTINUE: param1 must be 0 or 1")),
        }
    }

    fn cmd_set_message_interval(&mut self, req: &CommandRequest) -> Outcome {
        let Some(msg_id) = whole(req.param(1), 0.0, 16_777_215.0) else {
            return Outcome::denied(Text::of("SET_MESSAGE_INTERVAL: param1 not a message id"));
        };
        let interval = req.params[1];
        // MESSAGE_INTERVAL reports an interval as an i32 [us]: longer cannot be said back.
        if interval > i32::MAX as f32 {
            return Outcome::denied(text!(
                "SET_MESSAGE_INTERVAL: {} us above {} us",
                Num(interval),
                i32::MAX
            ));
        }
        match self
            .telemetry
            .set_interval(self.vehicle.now_us, msg_id, interval)
        {
            // Faster than 100 Hz is clamped (the streams' documented limit), and said.
            Ok(()) if interval > 0.0 && interval < MIN_INTERVAL_US as f32 => {
                Outcome::accepted_noting(text!(
                    "SET_MESSAGE_INTERVAL: {} us clamped to {} us",
                    Num(interval),
                    MIN_INTERVAL_US
                ))
            }
            Ok(()) => Outcome::accepted(),
            Err(IntervalError::UnknownMessage) => {
                Outcome::unsupported_because(text!("SET_MESSAGE_INTERVAL: {} is no stream", msg_id))
            }
            Err(IntervalError::BadInterval) => Outcome::denied(text!(
                "SET_MESSAGE_INTERVAL: interval {} invalid",
                Num(interval)
            )),
        }
    }

    fn cmd_get_message_interval(&mut self, req: &CommandRequest) -> Outcome {
        let Some(msg_id) = whole(req.param(1), 0.0, 65_535.0) else {
            return Outcome::denied(Text::of("GET_MESSAGE_INTERVAL: param1 not a message id"));
        };
        let interval_us = self.telemetry.message_interval_us(msg_id);
        Outcome::with(Some(MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
            interval_us,
            message_id: msg_id as u16,
        })))
    }

    fn cmd_request_message(&mut self, req: &CommandRequest) -> Outcome {
        let Some(msg_id) = whole(req.param(1), 0.0, 16_777_215.0) else {
            return Outcome::denied(Text::of("REQUEST_MESSAGE: param1 not a message id"));
        };
        if !Self::can_request(msg_id) {
            return Outcome::unsupported_because(text!(
                "REQUEST_MESSAGE: {} not available",
                msg_id
            ));
        }
        if msg_id == AVAILABLE_MODES_ID {
            return if self.request_available_modes(req.param(2)) {
                Outcome::accepted()
            } else {
                Outcome::denied(text!("REQUEST_MESSAGE: no mode {}", req.params[1]))
            };
        }
        match self.build_message(msg_id) {
            Some(m) => Outcome::with(Some(m)),
            None => Outcome {
                result: MavResult::MAV_RESULT_FAILED,
                why: Some(text!("REQUEST_MESSAGE: {} not available now", msg_id)),
                follow_up: None,
                calibrated: None,
            },
        }
    }

    fn cmd_set_home(&mut self, req: &CommandRequest) -> Outcome {
        if !unset_or_bool(req.param(1)) {
            return Outcome::denied(text!(
                "Set home denied: param1 {} not 0 or 1",
                Num(req.params[0])
            ));
        }
        let home = if req.param(1) == Some(1.0) {
            let Some(fb) = self.vehicle.fb else {
                return Outcome::denied(Text::of("Set home denied: no position yet"));
            };
            let p = fb.position_enu_m;
            [p[0], p[1], 0.0]
        } else {
            let Some(h) = req.horizontal_enu_m(&self.origin) else {
                return Outcome::denied(Text::of("Set home denied: no location given"));
            };
            match self.command_location(h, 0.0) {
                Ok(p) => p,
                Err(why) => return Outcome::denied(text!("Set home denied: {}", why.as_str())),
            }
        };
        self.guidance.set_home(home, &mut self.tx);
        Outcome::with(self.build_message(streams::id::HOME_POSITION))
    }

    /// A commanded horizontal speed [m/s] against what the vehicle flies: at least
    /// [`MIN_SPEED_M_S`], at most the flight controller's limit there (`water`: LIM_VXY_W;
    /// else LIM_VXY_A; None, for later legs anywhere: the faster of the two). Ok carries the
    /// slower medium's limit when `s` is above it (None for one medium).
    fn check_speed(&self, s: f32, water: Option<bool>) -> Result<Option<f32>, Text> {
        let p = self.settings.store();
        let (air, wat) = (p.get(Param::LIM_VXY_A), p.get(Param::LIM_VXY_W));
        let (max, slower) = match water {
            Some(true) => (wat, None),
            Some(false) => (air, None),
            None => (air.max(wat), Some(air.min(wat))),
        };
        if !within(s, MIN_SPEED_M_S, max) {
            return Err(text!("{} m/s not in {}..{}", Num(s), MIN_SPEED_M_S, max));
        }
        Ok(slower.filter(|slow| s > *slow))
    }

    fn cmd_reposition(&mut self, req: &CommandRequest) -> Outcome {
        if !self.modes.armed() {
            return Outcome::denied(Text::of("Reposition denied: not armed"));
        }
        let Some(h) = req.horizontal_enu_m(&self.origin) else {
            return Outcome::denied(Text::of("Reposition denied: no location"));
        };
        // Param 7: AMSL, unless the frame says relative.
        let z = req
            .altitude_up_m(&self.origin, AltitudeRef::Amsl)
            .unwrap_or_else(|| self.vehicle.feedback().altitude_m());
        let target = match self.command_location(h, z) {
            Ok(p) => p,
            Err(why) => return Outcome::denied(text!("Reposition denied: {}", why.as_str())),
        };
        // Param 4: yaw [rad] (NaN: keep).
        let yaw = match req.param(4) {
            None => self.vehicle.feedback().euler_rad[2],
            Some(v) if heading_ok(v) => yaw_ned_to_enu(v),
            Some(v) => {
                return Outcome::denied(text!(
                    "Reposition denied: yaw {} rad not a heading",
                    Num(v)
                ))
            }
        };
        // Param 1: ground speed [m/s]; below 0 (-1) the default, and so 0 (what scripts
        // that send zeros mean); otherwise what the vehicle can fly at the target's side.
        let speed_m_s = match req.param(1) {
            Some(s) if s > 0.0 => match self.check_speed(s, Some(target[2] < 0.0)) {
                Ok(_) => Some(s),
                Err(why) => return Outcome::denied(text!("Reposition denied: {}", why.as_str())),
            },
            _ => self.guidance.speed_override_m_s(),
        };
        self.change(Change::Mode(FlightMode::Hold, "reposition"));
        self.guidance.set_task(Task::Goto {
            target_enu_m: target,
            yaw_rad: yaw,
            speed_m_s,
        });
        Outcome::accepted()
    }

    fn cmd_change_speed(&mut self, req: &CommandRequest) -> Outcome {
        // Param 1: 0 airspeed, 1 ground speed (both the horizontal speed here); NaN: 1.
        let kind = req.param(1).unwrap_or(1.0);
        if kind != 0.0 && kind != 1.0 {
            return Outcome::denied(text!(
                "Change speed: type {} unsupported (0 or 1)",
                Num(kind)
            ));
        }
        // Param 2: speed [m/s]; -1 (or NaN) no change, -2 back to the default.
        match req.param(2) {
            None | Some(-1.0) => Outcome::accepted(),
            Some(-2.0) => {
                self.guidance.set_speed_override(None);
                Outcome::accepted()
            }
            Some(s) => match self.check_speed(s, None) {
                Ok(slower) => {
                    self.guidance.set_speed_override(Some(s));
                    match slower {
                        Some(limit) => Outcome::accepted_noting(text!(
                            "Speed {} m/s: at most {} in the slower medium",
                            Num(s),
                            limit
                        )),
                        None => Outcome::accepted(),
                    }
                }
                Err(why) => Outcome::denied(text!("Change speed: {}", why.as_str())),
            },
        }
    }
}
