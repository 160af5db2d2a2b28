"""Shared missions and checks of the flight suite (tests/test_suite_*.py).

Missions are given as (north_m, east_m, alt_m) offsets from home; negative altitude is depth.
They are short on purpose: the vehicle flies ~1 m/s in air and ~0.5 m/s underwater, and every
second of simulated flight costs CI time.
"""

from __future__ import annotations

import math
import os
import re
from typing import List, Optional, Sequence, Tuple

from uauv import mission as ml
from uauv.harness import Sample, Vehicle, distance_to_path, interpolate

# Speedup of the suite's SITLs (simulated seconds per wall second).
SUITE_SPEEDUP = float(os.environ.get("UAUV_SUITE_SPEEDUP", "20"))

TAKEOFF_ALT_M = 2.5

# Legs the suite flies.
AIR_SQUARE = [(5.0, 0.0, 3.0), (5.0, 5.0, 3.0), (0.0, 5.0, 3.0), (0.0, 0.0, 3.0)]
DIVE_ONLY = [(0.0, 0.0, -1.0), (3.0, 0.0, -3.0), (6.0, 0.0, -5.0), (6.0, 3.0, -2.0)]
CROSS_MEDIUM = [(4.0, 0.0, 2.5), (8.0, 0.0, -2.0), (12.0, 0.0, -2.0), (16.0, 0.0, 2.5)]


def items_from(v: Vehicle, legs: Sequence[Tuple[float, float, float]], takeoff: bool, land: bool,
               hold_s: float = 0.0) -> List[ml.Item]:
    """Mission items: [NAV_TAKEOFF] + one NAV_WAYPOINT per leg + [NAV_LAND]."""
    home = v.home()
    items: List[ml.Item] = []
    if takeoff:
        items.append(ml.takeoff(TAKEOFF_ALT_M, home[0], home[1]))
    for (n, e, alt) in legs:
        lat, lon = ml.offset_to_latlon(home[0], home[1], n, e)
        items.append(ml.waypoint(lat, lon, alt, hold_s))
    if land:
        items.append(ml.land())
    return items


def ned_of(leg: Tuple[float, float, float]) -> Tuple[float, float, float]:
    """(north, east, down) of a leg given as (north, east, alt)."""
    return (leg[0], leg[1], -leg[2])


def start_mission(v: Vehicle, items: Sequence[ml.Item]) -> float:
    """Upload, wait for pre-arm, arm, MISSION_START; returns the simulated start time."""
    v.upload_mission_ok(items)
    v.wait_armable(30.0)
    v.arm()
    v.mission_start()
    v.wait_mode("MISSION", 5.0)
    return v.sim_time_s


_MEDIUM_RX = re.compile(r"Mode\s+([A-Z_]+)\s*->\s*([A-Z_]+)")


def media_sequence_of(txt: str) -> List[str]:
    """The Figure 5 mode a STATUSTEXT announces ("Mode AIR -> ENTRY_DECEL: ..."), if any."""
    m = _MEDIUM_RX.search(txt)
    return [m.group(2)] if m else []


def media_sequence(v: Vehicle, since_s: float = 0.0) -> List[str]:
    """The firmware's announced Figure 5 modes since since_s, in order (from STATUSTEXT)."""
    return [m for (ts, _sev, txt) in v.state.statustexts if ts >= since_s for m in media_sequence_of(txt)]


def reached_positions(v: Vehicle, seqs: Sequence[int]) -> List[Optional[Tuple[float, float, float]]]:
    """NED position at the simulated time each item's MISSION_ITEM_REACHED arrived."""
    return [interpolate(v.trajectory, v.state.reached_at[s]) if s in v.state.reached_at else None
            for s in seqs]


def trajectory_between(v: Vehicle, t0: float, t1: float) -> List[Sample]:
    return [s for s in v.trajectory if t0 <= s.t_s <= t1]


def max_cross_track_m(samples: Sequence[Sample], path_ned: Sequence[Tuple[float, float, float]]) -> float:
    """Largest distance from a sample to the polyline."""
    return max((distance_to_path((s.north_m, s.east_m, s.down_m), path_ned) for s in samples), default=math.nan)


def horizontal_m(a: Tuple[float, float, float], b: Tuple[float, float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def dist3(a, b) -> float:
    return math.sqrt(sum((a[i] - b[i]) ** 2 for i in range(3)))


def max_horizontal_cross_track_m(samples: Sequence[Sample], a: Tuple[float, float, float],
                                 b: Tuple[float, float, float]) -> float:
    """Largest horizontal distance from a sample to the leg a-b (NED; altitude ignored: the
    vertical error of the climb into the first waypoint is not what a cross wind causes)."""
    a2, b2 = (a[0], a[1], 0.0), (b[0], b[1], 0.0)
    return max((distance_to_path((s.north_m, s.east_m, 0.0), [a2, b2]) for s in samples), default=math.nan)
