"""Each run writes a .tlog of all MAVLink both ways (pymavlink's format, readable by mavutil and
mavlogdump.py) and the state CSV."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from uauv.harness import mavlink, mavutil


@pytest.fixture
def finished_run(sitl_factory):
    sitl = sitl_factory()
    v = sitl.connect()
    v.get_param(next(iter(v.fetch_params())))
    v.request_message(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    v.wait_time(3.0)
    rc = sitl.stop()
    assert rc == 0 or rc == -2 or rc == 130, "SITL exit code %s on SIGINT; stderr:\n%s" % (rc, sitl.stderr_tail())
    return sitl


def test_tlog_has_both_directions_and_reads_with_mavutil(finished_run):
    tlogs = finished_run.tlogs()
    assert len(tlogs) == 1, "expected one .tlog in %s, found %s" % (finished_run.log_dir, tlogs)
    log = mavutil.mavlink_connection(str(tlogs[0]), dialect="ardupilotmega")
    types_from = {}
    stamps = []
    while True:
        m = log.recv_match()
        if m is None:
            break
        if m.get_type() == "BAD_DATA":
            continue
        types_from.setdefault(m.get_srcSystem(), set()).add(m.get_type())
        stamps.append(m._timestamp)
    assert 1 in types_from and 255 in types_from, "sources in tlog: %s" % sorted(types_from)
    assert {"HEARTBEAT", "PARAM_VALUE", "AUTOPILOT_VERSION", "COMMAND_ACK"} <= types_from[1]
    assert {"HEARTBEAT", "PARAM_REQUEST_LIST", "COMMAND_LONG"} <= types_from[255]
    assert stamps == sorted(stamps), "tlog timestamps go backwards"
    assert len(stamps) > 50


def test_mavlogdump_reads_the_tlog(finished_run):
    tlog = finished_run.tlogs()[0]
    dump = Path(sys.executable).parent / "mavlogdump.py"
    env = dict(os.environ, MAVLINK20="1")
    out = subprocess.run([sys.executable, str(dump), "--types", "HEARTBEAT,PARAM_VALUE", str(tlog)],
                         capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert any("HEARTBEAT" in ln for ln in lines) and any("PARAM_VALUE" in ln for ln in lines), out.stdout[:2000]


def test_state_csv_written(finished_run):
    csvs = finished_run.csvs()
    assert len(csvs) == 1, "expected one .csv in %s, found %s" % (finished_run.log_dir, csvs)
    with open(csvs[0]) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    for col in ("t_s", "x_m", "y_m", "z_m", "arm_rad", "mode", "flight_mode", "armed"):
        assert col in header, "state CSV lacks %s: %s" % (col, header)
    assert len(data) >= 100, "only %d rows for ~4 s at 50 Hz" % len(data)
    text_cols = {header.index("mode"), header.index("flight_mode")}
    for r in data[:5] + data[-5:]:
        assert len(r) == len(header)
        [float(x) for i, x in enumerate(r) if i not in text_cols]
    t = [float(r[0]) for r in data]
    assert t == sorted(t) and t[-1] >= 3.0
