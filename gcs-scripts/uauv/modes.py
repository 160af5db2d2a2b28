"""The vehicle's flight modes: PX4's custom_mode encoding (main << 16 | sub << 24) and the names
each stock tool shows.

The vehicle reports MAV_AUTOPILOT_PX4, so stock tools need nothing from here: pymavlink (and so
MAVProxy) decodes the HEARTBEAT with `interpret_px4_mode` and sets modes by name from `px4_map`
(`master.set_mode("RTL")`), MAVSDK and QGroundControl use their PX4 names. The one difference in
names: the vehicle's HOLD is PX4's AUTO.LOITER, which pymavlink and MAVProxy call LOITER.

This table is for scripts and the flight-test harness that want one name per mode whatever the
tool: `name_of(custom_mode)`, `number_of("HOLD")` (or "LOITER"), the MAVSDK and pymavlink names.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Dict


@dataclass(frozen=True)
class Mode:
    """One flight mode: the vehicle's name, PX4 main and sub mode numbers, the stock names."""

    name: str
    main: int
    sub: int
    pymavlink: str   # pymavlink's px4_map / interpret_px4_mode name (MAVProxy shows the same)
    mavsdk: str      # MAVSDK's telemetry.FlightMode name

    @property
    def custom_mode(self) -> int:
        """The HEARTBEAT.custom_mode value (PX4 encoding)."""
        return (self.main << 16) | (self.sub << 24)


# The one table of the vehicle's modes (firmware-core/src/autopilot/flight_mode.rs).
MODES = (
    Mode("TAKEOFF", 4, 2, "TAKEOFF", "TAKEOFF"),
    Mode("HOLD", 4, 3, "LOITER", "HOLD"),
    Mode("MISSION", 4, 4, "MISSION", "MISSION"),
    Mode("RTL", 4, 5, "RTL", "RETURN_TO_LAUNCH"),
    Mode("LAND", 4, 6, "LAND", "LAND"),
    Mode("OFFBOARD", 6, 0, "OFFBOARD", "OFFBOARD"),
)

BY_NAME: Dict[str, Mode] = {m.name: m for m in MODES}
BY_NUMBER: Dict[int, Mode] = {m.custom_mode: m for m in MODES}
# pymavlink's names too ("LOITER" is HOLD).
_ANY_NAME: Dict[str, Mode] = {**{m.pymavlink: m for m in MODES}, **BY_NAME}

# MAVSDK's FlightMode names for the same modes (telemetry.flight_mode()).
MAVSDK_NAMES = {m.name: m.mavsdk for m in MODES}


def name_of(custom_mode: int) -> str:
    """Mode name of a HEARTBEAT custom_mode, or "Mode(<n>: main <m> sub <s>)" if none of ours."""
    m = BY_NUMBER.get(int(custom_mode))
    if m is not None:
        return m.name
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    return "Mode(%u: main %u sub %u)" % (custom_mode, main, sub)


def mode(name: str) -> Mode:
    """The mode of a name, the vehicle's or pymavlink's (case-insensitive); KeyError if unknown."""
    key = name.upper()
    if key not in _ANY_NAME:
        raise KeyError("unknown mode %r; known: %s" % (name, ", ".join(BY_NAME)))
    return _ANY_NAME[key]


def number_of(name: str) -> int:
    """custom_mode of a mode name (see `mode`)."""
    return mode(name).custom_mode


def main(argv=None) -> int:
    print("%-9s %-9s %-17s main sub custom_mode" % ("vehicle", "pymavlink", "MAVSDK"))
    for m in MODES:
        print("%-9s %-9s %-17s %4u %3u %u" % (m.name, m.pymavlink, m.mavsdk, m.main, m.sub, m.custom_mode))
    return 0


if __name__ == "__main__":
    sys.exit(main())
