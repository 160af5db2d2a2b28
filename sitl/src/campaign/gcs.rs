//! The in-process ground station's frames: what it sends (HEARTBEAT, COMMAND_LONG, the mission
//! upload) encoded as MAVLink 2 from system 255 / component 190 as QGroundControl would, and the
//! autopilot's frames decoded. Real frames through the real parser: no shortcut into the
//! firmware.

#![allow(deprecated)]

use mavlink::dialects::common::*;
use mavlink::MavHeader;
use num_traits::FromPrimitive;

use super::plan::Item;

/// Our system id (a ground station's).
pub const GCS_SYSID: u8 = 255;
/// MAV_COMP_ID_MISSIONPLANNER.
pub const GCS_COMPID: u8 = 190;
/// The vehicle's system id.
pub const VEHICLE_SYSID: u8 = 1;

/// Encodes our messages with our sequence numbers.
#[derive(Debug, Default)]
pub struct Encoder {
    seq: u8,
}

impl Encoder {
    /// One MAVLink 2 frame of `msg`.
    pub fn frame(&mut self, msg: &MavMessage) -> Vec<u8> {
        let header = MavHeader {
            system_id: u32::from(GCS_SYSID),
            component_id: GCS_COMPID,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let mut out = Vec::with_capacity(64);
        // Writing into a Vec cannot fail.
        let _ = mavlink::write_v2_msg(&mut out, header, msg);
        out
    }
}

/// A ground station's HEARTBEAT.
pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// COMMAND_LONG to the autopilot.
pub fn command(cmd: MavCmd, p: [f32; 7]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
        command: cmd,
        target_system: VEHICLE_SYSID,
        target_component: 1,
        confirmation: 0,
    })
}

/// MISSION_COUNT of a mission of `n` items.
pub fn mission_count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: VEHICLE_SYSID,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    })
}

/// MISSION_ITEM_INT of `item` at `seq`, or None when its command or frame is not in the dialect
/// (the upload then sends nothing, and the vehicle's own timeout answers).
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
        target_component: 1,
        frame: MavFrame::from_u8(item.frame)?,
        current: u8::from(seq == 0),
        autocontinue: item.autocontinue,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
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
        };
        let Some(MavMessage::MISSION_ITEM_INT(m)) = mission_item(0, &item) else {
            panic!()
        };
        assert_eq!(m.command, MavCmd::MAV_CMD_NAV_WAYPOINT);
        assert_eq!(m.frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT);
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
