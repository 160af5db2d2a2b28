//! Mission-protocol frames the typed dialect cannot parse: a mission type, command or frame
//! id that common.xml does not define (the crate refuses the whole message then). They are
//! read from their bytes here and answered at once by the protocol
//! (`MissionProtocol::handle_raw`) instead of being dropped, so an uploader gets
//! MAV_MISSION_UNSUPPORTED rather than waiting for its timeout. Field offsets are the MAVLink 2
//! wire layout (fields sorted by size, extensions last; zero-extended when truncated).

// MISSION_ITEM / MISSION_REQUEST are deprecated in MAVLink but still sent by pymavlink users.
#![allow(deprecated)]

use crate::link::mission_messages::Partner;
use crate::link::wire::{self, RawFrame};
use crate::mission::PlanKind;
use mavlink::dialects::common::{
    MavMissionResult, MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA,
    MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA,
    MISSION_REQUEST_LIST_DATA, MISSION_REQUEST_PARTIAL_LIST_DATA, MISSION_WRITE_PARTIAL_LIST_DATA,
};
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, MessageData};

/// The item fields of an unparsed MISSION_ITEM(_INT).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawItem {
    /// Sequence number.
    pub seq: u16,
    /// Command id as sent.
    pub command: u16,
    /// Frame id as sent.
    pub frame: u8,
    /// The `current` flag (2: a guided go-to).
    pub current: u8,
}

/// An unparsed mission-protocol message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawMission {
    /// Message id.
    pub msgid: u32,
    /// Target system.
    pub target_system: u8,
    /// Target component.
    pub target_component: u8,
    /// Mission type byte as sent (0, MISSION, for MAVLink 1 frames without the extension).
    pub mission_type: u8,
    /// The item fields, for MISSION_ITEM(_INT).
    pub item: Option<RawItem>,
}

impl RawMission {
    /// Read a mission-protocol frame (None for any other message).
    pub fn from_frame(frame: &RawFrame<'_>) -> Option<Self> {
        let b = |i: usize| frame.byte(i);
        let u16_at = |i: usize| u16::from_le_bytes([b(i), b(i + 1)]);
        // (offset of target_system, offset of mission_type) per message.
        let (ts, mt) = match frame.msgid {
            MISSION_ITEM_INT_DATA::ID | MISSION_ITEM_DATA::ID => (32, 37),
            MISSION_COUNT_DATA::ID => (2, 4),
            MISSION_REQUEST_LIST_DATA::ID | MISSION_CLEAR_ALL_DATA::ID => (0, 2),
            MISSION_REQUEST_INT_DATA::ID | MISSION_REQUEST_DATA::ID => (2, 4),
            MISSION_WRITE_PARTIAL_LIST_DATA::ID | MISSION_REQUEST_PARTIAL_LIST_DATA::ID => (4, 6),
            MISSION_ACK_DATA::ID => (0, 3),
            _ => return None,
        };
        let item = matches!(
            frame.msgid,
            MISSION_ITEM_INT_DATA::ID | MISSION_ITEM_DATA::ID
        )
        .then(|| RawItem {
            seq: u16_at(28),
            command: u16_at(30),
            frame: b(34),
            current: b(35),
        });
        Some(Self {
            msgid: frame.msgid,
            target_system: b(ts),
            target_component: b(ts + 1),
            mission_type: b(mt),
            item,
        })
    }

    /// The plan of the mission type, if it is one this vehicle stores.
    pub fn kind(&self) -> Option<PlanKind> {
        // The dialect's own decoding of the byte (MISSION_REQUEST_LIST: targets, type).
        let payload = [0, 0, self.mission_type];
        MISSION_REQUEST_LIST_DATA::deser(MavlinkVersion::V2, &payload)
            .ok()
            .and_then(|m| PlanKind::of(m.mission_type))
    }

    /// True for MISSION_ACK (never answered).
    pub fn is_ack(&self) -> bool {
        self.msgid == MISSION_ACK_DATA::ID
    }

    /// True when the item's command id is one the dialect knows (so its frame was unknown).
    pub fn command_known(&self) -> bool {
        self.item.is_some_and(|i| {
            // An item with this command and every other field valid (frame GLOBAL, type 0).
            let mut payload = [0u8; MISSION_ITEM_INT_DATA::ENCODED_LEN];
            payload[30..32].copy_from_slice(&i.command.to_le_bytes());
            MISSION_ITEM_INT_DATA::deser(MavlinkVersion::V2, &payload).is_ok()
        })
    }
}

/// MISSION_ACK `result` to `to` echoing a mission type byte the typed message cannot carry.
pub fn raw_ack(
    header: MavHeader,
    to: Partner,
    result: MavMissionResult,
    mission_type: u8,
) -> MAVLinkV2MessageRaw {
    // target_system, target_component, type, then the extensions mission_type, opaque_id.
    let payload = [
        to.system_id,
        to.component_id,
        result as u8,
        mission_type,
        0,
        0,
        0,
        0,
    ];
    wire::encode_raw(
        header,
        MISSION_ACK_DATA::ID,
        &payload,
        MISSION_ACK_DATA::EXTRA_CRC,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::wire::Frames;
    use mavlink::dialects::common::{MavCmd, MavFrame, MavMessage, MavMissionType};
    use mavlink::Message;
    use std::vec::Vec;

    const GCS: MavHeader = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };

    /// `msg` as a frame from the ground station with payload bytes patched.
    fn frame_of(msg: &MavMessage, patch: &[(usize, u8)]) -> Vec<u8> {
        let raw = wire::encode(GCS, msg);
        let mut payload = Vec::from(raw.payload());
        for &(i, v) in patch {
            if payload.len() <= i {
                payload.resize(i + 1, 0);
            }
            payload[i] = v;
        }
        let id = msg.message_id();
        let crc = MavMessage::extra_crc(id);
        Vec::from(wire::encode_raw(GCS, id, &payload, crc).raw_bytes())
    }

    fn read(bytes: &[u8]) -> (bool, Option<RawMission>) {
        let f = Frames::new(bytes).next().unwrap().unwrap();
        (f.parse().is_ok(), RawMission::from_frame(&f))
    }

    #[test]
    fn test_unknown_mission_type_and_command_read_from_bytes() {
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 3,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        // mission_type 7: the dialect refuses the frame; the raw view still reads it.
        let (parsed, raw) = read(&frame_of(&count, &[(4, 7)]));
        let raw = raw.unwrap();
        assert!(!parsed);
        assert_eq!((raw.target_system, raw.mission_type), (1, 7));
        assert_eq!(raw.kind(), None);
        let item = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq: 4,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            target_system: 1,
            target_component: 1,
            current: 2,
            ..Default::default()
        });
        // Command 54321, unknown to common.xml.
        let id = 54_321u16.to_le_bytes();
        let (parsed, raw) = read(&frame_of(&item, &[(30, id[0]), (31, id[1])]));
        let raw = raw.unwrap();
        assert!(!parsed);
        assert_eq!(
            raw.item,
            Some(RawItem {
                seq: 4,
                command: 54_321,
                frame: 6,
                current: 2
            })
        );
        assert_eq!(raw.kind(), Some(PlanKind::Mission));
        assert!(!raw.command_known());
        // A known command with frame 200.
        let (_, raw) = read(&frame_of(&item, &[(34, 200)]));
        assert!(raw.unwrap().command_known());
    }

    #[test]
    fn test_raw_ack_parses_except_for_its_unknown_type() {
        let to = Partner {
            system_id: 255,
            component_id: 190,
        };
        let raw = raw_ack(GCS, to, MavMissionResult::MAV_MISSION_UNSUPPORTED, 7);
        let f = Frames::new(raw.raw_bytes()).next().unwrap().unwrap();
        assert_eq!(f.msgid, MISSION_ACK_DATA::ID);
        assert_eq!(
            &f.payload[..4],
            &[255, 190, MavMissionResult::MAV_MISSION_UNSUPPORTED as u8, 7]
        );
        // With a known type byte it is an ordinary MISSION_ACK.
        let raw = raw_ack(GCS, to, MavMissionResult::MAV_MISSION_UNSUPPORTED, 1);
        let f = Frames::new(raw.raw_bytes()).next().unwrap().unwrap();
        match f.parse() {
            Ok(MavMessage::MISSION_ACK(a)) => {
                assert_eq!(a.mission_type, MavMissionType::MAV_MISSION_TYPE_FENCE);
                assert_eq!(a.target_system, 255);
            }
            other => panic!("{other:?}"),
        }
        // Other messages are not mission messages.
        let hb = wire::encode(GCS, &wire::gcs::heartbeat());
        let f = Frames::new(hb.raw_bytes()).next().unwrap().unwrap();
        assert_eq!(RawMission::from_frame(&f), None);
    }
}
