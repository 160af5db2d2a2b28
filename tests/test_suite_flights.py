"""The flight suite, nominal flights (issue 5): each test starts a fresh SITL at SUITE_SPEEDUP,
flies over MAVLink and checks what happened. Every timeout is simulated time."""

import json
import sys
from pathlib import Path

import pytest

import flights as F
from uauv import mission as ml
from uauv.harness import mavlink

speedup = pytest.mark.sitl(speedup=F.SUITE_SPEEDUP)
PLAN = Path(__file__).resolve().parent.parent / "gcs-scripts" / "cross_surface.plan"


def _landed_on_surface(v, timeout_s=90.0):
    v.wait_disarmed(timeout_s)
    v.wait_time(1.0)
    assert -0.3 <= v.rel_alt_m <= 0.3, "disarmed at relative altitude %.2f m, not on the surface" % v.rel_alt_m
    assert v.state.landed_state in (None, mavlink.MAV_LANDED_STATE_ON_GROUND), v.state.landed_state


@speedup
def test_takeoff_from_surface_and_land_back(vehicle):
    v = vehicle
    v.wait_armable(30)
    v.arm()
    start = v.state.local_ned_m
    v.takeoff(3.0)
    v.wait_altitude(2.8, 3.2, timeout_s=30, hold_s=2.0)
    v.wait_medium("air", 5)
    assert v.armed
    v.land()
    v.wait_mode("LAND", 5)
    v.wait_medium("surface", 30)
    _landed_on_surface(v)
    end = v.state.local_ned_m
    assert F.horizontal_m(start, end) < 0.5, "drifted %.2f m during takeoff and landing" % F.horizontal_m(start, end)
    # Floating after landing (arms never flipped: it never entered the water).
    assert "ENTRY_FLIP" not in F.media_sequence(v)


@speedup
def test_air_waypoint_mission(vehicle):
    v = vehicle
    items = F.items_from(v, F.AIR_SQUARE, takeoff=True, land=True)
    t0 = F.start_mission(v, items)
    for seq in range(1, len(items) - 1):
        v.wait_waypoint(seq, timeout_s=40)
    v.wait_mission_complete(60)
    _landed_on_surface(v)
    acc = v.get_param("NAV_ACC_RAD")
    for leg, pos in zip(F.AIR_SQUARE, F.reached_positions(v, range(1, len(items) - 1))):
        assert pos is not None
        d = F.dist3(pos, F.ned_of(leg))
        assert d <= acc + 0.2, "reported reaching %s at %s, %.2f m away (NAV_ACC_RAD %.2f)" % (leg, pos, d, acc)
    flight = F.trajectory_between(v, t0 + 8.0, v.state.reached_at[len(items) - 2])
    lowest = min(-s.down_m for s in flight)
    assert lowest > 1.0, "air mission came down to %.2f m" % lowest
    assert "ENTRY_FLIP" not in F.media_sequence(v), "an air-only mission flipped the arms"


@speedup
def test_dive_only_mission(vehicle):
    v = vehicle
    items = F.items_from(v, F.DIVE_ONLY, takeoff=False, land=True)
    t0 = F.start_mission(v, items)
    v.wait_medium("water", 30)
    for seq in range(len(F.DIVE_ONLY)):
        v.wait_waypoint(seq, timeout_s=60)
    v.wait_mission_complete(90)
    _landed_on_surface(v)
    traj = F.trajectory_between(v, t0, v.sim_time_s)
    highest = max(-s.down_m for s in traj)
    deepest = max(s.down_m for s in traj)
    assert highest < 0.4, "dive-only mission rose to %.2f m above the surface" % highest
    assert 4.5 <= deepest <= 5.6, "deepest %.2f m for a 5 m waypoint" % deepest
    # No air flight: the firmware only goes back to AIR when it surfaces to land at the end.
    last_wp = v.state.reached_at[len(F.DIVE_ONLY) - 1]
    before_end = F.media_sequence(v, t0)
    assert "WATER" in before_end, before_end
    flew = [m for (ts, _s, txt) in v.state.statustexts if t0 <= ts <= last_wp
            for m in F.media_sequence_of(txt)]
    assert "AIR" not in flew, "went to AIR mode during the dive-only legs: %s" % flew


@speedup
def test_cross_medium_mission(vehicle):
    v = vehicle
    items = F.items_from(v, F.CROSS_MEDIUM, takeoff=True, land=True)
    t0 = F.start_mission(v, items)
    v.wait_medium("air", 20)
    v.wait_waypoint(1, 40)
    v.wait_medium("water", 60)
    arm_pwm_underwater = v.wait_message("SERVO_OUTPUT_RAW", 2).servo5_raw
    v.wait_waypoint(3, 90)
    v.wait_medium("air", 60)
    arm_pwm_air = v.wait_message("SERVO_OUTPUT_RAW", 2).servo5_raw
    v.wait_mission_complete(90)
    _landed_on_surface(v)
    assert arm_pwm_underwater > 1900 and arm_pwm_air < 1100, (arm_pwm_underwater, arm_pwm_air)
    seq = F.media_sequence(v, t0)
    for phase in ("ENTRY_DECEL", "ENTRY_FLIP", "ENTRY_DIVE", "WATER", "EXIT_FLIP", "EXIT_ACCEL", "AIR"):
        assert phase in seq, "Figure 5 phase %s never announced; saw %s" % (phase, seq)
    assert seq.index("WATER") < len(seq) - 1 - seq[::-1].index("EXIT_FLIP")
    assert "SURFACE" not in seq, "a nominal crossing fell back to SURFACE: %s" % seq
    deepest = max(s.down_m for s in F.trajectory_between(v, t0, v.sim_time_s))
    assert 1.6 <= deepest <= 2.6, "deepest %.2f m for 2 m legs" % deepest


@speedup
def test_rtl_from_underwater(vehicle):
    v = vehicle
    legs = [(0.0, 0.0, -1.0), (5.0, 0.0, -3.0)]
    items = F.items_from(v, legs, takeoff=False, land=False)
    items[-1].params = (60.0,) + tuple(items[-1].params[1:])  # hold at the deep point
    F.start_mission(v, items)
    v.wait_waypoint(0, 60)
    v.wait_depth(2.6, 3.4, 60, hold_s=2.0)  # holding at the deep point (MISSION_ITEM_REACHED comes after the hold)
    v.rtl()
    v.wait_mode("RTL", 5)
    _landed_on_surface(v, 180)
    home_ned = (0.0, 0.0, 0.0)
    d = F.horizontal_m(v.state.local_ned_m, home_ned)
    assert d < 1.0, "RTL ended %.2f m from home" % d


@speedup
def test_hold_then_resume_mid_mission(vehicle):
    v = vehicle
    legs = [(4.0, 0.0, 3.0), (10.0, 0.0, 3.0), (10.0, 4.0, 3.0)]
    items = F.items_from(v, legs, takeoff=True, land=True)
    F.start_mission(v, items)
    v.wait_waypoint(1, 40)
    v.wait_time(2.0)  # on the way to item 2
    assert 2 not in v.state.reached
    v.set_mode("HOLD")
    v.wait_time(3.0)  # settle
    p0 = v.state.local_ned_m
    v.wait_time(5.0)
    p1 = v.state.local_ned_m
    assert F.dist3(p0, p1) < 0.3, "moved %.2f m in 5 s of Hold" % F.dist3(p0, p1)
    assert v.state.mission_seq == 2, "current item %s during Hold" % v.state.mission_seq
    assert F.horizontal_m(p1, F.ned_of(legs[1])) > 1.0, "Hold did not stop short of the waypoint"
    reached_before = list(v.state.reached)
    v.set_mode("MISSION")
    v.wait_waypoint(2, 40)
    v.wait_mission_complete(60)
    _landed_on_surface(v)
    assert v.state.reached[:len(reached_before)] == reached_before
    assert v.state.reached.count(1) == 1, "item 1 flown again after resuming: %s" % v.state.reached


@pytest.mark.sitl(speedup=F.SUITE_SPEEDUP)
def test_qgc_plan_flown_as_is(sitl_factory):
    """gcs-scripts/cross_surface.plan, exactly as QGroundControl saved it, flown by the pymavlink
    flyer script (as a user would), with the harness watching on the SDK port."""
    import subprocess
    doc = json.loads(PLAN.read_text())
    home = doc["mission"]["plannedHomePosition"]
    sitl = sitl_factory(speedup=F.SUITE_SPEEDUP, args=["--home", "%.8f,%.8f,%.2f" % tuple(home)])
    v = sitl.connect(side="sdk")
    v.wait_armable(30)
    flyer = Path(__file__).resolve().parent.parent / "gcs-scripts" / "fly_mission.py"
    proc = subprocess.Popen([sys.executable, str(flyer), "--plan", str(PLAN),
                             "--connect", "udpin:127.0.0.1:%d" % sitl.gcs_port, "--timeout", "400"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # Watch the flight in simulated time while the script flies it.
        v.wait_mode("MISSION", 60)
        t0 = v.sim_time_s
        v.wait_medium("water", 120)
        v.wait_medium("air", 120)
        v.wait_disarmed(200)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "mission" in out and "depth" in out, out
    items = ml.read_plan(PLAN)
    nav = [i for i, it in enumerate(items) if it.command in (ml.NAV_WAYPOINT, ml.NAV_TAKEOFF)]
    assert set(nav) <= set(v.state.reached), "items reached %s, plan NAV items %s" % (v.state.reached, nav)
    deepest = max(s.down_m for s in F.trajectory_between(v, t0, v.sim_time_s))
    plan_deepest = -ml.min_altitude(items)
    assert abs(deepest - plan_deepest) < 0.6, "deepest %.2f m, plan %.2f m" % (deepest, plan_deepest)
    assert -0.3 <= v.rel_alt_m <= 0.3


def _mean_altitude(v, settle_s=8.0, window_s=3.0):
    v.wait_time(settle_s)
    t1 = v.sim_time_s
    xs = [s.up_m for s in v.trajectory if s.t_s > t1 - window_s]
    return sum(xs) / len(xs)


@speedup
def test_gains_changed_in_flight_take_effect(vehicle):
    """Hovering at 3 m against a constant 3 N downward force (SIM_DF_Z, the d_F of eq. (7)), the
    air altitude loop settles where its boundary layer balances the force: inside the layer the
    switching term is lam * s / delta (eq. (27)), so s = delta d / lam and, with de/dt = 0, the
    altitude error is e = s / k1 = delta d / (lam k1). Changing SMC_AZ_K1 to k1/4 in flight must
    make the sag about 4 times larger (asserted: 2.5x to 6x), and restoring it must bring the
    sag back (within 30 %). That is the paper's law (SMC_A_ROBUST = 0); switched back on in
    flight, the robust law's integral takes the sag away (docs/control.md)."""
    v = vehicle
    v.set_params({"SMC_A_ROBUST": 0})
    v.wait_armable(30)
    v.arm()
    v.takeoff(3.0)
    v.wait_altitude(2.9, 3.1, 30, hold_s=3.0)
    k1 = v.get_param("SMC_AZ_K1")
    v.set_params({"SIM_DF_Z": -3.0})
    sag_default = 3.0 - _mean_altitude(v)
    v.set_params({"SMC_AZ_K1": k1 / 4.0})
    sag_soft = 3.0 - _mean_altitude(v)
    v.set_params({"SMC_AZ_K1": k1})
    sag_back = 3.0 - _mean_altitude(v)
    v.set_params({"SMC_A_ROBUST": 1})
    sag_robust = 3.0 - _mean_altitude(v)
    v.set_params({"SIM_DF_Z": 0.0})
    assert sag_default > 0.02, "a 3 N push made no measurable sag (%.3f m): disturbance not applied?" % sag_default
    ratio = sag_soft / sag_default
    assert 2.5 <= ratio <= 6.0, "sag %.3f m with SMC_AZ_K1=%.2f, %.3f m with %.3f: ratio %.2f, theory 4" % (
        sag_default, k1, sag_soft, k1 / 4, ratio)
    assert abs(sag_back - sag_default) <= 0.3 * sag_default, "sag %.3f m after restoring k1, %.3f m before" % (
        sag_back, sag_default)
    assert abs(sag_robust) <= 0.02, "sag %.3f m with the robust law, %.3f m without" % (sag_robust, sag_default)
    v.land()
    _landed_on_surface(v, 90)


@speedup
def test_mission_refused_for_depth_beyond_limit_keeps_old(vehicle):
    v = vehicle
    v.set_params({"MIS_MAX_DEPTH": 3.0})
    good = F.items_from(v, [(0.0, 0.0, -1.0), (3.0, 0.0, -2.5), (3.0, 0.0, -0.5)], takeoff=False, land=True)
    F.start_mission(v, good)
    v.wait_waypoint(0, 60)
    bad = F.items_from(v, [(0.0, 0.0, -1.0), (3.0, 0.0, -4.0)], takeoff=False, land=True)
    n0 = len(v.state.statustexts)
    r = v.upload_mission(bad)
    assert r == mavlink.MAV_MISSION_INVALID_PARAM7, "MISSION_ACK %s for a 4 m waypoint with a 3 m limit" % ml.ack_name(r)
    v.wait_time(0.5)
    assert [t for (_ts, _s, t) in v.state.statustexts[n0:]], "refusal without a STATUSTEXT"
    down = v.download_mission()
    assert len(down) == len(good) and all(a.same_as(b) for a, b in zip(good, down)), "old mission not kept"
    v.wait_mission_complete(120)
    _landed_on_surface(v)
    deepest = max(s.down_m for s in v.trajectory)
    assert deepest <= 3.0, "flew to %.2f m with a 3 m depth limit" % deepest
    assert 2 in v.state.reached
