#!/usr/bin/env python3
"""Load bench (issue 11 item 6): `sitl run --speedup 1` under a flood of MAVLink datagrams from
several clients. Measures simulated seconds per wall second over the flood window (from the
vehicle's own ATTITUDE.time_boot_ms, received by a listener at the ground-station remote), and
prints the SITL's exit summary: real time, where datagrams were dropped, peak memory.

    .venv/bin/python scripts/bench_flood.py                # 10 k frames/s, 3 clients, 15 s
    .venv/bin/python scripts/bench_flood.py --rate 20000 --seconds 20 --mix heartbeat=1

Wall-clock figures: run it on a quiet machine (docs/performance.md has the measured ones).
"""

import argparse
import socket
import struct
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "gcs-scripts"))

from uauv.flood import Flood, summary_counts  # noqa: E402
from uauv.harness import Sitl  # noqa: E402

ATTITUDE_ID = 30


class SimClock:
    """Listens at the ground-station remote; keeps the latest (wall, simulated time) from the
    vehicle's ATTITUDE frames, read raw (MAVLink 2: msgid at bytes 7-9, time_boot_ms first in
    the payload) so that a busy link costs the bench little."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.latest = None
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                data = self.sock.recv(4096)
            except OSError:
                continue
            if len(data) >= 14 and data[0] == 0xFD and data[7] | data[8] << 8 | data[9] << 16 == ATTITUDE_ID:
                self.latest = (time.monotonic(), struct.unpack_from("<I", data, 10)[0] * 1e-3)

    def now(self, timeout_s=5.0):
        """The next (wall, simulated) sample."""
        before = self.latest
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.latest is not None and self.latest is not before:
                return self.latest
            time.sleep(0.001)
        return None

    def close(self):
        self._stop.set()
        self._t.join()
        self.sock.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=10_000, help="datagrams (one frame each) per second, all clients")
    ap.add_argument("--clients", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=15.0, help="length of the flood (wall clock)")
    ap.add_argument("--speedup", type=float, default=1.0)
    ap.add_argument("--mix", default="heartbeat=1,command=1,garbage=1,other=1",
                    help="kind=weight,... of heartbeat, command, garbage, other, oversize")
    ap.add_argument("--endpoint", choices=("gcs", "sdk"), default="gcs", help="the port the flood goes to")
    a = ap.parse_args()
    mix = {}
    for part in a.mix.split(","):
        k, _, w = part.partition("=")
        mix[k] = float(w or 1)
    total = sum(mix.values())
    mix = {k: w / total for k, w in mix.items()}

    clock = SimClock()
    sitl = Sitl(speedup=a.speedup)
    sitl.start(clock.port)
    try:
        bound = _wait_bound(sitl, a.endpoint)
        flood = Flood(("127.0.0.1", bound), a.rate, a.clients, mix)
        if clock.now() is None:
            raise SystemExit("no ATTITUDE from the vehicle")
        cpu0 = _cpu_s(sitl.proc.pid)
        flood.start()
        first = clock.now()
        time.sleep(a.seconds)
        last = clock.now()
        cpu1 = _cpu_s(sitl.proc.pid)
        flood.stop()
        time.sleep(1.0)
    finally:
        rc = sitl.stop()
    out = sitl.stdout_text()
    wall = flood.stopped_wall - flood.started_wall
    print("flood: %d datagrams in %.2f s wall from %d clients (%.0f /s), %d send errors; by kind: %s"
          % (flood.total(), wall, a.clients, flood.total() / wall, flood.send_errors,
             ", ".join("%s %d" % kv for kv in sorted(flood.sent.items()))))
    if first is not None and last is not None:
        (t0, s0), (t1, s1) = first, last
        print("real time during the flood: %.3f s simulated in %.3f s wall = %.4f simulated s per wall s"
              % (s1 - s0, t1 - t0, (s1 - s0) / (t1 - t0)))
    if cpu0 is not None and cpu1 is not None and first and last:
        print("sitl CPU during the flood: %.2f s in %.2f s wall (%.0f %% of one core, all threads)"
              % (cpu1 - cpu0, last[0] - first[0], 100 * (cpu1 - cpu0) / (last[0] - first[0])))
    for line in out.splitlines():
        if any(line.startswith("sitl: " + p) for p in ("link in", "link out", "drops", "real time", "could not")):
            print(line)
    counts = summary_counts(out)
    sitl.close()
    clock.close()
    return 0 if rc == 0 and "drops" in counts else 1


def _cpu_s(pid: int):
    """User + system CPU seconds of a process (Linux /proc), None elsewhere."""
    try:
        fields = Path("/proc/%d/stat" % pid).read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    import os
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_bound(sitl: Sitl, endpoint: str, timeout_s: float = 30.0) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for line in sitl.stdout_text().splitlines():
            if line.startswith("sitl: endpoint %s bound " % endpoint):
                return int(line.split()[4].rsplit(":", 1)[1])
        if not sitl.alive():
            raise SystemExit("sitl exited: " + sitl.stderr_tail())
        time.sleep(0.05)
    raise SystemExit("sitl did not bind its %s endpoint" % endpoint)


if __name__ == "__main__":
    sys.exit(main())
