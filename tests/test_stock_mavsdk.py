"""Stock MAVSDK 4.1.0 (native binding) against the vehicle's PX4 identity: Action's takeoff and
RTL altitude getters and setters and its speed setter (PX4's MIS_TAKEOFF_ALT, RTL_RETURN_ALT;
MPC_XY_CRUISE through Param), parameter refusals reported with their reason at once, and the
cross-surface mission of gcs-scripts/mavsdk_mission.py at --speedup 1000 and as fast as the
machine runs (MAVSDK retries in wall time; the vehicle's transfer timers are wall-clock too).
"""

import asyncio

import pytest

import fw_table
import mavsdk_mission
from uauv.harness import mavsdk_connect


def _default(name: str) -> float:
    return fw_table.by_name()[name].default


def test_action_altitudes_speed_and_px4_parameters(mavsdk_sitl):
    v = mavsdk_sitl.vehicle

    async def session():
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.param import ParamAsync
        from mavsdk.plugins.param import ParamError, ParamResult

        sdk, drone = await mavsdk_connect(mavsdk_sitl.url)
        try:
            action, param = ActionAsync(drone), ParamAsync(drone)
            got = {"takeoff": await action.get_takeoff_altitude(),
                   "rtl": await action.get_return_to_launch_altitude(),
                   "cruise": await param.get_param_float("MPC_XY_CRUISE")}
            await action.set_takeoff_altitude(4.0)
            await action.set_return_to_launch_altitude(12.0)
            await param.set_param_float("MPC_XY_CRUISE", 1.5)
            await action.set_current_speed(2.0)
            got["takeoff_after"] = await action.get_takeoff_altitude()
            got["rtl_after"] = await action.get_return_to_launch_altitude()
            # Refusals: the reason, not TIMEOUT.
            refused = {}
            for key, call in (("range", param.set_param_int("FS_LINK_ACT", 7)),
                              ("type", param.set_param_int("NAV_RTL_ALT", 7)),
                              ("unknown", param.set_param_float("NO_SUCH_PARAM", 1.0)),
                              ("alias_range", action.set_return_to_launch_altitude(500.0))):
                try:
                    await call
                    refused[key] = "accepted"
                except ParamError as e:
                    refused[key] = e.result
                except Exception as e:  # ActionError carries Action's own result
                    refused[key] = getattr(e, "result", e)
            return got, refused, ParamResult
        finally:
            sdk.destroy()

    got, refused, ParamResult = asyncio.run(session())
    # The aliases read the vehicle's own parameters ...
    assert got["takeoff"] == pytest.approx(_default("NAV_TKO_ALT"))
    assert got["rtl"] == pytest.approx(_default("NAV_RTL_ALT"))
    assert got["cruise"] == pytest.approx(_default("NAV_CRUISE_SPD"))
    # ... and write them.
    assert got["takeoff_after"] == pytest.approx(4.0) and got["rtl_after"] == pytest.approx(12.0)
    assert v.get_param("NAV_TKO_ALT") == pytest.approx(4.0)
    assert v.get_param("NAV_RTL_ALT") == pytest.approx(12.0)
    assert v.get_param("NAV_CRUISE_SPD") == pytest.approx(1.5)
    assert refused["range"] == ParamResult.VALUE_OUT_OF_RANGE, refused
    assert refused["type"] == ParamResult.TYPE_MISMATCH, refused
    assert refused["unknown"] == ParamResult.DOES_NOT_EXIST, refused
    assert refused["alias_range"] != "accepted", refused
    assert v.get_param("FS_LINK_ACT") == _default("FS_LINK_ACT")
    assert v.get_param("NAV_RTL_ALT") == pytest.approx(12.0)


def _fly_cross_surface(mavsdk_sitl):
    v = mavsdk_sitl.vehicle

    def clock():
        return v.sim_time_s

    log = []
    report = asyncio.run(mavsdk_mission.fly(mavsdk_sitl.url, clock=clock, log=log.append, timeout_s=400.0))
    transcript = "\n".join(log)
    assert report.get("finished"), transcript
    assert report["progress"] and report["progress"][-1][0] == report["progress"][-1][1] == 6, transcript
    deepest = -min(alt for (_n, _e, alt) in mavsdk_mission.CROSS_SURFACE)
    assert report["max_depth_m"] >= deepest - 0.75, transcript
    assert -0.3 <= report["final_relative_alt_m"] <= 0.3, transcript
    # The observer agrees (it may lag behind MAVSDK at these speedups: waits for it).
    v.wait_disarmed(30)


@pytest.mark.sitl(speedup=1000)
def test_cross_surface_mission_at_1000x(mavsdk_sitl):
    _fly_cross_surface(mavsdk_sitl)


@pytest.mark.sitl(speedup=float("inf"))
def test_cross_surface_mission_as_fast_as_possible(mavsdk_sitl):
    _fly_cross_surface(mavsdk_sitl)
