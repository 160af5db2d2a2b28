"""The vehicle's own heartbeat under a flood: three clients flood the ground-station endpoint with
COMMAND_LONGs (each answered with a COMMAND_ACK to every peer) while a quiet ground station at
the default remote only listens. It must hear every HEARTBEAT, counted against simulated time
(the vehicle's ATTITUDE.time_boot_ms), however slow the loop runs under the flood.

Loopback only, bounded: a few thousand datagrams per second for a few wall seconds, sent by a
child process so the listener here keeps up.
"""

import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

from uauv.harness import Sitl

GCS = Path(__file__).resolve().parent.parent / "gcs-scripts"
HEARTBEAT_ID, ATTITUDE_ID = 0, 30

FLOOD = """
import sys, time
sys.path.insert(0, %r)
from uauv.flood import Flood
f = Flood(("127.0.0.1", %d), rate=%g, clients=3, mix={"command": 1.0})
f.start(); time.sleep(%g); f.stop()
print(f.total(), f.send_errors)
"""


class QuietGcs:
    """A socket at the vehicle's ground-station remote that only listens: the simulated time of
    each HEARTBEAT from system 1 (the latest ATTITUDE.time_boot_ms before it), read raw."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.sim_s = None
        self.heartbeats = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                data = self.sock.recv(4096)
            except OSError:
                continue
            if len(data) < 12 or data[0] != 0xFD or data[5] != 1 or data[6] != 1:
                continue
            msgid = data[7] | data[8] << 8 | data[9] << 16
            if msgid == ATTITUDE_ID:
                self.sim_s = struct.unpack_from("<I", data, 10)[0] * 1e-3
            elif msgid == HEARTBEAT_ID and self.sim_s is not None:
                self.heartbeats.append(self.sim_s)

    def wait_sim(self, timeout_wall_s=30.0):
        deadline = time.monotonic() + timeout_wall_s
        while self.sim_s is None and time.monotonic() < deadline:
            time.sleep(0.05)
        return self.sim_s

    def close(self):
        self._stop.set()
        self._t.join()
        self.sock.close()


def _bound_port(sitl, timeout_s=30.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for line in sitl.stdout_text().splitlines():
            if line.startswith("sitl: endpoint gcs bound "):
                return int(line.split()[4].rsplit(":", 1)[1])
        assert sitl.alive(), sitl.stderr_tail()
        time.sleep(0.05)
    raise AssertionError("no endpoint line from the SITL")


def test_quiet_ground_station_hears_every_heartbeat_under_a_flood(tmp_path):
    gcs = QuietGcs()
    sitl = Sitl(speedup=5, data_dir=tmp_path / "data", log_dir=tmp_path / "logs")
    sitl.start(gcs.port)
    try:
        port = _bound_port(sitl)
        assert gcs.wait_sim() is not None, sitl.stderr_tail()
        n0 = len(gcs.heartbeats)
        t0 = gcs.sim_s
        flood = subprocess.run([sys.executable, "-c", FLOOD % (str(GCS), port, 6000.0, 6.0)],
                               capture_output=True, text=True, timeout=120)
        assert flood.returncode == 0, flood.stderr
        t1 = gcs.sim_s
        during = gcs.heartbeats[n0:]
    finally:
        sitl.stop()
    out = sitl.stdout_text()
    gcs.close()
    sitl.close()
    sent, errors = map(int, flood.stdout.split())
    assert sent > 10000 and errors == 0, flood.stdout
    # The flood was answered (so the queues were under load) ...
    link_out = [ln for ln in out.splitlines() if ln.startswith("sitl: link out: ")]
    assert link_out, out
    # ... and the quiet ground station heard a HEARTBEAT in every simulated second of it.
    elapsed = t1 - t0
    assert elapsed > 3.0, (t0, t1)
    stamps = [t0] + during + [t1]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert max(gaps) <= 1.5, "HEARTBEAT gaps of %s s simulated over %.1f s; %s" % (
        sorted(gaps)[-3:], elapsed, link_out[0])
    assert len(during) >= int(elapsed) - 1, (len(during), elapsed, link_out[0])
