"""Flight modes of the vehicle in PX4's custom_mode encoding, and how to teach pymavlink their names.

The vehicle reports MAV_AUTOPILOT_GENERIC with custom_mode = main << 16 | sub << 24 (PX4's
encoding, which MAVSDK uses to decode and set modes on a generic autopilot). pymavlink 2.4.50 only
applies its PX4 decoder (`interpret_px4_mode`) when the autopilot is MAV_AUTOPILOT_PX4; for any other
autopilot `mavutil.mode_string_v10` looks the whole custom_mode number up in
`mavutil.AP_MAV_TYPE_MODE_MAP[heartbeat.type]`. That table is extended at import time from
`~/.pymavlink/custom_mode_map.json` ({"<mav_type>": {"<custom_mode>": "NAME"}}), which is how
MAVProxy (it uses the same functions) learns names too.

Two ways to get names:
  - in a script: `uauv.modes.install(mav_type)` patches the table of the running process;
  - for every pymavlink/MAVProxy process of a user: `python -m uauv.modes --install` writes
    `~/.pymavlink/custom_mode_map.json` (merging with what is there).

Setting a mode by name with pymavlink's `master.set_mode("HOLD")` then works too: for a
non-PX4 autopilot it sends MAV_CMD_DO_SET_MODE with param1 = CUSTOM_MODE_ENABLED and param2 = the
full custom_mode number, which the vehicle accepts besides the (main, sub) form.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional


@dataclass(frozen=True)
class Mode:
    """One flight mode: PX4 main and sub mode numbers."""

    name: str
    main: int
    sub: int

    @property
    def custom_mode(self) -> int:
        """The HEARTBEAT.custom_mode value (PX4 encoding)."""
        return (self.main << 16) | (self.sub << 24)


# The one table of the vehicle's modes (issue 4: Hold (4,3), Mission (4,4), RTL (4,5), Land (4,6),
# Takeoff (4,2), Offboard (6,0)).
MODES = (
    Mode("TAKEOFF", 4, 2),
    Mode("HOLD", 4, 3),
    Mode("MISSION", 4, 4),
    Mode("RTL", 4, 5),
    Mode("LAND", 4, 6),
    Mode("OFFBOARD", 6, 0),
)

BY_NAME: Dict[str, Mode] = {m.name: m for m in MODES}
BY_NUMBER: Dict[int, Mode] = {m.custom_mode: m for m in MODES}

# MAVSDK's FlightMode names for the same modes (telemetry.flight_mode()).
MAVSDK_NAMES = {
    "TAKEOFF": "TAKEOFF",
    "HOLD": "HOLD",
    "MISSION": "MISSION",
    "RTL": "RETURN_TO_LAUNCH",
    "LAND": "LAND",
    "OFFBOARD": "OFFBOARD",
}

DEFAULT_MAP_PATH = Path("~/.pymavlink/custom_mode_map.json").expanduser()
SHIPPED_MAP_PATH = Path(__file__).resolve().parent.parent / "custom_mode_map.json"

# MAV_TYPE values the vehicle may report; the shipped JSON lists these so it works whatever
# the firmware picks. NOTE: a key replaces pymavlink's built-in table for that MAV_TYPE.
DEFAULT_MAV_TYPES = (2,)  # MAV_TYPE_QUADROTOR


def name_of(custom_mode: int) -> str:
    """Mode name of a HEARTBEAT custom_mode, or "Mode(<n>)" (pymavlink's format) if unknown."""
    m = BY_NUMBER.get(int(custom_mode))
    if m is not None:
        return m.name
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    return "Mode(%u: main %u sub %u)" % (custom_mode, main, sub)


def number_of(name: str) -> int:
    """custom_mode of a mode name (case-insensitive); KeyError with the known names if unknown."""
    key = name.upper()
    if key not in BY_NAME:
        raise KeyError("unknown mode %r; known: %s" % (name, ", ".join(BY_NAME)))
    return BY_NAME[key].custom_mode


def pymavlink_map() -> Dict[int, str]:
    """{custom_mode: name}, the per-MAV_TYPE value pymavlink's AP_MAV_TYPE_MODE_MAP expects."""
    return {m.custom_mode: m.name for m in MODES}


def json_map(mav_types=DEFAULT_MAV_TYPES) -> Dict[str, Dict[str, str]]:
    """The custom_mode_map.json content for the given MAV_TYPE values."""
    return {str(t): {str(k): v for k, v in pymavlink_map().items()} for t in mav_types}


def install(mav_type: Optional[int] = None) -> None:
    """Teach this process's pymavlink the vehicle's mode names (for `mode_string_v10`,
    `flightmode`, `mode_mapping()` and `set_mode(name)`). With no mav_type, the shipped JSON's
    types are used."""
    from pymavlink import mavutil

    types = [mav_type] if mav_type is not None else list(DEFAULT_MAV_TYPES)
    for t in types:
        mavutil.AP_MAV_TYPE_MODE_MAP[int(t)] = pymavlink_map()


def install_user_file(path: Path = DEFAULT_MAP_PATH, mav_types=DEFAULT_MAV_TYPES) -> Path:
    """Merge the vehicle's map into ~/.pymavlink/custom_mode_map.json (pymavlink and MAVProxy read
    it at import). Returns the path written."""
    path = Path(path)
    current: Dict[str, Dict[str, str]] = {}
    if path.exists():
        current = json.loads(path.read_text())
    current.update(json_map(mav_types))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(current, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--install", action="store_true", help="merge the map into %s" % DEFAULT_MAP_PATH)
    ap.add_argument("--mav-type", type=int, action="append", help="MAV_TYPE key(s), default 2")
    ap.add_argument("--write", type=Path, help="write the JSON map to this file")
    args = ap.parse_args(argv)
    types = tuple(args.mav_type) if args.mav_type else DEFAULT_MAV_TYPES
    if args.install:
        print("wrote", install_user_file(mav_types=types))
    elif args.write:
        args.write.write_text(json.dumps(json_map(types), indent=2, sort_keys=True) + "\n")
        print("wrote", args.write)
    else:
        for m in MODES:
            print("%-9s main %u sub %u custom_mode %u" % (m.name, m.main, m.sub, m.custom_mode))
    return 0


if __name__ == "__main__":
    sys.exit(main())
