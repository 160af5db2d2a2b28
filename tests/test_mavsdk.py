"""MAVSDK 4.x (native binding) flies the cross-surface mission of gcs-scripts/mavsdk_mission.py:
connect on udpin://0.0.0.0:<port>, wait until health says armable with home and global position,
upload six waypoints whose middle four are 3-5 m below the surface, arm, start, follow progress
until finished, see the depth in telemetry, land, disarm."""

import asyncio

import pytest

import mavsdk_mission


# MAVSDK 4.1.0 flies this at any speedup (its timeouts are wall-clock, and so are the vehicle's
# link timers); 1000x and inf are in test_stock_mavsdk.py. 20x here: the speed of a user's run.
@pytest.mark.sitl(speedup=20)
def test_mavsdk_cross_surface_mission(mavsdk_sitl):
    v = mavsdk_sitl.vehicle  # pymavlink on the GCS port: simulated clock and an independent view
    wps = mavsdk_mission.CROSS_SURFACE
    assert len(wps) == 6 and all(-5.0 <= alt <= -3.0 for (_n, _e, alt) in wps[1:-1])
    max_depth_pymavlink = [0.0]

    def clock():
        max_depth_pymavlink[0] = max(max_depth_pymavlink[0], v.depth_m)
        return v.sim_time_s

    log = []
    report = asyncio.run(mavsdk_mission.fly(mavsdk_sitl.url, clock=clock, log=log.append, timeout_s=400.0))
    transcript = "\n".join(log)

    assert report.get("finished"), transcript
    # Progress went all the way (MAVSDK counts its own mission items, 6).
    assert report["progress"], "no mission progress seen:\n" + transcript
    assert report["progress"][-1][0] == report["progress"][-1][1] == 6, report["progress"]
    currents = [c for (c, _t) in report["progress"]]
    assert currents == sorted(currents), "progress went backwards: %s" % currents
    # Depth seen in MAVSDK telemetry (GLOBAL_POSITION_INT.relative_alt < 0) near the deepest waypoint.
    deepest = -min(alt for (_n, _e, alt) in wps)
    assert report["max_depth_m"] >= deepest - 0.75, "deepest in MAVSDK telemetry %.2f m, waypoint %.1f m" % (
        report["max_depth_m"], deepest)
    assert report["max_depth_m"] <= deepest + 1.5, "overshot to %.2f m" % report["max_depth_m"]
    assert abs(report["max_depth_m"] - max_depth_pymavlink[0]) < 0.5
    # Landed on the surface and disarmed.
    assert -0.3 <= report["final_relative_alt_m"] <= 0.3, report["final_relative_alt_m"]
    assert not v.armed
    assert "MISSION" in report["flight_modes"], report["flight_modes"]
    # The arm flips were announced.
    texts = " | ".join(report["statustexts"]).lower()
    assert "water" in texts and "air" in texts, report["statustexts"]
