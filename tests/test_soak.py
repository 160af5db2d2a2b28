"""Soak (issue 22), the short CI version of scripts/soak.py: one SITL at speedup 100, missions
across the surface flown back to back by fresh fly_mission.py processes. Every lap succeeds with
no battery level reached (the default SIM_BAT_MIN_PCT floor), the
SITL's resident memory after the last lap is within 1 MB of the first, and the logs stay under
--log-max-mb (20 MB here, less than these laps write: the bound stops this run's logs). The full
200-lap run is `scripts/soak.py --laps 200` (docs/performance.md)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import soak  # noqa: E402

LAPS = 10


def test_ten_missions_back_to_back_from_fresh_connections(tmp_path):
    lines = []
    r = soak.soak(LAPS, speedup=100.0, log_max_mb=20, rss_growth_kb=1024, workdir=tmp_path,
                  out=lines.append)
    assert not r["failed"], "\n".join(lines)
    assert not r["battery_laps"], "\n".join(lines)
    assert len(r["rss_kb"]) == LAPS
    assert r["rss_growth_kb"] <= 1024, "\n".join(lines)
    assert r["log_bytes"] <= 20_000_000, "\n".join(lines)
    assert r["ok"], "\n".join(lines)
