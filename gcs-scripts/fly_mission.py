#!/usr/bin/env python3
"""Fly a mission with pymavlink: upload it, arm, start, report progress and depth, land.

The mission comes from a QGroundControl .plan file (its geofence and rally points are uploaded
too) or a simple waypoint list (negative altitude = depth below the water surface):

    ./fly_mission.py --plan cross_surface.plan
    ./fly_mission.py --waypoints dive.txt              # lines: north_m, east_m, alt_m[, hold_s]
    ./fly_mission.py --wp 0,0,3 --wp 6,0,-2 --wp 12,0,3

By default it listens like a ground station on udpin:0.0.0.0:14550 (the SITL sends there). When
the first waypoint is in the air and the mission has no NAV_TAKEOFF, one is added (the vehicle
starts floating on the water); when the mission does not end with NAV_LAND or RTL, the script
sends NAV_LAND after the last item and waits for the vehicle to disarm on the surface.
When the vehicle refuses, the script prints its reasons (MISSION_ACK and STATUSTEXT) and, for a
plan made elsewhere, how far its plannedHomePosition is from the vehicle's home and how to start
the SITL there (`./scripts/sitl.sh --home LAT,LON,ALT`).
Exit status: 0 flown, 1 refused or failed, 2 usage.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

try:
    from uauv import cli  # noqa: E402
    from uauv import mission as ml  # noqa: E402
    from uauv.harness import HarnessError, Vehicle, mavlink  # noqa: E402
except ImportError as e:  # pymavlink missing: the wrong Python
    # Run as ./fly_mission.py by a Python without the packages: the repository's .venv has them.
    venv = Path(__file__).resolve().parent.parent / ".venv" / "bin" / "python"
    if venv.exists() and not os.environ.get("UAUV_VENV_REEXEC"):
        os.environ["UAUV_VENV_REEXEC"] = "1"
        os.execv(str(venv), [str(venv), str(Path(__file__).resolve())] + sys.argv[1:])
    sys.exit("error: %s; run it with the repository's virtual environment (.venv/bin/python %s; "
             "see gcs-scripts/README.md)" % (e, Path(__file__).name))


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--plan", type=Path, help="QGroundControl .plan file")
    src.add_argument("--waypoints", type=Path, help="waypoint list file")
    src.add_argument("--wp", action="append", metavar="N,E,ALT[,HOLD]",
                     help="waypoint relative to home, repeatable (metres; ALT < 0 is depth)")
    cli.add_vehicle_args(ap, "udpin:0.0.0.0:14550")
    ap.add_argument("--takeoff-alt", type=float, default=None,
                    help="altitude of the added NAV_TAKEOFF (default: first waypoint's)")
    ap.add_argument("--no-takeoff", action="store_true", help="do not add NAV_TAKEOFF")
    ap.add_argument("--no-land", action="store_true", help="do not land after the mission")
    ap.add_argument("--accept-radius", type=float, default=0.0, help="waypoint acceptance radius [m]")
    ap.add_argument("--timeout", type=float, default=900.0, help="give up after this many seconds of "
                    "vehicle time")
    ap.add_argument("--dry-run", action="store_true", help="print the mission, do not upload")
    ap.add_argument("--upload-only", action="store_true",
                    help="upload the mission (and the plan's geofence and rally points), do not fly")
    return ap.parse_args(argv)


# A plan whose home is farther than this from the vehicle's is mentioned before the upload [m].
HOME_MISMATCH_M = 50.0


def build_items(args, home, plan=None):
    if plan is not None:
        items = list(plan.mission)
    elif args.waypoints:
        items = ml.read_waypoint_list(args.waypoints, home)
    else:
        pts = []
        for s in args.wp:
            try:
                pts.append([float(v) for v in s.split(",")])
            except ValueError:
                raise SystemExit("--wp %r: expected N,E,ALT[,HOLD]" % s)
            if len(pts[-1]) not in (3, 4):
                raise SystemExit("--wp %r: expected 3 or 4 numbers" % s)
        items = ml.from_offsets(home, pts, args.accept_radius)
    has_takeoff = any(it.command == ml.NAV_TAKEOFF for it in items)
    first_pos = next((it for it in items if it.has_position), None)
    if not args.no_takeoff and not has_takeoff and first_pos is not None and first_pos.z > 0:
        alt = args.takeoff_alt if args.takeoff_alt is not None else first_pos.z
        items.insert(0, ml.takeoff(alt, home[0], home[1]))
    return items


def home_advice(plan, v: Vehicle) -> list:
    """Lines comparing the plan's plannedHomePosition with the vehicle's HOME_POSITION, and how
    to start the SITL at the plan's home (empty when they agree or the plan has none)."""
    if plan is None or plan.home is None:
        return []
    vh = v.state.home or (v.home() + (0.0,))
    # Measured as the vehicle measures MIS_MAX_DIST: on its flat map around its home.
    d = math.hypot(*ml.latlon_to_offset(vh[0], vh[1], plan.home[0], plan.home[1]))
    if d <= HOME_MISMATCH_M:
        return []
    where = "%.1f km" % (d / 1e3) if d >= 10e3 else "%.0f m" % d
    return ["the plan was made for home %.7f, %.7f (%.1f m AMSL), %s from the vehicle's home "
            "%.7f, %.7f (%.1f m AMSL)" % (plan.home[0], plan.home[1], plan.home[2], where, vh[0], vh[1], vh[2]),
            "to fly it, start the SITL there (from the repository):  ./scripts/sitl.sh --home %.7f,%.7f,%.3f"
            % (plan.home[0], plan.home[1], plan.home[2])]


def upload_or_explain(v: Vehicle, items, mission_type: int, what: str, out, advice=()) -> bool:
    """Upload one plan type; on refusal print the result, the vehicle's reasons and `advice`."""
    n0 = len(v.state.statustexts)
    r = v.upload_mission(items, mission_type=mission_type)
    if r == mavlink.MAV_MISSION_ACCEPTED:
        return verify_upload(v, items, mission_type, what, out)
    v.wait_time(0.3)  # the STATUSTEXTs that explain the refusal follow the MISSION_ACK
    out("vehicle refused the %s: %s" % (what, ml.ack_name(r)))
    for (_ts, _sev, t) in v.state.statustexts[n0:]:
        out("  vehicle says: %s" % t)
    for line in advice:
        out(line)
    return False


def verify_upload(v: Vehicle, items, mission_type: int, what: str, out) -> bool:
    """Download what the vehicle now holds and compare it with what was uploaded (another ground
    station, or another vehicle answering, would show here)."""
    got = v._locked(ml.download, mission_type=mission_type)
    if len(got) == len(items) and all(a.same_as(b) for a, b in zip(items, got)):
        out("the vehicle (system %d) holds the %s as uploaded (%d items)"
            % (v.conn.target_system, what, len(got)))
        return True
    first = next((i for i, (a, b) in enumerate(zip(items, got)) if not a.same_as(b)),
                 min(len(items), len(got)))
    out("error: the vehicle's %s is not the one uploaded: it holds %d items, we sent %d (first "
        "difference at item %d); another ground station may be changing it" % (what, len(got),
                                                                             len(items), first))
    return False


def fly(v: Vehicle, items, args, out=print, plan=None) -> int:
    home = v.home()
    out("mission (%d items):\n%s" % (len(items), ml.describe(items, home)))
    advice = home_advice(plan, v)
    for line in advice:
        out(line)
    for note in (plan.notes if plan is not None else []):
        out("note: %s" % note)
    if plan is not None:
        for kind, extra, mtype in (("geofence", plan.fence, mavlink.MAV_MISSION_TYPE_FENCE),
                                   ("rally points", plan.rally, mavlink.MAV_MISSION_TYPE_RALLY)):
            if extra is None:
                continue
            out("uploading the plan's %s (%d items)" % (kind, len(extra)))
            if not upload_or_explain(v, extra, mtype, kind, out, advice):
                return 1
    if not upload_or_explain(v, items, mavlink.MAV_MISSION_TYPE_MISSION, "mission", out, advice):
        return 1
    if args.upload_only:
        out("uploaded")
        return 0
    out("uploaded; waiting for pre-arm checks")
    v.wait_armable(60, report=out)
    v.arm()
    out("armed; starting mission")
    v.mission_start()
    ends_itself = items[-1].command in (ml.NAV_LAND, ml.NAV_RTL)
    t0 = v.sim_time_s
    last_report = -1.0
    last_seq = None
    n_reached = 0
    n_text = len(v.state.statustexts)
    max_depth = -math.inf
    while True:
        v.pump(0.1)
        s = v.state
        for (_ts, _sev, txt) in s.statustexts[n_text:]:
            out("  [%7.1f s] vehicle: %s" % (v.sim_time_s, txt))
        n_text = len(s.statustexts)
        for seq in s.reached[n_reached:]:
            out("  [%7.1f s] reached item %d" % (v.sim_time_s, seq))
        n_reached = len(s.reached)
        if s.mission_seq != last_seq:
            last_seq = s.mission_seq
            # The vehicle's own count (MISSION_CURRENT.total), which must be ours.
            out("  [%7.1f s] current item %s of %s" % (v.sim_time_s, s.mission_seq, s.mission_total))
            if s.mission_total is not None and s.mission_total != len(items):
                out("error: the vehicle now runs a mission of %d items, not the %d uploaded: "
                    "another ground station changed it" % (s.mission_total, len(items)))
                return 1
        max_depth = max(max_depth, v.depth_m)
        if v.sim_time_s - last_report >= 1.0:
            last_report = v.sim_time_s
            where = ("depth %.2f m" % v.depth_m) if v.depth_m > 0 else ("altitude %.2f m" % v.rel_alt_m)
            out("  [%7.1f s] %-8s %-7s %s" % (v.sim_time_s, v.mode, v.medium, where))
        if s.mission_state == mavlink.MISSION_STATE_COMPLETE:
            out("mission complete")
            break
        if ends_itself and not v.armed and v.sim_time_s - t0 > 2.0:
            out("vehicle disarmed at the end of the mission")
            break
        if v.sim_time_s - t0 > args.timeout:
            out("timeout after %.0f s: %s" % (args.timeout, v.summary()))
            return 1
    if not args.no_land and v.armed:
        # A mission ending in its own landing or return is still settling in LAND or RTL: a
        # NAV_LAND sent now can arrive after the vehicle disarmed, and would leave it in LAND
        # for the next arming (which then lands at once).
        if v.mode not in ("LAND", "RTL"):
            out("landing on the surface")
            v.land()
        v.wait_disarmed(args.timeout)
    out("done: deepest %.2f m, now %s, %s" % (max(max_depth, 0.0), v.medium,
                                              "armed" if v.armed else "disarmed"))
    return 0


def main(argv=None) -> int:
    args = parse_args(argv)
    # Local inputs first: a misspelled file is answered before any wait for the vehicle.
    try:
        plan = ml.load_plan(args.plan) if args.plan else None
        if args.waypoints is not None and not args.waypoints.is_file():
            raise ml.MissionError("%s: no such waypoint list file" % args.waypoints)
        cli.key_of(args)
    except (HarnessError, ml.MissionError, OSError) as e:
        return cli.fail(e)
    try:
        v = cli.connect(args)
    except HarnessError as e:
        return cli.fail(e)
    try:
        items = build_items(args, v.home(), plan)
        if args.dry_run:
            print(ml.describe(items, v.home()))
            for line in home_advice(plan, v):
                print(line)
            return 0
        return fly(v, items, args, plan=plan)
    except (HarnessError, ml.MissionError) as e:
        problem = v.signing_problem()
        return cli.fail("%s%s" % (e, "; " + problem if problem else ""))
    finally:
        v.close()


if __name__ == "__main__":
    sys.exit(main())
