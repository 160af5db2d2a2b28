"""Offboard velocity setpoints flown by stock MAVSDK 4.x (issue 18 point 1, and point 2's moving
target), as MAVSDK's offboard_velocity_ned / offboard_velocity_body / offboard_from_csv examples
send them: SET_POSITION_TARGET_LOCAL_NED in LOCAL_NED and BODY_NED with the velocity type masks.

What is asserted is PX4's meaning: zero velocity stops the vehicle within its braking distance
(v^2 / (2 a) with a = g tan(LIM_TILT_A) / 2, the reference's deceleration, plus the reference's
leash to the vehicle, VELOCITY_LEASH_M, docs/mavlink.md "Offboard"), measured from the moment the
vehicle's reference (POSITION_TARGET_LOCAL_NED) starts braking; a yaw rate turns it; a heading
step settles at the heading asked for, the short way; a stream started while floating does not
flip the arms; a streamed position + velocity is followed within a small lag.
"""

import asyncio
import math

import pytest

from uauv.harness import mavsdk_connect

G_M_S2 = 9.81
# firmware-core/src/autopilot/navigator.rs VELOCITY_LEASH_M[0]: how far the reference may be
# from the vehicle in air.
LEASH_AIR_M = 0.5
POSITION_TARGET_LOCAL_NED, LOCAL_POSITION_NED, ATTITUDE = 85, 32, 30


def braking_m(v, speed_m_s: float) -> float:
    """Braking distance from `speed_m_s` with the vehicle's own limits (its parameters)."""
    accel = 0.5 * G_M_S2 * math.tan(v.get_param("LIM_TILT_A"))
    return speed_m_s ** 2 / (2.0 * accel) + LEASH_AIR_M


def stream_fast(v):
    for msg_id in (POSITION_TARGET_LOCAL_NED, LOCAL_POSITION_NED, ATTITUDE):
        assert v.set_message_interval(msg_id, 20000) == 0  # 50 Hz, MAV_RESULT_ACCEPTED


async def sim_sleep(v, seconds: float) -> float:
    """Wait `seconds` of simulated time (MAVSDK streams the setpoint meanwhile); the end time."""
    end = v.sim_time_s + seconds
    while v.sim_time_s < end:
        await asyncio.sleep(0.005)
    return v.sim_time_s


def t_of(m) -> float:
    return m.time_boot_ms * 1e-3


def between(box, mtype, t0, t1):
    return [m for m in box if m.get_type() == mtype and t0 <= t_of(m) <= t1]


def position_at(box, t):
    """LOCAL_POSITION_NED (north, east, down) nearest after simulated time t."""
    for m in box:
        if m.get_type() == "LOCAL_POSITION_NED" and t_of(m) >= t:
            return (m.x, m.y, m.z)
    raise AssertionError("no position after t=%.2f" % t)


def check_stop(v, box, t_zero, t_end, axis, speed_m_s, what):
    """After zero velocity was sent at t_zero: the reference brakes, the vehicle stops within
    its braking distance from where it was when braking began, and stays stopped."""
    comp = lambda m: (m.vx, m.vy, m.vz)[axis]  # noqa: E731
    targets = between(box, "POSITION_TARGET_LOCAL_NED", t_zero, t_end)
    braking = [m for m in targets if abs(comp(m)) < abs(speed_m_s) - 0.05]
    assert braking, "%s: the reference never braked (%s)" % (
        what, [round(comp(m), 2) for m in targets[:10]])
    t_brake = t_of(braking[0])
    p0 = position_at(box, t_brake)
    poses = between(box, "LOCAL_POSITION_NED", t_brake, t_end)
    sign = 1.0 if speed_m_s > 0 else -1.0
    travelled = max(sign * (m.x, m.y, m.z)[axis] for m in poses) - sign * p0[axis]
    limit = braking_m(v, abs(speed_m_s))
    assert travelled <= limit, "%s: went on %.2f m after braking began, braking distance %.2f m" % (
        what, travelled, limit)
    last = poses[-1]
    assert math.hypot(last.vx, last.vy) < 0.1 and abs(last.vz) < 0.1, (
        "%s: still moving at %.2f %.2f %.2f m/s" % (what, last.vx, last.vy, last.vz))
    # Stopped where it stopped, not drifting back or on (last second).
    late = [m for m in poses if t_of(m) >= t_end - 1.0]
    spread = max(abs((m.x, m.y, m.z)[axis] - last_axis) for m in late for last_axis in [(last.x, last.y, last.z)[axis]])
    assert spread < 0.1, "%s: moved %.2f m in the last second" % (what, spread)
    return travelled


@pytest.mark.sitl(speedup=10)
def test_velocity_ned_from_floating_stops_within_braking_distance_and_turns(mavsdk_sitl):
    v = mavsdk_sitl.vehicle
    stream_fast(v)
    v.wait_armable()
    box = v.collect("POSITION_TARGET_LOCAL_NED", "LOCAL_POSITION_NED", "ATTITUDE")
    marks = {}

    async def session():
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.offboard import OffboardAsync
        from mavsdk.plugins.offboard import VelocityBodyYawspeed, VelocityNedYaw

        sdk, drone = await mavsdk_connect(mavsdk_sitl.url)
        try:
            action, offboard = ActionAsync(drone), OffboardAsync(drone)
            # As the example: a zero setpoint first, arm, start offboard while floating.
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            await action.arm()
            await offboard.start()
            marks["float"] = v.sim_time_s
            marks["float_end"] = await sim_sleep(v, 3.0)
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, -1.5, 0.0))
            marks["climb_stop"] = await sim_sleep(v, 3.0)
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            marks["climb_end"] = await sim_sleep(v, 4.0)
            await offboard.set_velocity_ned(VelocityNedYaw(2.0, 0.0, 0.0, 0.0))
            marks["north_stop"] = await sim_sleep(v, 5.0)
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            marks["north_end"] = await sim_sleep(v, 5.0)
            # A 90 deg heading step (face east).
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 90.0))
            marks["yaw_end"] = await sim_sleep(v, 6.0)
            # Body frame: 1 m/s forward turning right at 30 deg/s, as offboard_velocity_body.
            await offboard.set_velocity_body(VelocityBodyYawspeed(1.0, 0.0, 0.0, 30.0))
            marks["circle"] = v.sim_time_s
            marks["circle_end"] = await sim_sleep(v, 6.0)
            await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
            await sim_sleep(v, 1.0)
        finally:
            sdk.destroy()

    asyncio.run(session())
    texts = v.statustexts()

    # Started floating: no flip, no dive, the controller stayed in AIR.
    floating = between(box, "LOCAL_POSITION_NED", marks["float"], marks["float_end"])
    assert floating and max(m.z for m in floating) < 0.25, "went under: %.2f m" % max(m.z for m in floating)
    assert not any("flip" in t.lower() or "underwater" in t.lower() for t in texts), texts
    assert "WATER" not in (v.state.medium_mode or "")

    # Climb at 1.5 m/s, then zero: stops within the braking distance.
    up = check_stop(v, box, marks["climb_stop"], marks["climb_end"], 2, -1.5, "climb")
    alt = -position_at(box, marks["climb_end"])[2]
    assert alt > 2.5, "climbed only to %.2f m" % alt
    # North at 2 m/s (MAVSDK's offboard_velocity_ned speed), then zero.
    north = between(box, "LOCAL_POSITION_NED", marks["north_stop"] - 1.0, marks["north_stop"])
    assert min(m.vx for m in north) > 1.8, "not at 2 m/s: %s" % [round(m.vx, 2) for m in north]
    fwd = check_stop(v, box, marks["north_stop"], marks["north_end"], 0, 2.0, "north")
    print("stopped %.2f m after a 1.5 m/s climb, %.2f m after 2 m/s north" % (up, fwd))

    # Heading step 0 -> 90 deg settles at 90 deg (ATTITUDE.yaw NED), never the long way round
    # (through -90, to 278 as before), overshooting by little (the yaw law's own, ~10 deg).
    att = between(box, "ATTITUDE", marks["north_end"], marks["yaw_end"])
    yaws = [math.degrees(m.yaw) for m in att]
    assert all(-5.0 <= y <= 115.0 for y in yaws), "left [-5, 115] deg: %s" % [round(y) for y in yaws[::10]]
    assert abs(yaws[-1] - 90.0) < 3.0, "settled at %.1f deg" % yaws[-1]

    # 30 deg/s yaw rate: turned 180 deg in 6 s while flying forward (a circle, not a line).
    att = between(box, "ATTITUDE", marks["circle"], marks["circle_end"])
    turned = 0.0
    for a, b in zip(att, att[1:]):
        turned += math.degrees(math.remainder(b.yaw - a.yaw, 2 * math.pi))
    assert 150.0 <= turned <= 190.0, "turned %.0f deg in 6 s at 30 deg/s" % turned
    p0, p1 = position_at(box, marks["circle"]), position_at(box, marks["circle_end"])
    chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
    # Half a circle at 1 m/s, 30 deg/s: radius 1.9 m, chord 3.8 m (a straight line: 6 m).
    assert chord < 4.8, "flew %.1f m straight" % chord


@pytest.mark.sitl(speedup=10)
def test_position_velocity_stream_follows_a_moving_target(mavsdk_sitl):
    """offboard_from_csv's case: a position + velocity trajectory at 1.55 m/s, streamed at 20 Hz,
    is followed within a small lag (the feed-forward used, up to the limits)."""
    v = mavsdk_sitl.vehicle
    stream_fast(v)
    v.wait_armable()
    box = v.collect("LOCAL_POSITION_NED")
    speed, alt = 1.55, 3.0
    sent = []

    async def session():
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.offboard import OffboardAsync
        from mavsdk.plugins.offboard import PositionNedYaw, VelocityNedYaw

        sdk, drone = await mavsdk_connect(mavsdk_sitl.url)
        try:
            action, offboard = ActionAsync(drone), OffboardAsync(drone)
            await offboard.set_position_velocity_ned(PositionNedYaw(0.0, 0.0, -alt, 0.0),
                                                     VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            await action.arm()
            await offboard.start()
            await sim_sleep(v, 8.0)
            t0 = v.sim_time_s
            # The trajectory, sent each 0.05 s of simulated time for 12 s.
            while v.sim_time_s - t0 < 12.0:
                t = v.sim_time_s - t0
                n = speed * t
                await offboard.set_position_velocity_ned(PositionNedYaw(n, 0.0, -alt, 0.0),
                                                         VelocityNedYaw(speed, 0.0, 0.0, 0.0))
                sent.append((v.sim_time_s, t0))
                await sim_sleep(v, 0.05)
        finally:
            sdk.destroy()

    asyncio.run(session())
    t0 = sent[0][1]
    # Over the last 4 s: behind the trajectory's point of that moment by little, at its speed.
    late = between(box, "LOCAL_POSITION_NED", t0 + 8.0, t0 + 12.0)
    lags = [speed * (t_of(m) - t0) - m.x for m in late]
    assert late and max(abs(x) for x in lags) < 0.5, "lag %.2f .. %.2f m" % (min(lags), max(lags))
    mean_vx = sum(m.vx for m in late) / len(late)
    assert abs(mean_vx - speed) < 0.05, "flew at %.2f m/s" % mean_vx
    assert all(abs(m.vx - speed) < 0.3 for m in late), [round(m.vx, 2) for m in late[::10]]
    assert all(abs(m.z + alt) < 0.3 and abs(m.y) < 0.3 for m in late)
