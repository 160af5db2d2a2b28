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
import difflib
import fnmatch
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

try:
    from uauv import cli  # noqa: E402
    from uauv import params as pl  # noqa: E402
    from uauv.harness import HarnessError  # noqa: E402
except ImportError as e:  # pymavlink missing: the wrong Python
    # Run as ./param_tool.py by a Python without the packages: the repository's .venv has them.
    venv = Path(__file__).resolve().parent.parent / ".venv" / "bin" / "python"
    if venv.exists() and not os.environ.get("UAUV_VENV_REEXEC"):
        os.environ["UAUV_VENV_REEXEC"] = "1"
        os.execv(str(venv), [str(venv), str(Path(__file__).resolve())] + sys.argv[1:])
    sys.exit("error: %s; run it with the repository's virtual environment (.venv/bin/python %s; "
             "see gcs-scripts/README.md)" % (e, Path(__file__).name))

TYPE_NAMES = {pl.REAL32: "REAL32", pl.INT32: "INT32"}


def fmt(p: pl.Param) -> str:
    value = "%d" % p.value if p.is_int else "%.7g" % p.value
    return "%-16s = %-12s (%s)" % (p.name, value, TYPE_NAMES.get(p.type, "type %d" % p.type))


def lookup(v, name: str, err=print) -> pl.Param:
    """The parameter `name`; an unknown one (the vehicle's PARAM_ERROR) is tried upper-case (the
    vehicle's names are, and are case-sensitive), else raises with the closest names it has."""
    try:
        return v._locked(pl.get, name)
    except pl.UnknownParam:
        if name != name.upper():
            try:
                p = v._locked(pl.get, name.upper())
            except pl.UnknownParam:
                pass
            else:
                err("note: parameter names are case-sensitive; using %s" % p.name)
                return p
        try:
            names = list(v.fetch_params())
        except pl.ParamError:
            names = []
        close = difflib.get_close_matches(name.upper(), names, n=4, cutoff=0.6)
        raise pl.ParamError("the vehicle has no parameter %r%s (names are case-sensitive; "
                            "`param_tool.py list` shows them all)"
                            % (name, "; did you mean %s?" % ", ".join(close) if close else ""))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    cli.add_vehicle_args(ap, "udpin:0.0.0.0:14550")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p_list = sub.add_parser("list", help="list parameters")
    p_list.add_argument("pattern", nargs="?", default="*", help="glob on the name")
    p_get = sub.add_parser("get", help="read one parameter")
    p_get.add_argument("name")
    p_set = sub.add_parser("set", help="set one parameter")
    p_set.add_argument("name")
    p_set.add_argument("value", type=float)
    args = ap.parse_args(argv)

    def err(line):
        print(line, file=sys.stderr)

    try:
        v = cli.connect(args, out=err, record_trajectory=False)
    except HarnessError as e:
        return cli.fail(e)
    try:
        if args.cmd == "list":
            ps = v.fetch_params()
            shown = [p for p in ps.values() if fnmatch.fnmatchcase(p.name, args.pattern)]
            for p in shown:
                print(fmt(p))
            print("%d of %d parameters" % (len(shown), len(ps)), file=sys.stderr)
            return 0
        if args.cmd == "get":
            print(fmt(lookup(v, args.name, err)))
            return 0
        before = lookup(v, args.name, err)
        n_text = len(v.state.statustexts)
        after = v._locked(pl.set, before.name, args.value, before.type)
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
        problem = v.signing_problem()
        return cli.fail("%s%s" % (e, "; " + problem if problem else ""))
    finally:
        v.close()


if __name__ == "__main__":
    sys.exit(main())
