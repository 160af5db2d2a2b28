"""MAVLink 2 message signing over real UDP with pymavlink (docs/security.md).

pymavlink's `setup_signing` only sets up its own side; the vehicle gets the key from a
SETUP_SIGNING message (sent here with `setup_signing_send`, as MAVProxy's `signing setup` does) or
from `sitl run --signing-key-file`.
"""

import os
import re
import stat
import time

import pytest

from uauv.harness import mavlink, mavutil

KEY = bytes(range(100, 132))
OTHER_KEY = bytes(range(1, 33))
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
FORCE = 21196
EPOCH_2015_S = 1420070400
ONE_MINUTE = 6_000_000  # timestamp units (10 us)

SUMMARY_RX = re.compile(
    r"signing: dropped (\d+) unsigned, (\d+) bad signature, (\d+) replayed, (\d+) stale; "
    r"(\d+) allow-listed")


def now_ts() -> int:
    """Signing timestamp of the wall clock now."""
    return int((time.time() - EPOCH_2015_S) * 100_000)


def arm_msg(arm: bool = True):
    return mavlink.MAVLink_command_long_message(1, 1, ARM, 0, 1 if arm else 0, FORCE, 0, 0, 0, 0, 0)


def frame(msg, key=None, link_id=0, timestamp=None) -> bytes:
    """msg as a ground station's MAVLink 2 frame, signed with key (on link_id at timestamp)."""
    m = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    if key is not None:
        m.signing.secret_key = key
        m.signing.link_id = link_id
        m.signing.timestamp = now_ts() if timestamp is None else timestamp
        m.signing.sign_outgoing = True
    return msg.pack(m)


def signed_on_wire(m) -> bool:
    """The frame carried a signature (whether or not pymavlink could check it)."""
    buf = m.get_msgbuf()
    return buf[0] == 0xFD and bool(buf[2] & 0x01)


def enable(v, key=KEY):
    """SETUP_SIGNING to the vehicle, then sign on our side too; wait for the vehicle's notice."""
    v.conn.mav.setup_signing_send(v.conn.target_system, v.conn.target_component, key, now_ts())
    v.conn.setup_signing(key, sign_outgoing=True)
    v.wait_statustext("Signing on", timeout_s=5)


def not_obeyed(v, data: bytes, armed: bool):
    """Send raw bytes; the vehicle neither answers nor changes its armed state."""
    v.acks.clear()
    v.send_raw(data)
    v.wait_time(1.0)
    assert v.armed == armed
    assert not [a for a in v.acks if a.command == ARM], list(v.acks)


def summary_counts(sitl):
    m = SUMMARY_RX.search(sitl.stdout_text())
    assert m, sitl.stdout_text()
    return tuple(int(x) for x in m.groups())


def assert_key_nowhere(sitl, key=KEY):
    """Neither the key nor its hex is in stdout, stderr or a tlog; the tlogs hold no
    SETUP_SIGNING and no signatures."""
    for p in sitl.log_dir.glob("sitl-*.txt"):
        text = p.read_bytes()
        assert key not in text and key.hex().encode() not in text.lower(), p
    tlogs = sitl.tlogs()
    assert tlogs
    for t in tlogs:
        assert key not in t.read_bytes(), t
        log = mavutil.mavlink_connection(str(t), dialect="ardupilotmega")
        n = 0
        while True:
            m = log.recv_match()
            if m is None:
                break
            n += 1
            assert m.get_type() != "SETUP_SIGNING", t
            assert not m.get_signed(), (t, m.get_type())
        assert n > 0, t


def test_setup_signing_then_only_signed_fresh_frames_are_obeyed(sitl_factory):
    sitl = sitl_factory()
    v = sitl.connect()
    # GIVEN signing set up from the ground station
    enable(v)
    # THEN the vehicle signs (link 0: the ground-station endpoint) and pymavlink verifies it
    hb = v.wait_message("HEARTBEAT", timeout_s=5, condition=lambda m: m.get_signed())
    assert hb.get_link_id() == 0
    good = v.conn.mav.signing.goodsig_count
    v.wait_time(1.0)
    assert v.conn.mav.signing.goodsig_count > good
    assert v.conn.mav.signing.badsig_count == 0
    # AND signed commands are obeyed
    v.arm(force=True)
    # WHEN an unsigned force-disarm arrives (a second ground station without the key)
    # THEN it is not obeyed, not answered
    t0 = v.sim_time_s
    not_obeyed(v, frame(arm_msg(False)), armed=True)
    v.wait_statustext(r"Signing: dropped unsigned frame", timeout_s=3, since_s=t0)
    v.disarm(force=True)
    # WHEN unsigned, wrong-key and stale (2 minutes old, new stream) arms arrive: refused
    not_obeyed(v, frame(arm_msg()), armed=False)
    not_obeyed(v, frame(arm_msg(), key=OTHER_KEY), armed=False)
    not_obeyed(v, frame(arm_msg(), key=KEY, link_id=200, timestamp=now_ts() - 2 * ONE_MINUTE),
               armed=False)
    # WHEN a signed arm is captured, obeyed, and replayed after a disarm: the replay is refused
    captured = arm_msg().pack(v.conn.mav)
    v.acks.clear()
    v.send_raw(captured)
    v.wait_armed(3)
    v.disarm(force=True)
    not_obeyed(v, captured, armed=False)
    # AND an unsigned RADIO_STATUS (the allow-list) is accepted
    v.send_raw(frame(mavlink.MAVLink_radio_status_message(200, 190, 100, 40, 50, 0, 0)))
    # AND SYS_STATUS counts the drops (errors_comm)
    v.wait_message("SYS_STATUS", timeout_s=5, condition=lambda m: m.errors_comm >= 5)
    # WHEN the key holder sends a zero key: signing off, frames unsigned again
    v.conn.mav.setup_signing_send(v.conn.target_system, v.conn.target_component, bytes(32), 0)
    v.conn.disable_signing()
    v.wait_statustext("Signing off", timeout_s=5)
    v.wait_message("HEARTBEAT", timeout_s=5, condition=lambda m: not signed_on_wire(m))
    v.arm(force=True)
    v.disarm(force=True)
    assert not (sitl.data_dir / "signing.bin").exists()
    sitl.stop()
    # THEN the exit summary counts each drop by its reason
    assert summary_counts(sitl) == (2, 1, 1, 1, 1)
    assert_key_nowhere(sitl)


def test_key_and_timestamps_survive_restart_and_w_clears(sitl_factory):
    sitl = sitl_factory()
    v = sitl.connect()
    enable(v)
    captured = arm_msg().pack(v.conn.mav)
    v.send_raw(captured)
    v.wait_armed(3)
    v.disarm(force=True)
    store = sitl.data_dir / "signing.bin"
    # The key is stored owner-only.
    assert stat.S_IMODE(os.stat(store).st_mode) == 0o600
    # WHEN the vehicle restarts
    v = sitl.restart()
    # THEN it signs with the stored key at once (a client without the key still hears it)
    assert re.search(r"signing on \(key and timestamps from .*signing.bin\)", sitl.stdout_text())
    v.wait_message("HEARTBEAT", timeout_s=5, condition=signed_on_wire)
    v.conn.setup_signing(KEY, sign_outgoing=False)
    v.wait_message("HEARTBEAT", timeout_s=5, condition=lambda m: m.get_signed())
    # AND the arm captured before the restart is refused
    not_obeyed(v, captured, armed=False)
    # AND the key holder, once it has heard the vehicle, is obeyed
    v.conn.setup_signing(KEY, sign_outgoing=True)
    v.wait_time(1.0)
    assert v.conn.mav.signing.goodsig_count > 0
    v.arm(force=True)
    v.disarm(force=True)
    assert stat.S_IMODE(os.stat(store).st_mode) == 0o600
    # WHEN it restarts with -w
    sitl.wipe = True
    v = sitl.restart()
    # THEN the key is gone and signing off
    assert "signing off; cleared" in sitl.stdout_text()
    assert not store.exists()
    v.wait_message("HEARTBEAT", timeout_s=5, condition=lambda m: not signed_on_wire(m))
    v.arm(force=True)
    sitl.stop()
    assert_key_nowhere(sitl)


def test_signing_key_file_and_clear_flag(sitl_factory, tmp_path):
    key_file = tmp_path / "key.hex"
    key_file.write_text(KEY.hex() + "\n")
    key_file.chmod(0o600)
    sitl = sitl_factory(args=["--signing-key-file", str(key_file)])
    v = sitl.connect()
    # GIVEN a vehicle provisioned with a key file: it signs from the start
    assert "signing on (key from %s)" % key_file in sitl.stdout_text()
    v.wait_message("HEARTBEAT", timeout_s=5, condition=signed_on_wire)
    # THEN an unsigned arm is refused, a signed one obeyed
    not_obeyed(v, frame(arm_msg()), armed=False)
    v.conn.setup_signing(KEY, sign_outgoing=True)
    v.wait_message("HEARTBEAT", timeout_s=5, condition=lambda m: m.get_signed())
    v.arm(force=True)
    v.disarm(force=True)
    # AND an unsigned SETUP_SIGNING cannot turn it off
    v.send_raw(frame(mavlink.MAVLink_setup_signing_message(1, 1, bytes(32), 0)))
    v.wait_time(1.0)
    v.wait_message("HEARTBEAT", timeout_s=5, condition=lambda m: m.get_signed())
    assert v.conn.mav.signing.badsig_count == 0
    # WHEN it restarts with --clear-signing-key: signing off
    sitl.args = ["--clear-signing-key"]
    v = sitl.restart()
    assert "signing off; cleared" in sitl.stdout_text()
    v.wait_message("HEARTBEAT", timeout_s=5, condition=lambda m: not signed_on_wire(m))
    v.arm(force=True)
    sitl.stop()
    assert_key_nowhere(sitl)


@pytest.mark.parametrize("text", ["not a key", "00" * 32])
def test_bad_key_file_stops_the_start_without_showing_it(sitl_factory, tmp_path, text):
    key_file = tmp_path / "key.hex"
    key_file.write_text(text)
    sitl = sitl_factory(args=["--signing-key-file", str(key_file)])
    sitl.start(gcs_port=1)
    assert sitl.proc.wait(30) != 0
    err = (sorted(sitl.log_dir.glob("sitl-stderr-*.txt"))[-1]).read_text()
    assert "--signing-key-file" in err, err
    assert text not in err.replace("--signing-key-file", "")
