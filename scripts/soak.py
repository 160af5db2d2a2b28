#!/usr/bin/env python3
"""Soak test of one `sitl run` (issue 22): missions across the surface flown back to back, each by
a fresh `gcs-scripts/fly_mission.py` process (a fresh connection, as a user's scripts are), against
one SITL left up. Every lap must succeed without a battery level being reached (the default
SIM_BAT_MIN_PCT floor); the SITL's resident memory after the last lap must be
within --rss-growth-kb of the first; the data directory's logs must stay under their bound.

    .venv/bin/python scripts/soak.py --laps 200 --speedup 100     # the full one (~5 simulated h)

tests/test_soak.py runs a short version in CI. Prints one line per lap and a summary; exit status
0 when every check holds.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "gcs-scripts"))

from uauv.harness import Sitl, free_udp_port  # noqa: E402

PLAN = REPO / "gcs-scripts" / "cross_surface.plan"


def rss_kb(pid: int) -> int:
    """Resident memory of `pid` [kB] (Linux VmRSS)."""
    for line in Path("/proc/%d/status" % pid).read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS for pid %d" % pid)


def dir_bytes(d: Path) -> int:
    """What the runs (tlog + CSV) of a log directory take."""
    return sum(p.stat().st_size for p in d.rglob("*") if p.is_file() and p.suffix in (".tlog", ".csv"))


def soak(laps: int, speedup: float, log_max_mb: int, rss_growth_kb: int, workdir: Path | None = None,
         out=print) -> dict:
    """Fly `laps` missions; returns the figures and whether each check held ("ok")."""
    sitl = Sitl(speedup=speedup, data_dir=(workdir / "data") if workdir else None,
                log_dir=(workdir / "logs") if workdir else None,
                args=["--log-max-mb", str(log_max_mb), "--csv-rate", "50"])
    port = free_udp_port()
    sitl.start(port)
    report = {"laps": laps, "failed": [], "battery_laps": [], "rss_kb": [], "log_bytes": 0, "wall_s": 0.0}
    t0 = time.monotonic()
    try:
        for lap in range(1, laps + 1):
            t = time.monotonic()
            r = subprocess.run([sys.executable, str(REPO / "gcs-scripts" / "fly_mission.py"),
                                "--plan", str(PLAN), "--connect", "udpin:127.0.0.1:%d" % port,
                                "--timeout", "600"],
                               cwd=REPO, capture_output=True, text=True, timeout=600)
            rss = rss_kb(sitl.proc.pid)
            report["rss_kb"].append(rss)
            ok = r.returncode == 0
            if "vehicle: Battery" in r.stdout:
                # With the default SIM_BAT_MIN_PCT floor no battery level is ever reached.
                report["battery_laps"].append(lap)
            if not ok:
                report["failed"].append((lap, (r.stdout + r.stderr).strip().splitlines()[-3:]))
            out("lap %d/%d: %s in %.1f s wall, SITL RSS %d kB, logs %.1f MB"
                % (lap, laps, "ok" if ok else "FAILED", time.monotonic() - t, rss,
                   dir_bytes(sitl.log_dir) / 1e6))
        report["log_bytes"] = dir_bytes(sitl.log_dir)
        report["wall_s"] = time.monotonic() - t0
    finally:
        sitl.stop()
        stdout = sitl.stdout_text()
        sitl.close()
    report["sim_s"] = next((float(line.split("t = ")[1].split()[0]) for line in stdout.splitlines()
                            if line.startswith("sitl: stopped") and "t = " in line), None)
    growth = report["rss_kb"][-1] - report["rss_kb"][0] if report["rss_kb"] else 0
    report["rss_growth_kb"] = growth
    report["ok"] = (not report["failed"] and not report["battery_laps"] and growth <= rss_growth_kb
                    and report["log_bytes"] <= log_max_mb * 1_000_000)
    out("soak: %d laps, %d failed; simulated %s s in %.0f s wall; SITL RSS first %d kB, last %d kB "
        "(growth %d kB, allowed %d); logs %.1f MB (bound %d MB); battery texts in %d laps: %s"
        % (laps, len(report["failed"]), report["sim_s"], report["wall_s"],
           report["rss_kb"][0] if report["rss_kb"] else 0, report["rss_kb"][-1] if report["rss_kb"] else 0,
           growth, rss_growth_kb, report["log_bytes"] / 1e6, log_max_mb, len(report["battery_laps"]),
           "ok" if report["ok"] else "FAILED"))
    for lap, tail in report["failed"]:
        out("  lap %d: %s" % (lap, " | ".join(tail)))
    return report


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--laps", type=int, default=200)
    ap.add_argument("--speedup", type=float, default=100.0)
    ap.add_argument("--log-max-mb", type=int, default=200, help="the SITL's --log-max-mb, and the bound checked")
    ap.add_argument("--rss-growth-kb", type=int, default=1024)
    ap.add_argument("--workdir", type=Path, default=None, help="keep the data and logs here")
    a = ap.parse_args()
    return 0 if soak(a.laps, a.speedup, a.log_max_mb, a.rss_growth_kb, a.workdir)["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
