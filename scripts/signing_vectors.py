#!/usr/bin/env python3
"""Golden vectors for firmware-core/src/link/signing.rs: frames signed by pymavlink.

Prints Rust constants (pasted into the tests of link/signing.rs): a GCS HEARTBEAT and a
COMMAND_LONG (arm) from 255/190, signed by pymavlink with KEY = bytes(0..32) on link 3 at a fixed
timestamp (the arm frame at the next one), and the same HEARTBEAT unsigned. Run: .venv/bin/python scripts/signing_vectors.py
"""
import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

KEY = bytes(range(32))
TIMESTAMP = 36_123_456_789_012  # 10 us units since 2015: in 2026
LINK_ID = 3


def mav(signed: bool) -> mavlink.MAVLink:
    m = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    m.seq = 7
    if signed:
        m.signing.secret_key = KEY
        m.signing.link_id = LINK_ID
        m.signing.timestamp = TIMESTAMP
        m.signing.sign_outgoing = True
    return m


def heartbeat():
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3)


def arm():
    return mavlink.MAVLink_command_long_message(
        1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)


def rust(name: str, data: bytes) -> str:
    body = ", ".join("0x%02x" % b for b in data)
    return "const %s: [u8; %d] = [%s];" % (name, len(data), body)


signer = mav(True)  # one signer: the arm frame takes the next timestamp
print(rust("PYMAVLINK_HEARTBEAT_UNSIGNED", heartbeat().pack(mav(False))))
print(rust("PYMAVLINK_HEARTBEAT_SIGNED", heartbeat().pack(signer)))
print(rust("PYMAVLINK_ARM_SIGNED", arm().pack(signer)))
