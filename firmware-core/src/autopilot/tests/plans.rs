//! The aggregate with the geofence and rally plans, guided go-tos and mission safety: uploads
//! over datagrams, the feedback placed where each case needs it, the frames out decoded.

use super::*;
use crate::autopilot::navigator::{RtlPhase, Task};
use crate::link::wire::Frames;

const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;
const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const LAT0: f64 = 38.867;
const LON0: f64 = 121.531;

/// Latitude/longitude * 1e7 of a point `north_m`, `east_m` from the boot home.
fn at_e7(north_m: f32, east_m: f32) -> (i32, i32) {
    let (lat, lon, _) = ap_origin().to_global([east_m, north_m, 0.0]);
    ((lat * 1e7).round() as i32, (lon * 1e7).round() as i32)
}

fn ap_origin() -> GeoOrigin {
    GeoOrigin {
        lat_deg: LAT0,
        lon_deg: LON0,
        alt_amsl_m: 0.0,
    }
}

/// One item of plan type `ty`: `command` at `north_m`, `east_m` (relative altitude `up_m`).
fn item(
    ty: MavMissionType,
    command: MavCmd,
    p1: f32,
    ne: (f32, f32),
    up_m: f32,
) -> MISSION_ITEM_INT_DATA {
    let (x, y) = at_e7(ne.0, ne.1);
    MISSION_ITEM_INT_DATA {
        command,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        param1: p1,
        x,
        y,
        z: up_m,
        target_system: 1,
        target_component: 1,
        autocontinue: 1,
        mission_type: ty,
        ..Default::default()
    }
}

/// Upload `items` of type `ty`; the MISSION_ACK result and everything said on the way.
fn upload_plan(
    ap: &mut Autopilot,
    gcs: &mut Gcs,
    ty: MavMissionType,
    items: &[MISSION_ITEM_INT_DATA],
) -> (MavMissionResult, Vec<MavMessage>) {
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: items.len() as u16,
        target_system: 1,
        target_component: 1,
        mission_type: ty,
        opaque_id: 0,
    });
    gcs.send(ap, ap.vehicle.now_us, &count);
    let mut all = Vec::new();
    loop {
        let out = drain(ap);
        all.extend(out.iter().cloned());
        if let Some(a) = out.iter().find_map(|m| match m {
            MavMessage::MISSION_ACK(a) => Some(a.mavtype),
            _ => None,
        }) {
            return (a, all);
        }
        let Some(seq) = out.iter().find_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) if r.mission_type == ty => Some(r.seq),
            _ => None,
        }) else {
            panic!("neither request nor ACK: {out:?}")
        };
        let it = MISSION_ITEM_INT_DATA {
            seq,
            ..items[seq as usize].clone()
        };
        gcs.send(ap, ap.vehicle.now_us, &MavMessage::MISSION_ITEM_INT(it));
    }
}

/// A 20 m inclusion circle around home.
fn circle_fence(ap: &mut Autopilot, gcs: &mut Gcs) {
    let c = item(
        FENCE,
        MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        20.0,
        (0.0, 0.0),
        0.0,
    );
    let (r, _) = upload_plan(ap, gcs, FENCE, &[c]);
    assert_eq!(r, MavMissionResult::MAV_MISSION_ACCEPTED);
}

/// Deliver `msg` now; every frame queued after it.
fn say(ap: &mut Autopilot, gcs: &mut Gcs, msg: &MavMessage) -> Vec<MavMessage> {
    let now = ap.vehicle.now_us;
    gcs.send(ap, now, msg);
    drain(ap)
}

fn last<T>(out: &[MavMessage], f: impl Fn(&MavMessage) -> Option<T>) -> Option<T> {
    out.iter().rev().find_map(f)
}

/// (present, enabled, healthy) of the SYS_STATUS geofence bit in the last SYS_STATUS.
fn geofence_bits(out: &[MavMessage]) -> (bool, bool, bool) {
    let g = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
    last(out, |m| match m {
        MavMessage::SYS_STATUS(s) => Some((
            s.onboard_control_sensors_present.contains(g),
            s.onboard_control_sensors_enabled.contains(g),
            s.onboard_control_sensors_health.contains(g),
        )),
        _ => None,
    })
    .expect("a SYS_STATUS")
}

#[test]
fn test_disarmed_on_surface_no_fence_geofence_bits_healthy() {
    // GIVEN no fence (MAVProxy printed "fence breach" at every connect before)
    let mut ap = disarmed_on_surface();
    let out = run(&mut ap, &fb_at(FLOAT, 0.0), 1.0);
    // THEN not present, not enabled, healthy; FENCE_STATUS says no breach
    assert_eq!(geofence_bits(&out), (false, false, true));
    let fs = last(&out, |m| match m {
        MavMessage::FENCE_STATUS(f) => Some(f.clone()),
        _ => None,
    })
    .expect("FENCE_STATUS streamed");
    assert_eq!((fs.breach_status, fs.breach_count), (0, 0));
}

#[test]
fn test_armed_hover_leaving_the_fence_returns_and_reports() {
    // GIVEN armed hovering inside a 20 m inclusion circle (FENCE_ACTION RTL by default)
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    circle_fence(&mut ap, &mut gcs);
    let out = run(&mut ap, &fb_at(HOVER, 0.0), 1.0);
    assert_eq!(geofence_bits(&out), (true, true, true));
    // WHEN it is 25 m east
    let out = run(&mut ap, &fb_at([25.0, 0.0, 2.5], 0.0), 1.0);
    // THEN RTL, said, FENCE_STATUS and SYS_STATUS show the breach
    assert_eq!(ap.flight_mode(), FlightMode::Rtl);
    assert_said(&out, |t| t == "Fence breach (boundary): RTL");
    assert_said(&out, |t| t == "Mode RTL: fence breach");
    let fs = last(&out, |m| match m {
        MavMessage::FENCE_STATUS(f) => Some(f.clone()),
        _ => None,
    })
    .unwrap();
    assert_eq!((fs.breach_status, fs.breach_count), (1, 1));
    assert_eq!(fs.breach_type, FenceBreach::FENCE_BREACH_BOUNDARY);
    assert_eq!(geofence_bits(&out), (true, true, false));
    // AND back inside: healthy again, the count kept
    let out = run(&mut ap, &fb_at([5.0, 0.0, 5.0], 0.0), 1.0);
    assert_eq!(geofence_bits(&out), (true, true, true));
    assert_said(&out, |t| t == "Fence: inside again");
}

#[test]
fn test_armed_underwater_depth_limit_surfaces_and_disarm_off_does_nothing() {
    // GIVEN FENCE_DEPTH_MAX 2 m with the surface action, armed 3 m deep
    let mut ap = armed_underwater();
    let mut gcs = Gcs::new();
    ap.set_param(Param::FENCE_DEPTH_MAX, 2.0).unwrap();
    ap.set_param(Param::FENCE_ACTION, 3.0).unwrap();
    let out = run(&mut ap, &fb_at(DEEP, core::f32::consts::PI), 0.5);
    // THEN LAND (to the surface, then disarm)
    assert_eq!(ap.flight_mode(), FlightMode::Land);
    assert_said(&out, |t| {
        t == "Fence breach (FENCE_DEPTH_MAX): surface and disarm"
    });
    // GIVEN the fence disabled by DO_FENCE_ENABLE 0 (MAVProxy's `fence disable`)
    let mut ap = armed_underwater();
    ap.set_param(Param::FENCE_DEPTH_MAX, 2.0).unwrap();
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_FENCE_ENABLE, p7(&[0.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(ap.params().get(Param::FENCE_ENABLE), 0.0);
    let out = run(&mut ap, &fb_at(DEEP, core::f32::consts::PI), 0.5);
    // THEN nothing happens: present, not enabled, healthy
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert_eq!(geofence_bits(&out), (true, false, true));
    let out = gcs.command(&mut ap, MavCmd::MAV_CMD_DO_FENCE_ENABLE, p7(&[2.0]));
    assert_eq!(acks(&out)[0].1, MavResult::MAV_RESULT_DENIED);
}

#[test]
fn test_armed_hover_rtl_goes_to_the_nearest_rally_point_or_home() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    let rp = MavCmd::MAV_CMD_NAV_RALLY_POINT;
    // A rally point 30 m north in the air, one 30 m east 2 m under water.
    let rally = [
        item(RALLY, rp, 0.0, (30.0, 0.0), 3.0),
        item(RALLY, rp, 0.0, (0.0, 30.0), -2.0),
    ];
    let (r, _) = upload_plan(&mut ap, &mut gcs, RALLY, &rally);
    assert_eq!(r, MavMissionResult::MAV_MISSION_ACCEPTED);
    let goal = |ap: &Autopilot| match ap.guidance.task() {
        Task::Rtl { goal_enu_m, .. } => goal_enu_m,
        t => panic!("{t:?}"),
    };
    // Near the underwater one: RTL goes there (across the surface).
    run(&mut ap, &fb_at([25.0, 0.0, 2.5], 0.0), 0.2);
    gcs.command(&mut ap, MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7);
    let g = goal(&ap).expect("a rally point");
    assert!(
        (g[0] - 30.0).abs() < 0.05 && (g[1]).abs() < 0.05 && g[2] == -2.0,
        "{g:?}"
    );
    // Above it at the return altitude: the goal is handed down, under the surface.
    let above = [g[0], g[1], 5.0];
    run(&mut ap, &fb_at(above, 0.0), 1.0);
    assert!(matches!(
        ap.guidance.task(),
        Task::Rtl {
            phase: RtlPhase::Descend,
            ..
        }
    ));
    assert!(setpoint(&ap).position_enu_m[2] < 0.0, "{:?}", setpoint(&ap));
    // Near home: home (None).
    let mut ap = armed_hover();
    upload_plan(&mut ap, &mut gcs, RALLY, &rally);
    gcs.command(&mut ap, MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7);
    assert_eq!(goal(&ap), None);
}

/// MAVProxy's `guided LAT LON ALT`: MISSION_ITEM_INT seq 0, current 2.
fn guided(north_m: f32, east_m: f32, up_m: f32) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        current: 2,
        autocontinue: 0,
        ..item(
            MISSION,
            MavCmd::MAV_CMD_NAV_WAYPOINT,
            0.0,
            (north_m, east_m),
            up_m,
        )
    })
}

fn mission_ack(out: &[MavMessage]) -> Option<MavMissionResult> {
    last(out, |m| match m {
        MavMessage::MISSION_ACK(a) => Some(a.mavtype),
        _ => None,
    })
}

#[test]
fn test_armed_hover_guided_goto_flown_in_hold_or_refused() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    // WHEN a guided target 8 m north, 3 m up
    let out = say(&mut ap, &mut gcs, &guided(8.0, 0.0, 3.0));
    // THEN accepted, HOLD, flying there; nothing stored as a mission
    assert_eq!(
        mission_ack(&out),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    match ap.guidance.task() {
        Task::Goto { target_enu_m, .. } => {
            assert!((target_enu_m[1] - 8.0).abs() < 0.05 && target_enu_m[2] == 3.0)
        }
        t => panic!("{t:?}"),
    }
    assert!(ap.mission().store().is_empty());
    // A target below MIS_MAX_DEPTH: the mission check's result and text.
    let out = say(&mut ap, &mut gcs, &guided(8.0, 0.0, -50.0));
    assert_eq!(
        mission_ack(&out),
        Some(MavMissionResult::MAV_MISSION_INVALID_PARAM7)
    );
    assert_said(&out, |t| {
        t.starts_with("Mission refused: item 0 depth 50.0")
    });
    // Outside the fence: denied.
    circle_fence(&mut ap, &mut gcs);
    let out = say(&mut ap, &mut gcs, &guided(50.0, 0.0, 3.0));
    assert_eq!(
        mission_ack(&out),
        Some(MavMissionResult::MAV_MISSION_DENIED)
    );
    assert_said(&out, |t| t == "Guided denied: target outside the fence");
    // Disarmed: denied.
    let mut ap = disarmed_on_surface();
    let out = say(&mut ap, &mut gcs, &guided(8.0, 0.0, 3.0));
    assert_eq!(
        mission_ack(&out),
        Some(MavMissionResult::MAV_MISSION_DENIED)
    );
    assert_said(&out, |t| t == "Guided denied: not armed");
}

#[test]
fn test_armed_hover_mission_clear_all_in_mission_leaves_for_hold() {
    // GIVEN flying a mission
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    upload(
        &mut ap,
        &mut gcs,
        &[(38.8671, 121.531, 2.5), (38.8672, 121.531, 2.5)],
    );
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 4.0, 4.0]));
    run(&mut ap, &fb_at(HOVER, 0.0), 0.5);
    assert_eq!(ap.flight_mode(), FlightMode::Mission);
    // WHEN MISSION_CLEAR_ALL arrives
    let clear = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    });
    let out = say(&mut ap, &mut gcs, &clear);
    // THEN accepted, HOLD where it is, said
    assert_eq!(
        mission_ack(&out),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert_said(&out, |t| t == "Mode HOLD: mission cleared");
    assert!(ap.is_armed());
    // AND an empty upload (count 0) does the same
    upload(&mut ap, &mut gcs, &[(38.8671, 121.531, 2.5)]);
    gcs.command(&mut ap, MavCmd::MAV_CMD_DO_SET_MODE, p7(&[1.0, 4.0, 4.0]));
    let (r, out) = upload_plan(&mut ap, &mut gcs, MISSION, &[]);
    assert_eq!(r, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_eq!(ap.flight_mode(), FlightMode::Hold);
    assert_said(&out, |t| t == "Mode HOLD: mission cleared");
}

#[test]
fn test_armed_hover_mission_with_disarm_item_refused_old_kept() {
    let mut ap = armed_hover();
    let mut gcs = Gcs::new();
    upload(&mut ap, &mut gcs, &[(38.8671, 121.531, 2.5)]);
    let id = ap.mission().store().opaque_id();
    let items = [
        item(MISSION, MavCmd::MAV_CMD_NAV_WAYPOINT, 0.0, (5.0, 0.0), 2.0),
        MISSION_ITEM_INT_DATA {
            frame: MavFrame::MAV_FRAME_MISSION,
            x: 0,
            y: 0,
            ..item(
                MISSION,
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                0.0,
                (0.0, 0.0),
                0.0,
            )
        },
    ];
    let (r, out) = upload_plan(&mut ap, &mut gcs, MISSION, &items);
    assert_eq!(r, MavMissionResult::MAV_MISSION_UNSUPPORTED);
    assert_said(&out, |t| t == "Mission refused: item 1 cmd 400 disarms");
    assert_eq!(ap.mission().store().opaque_id(), id);
}

/// Every frame queued, raw: (message id, payload).
fn raw_frames(ap: &mut Autopilot) -> Vec<(u32, Vec<u8>)> {
    let mut out = Vec::new();
    let mut buf = [0u8; 280];
    while let Some(n) = ap.poll_transmit(&mut buf) {
        for f in Frames::new(&buf[..n]).flatten() {
            out.push((f.msgid, Vec::from(f.payload)));
        }
    }
    out
}

#[test]
fn test_any_unknown_mission_type_answered_unsupported_at_once() {
    let mut ap = disarmed_on_surface();
    // MISSION_COUNT of mission type 9 (not in common.xml): the dialect cannot parse it.
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 2,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
        opaque_id: 0,
    });
    let mut payload = Vec::from(wire::encode_frame(&count, GCS_SYS, 190, 0).payload());
    payload.resize(5, 0);
    payload[4] = 9;
    let frame = wire::encode_raw(
        MavHeader {
            system_id: GCS_SYS as u32,
            component_id: 190,
            sequence: 1,
        },
        44,
        &payload,
        MavMessage::extra_crc(44),
    );
    ap.handle_datagram(ap.vehicle.now_us, 0, frame.raw_bytes());
    // THEN at once: MISSION_ACK UNSUPPORTED echoing type 9, to the sender
    let acks: Vec<_> = raw_frames(&mut ap)
        .into_iter()
        .filter(|(id, _)| *id == 47)
        .collect();
    assert_eq!(acks.len(), 1, "{acks:?}");
    let p = &acks[0].1;
    assert_eq!(
        &p[..4],
        &[
            GCS_SYS,
            190,
            MavMissionResult::MAV_MISSION_UNSUPPORTED as u8,
            9
        ]
    );
}
