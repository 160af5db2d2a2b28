"""The firmware's parameter table as the binary under test prints it (`sitl param-table --format
json`), so the tests check the vehicle against the one table the firmware is built from (names,
kinds, defaults, ranges) instead of a copy or a parse of its source.

The binary is the one the harness runs (`uauv.harness.sitl_binary()`).
"""

from __future__ import annotations

import functools
import json
import re
import subprocess
from dataclasses import dataclass
from typing import Dict, List, Optional

from uauv.harness import sitl_binary


@dataclass(frozen=True)
class Row:
    name: str
    kind: str  # "real" or "int"
    default: float
    min: float
    max: float
    group: str  # "vehicle", "control", "nav" or "sim": the file of firmware-core/src/params/
    unit: str = ""
    doc: str = ""


@functools.lru_cache(maxsize=1)
def _rows() -> tuple:
    binary = sitl_binary()
    if not binary.exists():
        raise RuntimeError("SITL binary %s not found: build it with `cargo build --release -p sitl` "
                           "or point UAUV_SITL_BIN at it" % binary)
    out = subprocess.run([str(binary), "param-table", "--format", "json"], capture_output=True,
                         text=True, timeout=60)
    if out.returncode != 0:
        raise RuntimeError("%s param-table failed (%d): %s" % (binary, out.returncode, out.stderr))
    table = json.loads(out.stdout)
    rows = tuple(Row(p["name"], p["kind"], float(p["default"]), float(p["min"]), float(p["max"]),
                     p["group"], p["unit"], p["doc"]) for p in table["params"])
    if len(rows) != table["count"] or [p["index"] for p in table["params"]] != list(range(len(rows))):
        raise RuntimeError("%s param-table: rows not in index order 0..count" % binary)
    return rows


def read_table() -> List[Row]:
    """Rows in PARAM index order."""
    return list(_rows())


def by_name() -> Dict[str, Row]:
    return {r.name: r for r in read_table()}


def find(pattern: str, kind: Optional[str] = None) -> List[Row]:
    """Rows whose name matches the regex `pattern` (optionally of one kind)."""
    rx = re.compile(pattern)
    return [r for r in read_table() if rx.search(r.name) and (kind is None or r.kind == kind)]
