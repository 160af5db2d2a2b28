"""Missions for the vehicle with pymavlink: build items, read QGroundControl .plan files (mission,
geofence and rally points) and simple waypoint lists (negative altitude = depth below the water
surface), upload, download, clear.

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
from dataclasses import dataclass, field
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
        return self.frame != FRAME_MISSION and self.command not in NON_POSITION_COMMANDS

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
                and (abs(self.z - other.z) <= z_tol or (math.isnan(self.z) and math.isnan(other.z)))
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


# ---------------------------------------------------------------------------------------------
# QGroundControl .plan files (the reference reader: gcs-scripts/README.md, "QGroundControl plans")
# ---------------------------------------------------------------------------------------------

FENCE_POLYGON_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
FENCE_POLYGON_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
FENCE_CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
FENCE_CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
RALLY_POINT = mavlink.MAV_CMD_NAV_RALLY_POINT

# Frames whose x, y are latitude/longitude (z an altitude) and local frames (metres).
_GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}
_LOCAL_FRAMES = {1, 4}
# QGC stores frame 3 / 0 in plans; the upload uses the _INT twin with the same meaning.
_INT_TWIN = {FRAME_GLOBAL_RELATIVE_ALT: FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_GLOBAL: FRAME_GLOBAL_INT,
             mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}


@dataclass
class Plan:
    """What a .plan file holds, as the vehicle is to be given it: the mission items (complex
    items expanded), the geofence and rally items (None when the file has no such section, so
    the vehicle's are left alone), plannedHomePosition (lat, lon, alt AMSL) and notes about
    what was read but has no equivalent on this vehicle."""

    path: str
    mission: List[Item]
    fence: Optional[List[Item]] = None
    rally: Optional[List[Item]] = None
    home: Optional[Tuple[float, float, float]] = None
    notes: List[str] = field(default_factory=list)


def _cmd_name(cmd: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(cmd)
    return e.name.replace("MAV_CMD_", "") if e is not None else "command %d" % cmd


def _num(v, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise MissionError("%s: expected a number, got %r" % (what, v))
    return float(v)


def _opt(v, what: str) -> float:
    """A parameter that may be null (NaN: not set, as QGroundControl uploads it)."""
    return float("nan") if v is None else _num(v, what)


def _simple_item(path, where: str, it: dict) -> Tuple[Item, Optional[int]]:
    """One SimpleItem (current `params` of 7, or the older `coordinate` + 4 params) and its
    doJumpId."""
    for key in ("command", "frame"):
        if key not in it:
            raise MissionError("%s: %s has no %r" % (path, where, key))
    cmd = int(_num(it["command"], "%s: %s command" % (path, where)))
    frame = int(_num(it["frame"], "%s: %s frame" % (path, where)))
    what = "%s: %s (%s, frame %d)" % (path, where, _cmd_name(cmd), frame)
    params = it.get("params")
    if not isinstance(params, list):
        raise MissionError("%s has no params list" % what)
    if "coordinate" in it:
        # The older format: params 1-4, the position in "coordinate" [lat, lon, alt].
        coord = it["coordinate"]
        if not isinstance(coord, list) or len(coord) != 3:
            raise MissionError("%s: coordinate must be [lat, lon, alt], got %r" % (what, coord))
        p = (list(params) + [None] * 4)[:4] + list(coord)
    else:
        if len(params) != 7:
            raise MissionError("%s: params must have 7 entries, got %d" % (what, len(params)))
        p = list(params)
    p1_4 = tuple(_opt(v, "%s param%d" % (what, i + 1)) for i, v in enumerate(p[:4]))
    x, y, z = p[4], p[5], p[6]
    if frame in _GLOBAL_FRAMES or frame in _LOCAL_FRAMES:
        if x is None or y is None:
            raise MissionError("%s: latitude/longitude (x, y) is null" % what)
        if z is None:
            raise MissionError(
                "%s: altitude is null. QGroundControl writes null when the altitude was to come "
                "from terrain data it did not have (AltitudeMode %s); set the altitude in "
                "QGroundControl and save the plan again" % (what, it.get("AltitudeMode", "?")))
        x, y, z = _num(x, what + " x"), _num(y, what + " y"), _num(z, what + " z")
    else:
        # No position (the MISSION frame): x, y are whole parameters, z a float one.
        x = 0.0 if x is None else _num(x, what + " param5")
        y = 0.0 if y is None else _num(y, what + " param6")
        z = _opt(z, what + " param7")
    jump_id = it.get("doJumpId")
    item = Item(cmd, _INT_TWIN.get(frame, frame), p1_4, x, y, z,
                autocontinue=1 if it.get("autoContinue", True) else 0)
    return item, (int(jump_id) if isinstance(jump_id, (int, float)) else None)


def _transect_items(path, where: str, it: dict) -> List[Item]:
    """A survey or corridor scan: the items QGroundControl expanded and stored with it."""
    kind = it.get("complexItemType")
    raw = (it.get("TransectStyleComplexItem") or {}).get("Items")
    if not raw:
        raise MissionError(
            "%s: %s (%s) has no expanded items (TransectStyleComplexItem.Items is missing or empty); "
            "open the plan in QGroundControl and save it again" % (path, where, kind))
    out = []
    for j, sub in enumerate(raw):
        if sub.get("type") != "SimpleItem":
            raise MissionError("%s: %s (%s) item %d is a %s, not a SimpleItem"
                               % (path, where, kind, j, sub.get("type")))
        out.append(_simple_item(path, "%s (%s) item %d" % (where, kind, j), sub)[0])
    return out


def _offset_polygon(poly: Sequence[Sequence[float]], distance_m: float) -> List[Tuple[float, float]]:
    """QGroundControl's QGCMapPolygon::offset: each edge moved `distance_m` to its left (outward
    for the clockwise polygons QGC draws), new vertices where neighbouring offset edges meet,
    on the tangent plane at the first vertex."""
    lat0, lon0 = poly[0][0], poly[0][1]
    pts = []
    for v in poly:
        n, e = latlon_to_offset(lat0, lon0, v[0], v[1])
        pts.append((e, n))
    edges = []
    for i, a in enumerate(pts):
        b = pts[(i + 1) % len(pts)]
        dx, dy = b[0] - a[0], b[1] - a[1]
        length = math.hypot(dx, dy)
        if length == 0.0:
            raise MissionError("structure scan polygon has two equal vertices (%d)" % i)
        ox, oy = -dy / length * distance_m, dx / length * distance_m
        edges.append(((a[0] + ox, a[1] + oy), (b[0] + ox, b[1] + oy)))
    out = []
    for i, cur in enumerate(edges):
        prev = edges[i - 1]
        (x1, y1), (x2, y2) = prev
        (x3, y3), (x4, y4) = cur
        den = (x1 - x2) * (y3 - y4) - (y1 - y2) * (x3 - x4)
        if abs(den) < 1e-12:
            raise MissionError("structure scan polygon edges %d and %d are parallel" % (i - 1, i))
        t = ((x1 - x3) * (y3 - y4) - (y1 - y3) * (x3 - x4)) / den
        e, n = x1 + t * (x2 - x1), y1 + t * (y2 - y1)
        out.append(offset_to_latlon(lat0, lon0, n, e))
    return out


def _structure_scan_items(path, where: str, it: dict) -> List[Item]:
    """A structure scan (version 3): QGroundControl stores no items for it and generates them at
    upload (StructureScanComplexItem::appendMissionItems); so does this reader, the same way."""
    what = "%s: %s (StructureScan)" % (path, where)
    if it.get("version") != 3:
        raise MissionError("%s: version %r; only version 3 is read" % (what, it.get("version")))
    cam = it.get("CameraCalc") or {}
    try:
        poly = [(float(v[0]), float(v[1])) for v in it["polygon"]]
        dist = _num(cam["DistanceToSurface"], what + " DistanceToSurface")
        frontal = _num(cam["AdjustedFootprintFrontal"], what + " AdjustedFootprintFrontal")
        side = _num(cam["AdjustedFootprintSide"], what + " AdjustedFootprintSide")
        layers = int(_num(it["Layers"], what + " Layers"))
        entrance = _num(it["EntranceAltitude"], what + " EntranceAltitude")
        bottom = _num(it["ScanBottomAlt"], what + " ScanBottomAlt")
        height = _num(it["StructureHeight"], what + " StructureHeight")
        pitch = _num(it["GimbalPitch"], what + " GimbalPitch")
        from_top = bool(it["StartFromTop"])
    except (KeyError, TypeError, IndexError, ValueError) as e:
        raise MissionError("%s: missing or bad field (%s)" % (what, e)) from None
    if len(poly) < 3 or layers < 1:
        raise MissionError("%s: needs a polygon of 3+ vertices and 1+ layers" % what)
    if layers * (len(poly) + 3) + 4 > _MAX_ITEMS:
        # Found by fuzzing: Layers 1e9 would generate items for ever; no upload could carry them.
        raise MissionError("%s: %d layers of %d vertices are more than the %d items a mission "
                           "can have" % (what, layers, len(poly), _MAX_ITEMS))
    try:
        flight = _offset_polygon(poly, dist)
    except MissionError as e:
        raise MissionError("%s: %s" % (what, e)) from None  # found by fuzzing: named no file
    rel = FRAME_GLOBAL_RELATIVE_ALT_INT
    nan = float("nan")

    def wp(v, alt):
        return Item(NAV_WAYPOINT, rel, (0.0, 0.0, 0.0, nan), v[0], v[1], alt)

    def cam_trigger(distance, start):
        return Item(mavlink.MAV_CMD_DO_SET_CAM_TRIGG_DIST, FRAME_MISSION, (distance, 0.0, start, 0.0),
                    0.0, 0.0, 0.0)

    items = [wp(flight[0], entrance),
             # Point the camera at the structure: pitch, roll 0, yaw offset 90 deg.
             Item(mavlink.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0),
                  pitch, 0.0, 90.0)]
    half = frontal / 2.0
    alt = (height - half) if from_top else (bottom + half)
    for _ in range(layers):
        for k in range(len(flight) + 1):
            items.append(wp(flight[k % len(flight)], alt))
            if k == 0:
                items.append(cam_trigger(side, 1.0))
        items.append(cam_trigger(0.0, 0.0))
        alt += -2.0 * half if from_top else 2.0 * half
    items.append(Item(mavlink.MAV_CMD_DO_SET_ROI_NONE, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0))
    items.append(wp(flight[0], entrance))
    return items


def _fence_items(path, geo: dict, notes: List[str]) -> List[Item]:
    """geoFence: version 2 polygons (vertices consecutive, param1 = count) and circles (param1 =
    radius), as QGroundControl uploads them; version 1's single polygon is an inclusion one."""
    def vertex(cmd, n, v, what):
        if not isinstance(v, list) or len(v) < 2 or v[0] is None or v[1] is None:
            raise MissionError("%s: %s: vertex %r is not [lat, lon]" % (path, what, v))
        where = "%s: %s" % (path, what)  # found by fuzzing: the error named no file
        return Item(cmd, FRAME_GLOBAL, (float(n), 0.0, 0.0, 0.0), _num(v[0], where), _num(v[1], where),
                    0.0, autocontinue=0, mission_type=mavlink.MAV_MISSION_TYPE_FENCE)

    version = geo.get("version")
    out: List[Item] = []
    if version == 1:
        poly = geo.get("polygon") or []
        if poly:
            if len(poly) < 3:
                raise MissionError("%s: geoFence polygon has %d vertices (3 or more)" % (path, len(poly)))
            out = [vertex(FENCE_POLYGON_INCLUSION, len(poly), v, "geoFence polygon") for v in poly]
        return out
    if version != 2:
        raise MissionError("%s: geoFence version %r (1 or 2 are read)" % (path, version))
    for i, pg in enumerate(geo.get("polygons") or []):
        what = "geoFence polygon %d" % i
        poly = pg.get("polygon") or []
        if len(poly) < 3:
            raise MissionError("%s: %s has %d vertices (3 or more)" % (path, what, len(poly)))
        cmd = FENCE_POLYGON_INCLUSION if pg.get("inclusion", True) else FENCE_POLYGON_EXCLUSION
        out += [vertex(cmd, len(poly), v, what) for v in poly]
    for i, c in enumerate(geo.get("circles") or []):
        what = "geoFence circle %d" % i
        circle = c.get("circle") or {}
        radius = circle.get("radius")
        if radius is None or _num(radius, "%s: %s" % (path, what)) <= 0:
            raise MissionError("%s: %s radius %r" % (path, what, radius))
        cmd = FENCE_CIRCLE_INCLUSION if c.get("inclusion", True) else FENCE_CIRCLE_EXCLUSION
        item = vertex(cmd, 0, circle.get("center"), what)
        item.params = (float(radius), 0.0, 0.0, 0.0)
        out.append(item)
    if geo.get("breachReturn"):
        notes.append("geoFence breachReturn %r not uploaded: this vehicle returns to the nearest "
                     "rally point or home" % (geo["breachReturn"],))
    return out


def _rally_items(path, rally: dict) -> List[Item]:
    out = []
    for i, pt in enumerate(rally.get("points") or []):
        what = "%s: rally point %d" % (path, i)
        if not isinstance(pt, list) or len(pt) != 3:
            raise MissionError("%s: expected [lat, lon, alt], got %r" % (what, pt))
        if pt[2] is None:
            raise MissionError("%s: altitude is null" % what)
        out.append(Item(RALLY_POINT, FRAME_GLOBAL_RELATIVE_ALT_INT, (0.0, 0.0, 0.0, 0.0),
                        _num(pt[0], what), _num(pt[1], what), _num(pt[2], what), autocontinue=0,
                        mission_type=mavlink.MAV_MISSION_TYPE_RALLY))
    return out


def load_plan(path) -> Plan:
    """A QGroundControl .plan file read as QGroundControl uploads it (see gcs-scripts/README.md,
    "QGroundControl plans", for the rules); MissionError says what is wrong, naming the item.
    Every item returned encodes to a MISSION_ITEM_INT; a malformed file of any shape raises
    MissionError, never another exception."""
    try:
        plan = _load_plan(path)
    except MissionError as e:
        if str(path) in str(e):
            raise
        raise MissionError("%s: %s" % (path, e)) from None
    except (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError,
            RecursionError) as e:
        # Found by fuzzing (tests/test_plan_fuzz.py, fuzz/plan_reader.py): e.g. an item that is
        # not an object, a string for "items", a NaN doJumpId, JSON nested past the parser's depth.
        raise MissionError("%s: not a valid plan: %s: %s" % (path, type(e).__name__, e)) from None
    for kind, items in (("mission", plan.mission), ("geoFence", plan.fence), ("rally", plan.rally)):
        if items is not None and len(items) > _MAX_ITEMS:
            raise MissionError("%s: %d %s items; MISSION_COUNT carries at most %d"
                               % (path, len(items), kind, _MAX_ITEMS))
        for seq, item in enumerate(items or []):
            try:
                item.encode(0, 0, seq).pack(_wire_check)
            except (struct.error, OverflowError, ValueError) as e:
                raise MissionError("%s: %s item %d (%s) does not fit a MISSION_ITEM_INT: %s"
                                   % (path, kind, seq, _cmd_name(item.command), e)) from None
    return plan


# What a MISSION_COUNT can announce (uint16), and a link to pack test frames with.
_MAX_ITEMS = 65535
_wire_check = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)


def _load_plan(path) -> Plan:
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise MissionError("%s: cannot read the plan: %s" % (path, e)) from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionError("%s: not a QGroundControl plan (fileType %r)"
                           % (path, doc.get("fileType") if isinstance(doc, dict) else None))
    if doc.get("version") != 1:
        raise MissionError("%s: plan version %r (1 is read)" % (path, doc.get("version")))
    mission = doc.get("mission")
    if not isinstance(mission, dict) or mission.get("version") != 2:
        raise MissionError("%s: mission version %r (2 is read)"
                           % (path, mission.get("version") if isinstance(mission, dict) else None))
    items: List[Item] = []
    jump_ids = {}
    for i, it in enumerate(mission.get("items") or []):
        where = "item %d" % i
        kind = it.get("type")
        if kind == "SimpleItem":
            item, jump_id = _simple_item(path, where, it)
            if jump_id is not None:
                # DO_JUMP targets are top-level simple items (as QGroundControl resolves them).
                jump_ids[jump_id] = len(items)
            items.append(item)
        elif kind == "ComplexItem":
            ctype = it.get("complexItemType")
            if ctype in ("survey", "CorridorScan"):
                items.extend(_transect_items(path, where, it))
            elif ctype == "StructureScan":
                items.extend(_structure_scan_items(path, where, it))
            else:
                raise MissionError("%s: %s is a %r complex item; read are survey, CorridorScan, "
                                   "StructureScan" % (path, where, ctype))
        else:
            raise MissionError("%s: %s has type %r (SimpleItem or ComplexItem)" % (path, where, kind))
    for item in items:
        if item.command == DO_JUMP:
            target = int(item.params[0])
            if target not in jump_ids:
                raise MissionError("%s: DO_JUMP to unknown doJumpId %d" % (path, target))
            item.params = (float(jump_ids[target]),) + tuple(item.params[1:])
    if not items:
        raise MissionError("%s: the plan has no mission items" % path)
    notes: List[str] = []
    geo = doc.get("geoFence")
    fence = _fence_items(path, geo, notes) if isinstance(geo, dict) else None
    rally_doc = doc.get("rallyPoints")
    rally = _rally_items(path, rally_doc) if isinstance(rally_doc, dict) else None
    home = mission.get("plannedHomePosition")
    home_t = None
    if isinstance(home, list) and len(home) == 3 and all(isinstance(v, (int, float)) for v in home):
        home_t = (float(home[0]), float(home[1]), float(home[2]))
    return Plan(str(path), items, fence, rally, home_t, notes)


def read_plan(path) -> List[Item]:
    """The mission items of a QGroundControl .plan file (see [`load_plan`])."""
    return load_plan(path).mission


def plan_home(path) -> Optional[Tuple[float, float, float]]:
    """plannedHomePosition (lat, lon, alt AMSL) of a .plan file, if present."""
    return load_plan(path).home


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

