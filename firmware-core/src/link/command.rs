//! The command microservice's wire side: COMMAND_LONG and COMMAND_INT read into one
//! [`CommandRequest`], and COMMAND_ACK built back, including for command ids the typed dialect
//! does not know (those must still be answered MAV_RESULT_UNSUPPORTED).

use crate::link::wire::{self, RawFrame};
use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMessage, MavResult, COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA,
};
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MessageData};

/// Who sent a message: for addressing replies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sender {
    /// Sender system id.
    pub sysid: u8,
    /// Sender component id.
    pub compid: u8,
    /// The host's peer index the datagram came from.
    pub peer: u8,
}

/// A command from COMMAND_LONG or COMMAND_INT. NaN parameters mean "not set".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandRequest {
    /// Command id.
    pub command: MavCmd,
    /// Parameters 1-7. For COMMAND_INT, 5 and 6 hold x and y as plain numbers and 7 holds z.
    pub params: [f32; 7],
    /// COMMAND_INT's exact x, y (latitude, longitude in 1e-7 degrees for global frames).
    pub xy_int: Option<(i32, i32)>,
    /// COMMAND_INT's frame.
    pub frame: Option<MavFrame>,
    /// Sender.
    pub from: Sender,
}

impl CommandRequest {
    /// From a COMMAND_LONG.
    pub fn from_long(c: &COMMAND_LONG_DATA, from: Sender) -> Self {
        Self {
            command: c.command,
            params: [
                c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7,
            ],
            xy_int: None,
            frame: None,
            from,
        }
    }

    /// From a COMMAND_INT.
    pub fn from_int(c: &COMMAND_INT_DATA, from: Sender) -> Self {
        Self {
            command: c.command,
            params: [
                c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z,
            ],
            xy_int: Some((c.x, c.y)),
            frame: Some(c.frame),
            from,
        }
    }

    /// Parameter `n` (1-7), None when NaN ("not set") or infinite.
    pub fn param(&self, n: usize) -> Option<f32> {
        let v = *self.params.get(n.wrapping_sub(1))?;
        v.is_finite().then_some(v)
    }

    /// Latitude and longitude [deg] of params 5/6 (COMMAND_LONG: degrees, NaN or 0/0 = not set;
    /// COMMAND_INT: 1e-7 degrees, 0/0 or INT32_MAX = not set).
    pub fn location_deg(&self) -> Option<(f64, f64)> {
        match self.xy_int {
            Some((x, y)) => {
                if (x == 0 && y == 0) || x == i32::MAX || y == i32::MAX {
                    None
                } else {
                    Some((x as f64 * 1e-7, y as f64 * 1e-7))
                }
            }
            None => {
                let lat = self.param(5)?;
                let lon = self.param(6)?;
                // pymavlink scripts send zeros for "not set".
                if lat == 0.0 && lon == 0.0 {
                    return None;
                }
                Some((lat as f64, lon as f64))
            }
        }
    }

    /// The COMMAND_ACK answering this command.
    pub fn ack(&self, result: MavResult) -> MavMessage {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: self.command,
            result,
            progress: 0,
            result_param2: 0,
            target_system: self.from.sysid,
            target_component: self.from.compid,
        })
    }
}

/// A COMMAND_LONG/COMMAND_INT frame the dialect could not parse (unknown command id or frame),
/// read from its raw bytes: both messages keep command at bytes 28-29 and targets at 30-31.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawCommand {
    /// Command id as sent.
    pub command: u16,
    /// Target system.
    pub target_system: u8,
    /// Target component.
    pub target_component: u8,
}

impl RawCommand {
    /// Read from a COMMAND_LONG (76) or COMMAND_INT (75) frame.
    pub fn from_frame(frame: &RawFrame<'_>) -> Option<Self> {
        if frame.msgid != COMMAND_LONG_DATA::ID && frame.msgid != COMMAND_INT_DATA::ID {
            return None;
        }
        Some(Self {
            command: u16::from_le_bytes([frame.byte(28), frame.byte(29)]),
            target_system: frame.byte(30),
            target_component: frame.byte(31),
        })
    }

    /// True when the id is one the dialect knows (so it was the frame field that was invalid).
    pub fn is_known(&self) -> bool {
        let mut payload = [0u8; COMMAND_LONG_DATA::ENCODED_LEN];
        payload[28..30].copy_from_slice(&self.command.to_le_bytes());
        COMMAND_LONG_DATA::deser(mavlink::MavlinkVersion::V2, &payload).is_ok()
    }
}

/// COMMAND_ACK frame for a raw command id the typed dialect cannot express.
pub fn raw_ack(
    header: MavHeader,
    command: u16,
    result: MavResult,
    to: Sender,
) -> MAVLinkV2MessageRaw {
    let id = command.to_le_bytes();
    let payload = [
        id[0],
        id[1],
        result as u8,
        0,
        0,
        0,
        0,
        0,
        to.sysid,
        to.compid,
    ];
    wire::encode_raw(
        header,
        COMMAND_ACK_DATA::ID,
        &payload,
        COMMAND_ACK_DATA::EXTRA_CRC,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::wire::Frames;
    use mavlink::Message;

    #[test]
    fn test_raw_ack_decodes_as_command_ack_of_known_id() {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 3,
        };
        let to = Sender {
            sysid: 255,
            compid: 190,
            peer: 0,
        };
        let raw = raw_ack(h, 400, MavResult::MAV_RESULT_UNSUPPORTED, to);
        let f = Frames::new(raw.raw_bytes()).next().unwrap().unwrap();
        let MavMessage::COMMAND_ACK(a) = f.parse().unwrap() else {
            panic!()
        };
        assert_eq!(a.command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
        assert_eq!(a.result, MavResult::MAV_RESULT_UNSUPPORTED);
        assert_eq!((a.target_system, a.target_component), (255, 190));
        // An id the dialect lacks still makes a frame with a valid CRC.
        let raw = raw_ack(h, 65000, MavResult::MAV_RESULT_UNSUPPORTED, to);
        let f = Frames::new(raw.raw_bytes()).next().unwrap().unwrap();
        assert_eq!(u16::from_le_bytes([f.byte(0), f.byte(1)]), 65000);
        assert!(MavMessage::parse(f.version, f.msgid, f.payload).is_err());
    }
}
