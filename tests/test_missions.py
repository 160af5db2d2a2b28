"""Mission protocol over real UDP with pymavlink: upload/download round trip, clear, set current,
and every refusal path (each leaves the previous mission in place). Geofence and rally plans are
in test_fence.py, real .plan files in test_plans.py."""

import pytest

import fw_table
from uauv import mission as ml
from uauv.harness import mavlink


def _mission_a(v):
    """A mission using every executed item kind and every accepted frame family."""
    home = v.home()
    lat1, lon1 = ml.offset_to_latlon(home[0], home[1], 5.0, 0.0)
    lat2, lon2 = ml.offset_to_latlon(home[0], home[1], 8.0, 2.0)
    lat3, lon3 = ml.offset_to_latlon(home[0], home[1], 10.0, -1.0)
    items = [
        ml.takeoff(2.5, home[0], home[1]),
        ml.waypoint(lat1, lon1, 2.5, hold_s=1.0, accept_radius_m=0.5),
        ml.change_speed(0.8),
        # MAV_FRAME_GLOBAL_INT: altitude AMSL; home is on the surface at AMSL 0 -> 2 m deep.
        ml.Item(ml.NAV_WAYPOINT, ml.FRAME_GLOBAL_INT, (0.0, 0.5, 0.0, float("nan")), lat2, lon2,
                (v.state.home[2] if v.state.home else 0.0) - 2.0),
        ml.loiter_time(lat3, lon3, -1.5, 2.0),
        ml.Item(ml.NAV_DELAY, ml.FRAME_MISSION, (1.0, -1.0, -1.0, -1.0)),
        ml.Item(ml.DO_JUMP, ml.FRAME_MISSION, (1.0, 1.0, 0.0, 0.0)),
        # MAV_FRAME_LOCAL_NED: x, y are metres * 1e4 in MISSION_ITEM_INT, z down.
        ml.Item(ml.NAV_WAYPOINT, mavlink.MAV_FRAME_LOCAL_NED, (0.0, 0.5, 0.0, float("nan")),
                3.0e4, 1.0e4, -2.0),
        ml.rtl(),
    ]
    return items


def _mission_b(v):
    home = v.home()
    lat, lon = ml.offset_to_latlon(home[0], home[1], 3.0, 3.0)
    return [ml.waypoint(lat, lon, -1.0), ml.land(lat, lon)]


def _same(a, b):
    assert len(a) == len(b), "downloaded %d items, uploaded %d" % (len(b), len(a))
    for i, (x, y) in enumerate(zip(a, b)):
        assert x.same_as(y), "item %d differs:\n  sent %r\n  got  %r" % (i, x, y)


def test_upload_download_round_trip(module_vehicle):
    v = module_vehicle
    items = _mission_a(v)
    assert v.upload_mission(items) == mavlink.MAV_MISSION_ACCEPTED
    _same(items, v.download_mission())
    # Replacing it works too, and the count follows.
    b = _mission_b(v)
    assert v.upload_mission(b) == mavlink.MAV_MISSION_ACCEPTED
    _same(b, v.download_mission())


def test_clear_all_empties_the_mission(module_vehicle):
    v = module_vehicle
    v.upload_mission_ok(_mission_b(v))
    assert v.clear_mission() == mavlink.MAV_MISSION_ACCEPTED
    assert v.download_mission() == []


def test_set_current_moves_the_sequencer(module_vehicle):
    v = module_vehicle
    v.upload_mission_ok(_mission_a(v))
    with v._lock:
        v.conn.mav.mission_set_current_send(v.conn.target_system, v.conn.target_component, 3)
    v.wait_until(lambda: v.state.mission_seq == 3, 3.0, "MISSION_CURRENT.seq == 3")
    assert v.state.mission_total in (None, len(_mission_a(v)))


def _depth_limit_row():
    rows = [r for r in fw_table.read_table() if "DEPTH" in r.name and r.kind == "real"
            and ("MAX" in r.name or "LIM" in r.name)]
    if not rows:
        pytest.fail("no depth-limit parameter (name with DEPTH and MAX/LIM) in the firmware table")
    return rows[0]


def _ceiling_row():
    rows = [r for r in fw_table.read_table() if r.kind == "real" and
            ("CEIL" in r.name or ("ALT" in r.name and "MAX" in r.name))]
    if not rows:
        pytest.fail("no ceiling parameter (name with CEIL or ALT+MAX) in the firmware table")
    return rows[0]


def _refusal_cases(v):
    home = v.home()
    lat, lon = ml.offset_to_latlon(home[0], home[1], 4.0, 0.0)
    depth_limit = v.get_param(_depth_limit_row().name)
    ceiling = v.get_param(_ceiling_row().name)
    return {
        "latitude_out_of_range": ([ml.waypoint(91.0, lon, 2.0)], mavlink.MAV_MISSION_INVALID_PARAM5_X),
        "longitude_out_of_range": ([ml.waypoint(lat, 181.0, 2.0)], mavlink.MAV_MISSION_INVALID_PARAM6_Y),
        "depth_beyond_limit": ([ml.waypoint(lat, lon, -(depth_limit + 1.0))], mavlink.MAV_MISSION_INVALID_PARAM7),
        "above_ceiling": ([ml.waypoint(lat, lon, ceiling + 1.0)], mavlink.MAV_MISSION_INVALID_PARAM7),
        "unsupported_frame": ([ml.Item(ml.NAV_WAYPOINT, mavlink.MAV_FRAME_BODY_FRD, (0, 0, 0, 0), 0, 0, 1.0)],
                              mavlink.MAV_MISSION_UNSUPPORTED_FRAME),
        # A good item after a bad one: the whole mission is refused, not the prefix kept.
        "bad_item_last": ([ml.waypoint(lat, lon, 1.0), ml.waypoint(lat, lon, -(depth_limit + 5.0))],
                          mavlink.MAV_MISSION_INVALID_PARAM7),
    }


@pytest.mark.parametrize("case", ["latitude_out_of_range", "longitude_out_of_range", "depth_beyond_limit",
                                  "above_ceiling", "unsupported_frame", "bad_item_last"])
def test_invalid_mission_refused_and_old_kept(module_vehicle, case):
    v = module_vehicle
    old = _mission_a(v)
    v.upload_mission_ok(old)
    items, expected = _refusal_cases(v)[case]
    r = v.upload_mission(items)
    assert r == expected, "%s: MISSION_ACK %s, expected %s" % (case, ml.ack_name(r), ml.ack_name(expected))
    _same(old, v.download_mission())


def test_too_many_items_refused_with_no_space(module_vehicle):
    v = module_vehicle
    old = _mission_b(v)
    v.upload_mission_ok(old)
    with v._lock:
        v.conn.mav.mission_count_send(v.conn.target_system, v.conn.target_component, 60000,
                                      mavlink.MAV_MISSION_TYPE_MISSION)
        ack = ml._recv(v.conn, ["MISSION_ACK", "MISSION_REQUEST_INT", "MISSION_REQUEST"], 3.0)
    assert ack is not None, "no answer to MISSION_COUNT(60000)"
    assert ack.get_type() == "MISSION_ACK" and ack.type == mavlink.MAV_MISSION_NO_SPACE, \
        "expected MISSION_ACK NO_SPACE, got %s" % ack
    _same(old, v.download_mission())


def test_bad_sequence_refused(module_vehicle):
    v = module_vehicle
    old = _mission_b(v)
    v.upload_mission_ok(old)
    new = _mission_a(v)
    ts, tc = v.conn.target_system, v.conn.target_component
    with v._lock:
        v.conn.mav.mission_count_send(ts, tc, len(new), mavlink.MAV_MISSION_TYPE_MISSION)
        req = ml._recv(v.conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST"], 3.0)
        assert req is not None and req.seq == 0, "vehicle did not request item 0: %s" % req
        # Answer with an item the vehicle did not ask for and that does not exist.
        v.conn.mav.send(new[0].encode(ts, tc, len(new) + 5))
        ack = ml._recv(v.conn, ["MISSION_ACK"], 3.0)
    assert ack is not None, "no MISSION_ACK after an out-of-sequence item"
    assert ack.type == mavlink.MAV_MISSION_INVALID_SEQUENCE, "MISSION_ACK %s" % ml.ack_name(ack.type)
    _same(old, v.download_mission())


def test_abandoned_upload_keeps_old_mission(module_vehicle):
    """A ground station that sends MISSION_COUNT and then goes quiet loses nothing."""
    v = module_vehicle
    old = _mission_b(v)
    v.upload_mission_ok(old)
    with v._lock:
        v.conn.mav.mission_count_send(v.conn.target_system, v.conn.target_component, 4,
                                      mavlink.MAV_MISSION_TYPE_MISSION)
    v.wait_time(8.0)  # well past any sane protocol timeout, in simulated time
    _same(old, v.download_mission())
