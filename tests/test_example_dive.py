"""The worked example of docs/flight-tests.md, kept here so it stays true."""

import math

import pytest
from uauv import mission as ml


@pytest.mark.sitl(speedup=20)
def test_dive_to_two_metres_and_surface(vehicle):
    v = vehicle
    wps = [(0, 0, -1.0), (4, 0, -2.0)]                 # north, east, alt (< 0: depth)
    v.fly_mission(v.offsets(wps) + [ml.land()], timeout_s=120)  # upload, arm, start, wait COMPLETE
    v.wait_disarmed(60)                                # NAV_LAND surfaces and disarms
    v.wait_time(1.0)
    acc = v.get_param("NAV_ACC_RAD")                   # "reached" starts this close (0.5 m)
    texts = v.statustexts()

    # Each waypoint reached where it is (NED: down is depth); +0.2 m for the 10 Hz position samples.
    for seq, (n, e, alt) in enumerate(wps):
        at = v.position_at(v.state.reached_at[seq])
        assert math.dist(at, (n, e, -alt)) <= acc + 0.2, "waypoint %d reached at %s" % (seq, at)
    # Down to 2 m (the mission moves on within the acceptance radius), not past it.
    deepest = max(s.down_m for s in v.trajectory)
    assert 2.0 - acc <= deepest <= 2.25, "deepest %.2f m" % deepest
    # Under water all along the leg, below the transition layer (eps = 0.25 m).
    leg = [s for s in v.trajectory if v.state.reached_at[0] <= s.t_s <= v.state.reached_at[1]]
    assert min(s.down_m for s in leg) > 0.25, "came up to the surface between the waypoints"
    # The firmware changed medium both ways: into WATER, then out of it for NAV_LAND.
    assert "underwater" in texts and "leaving water: arms flipping" in texts, texts
    assert texts.index("underwater") < texts.index("leaving water: arms flipping"), texts
    # Surfaced, did not fly: floating where it came up, above the last waypoint, disarmed.
    assert max(-s.down_m for s in v.trajectory) < 0.5, "rose into the air"
    assert abs(v.rel_alt_m) <= 0.3, "ended at %.2f m, not on the surface" % v.rel_alt_m
    north, east, _ = v.state.local_ned_m
    assert math.hypot(north - 4, east) <= acc + 0.2, "surfaced at %.2f N %.2f E" % (north, east)
    assert "Disarmed: landed on the surface" in texts and not v.armed, texts
