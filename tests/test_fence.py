"""Geofence and rally points over real UDP with the pinned stock tools: MAVProxy's `fence` and
`rally` modules (driven with pexpect through `uauv.harness.MavProxy`, no mode map), MAVSDK's Geofence plugin, pymavlink; and what
the vehicle does with them: a breach answered with FENCE_ACTION (RTL, surface) and shown in
FENCE_STATUS and the SYS_STATUS geofence bits, RTL to the nearest rally point (in the air or
under water), MAVProxy's `guided` go-to (MISSION_ITEM_INT with current = 2)."""

from __future__ import annotations

import asyncio
import math
import re
from pathlib import Path

import pytest

from uauv import mission as ml
from uauv.harness import mavlink, mavsdk_connect

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY
GEOFENCE_BIT = mavlink.MAV_SYS_STATUS_GEOFENCE


def wpl(path: Path, rows) -> Path:
    """A QGC WPL 110 file (what `fence load` / `rally load` read): (frame, command, p1, lat, lon, alt)."""
    lines = ["QGC WPL 110"]
    for i, (frame, cmd, p1, lat, lon, alt) in enumerate(rows):
        lines.append("\t".join(str(v) for v in (i, 0, frame, cmd, p1, 0, 0, 0, "%.7f" % lat, "%.7f" % lon, alt, 0)))
    path.write_text("\n".join(lines) + "\n")
    return path


def at(v, north_m, east_m):
    home = v.home()
    return ml.offset_to_latlon(home[0], home[1], north_m, east_m)


@pytest.mark.sitl(speedup=10)
def test_mavproxy_fence_and_rally_load_list_enable_disable(mavproxy_sitl, tmp_path):
    v, mp, tmp = mavproxy_sitl.vehicle, mavproxy_sitl.mavproxy, tmp_path
    # No fence: after several SYS_STATUS, MAVProxy has said nothing about a breach.
    v.wait_time(3.0)
    mp.command("fence list", "Requesting 0 fence items")
    assert "fence breach" not in mp.transcript, mp.transcript
    # `fence load`: a 40 m square (inclusion) with a 5 m exclusion circle, as MAVProxy sends them.
    square = [at(v, n, e) for n, e in ((20, -20), (20, 20), (-20, 20), (-20, -20))]
    hole = at(v, 10, 10)
    rows = [(0, ml.FENCE_POLYGON_INCLUSION, 4, lat, lon, 0) for lat, lon in square]
    rows.append((0, ml.FENCE_CIRCLE_EXCLUSION, 5, hole[0], hole[1], 0))
    mp.command("fence load %s" % wpl(tmp / "fence.txt", rows), "Got MISSION_ACK: TYPE_FENCE: ACCEPTED")
    # The SYS_STATUS bits, as MAVProxy reads them.
    mp.expect("fence present")
    mp.expect("fence enabled")
    got = v._locked(ml.download, mission_type=FENCE)
    assert [(it.command, it.params[0]) for it in got] == [(r[1], r[2]) for r in rows]
    assert abs(got[4].lat_deg - hole[0]) < 2e-7 and abs(got[4].lon_deg - hole[1]) < 2e-7
    mp.command("fence list", "Requesting 5 fence items")
    mp.expect(r"5004 0 %s" % re.escape("%.7f" % got[4].lat_deg))
    # `rally load` / `rally list`.
    rp = at(v, 12, 0)
    mp.command("rally load %s" % wpl(tmp / "rally.txt", [(3, ml.RALLY_POINT, 0, rp[0], rp[1], 3)]),
           "Got MISSION_ACK: TYPE_RALLY: ACCEPTED")
    rally = v._locked(ml.download, mission_type=RALLY)
    assert len(rally) == 1 and rally[0].command == ml.RALLY_POINT and rally[0].z == 3.0
    mp.command("rally list", r"5100 3 %s" % re.escape("%.7f" % rally[0].lat_deg))
    # `fence disable` / `fence enable`: DO_FENCE_ENABLE, FENCE_ENABLE follows.
    mp.command("fence disable", "DO_FENCE_ENABLE: ACCEPTED")
    mp.expect("fence disabled")
    assert v.get_param("FENCE_ENABLE") == 0
    mp.command("fence enable", "DO_FENCE_ENABLE: ACCEPTED")
    assert v.get_param("FENCE_ENABLE") == 1
    assert "fence breach" not in mp.transcript


@pytest.mark.sitl(speedup=10)
def test_mavproxy_guided_falls_back_to_mission_item_current_2(mavproxy_sitl):
    v, mp = mavproxy_sitl.vehicle, mavproxy_sitl.mavproxy
    v.wait_armable(30.0)
    v.arm()
    v.takeoff(3.0)
    v.wait_altitude(2.7, 3.3, 30.0)
    # Without DO_REPOSITION MAVProxy sends MISSION_ITEM_INT seq 0, current 2.
    mp.send("set guided_use_reposition 0")
    lat, lon = at(v, 6.0, 0.0)
    acks = v.collect("MISSION_ACK")  # the vehicle sends every frame to the harness's port too
    mp.command("guided %.7f %.7f 3" % (lat, lon), "Guided")
    ack = v.wait_message("MISSION_ACK", 5.0, box=acks)
    assert (ack.type, ack.mission_type) == (mavlink.MAV_MISSION_ACCEPTED, mavlink.MAV_MISSION_TYPE_MISSION)
    assert v.mode == "HOLD"
    v.wait_until(lambda: v.state.local_ned_m is not None and abs(v.state.local_ned_m[0] - 6.0) < 0.4
                 and abs(v.state.local_ned_m[1]) < 0.4, 30.0, "at the guided target 6 m north")
    assert v.armed
    assert v.download_mission() == [], "a guided target is not stored as a mission"
    # It was the MISSION_ITEM_INT, answered with MISSION_ACK (not DO_REPOSITION).
    assert "DO_REPOSITION" not in mp.transcript, mp.transcript


def test_mavsdk_geofence_upload_and_download(mavsdk_sitl):
    from mavsdk.asyncio.plugins.geofence import Circle, FenceType, GeofenceAsync, GeofenceData, Point, Polygon

    v = mavsdk_sitl.vehicle
    square = [at(v, n, e) for n, e in ((15, -15), (15, 15), (-15, 15), (-15, -15))]
    hole = at(v, 5, 5)

    async def run():
        sdk, system = await mavsdk_connect(mavsdk_sitl.url)
        try:
            gf = GeofenceAsync(system)
            data = GeofenceData([Polygon([Point(a, b) for a, b in square], FenceType.INCLUSION)],
                                [Circle(Point(*hole), 4.0, FenceType.EXCLUSION)])
            await gf.upload_geofence(data)
            return await gf.download_geofence()
        finally:
            sdk.destroy()

    back = asyncio.run(run())
    assert len(back.polygons) == 1 and len(back.polygons[0].points) == 4
    assert back.polygons[0].fence_type == FenceType.INCLUSION
    assert len(back.circles) == 1 and back.circles[0].radius == pytest.approx(4.0)
    assert back.circles[0].fence_type == FenceType.EXCLUSION
    got = v._locked(ml.download, mission_type=FENCE)
    assert [it.command for it in got] == [ml.FENCE_POLYGON_INCLUSION] * 4 + [ml.FENCE_CIRCLE_EXCLUSION]
    v.wait_until(lambda: v.msg("SYS_STATUS") is not None
                 and v.msg("SYS_STATUS").onboard_control_sensors_present & GEOFENCE_BIT, 5.0, "fence present")


def upload_fence(v, items):
    r = v.upload_mission(items, mission_type=FENCE)
    assert r == mavlink.MAV_MISSION_ACCEPTED, ml.ack_name(r)


def fence_circle(v, radius_m, north_m=0.0, east_m=0.0, inclusion=True):
    lat, lon = at(v, north_m, east_m)
    cmd = ml.FENCE_CIRCLE_INCLUSION if inclusion else ml.FENCE_CIRCLE_EXCLUSION
    return ml.Item(cmd, ml.FRAME_GLOBAL, (radius_m, 0, 0, 0), lat, lon, 0.0, autocontinue=0, mission_type=FENCE)


def health_bit(v):
    s = v.msg("SYS_STATUS")
    return None if s is None else bool(s.onboard_control_sensors_health & GEOFENCE_BIT)


@pytest.mark.sitl(speedup=20)
def test_leaving_the_fence_returns_home_with_fence_status(vehicle):
    v = vehicle
    v.set_params({"NAV_CRUISE_SPD": 2.0})
    upload_fence(v, [fence_circle(v, 10.0)])
    # A mission that leaves the 10 m circle eastwards (missions are not fence-checked at upload).
    lat, lon = at(v, 0.0, 20.0)
    items = [ml.takeoff(3.0, *v.home()), ml.waypoint(lat, lon, 3.0)]
    v.upload_mission_ok(items)
    v.wait_until(lambda: health_bit(v) is True, 5.0, "geofence healthy before the flight")
    v.wait_armable(30.0)
    v.arm()
    v.mission_start()
    v.wait_mode("RTL", 60.0)
    v.wait_statustext(r"Fence breach \(boundary\): RTL", 5.0, since_s=0.0)
    fs = v.wait_message("FENCE_STATUS", 3.0, condition=lambda m: m.breach_status == 1)
    assert fs.breach_count == 1 and fs.breach_type == mavlink.FENCE_BREACH_BOUNDARY
    v.wait_until(lambda: health_bit(v) is False, 3.0, "SYS_STATUS geofence unhealthy while outside")
    east = v.state.local_ned_m[1]
    assert 9.5 <= east <= 12.5, "breach seen at %.2f m east (fence radius 10 m)" % east
    # RTL brings it back inside and home, where it lands and disarms.
    v.wait_landed_disarmed(120.0)
    n, e, _ = v.state.local_ned_m
    assert math.hypot(n, e) < 1.0, "landed %.2f m from home" % math.hypot(n, e)
    v.wait_until(lambda: health_bit(v) is True, 3.0, "geofence healthy again")
    fs = v.wait_message("FENCE_STATUS", 3.0)
    assert (fs.breach_status, fs.breach_count) == (0, 1)


@pytest.mark.sitl(speedup=20)
def test_diving_below_the_fence_floor_surfaces_and_disarms(vehicle):
    v = vehicle
    v.set_params({"FENCE_DEPTH_MAX": 1.5, "FENCE_ACTION": 3})
    lat, lon = at(v, 0.0, 0.0)
    v.upload_mission_ok([ml.waypoint(lat, lon, -3.0)])
    v.wait_armable(30.0)
    v.arm()
    v.mission_start()
    v.wait_mode("LAND", 90.0)
    v.wait_statustext(r"Fence breach \(FENCE_DEPTH_MAX\): surface and disarm", 5.0, since_s=0.0)
    assert v.depth_m <= 1.9, "acted at %.2f m depth (floor 1.5 m)" % v.depth_m
    fs = v.wait_message("FENCE_STATUS", 3.0, condition=lambda m: m.breach_count >= 1)
    assert fs.breach_type == mavlink.FENCE_BREACH_MINALT
    v.wait_landed_disarmed(120.0)


def rally_point(v, north_m, east_m, up_m):
    lat, lon = at(v, north_m, east_m)
    return ml.Item(ml.RALLY_POINT, ml.FRAME_GLOBAL_RELATIVE_ALT_INT, (0, 0, 0, 0), lat, lon, up_m,
                   autocontinue=0, mission_type=RALLY)


@pytest.mark.sitl(speedup=20)
def test_rtl_goes_to_the_nearest_rally_point_even_under_water(vehicle):
    v = vehicle
    v.set_params({"NAV_RTL_ALT": 3.0, "NAV_CRUISE_SPD": 2.0})
    # One rally point 8 m north, 2 m under water; one far east in the air.
    r = v.upload_mission([rally_point(v, 8.0, 0.0, -2.0), rally_point(v, 0.0, 60.0, 4.0)], mission_type=RALLY)
    assert r == mavlink.MAV_MISSION_ACCEPTED, ml.ack_name(r)
    v.wait_armable(30.0)
    v.arm()
    v.takeoff(3.0)
    v.wait_altitude(2.7, 3.3, 30.0)
    # Guided (MISSION_ITEM_INT current 2, as MAVProxy's `guided`) to 6 m north.
    lat, lon = at(v, 6.0, 0.0)
    with v._lock:
        v.conn.mav.mission_item_int_send(v.conn.target_system, v.conn.target_component, 0,
                                         ml.FRAME_GLOBAL_RELATIVE_ALT_INT, ml.NAV_WAYPOINT, 2, 0,
                                         0, 0, 0, 0, int(lat * 1e7), int(lon * 1e7), 3.0)
    ack = v.wait_message("MISSION_ACK", 3.0)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED
    v.wait_until(lambda: abs(v.state.local_ned_m[0] - 6.0) < 0.5, 30.0, "near the guided target")
    v.rtl()
    v.wait_mode("RTL", 5.0)
    # To the underwater rally point (2 m from it, home 6 m): across the surface, and held there.
    v.wait_depth(1.7, 2.3, 90.0, hold_s=2.0)
    n, e, _ = v.state.local_ned_m
    assert abs(n - 8.0) < 0.6 and abs(e) < 0.6, "held at N %.2f E %.2f, rally point at N 8" % (n, e)
    assert v.mode == "RTL" and v.armed, v.summary()
