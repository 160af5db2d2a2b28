"""The firmware's parameter table, read from firmware-core/src/params/*.rs, so the tests check
the vehicle against the one table the firmware itself is built from (names, kinds, ranges)
instead of a copy.

Rows look like `ParamDef::real("NAME", default, min, max, "unit", "doc")` or `ParamDef::int(...)`.
Numeric fields that are not simple literal expressions (a named constant) come back as None.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional

PARAMS_DIR = Path(__file__).resolve().parent.parent / "firmware-core" / "src" / "params"
GROUPS = ("control", "nav", "sim")  # TABLE = control ++ nav ++ sim (params/mod.rs)


_CONSTS = {
    "f32::MAX": "3.4028234663852886e38", "f32::MIN": "-3.4028234663852886e38",
    "i32::MAX": "2147483647", "i32::MIN": "-2147483648",
    "core::f32::consts::PI": repr(math.pi), "f32::consts::PI": repr(math.pi), "PI": repr(math.pi),
    "core::f32::consts::FRAC_PI_2": repr(math.pi / 2), "FRAC_PI_2": repr(math.pi / 2),
    "core::f32::consts::FRAC_PI_4": repr(math.pi / 4), "FRAC_PI_4": repr(math.pi / 4),
}


@dataclass
class Row:
    name: str
    kind: str  # "real" or "int"
    default: Optional[float]
    min: Optional[float]
    max: Optional[float]
    group: str


def _split_args(s: str) -> List[str]:
    out, depth, cur, in_str = [], 0, "", False
    for ch in s:
        if ch == '"':
            in_str = not in_str
        if not in_str:
            if ch in "([":
                depth += 1
            elif ch in ")]":
                depth -= 1
            elif ch == "," and depth == 0:
                out.append(cur.strip())
                cur = ""
                continue
        cur += ch
    if cur.strip():
        out.append(cur.strip())
    return out


def _num(expr: str) -> Optional[float]:
    e = expr.strip()
    for k in sorted(_CONSTS, key=len, reverse=True):
        e = e.replace(k, _CONSTS[k])
    e = re.sub(r"(?<=\d)_(?=\d)", "", e)
    e = re.sub(r"(\d)(f32|f64|i32|u32)\b", r"\1", e)
    e = e.replace(" as f32", "").replace(" as i32", "")
    if not re.fullmatch(r"[0-9eE.+\-*/() ]+", e):
        return None
    try:
        return float(eval(e, {"__builtins__": {}}, {}))  # only digits and operators reach here
    except Exception:
        return None


def _strip_comments(text: str) -> str:
    """Remove // comments outside string literals."""
    out, i, in_str = [], 0, False
    while i < len(text):
        ch = text[i]
        if ch == '"' and (i == 0 or text[i - 1] != "\\"):
            in_str = not in_str
        if not in_str and text.startswith("//", i):
            j = text.find("\n", i)
            i = len(text) if j < 0 else j
            continue
        out.append(ch)
        i += 1
    return "".join(out)


_ELEM = re.compile(r"^\s*([A-Za-z_][\w:]*)\s*\((.*)\)\s*$", re.S)


def read_table() -> List[Row]:
    """Rows in PARAM index order (control, nav, sim), from the Rust sources. An element of a DEFS
    array is `ParamDef::real(...)`, `ParamDef::int(...)` or a local helper (`r(...)`, `i(...)`);
    helpers whose name contains "int" or is `i` make INT32 rows."""
    rows: List[Row] = []
    for g in GROUPS:
        path = PARAMS_DIR / ("%s.rs" % g)
        if not path.exists():
            continue
        text = _strip_comments(path.read_text())
        start = text.find("pub const DEFS")
        if start < 0:
            continue
        open_br = text.find("= [", start)
        if open_br < 0:
            continue
        body = _until_close_bracket(text, open_br + 3)
        if body is None:
            continue
        for elem in _split_args(body):
            m = _ELEM.match(elem)
            if not m:
                continue
            func, inner = m.group(1), m.group(2)
            args = _split_args(inner)
            if not args or not args[0].startswith('"'):
                continue
            leaf = func.split("::")[-1]
            kind = "int" if ("int" in leaf or leaf == "i") else "real"
            vals = [_num(a) for a in args[1:4]] + [None] * 3
            rows.append(Row(args[0].strip('"'), kind, vals[0], vals[1], vals[2], g))
    return rows


def _until_close_bracket(text: str, i: int) -> Optional[str]:
    depth, in_str, j = 1, False, i
    while j < len(text):
        ch = text[j]
        if ch == '"' and text[j - 1] != "\\":
            in_str = not in_str
        elif not in_str:
            if ch in "([":
                depth += 1
            elif ch in ")]":
                depth -= 1
                if depth == 0:
                    return text[i:j]
        j += 1
    return None


def by_name() -> Dict[str, Row]:
    return {r.name: r for r in read_table()}


def find(pattern: str, kind: Optional[str] = None) -> List[Row]:
    """Rows whose name matches the regex `pattern` (optionally of one kind)."""
    rx = re.compile(pattern)
    return [r for r in read_table() if rx.search(r.name) and (kind is None or r.kind == kind)]
