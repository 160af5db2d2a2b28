"""Durable parameters over real UDP with pymavlink and kill -9 (issue 11 item 4).

A ground station streams PARAM_SETs as fast as the link takes them; the SITL is killed with
SIGKILL at a random moment (seeded), restarted on the same data directory, and every value
whose PARAM_VALUE acknowledgement arrived must have survived: the parameter reads back as the
last acknowledged value, or as one sent after it (a value may be on disk before its ack left, or
its ack lost with the process; never older). Then damaged stores: a 0-byte or cut file is never
read as "no values".
"""

import os
import random
import signal
import time

import pytest

from uauv import params as pl
from uauv.harness import mavlink

# REAL32 parameters with wide ranges, far from anything this test flies; each PARAM_SET gives
# its parameter a value it never had before, so an acknowledgement names exactly one send.
NAMES = {"MIS_CEILING": (60.0, 0.25), "NAV_RTL_ALT": (6.0, 0.125), "MIS_MAX_DIST": (1100.0, 1.0)}
KILLS = int(os.environ.get("UAUV_DURABLE_KILLS", "25"))
SEED = int(os.environ.get("UAUV_DURABLE_SEED", "11"))


def _stream_then_kill(v, sitl, rng, sent, acked):
    """PARAM_SETs round-robin for a random time, acks noted as they come; then SIGKILL."""
    conn = v.conn
    stream_s = rng.uniform(0.05, 0.8)
    end = time.monotonic() + stream_s
    names = list(NAMES)
    i = 0
    with v._lock:
        while time.monotonic() < end:
            name = names[i % len(names)]
            base, step = NAMES[name]
            value = base + step * len(sent[name])
            sent[name].append(value)
            conn.mav.param_set_send(conn.target_system, conn.target_component, name.encode(), value, pl.REAL32)
            i += 1
            # Read what has arrived without waiting long: a burst of sets in flight.
            deadline = time.monotonic() + rng.uniform(0.0, 0.004)
            while True:
                m = conn.recv_match(type="PARAM_VALUE", blocking=False)
                if m is None:
                    if time.monotonic() >= deadline:
                        break
                    time.sleep(0.0005)
                    continue
                p = pl.from_msg(m)
                if p.name in sent and p.value in sent[p.name]:
                    idx = sent[p.name].index(p.value)
                    acked[p.name] = max(acked.get(p.name, -1), idx)
        os.kill(sitl.proc.pid, signal.SIGKILL)
    sitl.proc.wait(10)
    return i


def test_acknowledged_values_survive_kill_minus_9(sitl_factory):
    rng = random.Random(SEED)
    sitl = sitl_factory()
    v = sitl.connect()
    initial = {n: v.get_param(n) for n in NAMES}
    sent = {n: [] for n in NAMES}
    acked = {}
    total_sets = 0
    for kill in range(KILLS):
        total_sets += _stream_then_kill(v, sitl, rng, sent, acked)
        v = sitl.restart()
        for name in NAMES:
            got = v.get_param(name)
            if name not in acked:
                # Nothing acknowledged yet: the default, or a value sent (saved, ack lost).
                assert got in [initial[name]] + sent[name], (kill, name, got)
                continue
            allowed = sent[name][acked[name]:]
            assert any(got == pytest.approx(a, abs=1e-6) for a in allowed), (
                "kill %d: %s reads %r after restart; last acknowledged %r (sent after it: %r)"
                % (kill, name, got, sent[name][acked[name]], allowed[1:6]))
            # What survived is the new baseline: later sends continue from there.
            idx = min(range(len(allowed)), key=lambda k: abs(allowed[k] - got)) + acked[name]
            acked[name] = idx
    assert sum(len(s) for s in sent.values()) == total_sets
    # The test meant something: many acknowledgements arrived before the kills.
    assert len(acked) == len(NAMES) and all(a > 10 for a in acked.values()), acked
    out = sitl.stdout_text()
    assert "loaded the last good copy" not in out, "an undamaged store fell back to its copy"


def _start_expecting_exit(sitl):
    sitl.start(gcs_port=1)
    try:
        return sitl.proc.wait(30)
    except Exception:
        pytest.fail("SITL kept running with a damaged parameter store and no good copy")


def test_damaged_store_loads_the_last_good_copy_or_refuses(sitl_factory):
    sitl = sitl_factory()
    v = sitl.connect()
    assert v.set_param("MIS_CEILING", 45.5).value == 45.5
    assert v.set_param("MIS_CEILING", 40.0).value == 40.0
    sitl.stop()
    store = sitl.data_dir / "params.toml"
    text = store.read_text()
    assert "MIS_CEILING = 40.0" in text and (sitl.data_dir / "params.toml.bak").exists()
    # Cut mid-number ("MIS_CEILING = 4"): valid TOML that used to load as 4 m.
    cut = text[:text.index("40.0") + 1]
    store.write_text(cut)
    v = sitl.connect()
    # The last good copy is the store before the latest write: 45.5; and the start says so.
    assert v.get_param("MIS_CEILING") == 45.5
    out = sitl.stdout_text()
    assert "params notice:" in out and "is damaged" in out and "params.toml.bak" in out, out
    assert "loaded from the last good copy" in out
    assert (sitl.data_dir / "params.toml.damaged").read_text() == cut
    sitl.stop()
    # 0 bytes with no good copy: the start stops, naming the file, and changes nothing.
    (sitl.data_dir / "params.toml.bak").unlink()
    store.write_text("")
    rc = _start_expecting_exit(sitl)
    assert rc != 0
    err = sitl.stderr_tail(50)
    assert "params.toml" in err and "damaged" in err and "-w" in err, err
    assert store.read_text() == ""


def test_leftover_temporary_file_removed_with_a_notice(sitl_factory):
    sitl = sitl_factory()
    v = sitl.connect()
    assert v.set_param("NAV_RTL_ALT", 7.5).value == 7.5
    sitl.stop()
    tmp = sitl.data_dir / "params.toml.tmp"
    tmp.write_text("NAV_RTL_ALT = 99")
    v = sitl.connect()
    assert v.get_param("NAV_RTL_ALT") == 7.5
    assert not tmp.exists()
    assert "params notice: removed" in sitl.stdout_text()
