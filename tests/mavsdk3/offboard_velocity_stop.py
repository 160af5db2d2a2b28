#!/usr/bin/env python3
"""A MAVSDK-Python 3.x (gRPC binding) script in the style of MAVSDK's examples/offboard_velocity_ned.py
(tag 3.15.3): arm floating, start offboard with a zero setpoint, climb at 1 m/s, fly north at 2 m/s,
then command zero velocity and wait. Run with the 3.x venv (uauv.harness.run_mavsdk3):

    offboard_velocity_stop.py URL SPEEDUP

URL is where to listen (udpin://0.0.0.0:PORT); SPEEDUP the SITL's --speedup, so that the waits (wall
clock, as in the examples) last the simulated seconds they are meant to. Prints what it did; exit 0
when every call succeeded. tests/test_offboard_mavsdk3.py checks the flight."""

import asyncio
import sys

from mavsdk import System
from mavsdk.offboard import OffboardError, VelocityNedYaw


async def run(url: str, speedup: float) -> int:
    def sim_s(s: float) -> float:
        return s / speedup

    drone = System()
    await drone.connect(system_address=url)
    async for state in drone.core.connection_state():
        if state.is_connected:
            print("connected", flush=True)
            break
    async for health in drone.telemetry.health():
        if health.is_global_position_ok and health.is_home_position_ok and health.is_armable:
            print("healthy", flush=True)
            break
    # The example's order: arm, then the initial setpoint, then start.
    await drone.action.arm()
    await drone.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    try:
        await drone.offboard.start()
    except OffboardError as error:
        print("offboard start failed: %s" % error._result.result, flush=True)
        await drone.action.disarm()
        return 1
    print("offboard started", flush=True)
    await drone.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, -1.0, 0.0))
    await asyncio.sleep(sim_s(3.0))
    await drone.offboard.set_velocity_ned(VelocityNedYaw(2.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(sim_s(6.0))
    print("zero velocity", flush=True)
    await drone.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(sim_s(6.0))
    async for pv in drone.telemetry.position_velocity_ned():
        print("stopped at north %.2f m, %.2f m/s" % (pv.position.north_m, pv.velocity.north_m_s), flush=True)
        break
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(run(sys.argv[1], float(sys.argv[2]))))
