#!/usr/bin/env python3
"""Write the seed corpora of the fuzz targets (fuzz/corpus/<target>/) and their dictionaries
(fuzz/dict/<target>.dict). Deterministic: the same inputs give the same files.

    .venv/bin/python fuzz/seeds.py [--tlog FILE ...] [--only TARGET ...]

--only rewrites just those targets' corpora and dictionaries (the others, e.g. the ones made
from tlogs, stay as they are).

Seeds come from real telemetry logs (--tlog, pymavlink's .tlog format; the committed seeds were
made from a cross-surface mission flown with gcs-scripts/fly_mission.py and a param_tool.py
session against the SITL, see docs/fuzzing.md) and from the known bug classes of MAVLink parsers:
truncated and zero-extended payloads, unknown message ids, unsupported flags, signed frames,
16-character param_id without NUL, huge counts and sequence numbers, NaN/Inf/1e38 in every float
field of every message the autopilot handles. The text targets start from the bundled files
under params/ and variants of them with non-finite, huge, negative and mistyped values.

Files named `regress-*` are inputs that once failed a target (kept as regression tests); this
script never writes or removes them. Everything else in a corpus directory it replaces.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import re
import struct
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FUZZ = ROOT / "fuzz"
GCS_SYS, GCS_COMP = 255, 190
AP_SYS, AP_COMP = 1, 1

# Messages the autopilot handles (receive.rs, the mission and parameter services).
HANDLED = [0, 4, 11, 20, 21, 22, 23, 37, 38, 39, 40, 41, 43, 44, 45, 47, 51, 66, 73, 75, 76, 84,
           86, 110, 111, 243, 69, 256, 117, 119, 121, 122]
# The message ids a framed autopilot record picks from (FRAMED_IDS in fuzz_targets/autopilot.rs).
FRAMED_IDS = [0, 4, 11, 20, 21, 22, 23, 37, 38, 39, 40, 41, 43, 44, 45, 47, 51, 66, 69, 73, 75, 76,
              84, 86, 109, 110, 111, 256, 117, 119, 121, 122, 82]
ONLY: set = set()
FLOATS = [float("nan"), float("inf"), float("-inf"), 1e38, -1e38, -0.0, 1e-45]
MAX_SEED = 4096  # bytes of one seed (libFuzzer's -max_len is set from the largest)


# ------------------------------------------------------------------------------------ frames

def crc(data: bytes, extra: int) -> int:
    c = mav.x25crc(data)
    c.accumulate(bytes([extra]))
    return c.crc


def crc_extra(msgid: int) -> int:
    cls = mav.mavlink_map.get(msgid)
    return cls.crc_extra if cls else 0


def frame_v2(msgid: int, payload: bytes, seq: int = 0, sysid: int = GCS_SYS,
             compid: int = GCS_COMP, incompat: int = 0, extra: int | None = None,
             length: int | None = None) -> bytes:
    """A MAVLink 2 frame; `length` overrides the length byte (payload not cut)."""
    n = len(payload) if length is None else length
    hdr = bytes([n & 0xFF, incompat, 0, seq & 0xFF, sysid, compid]) + struct.pack("<I", msgid)[:3]
    c = crc(hdr + payload, crc_extra(msgid) if extra is None else extra)
    out = b"\xfd" + hdr + payload + struct.pack("<H", c)
    if incompat & 1:
        out += bytes([0]) + bytes(range(12))  # link id, timestamp, signature: garbage
    return out


def frame_v1(msgid: int, payload: bytes, seq: int = 0, sysid: int = GCS_SYS,
             compid: int = GCS_COMP) -> bytes:
    hdr = bytes([len(payload), seq & 0xFF, sysid, compid, msgid & 0xFF])
    return b"\xfe" + hdr + payload + struct.pack("<H", crc(hdr + payload, crc_extra(msgid)))


def full_payload(msg) -> bytes:
    """The message's payload with the MAVLink 2 extensions, not cut of trailing zeros."""
    m = mav.MAVLink(None, srcSystem=GCS_SYS, srcComponent=GCS_COMP)
    raw = msg.pack(m, force_mavlink1=False)
    n = raw[1]
    payload = raw[10:10 + n]
    full = struct.calcsize(msg.unpacker.format) if hasattr(msg, "unpacker") else n
    return payload + bytes(max(0, full - n))


def default_args(cls, target=True):
    """Zero/valid arguments for a pymavlink message class, addressed to the autopilot."""
    args = []
    for name, kind, alen in zip(cls.fieldnames, cls.fieldtypes,
                                [cls.array_lengths[cls.ordered_fieldnames.index(f)]
                                 for f in cls.fieldnames]):
        if name == "target_system":
            args.append(AP_SYS if target else 0)
        elif name == "target_component":
            args.append(AP_COMP if target else 0)
        elif kind == "char":
            args.append(b"" if alen else b"\0")
        elif alen:
            args.append([0.0 if kind in ("float", "double") else 0] * alen)
        elif kind in ("float", "double"):
            args.append(0.0)
        else:
            args.append(0)
    return args


def make(cls, **kw):
    args = default_args(cls)
    for k, v in kw.items():
        args[cls.fieldnames.index(k)] = v
    return cls(*args)


def frame_of(msg, seq=0, **kw) -> bytes:
    return frame_v2(msg.get_msgId(), full_payload(msg).rstrip(b"\0") or b"\0", seq, **kw)


def bug_class_frames():
    """(name, datagram) of every bug class, for both MAVLink targets."""
    out = []
    for msgid in HANDLED:
        cls = mav.mavlink_map.get(msgid)
        if cls is None:
            continue
        name = cls.msgname.lower()
        base = full_payload(make(cls))
        # Every float field NaN/Inf/1e38/...: one datagram per value, a frame per field.
        floats = [(f, cls.array_lengths[cls.ordered_fieldnames.index(f)])
                  for f, k in zip(cls.fieldnames, cls.fieldtypes) if k in ("float", "double")]
        if floats:
            for v in FLOATS:
                frames = b""
                for i, (f, alen) in enumerate(floats):
                    frames += frame_of(make(cls, **{f: [v] * alen if alen else v}), seq=i)
                out.append((f"float-{name}-{fmt_float(v)}", frames))
        # Truncated (each cut of the full payload) and zero-extended (past its end) payloads.
        cuts = b"".join(frame_v2(msgid, base[:k], seq=k) for k in range(1, len(base), 3))
        out.append((f"truncated-{name}", cuts))
        out.append((f"zero-extended-{name}", frame_v2(msgid, base + bytes(255 - len(base)))))
        out.append((f"v1-{name}", frame_v1(msgid, base[:len(base)])))
        out.append((f"signed-{name}", frame_v2(msgid, base.rstrip(b"\0") or b"\0", incompat=1)))
        # Length byte longer than the bytes (truncated datagram), wrong flags.
        out.append((f"short-{name}", frame_v2(msgid, base, length=255)[:len(base) + 12]))
        out.append((f"flags-{name}", frame_v2(msgid, base, incompat=0x82)))
    # Unknown message ids (with and without a CRC we could check).
    out.append(("unknown-ids", b"".join(frame_v2(i, b"\x01\x02\x03", seq=i & 0xFF, extra=0)
                                        for i in (2, 9999, 0xFFFFFF, 300, 12000))))
    # PARAM_SET / PARAM_REQUEST_READ with a 16-character param_id (no NUL), index -1 and huge.
    for pname in (b"NAV_CROSS_TRIESX", b"FS_OFFB_TIMEOUT_", b"MIS_CEILINGMIS_C", b"A" * 16):
        for v in (1.0, float("nan"), 1e38):
            out.append((f"param16-{pname.decode()}-{fmt_float(v)}",
                        frame_of(make(mav.MAVLink_param_set_message, param_id=pname,
                                      param_value=v, param_type=9))))
        out.append((f"param16-read-{pname.decode()}",
                    frame_of(make(mav.MAVLink_param_request_read_message, param_id=pname,
                                  param_index=-1))))
    out.append(("param-read-index", b"".join(
        frame_of(make(mav.MAVLink_param_request_read_message, param_id=b"", param_index=i), seq=k)
        for k, i in enumerate((-1, 0, 130, 131, 32767, -32768)))))
    # Huge counts and sequence numbers of the mission protocol, every mission type.
    for mtype in (0, 1, 2, 255):
        frames = b""
        for k, count in enumerate((65535, 65534, 1000, 0, 1)):
            frames += frame_of(make(mav.MAVLink_mission_count_message, count=count,
                                    mission_type=mtype), seq=k)
            frames += frame_of(make(mav.MAVLink_mission_request_int_message, seq=count,
                                    mission_type=mtype), seq=k)
            frames += frame_of(make(mav.MAVLink_mission_item_int_message, seq=count, command=16,
                                    frame=6, mission_type=mtype), seq=k)
            frames += frame_of(make(mav.MAVLink_mission_write_partial_list_message,
                                    start_index=min(count, 32767), end_index=-1,
                                    mission_type=mtype))
        out.append((f"mission-huge-{mtype}", frames))
    # Commands with edge values in every parameter.
    for cmd in (400, 176, 22, 21, 20, 300, 192, 178, 179, 224, 511, 512, 520, 420, 65535):
        frames = b""
        for k, v in enumerate(FLOATS):
            frames += frame_of(make(mav.MAVLink_command_long_message, command=cmd,
                                    **{f"param{i}": v for i in range(1, 8)}), seq=k)
            frames += frame_of(make(mav.MAVLink_command_int_message, command=cmd, frame=6,
                                    x=2**31 - 1, y=-2**31, z=v, param1=v, param2=v), seq=k)
        out.append((f"command-{cmd}", frames))
    return out


def fmt_float(v: float) -> str:
    return "nan" if math.isnan(v) else ("neg" if math.copysign(1, v) < 0 else "") + (
        "inf" if math.isinf(v) else ("%g" % abs(v)))


# ------------------------------------------------------------------------------------ tlogs

def tlog_frames(path: Path):
    """(t_us, frame bytes) of a pymavlink tlog."""
    data = path.read_bytes()
    i = 0
    while i + 10 <= len(data):
        t = struct.unpack(">Q", data[i:i + 8])[0]
        stx, n = data[i + 8], data[i + 9]
        size = {0xFD: 12 + n + (13 if data[i + 10] & 1 else 0), 0xFE: 8 + n}.get(stx)
        if size is None:
            break
        yield t, data[i + 8:i + 8 + size]
        i += 8 + size


def sysid_of(f: bytes) -> int:
    return f[5] if f[0] == 0xFD else f[3]


# --------------------------------------------------------------------- autopilot record format

def rec_datagram(d: bytes, peer: int = 0) -> bytes:
    return bytes([(peer % 3) << 2 | 0]) + struct.pack("<H", len(d)) + d


def rec_framed(msg, peer: int = 0) -> bytes:
    """A framed record: the harness frames (and, while signing is on, signs) the message."""
    body = bytes([FRAMED_IDS.index(msg.get_msgId())]) + (full_payload(msg).rstrip(b"\0") or b"\0")
    return bytes([0x80 | (peer % 3) << 2 | 0]) + struct.pack("<H", len(body)) + body


def rec_steps(n: int) -> bytes:
    out = b""
    while n > 0:
        k = min(n, 16)
        out += bytes([(k - 1) << 2 | 1])
        n -= k
    return out


def rec_feedback(k: int) -> bytes:
    return bytes([(k % 8) << 2 | 2]) + (b"\x08\xf8\xf4" if k % 8 == 7 else b"")


REC_DOWNLOAD = bytes([0 << 2 | 3])


def rec_jump(exp: int) -> bytes:
    return bytes([(exp % 16) << 4 | 1 << 2 | 3])


def autopilot_seed(start: int, datagrams, steps_between=2, download=True) -> bytes:
    out = bytes([start])
    for k, d in enumerate(datagrams):
        out += rec_datagram(d, k % 3 if k % 7 == 6 else 0) + rec_steps(steps_between)
    return out + (REC_DOWNLOAD if download else b"")


def gcs_sessions(tlogs):
    """Sequences of the ground station's frames in the tlogs, with their time stepping."""
    sessions = []
    for path in tlogs:
        rec = b""
        last_t = None
        for t, f in tlog_frames(path):
            if sysid_of(f) != GCS_SYS:
                continue
            if last_t is not None:
                gap = (t - last_t) // 10_000
                rec += rec_steps(gap) if gap <= 64 else rec_jump(min(15, (gap * 10).bit_length() - 1))
            last_t = t
            rec += rec_datagram(f)
            if len(rec) > MAX_SEED - 64:
                sessions.append((path.stem, rec))
                rec = b""
        if rec:
            sessions.append((path.stem, rec))
    return sessions


def vehicle_chunks(tlogs, size=1024):
    """The vehicle's own frames of the tlogs, `size` bytes a datagram (the parser's food)."""
    out = []
    for path in tlogs:
        buf = b""
        for _, f in tlog_frames(path):
            buf += f
            if len(buf) >= size:
                out.append((path.stem, buf))
                buf = b""
                if len(out) % 40 == 0:
                    break
    return out[:40]


# ------------------------------------------------------------------------------ text targets

NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.])")
BAD_NUMBERS = ["nan", "inf", "-inf", "1e38", "-1e308", "1e400", "-0.0", "9223372036854775807",
               "-9223372036854775808", "0x7fffffff", "true", '"1"', "[1, 2]", "{}", "1__0", ""]


def number_variants(text: str, per_value: int = 1, values=BAD_NUMBERS):
    """`text` with a few of its numbers replaced by each bad value (deterministic picks)."""
    spots = list(NUMBER.finditer(text))
    out = []
    if not spots:
        return out
    for vi, bad in enumerate(values):
        for j in range(per_value):
            m = spots[(vi * 7 + j * 13) % len(spots)]
            out.append((f"{vi}-{j}", text[:m.start()] + bad + text[m.end():]))
    return out


def cuts(text: str, n: int = 6):
    """`text` cut at a few places (a file written half), and cut mid-number."""
    out = [(f"cut{k}", text[: len(text) * k // n]) for k in range(1, n)]
    spots = list(NUMBER.finditer(text))
    for j, m in enumerate(spots[:: max(1, len(spots) // 4)][:4]):
        mid = m.start() + max(1, (m.end() - m.start()) // 2)
        out.append((f"midnum{j}", text[:mid]))
    return out


def seal(body: str) -> str:
    """`body` with the end line of a persisted parameter store (sitl/src/sim/param_store.rs)."""
    h = 0xCBF29CE484222325
    for b in body.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return "%s# end of store, fnv1a64 %016x\n" % (body, h)


def param_names():
    import subprocess
    sitl = ROOT / "target" / "release" / "sitl"
    cmd = [str(sitl)] if sitl.exists() else ["cargo", "run", "-q", "--release", "-p", "sitl", "--"]
    import json
    table = json.loads(subprocess.check_output(cmd + ["param-table", "--format", "json"], cwd=ROOT))
    return [(p["name"], p["group"], p["default"], p["min"], p["max"]) for p in table["params"]]


# -------------------------------------------------------------------------------- writing

def write_corpus(target: str, seeds):
    if ONLY and target not in ONLY:
        return
    d = FUZZ / "corpus" / target
    d.mkdir(parents=True, exist_ok=True)
    for old in d.iterdir():
        if not old.name.startswith("regress-"):
            old.unlink()
    seen = set()
    for name, data in seeds:
        if isinstance(data, str):
            data = data.encode()
        data = data[:MAX_SEED]
        h = hashlib.sha1(data).hexdigest()
        if h in seen:
            continue
        seen.add(h)
        safe = re.sub(r"[^A-Za-z0-9_.-]", "_", name)[:60]
        (d / f"{safe}-{h[:8]}").write_bytes(data)
    print(f"{target}: {len(seen)} seeds")


def write_dict(target: str, tokens):
    if ONLY and target not in ONLY:
        return
    d = FUZZ / "dict"
    d.mkdir(exist_ok=True)
    lines = []
    for t in dict.fromkeys(t for t in tokens if t):
        esc = "".join(c if 32 <= ord(c) < 127 and c not in '"\\' else "\\x%02x" % ord(c)
                      for c in t)
        lines.append(f'"{esc}"')
    (d / f"{target}.dict").write_text("\n".join(lines) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tlog", type=Path, action="append", default=[],
                    help="pymavlink .tlog to take real frames from (repeatable)")
    ap.add_argument("--only", action="append", default=[],
                    help="rewrite only this target's corpus and dictionary (repeatable)")
    args = ap.parse_args(argv)
    ONLY.update(args.only)

    bugs = bug_class_frames()
    chunks = vehicle_chunks(args.tlog)
    sessions = gcs_sessions(args.tlog)

    # frame_parser: every bug-class datagram, the vehicle's and the GCS's real frames, a raw
    # tlog piece (timestamps are garbage to the parser).
    fp = list(bugs)
    fp += [(f"tlog-{n}", c) for n, c in chunks]
    for path in args.tlog:
        fp.append((f"tlog-raw-{path.stem}", path.read_bytes()[:2048]))
    write_corpus("frame_parser", fp)
    write_dict("frame_parser", ["\xfd", "\xfe", "\xfd\x00\x00\x00", "\xfd\x01"])

    # autopilot: the bug classes from each start state with steps and a download check; the
    # ground station's sessions of the tlogs; a mission upload then a download; feedback moves.
    apc = []
    for k, (n, d) in enumerate(bugs):
        apc.append((f"{n}-s{k % 3}", autopilot_seed(k % 3, [d])))
    for n, rec in sessions:
        for start in (0, 1):
            apc.append((f"tlog-{n}-s{start}", bytes([start]) + rec + REC_DOWNLOAD))
    upload = [frame_of(make(mav.MAVLink_mission_count_message, count=3), seq=0)]
    for s in range(3):
        upload.append(frame_of(make(mav.MAVLink_mission_item_int_message, seq=s,
                                    command=(22, 16, 16)[s], frame=6, x=388670100 + s * 10,
                                    y=1215310100, z=(2.5, 3.0, -2.0)[s], autocontinue=1),
                               seq=s + 1))
    start_mission = frame_of(make(mav.MAVLink_command_long_message, command=300), seq=9)
    for start in range(3):
        apc.append((f"upload-s{start}", autopilot_seed(start, upload + [start_mission])))
    moves = bytes([1])
    for k in range(8):
        moves += rec_feedback(k) + rec_steps(50) + rec_jump(k * 2)
    apc.append(("feedback-moves", moves + REC_DOWNLOAD))
    # Framed records (good CRCs under mutation): signing on, then signed commands, a signed
    # mission, fence and rally upload, FTP, and signing off again; the same unsigned.
    key = bytes(range(7, 39))
    sign_on = make(mav.MAVLink_setup_signing_message, target_system=1, target_component=1,
                   secret_key=key, initial_timestamp=0)
    sign_off = make(mav.MAVLink_setup_signing_message, target_system=1, target_component=1,
                    secret_key=bytes(32), initial_timestamp=0)
    cmd = lambda c, *p: make(mav.MAVLink_command_long_message, target_system=1,  # noqa: E731
                             target_component=1, command=c,
                             **{f"param{i + 1}": v for i, v in enumerate(p)})
    def plan_upload(mtype, items):
        recs = [rec_framed(make(mav.MAVLink_mission_count_message, target_system=1,
                                target_component=1, count=len(items), mission_type=mtype))]
        for s_, (c, fr, p1, x, y, z) in enumerate(items):
            recs.append(rec_steps(1) + rec_framed(make(
                mav.MAVLink_mission_item_int_message, target_system=1, target_component=1,
                seq=s_, command=c, frame=fr, param1=p1, x=x, y=y, z=z, autocontinue=1,
                mission_type=mtype)))
        return b"".join(recs) + rec_steps(2)
    lat, lon = 388670000, 1215310000
    fence = plan_upload(1, [(5003, 5, 30.0, lat, lon, 0.0)])
    poly = plan_upload(1, [(5001, 5, 4.0, lat + dy, lon + dx, 0.0)
                           for dy, dx in ((300, 300), (300, -300), (-300, -300), (-300, 300))])
    rally = plan_upload(2, [(5100, 6, 0.0, lat + 100, lon, 2.0), (5100, 6, 0.0, lat, lon + 90, -1.0)])
    mission = plan_upload(0, [(22, 6, 0.0, lat, lon, 2.5), (16, 6, 0.0, lat + 50, lon, 2.5),
                              (16, 6, 0.0, lat + 50, lon, -1.5), (21, 6, 0.0, lat + 50, lon, 0.0)])
    ftp_open = bytearray(251)
    ftp_open[3] = 4  # OpenFileRO
    path = b"@PARAM/param.pck"
    ftp_open[4] = len(path)
    ftp_open[12:12 + len(path)] = path
    ftp_read = bytearray(251)
    ftp_read[0], ftp_read[3], ftp_read[4] = 1, 15, 239  # BurstReadFile session 0
    ftp = b"".join(rec_framed(make(mav.MAVLink_file_transfer_protocol_message, target_network=0,
                                   target_system=1, target_component=1, payload=bytes(p_)))
                   + rec_steps(2) for p_ in (ftp_open, ftp_read))
    arm = rec_framed(cmd(400, 1.0)) + rec_steps(5)
    takeoff = rec_framed(cmd(22, 0, 0, 0, float("nan"), float("nan"), float("nan"), 2.5))
    start = rec_framed(cmd(300, 0, 3)) + rec_steps(16) * 8
    for start_state in range(3):
        body = fence + poly + rally + mission + ftp + start
        apc.append((f"framed-plans-s{start_state}", bytes([start_state]) + body + REC_DOWNLOAD))
        apc.append((f"framed-signed-s{start_state}", bytes([start_state]) + rec_framed(sign_on)
                    + rec_steps(2) + fence + rally + mission + ftp + arm + takeoff
                    + rec_steps(16) * 4 + rec_framed(sign_off) + rec_steps(2) + REC_DOWNLOAD))
    apc.append(("framed-arm-takeoff", bytes([0]) + arm + takeoff + rec_steps(16) * 10 + REC_DOWNLOAD))
    # Issue 18 (PX4 interfaces): a zero-radius fence circle, GPS failure and restore, the IMU
    # streams, calibration (gyro, level, refused ones), log list / data / end / erase.
    zero_circle = plan_upload(1, [(5001, 5, 4.0, lat + dy, lon + dx, 0.0)
                                  for dy, dx in ((300, 300), (300, -300), (-300, -300), (-300, 300))]
                              + [(5003, 5, 0.0, lat, lon, 0.0)])
    gps = (rec_framed(cmd(420, 7.0, 1.0, 0.0)) + rec_steps(16) * 4
           + rec_framed(cmd(420, 7.0, 0.0, 0.0)) + rec_steps(4)
           + rec_framed(cmd(420, 0.0, 1.0, 0.0)) + rec_framed(cmd(420, 7.0, 3.0, 0.0)))
    imu = b"".join(rec_framed(cmd(511, float(i), 20000.0)) for i in (105, 26, 27)) + rec_steps(8)
    cal = b"".join(rec_framed(cmd(241, *p_)) + rec_steps(1) for p_ in (
        (1.0, 0, 0, 0, 0, 0, 0), (0, 0, 0, 0, 2.0, 0, 0), (0, 1.0, 0, 0, 0, 0, 0),
        (0, 0, 0, 0, 1.0, 0, 0), (1.0, 0, 0, 0, 2.0, 0, 0), (float("nan"),) * 7,
        (1e-45, 0, 0, 0, 0, 0, 0)))
    logs = (rec_framed(make(mav.MAVLink_log_request_list_message, target_system=1,
                            target_component=1, start=0, end=0xFFFF)) + rec_steps(2)
            + rec_framed(make(mav.MAVLink_log_request_data_message, target_system=1,
                              target_component=1, id=0, ofs=0, count=0xFFFFFFFF)) + rec_steps(4)
            + rec_framed(make(mav.MAVLink_log_request_data_message, target_system=1,
                              target_component=1, id=7, ofs=0xFFFFFF00, count=90)) + rec_steps(1)
            + rec_framed(make(mav.MAVLink_log_request_end_message, target_system=1,
                              target_component=1))
            + rec_framed(make(mav.MAVLink_log_erase_message, target_system=1, target_component=1))
            + rec_steps(2))
    for start_state in range(3):
        apc.append((f"framed-px4-interfaces-s{start_state}", bytes([start_state]) + zero_circle
                    + gps + imu + cal + logs + rec_steps(16) * 4 + REC_DOWNLOAD))
    write_corpus("autopilot", apc)
    write_dict("autopilot", ["\x00\x0c\x00\xfd", "\x01", "\x05", "\x03", "\xfd", "\x00\x00\x00"])

    names = param_names()
    persisted = [n for n, g, *_ in names if g != "sim"]

    # vehicle_toml: the bundled file, overlays, --set lines, and their bad variants.
    chen = (ROOT / "params" / "chen2019.toml").read_text()
    sections = re.split(r"(?m)^(?=\[)", chen)
    vt = [("chen2019", chen)]
    vt += [(f"section{k}", s) for k, s in enumerate(sections) if s.strip()]
    vt += [(f"bad{n}", t) for n, t in number_variants(chen, values=BAD_NUMBERS[:8])]
    vt += [(f"cut{n}", t) for n, t in cuts(chen, 3)]
    vt += [("set-mass", "vehicle.mass_kg=1.3"), ("set-nan", "rotor.omega_max_rad_s=nan"),
           ("set-inf", "integration.dt_s=inf"), ("set-table", "vehicle={}"),
           ("set-deep", "a.b.c.d.e=1"), ("set-unknown", "vehicle.wings=2"),
           ("set-empty", "="), ("dup", "[vehicle]\nmass_kg = 1\nmass_kg = 2\n")]
    # The first byte picks the use: 0 complete file, 1 overlay, 2 --set lines.
    vt = [(n, bytes([0 if n in ("chen2019",) or n.startswith(("bad", "cut")) else
                     2 if n.startswith("set-") else 1]) + t.encode()) for n, t in vt]
    vt += [(f"overlay-{n}", b"\x01" + t[1:]) for n, t in vt if n.startswith("bad")][:4]
    write_corpus("vehicle_toml", vt)
    keys = sorted(set(re.findall(r"(?m)^(\w+)\s*=", chen)) | set(re.findall(r"(?m)^\[(\w+)\]", chen)))
    write_dict("vehicle_toml", keys + [f"[{k}]" for k in keys] + BAD_NUMBERS + ["=", ".", "\n"])

    # param_store_toml: a rendered store, bad values, damaged files, foreign and SIM_* entries.
    pick = persisted[::9]
    store = "# Parameters changed from their defaults.\n" + "".join(
        f"{n} = {d!r}\n" for n, g, d, lo, hi in names if n in pick)
    ps = [("store", store), ("empty", ""), ("one", f"{persisted[0]} = 1\n"),
          ("foreign", store + "\n# Not parameters of this firmware; kept as found.\nOLD_PARAM = 3\n"
           "[table]\nx = 1\n"),
          ("sim", "SIM_WIND_N = 2.0\nSIM_LINK_OUT = 5\n"),
          ("dup", f"{persisted[0]} = 1\n{persisted[0]} = 2\n"),
          ("edge", "".join(f"{n} = {v}\n" for (n, g, d, lo, hi), v in
                           zip([x for x in names if x[1] != "sim"], [
                               "nan", "inf", "-inf", "1e38", "1.0000001", "2147483648", "-0.0",
                               "true", "false", '"5"', "[1]", "1e-45", "16777217"])))]
    for n, g, d, lo, hi in names[::11]:
        ps.append((f"range-{n}", f"{n} = {lo}\n{n}X = {hi}\n"))
        ps.append((f"max-{n}", f"{n} = {hi}\n"))
    ps += [(f"bad{n}", t) for n, t in number_variants(store, 1)]
    ps += [(f"cut{n}", t) for n, t in cuts(store)]
    # The target's first byte picks the files (fuzz_targets/param_store_toml.rs): 1, 3 seal the
    # text, 2 puts it sealed beside a damaged store; 0 takes it as it is, so whole stores and
    # their damaged copies (cut, a changed bit, an empty file) go in as they are.
    whole = [(n, seal(t)) for n, t in ps[:3]]
    damaged = [("empty", ""), ("cut", whole[0][1][:-9]), ("bit", whole[0][1].replace("=", "<", 1)),
               ("nl", whole[0][1].rstrip("\n")), ("dup-end", whole[0][1] + whole[0][1])]
    ps = ([(f"m1-{n}", "\x01" + t) for n, t in ps] + [(f"m2-{n}", "\x02" + t) for n, t in ps[:6]]
          + [(f"m3-{n}", "\x03" + t) for n, t in ps[:3]]
          + [(f"m0-{n}", "\x00" + t) for n, t in whole + damaged])
    write_corpus("param_store_toml", ps)
    write_dict("param_store_toml", [n for n, *_ in names] + BAD_NUMBERS + [" = ", "\n", "#"])

    # scenario_toml: the bundled scenarios and their bad variants.
    sc = []
    for f in sorted((ROOT / "params" / "scenarios").glob("*.toml")):
        t = f.read_text()
        sc.append((f.stem, t))
        sc += [(f"{f.stem}-bad{n}", v) for n, v in number_variants(t, values=BAD_NUMBERS[:8])]
        sc += [(f"{f.stem}-{n}", v) for n, v in cuts(t, 3)]
    write_corpus("scenario_toml", sc)
    sk = set()
    for f in (ROOT / "params" / "scenarios").glob("*.toml"):
        t = f.read_text()
        sk |= set(re.findall(r"(?m)^(\w+)\s*=", t)) | set(re.findall(r"(?m)^\[([\w.]+)\]", t))
    write_dict("scenario_toml", sorted(sk) + ['"step"', '"sine"', '"legs"', "[params]",
                                              "[plant]", "[start]", "[trajectory]"]
               + [n for n, *_ in names[::3]] + BAD_NUMBERS)

    # controller_toml: the bundled file, a vehicle and a SIM_* key, bad values.
    ctl = (ROOT / "params" / "controller.toml").read_text()
    ct = [("controller", ctl), ("vehicle-key", "VEH_MASS = 1.2\n"),
          ("sim-key", "SIM_WIND_N = 1\n"), ("empty", "")]
    ct += [(f"bad{n}", t) for n, t in number_variants(ctl, values=BAD_NUMBERS[:8])]
    ct += [(f"cut{n}", t) for n, t in cuts(ctl, 3)]
    write_corpus("controller_toml", ct)
    write_dict("controller_toml", [n for n, g, *_ in names if g in ("control", "nav")]
               + BAD_NUMBERS + [" = "])

    # replay_csv: the demo inputs and their bad variants.
    demo = (ROOT / "params" / "demo" / "hover-then-dive.csv").read_text()
    rc = [("demo", demo), ("crlf", demo.replace("\n", "\r\n")),
          ("reordered", "arm,omega4,omega3,omega2,omega1,t,extra\n0,1,1,1,1,0,x\n"),
          ("header-only", "t,omega1,omega2,omega3,omega4,arm\n"),
          ("dup-column", "t,t,omega1,omega2,omega3,omega4,arm\n0,0,0,0,0,0,0\n"),
          ("decreasing", "t,omega1,omega2,omega3,omega4,arm\n1,0,0,0,0,0\n0,0,0,0,0,0\n"),
          ("short-row", "t,omega1,omega2,omega3,omega4,arm\n0,0,0\n"),
          ("huge-t", "t,omega1,omega2,omega3,omega4,arm\n0,0,0,0,0,0\n1e308,0,0,0,0,3.14159\n"),
          ("empty", "")]
    rc += [(f"bad{n}", t) for n, t in number_variants(demo, 1)]
    rc += [(f"cut{n}", t) for n, t in cuts(demo, 3)]
    write_corpus("replay_csv", rc)
    write_dict("replay_csv", ["t", "omega1", "omega2", "omega3", "omega4", "arm", ",", "\n", "\r\n",
                              "nan", "inf", "-inf", "1e308", "-0", "3.14159265358979"])

    # plan_reader: the bundled .plan, small plans of every shape the reader meets, bad values.
    cs = (ROOT / "gcs-scripts" / "cross_surface.plan").read_text()
    bad_json = ["NaN", "Infinity", "-Infinity", "1e38", "1e400", "-1", "65536", "2147483648",
                "null", '"x"', "[]", "{}", "true", "1.5"]
    item = ('{"type": "SimpleItem", "command": %s, "frame": %s, "doJumpId": %s, '
            '"autoContinue": %s, "params": [%s]}')
    small = lambda items: ('{"fileType": "Plan", "version": 1, "mission": {"version": 2, '  # noqa: E731
                           '"items": [%s]}}' % ", ".join(items))
    pr = [("cross_surface", cs), ("empty", ""), ("not-json", "{"), ("list", "[]"),
          ("no-items", '{"fileType": "Plan", "mission": {}}'),
          ("other-type", '{"fileType": "Mission"}'),
          ("complex", small(['{"type": "ComplexItem", "complexItemType": "survey"}'])),
          ("jump", small([item % (16, 3, 1, "true", "0, 0, 0, null, 38.8, 121.5, 2"),
                          item % (177, 2, 2, "false", "1, 3, 0, 0, 0, 0, 0")])),
          ("jump-unknown", small([item % (177, 2, 1, "true", "9, 3")])),
          ("no-params", small(['{"type": "SimpleItem", "command": 20}'])),
          ("items-not-list", '{"fileType": "Plan", "mission": {"items": 3}}'),
          ("mission-not-dict", '{"fileType": "Plan", "mission": []}')]
    for k, bad in enumerate(bad_json):
        pr.append((f"command-{k}", small([item % (bad, 3, 1, "true", "0, 0, 0, 0, 38.8, 121.5, 2")])))
        pr.append((f"frame-{k}", small([item % (16, bad, 1, "true", "0, 0, 0, 0, 38.8, 121.5, 2")])))
        pr.append((f"param-{k}", small([item % (16, 3, 1, "true", f"{bad}, 0, 0, {bad}, {bad}, 121.5, {bad}")])))
        pr.append((f"jumpid-{k}", small([item % (177, 2, bad, "true", f"{bad}, 1")])))
    pr += [(f"cut{n}", t) for n, t in cuts(cs, 4)]
    # The real plans of tests/data (surveys, corridor and structure scans, geofence, rally,
    # legacy items, null altitudes), each also with bad numbers; fence and rally shapes.
    for f in sorted((ROOT / "tests" / "data").glob("*.plan")):
        t = f.read_text()
        pr.append((f.stem, t))
        pr += [(f"{f.stem}-bad{n}", v) for n, v in number_variants(t, values=bad_json[:6])]
    sections = lambda rest: small([item % (16, 3, 1, "true", "0, 0, 0, null, 38.8, 121.5, 2")])[:-1] + rest + "}"  # noqa: E731
    pr += [("fence-v2", sections(', "geoFence": {"version": 2, "polygons": [{"inclusion": true, '
                                 '"polygon": [[38.8, 121.5], [38.9, 121.5], [38.9, 121.6]]}], '
                                 '"circles": [{"inclusion": false, "circle": {"center": [38.8, 121.5], '
                                 '"radius": 20}}]}')),
           ("fence-v1", sections(', "geoFence": {"version": 1, "polygon": [[38.8, 121.5], [38.9, 121.5], '
                                 '[38.9, 121.6]]}')),
           ("rally", sections(', "rallyPoints": {"version": 2, "points": [[38.8, 121.5, 2], '
                              '[38.8, 121.5, -1]]}')),
           ("scan-layers", sections('').replace('"items": [', '"items": [{"type": "ComplexItem", '
                                                '"complexItemType": "StructureScan", "version": 3, '
                                                '"polygon": [[38.8, 121.5], [38.8001, 121.5], '
                                                '[38.8001, 121.5001]], "CameraCalc": '
                                                '{"DistanceToSurface": 5, "AdjustedFootprintFrontal": 2, '
                                                '"AdjustedFootprintSide": 2}, "Layers": 1e9, '
                                                '"EntranceAltitude": 10, "ScanBottomAlt": 2, '
                                                '"StructureHeight": 10, "GimbalPitch": 0, '
                                                '"StartFromTop": true}, '))]
    write_corpus("plan_reader", pr)
    write_dict("plan_reader", ['"fileType"', '"Plan"', '"mission"', '"items"', '"type"',
                               '"SimpleItem"', '"ComplexItem"', '"command"', '"frame"',
                               '"params"', '"doJumpId"', '"autoContinue"', '"plannedHomePosition"',
                               '"version"', '"coordinate"', '"complexItemType"', '"survey"',
                               '"CorridorScan"', '"StructureScan"', '"TransectStyleComplexItem"',
                               '"Items"', '"Layers"', '"CameraCalc"', '"polygon"', '"geoFence"',
                               '"polygons"', '"circles"', '"circle"', '"center"', '"radius"',
                               '"inclusion"', '"rallyPoints"', '"points"', '"breachReturn"',
                               "null", "true", "false", "NaN", "Infinity", "-Infinity", "1e400",
                               "{", "}", "[", "]", ":", ","])

    # campaign_toml: the bundled campaigns and variants of every distribution form, bad values,
    # cut files; some with their base inline after a line %% (the target reads either).
    camp = []
    cdir = ROOT / "params" / "campaigns"
    for f in sorted(cdir.glob("*.toml")):
        t = f.read_text()
        camp.append((f.stem, t))
        camp += [(f"{f.stem}-bad{n}", v) for n, v in number_variants(t, 2, values=BAD_NUMBERS)]
        camp += [(f"{f.stem}-{n}", v) for n, v in cuts(t, 4)]
    head = 'scenario = "water-step"\nruns = 20\nseed = 7\n'
    forms = [
        '"vehicle.mass_kg" = { uniform = [1.1, 1.3] }',
        '"vehicle.mass_kg" = { normal = [1.2, 0.5] }',
        '"vehicle.mass_kg" = { normal = [1.2, 0.5], truncate = [0.5, 2.0] }',
        '"vehicle.mass_kg" = { uniform = [-0.5, 0.5], relative = true }',
        '"vehicle.mass_kg" = { choice = [1.0, 1.2, 1.4] }',
        '"vehicle.mass_kg" = 1.25',
        '"vehicle.mass_kg" = { uniform = [1.3, 1.1] }',
        '"vehicle.mass_kg" = { uniform = [-5.0, 5.0] }',
        '"vehicle.mass_kg" = { normal = [0.0, 1e308] }',
        '"environment.current_enu_m_s" = { speed = 0.2, toward_deg = { uniform = [0.0, 360.0] } }',
        '"environment.current_enu_m_s" = { uniform = [[-0.1, 0.1], [-0.1, 0.1], [0.0, 0.0]] }',
        '"environment.current_enu_m_s" = [0.1, 0.0, 0.0]',
        '[plant.vehicle]\nmass_kg = { uniform = [1.1, 1.3] }',
        '"rotor.n_rotors" = { integer = [2, 6] }',
    ]
    for k, form in enumerate(forms):
        camp.append((f"plant-{k}", head + "[plant]\n" + form + "\n"))
    params = ['"SMC_WZ_LAM" = { uniform = [3.0, 5.0] }', '"SMC_WZ_LAM" = { uniform = [-1.0, 1e9] }',
              '"NAV_ACC_RAD" = { choice = [0.1, 0.5] }', '"NO_SUCH" = 1.0',
              '"VEH_MASS" = { normal = [1.2, 0.1] }']
    for k, form in enumerate(params):
        camp.append((f"params-{k}", head + "[params]\n" + form + "\n"))
    starts = ['position_enu_m = { uniform = [[-1.0, 1.0], [-1.0, 1.0], [-2.0, -1.0]] }',
              'euler_rad = { normal = [[0.0, 0.1], [0.0, 0.1], [0.0, 0.1]] }',
              'position_enu_m = [nan, 0.0, 0.0]']
    for k, form in enumerate(starts):
        camp.append((f"start-{k}", head + "[start]\n" + form + "\n"))
    camp += [("runs-0", head.replace("20", "0")), ("runs-huge", head.replace("20", "10000001")),
             ("two-bases", head + 'plan = "x.plan"\n'), ("no-base", "runs = 3\n"),
             ("metrics", head + "[metrics]\nhold_capture_m = 0.3\n"),
             ("unknown-key", head + "colour = 1\n")]
    plan_text = (ROOT / "gcs-scripts" / "cross_surface.plan").read_text()
    mission = (cdir / "mission-dispersed.toml").read_text()
    camp.append(("inline-plan", mission + "\n%%\n" + plan_text))
    camp.append(("inline-plan-bad", mission + "\n%%\n" + plan_text.replace("2.5", "1e400", 1)))
    wp = 'waypoints = "w.txt"\nruns = 5\nseed = 1\n'
    camp.append(("inline-waypoints", wp + "\n%%\n0 0 2.5\n5 0 2.5\n5 0 -1.5\n"))
    camp.append(("inline-waypoints-bad", wp + "\n%%\n0 0 nan\n5 inf 2.5\n"))
    for f in sorted((ROOT / "params" / "scenarios").glob("*.toml"))[:3]:
        camp.append((f"inline-{f.stem}", head + "\n%%\n" + f.read_text()))
    write_corpus("campaign_toml", camp)
    ck = set()
    for f in cdir.glob("*.toml"):
        t = f.read_text()
        ck |= set(re.findall(r'(?m)^"?([\w.]+)"?\s*=', t)) | set(re.findall(r"(?m)^\[([\w.]+)\]", t))
    write_dict("campaign_toml", sorted(ck) + [
        "scenario", "plan", "waypoints", "runs", "seed", "firmware_model", "time_limit_s",
        "log_rate_hz", "max_tilt_deg", "final_error_m", "hold_capture_m", "[plant]", "[params]",
        "[start]", "[metrics]", "uniform", "normal", "truncate", "relative", "choice", "integer",
        "speed", "toward_deg", "position_enu_m", "euler_rad", '"nominal"', '"dispersed"',
        "\n%%\n", "{", "}", "[", "]", " = "] + [n for n, *_ in names[::3]] + BAD_NUMBERS)


if __name__ == "__main__":
    sys.exit(main())
