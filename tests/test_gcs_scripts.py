"""The user scripts in gcs-scripts/ run as a user runs them (subprocesses) against the SITL."""

import subprocess
import sys
from pathlib import Path

import pytest

import fw_table

GCS = Path(__file__).resolve().parent.parent / "gcs-scripts"


def _run(args, timeout=120, env=None):
    return subprocess.run([sys.executable] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture
def script_sitl(sitl_factory):
    """A SITL whose ground-station port is left to a script; the harness watches on the SDK port."""
    sitl = sitl_factory()
    v = sitl.connect(side="sdk")
    return sitl, v


def test_param_tool_list_get_set(script_sitl):
    sitl, v = script_sitl
    url = "udpin:127.0.0.1:%d" % sitl.gcs_port
    out = _run([GCS / "param_tool.py", "--connect", url, "list"])
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if "=" in ln]
    assert len(lines) == len(fw_table.read_table()), out.stdout[-2000:]
    out = _run([GCS / "param_tool.py", "--connect", url, "get", "NAV_TKO_ALT"])
    assert out.returncode == 0 and "NAV_TKO_ALT" in out.stdout, out.stdout + out.stderr
    out = _run([GCS / "param_tool.py", "--connect", url, "set", "NAV_TKO_ALT", "3.5"])
    assert out.returncode == 0, out.stdout + out.stderr
    assert v.get_param("NAV_TKO_ALT") == pytest.approx(3.5)
    # Refused: out of range. Exit status 1, old value kept and reported.
    out = _run([GCS / "param_tool.py", "--connect", url, "set", "NAV_TKO_ALT", "1e6"])
    assert out.returncode == 1, out.stdout + out.stderr
    assert "refused" in out.stderr
    assert v.get_param("NAV_TKO_ALT") == pytest.approx(3.5)
    out = _run([GCS / "param_tool.py", "--connect", url, "set", "FS_LINK_ACT", "1"])
    assert out.returncode == 0, out.stdout + out.stderr
    assert v.get_param("FS_LINK_ACT") == 1


def test_fly_mission_waypoint_list_with_depths(script_sitl, tmp_path):
    sitl, v = script_sitl
    wp = tmp_path / "dive.txt"
    wp.write_text("# north, east, alt (negative = depth)\n0, 0, -1.0\n3, 0, -2.0\n")
    proc = subprocess.Popen([sys.executable, str(GCS / "fly_mission.py"), "--waypoints", str(wp),
                             "--connect", "udpin:127.0.0.1:%d" % sitl.gcs_port, "--timeout", "300"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        v.wait_mode("MISSION", 60)
        v.wait_depth(1.6, 2.4, 90)
        v.wait_disarmed(150)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "mission complete" in out and "depth" in out, out
    assert -0.3 <= v.rel_alt_m <= 0.3


def test_fly_mission_reports_refusal(script_sitl):
    sitl, v = script_sitl
    limit = v.get_param("MIS_MAX_DEPTH")
    out = _run([GCS / "fly_mission.py", "--wp", "2,0,%g" % -(limit + 2), "--connect",
                "udpin:127.0.0.1:%d" % sitl.gcs_port], timeout=120)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "refused" in out.stdout and "INVALID_PARAM7" in out.stdout, out.stdout
    assert not v.armed
