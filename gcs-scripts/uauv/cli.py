"""What the pymavlink scripts share on their command lines: which vehicle (--connect, --sysid),
the signing key (--signing-key FILE or --signing-passphrase TEXT, as MAVProxy's `signing setup`),
and a connection that says what it waits for, refuses to guess between several vehicles and
names the vehicle it talks to.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Callable

from .harness import HarnessError, SigningTrouble, Vehicle, mavlink, mavutil, signing_key


def add_vehicle_args(ap: argparse.ArgumentParser, default_connect: str) -> None:
    ap.add_argument("--connect", default=default_connect,
                    help="pymavlink connection string (default %(default)s)")
    ap.add_argument("--sysid", type=sysid_arg, default=None, metavar="N",
                    help="talk to MAVLink system N (default: the one vehicle that answers; with "
                         "several, the script lists them and stops)")
    key = ap.add_mutually_exclusive_group()
    key.add_argument("--signing-key", metavar="FILE",
                     help="MAVLink 2 signing key: FILE holds 64 hex digits (the file given to "
                          "`sitl run --signing-key-file`)")
    key.add_argument("--signing-passphrase", metavar="TEXT",
                     help="MAVLink 2 signing key as MAVProxy's `signing setup TEXT` makes it "
                          "(SHA-256 of TEXT)")
    ap.add_argument("--wait", type=float, default=60.0, metavar="S",
                    help="wait this many wall seconds for the vehicle (default %(default)s)")


def sysid_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError("expected a system id 1..255, got %r" % text)
    if not 1 <= n <= 255:
        raise argparse.ArgumentTypeError("system id must be in 1..255, got %d" % n)
    return n


def key_of(args) -> bytes:
    """The signing key the arguments give (None if none); HarnessError for a bad key file."""
    return signing_key(args.signing_key, args.signing_passphrase)


def connect(args, out: Callable[[str], None] = print, record_trajectory: bool = True) -> Vehicle:
    """The Vehicle the arguments name, connected and identified (its line printed by `out`).
    Raises HarnessError (SeveralVehicles, SigningTrouble...) with what to do."""
    key = key_of(args)
    conn = mavutil.mavlink_connection(args.connect, source_system=255,
                                      source_component=mavlink.MAV_COMP_ID_MISSIONPLANNER)
    v = Vehicle(conn, record_trajectory=record_trajectory, sysid=args.sysid, key=key)
    try:
        out("waiting for %s on %s" % ("system %d" % args.sysid if args.sysid else "the vehicle",
                                      args.connect))
        v.wait_connected(args.wait, progress=out, where=args.connect)
        v.pump(0.2)
        out(v.identify().split("\n")[0])
        problem = v.signing_problem()
        if problem:
            # Our frames are being dropped: let the vehicle say so in its own words (it does at
            # most every 10 s of its link clock, so it may have just said it to someone else).
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline and not _drop_notices(v):
                v.pump(0.1)
            said = _drop_notices(v)
            raise SigningTrouble(problem + ("; the vehicle says: %s" % said[-1] if said else
                                            "; the vehicle reports such drops as STATUSTEXT "
                                            "\"Signing: dropped ...\" at most every 10 s"))
        if key is not None and not v.signed_by_vehicle:
            out("note: the vehicle does not sign (its signing is off); our frames are signed anyway")
    except BaseException:
        v.close()
        raise
    return v


def _drop_notices(v: Vehicle):
    return [t for (_ts, _s, t) in v.state.statustexts if t.startswith("Signing: dropped")]


def fail(e: BaseException) -> int:
    print("error: %s" % e, file=sys.stderr)
    return 1


__all__ = ["add_vehicle_args", "connect", "fail", "key_of", "HarnessError"]
