"""Identity, telemetry and the command microservice over real UDP with pymavlink."""

import pytest

from uauv import modes
from uauv.harness import mavlink

REQUIRED_STREAMS = ["HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE",
                    "ATTITUDE_QUATERNION", "EXTENDED_SYS_STATE", "HOME_POSITION", "VFR_HUD",
                    "SERVO_OUTPUT_RAW", "ESC_STATUS", "SCALED_PRESSURE", "BATTERY_STATUS",
                    "MISSION_CURRENT", "SYSTEM_TIME"]


def test_heartbeat_identity_and_rate(module_vehicle):
    v = module_vehicle
    hb = v.wait_message("HEARTBEAT", 3.0)
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, mavlink.MAV_COMP_ID_AUTOPILOT1)
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, "boots armed"
    assert hb.custom_mode in modes.BY_NUMBER, "custom_mode %d is none of %s" % (hb.custom_mode, modes.BY_NAME)
    assert v.msg("HEARTBEAT").mavlink_version == 3
    n0, t0 = v.state.counts["HEARTBEAT"], v.sim_time_s
    v.wait_time(10.0)
    rate = (v.state.counts["HEARTBEAT"] - n0) / (v.sim_time_s - t0)
    assert 0.7 <= rate <= 1.3, "HEARTBEAT at %.2f Hz of simulated time, expected 1 Hz" % rate


def test_speaks_mavlink2(module_vehicle):
    v = module_vehicle
    m = v.wait_message("ATTITUDE", 3.0)
    assert m.get_msgbuf()[0] == 0xFD, "ATTITUDE arrived as a MAVLink 1 frame (magic 0x%02x)" % m.get_msgbuf()[0]


def test_default_telemetry_streams(module_vehicle):
    v = module_vehicle
    v.wait_time(3.0)
    # pymavlink 2.4.50 has no definition of ESC_STATUS (id 291) in any dialect: it arrives as
    # UNKNOWN_291 (MAVSDK and QGroundControl decode it).
    missing = [t for t in REQUIRED_STREAMS if t not in v.state.last
               and not (t == "ESC_STATUS" and "UNKNOWN_291" in v.state.last)]
    assert not missing, "not streamed by default (3 s simulated): %s" % missing


def test_floating_disarmed_on_the_surface(module_vehicle):
    v = module_vehicle
    v.wait_time(2.0)
    gp = v.msg("GLOBAL_POSITION_INT")
    assert -0.3 <= gp.relative_alt / 1000.0 <= 0.05, "floating at relative_alt %.3f m" % (gp.relative_alt / 1000)
    es = v.msg("EXTENDED_SYS_STATE")
    assert es.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND, "floating disarmed should be ON_GROUND"
    hp = v.msg("HOME_POSITION")
    assert abs(hp.latitude * 1e-7 - gp.lat * 1e-7) < 1e-5 and abs(hp.longitude * 1e-7 - gp.lon * 1e-7) < 1e-5


def test_sys_status_reports_gps_and_prearm(module_vehicle):
    v = module_vehicle
    s = v.wait_message("SYS_STATUS", 3.0)
    for bit in (mavlink.MAV_SYS_STATUS_SENSOR_GPS, mavlink.MAV_SYS_STATUS_PREARM_CHECK):
        assert s.onboard_control_sensors_present & bit, "SYS_STATUS present lacks bit 0x%x" % bit
        assert s.onboard_control_sensors_enabled & bit, "SYS_STATUS enabled lacks bit 0x%x" % bit
    v.wait_armable(10.0)


def test_scaled_pressure_is_hydrostatic_at_the_surface(module_vehicle):
    v = module_vehicle
    sp = v.wait_message("SCALED_PRESSURE", 3.0)
    # Floating with the CG ~5 cm under: a few hPa above 1013.25 at most.
    assert 1000.0 <= sp.press_abs <= 1030.0, "press_abs %.1f hPa at the surface" % sp.press_abs


def test_autopilot_version_capabilities(module_vehicle):
    v = module_vehicle
    r, av = v.request("AUTOPILOT_VERSION")
    assert r == mavlink.MAV_RESULT_ACCEPTED
    for cap in ("MISSION_INT", "COMMAND_INT", "MAVLINK2", "PARAM_ENCODE_BYTEWISE"):
        bit = getattr(mavlink, "MAV_PROTOCOL_CAPABILITY_" + cap)
        assert av.capabilities & bit, "AUTOPILOT_VERSION lacks %s" % cap
    box = v.collect("AUTOPILOT_VERSION")
    assert v.command_long(mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == mavlink.MAV_RESULT_ACCEPTED
    v.wait_message("AUTOPILOT_VERSION", 3.0, box=box)


def test_request_message_home_and_any_stream(module_vehicle):
    v = module_vehicle
    assert v.request("HOME_POSITION")[0] == mavlink.MAV_RESULT_ACCEPTED
    assert v.request("BATTERY_STATUS")[0] == mavlink.MAV_RESULT_ACCEPTED
    # Any stream on request, once.
    r, m = v.request("GPS_RAW_INT")
    assert r == mavlink.MAV_RESULT_ACCEPTED and m is not None


def test_set_message_interval_is_honoured(module_vehicle):
    v = module_vehicle
    assert v.set_message_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 1e6 / 5) == mavlink.MAV_RESULT_ACCEPTED
    v.wait_time(1.0)
    n0, t0 = v.state.counts["ATTITUDE"], v.sim_time_s
    v.wait_time(6.0)
    rate = (v.state.counts["ATTITUDE"] - n0) / (v.sim_time_s - t0)
    assert 4.0 <= rate <= 6.0, "ATTITUDE at %.1f Hz after asking for 5 Hz" % rate
    # -1 disables the stream.
    assert v.set_message_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, -1) == mavlink.MAV_RESULT_ACCEPTED
    v.wait_time(1.0)
    n1 = v.state.counts["ATTITUDE"]
    v.wait_time(3.0)
    assert v.state.counts["ATTITUDE"] == n1, "ATTITUDE still streamed after interval -1"
    # 0 restores the default rate.
    assert v.set_message_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 0) == mavlink.MAV_RESULT_ACCEPTED
    v.wait_message("ATTITUDE", 3.0)


def test_unknown_command_unsupported(module_vehicle):
    v = module_vehicle
    # 31010 is MAV_CMD_USER_1: valid on the wire, meaning nothing to this vehicle.
    assert v.command_long(mavlink.MAV_CMD_USER_1) == mavlink.MAV_RESULT_UNSUPPORTED
    assert v.command_int(mavlink.MAV_CMD_USER_1) == mavlink.MAV_RESULT_UNSUPPORTED
    # An id no dialect defines must be answered too.
    assert v.command_long(65000) == mavlink.MAV_RESULT_UNSUPPORTED
    assert v.command_long(mavlink.MAV_CMD_DO_SET_SERVO, 5, 1500) in (mavlink.MAV_RESULT_UNSUPPORTED,
                                                                       mavlink.MAV_RESULT_DENIED)


def test_interval_of_a_message_the_vehicle_lacks_refused(module_vehicle):
    r = module_vehicle.set_message_interval(60000, 1e5)
    assert r in (mavlink.MAV_RESULT_UNSUPPORTED, mavlink.MAV_RESULT_DENIED), r


@pytest.mark.parametrize("case", ["takeoff_above_ceiling", "takeoff_negative", "unknown_mode",
                                  "interval_negative", "arm_bad_param"])
def test_out_of_range_arguments_denied_with_statustext(module_vehicle, case):
    v = module_vehicle
    cmd, params = {
        "takeoff_above_ceiling": (mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, float("nan"), float("nan"), float("nan"), 1.0e5)),
        "takeoff_negative": (mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, float("nan"), float("nan"), float("nan"), -3.0)),
        "unknown_mode": (mavlink.MAV_CMD_DO_SET_MODE, (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9, 9)),
        # Intervals are > 0, -1 (off) or 0 (default): -5 us means nothing.
        "interval_negative": (mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (mavlink.MAVLINK_MSG_ID_ATTITUDE, -5.0)),
        "arm_bad_param": (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (7,)),
    }[case]
    mode_before = v.mode
    n0 = len(v.state.statustexts)
    r = v.command_long(cmd, *params)
    assert r == mavlink.MAV_RESULT_DENIED, "%s -> %s, expected DENIED" % (case, mavlink.enums["MAV_RESULT"][r].name)
    v.wait_time(0.5)
    texts = [t for (_ts, _s, t) in v.state.statustexts[n0:]]
    assert texts, "%s: DENIED without a STATUSTEXT saying why" % case
    assert v.mode == mode_before and not v.armed


def test_command_int_accepted_for_known_commands(module_vehicle):
    v = module_vehicle
    r = v.command_int(mavlink.MAV_CMD_REQUEST_MESSAGE, p1=mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert r == mavlink.MAV_RESULT_ACCEPTED


def test_set_mode_main_sub_and_full_custom_mode(module_vehicle):
    v = module_vehicle
    v.set_mode("HOLD")
    # pymavlink's form for a non-PX4 autopilot: param2 = the whole custom_mode number.
    r = v.command_long(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                       modes.number_of("HOLD"))
    assert r == mavlink.MAV_RESULT_ACCEPTED, "DO_SET_MODE with p2 = full custom_mode -> %s" % r
    v.wait_mode("HOLD")


def test_timesync_and_ping_answered(module_vehicle):
    v = module_vehicle
    box = v.collect("TIMESYNC")
    with v._lock:
        v.conn.mav.timesync_send(0, 123456789)
    ts = v.wait_message("TIMESYNC", 3.0, lambda m: m.ts1 == 123456789 and m.tc1 != 0, box=box)
    assert ts.tc1 > 0
    box = v.collect("PING")
    with v._lock:
        v.conn.mav.ping_send(42, 7, 0, 0)
    v.wait_message("PING", 3.0, lambda m: m.seq == 7 and m.target_system == 255, box=box)


def test_arm_disarm_and_prearm(vehicle):
    v = vehicle
    v.wait_armable(20.0)
    v.arm()
    assert v.msg("SYS_STATUS") is not None
    v.disarm()
    # Force-arm works with the magic number even though nothing is wrong; then disarm.
    v.arm(force=True)
    v.disarm(force=True)


def test_do_set_home(vehicle):
    v = vehicle
    lat, lon = v.home()
    # COMMAND_LONG carries lat/lon as float32 (~1e-5 deg at these values); COMMAND_INT exactly.
    r = v.command_long(mavlink.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat + 1e-4, lon + 1e-4, 0.0)
    assert r == mavlink.MAV_RESULT_ACCEPTED
    hp = v.wait_message("HOME_POSITION", 3.0, lambda m: abs(m.latitude * 1e-7 - (lat + 1e-4)) < 2e-5)
    assert abs(hp.longitude * 1e-7 - (lon + 1e-4)) < 2e-5
    want = (int(round((lat + 2e-4) * 1e7)), int(round((lon + 2e-4) * 1e7)))
    r = v.command_int(mavlink.MAV_CMD_DO_SET_HOME, mavlink.MAV_FRAME_GLOBAL_INT, x=want[0], y=want[1], z=0.0)
    assert r == mavlink.MAV_RESULT_ACCEPTED
    hp = v.wait_message("HOME_POSITION", 3.0, lambda m: abs(m.latitude - want[0]) <= 1)
    assert abs(hp.longitude - want[1]) <= 1
    # DO_SET_HOME with p1=1 means "here".
    assert v.command_long(mavlink.MAV_CMD_DO_SET_HOME, 1) == mavlink.MAV_RESULT_ACCEPTED
    r = v.command_long(mavlink.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 95.0, lon, 0.0)
    assert r == mavlink.MAV_RESULT_DENIED, "DO_SET_HOME to latitude 95 -> %s" % r
