"""Issue 8 item 5: the MAVSDK cross-surface mission of gcs-scripts/mavsdk_mission.py flown on a
vehicle that is not the firmware's model: the plant gets params/overlays/seawater.toml, then
params/overlays/payload-200g.toml, while the firmware keeps the nominal model
(`sitl run --firmware-model nominal`, the harness's `firmware_model=`). The robust laws (on by
default) must fly it to the end with the tracking error bounded: the depth reached within 0.5 m of
the deepest waypoint (test_mavsdk.py allows 1.5 m past it with the plant's model) and back on the
surface at the end."""

import asyncio
import pytest

import mavsdk_mission
from uauv.harness import REPO_ROOT

OVERLAYS = ["params/overlays/seawater.toml", "params/overlays/payload-200g.toml"]

@pytest.mark.parametrize("overlay", OVERLAYS)
def test_cross_surface_mission_on_a_vehicle_that_is_not_its_model(sitl_factory, overlay):
    from uauv.harness import free_udp_port

    sitl = sitl_factory(speedup=20, overlays=[REPO_ROOT / overlay], firmware_model="nominal")
    port = free_udp_port("0.0.0.0")
    sitl.sdk_port = port
    v = sitl.connect()
    v.start_background_pump()
    assert "firmware vehicle model: the bundled vehicle" in sitl.stdout_text()

    log = []
    report = asyncio.run(mavsdk_mission.fly("udpin://0.0.0.0:%d" % port, clock=lambda: v.sim_time_s,
                                            log=log.append, timeout_s=400.0))
    transcript = "\n".join(log)
    assert report.get("finished"), transcript
    assert report["progress"] and report["progress"][-1][0] == report["progress"][-1][1] == 6
    deepest = -min(alt for (_n, _e, alt) in mavsdk_mission.CROSS_SURFACE)
    assert abs(report["max_depth_m"] - deepest) <= 0.5, (report["max_depth_m"], deepest)
    assert -0.3 <= report["final_relative_alt_m"] <= 0.3, report["final_relative_alt_m"]
    assert not v.armed
    print("%s: deepest %.2f m (waypoint %.1f m)" % (overlay, report["max_depth_m"], deepest))
