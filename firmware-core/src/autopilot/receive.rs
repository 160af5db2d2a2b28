//! The receive side, in three stages: the wire view (a datagram split into frames whose length
//! and CRC check out, [`Frames`]), the frame checks (a known id, addressed to us, the signature
//! check of `link_signing`, not our own frame looped back), and dispatch to the microservices
//! (commands, parameters, FTP, missions, offboard setpoints, TIMESYNC/PING, SETUP_SIGNING,
//! ground-station HEARTBEATs for link health). What fails a check is dropped and
//! counted in [`super::LinkStats`]; nothing else changes.

// Ground stations still send the legacy commands, frames and messages (SET_MODE, PING,
// GET_HOME_POSITION, *_INT frames); they must be understood.
#![allow(deprecated)]

use super::flight_mode::FlightMode;
use super::navigator::Task;
use super::{Autopilot, COMPONENT_ID};
use crate::link::command::{self, CommandRequest, RawCommand, Sender};
use crate::link::mission_raw::RawMission;
use crate::link::setpoint::{self, AttitudeSetpoint, Setpoint};
use crate::link::text::Text;
use crate::link::wire::{Frames, RawFrame};
use crate::text;
use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};

impl Autopilot {
    /// Handle one received UDP datagram (zero or more MAVLink frames) from the host's peer
    /// `peer` (an index into the host's peer table, used for link-loss detection). Malformed
    /// frames are dropped and counted in [`super::LinkStats`].
    pub fn handle_datagram(&mut self, now_us: u64, peer: u8, bytes: &[u8]) {
        self.vehicle.now_us = self.vehicle.now_us.max(now_us);
        self.link.advance(now_us);
        let mut in_bad_run = false;
        for item in Frames::new(bytes) {
            match item {
                Ok(frame) => {
                    in_bad_run = false;
                    self.handle_frame(now_us, peer, &frame);
                }
                Err(_) => {
                    if !in_bad_run {
                        self.link.count_dropped();
                    }
                    in_bad_run = true;
                }
            }
        }
    }

    /// The checks a frame passes before dispatch: a message of the dialect (commands it lacks
    /// are still answered), addressed to us, admitted by the signing check, not our own frame
    /// looped back.
    fn handle_frame(&mut self, now_us: u64, peer: u8, frame: &RawFrame<'_>) {
        let from = Sender {
            sysid: frame.sysid,
            compid: frame.compid,
            peer,
        };
        let Ok(msg) = frame.parse() else {
            self.answer_unparsed(frame, from);
            return;
        };
        if !self.is_for_us(msg.target_system_id(), msg.target_component_id()) {
            self.link.count_dropped();
            return;
        }
        if !self.signing_admits(frame) {
            return;
        }
        self.link.count_received();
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

    /// A frame the dialect cannot parse: a COMMAND_LONG / COMMAND_INT for us (a command id the
    /// dialect lacks, or a known one with a bad field) still gets its COMMAND_ACK, a mission
    /// message (an unknown mission type, command or frame) its MISSION_ACK; anything else is
    /// dropped.
    fn answer_unparsed(&mut self, frame: &RawFrame<'_>, from: Sender) {
        if let Some(raw) = RawMission::from_frame(frame)
            .filter(|r| self.is_for_us(Some(r.target_system), Some(r.target_component)))
        {
            self.link.count_received();
            self.on_mission_raw(from, &raw);
            return;
        }
        let Some(raw) = RawCommand::from_frame(frame)
            .filter(|raw| self.is_for_us(Some(raw.target_system), Some(raw.target_component)))
        else {
            self.link.count_dropped();
            return;
        };
        if !self.signing_admits(frame) {
            return;
        }
        self.link.count_received();
        let result = if raw.is_known() {
            self.tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!("Command {}: invalid frame", raw.command),
            );
            MavResult::MAV_RESULT_DENIED
        } else {
            MavResult::MAV_RESULT_UNSUPPORTED
        };
        let h = self.tx.header();
        self.tx.push(command::raw_ack(h, raw.command, result, from));
    }

    fn is_for_us(&self, target_system: Option<u8>, target_component: Option<u8>) -> bool {
        let sys_ok = target_system.is_none_or(|t| t == 0 || t == self.boot.system_id);
        let comp_ok = target_component.is_none_or(|c| c == 0 || c == COMPONENT_ID);
        sys_ok && comp_ok
    }

    /// Dispatch to the microservice of the message.
    fn handle_message(&mut self, now_us: u64, from: Sender, header: &MavHeader, msg: &MavMessage) {
        let link_now = self.link.advance(now_us);
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                if hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID {
                    self.link
                        .on_gcs_heartbeat(from.peer, link_now, &mut self.tx);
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
            MavMessage::SETUP_SIGNING(s) => self.on_setup_signing(s),
            MavMessage::PARAM_REQUEST_LIST(_) => self.settings.start_list(),
            MavMessage::PARAM_REQUEST_READ(r) => {
                self.settings.on_request_read(r, from, &mut self.tx)
            }
            MavMessage::PARAM_SET(p) => {
                if self.settings.on_set(p, from, &mut self.tx) {
                    self.params_changed();
                }
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                let from = (from.sysid, from.compid);
                self.ftp
                    .handle(f, from, self.settings.store(), &mut self.tx);
            }
            MavMessage::LOG_REQUEST_LIST(_)
            | MavMessage::LOG_REQUEST_DATA(_)
            | MavMessage::LOG_REQUEST_END(_)
            | MavMessage::LOG_ERASE(_) => self.logs.handle(msg, &mut self.tx),
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => {
                let fb = self.vehicle.feedback();
                let decoded = setpoint::from_local_ned(sp, fb.position_enu_m, fb.euler_rad);
                self.on_setpoint(link_now, decoded);
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(sp) => {
                let decoded = setpoint::from_global_int(sp, &self.origin);
                self.on_setpoint(link_now, decoded);
            }
            MavMessage::SET_ATTITUDE_TARGET(sp) => {
                let decoded = setpoint::from_attitude_target(sp);
                self.on_attitude_setpoint(link_now, decoded);
            }
            MavMessage::TIMESYNC(t) => {
                if t.tc1 == 0 {
                    self.tx.send(&MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: (self.vehicle.now_us as i64).saturating_mul(1000),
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
            _ => self.on_mission_message(link_now, header, msg),
        }
    }

    /// An offboard setpoint (or why it could not be decoded): remembered, and followed when
    /// armed in Offboard.
    fn on_setpoint(&mut self, link_now: u64, decoded: Result<Setpoint, Text>) {
        let yaw_now = self.vehicle.feedback().euler_rad[2];
        let task = self.offboard.accept(
            link_now,
            decoded,
            self.guidance.task(),
            yaw_now,
            self.guidance.speed_override_m_s(),
            self.settings.nav(),
            &mut self.tx,
        );
        if let Some(task) = task {
            if self.modes.flying(FlightMode::Offboard) {
                self.guidance.update_task(task);
            }
        }
    }

    /// An offboard attitude setpoint: flown in AIR when armed in Offboard (the navigator holds a
    /// zero-velocity reference by the vehicle meanwhile, turning to the setpoint's yaw), refused
    /// elsewhere with the reason.
    fn on_attitude_setpoint(&mut self, link_now: u64, decoded: Result<AttitudeSetpoint, Text>) {
        let tilt = self.settings.store().get(crate::params::Param::LIM_TILT_A);
        let yaw =
            self.offboard
                .accept_attitude(link_now, decoded, self.fc.medium(), tilt, &mut self.tx);
        if let Some(yaw_rad) = yaw {
            if self.modes.flying(FlightMode::Offboard) {
                self.guidance.update_task(Task::Velocity {
                    velocity_enu_m_s: [0.0; 3],
                    yaw_rad,
                    yaw_rate_rad_s: None,
                });
            }
        }
    }
}
