"""Missions, geofences and rally points persist in the data directory (issue 22): what was
acknowledged with MISSION_ACK survives SIGKILL and reads back equal after a restart, and a damaged
store is refused by name with its last good copy used (sitl/src/sim/plan_store.rs, docs/sitl.md
"Plans")."""

import math
import os
import signal

import pytest

from uauv import mission as ml
from uauv.harness import mavlink

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY
MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FILES = {MISSION: "mission.toml", FENCE: "fence.toml", RALLY: "rally.toml"}


def _plans(v, version):
    """A mission, a fence and rally points around home; `version` makes each one distinct."""
    lat, lon = v.home()[:2]
    at = lambda n, e: ml.offset_to_latlon(lat, lon, n, e)  # noqa: E731
    mission = [ml.takeoff(2.5, lat, lon)]
    for (n, e, alt) in [(4.0, 0.0, 2.5), (8.0, version, -2.0), (12.0, 0.0, -2.0)]:
        mission.append(ml.waypoint(*at(n, e), alt, 0.0))
    mission.append(ml.land())
    half = 40.0 + version
    fence = [ml.Item(ml.FENCE_POLYGON_INCLUSION, ml.FRAME_GLOBAL, (4.0, 0.0, 0.0, 0.0), *at(n, e), 0.0,
                     autocontinue=0, mission_type=FENCE)
             for (n, e) in [(-half, -half), (-half, half), (half, half), (half, -half)]]
    rally = [ml.Item(ml.RALLY_POINT, ml.FRAME_GLOBAL_RELATIVE_ALT_INT, (0.0, 0.0, 0.0, 0.0),
                     *at(5.0 + version, 5.0), 3.0, autocontinue=0, mission_type=RALLY)
             for _ in range(1 + version)]
    return {MISSION: mission, FENCE: fence, RALLY: rally}


def _key(items):
    """What a download gives back, comparable (NaN equal to NaN)."""
    f = lambda x: "nan" if isinstance(x, float) and math.isnan(x) else x  # noqa: E731
    return [(i.command, i.frame, tuple(f(p) for p in i.params), i.lat_deg, i.lon_deg, f(i.z), i.autocontinue)
            for i in items]


def _upload_all(v, plans):
    for t, items in plans.items():
        r = v._locked(ml.upload, items, mission_type=t)
        assert r == mavlink.MAV_MISSION_ACCEPTED, (t, ml.ack_name(r))


def _download_all(v):
    return {t: _key(v._locked(ml.download, mission_type=t)) for t in FILES}


def _kill_and_restart(sitl):
    os.kill(sitl.proc.pid, signal.SIGKILL)
    sitl.proc.wait(10)
    return sitl.restart()


def test_uploaded_plans_survive_sigkill_and_read_back_equal(sitl_factory):
    sitl = sitl_factory(speedup=20)
    v = sitl.connect()
    # GIVEN a mission, a fence and rally points uploaded and acknowledged
    plans = _plans(v, 0)
    _upload_all(v, plans)
    before = _download_all(v)
    assert [len(before[t]) for t in FILES] == [5, 4, 1], before
    # WHEN the SITL is killed (no chance to save anything more) and started again
    v = _kill_and_restart(sitl)
    # THEN it says what it restored and all three read back equal
    v.wait_statustext(r"^Restored mission 5, fence 4, rally 1$", 10, since_s=0.0)
    assert "Restored mission 5, fence 4, rally 1" in sitl.stdout_text()
    assert _download_all(v) == before
    # AND -w wipes them
    v.close()
    sitl.stop()
    sitl.wipe = True
    v = sitl.connect()
    assert _download_all(v) == {t: [] for t in FILES}


@pytest.mark.parametrize("damaged", [MISSION, FENCE, RALLY], ids=["mission", "fence", "rally"])
def test_damaged_plan_store_refused_by_name_last_good_copy_used(sitl_factory, damaged):
    sitl = sitl_factory(speedup=20)
    v = sitl.connect()
    # GIVEN two versions of each plan acknowledged (the first is each store's last good copy)
    _upload_all(v, _plans(v, 0))
    first = _download_all(v)
    _upload_all(v, _plans(v, 1))
    second = _download_all(v)
    assert all(first[t] != second[t] for t in FILES)
    os.kill(sitl.proc.pid, signal.SIGKILL)
    sitl.proc.wait(10)
    # WHEN one store is cut short
    path = sitl.data_dir / FILES[damaged]
    text = path.read_bytes()
    path.write_bytes(text[: len(text) // 2])
    v = sitl.restart()
    # THEN that plan is its last good copy, the others the latest, and the start named the file
    got = _download_all(v)
    assert got[damaged] == first[damaged]
    assert all(got[t] == second[t] for t in FILES if t != damaged)
    err = sitl.stderr_tail(200)
    assert "%s is damaged" % path in err and "last good copy" in err, err
    assert (sitl.data_dir / (FILES[damaged] + ".damaged")).exists()
