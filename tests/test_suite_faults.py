"""The flight suite, disturbances and faults (issue 5), plus the speedup invariance check."""

import math

import pytest

import flights as F
from uauv import mission as ml
from uauv.harness import interpolate, mavlink, mavutil

speedup = pytest.mark.sitl(speedup=F.SUITE_SPEEDUP)


def _landed_on_surface(v, timeout_s=120.0):
    v.wait_disarmed(timeout_s)
    v.wait_time(1.0)
    assert -0.3 <= v.rel_alt_m <= 0.3, "disarmed at relative altitude %.2f m" % v.rel_alt_m


# --- wind and current -----------------------------------------------------------------------------

# The tracking-error bound asserted with wind in air and current in water: 1.0 m of horizontal
# cross-track error, the firmware's MOD_XY_RAD default. The mode machine only starts a surface
# crossing when the vehicle is within MOD_XY_RAD of the target horizontally, so a disturbance that
# pushes it further off its path than that breaks the mission's crossings; below it the mission
# still flies as planned. Measured (seed 1): about 0.05 m in air with a 10 m/s gusty wind (the
# projected areas are small), about 0.3 m underwater with a 0.3 m/s current; a 0.5 m/s current
# (near the 0.6 m/s LIM_VXY_W water speed limit) exceeds the bound, as it should.
TRACKING_BOUND_M = 1.0
WIND_M_S = 10.0     # east (a cross wind on the northbound air leg), through the air drag
CURRENT_M_S = 0.3   # east, half the water horizontal speed limit LIM_VXY_W = 0.6 m/s
TURBULENCE = 0.3    # gust / fluctuation standard deviation as a fraction of the mean
# The paper neglects air drag (Cda = 0), which would make any wind act on nothing: this test
# flies the plant with a drag coefficient of 1 in air.
AIR_DRAG = ["--set", "medium.cd_air=1.0"]


@pytest.mark.sitl(speedup=F.SUITE_SPEEDUP, args=AIR_DRAG)
def test_wind_in_air_and_current_in_water_tracking_bounded(vehicle):
    v = vehicle
    legs = [(0.0, 0.0, 3.0), (8.0, 0.0, 3.0), (8.0, 0.0, -2.0), (14.0, 0.0, -2.0), (14.0, 0.0, 2.5)]
    items = F.items_from(v, legs, takeoff=True, land=True)
    F.start_mission(v, items)
    v.wait_waypoint(1, 40)
    # Turned on mid-flight, as a test may.
    v.set_params({"SIM_WIND_E": WIND_M_S, "SIM_WIND_TURB": TURBULENCE * WIND_M_S,
                  "SIM_CUR_E": CURRENT_M_S, "SIM_CUR_TURB": TURBULENCE * CURRENT_M_S})
    v.wait_waypoint(2, 60)      # air leg north with the cross wind
    v.wait_waypoint(4, 120)     # underwater leg north with the cross current
    v.wait_mission_complete(120)
    _landed_on_surface(v)
    air = F.trajectory_between(v, v.state.reached_at[1], v.state.reached_at[2])
    water = F.trajectory_between(v, v.state.reached_at[3], v.state.reached_at[4])
    e_air = F.max_horizontal_cross_track_m(air, F.ned_of(legs[0]), F.ned_of(legs[1]))
    e_water = F.max_horizontal_cross_track_m(water, F.ned_of(legs[2]), F.ned_of(legs[3]))
    assert e_air <= TRACKING_BOUND_M, "air leg: %.2f m off the path with %.1f m/s wind" % (e_air, WIND_M_S)
    assert e_water <= TRACKING_BOUND_M, "water leg: %.2f m off with %.1f m/s current" % (e_water, CURRENT_M_S)
    # The disturbances really acted: both legs drift downstream (east) measurably.
    assert max(s.east_m for s in air) > 0.03, "no drift in a %.0f m/s cross wind" % WIND_M_S
    assert max(s.east_m for s in water) > 0.05, "no drift in a %.1f m/s cross current" % CURRENT_M_S
    assert "SURFACE" not in F.media_sequence(v), "a crossing failed: %s" % F.media_sequence(v)


# --- stuck arm servo ------------------------------------------------------------------------------

def _floats_upright_until(v, pattern, timeout_s, n0=None):
    """Wait for a STATUSTEXT (received after index `n0`, default: from now) while the vehicle stays
    armed and upright (the fallback floats)."""
    import re
    rx = re.compile(pattern, re.I)
    n0 = len(v.state.statustexts) if n0 is None else n0
    worst = [0.0]

    def pred():
        att = v.msg("ATTITUDE")
        if att is not None:
            worst[0] = max(worst[0], abs(att.roll), abs(att.pitch))
        assert v.armed and worst[0] < 0.5, (
            "the SURFACE fallback did not float upright: tilt reached %.0f deg, armed=%s; texts %r"
            % (math.degrees(worst[0]), v.armed, [t for (_ts, _s, t) in v.state.statustexts[n0:]]))
        return any(rx.search(t) for (_ts, _s, t) in v.state.statustexts[n0:])
    v.wait_until(pred, timeout_s, "STATUSTEXT /%s/ while floating upright" % pattern)


@speedup
def test_stuck_arm_servo_during_water_entry_handled_by_failsafe(vehicle):
    """The arm servo sticks (MAV_CMD_INJECT_FAILURE servo/stuck) before the dive. The flip cannot
    complete: after MOD_FLIP_TMO the mode machine falls back to SURFACE (motors idle, floating,
    STATUSTEXT) and retries after MOD_RETRY_S; after NAV_CROSS_TRIES failed crossings the autopilot
    gives up and holds, floating upright. It never dives with the arms the wrong way round. Once
    the servo works again, resuming the mission completes the crossing."""
    v = vehicle
    legs = [(3.0, 0.0, 2.5), (3.0, 0.0, -2.0), (6.0, 0.0, -2.0)]
    items = F.items_from(v, legs, takeoff=True, land=True)
    t0 = F.start_mission(v, items)
    v.wait_waypoint(1, 40)
    r = v.inject_failure(mavlink.FAILURE_UNIT_SYSTEM_SERVO, mavlink.FAILURE_TYPE_STUCK, 0)
    assert r == mavlink.MAV_RESULT_ACCEPTED, "MAV_CMD_INJECT_FAILURE(servo, stuck) -> %s" % r
    flip_tmo, retry_s = v.get_param("MOD_FLIP_TMO"), v.get_param("MOD_RETRY_S")
    tries = int(v.get_param("NAV_CROSS_TRIES"))
    v.wait_statustext(r"->\s*ENTRY_FLIP", 60, since_s=t0)
    for n in range(tries):
        # The give-up text can arrive in the same datagram burst as the SURFACE text.
        n_before = len(v.state.statustexts)
        txt = v.wait_statustext(r"ENTRY_FLIP\s*->\s*SURFACE", flip_tmo + retry_s + 40,
                                since_s=v.sim_time_s - 0.5 if n else t0)
        assert "timeout" in txt.lower(), txt
        if n + 1 < tries:
            _floats_upright_until(v, r"->\s*ENTRY_FLIP", retry_s + 30)
    _floats_upright_until(v, r"Crossing failed .* holding", 10, n0=n_before)
    v.wait_mode("HOLD", 10)
    v.wait_time(3.0)
    att = v.msg("ATTITUDE")
    assert abs(att.roll) < 0.5 and abs(att.pitch) < 0.5, "not upright after the fallback: %s" % att
    assert abs(v.rel_alt_m) <= 0.4, "not floating at the surface: %.2f m" % v.rel_alt_m
    deepest = max(s.down_m for s in F.trajectory_between(v, t0, v.sim_time_s))
    assert deepest < 0.6, "dived to %.2f m with the arms stuck in the air configuration" % deepest
    assert 2 not in v.state.reached, "claimed to reach the underwater waypoint"
    # The servo works again: resuming the mission completes the crossing.
    r = v.inject_failure(mavlink.FAILURE_UNIT_SYSTEM_SERVO, mavlink.FAILURE_TYPE_OK, 0)
    assert r == mavlink.MAV_RESULT_ACCEPTED
    v.set_mode("MISSION")
    v.wait_medium("water", retry_s + 60)
    v.wait_waypoint(2, 60)


# --- link loss ------------------------------------------------------------------------------------

@pytest.mark.parametrize("how,action,where", [("gcs_silent", 2, "air"), ("sim_blackout", 3, "water")],
                         ids=["gcs_silent_rtl_in_air", "sim_blackout_surface_from_water"])
@speedup
def test_link_loss_triggers_configured_failsafe(vehicle, how, action, where):
    """FS_LINK_ACT chooses the answer to losing every ground station while armed: 2 RTL (flies
    home and lands), 3 surface and disarm. Two ways to lose the link: the ground station goes
    silent (the harness stops sending anything), or the SITL drops every datagram both ways
    (SIM_LINK_OUT=1 for SIM_LINK_OUT_S, the link-loss fault of issue 5)."""
    v = vehicle
    v.set_params({"FS_LINK_ACT": action, "FS_LINK_TIMEOUT": 1.0})
    legs = [(4.0, 0.0, 3.0), (12.0, 0.0, 3.0)] if where == "air" else [(0.0, 0.0, -1.0), (4.0, 0.0, -2.5),
                                                                      (12.0, 0.0, -2.5)]
    items = F.items_from(v, legs, takeoff=(where == "air"), land=True)
    # A long hold at the next waypoint: the mission cannot end on its own before the failsafe.
    nxt = 2 if where == "air" else 2
    items[nxt].params = (300.0,) + tuple(items[nxt].params[1:])
    F.start_mission(v, items)
    v.wait_waypoint(1, 60)
    v.wait_medium(where, 10)
    lost_at = v.state.local_ned_m
    # FS_LINK_TIMEOUT and SIM_LINK_OUT_S count wall-clock seconds on the vehicle (nav.rs, sim.rs):
    # at this speedup one wall second is SUITE_SPEEDUP simulated seconds.
    budget = 1.0 * F.SUITE_SPEEDUP + 15.0
    if how == "gcs_silent":
        v.send_heartbeats = False
        v.wait_mode("RTL" if action == 2 else "LAND", budget)
        v.wait_statustext(r"link lost", 5.0, since_s=v.sim_time_s - budget)
        v.wait_disarmed(150)
        v.send_heartbeats = True
    else:
        v.set_params({"SIM_LINK_OUT_S": 3.0})
        from uauv import params as pl
        with v._lock:  # no echo to wait for: the blackout may swallow it
            v.conn.mav.param_set_send(v.conn.target_system, v.conn.target_component, b"SIM_LINK_OUT",
                                      pl.encode_value(1, pl.INT32), pl.INT32)
        # Nothing arrives during the blackout; afterwards the vehicle must have acted on its own.
        v.wait_statustext(r"blackout over|link regained", budget * 3)
        v.wait_disarmed(150)
    v.wait_time(1.0)
    assert -0.3 <= v.rel_alt_m <= 0.3, "disarmed at %.2f m, not on the surface" % v.rel_alt_m
    assert 2 not in v.state.reached, "kept flying the mission after losing the link"
    if how == "sim_blackout":
        # Its "Link lost" STATUSTEXT went out into the blackout: the vehicle's own tlog has it.
        sitl = v.sitl
        sitl.stop()
        log = mavutil.mavlink_connection(str(sitl.tlogs()[-1]), dialect="ardupilotmega")
        texts = []
        while True:
            m = log.recv_match(type="STATUSTEXT")
            if m is None:
                break
            texts.append(m.text)
        assert any("link lost" in t.lower() for t in texts), "vehicle never said it lost the link: %s" % texts
        # Surfaced where the failsafe fired (it kept flying the mission until FS_LINK_TIMEOUT):
        # from the state CSV, the position when the flight mode left MISSION vs when it disarmed.
        import csv
        rows = list(csv.DictReader(open(sitl.csvs()[-1])))
        armed = [r for r in rows if r["armed"] == "1"]
        fired = next(r for r in armed if r["flight_mode"] != "MISSION" and float(r["t_s"]) > 5.0)
        end = armed[-1]
        d = math.hypot(float(end["x_m"]) - float(fired["x_m"]), float(end["y_m"]) - float(fired["y_m"]))
        assert d < 1.5, "surfaced %.2f m from where the failsafe fired (%s at t=%s s)" % (
            d, fired["flight_mode"], fired["t_s"])
    if action == 2:
        d = F.horizontal_m(v.state.local_ned_m, (0.0, 0.0, 0.0))
        assert d < 1.0, "RTL ended %.2f m from home" % d
    else:
        d = F.horizontal_m(v.state.local_ned_m, (0.0, 0.0, 0.0))
        assert d > 3.0, "surface-and-disarm went home (%.2f m from home)" % d


# --- speedup invariance ---------------------------------------------------------------------------

# Same mission at two speedups, aligned at mission start (MISSION_CURRENT turning ACTIVE, streamed
# at 50 Hz for this test): the position difference at equal time since start must stay within
# 0.15 m. Lock-step makes the trajectory a function of simulated time only; what differs between
# the runs is when (in simulated time) the commands land, so the alignment error is at most the
# 20 ms stream period on each side: 2 x 0.02 s x the 2.5 m/s speed limit = 0.1 m, plus margin.
SPEEDUP_TOLERANCE_M = 0.15
SPEEDUPS = (5.0, 20.0)


def _fly_recorded(sitl_factory, spd):
    sitl = sitl_factory(speedup=spd)
    v = sitl.connect()
    for mid in (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_MISSION_CURRENT):
        assert v.set_message_interval(mid, 20000) == mavlink.MAV_RESULT_ACCEPTED
    items = F.items_from(v, F.CROSS_MEDIUM, takeoff=True, land=True)
    v.upload_mission_ok(items)
    v.wait_armable(30)
    v.arm()
    v.wait_time(2.0)
    v.mission_start()
    v.wait_mission_complete(200)
    starts = [t for (t, st) in v.state.mission_states if st == mavlink.MISSION_STATE_ACTIVE]
    assert starts, "never saw MISSION_CURRENT ACTIVE: %s" % v.state.mission_states
    samples = list(v.trajectory)
    end = v.state.reached_at[len(items) - 2]
    sitl.close()
    return starts[0], end, samples


def test_same_mission_at_two_speedups_flies_the_same_path(sitl_factory):
    runs = [_fly_recorded(sitl_factory, s) for s in SPEEDUPS]
    (t0a, enda, a), (t0b, endb, b) = runs
    span = min(enda - t0a, endb - t0b)
    assert span > 20.0, "mission too short to compare (%.1f s)" % span
    worst, at = 0.0, 0.0
    tau = 0.0
    while tau <= span:
        pa, pb = interpolate(a, t0a + tau), interpolate(b, t0b + tau)
        assert pa is not None and pb is not None
        d = F.dist3(pa, pb)
        if d > worst:
            worst, at = d, tau
        tau += 0.1
    assert worst <= SPEEDUP_TOLERANCE_M, "speedups %s differ by %.3f m at %.1f s after mission start" % (
        SPEEDUPS, worst, at)
    assert math.isclose(enda - t0a, endb - t0b, abs_tol=0.5), (enda - t0a, endb - t0b)


# --- packet loss ----------------------------------------------------------------------------------

@speedup
def test_protocols_survive_packet_loss(vehicle):
    """SIM_LINK_LOSS drops that share of datagrams each way: the mission and parameter protocols
    recover by their retries (the vehicle re-requests items, the harness re-sends requests)."""
    v = vehicle
    v.set_params({"SIM_LINK_LOSS": 20.0})
    items = F.items_from(v, F.CROSS_MEDIUM, takeoff=True, land=True)
    assert v.upload_mission(items, retries=20, timeout_s=0.5) == mavlink.MAV_MISSION_ACCEPTED
    down = v._locked(ml.download, retries=20, timeout_s=0.5)
    assert len(down) == len(items) and all(a.same_as(b) for a, b in zip(items, down))
    n0 = v.state.counts.get("ATTITUDE", 0)
    v.wait_time(10.0)
    got = v.state.counts["ATTITUDE"] - n0
    assert 50 <= got <= 95, "%d of ~100 ATTITUDE in 10 s with 20 %% loss" % got
    v.set_params({"SIM_LINK_LOSS": 0.0})
