#!/usr/bin/env python3
"""The live view's cost to the loop, in instructions (docs/performance.md, "The live view").

Runs `sitl run` under `valgrind --tool=callgrind --separate-threads=yes`, floating disarmed, with
or without `--view` and one WebSocket client that reads every message (a raw-socket reader: no
package needed), and prints the loop thread's instructions (thread 1: `Runner::run` is on the
main thread) per simulated step. Instructions, not wall time: robust on a loaded machine.

    .venv/bin/python scripts/view_bench.py --speedup inf --duration 200
    .venv/bin/python scripts/view_bench.py --speedup 1 --duration 20
"""
import argparse
import base64
import os
import re
import socket
import subprocess
import tempfile
import threading

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DT_S = 0.001  # the loop's step (SIM_DT default)


def client(addr, counts):
    host, port = addr.rsplit(":", 1)
    s = socket.create_connection((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        f"GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode()
    )
    while True:
        b = s.recv(65536)
        if not b:
            return
        counts["state"] += b.count(b'"type":"state"')


def run(speedup, duration, view, out_dir):
    data = tempfile.mkdtemp()
    out = os.path.join(out_dir, f"callgrind.{'view' if view else 'plain'}.out")
    cmd = [
        "valgrind", "--tool=callgrind", "--separate-threads=yes", f"--callgrind-out-file={out}",
        os.path.join(ROOT, "target/release/sitl"), "run", "--data-dir", data,
        "--log-dir", os.path.join(data, "logs"), "--gcs-bind", "127.0.0.1:0",
        "--sdk-bind", "127.0.0.1:0", "--gcs-remote", "127.0.0.1:9", "--sdk-remote", "127.0.0.1:9",
        "--speedup", speedup, "--duration", str(duration),
    ] + (["--view", "127.0.0.1:0"] if view else [])
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    counts = {"state": 0}
    lines = []
    for line in p.stdout:
        lines.append(line.rstrip())
        if line.startswith("sitl: view http://"):
            addr = line.strip().split("http://", 1)[1].rstrip("/")
            threading.Thread(target=client, args=(addr, counts), daemon=True).start()
    if p.wait() != 0:
        raise SystemExit(f"sitl failed: {lines}")
    with open(out + "-01") as f:
        total = int(re.search(r"^summary: (\d+)", f.read(), re.M).group(1))
    steps = round(duration / DT_S)
    extra = next((l for l in lines if l.startswith("sitl: view:")), "")
    return total, steps, counts["state"], extra


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speedup", default="inf")
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--out", default=tempfile.mkdtemp(prefix="view-bench-"))
    a = ap.parse_args()
    plain = run(a.speedup, a.duration, False, a.out)
    view = run(a.speedup, a.duration, True, a.out)
    for name, (total, steps, got, extra) in (("without --view", plain), ("with --view + 1 client", view)):
        print(f"{name:24} loop thread {total:>14,} instructions, {total / steps:8.1f} per step"
              f" ({steps} steps; {got} state messages read) {extra}")
    d = view[0] - plain[0]
    print(f"view's cost: {d / plain[1]:.1f} instructions per step, {100 * d / plain[0]:.2f} % of the loop"
          f" (callgrind files in {a.out})")


if __name__ == "__main__":
    main()
