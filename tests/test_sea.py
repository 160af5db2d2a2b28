"""Issue 17: the MAVSDK cross-surface mission of gcs-scripts/mavsdk_mission.py flown over real UDP
with the plant in a sea (`sitl run --overlay params/overlays/sea-state-N.toml`: a JONSWAP sea drawn
from the run's seed, written to STAMP.waves.csv). The firmware knows nothing of the waves but the
clearance its feedback carries; the mission must still fly to the end."""

import asyncio
import pytest

import mavsdk_mission
from uauv.harness import REPO_ROOT


@pytest.mark.parametrize("overlay", ["params/overlays/sea-state-3.toml"])
def test_cross_surface_mission_in_a_sea(sitl_factory, overlay):
    from uauv.harness import free_udp_port

    sitl = sitl_factory(speedup=20, overlays=[REPO_ROOT / overlay])
    port = free_udp_port("0.0.0.0")
    sitl.sdk_port = port
    v = sitl.connect()
    v.start_background_pump()
    assert "waves " in sitl.stdout_text(), sitl.stdout_text()

    log = []
    report = asyncio.run(mavsdk_mission.fly("udpin://0.0.0.0:%d" % port, clock=lambda: v.sim_time_s,
                                            log=log.append, timeout_s=400.0))
    transcript = "\n".join(log)
    assert report.get("finished"), transcript
    assert report["progress"] and report["progress"][-1][0] == report["progress"][-1][1] == 6
    deepest = -min(alt for (_n, _e, alt) in mavsdk_mission.CROSS_SURFACE)
    assert abs(report["max_depth_m"] - deepest) <= 1.5, (report["max_depth_m"], deepest)
    print("%s: deepest %.2f m (waypoint %.1f m)" % (overlay, report["max_depth_m"], deepest))
