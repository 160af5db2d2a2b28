//! The receive side: a datagram split into frames, each checked (length, CRC, known id, addressed
//! to us) and dispatched to its microservice (commands, parameters, missions, offboard,
//! TIMESYNC/PING, ground-station HEARTBEATs for link-loss detection). What fails a check is
//! dropped and counted in [`super::LinkStats`]; nothing else changes.

// Ground stations still send the legacy commands, frames and messages (SET_MODE, PING,
// GET_HOME_POSITION, *_INT frames); they must be understood.
#![allow(deprecated)]

use super::{Autopilot, COMPONENT_ID};
use crate::link::command::{CommandRequest, RawCommand, Sender};
use crate::link::text::Text;
use crate::link::wire::{Frames, RawFrame};
use crate::text;
use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};

impl Autopilot {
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
            MavMessage::PARAM_REQUEST_READ(r) => self.on_param_request_read(r),
            MavMessage::PARAM_SET(p) => self.on_param_set(p),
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
}
