"""The QGroundControl .plan reader (gcs-scripts/uauv/mission.py `load_plan`) on hostile files:
hypothesis builds plan-shaped JSON (simple and complex items, geofence, rally points), any JSON
and any bytes. The reader either returns mission, fence and rally items that all encode to a
MISSION_ITEM_INT the wire can carry, or raises MissionError naming the file; never another
exception. This is the CI smoke of the reader; fuzz/plan_reader.py (atheris,
coverage-guided) is its long run (docs/fuzzing.md)."""

import json
import os

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from uauv import mission as ml

EDGE_NUMBERS = [float("nan"), float("inf"), float("-inf"), 1e38, -1e38, 1e308, 3.5e38, -0.0,
                2**31, -2**31 - 1, 2**63, 65536, -1, 0, 1, 22, 16, 177, 3, 6, 38.867, 121.531]

numbers = st.one_of(st.sampled_from(EDGE_NUMBERS), st.integers(), st.floats())
json_leaf = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=8))
any_json = st.recursive(json_leaf, lambda c: st.one_of(
    st.lists(c, max_size=5), st.dictionaries(st.text(max_size=8), c, max_size=5)), max_leaves=20)
maybe = lambda s: st.one_of(s, any_json)  # noqa: E731

simple_item = st.fixed_dictionaries(
    {"type": maybe(st.just("SimpleItem")),
     "command": maybe(st.sampled_from([16, 21, 22, 177, 178, 93, 20, 65535, 65536, -1, 1e400])),
     "frame": maybe(st.sampled_from([0, 2, 3, 5, 6, 10, 255, 256, -1])),
     "params": maybe(st.lists(maybe(st.one_of(st.none(), numbers)), min_size=4, max_size=8))},
    optional={"coordinate": maybe(st.lists(maybe(st.one_of(st.none(), numbers)), max_size=4)),
              "doJumpId": maybe(st.integers(-2, 5)),
              "autoContinue": any_json,
              "AltitudeMode": any_json})
latlon = st.lists(maybe(numbers), min_size=2, max_size=3)
complex_item = st.fixed_dictionaries(
    {"type": st.just("ComplexItem"),
     "complexItemType": maybe(st.sampled_from(["survey", "CorridorScan", "StructureScan"]))},
    optional={"TransectStyleComplexItem": maybe(st.fixed_dictionaries(
                  {"Items": maybe(st.lists(maybe(simple_item), max_size=3))})),
              "version": maybe(st.just(3)),
              "polygon": maybe(st.lists(latlon, max_size=5)),
              "CameraCalc": maybe(st.fixed_dictionaries(
                  {k: maybe(numbers) for k in ("DistanceToSurface", "AdjustedFootprintFrontal",
                                               "AdjustedFootprintSide")})),
              **{k: maybe(numbers) for k in ("Layers", "EntranceAltitude", "ScanBottomAlt",
                                             "StructureHeight", "GimbalPitch")},
              "StartFromTop": any_json})
fence = st.fixed_dictionaries(
    {"version": maybe(st.sampled_from([1, 2]))},
    optional={"polygon": maybe(st.lists(latlon, max_size=5)),
              "polygons": maybe(st.lists(maybe(st.fixed_dictionaries(
                  {"polygon": maybe(st.lists(latlon, max_size=5))},
                  optional={"inclusion": any_json})), max_size=3)),
              "circles": maybe(st.lists(maybe(st.fixed_dictionaries(
                  {"circle": maybe(st.fixed_dictionaries(
                      {"center": maybe(latlon), "radius": maybe(numbers)}))},
                  optional={"inclusion": any_json})), max_size=3)),
              "breachReturn": any_json})
rally = st.fixed_dictionaries({"version": maybe(st.sampled_from([1, 2])),
                               "points": maybe(st.lists(maybe(st.lists(maybe(numbers), max_size=4)),
                                                        max_size=4))})
plan = st.fixed_dictionaries(
    {"fileType": maybe(st.just("Plan")),
     "version": maybe(st.just(1)),
     "mission": maybe(st.fixed_dictionaries(
         {"version": maybe(st.just(2)),
          "items": maybe(st.lists(maybe(st.one_of(simple_item, complex_item)), max_size=6))},
         optional={"plannedHomePosition": any_json}))},
    optional={"geoFence": maybe(fence), "rallyPoints": maybe(rally)})


def json_text(doc):
    # allow_nan: the reader must also survive the NaN/Infinity that Python's json writes.
    return json.dumps(doc, allow_nan=True)


def check_read(path):
    """load_plan(path) returns wire-ready items or raises MissionError naming the file."""
    try:
        plan = ml.load_plan(path)
    except ml.MissionError as e:
        assert str(path) in str(e), e
        return
    assert plan.mission
    mav = ml.mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    for items in (plan.mission, plan.fence or [], plan.rally or []):
        assert len(items) <= 65535
        for seq, it in enumerate(items):
            it.encode(1, 1, seq).pack(mav)  # raises on anything MISSION_ITEM_INT cannot carry
            assert 0 <= it.command <= 65535 and 0 <= it.frame <= 255


_settings = settings(max_examples=int(os.environ.get("UAUV_PLAN_FUZZ_EXAMPLES", "300")),
                     deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                           HealthCheck.too_slow])


@_settings
@given(doc=plan)
@example(doc={"fileType": "Plan", "version": 1, "mission": {"version": 2, "items": [
    {"type": "SimpleItem", "command": 16, "frame": 3,
     "params": [0, 0, 0, None, 38.867, 121.531, 2.5]}]},
    "geoFence": {"version": 2, "circles": [{"circle": {"center": [38.867, 121.531], "radius": 30}}]},
    "rallyPoints": {"version": 2, "points": [[38.867, 121.531, 2.0]]}})
def test_plan_shaped_json_is_read_or_refused_with_mission_error(tmp_path, doc):
    p = tmp_path / "f.plan"
    p.write_text(json_text(doc))
    check_read(p)


@_settings
@given(doc=any_json)
def test_any_json_is_read_or_refused_with_mission_error(tmp_path, doc):
    p = tmp_path / "f.plan"
    p.write_text(json_text(doc))
    check_read(p)


@_settings
@given(data=st.binary(max_size=200))
@example(data=b"\xff\xfe")
@example(data=b"")
def test_any_bytes_are_read_or_refused_with_mission_error(tmp_path, data):
    p = tmp_path / "f.plan"
    p.write_bytes(data)
    check_read(p)


def test_the_bundled_and_real_plans_read_or_are_refused():
    root = ml.Path(__file__).resolve().parent.parent
    items = ml.read_plan(root / "gcs-scripts" / "cross_surface.plan")
    assert len(items) >= 3
    for p in sorted((root / "tests" / "data").glob("*.plan")):
        check_read(p)


@pytest.mark.parametrize("name", sorted(
    p.name for p in (ml.Path(__file__).resolve().parent.parent / "fuzz" / "corpus" /
                     "plan_reader").glob("regress-*")))
def test_fuzz_regressions_are_read_or_refused(name):
    """Inputs that once broke the reader (fuzz/corpus/plan_reader/regress-*)."""
    check_read(ml.Path(__file__).resolve().parent.parent / "fuzz" / "corpus" / "plan_reader" /
               name)
