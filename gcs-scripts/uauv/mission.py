"""Missions for the vehicle with pymavlink: build items, read QGroundControl .plan files and simple
waypoint lists (negative altitude = depth below the water surface), upload, download, clear.

Everything here speaks the MAVLink mission protocol the way QGroundControl does:
MISSION_COUNT -> MISSION_REQUEST_INT (the vehicle pulls each item) -> MISSION_ITEM_INT -> MISSION_ACK
for upload; MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT/ITEM_INT -> MISSION_ACK for
download. Timeouts here are wall-clock protocol timeouts (how long to wait for the vehicle's
answer), not flight timeouts.
"""

from __future__ import annotations

import json
import math
import os
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, List, Optional, Sequence, Tuple

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink

EARTH_RADIUS_M = 6_378_137.0  # same flat-earth radius as the firmware's frames.rs

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
NAV_LAND = mavlink.MAV_CMD_NAV_LAND
NAV_RTL = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
NAV_DELAY = mavlink.MAV_CMD_NAV_DELAY
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
DO_JUMP = mavlink.MAV_CMD_DO_JUMP

FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL  # 0, altitude AMSL
FRAME_GLOBAL_RELATIVE_ALT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT  # 3
FRAME_GLOBAL_INT = mavlink.MAV_FRAME_GLOBAL_INT  # 5
FRAME_GLOBAL_RELATIVE_ALT_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT  # 6
FRAME_MISSION = mavlink.MAV_FRAME_MISSION  # 2, for items without a position

# Commands whose item carries no position (their x, y, z are parameters, not coordinates).
NON_POSITION_COMMANDS = {DO_CHANGE_SPEED, DO_JUMP, NAV_DELAY, NAV_RTL}


class MissionError(RuntimeError):
    """A mission could not be built, uploaded or downloaded; the message says why."""


@dataclass
class Item:
    """One MISSION_ITEM_INT. Global frames carry lat/lon in degrees here (1e7-scaled on the wire);
    z is the altitude in metres (negative = depth for the relative frames)."""

    command: int
    frame: int = FRAME_GLOBAL_RELATIVE_ALT_INT
    params: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, float("nan"))
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    z: float = 0.0
    autocontinue: int = 1
    mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION

    @property
    def has_position(self) -> bool:
        return self.command not in NON_POSITION_COMMANDS

    def encode(self, target_system: int, target_component: int, seq: int, current: int = 0):
        """The pymavlink MISSION_ITEM_INT message of this item at `seq`."""
        if self.frame in (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT,
                          FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                          mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT):
            x = int(round(self.lat_deg * 1e7))
            y = int(round(self.lon_deg * 1e7))
        else:
            # Local frames carry metres x 1e4 in MISSION_ITEM_INT; non-position items carry raw ints.
            x = int(round(self.lat_deg))
            y = int(round(self.lon_deg))
        p = [float(v) for v in self.params]
        return mavlink.MAVLink_mission_item_int_message(
            target_system, target_component, seq, self.frame, self.command, current,
            self.autocontinue, p[0], p[1], p[2], p[3], x, y, float(self.z), self.mission_type)

    @classmethod
    def decode(cls, msg) -> "Item":
        """An Item from a received MISSION_ITEM_INT."""
        global_frame = msg.frame in (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT,
                                     FRAME_GLOBAL_RELATIVE_ALT_INT,
                                     mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                                     mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
        scale = 1e-7 if global_frame else 1.0
        return cls(command=msg.command, frame=msg.frame,
                   params=(msg.param1, msg.param2, msg.param3, msg.param4),
                   lat_deg=msg.x * scale, lon_deg=msg.y * scale, z=msg.z,
                   autocontinue=msg.autocontinue,
                   mission_type=getattr(msg, "mission_type", 0))

    def same_as(self, other: "Item", pos_tol_deg: float = 2e-7, z_tol: float = 1e-3) -> bool:
        """Equal as far as the wire format can carry (NaN == NaN, lat/lon to 1e-7 deg)."""
        def feq(a, b, tol=1e-5):
            if math.isnan(a) and math.isnan(b):
                return True
            return abs(a - b) <= tol * max(1.0, abs(a))
        return (self.command == other.command and self.frame == other.frame
                and all(feq(a, b) for a, b in zip(self.params, other.params))
                and abs(self.lat_deg - other.lat_deg) <= pos_tol_deg
                and abs(self.lon_deg - other.lon_deg) <= pos_tol_deg
                and abs(self.z - other.z) <= z_tol
                and self.autocontinue == other.autocontinue)


# ---------------------------------------------------------------------------------------------
# Building missions
# ---------------------------------------------------------------------------------------------

def offset_to_latlon(home_lat_deg: float, home_lon_deg: float, north_m: float, east_m: float):
    """lat/lon of a point north_m/east_m from home (flat earth, as the firmware)."""
    lat = home_lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
    lon = home_lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))))
    return lat, lon


def latlon_to_offset(home_lat_deg: float, home_lon_deg: float, lat_deg: float, lon_deg: float):
    """(north_m, east_m) of a lat/lon relative to home."""
    north = math.radians(lat_deg - home_lat_deg) * EARTH_RADIUS_M
    east = math.radians(lon_deg - home_lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))
    return north, east


def waypoint(lat_deg: float, lon_deg: float, alt_m: float, hold_s: float = 0.0,
             accept_radius_m: float = 0.0, yaw_deg: float = float("nan")) -> Item:
    """NAV_WAYPOINT at a relative altitude (negative = depth)."""
    return Item(NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT,
                (hold_s, accept_radius_m, 0.0, yaw_deg), lat_deg, lon_deg, alt_m)


def takeoff(alt_m: float, lat_deg: float = 0.0, lon_deg: float = 0.0) -> Item:
    """NAV_TAKEOFF to a relative altitude; lat/lon 0 means "here" (as PX4 and QGC write it)."""
    return Item(NAV_TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT_INT, (0.0, 0.0, 0.0, float("nan")),
                lat_deg, lon_deg, alt_m)


def land(lat_deg: float = 0.0, lon_deg: float = 0.0) -> Item:
    """NAV_LAND (on the water surface); lat/lon 0 means "here"."""
    return Item(NAV_LAND, FRAME_GLOBAL_RELATIVE_ALT_INT, (0.0, 0.0, 0.0, float("nan")),
                lat_deg, lon_deg, 0.0)


def rtl() -> Item:
    return Item(NAV_RTL, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0))


def change_speed(speed_m_s: float) -> Item:
    return Item(DO_CHANGE_SPEED, FRAME_MISSION, (1.0, speed_m_s, -1.0, 0.0))


def loiter_time(lat_deg: float, lon_deg: float, alt_m: float, seconds: float) -> Item:
    return Item(NAV_LOITER_TIME, FRAME_GLOBAL_RELATIVE_ALT_INT, (seconds, 0.0, 0.0, float("nan")),
                lat_deg, lon_deg, alt_m)


def from_offsets(home: Tuple[float, float], points: Iterable[Sequence[float]],
                 accept_radius_m: float = 0.0) -> List[Item]:
    """NAV_WAYPOINTs from (north_m, east_m, alt_m[, hold_s]) offsets relative to home."""
    items = []
    for p in points:
        lat, lon = offset_to_latlon(home[0], home[1], p[0], p[1])
        hold = p[3] if len(p) > 3 else 0.0
        items.append(waypoint(lat, lon, p[2], hold, accept_radius_m))
    return items


def read_waypoint_list(path, home: Optional[Tuple[float, float]] = None) -> List[Item]:
    """A simple waypoint list: one waypoint per line, `north_m, east_m, alt_m[, hold_s]` relative to
    home (needs `home`), or `lat_deg, lon_deg, alt_m[, hold_s]` after a `latlon` line. Commas or
    spaces; `#` starts a comment; negative altitude is depth below the surface. A line `land` or
    `rtl` adds that item."""
    items: List[Item] = []
    latlon = False
    for lineno, raw in enumerate(Path(path).read_text().splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        word = line.lower()
        if word == "latlon":
            latlon = True
            continue
        if word == "offsets":
            latlon = False
            continue
        if word == "land":
            items.append(land())
            continue
        if word == "rtl":
            items.append(rtl())
            continue
        try:
            nums = [float(v) for v in line.replace(",", " ").split()]
        except ValueError:
            raise MissionError("%s:%d: expected numbers, got %r" % (path, lineno, raw)) from None
        if len(nums) not in (3, 4):
            raise MissionError("%s:%d: expected 3 or 4 numbers (x, y, alt[, hold]), got %d"
                               % (path, lineno, len(nums)))
        if latlon:
            items.append(waypoint(nums[0], nums[1], nums[2], nums[3] if len(nums) > 3 else 0.0))
        else:
            if home is None:
                raise MissionError("%s: offsets need the home position" % path)
            items.extend(from_offsets(home, [nums]))
    if not items:
        raise MissionError("%s: no waypoints" % path)
    return items


def _nan(v) -> float:
    return float("nan") if v is None else float(v)


def read_plan(path) -> List[Item]:
    """Mission items of a QGroundControl .plan file (JSON, "fileType": "Plan"), as QGroundControl
    uploads them: SimpleItems in order, DO_JUMP targets converted from doJumpId to sequence
    numbers, null parameters as NaN. ComplexItems (surveys, corridor scans) are refused: QGC
    expands them itself and this reader does not. Anything else wrong with the file (not JSON,
    the wrong shape, a value no MISSION_ITEM_INT can carry) raises MissionError naming it."""
    try:
        return _read_plan(path)
    except MissionError:
        raise
    except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as e:
        # Found by fuzzing (tests/test_plan_fuzz.py): e.g. "mission": null, a string for
        # "params", a NaN DO_JUMP target, bytes that are not UTF-8.
        raise MissionError("%s: not a valid plan: %s: %s" % (path, type(e).__name__, e)) from None


def _whole(v, what: str) -> int:
    """A JSON integer (not a bool, not a fraction)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or v != int(v):
        raise ValueError("%s must be an integer, not %r" % (what, v))
    return int(v)


_wire_check = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)


def _read_plan(path) -> List[Item]:
    doc = json.loads(Path(path).read_text())
    if doc.get("fileType") != "Plan":
        raise MissionError("%s: not a QGroundControl plan (fileType %r)" % (path, doc.get("fileType")))
    raw_items = doc.get("mission", {}).get("items", [])
    items: List[Item] = []
    jump_ids = {}
    for i, it in enumerate(raw_items):
        kind = it.get("type")
        if kind != "SimpleItem":
            raise MissionError("%s: item %d is a %s; only SimpleItem is supported (save the plan "
                               "after QGC has converted complex items)" % (path, i, kind))
        p = list(it.get("params", [])) + [None] * 7
        cmd = _whole(it["command"], "command")
        frame = _whole(it.get("frame", FRAME_GLOBAL_RELATIVE_ALT), "frame")
        # QGC stores frame 3/0 in plans; upload uses the _INT twin with the same meaning.
        frame = {FRAME_GLOBAL_RELATIVE_ALT: FRAME_GLOBAL_RELATIVE_ALT_INT,
                 FRAME_GLOBAL: FRAME_GLOBAL_INT}.get(frame, frame)
        if "doJumpId" in it:
            jump_ids[_whole(it["doJumpId"], "doJumpId")] = len(items)
        items.append(Item(cmd, frame, (_nan(p[0]), _nan(p[1]), _nan(p[2]), _nan(p[3])),
                          _nan(p[4]) if p[4] is not None else 0.0,
                          _nan(p[5]) if p[5] is not None else 0.0,
                          _nan(p[6]) if p[6] is not None else 0.0,
                          autocontinue=1 if it.get("autoContinue", True) else 0))
    for item in items:
        if item.command == DO_JUMP:
            target = int(item.params[0])
            if target not in jump_ids:
                raise MissionError("%s: DO_JUMP to unknown doJumpId %d" % (path, target))
            item.params = (float(jump_ids[target]),) + tuple(item.params[1:])
    for seq, item in enumerate(items):
        try:
            item.encode(0, 0, seq).pack(_wire_check)
        except (struct.error, OverflowError, ValueError) as e:
            raise MissionError("%s: item %d (command %d) does not fit a MISSION_ITEM_INT: %s"
                               % (path, seq, item.command, e)) from None
    if not items:
        raise MissionError("%s: the plan has no mission items" % path)
    return items


def plan_home(path) -> Optional[Tuple[float, float, float]]:
    """plannedHomePosition (lat, lon, alt AMSL) of a .plan file, if present."""
    doc = json.loads(Path(path).read_text())
    home = doc.get("mission", {}).get("plannedHomePosition")
    return tuple(home) if home else None


def min_altitude(items: Iterable[Item]) -> float:
    """Lowest relative altitude among position items (negative = deepest depth)."""
    zs = [it.z for it in items if it.has_position and it.frame in
          (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT)]
    return min(zs) if zs else 0.0


# ---------------------------------------------------------------------------------------------
# The protocol
# ---------------------------------------------------------------------------------------------

def _recv(conn, types, timeout_s: float, condition: Optional[Callable] = None):
    """Next message of `types` from the vehicle (its system id) within `timeout_s` wall seconds."""
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        m = conn.recv_match(type=types, blocking=True, timeout=min(left, 0.2))
        if m is None:
            continue
        if m.get_srcSystem() != conn.target_system:
            continue
        if condition is not None and not condition(m):
            continue
        return m


def drain(conn) -> None:
    """Read everything already waiting (the message hooks still see it), so an older answer
    meant for another client is not taken for the answer to our next request."""
    while conn.recv_msg() is not None:
        pass


def ack_name(result: int) -> str:
    """Name of a MAV_MISSION_RESULT."""
    e = mavlink.enums["MAV_MISSION_RESULT"].get(result)
    return e.name if e is not None else "MAV_MISSION_RESULT(%d)" % result


def upload(conn, items: Sequence[Item], mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION,
           timeout_s: float = 5.0, retries: int = 3) -> int:
    """Upload `items`; returns the MISSION_ACK type (MAV_MISSION_ACCEPTED = 0 on success). A
    refusal is returned, not raised, so callers can check which error came back. Raises
    MissionError when the vehicle stops answering."""
    ts, tc = conn.target_system, conn.target_component
    drain(conn)
    for attempt in range(retries):
        conn.mav.mission_count_send(ts, tc, len(items), mission_type)
        first = _recv(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout_s,
                      lambda m: getattr(m, "mission_type", 0) == mission_type)
        if first is not None:
            break
    else:
        raise MissionError("no answer to MISSION_COUNT(%d) after %d tries" % (len(items), retries))
    msg = first
    while True:
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        seq = msg.seq
        if not 0 <= seq < len(items):
            raise MissionError("vehicle requested item %d of a %d-item mission" % (seq, len(items)))
        conn.mav.send(items[seq].encode(ts, tc, seq))
        for _ in range(retries):
            msg = _recv(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout_s,
                        lambda m: getattr(m, "mission_type", 0) == mission_type)
            if msg is not None:
                break
            conn.mav.send(items[seq].encode(ts, tc, seq))  # the vehicle may have missed it
        else:
            raise MissionError("vehicle went silent after item %d" % seq)


def download(conn, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION,
             timeout_s: float = 5.0, retries: int = 3) -> List[Item]:
    """Download the vehicle's mission."""
    ts, tc = conn.target_system, conn.target_component
    drain(conn)
    for _ in range(retries):
        conn.mav.mission_request_list_send(ts, tc, mission_type)
        count = _recv(conn, ["MISSION_COUNT"], timeout_s,
                      lambda m: getattr(m, "mission_type", 0) == mission_type)
        if count is not None:
            break
    else:
        raise MissionError("no MISSION_COUNT in answer to MISSION_REQUEST_LIST")
    items: List[Item] = []
    for seq in range(count.count):
        for _ in range(retries):
            conn.mav.mission_request_int_send(ts, tc, seq, mission_type)
            m = _recv(conn, ["MISSION_ITEM_INT"], timeout_s, lambda m, s=seq: m.seq == s)
            if m is not None:
                break
        else:
            raise MissionError("no MISSION_ITEM_INT %d of %d" % (seq, count.count))
        items.append(Item.decode(m))
    conn.mav.mission_ack_send(ts, tc, mavlink.MAV_MISSION_ACCEPTED, mission_type)
    return items


def clear(conn, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION, timeout_s: float = 5.0) -> int:
    """MISSION_CLEAR_ALL; returns the MISSION_ACK type."""
    drain(conn)
    conn.mav.mission_clear_all_send(conn.target_system, conn.target_component, mission_type)
    ack = _recv(conn, ["MISSION_ACK"], timeout_s)
    if ack is None:
        raise MissionError("no MISSION_ACK to MISSION_CLEAR_ALL")
    return ack.type


def describe(items: Sequence[Item], home: Optional[Tuple[float, float]] = None) -> str:
    """Human-readable listing of a mission."""
    lines = []
    for i, it in enumerate(items):
        name = mavlink.enums["MAV_CMD"][it.command].name if it.command in mavlink.enums["MAV_CMD"] \
            else str(it.command)
        name = name.replace("MAV_CMD_", "")
        if it.has_position and home is not None and (it.lat_deg or it.lon_deg):
            n, e = latlon_to_offset(home[0], home[1], it.lat_deg, it.lon_deg)
            where = "N %+7.1f m E %+7.1f m" % (n, e)
        elif it.has_position:
            where = "%.7f %.7f" % (it.lat_deg, it.lon_deg)
        else:
            where = "p1 %g p2 %g" % (it.params[0], it.params[1])
        alt = ("depth %.1f m" % -it.z if it.z < 0 else "alt %.1f m" % it.z) if it.has_position else ""
        lines.append("%3d %-16s %s %s" % (i, name, where, alt))
    return "\n".join(lines)

