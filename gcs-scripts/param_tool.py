#!/usr/bin/env python3
"""List, get and set the vehicle's parameters with pymavlink.

    ./param_tool.py list                 # every parameter: name, value, type
    ./param_tool.py list 'SMC_*'         # those matching a glob
    ./param_tool.py get FS_LINK_ACT
    ./param_tool.py set FS_LINK_ACT 2

`set` prints the value the vehicle echoes back; a refused value (out of range, not finite) is
echoed unchanged, and the tool then says so, prints the vehicle's STATUSTEXT if any, and exits 1.
Values set persist across SITL restarts (the SITL's parameter store).
"""

from __future__ import annotations

import argparse
import fnmatch
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from uauv import params as pl  # noqa: E402
from uauv.harness import HarnessError, Vehicle, mavlink, mavutil  # noqa: E402

TYPE_NAMES = {pl.REAL32: "REAL32", pl.INT32: "INT32"}


def fmt(p: pl.Param) -> str:
    value = "%d" % p.value if p.is_int else "%.7g" % p.value
    return "%-16s = %-12s (%s)" % (p.name, value, TYPE_NAMES.get(p.type, "type %d" % p.type))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--connect", default="udpin:0.0.0.0:14550", help="pymavlink connection string")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p_list = sub.add_parser("list", help="list parameters")
    p_list.add_argument("pattern", nargs="?", default="*", help="glob on the name")
    p_get = sub.add_parser("get", help="read one parameter")
    p_get.add_argument("name")
    p_set = sub.add_parser("set", help="set one parameter")
    p_set.add_argument("name")
    p_set.add_argument("value", type=float)
    args = ap.parse_args(argv)

    conn = mavutil.mavlink_connection(args.connect, source_system=255,
                                      source_component=mavlink.MAV_COMP_ID_MISSIONPLANNER)
    v = Vehicle(conn, record_trajectory=False)
    try:
        v.wait_connected(60)
        if args.cmd == "list":
            ps = v.fetch_params()
            shown = [p for p in ps.values() if fnmatch.fnmatchcase(p.name, args.pattern)]
            for p in shown:
                print(fmt(p))
            print("%d of %d parameters" % (len(shown), len(ps)), file=sys.stderr)
            return 0
        if args.cmd == "get":
            print(fmt(v._locked(pl.get, args.name)))
            return 0
        before = v._locked(pl.get, args.name)
        n_text = len(v.state.statustexts)
        after = v._locked(pl.set, args.name, args.value, before.type)
        print(fmt(after))
        if not math.isclose(after.value, args.value, rel_tol=1e-6, abs_tol=1e-9):
            v.wait_time(0.3)
            why = [t for (_ts, _s, t) in v.state.statustexts[n_text:]]
            print("refused: the vehicle kept %s%s" % (fmt(after).split("=")[1].split("(")[0].strip(),
                                                      (" (%s)" % "; ".join(why)) if why else ""),
                  file=sys.stderr)
            return 1
        return 0
    except (HarnessError, pl.ParamError) as e:
        print("error: %s" % e, file=sys.stderr)
        return 1
    finally:
        v.close()


if __name__ == "__main__":
    sys.exit(main())
