"""Mission safety over real UDP with pymavlink (issue 11 item 5, issue 10 item 6): a mission
cleared in flight leaves MISSION for HOLD and says so; items that would disarm or change mode are
refused at upload; unknown command ids and mission types are answered with MAV_MISSION_UNSUPPORTED
at once; a guided go-to (current = 2) is refused with a reason when it cannot be flown."""

import pytest

from uauv import mission as ml
from uauv.harness import mavlink


def _item(v, north_m, east_m, alt_m):
    home = v.home()
    lat, lon = ml.offset_to_latlon(home[0], home[1], north_m, east_m)
    return ml.waypoint(lat, lon, alt_m)


def _texts_since(v, n0):
    return [t for (_ts, _sev, t) in v.state.statustexts[n0:]]


@pytest.mark.sitl(speedup=20)
def test_clear_all_while_flying_a_mission_leaves_for_hold(vehicle):
    v = vehicle
    items = [ml.takeoff(3.0, *v.home()), _item(v, 20.0, 0.0, 3.0), ml.land()]
    v.upload_mission_ok(items)
    v.wait_armable(30.0)
    v.arm()
    v.mission_start()
    v.wait_waypoint(0, 30.0)
    v.wait_until(lambda: v.state.local_ned_m[0] > 3.0, 30.0, "on the way north")
    # WHEN the mission is cleared in flight
    n0 = len(v.state.statustexts)
    assert v.clear_mission() == mavlink.MAV_MISSION_ACCEPTED
    # THEN HOLD, said, armed, the vehicle stops and stays near where it was
    v.wait_mode("HOLD", 5.0)
    v.wait_statustext("Mode HOLD: mission cleared", 3.0, since_s=0.0)
    assert any(t == "Mode HOLD: mission cleared" for t in _texts_since(v, n0))
    v.wait_time(3.0)
    north = v.state.local_ned_m[0]
    v.wait_time(3.0)
    assert abs(v.state.local_ned_m[0] - north) < 0.3, "still moving in HOLD"
    assert v.armed and 2.5 <= v.rel_alt_m <= 3.5, v.summary()
    assert v.state.mission_total == 65535, "MISSION_CURRENT.total %s after the clear" % v.state.mission_total


@pytest.mark.parametrize("command,effect", [
    (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, "disarms"),
    (mavlink.MAV_CMD_DO_FLIGHTTERMINATION, "disarms"),
    (mavlink.MAV_CMD_DO_PARACHUTE, "disarms"),
    (mavlink.MAV_CMD_DO_SET_MODE, "changes mode"),
    (mavlink.MAV_CMD_DO_PAUSE_CONTINUE, "changes mode"),
    (mavlink.MAV_CMD_DO_REPOSITION, "changes mode"),
])
def test_items_that_disarm_or_change_mode_refused_at_upload(module_vehicle, command, effect):
    v = module_vehicle
    old = [_item(v, 3.0, 0.0, 2.0)]
    v.upload_mission_ok(old)
    bad = [_item(v, 2.0, 0.0, 2.0), ml.Item(command, ml.FRAME_MISSION, (0.0, 0.0, 0.0, 0.0)), _item(v, 4.0, 0.0, 2.0)]
    n0 = len(v.state.statustexts)
    r = v.upload_mission(bad)
    assert r == mavlink.MAV_MISSION_UNSUPPORTED, ml.ack_name(r)
    v.wait_time(0.3)
    want = "Mission refused: item 1 cmd %d %s" % (command, effect)
    assert want in _texts_since(v, n0), _texts_since(v, n0)
    got = v.download_mission()
    assert len(got) == 1 and got[0].same_as(old[0]), "the old mission was not kept"


def _first_answer(v, types, timeout_s=5.0):
    return ml._recv(v.conn, types, timeout_s)


def test_unknown_command_id_ends_the_upload_at_once(module_vehicle):
    v = module_vehicle
    old = [_item(v, 3.0, 0.0, 2.0)]
    v.upload_mission_ok(old)
    ts, tc = v.conn.target_system, v.conn.target_component
    with v._lock:
        ml.drain(v.conn)
        v.conn.mav.mission_count_send(ts, tc, 2, mavlink.MAV_MISSION_TYPE_MISSION)
        req = _first_answer(v, ["MISSION_REQUEST_INT"])
        assert req is not None and req.seq == 0
        v.conn.mav.send(old[0].encode(ts, tc, 0))
        req = _first_answer(v, ["MISSION_REQUEST_INT"])
        assert req is not None and req.seq == 1
        # Command 54321: not in common.xml (the vehicle's dialect cannot even parse the frame).
        v.conn.mav.mission_item_int_send(ts, tc, 1, ml.FRAME_MISSION, 54321, 0, 1, 0, 0, 0, 0, 0, 0, 0,
                                         mavlink.MAV_MISSION_TYPE_MISSION)
        # The next answer is the refusal, not a repeated request or the timeout's CANCELLED.
        ans = _first_answer(v, ["MISSION_ACK", "MISSION_REQUEST_INT", "MISSION_REQUEST"])
    assert ans is not None and ans.get_type() == "MISSION_ACK", ans
    assert ans.type == mavlink.MAV_MISSION_UNSUPPORTED, ml.ack_name(ans.type)
    v.wait_statustext("Mission refused: item 1 command 54321 unknown", 3.0, since_s=0.0)
    got = v.download_mission()
    assert len(got) == 1 and got[0].same_as(old[0])


def test_unknown_mission_type_answered_unsupported_at_once(module_vehicle):
    v = module_vehicle
    ts, tc = v.conn.target_system, v.conn.target_component
    for send in (lambda: v.conn.mav.mission_count_send(ts, tc, 3, 7),
                 lambda: v.conn.mav.mission_request_list_send(ts, tc, 7),
                 lambda: v.conn.mav.mission_clear_all_send(ts, tc, 7)):
        with v._lock:
            ml.drain(v.conn)
            send()
            ack = _first_answer(v, ["MISSION_ACK", "MISSION_REQUEST_INT", "MISSION_COUNT"])
        assert ack is not None and ack.get_type() == "MISSION_ACK", ack
        assert (ack.type, ack.mission_type) == (mavlink.MAV_MISSION_UNSUPPORTED, 7), ack
        assert (ack.target_system, ack.target_component) == (255, mavlink.MAV_COMP_ID_MISSIONPLANNER)


def _guided(v, north_m, east_m, alt_m):
    home = v.home()
    lat, lon = ml.offset_to_latlon(home[0], home[1], north_m, east_m)
    with v._lock:
        ml.drain(v.conn)
        v.conn.mav.mission_item_int_send(v.conn.target_system, v.conn.target_component, 0,
                                         ml.FRAME_GLOBAL_RELATIVE_ALT_INT, ml.NAV_WAYPOINT, 2, 0, 0, 0, 0, 0,
                                         int(lat * 1e7), int(lon * 1e7), alt_m)
        return _first_answer(v, ["MISSION_ACK"])


def test_guided_goto_refused_with_a_reason_when_it_cannot_be_flown(module_vehicle):
    v = module_vehicle
    n0 = len(v.state.statustexts)
    ack = _guided(v, 5.0, 0.0, 3.0)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_DENIED, ack
    v.wait_time(0.3)
    assert "Guided denied: not armed" in _texts_since(v, n0)
    depth_limit = v.get_param("MIS_MAX_DEPTH")
    ack = _guided(v, 5.0, 0.0, -(depth_limit + 2.0))
    assert ack is not None and ack.type == mavlink.MAV_MISSION_INVALID_PARAM7, ack
    assert v.mode != "MISSION" and not v.armed
