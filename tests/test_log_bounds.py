"""Logs that never endanger the vehicle (issue 22, docs/sitl.md "Log bounds"): the oldest runs
are removed beyond --log-max-runs / --log-max-mb (never the current one), the CSV can be left
out while disarmed (--log-disarmed false), and on a disk the logs fill the run stops writing its
logs while PARAM_SET and mission uploads are still acknowledged and stored."""

import subprocess

import pytest

import flights as F
from uauv.harness import Sitl, mavlink


def test_oldest_runs_removed_beyond_max_runs_and_disarmed_rows_left_out(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    # GIVEN three old runs
    for stem in ["20200101-000000", "20200102-000000", "20200103-000000"]:
        (logs / (stem + ".tlog")).write_bytes(b"x" * 1000)
        (logs / (stem + ".csv")).write_bytes(b"x" * 1000)
    with Sitl(speedup=20, data_dir=tmp_path / "data", log_dir=logs,
              args=["--log-max-runs", "2", "--log-disarmed", "false"]) as sitl:
        v = sitl.connect()
        v.wait_time(3.0)
        sitl.stop()
        out = sitl.stdout_text()
    # THEN only the newest old run and this one are left, and the start said so
    stems = sorted({p.stem for p in logs.glob("*.tlog")})
    assert len(stems) == 2 and stems[0] == "20200103-000000", stems
    assert "removed the 2 oldest run(s)" in out, out
    # AND disarmed all along, this run's CSV has its header only
    csv = logs / (stems[1] + ".csv")
    assert len(csv.read_text().splitlines()) == 1, csv.read_text()[:500]


@pytest.fixture
def small_disk(tmp_path):
    """A 24 MiB tmpfs (the test needs root, as CI has: it fails, not skips, without it)."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    assert r.returncode == 0, "cannot mount a tmpfs for the full-disk test (run as root): %s" % r.stderr
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_full_disk_logs_stop_saves_still_acknowledged_and_stored(small_disk):
    data, logs = small_disk / "data", small_disk / "logs"
    # GIVEN logs at one CSV row per step on a 24 MiB disk, stopping at 16 MB free
    sitl = Sitl(speedup=100, data_dir=data, log_dir=logs,
                args=["--csv-rate", "1000", "--log-min-free-mb", "16"])
    try:
        v = sitl.connect()
        # WHEN the logs fill the disk down to the reserve
        v.wait_statustext(r"^Logs stopped: disk almost full$", timeout_s=600, since_s=0.0)
        csv = sitl.csvs()[0]
        size = csv.stat().st_size
        # THEN a PARAM_SET is still echoed and stored
        v.set_param("NAV_RTL_ALT", 7.5)
        assert "NAV_RTL_ALT = 7.5" in (data / "params.toml").read_text()
        # AND a mission upload is still accepted and stored
        items = F.items_from(v, [(4.0, 0.0, 2.5), (8.0, 0.0, -2.0)], takeoff=True, land=True)
        v.upload_mission_ok(items)
        assert (data / "mission.toml").read_text().count("[[item]]") == len(items)
        # AND the logs no longer grow
        v.wait_time(5.0)
        assert csv.stat().st_size == size
        sitl.stop()
        out = sitl.stdout_text()
        assert "logs: stopped at t = " in out and "CSV rows not written" in out, out
        err = sitl.stderr_tail(50)
        assert "logs stopped at t = " in err and "below --log-min-free-mb 16" in err, err
    finally:
        sitl.close()
