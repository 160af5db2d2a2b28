"""The MAVLink parameter protocol with pymavlink: list, get, set.

The vehicle encodes parameters byte-wise (AUTOPILOT_VERSION advertises
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE): an INT32 parameter's four bytes travel in the
float field unchanged, so they are reinterpreted here, never converted. Timeouts are wall-clock
protocol timeouts.
"""

from __future__ import annotations

import math
import os
import struct
import time
from dataclasses import dataclass
from typing import Dict, Optional

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
INT32 = mavlink.MAV_PARAM_TYPE_INT32
_INT_TYPES = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B", mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H", mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i",
}


class ParamError(RuntimeError):
    """A parameter could not be read or set; the message says why."""


class UnknownParam(ParamError):
    """The vehicle answered PARAM_ERROR DOES_NOT_EXIST: it has no parameter of that name."""

    def __init__(self, name: str):
        super().__init__("the vehicle has no parameter %r (PARAM_ERROR DOES_NOT_EXIST)" % name)
        self.name = name


@dataclass
class Param:
    """One PARAM_VALUE, decoded."""

    name: str
    value: float
    type: int
    index: int
    count: int

    @property
    def is_int(self) -> bool:
        return self.type in _INT_TYPES


def _name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")


def decode_value(wire_value: float, param_type: int) -> float:
    """The parameter's value from PARAM_VALUE.param_value (byte-wise encoding)."""
    fmt = _INT_TYPES.get(param_type)
    if fmt is None:
        return wire_value
    raw = struct.pack("<f", wire_value)
    size = struct.calcsize(fmt)
    return float(struct.unpack(fmt, raw[:size])[0])


def encode_value(value: float, param_type: int) -> float:
    """PARAM_SET.param_value carrying `value` of `param_type` byte-wise."""
    fmt = _INT_TYPES.get(param_type)
    if fmt is None:
        return float(value)
    if value != int(value):
        raise ParamError("value %r is not a whole number for an integer parameter" % value)
    raw = struct.pack(fmt, int(value)).ljust(4, b"\x00")
    return struct.unpack("<f", raw)[0]


def from_msg(m) -> Param:
    return Param(_name(m.param_id), decode_value(m.param_value, m.param_type), m.param_type,
                 m.param_index, m.param_count)


def drain(conn) -> None:
    """Read (and so hand to the message hooks) everything already waiting, so the answer to the
    next request is not confused with an older PARAM_VALUE (the vehicle sends every frame to every
    peer, including answers to other clients)."""
    while conn.recv_msg() is not None:
        pass


def _recv_param(conn, timeout_s: float, name: Optional[str] = None, index: Optional[int] = None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["PARAM_VALUE", "PARAM_ERROR"], blocking=True,
                            timeout=min(0.2, max(0.0, deadline - time.monotonic())))
        if m is None or m.get_srcSystem() != conn.target_system:
            continue
        if m.get_type() == "PARAM_ERROR":
            # The vehicle answers an unknown name at once: no need to wait for the timeout.
            if (name is not None and _name(m.param_id) == name
                    and m.error == mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST
                    and m.target_system in (0, conn.mav.srcSystem)):
                raise UnknownParam(name)
            continue
        p = from_msg(m)
        if name is not None and p.name != name:
            continue
        if index is not None and p.index != index:
            continue
        return p
    return None


def fetch_all(conn, timeout_s: float = 10.0, retries: int = 3) -> Dict[str, Param]:
    """Every parameter: PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any missed."""
    ts, tc = conn.target_system, conn.target_component
    drain(conn)
    conn.mav.param_request_list_send(ts, tc)
    got: Dict[int, Param] = {}
    count = None
    quiet_deadline = time.monotonic() + timeout_s
    while time.monotonic() < quiet_deadline:
        p = _recv_param(conn, 0.5)
        if p is None:
            if count is not None and len(got) >= count:
                break
            continue
        count = p.count
        got[p.index] = p
        quiet_deadline = time.monotonic() + 2.0  # stream still going: extend
        if len(got) >= count:
            break
    if count is None:
        raise ParamError("no PARAM_VALUE in answer to PARAM_REQUEST_LIST")
    for idx in range(count):
        for _ in range(retries):
            if idx in got:
                break
            conn.mav.param_request_read_send(ts, tc, b"", idx)
            p = _recv_param(conn, 1.0, index=idx)
            if p is not None:
                got[idx] = p
    missing = [i for i in range(count) if i not in got]
    if missing:
        raise ParamError("parameters %s of %d never arrived" % (missing[:10], count))
    return {p.name: p for p in sorted(got.values(), key=lambda p: p.index)}


def get(conn, name: str, timeout_s: float = 3.0, retries: int = 3) -> Param:
    """One parameter by name (PARAM_REQUEST_READ with index -1)."""
    drain(conn)
    for _ in range(retries):
        conn.mav.param_request_read_send(conn.target_system, conn.target_component,
                                         name.encode("ascii"), -1)
        p = _recv_param(conn, timeout_s, name=name)
        if p is not None:
            return p
    raise ParamError("no PARAM_VALUE for %r (unknown name?)" % name)


def set(conn, name: str, value: float, param_type: Optional[int] = None,
        timeout_s: float = 3.0, retries: int = 3) -> Param:
    """PARAM_SET and return the vehicle's PARAM_VALUE echo. The echo carries the value the vehicle
    holds afterwards: the new one if accepted, the old one if refused. Compare to tell."""
    if param_type is None:
        param_type = get(conn, name, timeout_s).type
    wire = encode_value(value, param_type)
    drain(conn)
    for _ in range(retries):
        conn.mav.param_set_send(conn.target_system, conn.target_component, name.encode("ascii"),
                                wire, param_type)
        p = _recv_param(conn, timeout_s, name=name)
        if p is not None:
            return p
    raise ParamError("no PARAM_VALUE echo for PARAM_SET %s" % name)


def set_checked(conn, name: str, value: float, **kw) -> Param:
    """PARAM_SET that raises ParamError if the vehicle kept a different value."""
    p = set(conn, name, value, **kw)
    if not (p.value == value or (math.isfinite(value) and abs(p.value - value) <= 1e-6 * max(1, abs(value)))):
        raise ParamError("vehicle refused %s = %r, kept %r" % (name, value, p.value))
    return p
