#!/usr/bin/env python3
"""Fly a cross-surface mission with MAVSDK 4.x (the native binding, `from mavsdk.asyncio import
Mavsdk`): take off from the water, dive through the surface to 3-5 m depth, climb back out, land.

    ./mavsdk_mission.py                          # SITL default: udpin://0.0.0.0:14540
    ./mavsdk_mission.py udpin://0.0.0.0:14541    # e.g. the SITL started with --instance 1

MAVSDK 4.x calls the C++ library in-process through ctypes (libcmavsdk.so ships in the wheel):
there is no mavsdk_server to start and no gRPC. Each plugin is a class built from a System,
e.g. `TelemetryAsync(system)`; streams are async generators (`subscribe_*`).

The mission is six waypoints relative to the home position: one in the air, four at 3-5 m
depth, one in the air; MAVSDK sends it as MISSION_ITEM_INT with relative altitudes, negative
below the surface. The vehicle runs the arm-flip sequence itself where a leg crosses the surface.
"""

from __future__ import annotations

import asyncio
import math
import sys
import time
from typing import Callable, Optional

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

EARTH_RADIUS_M = 6_378_137.0

# (north_m, east_m, relative_alt_m): negative altitude is depth below the water surface.
CROSS_SURFACE = [
    (0.0, 0.0, 2.5),
    (3.0, 0.0, -3.0),
    (6.0, 0.0, -4.0),
    (9.0, 0.0, -5.0),
    (12.0, 0.0, -3.5),
    (15.0, 0.0, 2.5),
]


def offset(lat_deg: float, lon_deg: float, north_m: float, east_m: float):
    return (lat_deg + math.degrees(north_m / EARTH_RADIUS_M),
            lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(lat_deg)))))


def make_item(lat: float, lon: float, alt: float, speed_m_s: float, takeoff: bool = False) -> MissionItem:
    item = MissionItem()
    item.latitude_deg = lat
    item.longitude_deg = lon
    item.relative_altitude_m = alt
    item.speed_m_s = speed_m_s
    item.is_fly_through = False
    item.acceptance_radius_m = 0.5
    item.vehicle_action = MissionItem.VehicleAction.TAKEOFF if takeoff else MissionItem.VehicleAction.NONE
    return item


async def fly(url: str = "udpin://0.0.0.0:14540", clock: Optional[Callable[[], float]] = None,
              log: Callable[[str], None] = print, timeout_s: float = 600.0,
              waypoints=CROSS_SURFACE, speed_m_s: float = 1.0) -> dict:
    """Fly the mission; returns a report (progress seen, deepest depth, final state).

    `clock` is the time base of the timeouts (default wall-clock; the flight tests pass the
    vehicle's simulated clock so the script behaves the same at any SITL speedup)."""
    clock = clock or time.monotonic
    report = {"progress": [], "max_depth_m": 0.0, "statustexts": [], "flight_modes": []}
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(url)
        log("waiting for the vehicle on %s" % url)
        drone = await mavsdk.first_autopilot(timeout_s=60.0)
        if drone is None:
            raise RuntimeError("no autopilot found on %s" % url)
        telemetry = TelemetryAsync(drone)
        action = ActionAsync(drone)
        mission = MissionAsync(drone)

        async def until(cond, what: str, limit_s: float):
            t0 = clock()
            while not await cond():
                if clock() - t0 > limit_s:
                    raise TimeoutError("%s not within %.0f s" % (what, limit_s))
                await asyncio.sleep(0.05)

        async def healthy():
            h = await telemetry.health()
            return h.is_armable and h.is_global_position_ok and h.is_home_position_ok

        async def watch_prearm():
            # Why it is not armable yet: the vehicle says "PreArm: ..." every 30 s (simulated).
            async for st in telemetry.subscribe_status_text():
                if st.text.startswith("PreArm:"):
                    log("waiting for pre-arm checks: %s" % st.text)

        prearm = asyncio.create_task(watch_prearm())
        try:
            await until(healthy, "health armable with home and global position", 60.0)
        finally:
            prearm.cancel()
        home = await telemetry.home()
        log("healthy; home %.7f %.7f" % (home.latitude_deg, home.longitude_deg))

        items = []
        for i, (n, e, alt) in enumerate(waypoints):
            lat, lon = offset(home.latitude_deg, home.longitude_deg, n, e)
            items.append(make_item(lat, lon, alt, speed_m_s, takeoff=(i == 0 and alt > 0)))
        await mission.set_return_to_launch_after_mission(False)
        await mission.upload_mission(MissionPlan(items))
        log("uploaded %d waypoints" % len(items))

        async def watch_progress():
            async for p in mission.subscribe_mission_progress():
                report["progress"].append((p.current, p.total))
                log("progress %d/%d" % (p.current, p.total))

        async def watch_depth():
            async for pos in telemetry.subscribe_position():
                depth = -pos.relative_altitude_m
                if depth > report["max_depth_m"]:
                    report["max_depth_m"] = depth

        async def watch_text():
            async for st in telemetry.subscribe_status_text():
                report["statustexts"].append(st.text)
                log("vehicle: %s" % st.text)

        async def watch_mode():
            async for m in telemetry.subscribe_flight_mode():
                if not report["flight_modes"] or report["flight_modes"][-1] != m.name:
                    report["flight_modes"].append(m.name)

        watchers = [asyncio.create_task(w()) for w in (watch_progress, watch_depth, watch_text, watch_mode)]
        try:
            await action.arm()
            log("armed")
            await mission.start_mission()
            log("mission started")
            last = -1.0
            t0 = clock()
            while not await mission.is_mission_finished():
                if clock() - t0 > timeout_s:
                    raise TimeoutError("mission not finished within %.0f s" % timeout_s)
                if clock() - last >= 2.0:
                    last = clock()
                    pos = await telemetry.position()
                    h = pos.relative_altitude_m
                    log("  %s %.2f m" % ("depth" if h < 0 else "altitude", abs(h)))
                await asyncio.sleep(0.05)
            log("mission finished; landing on the surface")
            await action.land()

            async def disarmed():
                return not await telemetry.armed()
            await until(disarmed, "disarmed after landing", 120.0)
            pos = await telemetry.position()
            report["final_relative_alt_m"] = pos.relative_altitude_m
            report["finished"] = True
            log("landed and disarmed; deepest %.2f m" % report["max_depth_m"])
        finally:
            for w in watchers:
                w.cancel()
            await asyncio.gather(*watchers, return_exceptions=True)
        return report
    finally:
        mavsdk.destroy()


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    url = argv[0] if argv else "udpin://0.0.0.0:14540"
    try:
        asyncio.run(fly(url))
    except Exception as e:  # a user script: say what failed and exit non-zero
        print("error: %s: %s" % (type(e).__name__, e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
