"""Malformed datagrams are dropped (and counted), never crash the vehicle or change its state."""

import random
import re

import pytest

from uauv import params as pl
from uauv.harness import mavlink


def _param_row(v):
    ps = v.fetch_params()
    for p in ps.values():
        if p.type == pl.REAL32:
            return p
    pytest.fail("no REAL32 parameter")


def _frame(v, msg) -> bytes:
    return msg.pack(v.conn.mav)


def _still_alive(v, p):
    """The process runs, answers a read, and the parameter is unchanged."""
    assert v.sitl is None or v.sitl.alive(), "SITL died: %s" % v.sitl.stderr_tail()
    assert v.get_param(p.name) == p.value, "%s changed" % p.name
    v.wait_heartbeat(3.0)


@pytest.fixture
def probe(module_vehicle):
    v = module_vehicle
    return v, _param_row(v)


def test_garbage(probe):
    v, p = probe
    rng = random.Random(4)
    for n in (1, 7, 64, 279, 280, 1500):
        v.send_raw(bytes(rng.randrange(256) for _ in range(n)))
    # Garbage that starts with the MAVLink 2 magic and claims a long payload.
    v.send_raw(b"\xfd\xff\x00\x00\x00\x01\x01\x16\x00\x00" + bytes(20))
    v.send_raw(b"")
    v.send_raw(bytes(65000))
    _still_alive(v, p)


def test_truncated_frames(probe):
    v, p = probe
    f = _frame(v, v.conn.mav.param_set_encode(v.conn.target_system, v.conn.target_component,
                                              p.name.encode(), p.value + 1.0, pl.REAL32))
    for cut in (1, 5, 10, len(f) // 2, len(f) - 1):
        v.send_raw(f[:cut])
    _still_alive(v, p)


def test_bad_crc_dropped(probe):
    v, p = probe
    f = bytearray(_frame(v, v.conn.mav.param_set_encode(v.conn.target_system, v.conn.target_component,
                                                        p.name.encode(), p.value + 1.0, pl.REAL32)))
    f[-1] ^= 0xFF  # CRC high byte (unsigned frame: the CRC is the last two bytes)
    for _ in range(5):
        v.send_raw(bytes(f))
    _still_alive(v, p)


def test_drops_are_counted(sitl_factory):
    """The SITL's exit summary counts what it dropped: malformed datagrams at the host,
    frames the firmware refused (bad CRC, wrong target)."""
    sitl = sitl_factory()
    v = sitl.connect()
    p = _param_row(v)
    f = bytearray(_frame(v, v.conn.mav.param_set_encode(v.conn.target_system, v.conn.target_component,
                                                        p.name.encode(), p.value + 1.0, pl.REAL32)))
    f[-1] ^= 0xFF
    for _ in range(7):
        v.send_raw(bytes(f))
    for _ in range(3):
        v.send_raw(b"garbage, not MAVLink")
    v.send_raw(_frame(v, v.conn.mav.param_set_encode(99, 1, p.name.encode(), p.value + 1.0, pl.REAL32)))
    _still_alive(v, p)
    sitl.stop()
    out = sitl.stdout_text()
    m = re.search(r"(\d+) malformed.*firmware: (\d+) frames accepted, (\d+) dropped", out)
    assert m, "no link summary on stdout:\n" + out
    malformed, dropped = int(m.group(1)), int(m.group(3))
    assert malformed + dropped >= 11, "7 bad-CRC + 3 garbage + 1 wrong target, summary says: %s" % m.group(0)


def test_drops_reported_in_sys_status(probe):
    """A ground station sees what the firmware dropped: SYS_STATUS.errors_comm counts it (one per
    unreadable datagram) and drop_rate_comm is its share of the frames received [c%]."""
    v, p = probe
    _still_alive(v, p)  # earlier tests' garbage has been handled
    before = v.wait_message("SYS_STATUS", 3.0).errors_comm
    n = 5
    for _ in range(n):
        v.send_raw(b"garbage, not MAVLink")
    after = v.wait_message("SYS_STATUS", 5.0, condition=lambda m: m.errors_comm >= before + n)
    assert after.errors_comm == before + n, "%d garbage datagrams: errors_comm %d -> %d" % (
        n, before, after.errors_comm)
    assert 0 < after.drop_rate_comm <= 10000, after
    _still_alive(v, p)


def test_payload_corruption_with_stale_crc(probe):
    v, p = probe
    f = bytearray(_frame(v, v.conn.mav.param_set_encode(v.conn.target_system, v.conn.target_component,
                                                        p.name.encode(), p.value + 1.0, pl.REAL32)))
    f[12] ^= 0x40
    v.send_raw(bytes(f))
    _still_alive(v, p)


def test_wrong_target_ids_ignored(probe):
    v, p = probe
    mav = v.conn.mav
    for ts, tc in ((99, 1), (v.conn.target_system, 77)):
        v.send_raw(_frame(v, mav.param_set_encode(ts, tc, p.name.encode(), p.value + 1.0, pl.REAL32)))
        v.send_raw(_frame(v, mav.command_long_encode(ts, tc, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                     1, 21196, 0, 0, 0, 0, 0)))
        v.send_raw(_frame(v, mav.mission_clear_all_encode(ts, tc, 0)))
    v.wait_time(1.0)
    assert not v.armed, "armed by a COMMAND_LONG addressed to another system/component"
    acks = [a for a in v.acks if a.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM]
    assert not acks, "answered a command addressed to someone else: %s" % acks
    _still_alive(v, p)


def test_several_frames_in_one_datagram_all_handled(probe):
    v, p = probe
    mav = v.conn.mav
    names = [q.name for q in list(v.fetch_params().values())[:3]]
    blob = b"".join(_frame(v, mav.param_request_read_encode(v.conn.target_system, v.conn.target_component,
                                                            n.encode(), -1)) for n in names)
    got = v.collect("PARAM_VALUE")
    v.send_raw(blob)
    try:
        v.wait_until(lambda: set(names) <= {pl.from_msg(m).name for m in got}, 3.0,
                     "PARAM_VALUE for all %d requests of one datagram" % len(names),
                     lambda: "got %s" % sorted({pl.from_msg(m).name for m in got}))
    finally:
        v.uncollect(got)


def test_mavlink1_frame_does_not_crash(probe):
    v, p = probe
    m1 = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    m1.WIRE_PROTOCOL_VERSION = "1.0"
    hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
    try:
        raw = hb.pack(m1, force_mavlink1=True)
    except TypeError:
        raw = hb.pack(m1)
    v.send_raw(raw)
    _still_alive(v, p)


def test_link_still_answers_after_a_flood(probe):
    v, p = probe
    rng = random.Random(5)
    for _ in range(300):
        v.send_raw(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))))
    _still_alive(v, p)
