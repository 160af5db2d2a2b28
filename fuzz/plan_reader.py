#!/usr/bin/env python3
"""Coverage-guided fuzzing (atheris, libFuzzer) of the QGroundControl .plan reader,
gcs-scripts/uauv/mission.py `load_plan`, on any file content: it returns mission, fence and
rally items that all encode to a MISSION_ITEM_INT the wire can carry, or raises MissionError
naming the file; any other exception is a finding. libFuzzer flags follow (scripts/fuzz.sh passes them); the property test
tests/test_plan_fuzz.py checks the same in the pytest pass."""

import os
import sys
import tempfile
from pathlib import Path

import atheris

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "gcs-scripts"))
# pymavlink uninstrumented (its generated dialects are huge and not under test); the reader and
# the json module it parses with, instrumented.
from pymavlink import mavutil  # noqa: E402,F401

with atheris.instrument_imports(include=["uauv", "json"]):
    from uauv import mission as ml

_dir = tempfile.mkdtemp(prefix="uauv-fuzz-plan-")
_path = Path(_dir) / "f.plan"
_mav = ml.mavlink.MAVLink(None, srcSystem=255, srcComponent=190)


def one(data: bytes) -> None:
    _path.write_bytes(data)
    try:
        plan = ml.load_plan(_path)
    except ml.MissionError as e:
        if str(_path) not in str(e):
            raise AssertionError("MissionError does not name the file: %s" % e)
        return
    if not plan.mission:
        raise AssertionError("no items and no error")
    for items in (plan.mission, plan.fence or [], plan.rally or []):
        if len(items) > 65535:
            raise AssertionError("%d items" % len(items))
        for seq, it in enumerate(items):
            it.encode(1, 1, seq).pack(_mav)
            if not (0 <= it.command <= 65535 and 0 <= it.frame <= 255):
                raise AssertionError("item %d: command %r frame %r" % (seq, it.command, it.frame))


if __name__ == "__main__":
    atheris.Setup(sys.argv, one)
    atheris.Fuzz()
