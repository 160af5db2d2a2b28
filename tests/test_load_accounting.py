"""Load accounting over real UDP (issue 11 item 6): under a flood from three clients (frames built
with pymavlink, plus garbage and oversize datagrams), with the SITL frozen for a while so that
its socket receive buffer overflows, every datagram sent is either handed to the firmware or
counted where it was dropped, and the exit summary and a log line say where.

This checks the accounting, not the speed: how fast the loop runs under a flood is measured by
`scripts/bench_flood.py` (figures in docs/performance.md).
"""

import os
import random
import signal
import socket
import time
from pathlib import Path

import pytest

from uauv.flood import Flood, frames
from uauv.harness import Sitl


def _wait_line(sitl, prefix, timeout_s=30.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for line in sitl.stdout_text().splitlines():
            if line.startswith(prefix):
                return line
        assert sitl.alive(), sitl.stderr_tail()
        time.sleep(0.05)
    pytest.fail("no %r line from the SITL" % prefix)


def _number_before(line, word):
    """The integer right before `word` in a summary line."""
    head = line[:line.index(word)].split()
    return int(head[-1])


def _recv_buffer_bytes():
    # The SITL asks for 4 MiB; Linux caps it at rmem_max and doubles it for bookkeeping.
    try:
        rmem_max = int(Path("/proc/sys/net/core/rmem_max").read_text())
    except OSError:
        rmem_max = 4 << 20
    return 2 * min(4 << 20, rmem_max)


@pytest.mark.skipif(not Path("/proc/net/udp").exists(), reason="socket drops are read from /proc/net/udp")
def test_flood_every_datagram_delivered_or_counted_where_dropped(tmp_path):
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sitl = Sitl(speedup=1, data_dir=tmp_path / "data", log_dir=tmp_path / "logs")
    sitl.start(sink.getsockname()[1])
    try:
        line = _wait_line(sitl, "sitl: endpoint gcs bound ")
        port = int(line.split()[4].rsplit(":", 1)[1])
        _wait_line(sitl, "sitl: ready")
        mix = {"heartbeat": 0.3, "command": 0.2, "garbage": 0.2, "other": 0.2, "oversize": 0.1}
        flood = Flood(("127.0.0.1", port), rate=3000, clients=3, mix=mix)
        flood.start()
        time.sleep(1.0)
        # Frozen (SIGSTOP: sockets and loop alike), a burst larger than the receive buffer.
        os.kill(sitl.proc.pid, signal.SIGSTOP)
        burst = frames("heartbeat", 256, random.Random(2))
        n_burst = 3 * _recv_buffer_bytes() // 256
        blaster = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for i in range(n_burst):
            blaster.sendto(burst[i % 256], ("127.0.0.1", port))
        time.sleep(2.0)
        os.kill(sitl.proc.pid, signal.SIGCONT)
        time.sleep(1.0)
        flood.stop()
        # Let the SITL take what is queued, and log its first drop report (every 5 s).
        time.sleep(2.5)
    finally:
        if sitl.proc is not None:
            os.kill(sitl.proc.pid, signal.SIGCONT)
        rc = sitl.stop()
    out, err = sitl.stdout_text(), sitl.stderr_tail(200)
    sitl.close()
    sink.close()
    assert rc == 0, err
    sent = flood.total() + n_burst
    assert flood.send_errors == 0
    link_in = [l for l in out.splitlines() if l.startswith("sitl: link in: ")][0]
    drops = [l for l in out.splitlines() if l.startswith("sitl: drops: ")][0]
    delivered = _number_before(link_in, "datagrams")
    socket_drops = _number_before(drops, "socket receive buffer full")
    oversize = _number_before(drops, "oversize")
    queue_full = _number_before(drops, "loop queue full")
    no_slot = _number_before(drops, "no peer slot")
    firmware = _number_before(drops, "by the firmware")
    # Every datagram is accounted for, exactly: handed to the firmware, or dropped at the socket
    # buffer, as oversize, or at the full loop queue.
    assert delivered + socket_drops + oversize + queue_full == sent, (sent, link_in, drops)
    assert no_slot == 0
    # The burst overflowed the frozen socket's buffer; oversize ones were all refused; the
    # firmware dropped garbage and frames for system 99.
    assert socket_drops > 0, drops
    assert 0 < oversize <= flood.sent["oversize"], drops
    assert 0 < firmware <= flood.sent["garbage"] + flood.sent["other"], drops
    # And the log said so while it ran.
    assert "datagrams dropped in the last" in err and "socket receive buffer full" in err, err
    # The real-time line is there (its figure is the bench's business, not a test's).
    assert any(l.startswith("sitl: real time: ") for l in out.splitlines())
