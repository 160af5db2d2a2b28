//! The mission microservice's outgoing messages: MISSION_ACK, MISSION_REQUEST_INT,
//! MISSION_CURRENT, MISSION_ITEM_REACHED, and the STATUSTEXT that explains a refusal or reports a
//! mission event.

use crate::link::text::Text;
use crate::mission::{
    MissionEvent, MissionExecutor, MissionLimits, MissionStore, NavItem, PlanKind,
};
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

/// MISSION_REQUEST_INT for item `seq` of an upload of `kind` from `to`.
pub fn request_int(to: Partner, seq: u16, kind: PlanKind) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: to.system_id,
        target_component: to.component_id,
        mission_type: kind.mission_type(),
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

/// The STATUSTEXTs explaining why item `seq` of a plan of `kind` was refused (the second may
/// be empty), with the numbers when it is a depth, altitude or distance limit (at most 50
/// characters each).
pub fn refusal_text(
    kind: PlanKind,
    seq: u16,
    result: MavMissionResult,
    item: Option<&NavItem>,
    limits: &MissionLimits,
) -> [Text; 2] {
    let k = kind.name();
    let none = Text::new();
    if result == MavMissionResult::MAV_MISSION_INVALID_PARAM7 {
        if let Some(up) = item.and_then(NavItem::up_m) {
            if up < -limits.max_depth_m {
                let t = crate::text!(
                    "{} refused: item {} depth {:.1} > {:.1} m",
                    k,
                    seq,
                    -up,
                    limits.max_depth_m
                );
                return [t, none];
            }
            if up > limits.ceiling_m {
                let t = crate::text!(
                    "{} refused: item {} alt {:.1} > {:.1} m",
                    k,
                    seq,
                    up,
                    limits.ceiling_m
                );
                return [t, none];
            }
        }
    }
    if result == MavMissionResult::MAV_MISSION_INVALID {
        if let Some(h) = item.and_then(NavItem::horizontal_enu_m) {
            let d_m = libm::hypotf(h[0], h[1]);
            let first = if d_m >= 10_000.0 {
                crate::text!(
                    "{} refused: item {} is {:.0} km from home",
                    k,
                    seq,
                    d_m / 1e3
                )
            } else {
                crate::text!("{} refused: item {} is {:.0} m from home", k, seq, d_m)
            };
            let second = crate::text!(
                "Farthest allowed: MIS_MAX_DIST {:.0} m",
                limits.max_distance_m
            );
            return [first, second];
        }
    }
    if result == MavMissionResult::MAV_MISSION_UNSUPPORTED {
        if let Some(c) = item.map(|i| i.command) {
            let why = crate::mission::validate::in_flight_effect(c).unwrap_or("unsupported");
            let t = crate::text!("{} refused: item {} cmd {} {}", k, seq, c as u32, why);
            return [t, none];
        }
    }
    [
        crate::text!("{} refused: item {} {}", k, seq, result_name(result)),
        none,
    ]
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
