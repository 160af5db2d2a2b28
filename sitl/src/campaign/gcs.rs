//! The in-process ground station's frames: what it sends (HEARTBEAT, COMMAND_LONG, the mission,
//! geofence and rally uploads) encoded as MAVLink 2 from system 255 / component 190 as
//! QGroundControl would, and the autopilot's frames decoded. Real frames through the real parser:
//! no shortcut into the firmware. The generic ground-station frames (HEARTBEAT, COMMAND_LONG, the
//! frame encoding) are the shared builders of `firmware_core::link::wire::gcs`; the mission
//! upload's are here.

#![allow(deprecated)]

use firmware_core::link::wire::gcs as shared;
use mavlink::dialects::common::*;
use num_traits::FromPrimitive;

use super::plan::Item;

pub use shared::heartbeat;

/// The vehicle's system id.
pub const VEHICLE_SYSID: u8 = 1;
/// The autopilot's component id (MAV_COMP_ID_AUTOPILOT1).
const VEHICLE_COMPID: u8 = 1;

/// Encodes our messages with our sequence numbers.
#[derive(Debug, Default)]
pub struct Encoder {
    seq: u8,
}

impl Encoder {
    /// One MAVLink 2 frame of `msg`.
    pub fn frame(&mut self, msg: &MavMessage) -> Vec<u8> {
        let raw = shared::frame(self.seq, msg);
        self.seq = self.seq.wrapping_add(1);
        raw.raw_bytes().to_vec()
    }
}

/// COMMAND_LONG to the autopilot.
pub fn command(cmd: MavCmd, p: [f32; 7]) -> MavMessage {
    shared::command_long(cmd, p, VEHICLE_SYSID, VEHICLE_COMPID)
}

/// MISSION_COUNT of an upload of `n` items of `mission_type` (MAV_MISSION_TYPE), or None when
/// the dialect lacks that type.
pub fn mission_count(n: u16, mission_type: u8) -> Option<MavMessage> {
    Some(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: VEHICLE_SYSID,
        target_component: VEHICLE_COMPID,
        mission_type: MavMissionType::from_u8(mission_type)?,
        opaque_id: 0,
    }))
}

/// MISSION_ITEM_INT of `item` at `seq` (of its own mission type), or None when its command,
/// frame or mission type is not in the dialect (the upload then sends nothing, and the
/// vehicle's own timeout answers).
pub fn mission_item(seq: u16, item: &Item) -> Option<MavMessage> {
    Some(MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: item.params[0],
        param2: item.params[1],
        param3: item.params[2],
        param4: item.params[3],
        x: item.x,
        y: item.y,
        z: item.z,
        seq,
        command: MavCmd::from_u16(item.command)?,
        target_system: VEHICLE_SYSID,
        target_component: VEHICLE_COMPID,
        frame: MavFrame::from_u8(item.frame)?,
        current: u8::from(seq == 0),
        autocontinue: item.autocontinue,
        mission_type: MavMissionType::from_u8(item.mission_type)?,
    }))
}

/// The message id of a MAVLink 2 frame (None for anything else).
fn msgid(frame: &[u8]) -> Option<u32> {
    match frame {
        [0xFD, _, _, _, _, _, _, a, b, c, ..] => {
            Some(u32::from(*a) | u32::from(*b) << 8 | u32::from(*c) << 16)
        }
        _ => None,
    }
}

/// Ids the ground station reads: COMMAND_ACK, STATUSTEXT, MISSION_REQUEST_INT, MISSION_ACK,
/// MISSION_CURRENT (telemetry streams are skipped without decoding).
const WANTED: [u32; 5] = [77, 253, 51, 47, 42];

/// Decode one of the autopilot's frames if the ground station reads that message.
pub fn decode(frame: &[u8]) -> Option<MavMessage> {
    if !WANTED.contains(&msgid(frame)?) {
        return None;
    }
    mavlink::MavlinkReader::new(frame)
        .read_any_message::<MavMessage>()
        .ok()
        .map(|(_, m)| m)
}

/// A STATUSTEXT's text.
pub fn text(s: &STATUSTEXT_DATA) -> String {
    s.text
        .to_str()
        .unwrap_or("")
        .trim_end_matches('\0')
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_and_unread_ids_are_skipped() {
        let mut e = Encoder::default();
        let f = e.frame(&MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_INFO,
            text: "Armed".into(),
            id: 0,
            chunk_seq: 0,
        }));
        match decode(&f) {
            Some(MavMessage::STATUSTEXT(s)) => assert_eq!(text(&s), "Armed"),
            other => panic!("{other:?}"),
        }
        assert_eq!(decode(&e.frame(&heartbeat())), None);
        assert_eq!(decode(&[0xFE, 1, 2]), None);
        let item = Item {
            command: 16,
            frame: 6,
            params: [0.0, 0.0, 0.0, f32::NAN],
            x: 388_670_000,
            y: 1_215_310_000,
            z: -2.0,
            autocontinue: 1,
            mission_type: 0,
        };
        let Some(MavMessage::MISSION_ITEM_INT(m)) = mission_item(0, &item) else {
            panic!()
        };
        assert_eq!(m.command, MavCmd::MAV_CMD_NAV_WAYPOINT);
        assert_eq!(m.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
        assert_eq!(m.mission_type, MavMissionType::MAV_MISSION_TYPE_MISSION);
        let Some(MavMessage::MISSION_ITEM_INT(m)) = mission_item(
            0,
            &Item {
                command: 5100,
                mission_type: 2,
                ..item
            },
        ) else {
            panic!()
        };
        assert_eq!(m.mission_type, MavMissionType::MAV_MISSION_TYPE_RALLY);
        assert!(mission_count(3, 1).is_some() && mission_count(3, 9).is_none());
        assert!(mission_item(
            0,
            &Item {
                command: 65_000,
                ..item
            }
        )
        .is_none());
    }
}
