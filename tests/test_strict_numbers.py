"""Strict numbers over real UDP with pymavlink (issue 11 item 3): +-Inf is never "not set", and
ACCEPTED means carried out; a refusal is DENIED (or UNSUPPORTED) with a STATUSTEXT WARNING saying
why, and changes nothing.

This samples the firmware's table, which the unit test
`firmware-core/src/autopilot/tests/strict_numbers.rs` runs in full (every supported command x
NaN, +-Inf, +-1e38, +-0, a denormal in every parameter it reads, COMMAND_LONG and COMMAND_INT):
here the same special values travel as real float32 on the wire, through pymavlink's packing.
"""

import pytest

from uauv.harness import mavlink

NAN = float("nan")
INF = float("inf")
DENORMAL = 1e-40
DENIED = mavlink.MAV_RESULT_DENIED
ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
C = mavlink


def _nan7(**set_):
    """Seven NaN parameters with some set: _nan7(p1=1, p7=INF)."""
    p = [NAN] * 7
    for k, v in set_.items():
        p[int(k[1:]) - 1] = v
    return p


def _warnings_since(v, n0):
    return [t for (_ts, sev, t) in v.state.statustexts[n0:] if sev == mavlink.MAV_SEVERITY_WARNING]


def _refused(v, result, send, why_part):
    """Send with `send()`; the result must be `result`, a WARNING containing `why_part` must
    follow, and the vehicle's mode and armed state must not change."""
    mode, armed = v.mode, v.armed
    n0 = len(v.state.statustexts)
    r = send()
    assert r == result, "-> %s, expected %s" % (mavlink.enums["MAV_RESULT"][r].name,
                                               mavlink.enums["MAV_RESULT"][result].name)
    v.wait_until(lambda: any(why_part in t for t in _warnings_since(v, n0)), 3.0,
                 "a STATUSTEXT WARNING containing %r" % why_part)
    v.wait_time(0.3)
    assert (v.mode, v.armed) == (mode, armed), "a refused command changed the mode or arming"


# (name, command, parameters, result, part of the STATUSTEXT) -- disarmed, floating at home.
LONG_REFUSALS = [
    ("takeoff p7 +inf", C.MAV_CMD_NAV_TAKEOFF, _nan7(p7=INF), DENIED, "param7 inf not a number"),
    ("takeoff p7 -inf", C.MAV_CMD_NAV_TAKEOFF, _nan7(p7=-INF), DENIED, "param7 -inf not a number"),
    ("takeoff p7 1e38", C.MAV_CMD_NAV_TAKEOFF, _nan7(p7=1e38), DENIED, "above MIS_CEILING"),
    ("takeoff p7 0", C.MAV_CMD_NAV_TAKEOFF, _nan7(p7=0.0), DENIED, "below 0.5 m"),
    ("takeoff p7 -0", C.MAV_CMD_NAV_TAKEOFF, _nan7(p7=-0.0), DENIED, "below 0.5 m"),
    ("takeoff p7 denormal", C.MAV_CMD_NAV_TAKEOFF, _nan7(p7=DENORMAL), DENIED, "below 0.5 m"),
    ("change speed +inf", C.MAV_CMD_DO_CHANGE_SPEED, _nan7(p1=1, p2=INF), DENIED, "param2 inf"),
    ("change speed 1e38", C.MAV_CMD_DO_CHANGE_SPEED, _nan7(p1=1, p2=1e38), DENIED, "m/s not in"),
    ("change speed denormal", C.MAV_CMD_DO_CHANGE_SPEED, _nan7(p1=1, p2=DENORMAL), DENIED, "m/s not in"),
    ("set mission current +inf", C.MAV_CMD_DO_SET_MISSION_CURRENT, _nan7(p1=INF), DENIED, "param1 inf"),
    ("pause/continue NaN", C.MAV_CMD_DO_PAUSE_CONTINUE, _nan7(), DENIED, "param1 must be 0 or 1"),
    ("arm p1 denormal", C.MAV_CMD_COMPONENT_ARM_DISARM, _nan7(p1=DENORMAL), DENIED, "param1 must be 0 or 1"),
    ("arm p2 -inf", C.MAV_CMD_COMPONENT_ARM_DISARM, _nan7(p1=1, p2=-INF), DENIED, "param2 -inf"),
    ("mode p2 1e38", C.MAV_CMD_DO_SET_MODE, _nan7(p1=1, p2=1e38, p3=0), DENIED, "not supported"),
    ("interval 1e38 us", C.MAV_CMD_SET_MESSAGE_INTERVAL, _nan7(p1=30, p2=1e38), DENIED, "us above"),
    ("interval NaN", C.MAV_CMD_SET_MESSAGE_INTERVAL, _nan7(p1=30), DENIED, "invalid"),
    ("set home latitude +inf", C.MAV_CMD_DO_SET_HOME, _nan7(p1=0, p5=INF, p6=121.531), DENIED, "param5 inf"),
    ("set home latitude alone", C.MAV_CMD_DO_SET_HOME, _nan7(p1=0, p5=38.867), DENIED,
     "only one of latitude/longitude"),
    ("inject instance denormal", C.MAV_CMD_INJECT_FAILURE, _nan7(p1=101, p2=1, p3=DENORMAL), DENIED,
     "not a whole number"),
    ("reposition disarmed", C.MAV_CMD_DO_REPOSITION, _nan7(p5=38.867, p6=121.531), DENIED, "not armed"),
]


@pytest.mark.parametrize("case", LONG_REFUSALS, ids=[c[0] for c in LONG_REFUSALS])
def test_command_long_special_values_refused_with_reason(module_vehicle, case):
    v = module_vehicle
    _name, cmd, params, result, why = case
    _refused(v, result, lambda: v.command_long(cmd, *params), why)


# COMMAND_INT: x/y are integers, so the special floats go into params 1-4 and z.
INT_REFUSALS = [
    ("takeoff z +inf", C.MAV_CMD_NAV_TAKEOFF, dict(z=INF), DENIED, "param7 inf not a number"),
    ("takeoff z denormal", C.MAV_CMD_NAV_TAKEOFF, dict(z=DENORMAL), DENIED, "below 0.5 m"),
    ("mission current -inf", C.MAV_CMD_DO_SET_MISSION_CURRENT, dict(p1=-INF), DENIED, "param1 -inf"),
    ("interval -inf", C.MAV_CMD_SET_MESSAGE_INTERVAL, dict(p1=30, p2=-INF), DENIED, "param2 -inf"),
    ("request message 1e38", C.MAV_CMD_REQUEST_MESSAGE, dict(p1=1e38), DENIED, "not a message id"),
    ("set home latitude only", C.MAV_CMD_DO_SET_HOME, dict(p1=0, x=388670000, y=2 ** 31 - 1), DENIED,
     "only one of latitude/longitude"),
]


@pytest.mark.parametrize("case", INT_REFUSALS, ids=[c[0] for c in INT_REFUSALS])
def test_command_int_special_values_refused_with_reason(module_vehicle, case):
    v = module_vehicle
    _name, cmd, kw, result, why = case
    args = dict(p1=NAN, p2=NAN, p3=NAN, p4=NAN, x=2 ** 31 - 1, y=2 ** 31 - 1, z=NAN)
    args.update(kw)
    _refused(v, result, lambda: v.command_int(cmd, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, **args), why)


def test_refused_failure_injection_leaves_the_motor_healthy(module_vehicle):
    v = module_vehicle
    # Instance 1e-40 is not motor 0 ("all"), nor any motor: refused, nothing injected.
    assert v.command_long(C.MAV_CMD_INJECT_FAILURE, 101, 1, DENORMAL) == DENIED
    for m in range(1, 5):
        assert v.get_param("SIM_MOT%d_FACT" % m) == 1.0


def test_accepted_special_values_are_carried_out_and_clamps_said(module_vehicle):
    v = module_vehicle
    # -0 is 0: GET_MESSAGE_INTERVAL of message 0 (HEARTBEAT), answered with its interval.
    box = v.collect("MESSAGE_INTERVAL")
    assert v.command_long(C.MAV_CMD_GET_MESSAGE_INTERVAL, -0.0) == ACCEPTED
    mi = v.wait_message("MESSAGE_INTERVAL", 3.0, lambda m: m.message_id == 0, box=box)
    assert mi.interval_us == 1_000_000
    # A denormal interval is clamped to the 100 Hz limit, and the vehicle says so.
    n0 = len(v.state.statustexts)
    assert v.set_message_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, DENORMAL) == ACCEPTED
    v.wait_until(lambda: any("clamped to 10000 us" in t for (_s, _v, t) in v.state.statustexts[n0:]), 3.0,
                 "the clamp said")
    box = v.collect("MESSAGE_INTERVAL")
    assert v.command_long(C.MAV_CMD_GET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE) == ACCEPTED
    mi = v.wait_message("MESSAGE_INTERVAL", 3.0, lambda m: m.message_id == mavlink.MAVLINK_MSG_ID_ATTITUDE,
                        box=box)
    assert mi.interval_us == 10_000
    assert v.set_message_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 0) == ACCEPTED


def _hover(v, alt_m=2.5):
    v.wait_armable(20.0)
    v.arm()
    v.takeoff(alt_m)
    v.wait_mode("HOLD", 30.0)
    v.wait_altitude(alt_m - 0.3, alt_m + 0.3, 20.0, hold_s=1.0)


def test_hovering_takeoff_below_the_vehicle_is_refused_not_flown(vehicle):
    v = vehicle
    _hover(v)
    # The case: NAV_TAKEOFF to 1e-30 m while hovering at 2.5 m used to descend to the
    # surface and report "takeoff complete", still armed.
    for alt in (1e-30, 1.0, INF, -INF):
        why = "not a number" if alt in (INF, -INF) else "Takeoff denied"
        _refused(v, DENIED, lambda: v.command_long(C.MAV_CMD_NAV_TAKEOFF, *_nan7(p7=alt)), why)
    v.wait_altitude(2.2, 2.8, 5.0, hold_s=3.0)
    assert v.mode == "HOLD" and v.armed
    assert not any("takeoff complete" in t for t in v.statustexts(since_s=v.sim_time_s - 5.0))


def test_hovering_reposition_refusals_then_one_carried_out(vehicle):
    v = vehicle
    _hover(v)
    lat, lon = v.home()
    north = lat + 3.0 / 111_320.0
    x, y = int(round(north * 1e7)), int(round(lon * 1e7))
    # Speed 1e9 m/s is no speed this vehicle flies; an infinite altitude is no altitude.
    _refused(v, DENIED, lambda: v.command_int(C.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                              p1=1e9, p2=NAN, p3=NAN, p4=NAN, x=x, y=y, z=2.5), "m/s not in")
    _refused(v, DENIED, lambda: v.command_int(C.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                              p1=NAN, p2=NAN, p3=NAN, p4=NAN, x=x, y=y, z=INF), "param7 inf")
    _refused(v, DENIED, lambda: v.command_long(C.MAV_CMD_DO_REPOSITION, *_nan7(p4=1e38, p5=north, p6=lon)),
             "not a heading")
    # Still hovering over home.
    assert abs(v.state.local_ned_m[0]) < 0.5
    # At a speed it can fly it is ACCEPTED and flown: 3 m north at 2.5 m.
    assert v.command_int(C.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         p1=2.0, p2=NAN, p3=NAN, p4=NAN, x=x, y=y, z=2.5) == ACCEPTED
    v.wait_until(lambda: abs(v.state.local_ned_m[0] - 3.0) < 0.3, 20.0, "at the reposition point")
    v.wait_altitude(2.2, 2.8, 5.0)
