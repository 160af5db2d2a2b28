"""Stock pymavlink 2.4.50 with no mode map: a script in its own process with a fresh HOME (pymavlink
reads ~/.pymavlink/custom_mode_map.json when imported) names the vehicle's modes and sets them by
name, as the pymavlink docs show, against the SITL; a pymavlink observer on the SDK port checks
what the vehicle did.
"""

import json
import os
import subprocess
import sys

from pymavlink import mavutil

from uauv.harness import mavlink

# For every name of pymavlink's px4_map: set_mode(name), the COMMAND_ACK result, the STATUSTEXT
# of a refusal, and the mode the HEARTBEAT then shows (mode_string_v10 / flightmode).
SCRIPT = r"""
import json, sys, time
from pymavlink import mavutil
m = mavutil.mavlink_connection(sys.argv[1], source_system=254)
hb = m.wait_heartbeat(timeout=30)
out = {"first": mavutil.mode_string_v10(hb), "autopilot": hb.autopilot,
       "names": sorted(m.mode_mapping()), "modes": []}
for name in sys.argv[2:]:
    m.set_mode(name)
    ack, texts, deadline = None, [], time.time() + 10
    while time.time() < deadline and ack is None:
        msg = m.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "STATUSTEXT":
            texts.append(msg.text)
        elif msg.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE:
            ack = msg.result
    # A refusal's reason follows its COMMAND_ACK.
    deadline = time.time() + 2
    while time.time() < deadline and ack not in (None, 0) and not texts:
        msg = m.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
        if msg is not None:
            texts.append(msg.text)
    # The mode as pymavlink decodes it from the next two HEARTBEATs (the first may precede it).
    m.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    m.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    out["modes"].append([name, ack, texts, m.flightmode])
print(json.dumps(out))
"""


def test_pymavlink_without_a_map_names_and_sets_every_mode_by_name(sitl_factory, tmp_path):
    sitl = sitl_factory()
    v = sitl.connect(side="sdk")
    v.start_background_pump()
    # A mission, so that MISSION is selectable; LOITER last, back to the boot mode.
    v.upload_mission_ok(v.offsets([(3.0, 0.0, 2.0)]))
    names = [n for n in mavutil.px4_map if n != "LOITER"] + ["LOITER"]
    env = {k: val for k, val in os.environ.items() if k != "MAVLINK20"}
    env["HOME"] = str(tmp_path)
    run = subprocess.run([sys.executable, "-c", SCRIPT, "udpin:127.0.0.1:%d" % sitl.gcs_port] + names,
                         capture_output=True, text=True, timeout=240, env=env, cwd=str(tmp_path))
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert not (tmp_path / ".pymavlink").exists(), "the script ran with a mode map"
    # PX4 identity: pymavlink decodes with interpret_px4_mode and maps names with px4_map.
    assert out["autopilot"] == mavlink.MAV_AUTOPILOT_PX4
    assert out["first"] == "LOITER"
    assert out["names"] == sorted(mavutil.px4_map)
    ours = {"LOITER": "HOLD", "MISSION": "MISSION", "RTL": "RTL", "LAND": "LAND",
            "TAKEOFF": "TAKEOFF", "OFFBOARD": "OFFBOARD"}
    shown = "LOITER"
    for name, ack, texts, flightmode in out["modes"]:
        if name in ours:
            # Selects exactly that mode, shown by the same name.
            assert ack == mavlink.MAV_RESULT_ACCEPTED, (name, ack, texts)
            shown = name
        else:
            # Refused with the reason, naming the mode; the mode stays.
            assert ack == mavlink.MAV_RESULT_DENIED, (name, ack, texts)
            assert "Mode %s not supported" % name in texts, (name, texts)
        assert flightmode == shown, (name, flightmode, shown)
    # The vehicle went through our modes only, in that order, ending in HOLD.
    seen = [m for (_t, m) in v.state.modes_seen]
    assert seen == ["HOLD"] + [ours[n] for n in names if n in ours], seen
