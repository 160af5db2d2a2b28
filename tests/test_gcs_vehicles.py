"""The user scripts pick the right vehicle, take a signing key and answer at once what they can:
two SITLs sending to one ground-station port, signing on a fresh data directory, a misspelled
plan path or parameter name, nothing running at all."""

import hashlib
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from uauv import mission as ml
from uauv.harness import free_udp_port, sitl_binary

GCS = Path(__file__).resolve().parent.parent / "gcs-scripts"


def _run(args, timeout=120):
    return subprocess.run([sys.executable] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def two_vehicles(sitl_factory):
    """Systems 1 and 2 (like --instance 0 and 1) both sending their ground-station stream to one
    port, as two SITLs do to QGroundControl's 14550; the harness watches each on its SDK port."""
    port = free_udp_port()
    sitls = [sitl_factory(sysid=1), sitl_factory(sysid=2)]
    vehicles = []
    for s in sitls:
        s.gcs_port = port
        vehicles.append(s.connect(side="sdk"))
    return port, vehicles


def test_two_vehicles_refused_without_sysid_and_sysid_picks_one(two_vehicles):
    port, (v1, v2) = two_vehicles
    url = "udpin:127.0.0.1:%d" % port
    # Without --sysid: refused, both named, nothing changed.
    out = _run([GCS / "param_tool.py", "--connect", url, "set", "NAV_ACC_RAD", "0.6"])
    assert out.returncode == 1, out.stdout + out.stderr
    assert "system 1" in out.stderr and "system 2" in out.stderr and "--sysid" in out.stderr, out.stderr
    before_1 = v1.get_param("NAV_ACC_RAD")
    assert v2.get_param("NAV_ACC_RAD") == pytest.approx(before_1) != pytest.approx(0.6)
    # With --sysid 2: system 2 only, and the script says which vehicle it talked to.
    out = _run([GCS / "param_tool.py", "--connect", url, "--sysid", "2", "set", "NAV_ACC_RAD", "0.6"])
    assert out.returncode == 0, out.stdout + out.stderr
    assert "vehicle: system 2" in out.stderr and "home" in out.stderr and "firmware" in out.stderr, out.stderr
    assert v2.get_param("NAV_ACC_RAD") == pytest.approx(0.6)
    assert v1.get_param("NAV_ACC_RAD") == pytest.approx(before_1)
    # A plan goes to the chosen vehicle, is checked by downloading it, and the other has none.
    plan = ml.load_plan(GCS / "cross_surface.plan")
    out = _run([GCS / "fly_mission.py", "--plan", GCS / "cross_surface.plan", "--connect", url,
                "--sysid", "1", "--upload-only"])
    assert out.returncode == 0, out.stdout + out.stderr
    assert "vehicle: system 1" in out.stdout, out.stdout
    assert "holds the mission as uploaded (%d items)" % len(plan.mission) in out.stdout, out.stdout
    assert len(v1.download_mission()) == len(plan.mission)
    assert v2.download_mission() == []
    # And a flight: system 2 dives and comes back; system 1 never arms. The progress lines use
    # the vehicle's own item count.
    v1.start_background_pump()
    out = _run([GCS / "fly_mission.py", "--wp", "2,0,-1", "--connect", url, "--sysid", "2",
                "--timeout", "200"], timeout=240)
    v1.stop_background_pump()
    assert out.returncode == 0, out.stdout + out.stderr
    assert "current item 0 of 1" in out.stdout and "reached item 0" in out.stdout, out.stdout
    assert "mission complete" in out.stdout, out.stdout
    assert "of %d" % len(plan.mission) not in out.stdout  # system 1's mission
    assert [m for (_t, m) in v1.state.modes_seen] == ["HOLD"], v1.state.modes_seen
    assert len(v1.download_mission()) == len(plan.mission)
    assert len(v2.download_mission()) == 1


def test_mission_changed_by_another_ground_station_is_noticed(script_sitl_with_upload):
    out = script_sitl_with_upload
    assert out.returncode == 1, out.stdout + out.stderr
    assert "not the" in out.stdout and "uploaded" in out.stdout, out.stdout


@pytest.fixture
def script_sitl_with_upload(sitl_factory):
    """fly_mission.py uploads a 2-item mission while the harness (another ground station, on the
    SDK port) replaces it with a 3-item one as soon as the vehicle has the first."""
    sitl = sitl_factory()
    v = sitl.connect(side="sdk")
    home = v.home()
    other = ml.from_offsets(home, [(0, 0, -1), (1, 0, -1), (2, 0, -1)])
    proc = subprocess.Popen([sys.executable, str(GCS / "fly_mission.py"), "--wp", "0,0,-1",
                             "--wp", "1,0,-1", "--no-takeoff", "--connect",
                             "udpin:127.0.0.1:%d" % sitl.gcs_port, "--timeout", "200"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        v.wait_until(lambda: v.state.mission_total == 2, 60, "the script's 2-item mission")
        v.upload_mission_ok(other)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, "")


def test_signing_on_a_fresh_data_directory_and_scripts_with_a_key(sitl_factory, tmp_path):
    key_hex = hashlib.sha256(b"harbour test").hexdigest()
    key_file = tmp_path / "key.hex"
    key_file.write_text(key_hex + "\n")
    key_file.chmod(0o600)
    # `sitl run` with a key on a data directory that does not exist yet makes it.
    fresh = tmp_path / "not" / "made" / "yet"
    out = subprocess.run([str(sitl_binary()), "run", "--data-dir", str(fresh), "--log-dir",
                          str(tmp_path / "logs"), "--signing-key-file", str(key_file), "--duration", "0.2",
                          "--speedup", "50", "--gcs-bind", "127.0.0.1:0", "--sdk-bind", "127.0.0.1:0",
                          "--gcs-remote", "127.0.0.1:%d" % free_udp_port(),
                          "--sdk-remote", "127.0.0.1:%d" % free_udp_port()],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert (fresh / "signing.bin").exists()
    assert "signing on" in out.stdout, out.stdout

    sitl = sitl_factory(args=["--signing-key-file", str(key_file)])
    # The harness signs too, so the only unsigned frames are the script's.
    sitl.connect(side="sdk", key=bytes.fromhex(key_hex))
    url = "udpin:127.0.0.1:%d" % sitl.gcs_port
    # No key: said at once, with the vehicle's own words.
    out = _run([GCS / "param_tool.py", "--connect", url, "get", "FS_LINK_ACT"])
    assert out.returncode == 1, out.stdout + out.stderr
    assert "signs its frames" in out.stderr and "--signing-key" in out.stderr, out.stderr
    assert "Signing: dropped unsigned frame" in out.stderr, out.stderr
    # The key as a file, and as MAVProxy's passphrase.
    for how in (["--signing-key", key_file], ["--signing-passphrase", "harbour test"]):
        out = _run([GCS / "param_tool.py", "--connect", url] + how + ["get", "FS_LINK_ACT"])
        assert out.returncode == 0, out.stdout + out.stderr
        assert "FS_LINK_ACT" in out.stdout and "signing on" in out.stderr, out.stderr
    # Another key: said so.
    out = _run([GCS / "param_tool.py", "--connect", url, "--signing-passphrase", "wrong", "get",
                "FS_LINK_ACT"])
    assert out.returncode == 1, out.stdout + out.stderr
    assert "another key" in out.stderr, out.stderr


def test_local_inputs_checked_before_waiting():
    port = free_udp_port()
    url = "udpin:127.0.0.1:%d" % port
    out = _run([GCS / "fly_mission.py", "--plan", GCS / "cross_surfcae.plan", "--connect", url], timeout=60)
    assert out.returncode == 1 and "cross_surfcae.plan" in out.stderr, out.stdout + out.stderr
    assert "waiting" not in out.stdout + out.stderr  # answered before any wait for a vehicle
    out = _run([GCS / "fly_mission.py", "--wp", "0,0,-1", "--connect", url, "--signing-key",
                "/nonexistent/key.hex"], timeout=60)
    assert out.returncode == 1 and "/nonexistent/key.hex" in out.stderr, out.stdout + out.stderr
    assert "waiting" not in out.stdout + out.stderr


def test_waiting_says_what_for_and_how_to_start_the_sitl():
    # Nothing sends to this port: the script says what it waits for while it waits.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = _run([GCS / "param_tool.py", "--connect", "udpin:127.0.0.1:%d" % port, "--wait", "4",
                "get", "FS_LINK_ACT"], timeout=60)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "still waiting for a vehicle's HEARTBEAT" in out.stderr, out.stderr
    assert "./scripts/sitl.sh" in out.stderr, out.stderr


def test_misspelled_parameter_answered_with_close_names(sitl_factory):
    sitl = sitl_factory()
    sitl.connect(side="sdk")
    url = "udpin:127.0.0.1:%d" % sitl.gcs_port
    out = _run([GCS / "param_tool.py", "--connect", url, "get", "NAV_ACC_RA"])
    assert out.returncode == 1, out.stdout + out.stderr
    assert "did you mean NAV_ACC_RAD" in out.stderr and "case-sensitive" in out.stderr, out.stderr
    out = _run([GCS / "param_tool.py", "--connect", url, "get", "nav_acc_rad"])
    assert out.returncode == 0 and "NAV_ACC_RAD" in out.stdout, out.stdout + out.stderr
    assert "case-sensitive" in out.stderr


def test_mavsdk_mission_help():
    out = _run([GCS / "mavsdk_mission.py", "--help"], timeout=60)
    assert out.returncode == 0 and "--sysid" in out.stdout, out.stdout + out.stderr
