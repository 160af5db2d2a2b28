"""Offboard attitude setpoints flown by stock MAVSDK 4.x (issue 18 point 3), as MAVSDK's
offboard_attitude example sends them: SET_ATTITUDE_TARGET with a quaternion and a thrust 0..1 (a
PX4's normalised thrust: 0.5 hovers). In air they tilt the vehicle; the
example's 30 deg roll is held within LIM_TILT_A, said; it does not drop to HOLD silently."""

import asyncio
import math

import pytest

from test_offboard_velocity import ATTITUDE, between, sim_sleep, t_of
from uauv.harness import mavsdk_connect


# PX4's normalised thrust with its default hover thrust (MPC_THR_HOVER): 0.5 carries the weight.
HOVER_THRUST = 0.5


@pytest.mark.sitl(speedup=10)
def test_attitude_setpoints_tilt_it_in_air(mavsdk_sitl):
    v = mavsdk_sitl.vehicle
    assert v.set_message_interval(ATTITUDE, 20000) == 0
    v.wait_armable()
    hover = HOVER_THRUST
    tilt_max = math.degrees(v.get_param("LIM_TILT_A"))
    box = v.collect("ATTITUDE", "LOCAL_POSITION_NED")
    marks = {}

    async def session():
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.offboard import OffboardAsync
        from mavsdk.plugins.offboard import Attitude, VelocityNedYaw

        sdk, drone = await mavsdk_connect(mavsdk_sitl.url)
        try:
            action, offboard = ActionAsync(drone), OffboardAsync(drone)
            # Up to ~4 m with a velocity first (the example starts from the ground).
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, -1.5, 0.0))
            await action.arm()
            await offboard.start()
            await sim_sleep(v, 3.0)
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            await sim_sleep(v, 2.0)
            # Roll 15 deg right, thrust enough to stay level-ish (hover / cos 15).
            thrust = hover / math.cos(math.radians(15.0))
            await offboard.set_attitude(Attitude(15.0, 0.0, 0.0, thrust))
            marks["roll"] = v.sim_time_s
            marks["roll_end"] = await sim_sleep(v, 2.0)
            # The example's 30 deg: flown at LIM_TILT_A.
            await offboard.set_attitude(Attitude(-30.0, 0.0, 0.0, hover / math.cos(math.radians(tilt_max))))
            marks["limit"] = v.sim_time_s
            marks["limit_end"] = await sim_sleep(v, 1.5)
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            await sim_sleep(v, 3.0)
        finally:
            sdk.destroy()

    asyncio.run(session())
    texts = v.statustexts()
    late = [m for m in between(box, "ATTITUDE", marks["roll"] + 1.0, marks["roll_end"])]
    rolls = [math.degrees(m.roll) for m in late]
    assert late and all(abs(r - 15.0) < 3.0 for r in rolls), "roll %s" % [round(r, 1) for r in rolls[::10]]
    # A right roll flies east (NED y grows), and the vehicle stays in the air.
    p0 = [m for m in box if m.get_type() == "LOCAL_POSITION_NED" and t_of(m) >= marks["roll"]][0]
    p1 = [m for m in box if m.get_type() == "LOCAL_POSITION_NED" and t_of(m) >= marks["roll_end"]][0]
    assert p1.vy > 0.5 and p1.y > p0.y + 0.3, "east %.2f -> %.2f m at %.2f m/s" % (p0.y, p1.y, p1.vy)
    assert -p1.z > 1.0, "down to %.2f m" % -p1.z
    late = between(box, "ATTITUDE", marks["limit"] + 0.8, marks["limit_end"])
    rolls = [math.degrees(m.roll) for m in late]
    assert late and all(abs(r + tilt_max) < 3.0 for r in rolls), "roll %s, limit %.1f" % (
        [round(r, 1) for r in rolls[::10]], tilt_max)
    assert any(t.startswith("Offboard: attitude held within LIM_TILT_A") for t in texts), texts
    # Never dropped out of Offboard, nothing refused.
    assert [m for (_t, m) in v.state.modes_seen if m == "HOLD" and _t > marks["roll"]] == [], v.state.modes_seen
    assert not any("refused" in t for t in texts), texts
