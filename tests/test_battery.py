"""The battery (issue 22): PX4's SIM_BAT_MIN_PCT floor, the BAT_*_THR levels and COM_LOW_BAT_ACT
failsafe (under water: up to just below the surface, no crossing, then disarmed afloat), and the
pre-arm reason said unasked while disarmed ("PreArm: ...", docs/mavlink.md "Battery")."""

import re

import pytest

import flights as F
from uauv.harness import WaitTimeout, mavlink

SPEEDUP = 50.0

# A pack this small, with no floor and PX4's largest BAT_LOW_THR/BAT_CRIT_THR, reaches critical
# on the long underwater leg below (the vehicle draws about 2 A under water).
CAPACITY_MAH = 100.0
UNDERWATER_LEG = [(0.0, 0.0, -1.5), (80.0, 0.0, -1.5)]


def _text_time(v, pattern):
    rx = re.compile(pattern)
    for (ts, _sev, txt) in v.state.statustexts:
        if rx.search(txt):
            return ts, txt
    return None, None


@pytest.mark.sitl(speedup=SPEEDUP)
def test_under_water_small_battery_no_floor_surfaces_and_lands_on_the_failsafe(vehicle):
    v = vehicle
    # GIVEN a small pack, no floor, COM_LOW_BAT_ACT 3 (the default: return at critical)
    v.set_params({"SIM_BAT_MIN_PCT": 0.0, "BAT_CAPACITY": CAPACITY_MAH,
                  "BAT_LOW_THR": 0.5, "BAT_CRIT_THR": 0.25})
    items = F.items_from(v, UNDERWATER_LEG, takeoff=False, land=True)
    F.start_mission(v, items)
    v.wait_medium("water", 30)
    # WHEN the battery runs down under water
    v.wait_statustext(r"^Battery low: \d+% left$", timeout_s=200, since_s=0.0)
    v.wait_statustext(r"^Battery critical: \d+% left, surfacing$", timeout_s=200, since_s=0.0)
    depth_at_fs = -v.rel_alt_m  # as the text arrives
    t_fs, _ = _text_time(v, r"^Battery critical")
    # THEN it was under water, switches to LAND, rises and disarms afloat
    assert depth_at_fs > 0.5, "the failsafe fired at depth %.2f m, not under water" % depth_at_fs
    v.wait_mode("LAND", 5)
    v.wait_disarmed(60)
    v.wait_time(3.0)
    assert -0.3 <= v.rel_alt_m <= 0.3, "disarmed at relative altitude %.2f m" % v.rel_alt_m
    assert any(t == "Disarmed: afloat on a low battery" for t in v.statustexts(t_fs)), v.statustexts(t_fs)
    # AND it never started the exit (no crossing it might not finish)
    after = F.media_sequence(v, t_fs)
    assert "EXIT_FLIP" not in after and "AIR" not in after, after
    # AND SIM_BAT_RESET refills the drained pack without a restart
    bat = v.wait_message("BATTERY_STATUS", 5)
    assert bat.battery_remaining < 25, bat
    v.set_param("SIM_BAT_RESET", 1)
    v.wait_statustext("^Battery reset: full$", 5, since_s=0.0)
    bat = v.wait_message("BATTERY_STATUS", 5, condition=lambda m: m.battery_remaining >= 99)
    v.wait_armable(10)


@pytest.mark.sitl(speedup=SPEEDUP)
def test_default_floor_never_drains_below_half(vehicle):
    v = vehicle
    # GIVEN the default SIM_BAT_MIN_PCT (50) and a small pack
    v.set_params({"BAT_CAPACITY": CAPACITY_MAH})
    items = F.items_from(v, UNDERWATER_LEG[:1] + [(20.0, 0.0, -1.5)], takeoff=False, land=True)
    F.start_mission(v, items)
    # WHEN it flies long enough to use the capacity's half
    v.wait_mission_complete(200)
    v.wait_disarmed(60)
    # THEN the charge stops at 50 %, no level was reached, and it is still armable
    bat = v.wait_message("BATTERY_STATUS", 5)
    assert bat.battery_remaining == 50, bat
    assert not any(t.startswith("Battery ") for t in v.statustexts(0.0)), v.statustexts(0.0)
    v.wait_armable(10)


@pytest.mark.sitl(speedup=SPEEDUP)
def test_disarmed_not_armable_says_why_every_30_s_without_arming_attempts(vehicle):
    v = vehicle
    # GIVEN a pack below COM_ARM_BAT (the idle draw takes a 100 mAh pack below 99 % in 8 s)
    v.set_params({"BAT_CAPACITY": CAPACITY_MAH, "COM_ARM_BAT": 99.0})
    t0 = v.sim_time_s
    # WHEN nothing is asked of it: THEN it says why once the charge is below the limit
    v.wait_statustext(r"^PreArm: battery", 30, since_s=t0)
    bit = mavlink.MAV_SYS_STATUS_PREARM_CHECK
    v.wait_message("SYS_STATUS", 5, condition=lambda m: not m.onboard_control_sensors_health & bit)
    # AND while a script waits 65 s for it to become armable
    lines = []
    with pytest.raises(WaitTimeout) as e:
        v.wait_armable(65, report=lines.append)
    # THEN it said why at once and again every 30 s (simulated), and the harness reported it
    said = [(ts, t) for (ts, _s, t) in v.state.statustexts if ts >= t0 and t.startswith("PreArm:")]
    assert all(re.match(r"^PreArm: battery \d+% below COM_ARM_BAT 99%$", t) for (_ts, t) in said), said
    assert len(said) in (2, 3), said
    gaps = [b[0] - a[0] for (a, b) in zip(said, said[1:])]
    assert all(29.0 <= g <= 32.0 for g in gaps), gaps
    assert lines and all("PreArm: battery" in line for line in lines), lines
    assert "PreArm: battery" in str(e.value), str(e.value)
    assert not [a for a in v.acks if a.command == 400], "an arming attempt was made"
