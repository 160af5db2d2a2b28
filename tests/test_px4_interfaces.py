"""PX4 interfaces MAVSDK's own examples use (issue 18, points 4, 5 and 7), over real UDP with the
pinned MAVSDK 4.x and pymavlink: a zero-radius geofence circle, failure injection, the IMU and
pressure streams, calibration, log download and forwarding between the endpoints."""

from __future__ import annotations

import asyncio
import math

import pytest

from uauv import mission as ml
from uauv.harness import mavlink, mavsdk_connect

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
GEOFENCE_BIT = mavlink.MAV_SYS_STATUS_GEOFENCE


def at(v, north_m, east_m):
    home = v.home()
    return ml.offset_to_latlon(home[0], home[1], north_m, east_m)


def _sdk(url, body):
    """Run `body(system)` on a fresh MAVSDK connection."""

    async def run():
        sdk, system = await mavsdk_connect(url)
        try:
            return await body(system)
        finally:
            sdk.destroy()

    return asyncio.run(run())


# -- point 4: geofence ---------------------------------------------------------------------------

@pytest.mark.sitl(speedup=10)
def test_geofence_with_a_zero_radius_circle_is_accepted_and_the_fence_still_works(mavsdk_sitl):
    """MAVSDK's geofence example (3.x) uploads a polygon and a circle of radius 0; 4.x's Geofence
    plugin refuses that radius itself (INVALID_ARGUMENT, before anything is sent), so the same
    items go up here through MAVSDK 4.x's MissionRaw, as the 3.x plugin sends them."""
    from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync

    v = mavsdk_sitl.vehicle

    def fence(square_north_m):
        # Were the circle (inclusion, radius 0, far away) a shape, every point would be outside.
        square = [at(v, square_north_m + n, e) for n, e in ((15, -15), (15, 15), (-15, 15), (-15, -15))]
        far = at(v, 40.0, 40.0)
        items = [MissionItem(seq=i, frame=mavlink.MAV_FRAME_GLOBAL_INT, command=ml.FENCE_POLYGON_INCLUSION,
                             param1=4.0, x=int(round(a * 1e7)), y=int(round(b * 1e7)),
                             mission_type=FENCE) for i, (a, b) in enumerate(square)]
        items.append(MissionItem(seq=4, frame=mavlink.MAV_FRAME_GLOBAL_INT, command=ml.FENCE_CIRCLE_INCLUSION,
                                 param1=0.0, x=int(round(far[0] * 1e7)), y=int(round(far[1] * 1e7)),
                                 mission_type=FENCE))
        return items

    async def upload(system, items):
        raw = MissionRawAsync(system)
        await raw.upload_geofence(items)
        return await raw.download_geofence()

    back = _sdk(mavsdk_sitl.url, lambda s: upload(s, fence(0.0)))
    # Kept as uploaded (downloads return it), and ignored: home, inside the square, is inside.
    assert [(it.command, it.param1) for it in back] == [(ml.FENCE_POLYGON_INCLUSION, 4.0)] * 4 + [
        (ml.FENCE_CIRCLE_INCLUSION, 0.0)]
    v.wait_time(1.5)
    fs = v.wait_message("FENCE_STATUS", 3.0)
    assert fs.breach_status == 0, "the zero-radius circle counted as a shape"
    s = v.wait_message("SYS_STATUS", 3.0)
    assert s.onboard_control_sensors_present & GEOFENCE_BIT and s.onboard_control_sensors_health & GEOFENCE_BIT
    # The square still is a fence: moved 40 m north, home is outside it.
    _sdk(mavsdk_sitl.url, lambda s: upload(s, fence(40.0)))
    fs = v.wait_message("FENCE_STATUS", 5.0, condition=lambda m: m.breach_status == 1)
    assert fs.breach_type == mavlink.FENCE_BREACH_BOUNDARY
    # A negative radius is still refused, at its item.
    assert v.upload_mission([ml.Item(ml.FENCE_CIRCLE_INCLUSION, ml.FRAME_GLOBAL, (-1.0, 0, 0, 0), *at(v, 0, 0), 0.0,
                                     autocontinue=0, mission_type=FENCE)],
                            mission_type=FENCE) == mavlink.MAV_MISSION_INVALID_PARAM1


# -- point 5: failure injection -------------------------------------------------------------------

@pytest.mark.sitl(speedup=20)
def test_mavsdk_failure_plugin_gps_off_lands_ok_restores_the_rest_refused(mavsdk_sitl):
    from mavsdk.asyncio.plugins.failure import FailureAsync, FailureError, FailureResult, FailureType, FailureUnit
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import FixType, TelemetryAsync

    v = mavsdk_sitl.vehicle

    async def inject(system, unit, kind):
        try:
            await FailureAsync(system).inject(unit, kind, 0)
            return FailureResult.SUCCESS
        except FailureError as e:
            return e.result

    async def setup(system):
        # MAVSDK's failure_injection example: PX4's SYS_FAILURE_EN (SIM_FAIL_EN here).
        param = ParamAsync(system)
        await param.set_param_int("SYS_FAILURE_EN", 0)
        off = await inject(system, FailureUnit.SENSOR_GPS, FailureType.OFF)
        await param.set_param_int("SYS_FAILURE_EN", 1)
        return off, await param.get_param_int("SYS_FAILURE_EN")

    off, en = _sdk(mavsdk_sitl.url, setup)
    assert off == FailureResult.DENIED and en == 1
    v.wait_statustext(r"Failure injection disabled \(SIM_FAIL_EN\)", 5.0, since_s=0.0)
    assert v.get_param("SIM_FAIL_EN") == 1
    # Units and types that mean nothing here: UNSUPPORTED, saying why.
    got = _sdk(mavsdk_sitl.url, lambda s: inject(s, FailureUnit.SENSOR_GYRO, FailureType.OFF))
    assert got == FailureResult.UNSUPPORTED
    v.wait_statustext(r"SENSOR_GYRO not simulated \(flies on the true state\)", 5.0, since_s=0.0)
    got = _sdk(mavsdk_sitl.url, lambda s: inject(s, FailureUnit.SENSOR_GPS, FailureType.GARBAGE))
    assert got == FailureResult.UNSUPPORTED
    v.wait_statustext(r"SENSOR_GPS type GARBAGE not simulated \(OK, OFF\)", 5.0, since_s=0.0)
    # In the air, the GPS stops: no fix, and the position-loss failsafe lands.
    v.wait_armable(30.0)
    v.arm()
    v.takeoff(3.0)
    v.wait_altitude(2.6, 3.4, timeout_s=40.0)

    async def gps_off(system):
        r = await inject(system, FailureUnit.SENSOR_GPS, FailureType.OFF)
        tel = TelemetryAsync(system)
        # gps_info() returns MAVSDK's latest value at once: poll it until GPS_RAW_INT says so.
        for _ in range(300):
            info = await tel.gps_info()
            if info.fix_type == FixType.NO_FIX:
                return r, info
            await asyncio.sleep(0.1)
        return r, info

    r, info = _sdk(mavsdk_sitl.url, gps_off)
    assert r == FailureResult.SUCCESS
    assert info.fix_type == FixType.NO_FIX and info.num_satellites == 0
    v.wait_statustext(r"GPS lost: surface and disarm", 5.0, since_s=0.0)
    v.wait_mode("LAND", 5.0)
    raw = v.wait_message("GPS_RAW_INT", 3.0)
    assert raw.fix_type <= mavlink.GPS_FIX_TYPE_NO_FIX and raw.satellites_visible == 0
    assert not v.wait_message("SYS_STATUS", 3.0).onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_GPS
    v.wait_landed_disarmed(60.0)
    # Disarmed without a fix: arming refused, as PX4 does.
    assert v.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_DENIED
    v.wait_statustext(r"Arming denied: no GPS fix", 5.0, since_s=0.0)
    # FAILURE_TYPE_OK restores it.
    got = _sdk(mavsdk_sitl.url, lambda s: inject(s, FailureUnit.SENSOR_GPS, FailureType.OK))
    assert got == FailureResult.SUCCESS
    v.wait_statustext(r"GPS regained", 5.0, since_s=0.0)
    v.wait_message("GPS_RAW_INT", 3.0, condition=lambda m: m.fix_type == mavlink.GPS_FIX_TYPE_3D_FIX)
    v.wait_armable(10.0)


# -- point 7: IMU and pressure, calibration, log download, forwarding -----------------------------

@pytest.mark.sitl(speedup=10)
def test_mavsdk_imu_streams_and_calibration(mavsdk_sitl):
    from mavsdk.asyncio.plugins.calibration import CalibrationAsync, CalibrationError, CalibrationResult
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    v = mavsdk_sitl.vehicle

    async def body(system):
        tel = TelemetryAsync(system)
        await tel.set_rate_imu(20.0)
        await tel.set_rate_scaled_imu(10.0)
        await tel.set_rate_raw_imu(10.0)
        async def first(gen):
            async for x in gen:
                return x

        imu = await first(tel.subscribe_imu())
        scaled = await first(tel.subscribe_scaled_imu())
        raw = await first(tel.subscribe_raw_imu())
        pressure = await first(tel.subscribe_scaled_pressure())
        cal = CalibrationAsync(system)
        gyro = [p async for p in cal.calibrate_gyro()]
        level = [p async for p in cal.calibrate_level_horizon()]
        try:
            async for _ in cal.calibrate_magnetometer():
                pass
            mag = None
        except CalibrationError as e:
            mag = e.result
        return imu, scaled, raw, pressure, gyro, level, mag

    imu, scaled, raw, pressure, gyro, level, mag = _sdk(mavsdk_sitl.url, body)
    # Floating still: the accelerometer reads gravity, up (FRD: -g on z); no rotation.
    a = imu.acceleration_frd
    assert math.sqrt(a.forward_m_s2 ** 2 + a.right_m_s2 ** 2 + a.down_m_s2 ** 2) == pytest.approx(9.80665, abs=0.1)
    assert a.down_m_s2 == pytest.approx(-9.80665, abs=0.15)
    w = imu.angular_velocity_frd
    assert abs(w.forward_rad_s) + abs(w.right_rad_s) + abs(w.down_rad_s) < 0.05
    m = imu.magnetic_field_frd
    assert math.sqrt(m.forward_gauss ** 2 + m.right_gauss ** 2 + m.down_gauss ** 2) == pytest.approx(0.4785, abs=0.01)
    # SCALED_IMU in mG, which MAVSDK converts; RAW_IMU in the same units (a sensor already
    # scaled), which MAVSDK hands on as the raw counts they stand for.
    assert scaled.acceleration_frd.down_m_s2 == pytest.approx(-9.81, abs=0.15)
    assert raw.acceleration_frd.down_m_s2 == pytest.approx(-1000.0, abs=15.0)
    # Pressure at the floating depth (~5 cm): 1013.25 hPa + rho g d.
    depth_m = v.depth_m
    assert pressure.absolute_pressure_hpa == pytest.approx(1013.25 + 1000 * 9.80665 * max(depth_m, 0.0) / 100, abs=0.5)
    hr = v.wait_message("HIGHRES_IMU", 3.0)
    assert hr.zacc == pytest.approx(-9.80665, abs=0.15)
    assert hr.abs_pressure > 1013.25, "floating: below the surface"
    # Calibration: gyro and level complete at once, magnetometer refused with a reason.
    for steps in (gyro, level):
        assert steps[-1][0] == CalibrationResult.SUCCESS, steps
        progress = [d.progress for r, d in steps if r == CalibrationResult.NEXT and d.has_progress]
        assert progress and progress[-1] == pytest.approx(1.0), steps
    v.wait_statustext(r"\[cal\] calibration done: gyro", 5.0, since_s=0.0)
    v.wait_statustext(r"\[cal\] calibration done: level", 5.0, since_s=0.0)
    assert mag is not None and mag != CalibrationResult.SUCCESS
    v.wait_statustext(r"magnetometer needs the vehicle turned by hand", 5.0, since_s=0.0)


def test_imu_under_water_reads_gravity_and_pressure_the_depth(vehicle):
    v = vehicle
    assert v.set_message_interval(mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, 50_000) == mavlink.MAV_RESULT_ACCEPTED
    v.wait_armable(30.0)
    v.arm()
    lat, lon = v.home()
    v.upload_mission_ok([ml.waypoint(lat, lon, -2.0, hold_s=30.0)])
    v.mission_start()
    v.wait_depth(1.8, 2.2, timeout_s=90.0, hold_s=3.0)
    hr = v.wait_message("HIGHRES_IMU", 3.0)
    g = math.sqrt(hr.xacc ** 2 + hr.yacc ** 2 + hr.zacc ** 2)
    assert g == pytest.approx(9.80665, abs=0.3), hr
    # Depth from pressure, as ArduSub computes it.
    depth = (hr.abs_pressure - 1013.25) * 100 / (1000 * 9.80665)
    assert depth == pytest.approx(v.depth_m, abs=0.1)
    sp = v.wait_message("SCALED_PRESSURE", 3.0)
    assert sp.press_abs == pytest.approx(hr.abs_pressure, abs=0.3)


@pytest.mark.sitl(speedup=10)
def test_mavsdk_downloads_the_runs_tlog_and_pymavlink_reads_it(mavsdk_sitl, tmp_path):
    from pymavlink import mavutil
    from mavsdk.asyncio.plugins.log_files import LogFilesAsync, LogFilesResult

    v = mavsdk_sitl.vehicle
    v.wait_time(3.0)  # some telemetry in the log
    out = tmp_path / "download.tlog"

    async def body(system):
        logs = LogFilesAsync(system)
        entries = await logs.get_entries()
        assert entries, "no log listed"
        last = entries[-1]
        progress = [r async for r in logs.download_log_file(last, str(out))]
        return entries, last, progress

    entries, last, progress = _sdk(mavsdk_sitl.url, body)
    assert len(entries) == 1, [e.id for e in entries]  # this run's tlog
    assert progress[-1][0] == LogFilesResult.SUCCESS
    got = out.read_bytes()
    assert len(got) == last.size_bytes > 1000
    # The same bytes as the SITL's own tlog, as far as it had been written at the listing.
    tlog = mavsdk_sitl.sitl.tlogs()[0]
    assert tlog.read_bytes()[: len(got)] == got
    # And a tlog pymavlink reads: the vehicle's HEARTBEATs among its frames.
    m = mavutil.mavlink_connection(str(out), dialect="common")
    beats = 0
    while True:
        msg = m.recv_match(type="HEARTBEAT", blocking=False)
        if msg is None:
            break
        beats += msg.get_srcSystem() == 1
    assert beats >= 2


def test_log_request_list_data_end_over_pymavlink(vehicle):
    """QGroundControl's way: LOG_REQUEST_LIST, LOG_REQUEST_DATA in chunks, LOG_REQUEST_END."""
    v = vehicle
    box = v.collect("LOG_ENTRY", "LOG_DATA")
    v.conn.mav.log_request_list_send(1, 1, 0, 0xFFFF)
    v.wait_until(lambda: any(m.get_type() == "LOG_ENTRY" for m in box), 5.0, "LOG_ENTRY")
    e = [m for m in box if m.get_type() == "LOG_ENTRY"][0]
    assert e.num_logs == 1 and e.id == 0 and e.size > 0
    v.conn.mav.log_request_data_send(1, 1, 0, 0, 900)
    v.wait_until(lambda: sum(m.get_type() == "LOG_DATA" for m in box) >= 10, 5.0, "ten LOG_DATA")
    data = sorted((m.ofs, bytes(m.data[: m.count])) for m in box if m.get_type() == "LOG_DATA")
    assert [o for o, _ in data] == list(range(0, 900, 90))
    assert b"".join(d for _, d in data) == v.sitl.tlogs()[0].read_bytes()[:900]
    # Past the end: count 0; erase refused with a reason.
    v.conn.mav.log_request_data_send(1, 1, 0, e.size + 10, 90)
    v.wait_until(lambda: any(m.get_type() == "LOG_DATA" and m.count == 0 for m in box), 5.0, "end of log")
    v.conn.mav.log_request_end_send(1, 1)
    v.conn.mav.log_erase_send(1, 1)
    v.wait_statustext(r"Log erase refused", 5.0, since_s=0.0)
    v.uncollect(box)


def _heard_from(conn, sysid):
    """What `conn` hears from system `sysid`, up to and with its first STATUSTEXT."""
    heard = []
    for _ in range(5000):
        m = conn.recv_match(blocking=True, timeout=10)
        assert m is not None, "nothing heard"
        if m.get_srcSystem() == sysid:
            heard.append(m)
            if m.get_type() == "STATUSTEXT":
                return heard
    return heard


def test_a_statustext_on_the_sdk_endpoint_reaches_the_ground_station(sitl_factory):
    """PX4 SITL's forwarding (-f): what a script says on the SDK endpoint reaches the ground
    station and the other way round; what it asks the vehicle is not forwarded."""
    from pymavlink import mavutil

    sitl = sitl_factory(speedup=10)
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190)
    sdk = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=245, source_component=190)
    sitl.start(gcs.port.getsockname()[1], sdk_port=sdk.port.getsockname()[1])
    try:
        for c in (gcs, sdk):
            assert c.wait_heartbeat(timeout=30) is not None
        # The script asks the vehicle for something, then says something.
        sdk.mav.command_long_send(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        sdk.mav.statustext_send(mavlink.MAV_SEVERITY_INFO, b"hello from the sdk")
        from_sdk = _heard_from(gcs, 245)
        assert [m.get_type() for m in from_sdk] == ["STATUSTEXT"], from_sdk
        assert from_sdk[0].text == "hello from the sdk"
        # The vehicle answered the script's request.
        assert sdk.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=10) is not None
        # The ground station's STATUSTEXT reaches the script the other way; its HEARTBEAT does
        # not (a script's wait_heartbeat() must find the vehicle, not another ground station).
        gcs.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        gcs.mav.statustext_send(mavlink.MAV_SEVERITY_INFO, b"hello from the gcs")
        seen = _heard_from(sdk, 255)
        assert [m.get_type() for m in seen] == ["STATUSTEXT"], seen
        assert seen[0].text == "hello from the gcs"
    finally:
        gcs.close()
        sdk.close()
