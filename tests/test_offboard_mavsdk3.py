"""MAVSDK-Python 3.x (the gRPC binding pinned in gcs-scripts/requirements-mavsdk3.txt, in its own
venv) flies a velocity-offboard script in the style of its examples (tests/mavsdk3/
offboard_velocity_stop.py): north at 2 m/s, then zero velocity stops the vehicle within its
braking distance (issue 18 point 1 under the binding most published scripts use)."""

from pathlib import Path

import pytest

from test_offboard_velocity import check_stop, stream_fast, t_of
from uauv.harness import run_mavsdk3

SCRIPT = Path(__file__).resolve().parent / "mavsdk3" / "offboard_velocity_stop.py"
SPEEDUP = 5


@pytest.mark.sitl(speedup=SPEEDUP)
def test_mavsdk3_velocity_offboard_stops(mavsdk_sitl):
    v = mavsdk_sitl.vehicle
    stream_fast(v)
    box = v.collect("POSITION_TARGET_LOCAL_NED", "LOCAL_POSITION_NED")
    done = run_mavsdk3(SCRIPT, mavsdk_sitl.url, str(SPEEDUP))
    t_end = v.sim_time_s
    assert done.returncode == 0, done.stdout + done.stderr
    assert "zero velocity" in done.stdout and "stopped at" in done.stdout, done.stdout + done.stderr
    # The reference at 2 m/s north, then braking: from its last sample at speed on.
    at_speed = [m for m in box if m.get_type() == "POSITION_TARGET_LOCAL_NED" and m.vx > 1.95]
    assert at_speed, "the reference never reached 2 m/s north"
    check_stop(v, box, t_of(at_speed[-1]), t_end, 0, 2.0, "MAVSDK 3.x north")
    assert v.armed and v.mode in ("OFFBOARD", "HOLD"), v.summary()
