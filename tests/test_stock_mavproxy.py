"""Stock MAVProxy 1.8.75 (pymavlink 2.4.50, a fresh HOME, no mode map) against the vehicle, driven
through its console: the parameter download at connect (by FTP, no timeout), integer parameters,
modes by name, a mission upload, and its `land`.

Each test has a fresh SITL with MAVProxy on its ground-station port and a pymavlink observer on
the SDK port (`mavproxy_sitl`): what MAVProxy prints is checked against what the vehicle did.
MAVProxy's waits are wall-clock limits against a hang, never a speed assertion.
"""

import pytest
from pymavlink import mavutil

import fw_table
from uauv import mission as ml
from uauv.harness import mavlink

# Real time: MAVProxy is one Python process reading every datagram; at 10x the telemetry
# (about 800 frames a second) overflows its socket and replies get lost on the way in. Its
# protocol timers are wall-clock anyway, as the vehicle's link timers are.
pytestmark = pytest.mark.sitl(speedup=1)

def _param_count() -> int:
    return len(fw_table.read_table())


def _shown(mp, name: str) -> str:
    """The value `param show NAME` prints (its line is the name padded to 16, then the value; the
    echo of the command has a single space)."""
    return mp.command("param show %s" % name, r"%s {2,}(\S+)" % name).group(1)


def test_connect_downloads_every_parameter_by_ftp_without_waiting(mavproxy_sitl):
    mp = mavproxy_sitl.mavproxy
    # MAVProxy asks for @PARAM/param.pck?withdefaults=1 at connect; an unanswered FTP request
    # would cost it 10 retries ("FTP: request timed out") before PARAM_REQUEST_LIST.
    got = int(mp.expect(r"Received (\d+) parameters \(ftp\)", 60).group(1))
    assert got == _param_count()
    # Its file browser sees the same file, every request answered.
    mp.command("ftp list /", r"Total size")
    mp.command("ftp list @PARAM", r"param\.pck\t(\d+)")
    assert "FTP: request timed out" not in mp.transcript, mp.transcript[-2000:]
    # The values it holds are the vehicle's, integers as integers.
    assert _shown(mp, "FS_LINK_ACT") == "2"


def test_integer_parameter_shows_sets_and_refuses(mavproxy_sitl):
    mp, v = mavproxy_sitl.mavproxy, mavproxy_sitl.vehicle
    mp.expect(r"Received \d+ parameters", 60)
    # Decoded as PX4's byte-wise INT32: 2, not 2.8e-45.
    assert _shown(mp, "FS_LINK_ACT") == "2"
    # Set: the vehicle takes it, and its echo confirms it to MAVProxy, which otherwise retries
    # for 3 s of its own (wall) time and then prints "Failed to set".
    mp.send("param set FS_LINK_ACT 1")
    v.wait_until(lambda: v.get_param("FS_LINK_ACT") == 1, 10, "FS_LINK_ACT = 1 on the vehicle")
    assert "Failed to set" not in mp.read_for(4.0)
    assert _shown(mp, "FS_LINK_ACT") == "1"
    # Out of range: refused at once with the reason, whole though longer than one STATUSTEXT.
    mp.send("param set FS_LINK_ACT 7")
    mp.expect(r"FS_LINK_ACT refused: 7 not a whole number in \[0, 3\]")
    mp.expect(r"Failed to set FS_LINK_ACT to 7 \(invalid returned value 1\)")
    assert "Failed to set FS_LINK_ACT to 1" not in mp.transcript
    assert v.get_param("FS_LINK_ACT") == 1


def _px4_set_mode(name: str) -> str:
    """MAVProxy's `long` command sending what pymavlink's px4_map sends for `name`."""
    base, main, sub = mavutil.px4_map[name]
    return "long DO_SET_MODE %d %d %d" % (base, main, sub)


def test_modes_by_name_never_select_another_mode(mavproxy_sitl):
    mp, v = mavproxy_sitl.mavproxy, mavproxy_sitl.vehicle
    mp.expect(r"Received \d+ parameters", 60)
    # Decoded by name from the HEARTBEAT (interpret_px4_mode): the vehicle's HOLD is LOITER.
    assert "Mode LOITER" in mp.transcript, mp.transcript[-1500:]
    assert v.mode == "HOLD"
    # MAVProxy 1.8.75's own `mode RTL` cannot send for a PX4 autopilot: pymavlink 2.4.50's
    # set_mode_px4 gets px4_map's (base, main, sub) tuple and fails before sending (upstream;
    # docs/mavlink.md). What matters here: the name selects no other mode.
    mp.command("mode RTL", r"ERROR in command \['RTL'\]")
    v.wait_time(1.0)
    assert v.mode == "HOLD" and [m for (_t, m) in v.state.modes_seen] == ["HOLD"], v.state.modes_seen
    # The numbers px4_map has for each name select that mode, shown by name.
    mp.command(_px4_set_mode("RTL"), r"DO_SET_MODE: ACCEPTED")
    mp.expect(r"Mode RTL")
    v.wait_mode("RTL", 5)
    mp.command(_px4_set_mode("LOITER"), r"DO_SET_MODE: ACCEPTED")
    mp.expect(r"Mode LOITER")
    v.wait_mode("HOLD", 5)
    # Unsupported names are refused, naming the mode, and nothing changes.
    for name in ("ALTCTL", "POSCTL", "FOLLOWME"):
        mp.command(_px4_set_mode(name), r"DO_SET_MODE: DENIED")
        mp.expect(r"Mode %s not supported" % name)
    # MISSION without a mission: refused with the reason.
    mp.command(_px4_set_mode("MISSION"), r"DO_SET_MODE: DENIED")
    mp.expect(r"Mission mode denied: no mission")
    v.wait_time(1.0)
    assert v.mode == "HOLD"
    assert [m for (_t, m) in v.state.modes_seen] == ["HOLD", "RTL", "HOLD"], v.state.modes_seen
    # `land` sends DO_LAND_START: no mission, so Land here, saying so.
    mp.command("land", r"Mode LAND: no landing sequence")
    mp.expect(r"DO_LAND_START: ACCEPTED")
    v.wait_mode("LAND", 5)


def test_mission_upload_and_download(mavproxy_sitl, tmp_path):
    mp, v = mavproxy_sitl.mavproxy, mavproxy_sitl.vehicle
    mp.expect(r"Received \d+ parameters", 60)
    lat, lon = v.home()
    wp_lat, wp_lon = ml.offset_to_latlon(lat, lon, 4.0, 0.0)
    # QGC WPL 110, as MAVProxy writes it: seq current frame command p1..p4 x y z autocontinue.
    # Relative frame (3): takeoff to 3 m, a waypoint 4 m north, land there.
    rows = [
        (0, 1, 3, mavlink.MAV_CMD_NAV_TAKEOFF, lat, lon, 3.0),
        (1, 0, 3, mavlink.MAV_CMD_NAV_WAYPOINT, wp_lat, wp_lon, 3.0),
        (2, 0, 3, mavlink.MAV_CMD_NAV_LAND, wp_lat, wp_lon, 0.0),
    ]
    path = mp.workdir / "mission.txt"
    path.write_text("QGC WPL 110\n" + "".join(
        "%d\t%d\t%d\t%d\t0\t0\t0\t0\t%.8f\t%.8f\t%.3f\t1\n" % r for r in rows))
    mp.command("wp load %s" % path, r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
    # The vehicle holds the items as sent.
    items = v.download_mission()
    assert [i.command for i in items] == [r[3] for r in rows]
    for i, r in zip(items, rows):
        assert abs(i.lat_deg - r[4]) < 1e-6 and abs(i.lon_deg - r[5]) < 1e-6 and abs(i.z - r[6]) < 1e-3
    # MAVProxy reads it back.
    mp.command("wp list", r"Saved 3 waypoints")
    # MISSION is selectable now.
    mp.command(_px4_set_mode("MISSION"), r"DO_SET_MODE: ACCEPTED")
    v.wait_mode("MISSION", 5)
