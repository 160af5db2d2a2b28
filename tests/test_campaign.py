"""Monte Carlo campaigns through the Dask driver (gcs-scripts/uauv/campaign.py): a 20-run
campaign flown by a 2-worker LocalCluster gives the same runs.csv, byte for byte, as the binary's
local run, and bad input comes back as the binary's own error."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from uauv import campaign as dask_campaign
from uauv.harness import sitl_binary

ROOT = Path(__file__).resolve().parent.parent

SMALL = """
scenario = "water-step"
runs = 20
seed = 11
[plant]
"vehicle.mass_kg" = { normal = [1.2, 0.03], truncate = [1.1, 1.3] }
"medium.rho_water_kg_m3" = { choice = [1000.0, 1025.0] }
"environment.current_enu_m_s" = { speed = { uniform = [0.0, 0.2] }, toward_deg = { uniform = [0.0, 360.0] } }
[params]
"SMC_WZ_LAM" = { uniform = [3.0, 5.0] }
"""


def _sitl(*args):
    return subprocess.run([str(sitl_binary()), "campaign", *args], cwd=ROOT,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_local_cluster_rows_equal_the_local_run(tmp_path):
    c = tmp_path / "small.toml"
    c.write_text(SMALL)
    local = tmp_path / "local"
    p = _sitl(str(c), "--jobs", "2", "--out", str(local), "--no-plots")
    assert p.returncode == 0, p.stderr
    dist = tmp_path / "dask"
    # Three shards on two workers: uneven on purpose.
    r = subprocess.run([sys.executable, "-m", "uauv.campaign", str(c), "--out", str(dist),
                        "--workers", "2", "--shards", "3", "--no-plots"],
                       cwd=ROOT / "gcs-scripts", stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "3 shards on 2 worker threads" in r.stdout, r.stdout
    rows = (local / "runs.csv").read_text()
    assert len(rows.splitlines()) == 21
    assert (dist / "runs.csv").read_text() == rows
    a = json.loads((local / "summary.json").read_text())
    b = json.loads((dist / "summary.json").read_text())
    for k in ("runs", "successes", "success_rate", "simulated_s", "metrics", "failures"):
        assert a[k] == b[k], k
    assert sorted(p.name for p in (dist / "shards").iterdir()) == [
        "shard-1-of-3", "shard-2-of-3", "shard-3-of-3"]
    # The merged campaign reruns like a local one.
    p = _sitl("--rerun", str(dist), "--run", "7", "--no-plots")
    assert p.returncode == 0 and "identical to run 7" in p.stdout, p.stdout + p.stderr


def test_bad_campaign_is_refused_before_the_cluster_starts(tmp_path):
    c = tmp_path / "bad.toml"
    c.write_text(SMALL.replace("normal = [1.2, 0.03]", "normal = [1.2, -0.03]"))
    with pytest.raises(dask_campaign.CampaignError) as e:
        dask_campaign.run(str(c), str(tmp_path / "out"), workers=1, log=lambda *_: None)
    assert "bad.toml" in str(e.value) and "sd = -0.03 < 0" in str(e.value)
    assert not (tmp_path / "out").exists()


def test_shard_commands_cover_every_shard_with_the_overrides():
    cmds = [dask_campaign.shard_command("sitl", "c.toml", i, 4, "{out}", runs=10, seed=3)
            for i in range(1, 5)]
    assert [c[c.index("--shard") + 1] for c in cmds] == ["1/4", "2/4", "3/4", "4/4"]
    assert all(c[c.index("--runs") + 1] == "10" and c[c.index("--seed") + 1] == "3" for c in cmds)


def test_driver_runs_from_the_repository_root():
    # The top-level uauv/ shim: no PYTHONPATH, started from the root as docs/campaigns.md shows.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run([sys.executable, "-m", "uauv.campaign", "--help"], cwd=ROOT, env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "usage: python -m uauv.campaign" in r.stdout and "--scheduler" in r.stdout, r.stdout
