"""The campaign runner's plan reader (sitl/src/campaign/plan/, `sitl campaign --print-plan`)
against the reference reader (gcs-scripts/uauv/mission.py `load_plan`, rules in
gcs-scripts/README.md "QGroundControl plans"): on every real plan in tests/data/ and
gcs-scripts/cross_surface.plan, and on edited copies that take each rule's other branch, both
give the same items as uploaded (mission type, command, frame, params, x, y, z, autocontinue),
the same sections, home and notes, or both refuse the file naming the same item."""

import copy
import json
import math
import re
import struct
import subprocess
from pathlib import Path

import pytest

from uauv import mission as ml
from uauv.harness import sitl_binary

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
REAL = sorted(DATA.glob("*.plan")) + [ROOT / "gcs-scripts" / "cross_surface.plan"]


def f32(v: float):
    """A float as MISSION_ITEM_INT carries it (NaN compared equal to NaN)."""
    return "nan" if math.isnan(v) else struct.unpack("<f", struct.pack("<f", v))[0]


def python_reads(path):
    """(plan as comparable data, None) or (None, error text) from the reference reader."""
    try:
        p = ml.load_plan(path)
    except ml.MissionError as e:
        return None, str(e)

    def section(items):
        if items is None:
            return None
        out = []
        for seq, it in enumerate(items):
            m = it.encode(1, 1, seq)
            out.append((m.mission_type, seq, m.command, m.frame,
                        *(f32(v) for v in (m.param1, m.param2, m.param3, m.param4)),
                        m.x, m.y, f32(m.z), m.autocontinue))
        return out

    home = None if p.home is None else (p.home[0], p.home[1], f32(p.home[2]))
    return {"home": home, "mission": section(p.mission), "fence": section(p.fence),
            "rally": section(p.rally), "notes": p.notes}, None


def rust_reads(path):
    """The same from `sitl campaign --print-plan`."""
    r = subprocess.run([str(sitl_binary()), "campaign", "--print-plan", str(path)],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=60)
    if r.returncode != 0:
        return None, r.stderr
    plan = {"notes": []}
    current = None
    for line in r.stdout.splitlines():
        word, rest = line.split(" ", 1)
        if word == "home":
            v = rest.split()
            plan["home"] = None if v == ["none"] else (float(v[0]), float(v[1]), f32(float(v[2])))
        elif word == "section":
            name, count = rest.split()
            current = name
            plan[name] = None if count == "none" else []
        elif word == "item":
            v = rest.split()
            ints = [int(x) for x in v[:4]]
            params = [f32(float(x)) for x in v[4:8]]
            plan[current].append((*ints, *params, int(v[8]), int(v[9]), f32(float(v[10])),
                                  int(v[11])))
        elif word == "note":
            plan["notes"].append(rest)
        else:
            raise AssertionError("unexpected line %r" % line)
    for name in ("mission", "fence", "rally"):
        if plan[name] is not None:
            assert len(plan[name]) == int(re.search(r"section %s (\d+)" % name, r.stdout).group(1))
    return plan, None


def assert_same(path):
    py, py_err = python_reads(path)
    rs, rs_err = rust_reads(path)
    if py_err is not None:
        assert rs_err is not None, "%s: mission.py refuses (%s), the campaign reader reads it" % (path, py_err)
        # Both name the file and the same item (and field, where the message has one).
        assert str(path) in rs_err, rs_err
        where = re.search(r"(item \d+( \(\w+\) item \d+)?|rally point \d+|geoFence \w+( \d+)?)", py_err)
        if where:
            assert where.group(0) in rs_err, "%s\nmission.py: %s\nsitl: %s" % (path, py_err, rs_err)
        return py_err
    assert rs_err is None, "%s: mission.py reads it, the campaign reader refuses: %s" % (path, rs_err)
    for key in ("home", "mission", "fence", "rally", "notes"):
        assert rs[key] == py[key], "%s: %s differs\nsitl:      %s\nmission.py: %s" % (
            path, key, rs[key], py[key])
    return py


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.name)
def test_real_plans_read_alike(path):
    got = assert_same(path)
    if path.name == "qgc_px4_null_altitude.plan":
        assert isinstance(got, str) and "altitude is null" in got
    else:
        assert isinstance(got, dict) and got["mission"]


def _load(name):
    return json.loads((DATA / name).read_text() if name != "cross_surface.plan"
                      else (ROOT / "gcs-scripts" / name).read_text())


def _items(doc):
    return doc["mission"]["items"]


def _scan(doc):
    return _items(doc)[1]


def _set(path, value):
    def edit(doc):
        *head, last = path
        d = doc
        for k in head:
            d = d[k]
        d[last] = value
    return edit


def _append_jump(target):
    def edit(doc):
        _items(doc).append({"type": "SimpleItem", "command": 177, "frame": 2, "autoContinue": True,
                            "doJumpId": 99, "params": [target, 2, 0, 0, 0, 0, 0]})
    return edit


def _pop(path):
    def edit(doc):
        *head, last = path
        d = doc
        for k in head:
            d = d[k]
        del d[last]
    return edit


# (name, source plan, edit): each takes one branch of a rule the real files do not all take.
EDITS = [
    # Read by both.
    ("jump-to-top-level-item", "px4_geofence_avoid.plan", _append_jump(3)),
    ("autocontinue-false", "px4_geofence_avoid.plan", _set(["mission", "items", 1, "autoContinue"], False)),
    ("terrain-frame-twin", "px4_geofence_avoid.plan", _set(["mission", "items", 2, "frame"], 10)),
    ("null-params-1-4", "px4_geofence_avoid.plan",
     _set(["mission", "items", 1, "params"], [None, None, None, None, 47.398, 8.546, 20])),
    ("scan-from-top", "mavsdk_structure_scan.plan", lambda d: _scan(d).update(StartFromTop=True)),
    ("scan-three-layers", "mavsdk_structure_scan.plan", lambda d: _scan(d).update(Layers=3)),
    ("fence-v1-empty", "qgc_section_test_legacy.plan", _set(["geoFence", "polygon"], [])),
    ("no-fence-no-rally", "px4_geofence_avoid.plan", lambda d: (d.pop("geoFence"), d.pop("rallyPoints"))),
    ("inclusion-circle", "px4_geofence_avoid.plan",
     _set(["geoFence", "circles", 0, "inclusion"], True)),
    ("no-home", "px4_geofence_avoid.plan", _pop(["mission", "plannedHomePosition"])),
    # Refused by both.
    ("not-a-plan", "px4_geofence_avoid.plan", _set(["fileType"], "Mission")),
    ("plan-version", "px4_geofence_avoid.plan", _set(["version"], 2)),
    ("mission-version", "px4_geofence_avoid.plan", _set(["mission", "version"], 3)),
    ("no-items", "px4_geofence_avoid.plan", _set(["mission", "items"], [])),
    ("no-command", "px4_geofence_avoid.plan", _pop(["mission", "items", 2, "command"])),
    ("six-params", "px4_geofence_avoid.plan",
     _set(["mission", "items", 2, "params"], [0, 0, 0, None, 47.398, 8.546])),
    ("string-param", "px4_geofence_avoid.plan", _set(["mission", "items", 2, "params", 0], "1")),
    ("null-latitude", "px4_geofence_avoid.plan", _set(["mission", "items", 3, "params", 4], None)),
    ("legacy-short-coordinate", "qgc_section_test_legacy.plan",
     _set(["mission", "items", 1, "coordinate"], [47.6, -122.0])),
    ("legacy-null-altitude", "fence_rally_legacy.plan",
     _set(["mission", "items", 2, "coordinate", 2], None)),
    ("unknown-item-type", "px4_geofence_avoid.plan", _set(["mission", "items", 1, "type"], "Thing")),
    ("unknown-complex-item", "mavsdk_survey_corridor.plan",
     _set(["mission", "items", 2, "complexItemType"], "fw_landing")),
    ("survey-without-items", "mavsdk_survey_corridor.plan",
     _set(["mission", "items", 1, "TransectStyleComplexItem", "Items"], [])),
    ("survey-null-altitude", "mavsdk_survey_corridor.plan",
     _set(["mission", "items", 1, "TransectStyleComplexItem", "Items", 0, "params", 6], None)),
    ("scan-version", "mavsdk_structure_scan.plan", lambda d: _scan(d).update(version=2)),
    ("scan-no-layers", "mavsdk_structure_scan.plan", lambda d: _scan(d).update(Layers=0)),
    ("scan-no-distance", "mavsdk_structure_scan.plan", lambda d: _scan(d)["CameraCalc"].pop("DistanceToSurface")),
    ("jump-to-unknown-id", "px4_geofence_avoid.plan", _append_jump(42)),
    ("fence-version", "px4_geofence_avoid.plan", _set(["geoFence", "version"], 3)),
    ("fence-two-vertices", "px4_geofence_avoid.plan",
     lambda d: d["geoFence"]["polygons"][0].update(polygon=d["geoFence"]["polygons"][0]["polygon"][:2])),
    ("circle-radius-zero", "px4_geofence_avoid.plan", _set(["geoFence", "circles", 0, "circle", "radius"], 0)),
    ("rally-null-altitude", "fence_rally_legacy.plan", _set(["rallyPoints", "points", 0, 2], None)),
]


@pytest.mark.parametrize("name,source,edit", EDITS, ids=[e[0] for e in EDITS])
def test_edited_plans_read_or_refused_alike(tmp_path, name, source, edit):
    doc = copy.deepcopy(_load(source))
    edit(doc)
    path = tmp_path / ("%s.plan" % name)
    path.write_text(json.dumps(doc, indent=2))
    got = assert_same(path)
    # The edit took the branch it is named for: the first ten are read, the others refused.
    refused = [e[0] for e in EDITS[10:]]
    assert isinstance(got, str) == (name in refused), got


def test_not_json_refused_by_both(tmp_path):
    path = tmp_path / "broken.plan"
    path.write_text('{"fileType": "Plan", ')
    assert "cannot read the plan" in assert_same(path)
