"""Run a Monte Carlo campaign on a Dask cluster: split it into shards, fly each shard with the
`sitl` binary on a worker (`sitl campaign --shard I/N`), bring the shards' files back and merge
them with `sitl campaign --merge` into the same runs.csv and summary a local `sitl campaign`
writes. This module computes nothing itself: the binary draws, flies, evaluates and summarises.

    python -m uauv.campaign CAMPAIGN.toml [--runs N] [--seed S] --out DIR [--workers K]
                            [--scheduler ADDR] [--shards M] [--sitl PATH] [--no-plots]

Without --scheduler it starts a LocalCluster of K worker processes (default: the CPU count),
one thread each. With --scheduler ADDR (tcp://host:8786) it uses that cluster: every worker must
be able to run the binary (--sitl, the same path on every worker) and read the campaign file and
the files it names at the same paths (a shared file system or the same container image). The
shards' outputs travel back to this process through Dask, so the output directory need not be
shared. See docs/campaigns.md, "On a Dask cluster".
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Dict, List, Optional, Sequence

#: Files of a shard directory that the merge reads.
SHARD_FILES = ("campaign.json", "runs.csv", "summary.json")


class CampaignError(RuntimeError):
    """The binary refused the campaign or a shard failed; the message has its error output."""


def shard_command(sitl: str, campaign: str, index: int, count: int, out: str,
                  runs: Optional[int] = None, seed: Optional[int] = None) -> List[str]:
    """The command line that flies shard `index` of `count` into `out` (one job: a Dask worker
    thread is one core)."""
    cmd = [sitl, "campaign", campaign, "--shard", "%d/%d" % (index, count), "--jobs", "1",
           "--out", out, "--no-plots"]
    if runs is not None:
        cmd += ["--runs", str(runs)]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    return cmd


def fly_shard(cmd: Sequence[str], cwd: Optional[str] = None) -> Dict[str, bytes]:
    """Run one shard's command on this machine in a scratch directory; return its files."""
    with tempfile.TemporaryDirectory(prefix="uauv-shard-") as tmp:
        out = os.path.join(tmp, "shard")
        cmd = [out if a == "{out}" else a for a in cmd]
        # The submitter's directory, where the worker has it (a scenario name may be found there).
        cwd = cwd if cwd and os.path.isdir(cwd) else None
        p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            raise CampaignError("%s failed (exit %d):\n%s%s" % (" ".join(cmd), p.returncode,
                                                                 p.stdout, p.stderr))
        return {name: Path(out, name).read_bytes() for name in SHARD_FILES}


def check_campaign(sitl: str, campaign: str, runs: Optional[int], seed: Optional[int],
                   cwd: Optional[str] = None) -> None:
    """Let the binary validate the campaign here before anything is sent to the cluster: bad
    input is refused once, with the binary's own message naming the file and key."""
    with tempfile.TemporaryDirectory(prefix="uauv-check-") as tmp:
        # One run is enough to check everything (a bad --runs is refused as such).
        one = str(runs) if runs is not None and runs < 1 else "1"
        cmd = [sitl, "campaign", campaign, "--runs", one, "--out", os.path.join(tmp, "c"),
               "--no-plots", "--jobs", "1"]
        if seed is not None:
            cmd += ["--seed", str(seed)]
        p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            raise CampaignError(p.stderr.strip() or p.stdout.strip())


def run(campaign: str, out: str, *, runs: Optional[int] = None, seed: Optional[int] = None,
        workers: Optional[int] = None, scheduler: Optional[str] = None,
        shards: Optional[int] = None, sitl: Optional[str] = None, plots: bool = True,
        log=print) -> Path:
    """Fly `campaign` on Dask and merge into `out`; returns the output directory."""
    from dask.distributed import Client, LocalCluster

    if sitl is None:
        from uauv.harness import sitl_binary
        sitl = str(sitl_binary())
    campaign = str(Path(campaign).resolve())
    cwd = str(Path.cwd())
    out_dir = Path(out).resolve()
    if (out_dir / "campaign.json").exists() or (out_dir / "runs.csv").exists():
        raise CampaignError("%s already holds a campaign; choose another --out" % out_dir)
    check_campaign(sitl, campaign, runs, seed, cwd=cwd)
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        threads = sum(client.nthreads().values()) or 1
        count = shards or threads
        log("campaign %s: %d shards on %d worker threads (%s)"
            % (campaign, count, threads, scheduler or "LocalCluster"))
        futures = [client.submit(fly_shard, shard_command(sitl, campaign, i, count, "{out}",
                                                          runs, seed),
                                 cwd, key="uauv-shard-%d-of-%d" % (i, count), pure=False)
                   for i in range(1, count + 1)]
        results = client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    shard_root = out_dir / "shards"
    dirs = []
    for i, files in enumerate(results, 1):
        d = shard_root / ("shard-%d-of-%d" % (i, count))
        d.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (d / name).write_bytes(data)
        dirs.append(str(d))
    cmd = [sitl, "campaign", "--merge", *dirs, "--out", str(out_dir)]
    if not plots:
        cmd.append("--no-plots")
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise CampaignError("merge failed:\n%s%s" % (p.stdout, p.stderr))
    log(p.stdout.rstrip())
    return out_dir


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uauv.campaign",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", help="campaign file (params/campaigns/NAME.toml)")
    ap.add_argument("--runs", type=int, help="number of runs [default: the file's]")
    ap.add_argument("--seed", type=int, help="seed [default: the file's]")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--workers", type=int, help="LocalCluster workers [default: CPU count]")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://host:8786)")
    ap.add_argument("--shards", type=int, help="shards [default: one per worker thread]")
    ap.add_argument("--sitl", help="the sitl binary on the workers [default: $UAUV_SITL_BIN or "
                    "target/release/sitl]")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    a = ap.parse_args(argv)
    if a.shards is not None and a.shards < 1:
        ap.error("--shards must be at least 1")
    if a.workers is not None and a.workers < 1:
        ap.error("--workers must be at least 1")
    try:
        run(a.campaign, a.out, runs=a.runs, seed=a.seed, workers=a.workers,
            scheduler=a.scheduler, shards=a.shards, sitl=a.sitl, plots=not a.no_plots)
    except CampaignError as e:
        print("error: %s" % e, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
