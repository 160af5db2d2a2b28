"""The worked example of docs/flight-tests.md, kept here so it stays true."""

import pytest
from uauv import mission as ml


@pytest.mark.sitl(speedup=20)
def test_dive_to_two_metres_and_surface(vehicle):
    items = vehicle.offsets([(0, 0, -1.0), (4, 0, -2.0)]) + [ml.land()]   # north, east, alt (< 0: depth)
    vehicle.fly_mission(items, timeout_s=120)      # upload, wait pre-arm, arm, MISSION_START, wait COMPLETE
    vehicle.wait_disarmed(60)                      # NAV_LAND surfaces and disarms
    assert max(s.down_m for s in vehicle.trajectory) > 1.4   # 2 m, less the 0.5 m acceptance radius
