"""MAVLink datagram floods for the load bench and test (issue 11 item 6): frames built with
pymavlink, sent by several client sockets at a total rate, each kind counted.

Kinds: `heartbeat` (a ground station's, accepted), `command` (COMMAND_LONG of MAV_CMD_USER_1: the
vehicle answers UNSUPPORTED to every peer), `garbage` (random bytes), `other` (a COMMAND_LONG for
system 99: dropped by the firmware), `oversize` (3000 bytes: dropped by the sockets).
"""

from __future__ import annotations

import os
import random
import socket
import threading
import time
from typing import Dict, List, Sequence, Tuple

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

KINDS = ("heartbeat", "command", "garbage", "other", "oversize")


def frames(kind: str, n: int, rng: random.Random, sysid: int = 250) -> List[bytes]:
    """n datagrams of one kind (sequence numbers counting up)."""
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=190)
    out = []
    for i in range(n):
        mav.seq = i % 256
        if kind == "heartbeat":
            m = mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        elif kind in ("command", "other"):
            target = 1 if kind == "command" else 99
            m = mav.command_long_encode(target, 1, mavlink.MAV_CMD_USER_1, 0, i, 0, 0, 0, 0, 0, 0)
        elif kind == "garbage":
            out.append(bytes(rng.randrange(256) for _ in range(rng.randrange(20, 80))))
            continue
        elif kind == "oversize":
            out.append(bytes(3000))
            continue
        else:
            raise ValueError(kind)
        out.append(m.pack(mav))
    return out


class Flood:
    """`clients` sockets sending `mix` (kind -> share) to `target` at `rate` datagrams/s in
    total, until stop(). `sent` counts per kind."""

    def __init__(self, target: Tuple[str, int], rate: float, clients: int = 3,
                 mix: Dict[str, float] = None, seed: int = 1):
        self.target = target
        self.rate = rate
        self.mix = mix or {"heartbeat": 0.25, "command": 0.25, "garbage": 0.25, "other": 0.25}
        rng = random.Random(seed)
        kinds = [k for k, w in self.mix.items() for _ in range(max(1, round(w * 100)))]
        self.pool = {k: frames(k, 256, rng) for k in self.mix}
        self.order = [kinds[rng.randrange(len(kinds))] for _ in range(4096)]
        self.socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(clients)]
        for s in self.socks:
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
        self.sent: Dict[str, int] = {k: 0 for k in self.mix}
        self.send_errors = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: List[threading.Thread] = []
        self.started_wall = None
        self.stopped_wall = None

    def start(self) -> None:
        self.started_wall = time.monotonic()
        for i, s in enumerate(self.socks):
            t = threading.Thread(target=self._run, args=(i, s), daemon=True)
            t.start()
            self._threads.append(t)

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join()
        self.stopped_wall = time.monotonic()

    def close(self) -> None:
        for s in self.socks:
            s.close()

    def total(self) -> int:
        return sum(self.sent.values())

    def _run(self, index: int, sock: socket.socket) -> None:
        per_client = self.rate / len(self.socks)
        t0 = time.monotonic()
        n = 0
        counts = {k: 0 for k in self.mix}
        errors = 0
        while not self._stop.is_set():
            due = int((time.monotonic() - t0) * per_client)
            while n < due:
                kind = self.order[(n * len(self.socks) + index) % len(self.order)]
                data = self.pool[kind][n % 256]
                try:
                    sock.sendto(data, self.target)
                    counts[kind] += 1
                except (BlockingIOError, OSError):
                    errors += 1
                n += 1
            time.sleep(0.0005)
        with self._lock:
            for k, c in counts.items():
                self.sent[k] += c
            self.send_errors += errors


def summary_counts(stdout: str) -> Dict[str, Sequence[int]]:
    """The numbers of each `sitl: <prefix>: ...` summary line, in order."""
    import re
    out = {}
    for line in stdout.splitlines():
        m = re.match(r"sitl: ([a-z ]+): (.*)", line)
        if m:
            out[m.group(1)] = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", m.group(2))]
    return out
