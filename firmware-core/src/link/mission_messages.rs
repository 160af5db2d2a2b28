//! The mission microservice's outgoing messages: MISSION_ACK, MISSION_REQUEST_INT,
//! MISSION_CURRENT, MISSION_ITEM_REACHED, and the STATUSTEXT that explains a refusal or reports a
//! mission event.

use crate::link::text::Text;
use crate::mission::{MissionEvent, MissionExecutor, MissionLimits, MissionStore, NavItem};
use mavlink::dialects::common::{
    MavMessage, MavMissionResult, MavMissionType, MavSeverity, MISSION_ACK_DATA,
    MISSION_CURRENT_DATA, MISSION_ITEM_REACHED_DATA, MISSION_REQUEST_INT_DATA, STATUSTEXT_DATA,
};
use mavlink::MavHeader;

/// The other end of a transfer, whom replies are addressed to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Partner {
    /// System id.
    pub system_id: u8,
    /// Component id.
    pub component_id: u8,
}

impl Partner {
    /// The sender of a message.
    pub fn of(header: &MavHeader) -> Partner {
        Partner {
            system_id: u8::try_from(header.system_id).unwrap_or(u8::MAX),
            component_id: header.component_id,
        }
    }
}

/// MISSION_ACK to `to`.
pub fn ack(
    to: Partner,
    result: MavMissionResult,
    mission_type: MavMissionType,
    opaque_id: u32,
) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.system_id,
        target_component: to.component_id,
        mavtype: result,
        mission_type,
        opaque_id,
    })
}

/// MISSION_ACK UNSUPPORTED to `to`: a plan type or operation this vehicle does not have.
pub fn unsupported(to: Partner, mission_type: MavMissionType) -> MavMessage {
    ack(
        to,
        MavMissionResult::MAV_MISSION_UNSUPPORTED,
        mission_type,
        0,
    )
}

/// MISSION_REQUEST_INT for item `seq` of a mission upload from `to`.
pub fn request_int(to: Partner, seq: u16) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: to.system_id,
        target_component: to.component_id,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    })
}

/// STATUSTEXT (broadcast).
pub fn statustext(severity: MavSeverity, text: Text) -> MavMessage {
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: text.to_field().into(),
        ..Default::default()
    })
}

/// MISSION_CURRENT of a store and its executor (total = UINT16_MAX without a mission, as PX4).
pub fn mission_current(store: &MissionStore, executor: &MissionExecutor) -> MISSION_CURRENT_DATA {
    MISSION_CURRENT_DATA {
        seq: executor.current_seq(),
        total: if store.is_empty() {
            u16::MAX
        } else {
            store.len()
        },
        mission_state: executor.state().mission_state(),
        mission_id: store.opaque_id(),
        ..Default::default()
    }
}

/// The messages an executor event stands for: MISSION_ITEM_REACHED, MISSION_CURRENT (`current`,
/// as streamed now), or STATUSTEXT.
pub fn report(
    event: &MissionEvent,
    current: MISSION_CURRENT_DATA,
    reply: &mut dyn FnMut(MavMessage),
) {
    match *event {
        MissionEvent::ItemReached(seq) => {
            reply(MavMessage::MISSION_ITEM_REACHED(
                MISSION_ITEM_REACHED_DATA { seq },
            ));
        }
        MissionEvent::CurrentChanged(_) => reply(MavMessage::MISSION_CURRENT(current)),
        MissionEvent::Complete => {
            reply(MavMessage::MISSION_CURRENT(current));
            reply(statustext(
                MavSeverity::MAV_SEVERITY_INFO,
                crate::text!("Mission complete"),
            ));
        }
        MissionEvent::Skipped { seq, command } => reply(statustext(
            MavSeverity::MAV_SEVERITY_WARNING,
            crate::text!("Mission item {} skipped: {:?}", seq, command),
        )),
    }
}

/// The STATUSTEXT explaining a refusal, with the numbers when it is a depth or altitude limit
/// (at most 50 characters).
pub fn refusal_text(
    seq: u16,
    result: MavMissionResult,
    item: Option<&NavItem>,
    limits: &MissionLimits,
) -> Text {
    if result == MavMissionResult::MAV_MISSION_INVALID_PARAM7 {
        if let Some(up) = item.and_then(NavItem::up_m) {
            if up < -limits.max_depth_m {
                return crate::text!(
                    "Mission refused: item {} depth {:.1} > {:.1} m",
                    seq,
                    -up,
                    limits.max_depth_m
                );
            }
            if up > limits.ceiling_m {
                return crate::text!(
                    "Mission refused: item {} alt {:.1} > {:.1} m",
                    seq,
                    up,
                    limits.ceiling_m
                );
            }
        }
    }
    crate::text!("Mission refused: item {} {}", seq, result_name(result))
}

/// Short name of a refusal for STATUSTEXT.
fn result_name(r: MavMissionResult) -> &'static str {
    use MavMissionResult as R;
    match r {
        R::MAV_MISSION_ACCEPTED => "accepted",
        R::MAV_MISSION_ERROR => "error",
        R::MAV_MISSION_UNSUPPORTED_FRAME => "unsupported frame",
        R::MAV_MISSION_UNSUPPORTED => "unsupported",
        R::MAV_MISSION_NO_SPACE => "too many items",
        R::MAV_MISSION_INVALID => "invalid",
        R::MAV_MISSION_INVALID_PARAM1 => "bad param1",
        R::MAV_MISSION_INVALID_PARAM2 => "bad param2",
        R::MAV_MISSION_INVALID_PARAM3 => "bad param3",
        R::MAV_MISSION_INVALID_PARAM4 => "bad param4",
        R::MAV_MISSION_INVALID_PARAM5_X => "x/lat out of range",
        R::MAV_MISSION_INVALID_PARAM6_Y => "y/lon out of range",
        R::MAV_MISSION_INVALID_PARAM7 => "bad altitude",
        R::MAV_MISSION_INVALID_SEQUENCE => "bad sequence",
        R::MAV_MISSION_DENIED => "denied",
        R::MAV_MISSION_OPERATION_CANCELLED => "cancelled",
    }
}
