"""Real QGroundControl .plan files (tests/data/, sources in its README) read by uauv.mission and
uploaded, flown or refused by the vehicle over real UDP: survey and corridor scan flown from the
items QGroundControl stored, a structure scan generated as QGroundControl does, the older
`coordinate` format, null altitudes, geofence and rally points, and a plan made far from home
refused with the distance (and fly_mission.py saying how to start the SITL there)."""

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from uauv import mission as ml
from uauv.harness import mavlink

DATA = Path(__file__).resolve().parent / "data"
GCS = Path(__file__).resolve().parent.parent / "gcs-scripts"


def plan(name):
    return ml.load_plan(DATA / name)


def local_ne(lat0, lon0, lat, lon):
    return ml.latlon_to_offset(lat0, lon0, lat, lon)


# ------------------------------------------------------------------------------ the reader


def test_survey_and_corridor_flown_from_the_items_qgc_stored():
    p = plan("mavsdk_survey_corridor.plan")
    doc_items = __import__("json").loads((DATA / "mavsdk_survey_corridor.plan").read_text())["mission"]["items"]
    stored = [doc_items[1]["TransectStyleComplexItem"]["Items"], doc_items[2]["TransectStyleComplexItem"]["Items"]]
    # Takeoff, every stored survey item, every stored corridor item, RTL: in that order.
    assert len(p.mission) == 1 + len(stored[0]) + len(stored[1]) + 1 == 44
    assert p.mission[0].command == ml.NAV_TAKEOFF and p.mission[-1].command == ml.NAV_RTL
    for got, raw in zip(p.mission[1:-1], stored[0] + stored[1]):
        assert got.command == raw["command"]
        if raw["frame"] == 3:
            assert got.frame == ml.FRAME_GLOBAL_RELATIVE_ALT_INT
            assert (got.lat_deg, got.lon_deg, got.z) == tuple(raw["params"][4:7])
        else:
            assert got.params[:3] == tuple(float(v) for v in raw["params"][:3])
    assert p.fence == [] and p.rally == []
    assert p.home == (47.3977424, 8.545599, 489.0)


def test_legacy_coordinate_items_read_from_coordinate():
    p = plan("qgc_section_test_legacy.plan")
    takeoff, wp1 = p.mission[0], p.mission[1]
    # Not lat 0 / lon 0 / alt 0: the position is in "coordinate", params 1-4 in "params".
    assert (takeoff.lat_deg, takeoff.lon_deg, takeoff.z) == (47.63311996, -122.090763, 20.0)
    assert (wp1.lat_deg, wp1.lon_deg, wp1.z) == (47.63369112, -122.08925023, 20.0)
    assert math.isnan(wp1.params[3])
    # DO_MOUNT_CONTROL (frame MISSION): coordinate carries params 5-7.
    mount = p.mission[3]
    assert mount.command == 205 and (mount.lat_deg, mount.lon_deg, mount.z) == (0.0, 0.0, 2.0)
    # Version 1 geofence and rally points (empty here) are read, not refused.
    assert p.fence == [] and p.rally == []


def test_null_altitude_is_an_error_naming_the_item():
    with pytest.raises(ml.MissionError) as e:
        plan("qgc_px4_null_altitude.plan")
    msg = str(e.value)
    assert "item 5" in msg and "altitude is null" in msg and "AltitudeMode 3" in msg, msg


def test_geofence_and_rally_points_read():
    p = plan("px4_geofence_avoid.plan")
    cmds = [(it.command, it.params[0]) for it in p.fence]
    # Polygons in file order (exclusion, then inclusion), vertex count in param1, then circles.
    assert cmds == [(ml.FENCE_POLYGON_EXCLUSION, 4.0)] * 4 + [(ml.FENCE_POLYGON_INCLUSION, 4.0)] * 4 \
        + [(ml.FENCE_CIRCLE_EXCLUSION, pytest.approx(111.05361447891983))]
    assert all(it.mission_type == mavlink.MAV_MISSION_TYPE_FENCE and it.frame == ml.FRAME_GLOBAL
               for it in p.fence)
    assert (p.fence[0].lat_deg, p.fence[0].lon_deg) == (47.3991036, 8.5368519)
    legacy = plan("fence_rally_legacy.plan")
    assert [it.command for it in legacy.fence] == [ml.FENCE_POLYGON_INCLUSION] * 4 \
        + [ml.FENCE_POLYGON_EXCLUSION] * 3 + [ml.FENCE_CIRCLE_INCLUSION]
    assert [(it.lat_deg, it.lon_deg, it.z) for it in legacy.rally] == [(-35.362, 149.164, 30.0),
                                                                       (-35.364, 149.1662, 45.0)]
    assert all(it.command == ml.RALLY_POINT and it.frame == ml.FRAME_GLOBAL_RELATIVE_ALT_INT
               for it in legacy.rally)
    assert any("breachReturn" in n for n in legacy.notes), legacy.notes


def _point_line_distance(p, a, b):
    (px, py), (ax, ay), (bx, by) = p, a, b
    return abs((bx - ax) * (ay - py) - (ax - px) * (by - ay)) / math.hypot(bx - ax, by - ay)


def test_structure_scan_generated_as_qgroundcontrol_does():
    p = plan("mavsdk_structure_scan.plan")
    doc = __import__("json").loads((DATA / "mavsdk_structure_scan.plan").read_text())
    scan = doc["mission"]["items"][1]
    items = p.mission[1:]
    n, layers = len(scan["polygon"]), scan["Layers"]
    # QGroundControl's count (StructureScanComplexItem::lastSequenceNumber): per layer the
    # vertices, back to the first, two camera triggers; entrance, exit and two ROI items.
    assert len(items) == (n + 1 + 2) * layers + 4
    cmds = [it.command for it in items]
    assert cmds[:2] == [ml.NAV_WAYPOINT, mavlink.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET]
    assert cmds[-2:] == [mavlink.MAV_CMD_DO_SET_ROI_NONE, ml.NAV_WAYPOINT]
    # Entrance and exit at EntranceAltitude; layers from the top, half a footprint in, one apart.
    assert items[0].z == items[-1].z == scan["EntranceAltitude"]
    wps = [it for it in items[2:-2] if it.command == ml.NAV_WAYPOINT]
    half = scan["CameraCalc"]["AdjustedFootprintFrontal"] / 2
    expect = [scan["StructureHeight"] - half - 2 * half * k for k in range(layers)]
    assert sorted({w.z for w in wps}, reverse=True) == expect == [87.5, 62.5]
    # The flight path is the structure polygon moved out by DistanceToSurface.
    lat0, lon0 = scan["polygon"][0]
    poly = [local_ne(lat0, lon0, a, b) for a, b in scan["polygon"]]
    flight = [local_ne(lat0, lon0, w.lat_deg, w.lon_deg) for w in wps[:n]]
    dist = scan["CameraCalc"]["DistanceToSurface"]
    for i, v in enumerate(flight):
        # Each offset vertex is DistanceToSurface from both edges that meet at its vertex.
        for a, b in ((poly[i - 1], poly[i]), (poly[i], poly[(i + 1) % n])):
            assert _point_line_distance(v, a, b) == pytest.approx(dist, abs=0.05)
    # A camera trigger after the first waypoint of each layer, stopped at its end.
    trig = [it for it in items if it.command == mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST]
    assert [t.params[0] for t in trig] == [scan["CameraCalc"]["AdjustedFootprintSide"], 0.0] * layers


def test_complex_item_without_stored_items_or_unknown_refused_by_name(tmp_path):
    doc = __import__("json").loads((DATA / "mavsdk_survey_corridor.plan").read_text())
    doc["mission"]["items"][1]["TransectStyleComplexItem"]["Items"] = []
    (tmp_path / "empty.plan").write_text(__import__("json").dumps(doc))
    with pytest.raises(ml.MissionError, match=r"item 1 \(survey\) has no expanded items"):
        ml.load_plan(tmp_path / "empty.plan")
    doc["mission"]["items"][1] = {"type": "ComplexItem", "complexItemType": "vtolLandingPattern"}
    (tmp_path / "vtol.plan").write_text(__import__("json").dumps(doc))
    with pytest.raises(ml.MissionError, match="vtolLandingPattern"):
        ml.load_plan(tmp_path / "vtol.plan")


# ------------------------------------------------------------------------------ the vehicle


def home_args(p):
    return ["--home", "%.9f,%.9f,%.3f" % p.home]


def _run_fly(sitl, *args, timeout=120):
    return subprocess.run([sys.executable, str(GCS / "fly_mission.py"), "--connect",
                           "udpin:127.0.0.1:%d" % sitl.gcs_port] + [str(a) for a in args],
                          capture_output=True, text=True, timeout=timeout)


def test_plan_made_far_away_refused_with_distance_and_the_way_to_fly_it(sitl_factory):
    # GIVEN the SITL at its default home (Dalian), a plan made in Zurich
    sitl = sitl_factory()
    v = sitl.connect(side="sdk")
    p = plan("mavsdk_survey_corridor.plan")
    out = _run_fly(sitl, "--plan", DATA / "mavsdk_survey_corridor.plan")
    text = out.stdout + out.stderr
    # THEN refused with the real reason, said by the vehicle, and how to start the SITL there
    assert out.returncode == 1, text
    assert "vehicle refused the mission: MAV_MISSION_INVALID" in text, text
    assert re.search(r"vehicle says: Mission refused: item 0 is \d+ km from home", text), text
    assert "vehicle says: Farthest allowed: MIS_MAX_DIST 1000 m" in text, text
    hint = "./scripts/sitl.sh --home %.7f,%.7f,%.3f" % p.home
    assert hint in text, text
    assert "km from the vehicle's home" in text, text
    assert v.download_mission() == []


def test_survey_corridor_plan_flown_at_its_home(sitl_factory):
    p = plan("mavsdk_survey_corridor.plan")
    sitl = sitl_factory(speedup=20, args=home_args(p))
    v = sitl.connect()
    v.set_params({"NAV_CRUISE_SPD": 3.5, "NAV_CLIMB_SPD": 3.0})
    v.upload_mission_ok(p.mission)
    got = v.download_mission()
    assert len(got) == len(p.mission)
    for i, (a, b) in enumerate(zip(p.mission, got)):
        assert a.same_as(b), "item %d: sent %r got %r" % (i, a, b)
    v.wait_armable(30.0)
    v.arm()
    v.mission_start()
    # Up to the survey altitude and along its first transects (camera items stepped over).
    v.wait_waypoint(5, 120.0)
    assert 45.0 <= v.rel_alt_m <= 55.0, v.summary()
    first = p.mission[1]
    n, e = ml.latlon_to_offset(p.home[0], p.home[1], first.lat_deg, first.lon_deg)
    assert any(math.hypot(s.north_m - n, s.east_m - e) < 1.5 and abs(-s.down_m - 50.0) < 1.5
               for s in v.trajectory), "never near the survey's first waypoint"
    assert any("skipped: MAV_CMD_DO_SET_CAM" in t for t in v.statustexts()), v.statustexts()[-5:]


def test_structure_scan_refused_above_the_ceiling_then_accepted(sitl_factory):
    p = plan("mavsdk_structure_scan.plan")
    sitl = sitl_factory(args=home_args(p))
    v = sitl.connect()
    r = v.upload_mission(p.mission)
    assert r == mavlink.MAV_MISSION_INVALID_PARAM7, ml.ack_name(r)
    v.wait_statustext(r"Mission refused: item 3 alt 87\.5 > 50\.0 m", 3.0, since_s=0.0)
    v.set_params({"MIS_CEILING": 100.0})
    v.upload_mission_ok(p.mission)
    assert len(v.download_mission()) == len(p.mission) == 19


def test_legacy_plan_and_its_fence_and_rally_uploaded_by_fly_mission(sitl_factory):
    p = plan("fence_rally_legacy.plan")
    sitl = sitl_factory(args=home_args(p))
    v = sitl.connect(side="sdk")
    out = _run_fly(sitl, "--plan", DATA / "fence_rally_legacy.plan", "--upload-only")
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "note: geoFence breachReturn" in text, text
    for kind, items in ((mavlink.MAV_MISSION_TYPE_FENCE, p.fence), (mavlink.MAV_MISSION_TYPE_RALLY, p.rally),
                        (mavlink.MAV_MISSION_TYPE_MISSION, p.mission)):
        got = v._locked(ml.download, mission_type=kind)
        assert len(got) == len(items), "type %d: %d items, plan %d" % (kind, len(got), len(items))
        for a, b in zip(items, got):
            assert a.same_as(b), "type %d: sent %r got %r" % (kind, a, b)
    # The mission's takeoff is where the legacy coordinate put it, not at 0/0.
    assert v.download_mission()[0].lat_deg == pytest.approx(-35.36340002, abs=1e-7)


def test_null_altitude_plan_refused_by_the_reader_nothing_uploaded(sitl_factory):
    sitl = sitl_factory()
    v = sitl.connect(side="sdk")
    out = _run_fly(sitl, "--plan", DATA / "qgc_px4_null_altitude.plan")
    assert out.returncode == 1
    assert "altitude is null" in out.stderr and "item 5" in out.stderr, out.stdout + out.stderr
    assert v.download_mission() == []
