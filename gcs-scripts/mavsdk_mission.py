#!/usr/bin/env python3
"""Fly a cross-surface mission with MAVSDK 4.x (the native binding, `from mavsdk.asyncio import
Mavsdk`): take off from the water, dive through the surface to 3-5 m depth, climb back out, land.

    ./mavsdk_mission.py                          # SITL default: udpin://0.0.0.0:14540
    ./mavsdk_mission.py udpin://0.0.0.0:14541    # e.g. the SITL started with --instance 1
    ./mavsdk_mission.py --sysid 2                # several vehicles send here: fly system 2

It prints the vehicle it flies (system id, home, firmware version) and refuses to guess when
several vehicles answer on the URL. (MAVLink signing is not offered here: use fly_mission.py
with --signing-key for a vehicle with signing on.)

MAVSDK 4.x calls the C++ library in-process through ctypes (libcmavsdk.so ships in the wheel):
there is no mavsdk_server to start and no gRPC. Each plugin is a class built from a System,
e.g. `TelemetryAsync(system)`; streams are async generators (`subscribe_*`).

The mission is six waypoints relative to the home position: one in the air, four at 3-5 m
depth, one in the air; MAVSDK sends it as MISSION_ITEM_INT with relative altitudes, negative
below the surface. The vehicle runs the arm-flip sequence itself where a leg crosses the surface.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import sys
import time
from pathlib import Path
from typing import Callable, Optional

try:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.info import InfoAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
except ImportError as e:  # mavsdk missing: the wrong Python
    # Run as ./mavsdk_mission.py by a Python without the packages: the repository's .venv has them.
    venv = Path(__file__).resolve().parent.parent / ".venv" / "bin" / "python"
    if venv.exists() and not os.environ.get("UAUV_VENV_REEXEC"):
        os.environ["UAUV_VENV_REEXEC"] = "1"
        os.execv(str(venv), [str(venv), str(Path(__file__).resolve())] + sys.argv[1:])
    sys.exit("error: %s; run it with the repository's virtual environment (.venv/bin/python %s; "
             "see gcs-scripts/README.md)" % (e, Path(__file__).name))

START_HINT = "start the SITL with ./scripts/sitl.sh (from the repository; --instance N for vehicle N)"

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


async def choose_autopilot(mavsdk, url: str, sysid: Optional[int], wait_s: float,
                           log: Callable[[str], None], settle_s: float = 1.5):
    """The autopilot to fly: system `sysid`, or the only one that answers on `url` (after a
    heartbeat period, `settle_s`, to hear any other); several without `sysid` is an error."""
    t0 = time.monotonic()
    next_note = t0 + 3.0
    first_seen = None
    while True:
        found = {}
        for system in await mavsdk.get_systems():
            if await system.has_autopilot():
                found[await system.get_system_id()] = system
        now = time.monotonic()
        if sysid is not None and sysid in found:
            return found[sysid]
        if sysid is None and found:
            if len(found) > 1:
                raise RuntimeError("several vehicles answer on %s: systems %s; choose one with --sysid N"
                                   % (url, ", ".join(map(str, sorted(found)))))
            first_seen = first_seen or now
            if now - first_seen >= settle_s:
                return next(iter(found.values()))
        if now - t0 > wait_s:
            heard = " (heard systems %s)" % ", ".join(map(str, sorted(found))) if found else ""
            raise RuntimeError("no %s on %s within %.0f s%s; %s"
                               % ("system %d" % sysid if sysid is not None else "autopilot", url,
                                  wait_s, heard, START_HINT))
        if now >= next_note:
            log("still waiting for %s on %s (%.0f of %.0f s); %s"
                % ("system %d" % sysid if sysid is not None else "an autopilot", url, now - t0,
                   wait_s, START_HINT))
            next_note = now + 5.0
        await asyncio.sleep(0.1)


async def fly(url: str = "udpin://0.0.0.0:14540", clock: Optional[Callable[[], float]] = None,
              log: Callable[[str], None] = print, timeout_s: float = 600.0,
              waypoints=CROSS_SURFACE, speed_m_s: float = 1.0, sysid: Optional[int] = None,
              wait_s: float = 60.0) -> dict:
    """Fly the mission; returns a report (progress seen, deepest depth, final state).

    `clock` is the time base of the timeouts (default wall-clock; the flight tests pass the
    vehicle's simulated clock so the script behaves the same at any SITL speedup)."""
    clock = clock or time.monotonic
    report = {"progress": [], "max_depth_m": 0.0, "statustexts": [], "flight_modes": []}
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(url)
        log("waiting for the vehicle on %s" % url)
        drone = await choose_autopilot(mavsdk, url, sysid, wait_s, log)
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
        try:
            v = (await InfoAsync(drone).get_version())
            firmware = "%d.%d.%d" % (v.flight_sw_major, v.flight_sw_minor, v.flight_sw_patch)
        except Exception as e:  # the identity line must not stop the flight
            firmware = "unknown (%s)" % e
        log("vehicle: system %d, firmware %s, home %.7f, %.7f, %.1f m AMSL; healthy"
            % (await drone.get_system_id(), firmware, home.latitude_deg, home.longitude_deg,
               home.absolute_altitude_m))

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
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("url", nargs="?", default="udpin://0.0.0.0:14540",
                    help="MAVSDK connection URL (default %(default)s)")
    ap.add_argument("--sysid", type=int, default=None, metavar="N",
                    help="fly MAVLink system N (default: the one autopilot that answers)")
    ap.add_argument("--wait", type=float, default=60.0, metavar="S",
                    help="wait this many wall seconds for the vehicle (default %(default)s)")
    args = ap.parse_args(argv)
    try:
        asyncio.run(fly(args.url, sysid=args.sysid, wait_s=args.wait))
    except Exception as e:  # a user script: say what failed and exit non-zero
        print("error: %s: %s" % (type(e).__name__, e), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
