//! The protocol with the geofence and rally plan types, guided go-tos (current = 2), frames
//! the dialect cannot parse, and the refusal texts: each upload validated whole, each refusal
//! keeping every stored plan.

use super::*;
use crate::link::mission_raw::RawItem;
use crate::mission::Notice;

const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;

fn typed_item_msg(seq: u16, it: &MissionItem, ty: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        mission_type: ty,
        ..to_item_int(it, seq, 1, 1, false)
    })
}

fn request_typed(seq: u16, ty: MavMissionType) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: 1,
        target_component: 1,
        mission_type: ty,
    })
}

/// Upload `items` as plan type `ty`, answering every request; the final replies.
fn upload_typed(v: &mut Vehicle, items: &[MissionItem], ty: MavMissionType) -> Vec<MavMessage> {
    let mut r = v.send(GCS, count_msg(items.len() as u16, ty));
    loop {
        let req = r.iter().find_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(q) => Some((q.seq, q.mission_type)),
            _ => None,
        });
        let Some((seq, t)) = req else { return r };
        assert_eq!(t, ty, "requests carry the plan's type");
        r = v.send(GCS, typed_item_msg(seq, &items[seq as usize], ty));
    }
}

/// Download plan type `ty` as MAVProxy does (REQUEST_LIST, then REQUEST_INT each).
fn download_typed(v: &mut Vehicle, ty: MavMissionType) -> Vec<MissionItem> {
    let r = v.send(GCS, request_list_msg(ty));
    let MavMessage::MISSION_COUNT(c) = &r[0] else {
        panic!("{r:?}")
    };
    assert_eq!(c.mission_type, ty);
    (0..c.count)
        .map(|seq| {
            let r = v.send(GCS, request_typed(seq, ty));
            let MavMessage::MISSION_ITEM_INT(i) = &r[0] else {
                panic!("{r:?}")
            };
            assert_eq!((i.seq, i.mission_type), (seq, ty));
            mission_item::from_item_int(i)
        })
        .collect()
}

/// A fence item at `dn_m`, `de_m` from home (frame GLOBAL with z 0, as MAVProxy and MAVSDK).
fn fence_item(command: MavCmd, param1: f32, dn_m: f32, de_m: f32) -> MissionItem {
    let (lat, lon, _) = HOME.to_global([de_m, dn_m, 0.0]);
    MissionItem {
        command,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        param1,
        z: 0.0,
        autocontinue: 0,
        ..waypoint_relative(lat, lon, 0.0)
    }
}

/// A 40 m square inclusion polygon around home and a 5 m exclusion circle, as MAVSDK's
/// Geofence plugin sends them.
fn square_fence() -> Vec<MissionItem> {
    let v = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
    let mut items: Vec<MissionItem> = [(20.0, -20.0), (20.0, 20.0), (-20.0, 20.0), (-20.0, -20.0)]
        .iter()
        .map(|&(n, e)| fence_item(v, 4.0, n, e))
        .collect();
    items.push(fence_item(
        MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
        5.0,
        10.0,
        10.0,
    ));
    items
}

fn rally_item(dn_m: f32, de_m: f32, up_m: f32) -> MissionItem {
    MissionItem {
        command: MavCmd::MAV_CMD_NAV_RALLY_POINT,
        ..wp(dn_m, de_m, up_m)
    }
}

/// A vehicle with the dive mission, the square fence and two rally points.
fn vehicle_with_plans() -> (Vehicle, Vec<MissionItem>, u32) {
    let (mut v, items, id) = vehicle_with_mission();
    let r = upload_typed(&mut v, &square_fence(), FENCE);
    assert_eq!(ack_of(&r).map(|a| (a.0, a.1)), Some((ACCEPTED, FENCE)));
    let rally = [rally_item(10.0, 0.0, 3.0), rally_item(0.0, 10.0, -2.0)];
    let r = upload_typed(&mut v, &rally, RALLY);
    assert_eq!(ack_of(&r).map(|a| (a.0, a.1)), Some((ACCEPTED, RALLY)));
    (v, items, id)
}

const ACCEPTED: MavMissionResult = MavMissionResult::MAV_MISSION_ACCEPTED;

#[test]
fn test_idle_fence_and_rally_upload_download_round_trip_mission_kept() {
    let (mut v, items, id) = vehicle_with_plans();
    let fence = download_typed(&mut v, FENCE);
    assert_eq!(fence.len(), 5);
    for (a, b) in fence.iter().zip(square_fence().iter()) {
        assert!(same_bits(a, b), "{a:?} != {b:?}");
    }
    assert_eq!(download_typed(&mut v, RALLY).len(), 2);
    assert_ne!(v.svc.fence().opaque_id(), 0);
    // The mission is a separate plan: untouched.
    assert_old_kept(&v, &items, id);
    // Decoded into local ENU: the circle's centre 10 m north, 10 m east.
    let c = v
        .svc
        .fence()
        .get(4)
        .unwrap()
        .nav
        .horizontal_enu_m()
        .unwrap();
    assert!(
        (c[0] - 10.0).abs() < 0.01 && (c[1] - 10.0).abs() < 0.01,
        "{c:?}"
    );
}

#[test]
fn test_idle_bad_fence_refused_old_fence_and_mission_kept() {
    let (mut v, items, id) = vehicle_with_plans();
    let fence_id = v.svc.fence().opaque_id();
    // A polygon announced with 4 vertices, cut after 3 (a circle follows).
    let mut short = square_fence();
    short.remove(3);
    let r = upload_typed(&mut v, &short, FENCE);
    assert_eq!(
        ack_of(&r),
        Some((MavMissionResult::MAV_MISSION_INVALID_PARAM1, FENCE, 0))
    );
    assert_eq!(texts_of(&r), ["Fence refused: item 3 bad param1"]);
    // A fence return point (MAVProxy's addreturnpoint): refused, RTL uses rally points.
    let ret = [fence_item(
        MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT,
        0.0,
        1.0,
        1.0,
    )];
    let r = upload_typed(&mut v, &ret, FENCE);
    assert_eq!(
        ack_of(&r).map(|a| a.0),
        Some(MavMissionResult::MAV_MISSION_UNSUPPORTED)
    );
    assert_eq!(texts_of(&r), ["Fence refused: item 0 cmd 5000 unsupported"]);
    // More than the store holds.
    let r = v.send(GCS, count_msg(65, FENCE));
    assert_eq!(
        ack_of(&r).map(|a| a.0),
        Some(MavMissionResult::MAV_MISSION_NO_SPACE)
    );
    assert_eq!(texts_of(&r), ["Fence refused: 65 items, room for 64"]);
    assert_eq!(v.svc.fence().opaque_id(), fence_id);
    assert_eq!(v.svc.fence().len(), 5);
    assert_old_kept(&v, &items, id);
}

#[test]
fn test_idle_rally_point_refusals() {
    let (mut v, _, _) = vehicle_with_plans();
    let before = v.svc.rally().opaque_id();
    // A waypoint is no rally point; a rally point below MIS_MAX_DEPTH is out of reach.
    for (bad, result, text) in [
        (
            wp(1.0, 1.0, 1.0),
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            "Rally refused: item 0 cmd 16 unsupported",
        ),
        (
            rally_item(1.0, 1.0, -7.0),
            MavMissionResult::MAV_MISSION_INVALID_PARAM7,
            "Rally refused: item 0 depth 7.0 > 6.0 m",
        ),
    ] {
        let r = upload_typed(&mut v, &[bad], RALLY);
        assert_eq!(ack_of(&r).map(|a| a.0), Some(result));
        assert_eq!(texts_of(&r), [text]);
    }
    assert_eq!(v.svc.rally().opaque_id(), before);
}

#[test]
fn test_idle_clear_one_type_or_all() {
    let (mut v, items, id) = vehicle_with_plans();
    assert_eq!(v.acked(GCS, clear_all_msg(FENCE)), (ACCEPTED, FENCE, 0));
    assert!(v.svc.fence().is_empty());
    assert_eq!(v.svc.rally().len(), 2);
    assert_old_kept(&v, &items, id);
    let all = MavMissionType::MAV_MISSION_TYPE_ALL;
    assert_eq!(v.acked(GCS, clear_all_msg(all)), (ACCEPTED, all, 0));
    assert!(v.svc.rally().is_empty() && v.svc.store().is_empty());
    assert_eq!(v.svc.take_notice(), Some(Notice::MissionCleared));
}

#[test]
fn test_receiving_item_of_another_type_ends_the_upload() {
    let (mut v, items, id) = vehicle_with_mission();
    let r = v.send(GCS, count_msg(2, MISSION));
    assert_eq!(requested(&r), Some(0));
    let r = v.send(GCS, typed_item_msg(0, &square_fence()[0], FENCE));
    assert_eq!(
        ack_of(&r),
        Some((MavMissionResult::MAV_MISSION_ERROR, MISSION, 0))
    );
    assert_eq!(texts_of(&r), ["Mission refused: got a Fence item"]);
    assert_old_kept(&v, &items, id);
}

#[test]
fn test_idle_far_item_refused_with_distance_and_limit() {
    // 9 800 km from home (2 000 km north, 9 594 km west), as a plan made elsewhere.
    let far = wp(2_000_000.0, -9_593_748.0, 2.0);
    let (res, _) = refused_with_text(&[wp(1.0, 1.0, 1.0), far]);
    assert_eq!(res, MavMissionResult::MAV_MISSION_INVALID);
    let (mut v, _, _) = vehicle_with_mission();
    let r = upload(&mut v, GCS, &[far]);
    assert_eq!(
        texts_of(&r),
        [
            "Mission refused: item 0 is 9800 km from home",
            "Farthest allowed: MIS_MAX_DIST 1000 m"
        ]
    );
    // Near: metres.
    let r = upload(&mut v, GCS, &[wp(1_500.0, 0.0, 2.0)]);
    assert_eq!(
        texts_of(&r)[0],
        "Mission refused: item 0 is 1500 m from home"
    );
    // Latitudes out of their range still name the field.
    let bad_lat = MissionItem {
        x: 950_000_000,
        ..wp(0.0, 0.0, 2.0)
    };
    let r = upload(&mut v, GCS, &[bad_lat]);
    assert_eq!(texts_of(&r), ["Mission refused: item 0 x/lat out of range"]);
}

#[test]
fn test_idle_items_that_disarm_or_change_mode_refused_at_upload() {
    for (cmd, what) in [
        (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, "400 disarms"),
        (MavCmd::MAV_CMD_DO_SET_MODE, "176 changes mode"),
        (MavCmd::MAV_CMD_DO_FLIGHTTERMINATION, "185 disarms"),
    ] {
        let bad = dive_mission_with(|m| m.insert(2, command_item(cmd, [0.0; 4])));
        let (res, text) = refused_with_text(&bad);
        assert_eq!(res, MavMissionResult::MAV_MISSION_UNSUPPORTED);
        assert_eq!(text, std::format!("Mission refused: item 2 cmd {what}"));
    }
}

#[test]
fn test_idle_guided_goto_handed_on_not_stored() {
    let (mut v, items, id) = vehicle_with_mission();
    // MAVProxy's `guided LAT LON ALT`: seq 0, current 2, NAV_WAYPOINT, relative altitude.
    let target = wp(8.0, 3.0, 2.5);
    let guided = MavMessage::MISSION_ITEM_INT(to_item_int(&target, 0, 1, 1, false));
    let MavMessage::MISSION_ITEM_INT(mut m) = guided else {
        unreachable!()
    };
    m.current = 2;
    let r = v.send(GCS, MavMessage::MISSION_ITEM_INT(m.clone()));
    assert!(
        r.is_empty(),
        "the autopilot answers once it has decided: {r:?}"
    );
    let Some(Notice::Guided(g)) = v.svc.take_notice() else {
        panic!("no guided notice")
    };
    assert_eq!(g.to, Partner::of(&GCS));
    let p = g.item.position_enu_m().unwrap();
    assert!((p[0] - 3.0).abs() < 0.01 && (p[1] - 8.0).abs() < 0.01 && p[2] == 2.5);
    assert_old_kept(&v, &items, id);
    // Not a waypoint: refused at once.
    m.command = MavCmd::MAV_CMD_NAV_LAND;
    assert_eq!(
        v.ack_result(GCS, MavMessage::MISSION_ITEM_INT(m.clone())),
        MavMissionResult::MAV_MISSION_UNSUPPORTED
    );
    // current = 3 (ArduPilot's altitude change): refused at once.
    m.command = MavCmd::MAV_CMD_NAV_WAYPOINT;
    m.current = 3;
    assert_eq!(
        v.ack_result(GCS, MavMessage::MISSION_ITEM_INT(m)),
        MavMissionResult::MAV_MISSION_UNSUPPORTED
    );
    assert_old_kept(&v, &items, id);
}

/// `raw` handled from the ground station: the replies, and the type byte to echo.
fn send_raw(v: &mut Vehicle, raw: RawMission) -> (Vec<MavMessage>, Option<u8>) {
    let mut out = Vec::new();
    let echo = v
        .svc
        .handle_raw(Partner::of(&GCS), &raw, &mut |m| out.push(m));
    (out, echo)
}

fn raw(msgid: u32, mission_type: u8, item: Option<RawItem>) -> RawMission {
    RawMission {
        msgid,
        target_system: 1,
        target_component: 1,
        mission_type,
        item,
    }
}

#[test]
fn test_idle_unknown_type_or_command_answered_at_once() {
    let (mut v, items, id) = vehicle_with_mission();
    // MISSION_COUNT of mission type 7: the caller echoes 7 in MISSION_ACK UNSUPPORTED.
    assert_eq!(send_raw(&mut v, raw(44, 7, None)), (std::vec![], Some(7)));
    // A MISSION_ACK of an unknown type needs no answer.
    assert_eq!(send_raw(&mut v, raw(47, 7, None)), (std::vec![], None));
    // During an upload, an item with a command the dialect lacks ends it: UNSUPPORTED.
    let r = v.send(GCS, count_msg(3, MISSION));
    assert_eq!(requested(&r), Some(0));
    v.send(GCS, item_msg(0, &items[0]));
    let unknown = RawItem {
        seq: 1,
        command: 54_321,
        frame: 6,
        current: 0,
    };
    let (r, echo) = send_raw(&mut v, raw(73, 0, Some(unknown)));
    assert_eq!(echo, None);
    assert_eq!(
        ack_of(&r),
        Some((MavMissionResult::MAV_MISSION_UNSUPPORTED, MISSION, 0))
    );
    assert_eq!(
        texts_of(&r),
        ["Mission refused: item 1 command 54321 unknown"]
    );
    assert_old_kept(&v, &items, id);
    // A known command in an unknown frame: UNSUPPORTED_FRAME, also without an upload.
    let odd_frame = RawItem {
        command: 16,
        frame: 200,
        ..unknown
    };
    let (r, _) = send_raw(&mut v, raw(73, 1, Some(odd_frame)));
    assert_eq!(
        ack_of(&r),
        Some((MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME, FENCE, 0))
    );
    assert_eq!(texts_of(&r), ["Fence refused: item 1 frame 200 unknown"]);
    assert_old_kept(&v, &items, id);
}
