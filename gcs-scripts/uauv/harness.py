"""Flight-test harness: start the real `sitl run` binary, talk to it over real UDP, wait for things
in SIMULATED time (like ArduPilot's autotest), and keep the logs when something goes wrong.

    from uauv.harness import Sitl
    with Sitl(speedup=10) as sitl:
        v = sitl.connect()              # a Vehicle: pymavlink connection + state + waits
        v.arm()
        v.takeoff(3.0)
        v.wait_altitude(2.7, 3.3, timeout_s=30)

Every wait counts the vehicle's own clock (time_boot_ms of its telemetry), so a test means the
same thing at any --speedup. A wait that times out raises WaitTimeout saying what it saw instead.
A vehicle that stops sending altogether (crashed or hung process) raises VehicleSilent after
`silence_wall_s` wall seconds: that guard is about a dead process, not about speed.
"""

from __future__ import annotations

import atexit
import errno
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Deque, Dict, Iterable, List, Optional, Sequence, Tuple

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from . import mission as missionlib  # noqa: E402
from . import modes  # noqa: E402
from . import params as paramlib  # noqa: E402

mavlink = mavutil.mavlink

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_BINARY = REPO_ROOT / "target" / "release" / "sitl"

# Thickness of the paper's transition layer eps (eq. (20)): |h| <= eps is "surface".
SURFACE_BAND_M = 0.25

# The firmware announces each Figure 5 transition as "Mode AIR -> ENTRY_DECEL: target below".
_MEDIUM_RX = re.compile(r"Mode\s+[A-Z_]+\s*->\s*([A-Z_]+)")

_FIRMWARE_MEDIA = {"air": {"AIR", "EXIT_ACCEL"}, "water": {"WATER", "ENTRY_DIVE"}, "surface": None}

GCS_SYSID = 255
GCS_COMPID = mavlink.MAV_COMP_ID_MISSIONPLANNER


def sitl_binary() -> Path:
    """The `sitl` binary: $UAUV_SITL_BIN, else where `cargo build --release` puts it
    ($CARGO_TARGET_DIR/release/sitl if that is set, else <repo>/target/release/sitl)."""
    if "UAUV_SITL_BIN" in os.environ:
        return Path(os.environ["UAUV_SITL_BIN"])
    target_dir = os.environ.get("CARGO_TARGET_DIR")
    if target_dir:
        return (REPO_ROOT / target_dir / "release" / "sitl").resolve()
    return DEFAULT_BINARY


def default_speedup() -> float:
    """$UAUV_SPEEDUP, else 10."""
    return float(os.environ.get("UAUV_SPEEDUP", "10"))


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that was free a moment ago (for the MAVSDK side, which binds it itself)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class HarnessError(AssertionError):
    """Base of the harness's failures (an AssertionError so pytest reports it as a test failure)."""


class WaitTimeout(HarnessError):
    """A wait did not see its condition within its simulated-time timeout."""


class VehicleSilent(HarnessError):
    """No MAVLink from the vehicle for a long wall-clock time: the SITL died or hung."""


class CommandFailed(HarnessError):
    """A COMMAND_LONG/INT was not accepted (or not answered)."""


class SeveralVehicles(HarnessError):
    """Several vehicles answer on the connection and no system id was chosen."""


class SigningTrouble(HarnessError):
    """The vehicle signs its frames and drops ours (no key, or another key)."""


# How to start the vehicle, for the messages that wait for it.
START_HINT = "start the SITL with ./scripts/sitl.sh (from the repository; --instance N for vehicle N)"


def signing_key(key_file: Optional[str] = None, passphrase: Optional[str] = None) -> Optional[bytes]:
    """The 32-byte MAVLink signing key: from a file of 64 hex digits (what `sitl run
    --signing-key-file` reads) or a passphrase hashed with SHA-256 (as MAVProxy's `signing setup
    PASSPHRASE` does). None when neither is given."""
    import hashlib

    if key_file is not None and passphrase is not None:
        raise HarnessError("give the signing key as a file or a passphrase, not both")
    if passphrase is not None:
        return hashlib.sha256(passphrase.encode("utf-8")).digest()
    if key_file is None:
        return None
    try:
        text = Path(key_file).read_text().strip()
    except OSError as e:
        raise HarnessError("cannot read the signing key file %s: %s" % (key_file, e.strerror))
    if not re.fullmatch(r"[0-9a-fA-F]{64}", text):
        # Never quote the file: it may hold a secret in the wrong format.
        raise HarnessError("signing key file %s: expected 64 hex digits (e.g. printf %%s PASSPHRASE "
                           "| sha256sum | cut -c1-64)" % key_file)
    return bytes.fromhex(text)


def firmware_version(v: int) -> str:
    """AUTOPILOT_VERSION.flight_sw_version as major.minor.patch and its FIRMWARE_VERSION_TYPE."""
    kind = {0: "dev", 64: "alpha", 128: "beta", 192: "rc", 255: "official"}.get(v & 0xFF, "type %d" % (v & 0xFF))
    return "%d.%d.%d %s" % (v >> 24, (v >> 16) & 0xFF, (v >> 8) & 0xFF, kind)


def result_name(result: int) -> str:
    e = mavlink.enums["MAV_RESULT"].get(result)
    return e.name if e is not None else "MAV_RESULT(%s)" % result


def command_name(cmd: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(cmd)
    return e.name if e is not None else "MAV_CMD(%s)" % cmd


# -------------------------------------------------------------------------------------------------
# The SITL process
# -------------------------------------------------------------------------------------------------

_LIVE: "set" = set()


@atexit.register
def _stop_leftovers() -> None:
    # A test run that dies half-way must not leave SITL processes behind.
    for s in list(_LIVE):
        s.stop(timeout_s=2.0)

class Sitl:
    """One `sitl run` process on free ports with its own data and log directories.

    speedup: --speedup; data_dir: the parameter store (fresh temp dir by default); log_dir: where
    the .tlog/.csv and the process's stdout/stderr go; args: extra `sitl run` flags (e.g.
    ["--home", "38.867,121.531,0"]); wipe: pass -w; cwd: the directory the process runs in (its
    default --params / --controller files are relative to it; default: this repository);
    overlays: plant overlay files (--overlay, e.g. params/overlays/seawater.toml); firmware_model:
    "plant" or "nominal" (--firmware-model: the firmware keeps the bundled vehicle's model while
    the overlays change the plant; docs/control.md), None for sitl's default (plant).
    """

    def __init__(self, speedup: Optional[float] = None, data_dir: Optional[Path] = None,
                 log_dir: Optional[Path] = None, args: Sequence[str] = (), binary: Optional[Path] = None,
                 wipe: bool = False, sysid: int = 1, cwd: Optional[Path] = None,
                 overlays: Sequence[Path] = (), firmware_model: Optional[str] = None):
        self.cwd = Path(cwd) if cwd else REPO_ROOT
        self.speedup = default_speedup() if speedup is None else speedup
        self.binary = Path(binary) if binary else sitl_binary()
        self._tmp = None
        if data_dir is None or log_dir is None:
            self._tmp = Path(tempfile.mkdtemp(prefix="uauv-sitl-"))
        self.data_dir = Path(data_dir) if data_dir else self._tmp / "data"
        self.log_dir = Path(log_dir) if log_dir else self._tmp / "logs"
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.args = list(args)
        for o in overlays:
            self.args += ["--overlay", str(o)]
        if firmware_model is not None:
            self.args += ["--firmware-model", firmware_model]
        self.wipe = wipe
        self.sysid = sysid
        self.proc: Optional[subprocess.Popen] = None
        self.gcs_port: Optional[int] = None
        self.sdk_port: Optional[int] = None
        self.vehicles: List["Vehicle"] = []
        self._runs = 0

    # -- lifecycle --------------------------------------------------------------------------------

    def command_line(self, gcs_port: int, sdk_port: int) -> List[str]:
        cmd = [str(self.binary), "run", "--speedup", "%g" % self.speedup,
               "--gcs-remote", "127.0.0.1:%d" % gcs_port,
               "--sdk-remote", "127.0.0.1:%d" % sdk_port,
               "--gcs-bind", "127.0.0.1:0", "--sdk-bind", "127.0.0.1:0",
               "--data-dir", str(self.data_dir), "--log-dir", str(self.log_dir),
               "--sysid", str(self.sysid)]
        if self.wipe:
            cmd.append("--wipe")
        return cmd + self.args

    def start(self, gcs_port: int, sdk_port: Optional[int] = None) -> None:
        """Start the process sending to gcs_port (and sdk_port, a free one if not given)."""
        if not self.binary.exists():
            raise HarnessError("SITL binary %s not found: build it with `cargo build --release -p sitl` "
                               "or point UAUV_SITL_BIN at it" % self.binary)
        self.gcs_port = gcs_port
        self.sdk_port = sdk_port if sdk_port is not None else (self.sdk_port or free_udp_port())
        self._runs += 1
        out = open(self.log_dir / ("sitl-stdout-%d.txt" % self._runs), "wb")
        err = open(self.log_dir / ("sitl-stderr-%d.txt" % self._runs), "wb")
        self.cmd = self.command_line(self.gcs_port, self.sdk_port)
        self.proc = subprocess.Popen(self.cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                                     cwd=str(self.cwd), start_new_session=True)
        out.close()
        err.close()
        _LIVE.add(self)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout_s: float = 10.0) -> Optional[int]:
        """SIGINT (graceful: the SITL flushes its logs), then SIGTERM, then SIGKILL."""
        if self.proc is None:
            return None
        p = self.proc
        for sig, wait in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if p.poll() is not None:
                break
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                p.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        self.proc = None
        _LIVE.discard(self)
        return p.returncode

    def connect(self, wait_heartbeat_wall_s: float = 30.0, side: str = "gcs", **vehicle_kw) -> "Vehicle":
        """Bind a pymavlink udpin socket on a free port, start the SITL sending there and return
        the connected Vehicle (first HEARTBEAT received). side="sdk" listens on the SDK
        endpoint instead, leaving the ground-station port (self.gcs_port, a free one if unset)
        to another program, e.g. one of the gcs-scripts run as a subprocess."""
        conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=GCS_SYSID,
                                          source_component=GCS_COMPID, dialect="ardupilotmega")
        port = conn.port.getsockname()[1]
        if not self.alive():
            if side == "gcs":
                self.start(port)
            elif side == "sdk":
                self.start(self.gcs_port or free_udp_port(), sdk_port=port)
            else:
                raise ValueError("side is gcs or sdk")
        vehicle_kw.setdefault("sysid", self.sysid)
        v = Vehicle(conn, sitl=self, **vehicle_kw)
        v.wait_connected(wait_heartbeat_wall_s)
        self.vehicles.append(v)
        if os.environ.get("UAUV_HARNESS_QUIET") != "1":
            # pytest shows it with a failing test's captured output.
            print(v.identify())
        return v

    def restart(self, **vehicle_kw) -> "Vehicle":
        """Stop the process and start it again with the same data dir; returns a new Vehicle."""
        for v in self.vehicles:
            v.close()
        self.vehicles = []
        self.stop()
        return self.connect(**vehicle_kw)

    def close(self) -> None:
        """Stop the process; remove the temporary directory this object made, if any (pass
        data_dir and log_dir to keep the logs)."""
        for v in self.vehicles:
            v.close()
        self.vehicles = []
        self.stop()
        self.cleanup_tmp()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- logs ---------------------------------------------------------------------------------

    def tlogs(self) -> List[Path]:
        return sorted(self.log_dir.glob("**/*.tlog"))

    def csvs(self) -> List[Path]:
        return sorted(self.log_dir.glob("**/*.csv"))

    def stderr_tail(self, n: int = 20) -> str:
        files = sorted(self.log_dir.glob("sitl-stderr-*.txt"))
        if not files:
            return ""
        lines = files[-1].read_text(errors="replace").splitlines()
        return "\n".join(lines[-n:])

    def stdout_text(self) -> str:
        files = sorted(self.log_dir.glob("sitl-stdout-*.txt"))
        return files[-1].read_text(errors="replace") if files else ""

    def cleanup_tmp(self) -> None:
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None


# -------------------------------------------------------------------------------------------------
# The vehicle as seen over MAVLink
# -------------------------------------------------------------------------------------------------

@dataclass
class Sample:
    """One position sample: simulated time [s], local NED position [m] (from LOCAL_POSITION_NED)."""

    t_s: float
    north_m: float
    east_m: float
    down_m: float

    @property
    def up_m(self) -> float:
        return -self.down_m


@dataclass
class State:
    """What the harness last heard from the vehicle."""

    sim_time_s: Optional[float] = None
    heartbeat: object = None
    mode: str = "?"
    custom_mode: Optional[int] = None
    armed: bool = False
    rel_alt_m: Optional[float] = None       # GLOBAL_POSITION_INT.relative_alt (negative underwater)
    lat_deg: Optional[float] = None
    lon_deg: Optional[float] = None
    local_ned_m: Optional[Tuple[float, float, float]] = None
    vel_ned_m_s: Optional[Tuple[float, float, float]] = None
    landed_state: Optional[int] = None
    mission_seq: Optional[int] = None
    mission_total: Optional[int] = None
    mission_state: Optional[int] = None
    reached: List[int] = field(default_factory=list)
    reached_at: Dict[int, float] = field(default_factory=dict)   # seq -> simulated time [s]
    mission_states: List[Tuple[float, int]] = field(default_factory=list)  # (time, MISSION_STATE) changes
    modes_seen: List[Tuple[float, str]] = field(default_factory=list)      # (time, mode) changes
    medium_mode: Optional[str] = None  # the firmware's Figure 5 mode, from "Mode A -> B" texts
    statustexts: List[Tuple[float, int, str]] = field(default_factory=list)
    last: Dict[str, object] = field(default_factory=dict)
    counts: Dict[str, int] = field(default_factory=dict)
    home: Optional[Tuple[float, float, float]] = None


class Vehicle:
    """A pymavlink connection to the SITL plus the state and waits of a flight test.

    The connection (`self.conn`) is an ordinary pymavlink udpin connection: any pymavlink code can
    use it; every message it receives also updates `self.state` (a pymavlink message hook).
    """

    def __init__(self, conn, sitl: Optional[Sitl] = None, silence_wall_s: float = 15.0,
                 heartbeat_wall_period_s: float = 0.25, record_trajectory: bool = True,
                 sysid: Optional[int] = None, key: Optional[bytes] = None):
        """sysid: talk to that system only (None: the one vehicle that answers; several is an
        error). key: the 32-byte MAVLink signing key (see `signing_key`): our frames are signed."""
        self.conn = conn
        self.want_sysid = sysid
        self.key = key
        # Every autopilot heard: system id -> the address its datagrams come from.
        self.systems: Dict[int, object] = {}
        self.signed_by_vehicle = False
        self._sig_count = 0
        self._datagram_addr = None
        self._wrap_udp(conn)
        if key is not None:
            # Accept unsigned frames too: a vehicle with signing off, which we then say.
            conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=lambda _mav, _id: True)
        self.sitl = sitl
        self.silence_wall_s = silence_wall_s
        self.heartbeat_wall_period_s = heartbeat_wall_period_s
        self.send_heartbeats = True  # False simulates losing the ground station
        self.state = State()
        self.trajectory: List[Sample] = []
        self.record_trajectory = record_trajectory
        self.acks: Deque = deque(maxlen=200)
        self.vehicle_addr = None
        self._last_rx_wall = time.monotonic()
        self._last_hb_wall = 0.0
        self._lock = threading.RLock()
        self._bg: Optional[threading.Thread] = None
        self._bg_stop = threading.Event()
        self._collectors: List[Tuple[set, list]] = []
        self._text_chunks: Dict[int, Dict[int, str]] = {}  # STATUSTEXT id -> chunk_seq -> text
        conn.message_hooks.append(self._on_message)

    def _wrap_udp(self, conn) -> None:
        """On a listening UDP socket (udpin), remember which address each datagram came from, and
        send only to the chosen vehicle's address once one is chosen (pymavlink sends to every
        address that ever sent to it: with two vehicles on one port, both would get our frames)."""
        if not isinstance(conn, mavutil.mavudp) or not conn.udp_server:
            return
        recv0 = conn.recv

        def recv(n=None):
            try:
                data, addr = conn.port.recvfrom(mavutil.UDP_MAX_PACKET_LEN)
            except socket.error as e:
                if e.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED):
                    return ""
                raise
            conn.clients.add(addr)
            conn.clients_last_alive[addr] = time.time()
            self._datagram_addr = addr
            return data

        def write(buf):
            chosen = conn.target_system
            for addr in list(conn.clients):
                owner = self._owner_of(addr)
                if owner is None or chosen == 0 or owner == chosen:
                    try:
                        conn.port.sendto(buf, addr)
                    except socket.error:
                        pass

        conn.recv = recv
        conn.write = write
        self._recv0 = recv0

    def _owner_of(self, addr) -> Optional[int]:
        for sid, a in self.systems.items():
            if a == addr:
                return sid
        return None

    # -- receiving --------------------------------------------------------------------------------

    def _on_message(self, _conn, m) -> None:
        # pymavlink counts every signed frame it parses (checked or not): this one was signed if
        # the count moved.
        sc = self.conn.mav.signing.sig_count
        signed, self._sig_count = sc != self._sig_count, sc
        t = m.get_type()
        if t == "BAD_DATA":
            return
        if t.startswith("UNKNOWN_"):
            # Not in pymavlink's dialect (e.g. ESC_STATUS in 2.4.50): no header to check.
            self.state.last[t] = m
            self.state.counts[t] = self.state.counts.get(t, 0) + 1
            return
        if t == "HEARTBEAT" and m.get_srcComponent() == mavlink.MAV_COMP_ID_AUTOPILOT1 \
                and m.type != mavlink.MAV_TYPE_GCS:
            self.systems[m.get_srcSystem()] = self._datagram_addr
        if m.get_srcSystem() != self.conn.target_system and self.conn.target_system not in (0,):
            return
        if m.get_srcComponent() != mavlink.MAV_COMP_ID_AUTOPILOT1:
            return
        s = self.state
        self._last_rx_wall = time.monotonic()
        s.last[t] = m
        s.counts[t] = s.counts.get(t, 0) + 1
        for types, box in self._collectors:
            if t in types:
                box.append(m)
        if signed:
            self.signed_by_vehicle = True
        tb = getattr(m, "time_boot_ms", None)
        if tb is not None and t != "HEARTBEAT":
            s.sim_time_s = tb / 1000.0
        if t == "HEARTBEAT":
            s.heartbeat = m
            s.custom_mode = m.custom_mode
            s.mode = modes.name_of(m.custom_mode)
            if not s.modes_seen or s.modes_seen[-1][1] != s.mode:
                s.modes_seen.append((s.sim_time_s or 0.0, s.mode))
            s.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        elif t == "GLOBAL_POSITION_INT":
            s.rel_alt_m = m.relative_alt / 1000.0
            s.lat_deg = m.lat * 1e-7
            s.lon_deg = m.lon * 1e-7
        elif t == "LOCAL_POSITION_NED":
            s.local_ned_m = (m.x, m.y, m.z)
            s.vel_ned_m_s = (m.vx, m.vy, m.vz)
            if self.record_trajectory and s.sim_time_s is not None:
                self.trajectory.append(Sample(s.sim_time_s, m.x, m.y, m.z))
        elif t == "EXTENDED_SYS_STATE":
            s.landed_state = m.landed_state
        elif t == "MISSION_CURRENT":
            s.mission_seq = m.seq
            s.mission_total = getattr(m, "total", None)
            s.mission_state = getattr(m, "mission_state", None)
            if not s.mission_states or s.mission_states[-1][1] != s.mission_state:
                s.mission_states.append((s.sim_time_s or 0.0, s.mission_state))
        elif t == "MISSION_ITEM_REACHED":
            s.reached.append(m.seq)
            s.reached_at.setdefault(m.seq, s.sim_time_s or 0.0)
        elif t == "STATUSTEXT":
            txt = m.text if isinstance(m.text, str) else m.text.decode("utf-8", "replace")
            txt = txt.rstrip("\x00")
            # A text longer than 50 bytes comes in chunks under one non-zero id; the last one is
            # shorter than 50 bytes (empty if the text filled its chunks).
            mid = getattr(m, "id", 0)
            if mid:
                parts = self._text_chunks.setdefault(mid, {})
                parts[getattr(m, "chunk_seq", 0)] = txt
                if len(txt.encode("utf-8")) >= 50:
                    return
                txt = "".join(parts[k] for k in sorted(parts))
                del self._text_chunks[mid]
            s.statustexts.append((s.sim_time_s or 0.0, m.severity, txt))
            mm = _MEDIUM_RX.search(txt)
            if mm:
                s.medium_mode = mm.group(1)
        elif t == "COMMAND_ACK":
            self.acks.append(m)
        elif t == "HOME_POSITION":
            s.home = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0)

    def _maybe_heartbeat(self) -> None:
        """GCS heartbeat once per heartbeat_wall_period_s of WALL time, as a real ground station
        paces it: the vehicle times ground-station liveness by the host's wall clock at any
        --speedup (docs/mavlink.md, "Time")."""
        if not self.send_heartbeats:
            return
        now_wall = time.monotonic()
        if now_wall - self._last_hb_wall >= self.heartbeat_wall_period_s:
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                         mavlink.MAV_STATE_ACTIVE)
            self._last_hb_wall = now_wall

    def pump(self, wall_timeout_s: float = 0.05) -> int:
        """Receive every message waiting (blocking up to wall_timeout_s for the first); returns how
        many. Raises VehicleSilent if the vehicle has been quiet for silence_wall_s."""
        n = 0
        with self._lock:
            while True:
                m = self.conn.recv_msg()
                if m is None:
                    break
                n += 1
            if n == 0:
                self.conn.select(wall_timeout_s)
                while True:
                    m = self.conn.recv_msg()
                    if m is None:
                        break
                    n += 1
            if self.vehicle_addr is None and getattr(self.conn, "clients", None):
                self.vehicle_addr = next(iter(self.conn.clients))
            self._maybe_heartbeat()
        if n == 0 and time.monotonic() - self._last_rx_wall > self.silence_wall_s:
            raise VehicleSilent(self._silence_message())
        return n

    def _silence_message(self) -> str:
        msg = "no MAVLink from the vehicle for %.0f s wall-clock" % self.silence_wall_s
        if self.sitl is not None:
            if not self.sitl.alive():
                rc = self.sitl.proc.returncode if self.sitl.proc is not None else None
                msg += "; the SITL process exited (code %s)" % rc
            tail = self.sitl.stderr_tail()
            if tail:
                msg += "\nSITL stderr (last lines):\n" + tail
        return msg

    def start_background_pump(self) -> None:
        """Pump in a thread (for MAVSDK tests, whose asyncio code cannot call pump())."""
        if self._bg is not None:
            return
        self._bg_stop.clear()

        def run():
            while not self._bg_stop.is_set():
                try:
                    self.pump(0.05)
                except VehicleSilent:
                    time.sleep(0.1)
                except OSError:
                    return
        self._bg = threading.Thread(target=run, name="uauv-pump", daemon=True)
        self._bg.start()

    def stop_background_pump(self) -> None:
        if self._bg is not None:
            self._bg_stop.set()
            self._bg.join(2.0)
            self._bg = None

    def close(self) -> None:
        self.stop_background_pump()
        try:
            self.conn.close()
        except OSError:
            pass

    def wait_connected(self, wall_timeout_s: float = 30.0, progress: Optional[Callable[[str], None]] = None,
                       where: str = "") -> None:
        """Wait (wall clock: the process is starting) for an autopilot HEARTBEAT and one
        timestamped message, then lock the connection's target ids onto the vehicle.

        With `sysid` (see __init__) it waits for that system. Without, it listens one heartbeat
        period of the first vehicle (until its second HEARTBEAT) and raises SeveralVehicles if
        another one answered meanwhile. `progress` (e.g. print) hears every few seconds what is
        awaited and how to start the SITL; `where` names the connection in those lines."""
        t_start = time.monotonic()
        deadline = t_start + wall_timeout_s
        next_note = t_start + 3.0
        counts: Dict[int, int] = {}
        chosen: Optional[int] = None
        want = self.want_sysid
        what = ("system %d's HEARTBEAT" % want) if want is not None else "a vehicle's HEARTBEAT"
        while time.monotonic() < deadline:
            if self.sitl is not None and self.sitl.proc is not None and not self.sitl.alive():
                raise HarnessError("SITL exited during start-up (code %s): %s\nstderr:\n%s"
                                   % (self.sitl.proc.returncode, " ".join(self.sitl.cmd),
                                      self.sitl.stderr_tail()))
            if progress is not None and time.monotonic() >= next_note:
                heard = ("; heard only system %s" % ", ".join(map(str, sorted(self.systems)))) \
                    if self.systems else ""
                progress("still waiting for %s%s (%.0f of %.0f s)%s; %s"
                         % (what, " on " + where if where else "", time.monotonic() - t_start,
                            wall_timeout_s, heard, START_HINT))
                next_note = time.monotonic() + 5.0
            with self._lock:
                m = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if m is None or m.get_srcComponent() != mavlink.MAV_COMP_ID_AUTOPILOT1 \
                    or m.type == mavlink.MAV_TYPE_GCS:
                continue
            sid = m.get_srcSystem()
            self.systems[sid] = self._datagram_addr
            counts[sid] = counts.get(sid, 0) + 1
            if want is not None:
                if sid == want:
                    chosen = sid
                    break
                continue
            first = next(iter(counts))
            # The first vehicle's second HEARTBEAT: a heartbeat period in which any other
            # vehicle on this port has sent one too.
            if counts[first] >= 2 or len(counts) > 1:
                if len(counts) > 1:
                    break
                chosen = first
                break
        if chosen is None and want is None and len(counts) == 1:
            chosen = next(iter(counts))  # only one heartbeat before the deadline
        if want is None and len(self.systems) > 1:
            raise SeveralVehicles("several vehicles answer%s: %s; choose one with --sysid N "
                                  "(the harness: Vehicle(..., sysid=N))"
                                  % (" on " + where if where else "", self.systems_text()))
        if chosen is None:
            extra = ""
            if self.sitl is not None:
                extra = "\ncommand: %s\nstderr:\n%s" % (" ".join(self.sitl.cmd), self.sitl.stderr_tail())
            elif self.systems:
                extra = "; heard %s" % self.systems_text()
            else:
                extra = "; %s" % START_HINT
            raise HarnessError("no %s within %.0f s%s%s" % (what, wall_timeout_s,
                                                             " on " + where if where else "", extra))
        self.conn.target_system = chosen
        self.conn.target_component = mavlink.MAV_COMP_ID_AUTOPILOT1
        self._last_rx_wall = time.monotonic()
        if self.systems.get(chosen) is not None:
            self.vehicle_addr = self.systems[chosen]
        while self.state.sim_time_s is None:
            self.pump(0.1)
            if time.monotonic() > deadline + 10:
                raise HarnessError("vehicle sends HEARTBEAT but no message with time_boot_ms")

    def systems_text(self) -> str:
        return ", ".join("system %d (from %s)" % (sid, "%s:%d" % a if a else "?")
                         for sid, a in sorted(self.systems.items()))

    def signing_problem(self) -> Optional[str]:
        """Why the vehicle will drop our frames, if it will: it signs and we have no key, or it
        signs with another key, or it said it dropped frames ("Signing: dropped ...")."""
        sg = self.conn.mav.signing
        if self.key is None and self.signed_by_vehicle:
            return ("the vehicle signs its frames (signing on) and drops unsigned ones: give its key "
                    "with --signing-key FILE (64 hex digits) or --signing-passphrase TEXT")
        if self.key is not None and sg.badsig_count > 0 and sg.goodsig_count == 0:
            return ("the vehicle signs with another key than ours (%d frames with a signature we "
                    "cannot check): check --signing-key / --signing-passphrase" % sg.badsig_count)
        if self.key is not None and sg.goodsig_count > 0:
            return None  # our key checks out: a drop notice is about another client's frames
        for (_ts, _sev, txt) in self.state.statustexts:
            if txt.startswith("Signing: dropped"):
                return "the vehicle drops our frames; it says: %s" % txt
        return None

    def identify(self, timeout_wall_s: float = 2.0) -> str:
        """One line naming the vehicle: system id, where it sends from, firmware (from
        AUTOPILOT_VERSION), home (HOME_POSITION) and signing. Never raises: what it cannot learn
        it says it does not know."""
        sid = self.conn.target_system
        addr = self.systems.get(sid)
        parts = ["system %d component %d%s" % (sid, self.conn.target_component,
                                               " at %s:%d" % addr if addr else "")]
        problem = self.signing_problem()
        if problem is None:
            try:
                r, av = self.request("AUTOPILOT_VERSION", timeout_s=3.0) if sid else (None, None)
            except HarnessError:
                r, av = None, None
            if av is not None:
                custom = bytes(av.flight_custom_version).rstrip(b"\0").decode("ascii", "replace")
                parts.append("firmware %s%s" % (firmware_version(av.flight_sw_version),
                                                " (%s)" % custom if custom else ""))
            else:
                parts.append("firmware unknown (no AUTOPILOT_VERSION)")
            try:
                self.home()
            except HarnessError:
                pass
        hb = self.state.heartbeat
        if hb is not None:
            parts.append("%s %s" % (modes.name_of(hb.custom_mode), "armed" if self.armed else "disarmed"))
        h = self.state.home
        parts.append("home %.7f, %.7f, %.1f m AMSL" % h if h else "home not known yet")
        parts.append("signing %s" % ("on" if self.signed_by_vehicle else "off")
                     + ("" if self.key is None else " (our key: %s)" % ("accepted" if self.conn.mav.signing.goodsig_count else "not confirmed")))
        line = "vehicle: " + ", ".join(parts)
        if problem:
            line += "\n" + "warning: " + problem
        return line

    # -- simple state -------------------------------------------------------------------------

    @property
    def sim_time_s(self) -> float:
        return self.state.sim_time_s or 0.0

    @property
    def mode(self) -> str:
        return self.state.mode

    @property
    def armed(self) -> bool:
        return self.state.armed

    @property
    def rel_alt_m(self) -> float:
        return self.state.rel_alt_m if self.state.rel_alt_m is not None else float("nan")

    @property
    def depth_m(self) -> float:
        """Depth below the water surface (negative in the air)."""
        return -self.rel_alt_m

    @property
    def medium(self) -> str:
        """"air", "surface" (within the transition layer, |h| <= eps) or "water", from altitude."""
        h = self.rel_alt_m
        if math.isnan(h):
            return "?"
        if h > SURFACE_BAND_M:
            return "air"
        if h < -SURFACE_BAND_M:
            return "water"
        return "surface"

    def collect(self, *types: str) -> list:
        """A list that receives every later message of these types (until uncollect(list))."""
        box: list = []
        self._collectors.append((set(types), box))
        return box

    def uncollect(self, box: list) -> None:
        self._collectors = [(t, b) for (t, b) in self._collectors if b is not box]

    def msg(self, mtype: str):
        """Last message of a type from the vehicle (None if none yet)."""
        return self.state.last.get(mtype)

    def statustexts(self, since_s: float = -1.0) -> List[str]:
        return [t for (ts, _sev, t) in self.state.statustexts if ts >= since_s]

    def home(self) -> Tuple[float, float]:
        """Home lat/lon: HOME_POSITION if received, else the first global position."""
        if self.state.home is None:
            try:
                self.wait_until(lambda: self.state.home is not None, 3.0, "HOME_POSITION")
            except WaitTimeout:
                self.request("HOME_POSITION")
        if self.state.home is not None:
            return self.state.home[0], self.state.home[1]
        self.wait_until(lambda: self.state.lat_deg is not None, 5.0, "GLOBAL_POSITION_INT")
        return self.state.lat_deg, self.state.lon_deg

    # -- waiting ------------------------------------------------------------------------------

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float, what: str,
                   seen: Optional[Callable[[], str]] = None, hold_s: float = 0.0) -> float:
        """Pump until predicate() holds (for hold_s simulated seconds if given); returns the
        simulated time it first held. Raises WaitTimeout after timeout_s simulated seconds."""
        while self.state.sim_time_s is None:
            self.pump()
        start = self.sim_time_s
        held_since: Optional[float] = None
        while True:
            if self._bg is None:
                self.pump()
            else:
                time.sleep(0.02)
                if time.monotonic() - self._last_rx_wall > self.silence_wall_s:
                    raise VehicleSilent(self._silence_message())
            now = self.sim_time_s
            if now < start:  # the vehicle restarted
                start = now
            if predicate():
                if held_since is None:
                    held_since = now
                if now - held_since >= hold_s:
                    return held_since
            else:
                held_since = None
            if now - start > timeout_s:
                detail = seen() if seen is not None else ""
                raise WaitTimeout("timed out after %.1f s simulated time waiting for %s%s; %s"
                                  % (timeout_s, what, " (held %.1f s)" % hold_s if hold_s else "",
                                     detail or self.summary()))

    def summary(self) -> str:
        """One line of what the vehicle is doing (used in failure messages)."""
        s = self.state
        last_txt = s.statustexts[-1][2] if s.statustexts else "-"
        return ("vehicle: t=%.1f s mode %s %s alt %.2f m (%s, firmware %s) mission item %s/%s "
                "state %s; last STATUSTEXT %r" % (self.sim_time_s, s.mode, "armed" if s.armed else "disarmed",
                                                 self.rel_alt_m, self.medium, s.medium_mode, s.mission_seq,
                                                 s.mission_total, s.mission_state, last_txt))

    def wait_time(self, duration_s: float) -> None:
        """Let duration_s of simulated time pass."""
        end = self.sim_time_s + duration_s
        self.wait_until(lambda: self.sim_time_s >= end, duration_s + 1.0, "time to pass")

    def wait_heartbeat(self, timeout_s: float = 5.0) -> None:
        n = self.state.counts.get("HEARTBEAT", 0)
        self.wait_until(lambda: self.state.counts.get("HEARTBEAT", 0) > n, timeout_s, "a HEARTBEAT")

    def wait_mode(self, name: str, timeout_s: float = 10.0) -> None:
        """The HEARTBEAT shows mode `name` (the vehicle's name or pymavlink's: LOITER is HOLD)."""
        want = modes.mode(name).name  # KeyError for a typo
        seen: List[str] = []

        def pred():
            if not seen or seen[-1] != self.mode:
                seen.append(self.mode)
            return self.mode == want
        self.wait_until(pred, timeout_s, "mode %s" % want,
                        lambda: "modes seen: %s; %s" % (" -> ".join(seen), self.summary()))

    def wait_armed(self, timeout_s: float = 10.0) -> None:
        self.wait_until(lambda: self.armed, timeout_s, "armed")

    def wait_disarmed(self, timeout_s: float = 60.0) -> None:
        self.wait_until(lambda: not self.armed, timeout_s, "disarmed")

    def _range_wait(self, value: Callable[[], float], lo: float, hi: float, timeout_s: float,
                    what: str, unit: str, hold_s: float) -> float:
        lohi = [math.inf, -math.inf]

        def pred():
            v = value()
            if not math.isnan(v):
                lohi[0] = min(lohi[0], v)
                lohi[1] = max(lohi[1], v)
            return lo <= v <= hi

        return self.wait_until(pred, timeout_s, "%s in [%g, %g] %s" % (what, lo, hi, unit),
                               lambda: "%s was %.2f %s (range seen %.2f .. %.2f); %s"
                               % (what, value(), unit, lohi[0], lohi[1], self.summary()), hold_s)

    def wait_altitude(self, lo_m: float, hi_m: float, timeout_s: float = 30.0, hold_s: float = 0.0) -> float:
        """Relative altitude (GLOBAL_POSITION_INT.relative_alt) within [lo_m, hi_m]."""
        return self._range_wait(lambda: self.rel_alt_m, lo_m, hi_m, timeout_s, "altitude", "m", hold_s)

    def wait_depth(self, lo_m: float, hi_m: float, timeout_s: float = 30.0, hold_s: float = 0.0) -> float:
        """Depth below the surface (= -relative altitude) within [lo_m, hi_m]."""
        return self._range_wait(lambda: self.depth_m, lo_m, hi_m, timeout_s, "depth", "m", hold_s)

    def wait_medium(self, medium: str, timeout_s: float = 30.0, hold_s: float = 0.0) -> float:
        """"air", "surface" or "water": by altitude (see `medium`) and, for air and water, with
        the firmware agreeing when it has announced its Figure 5 mode (AIR/EXIT_ACCEL in the air,
        WATER/ENTRY_DIVE in the water: flying that medium's model, arms in that configuration)."""
        if medium not in _FIRMWARE_MEDIA:
            raise ValueError("medium is air, surface or water, not %r" % medium)
        seen: List[str] = []

        def now() -> str:
            return "%s/%s" % (self.medium, self.state.medium_mode or "?")

        def pred():
            if not seen or seen[-1] != now():
                seen.append(now())
            if self.medium != medium:
                return False
            ok = _FIRMWARE_MEDIA[medium]
            return ok is None or self.state.medium_mode is None or self.state.medium_mode in ok
        return self.wait_until(pred, timeout_s, "medium %s" % medium,
                               lambda: "medium/firmware mode seen: %s; %s" % (" -> ".join(seen), self.summary()),
                               hold_s)

    def wait_waypoint(self, seq: int, timeout_s: float = 60.0) -> float:
        """MISSION_ITEM_REACHED for item `seq` (or the sequencer already past it)."""
        return self.wait_until(lambda: seq in self.state.reached, timeout_s, "mission item %d reached" % seq,
                               lambda: "reached so far %s, current item %s; %s"
                               % (self.state.reached, self.state.mission_seq, self.summary()))

    def wait_mission_complete(self, timeout_s: float = 120.0) -> float:
        """MISSION_CURRENT.mission_state == COMPLETE."""
        return self.wait_until(lambda: self.state.mission_state == mavlink.MISSION_STATE_COMPLETE,
                               timeout_s, "mission complete",
                               lambda: "reached %s; %s" % (self.state.reached, self.summary()))

    def wait_statustext(self, pattern: str, timeout_s: float = 10.0, since_s: Optional[float] = None) -> str:
        """A STATUSTEXT matching the regex `pattern` (case-insensitive), received after since_s
        (default: now)."""
        rx = re.compile(pattern, re.I)
        since = self.sim_time_s if since_s is None else since_s
        n0 = len(self.state.statustexts)
        found: List[str] = []

        def pred():
            for (ts, _sev, txt) in self.state.statustexts[n0 if since_s is None else 0:]:
                if ts >= since and rx.search(txt):
                    found.append(txt)
                    return True
            return False
        self.wait_until(pred, timeout_s, "STATUSTEXT /%s/" % pattern,
                        lambda: "texts seen: %r" % self.statustexts(since))
        return found[0]

    def wait_message(self, mtype: str, timeout_s: float = 5.0, condition: Optional[Callable] = None,
                     box: Optional[list] = None):
        """The next message of mtype (optionally satisfying condition) from the vehicle. Pass
        box=v.collect(mtype), made BEFORE sending a request, to also catch an answer that arrives
        with the request's COMMAND_ACK."""
        own = box is None
        if own:
            box = self.collect(mtype)
        try:
            found = []

            def pred():
                for m in box:
                    if m.get_type() == mtype and (condition is None or condition(m)):
                        found.append(m)
                        return True
                return False
            self.wait_until(pred, timeout_s, "a %s" % mtype)
            return found[0]
        finally:
            self.uncollect(box)

    def request(self, mtype: str, timeout_s: float = 3.0):
        """MAV_CMD_REQUEST_MESSAGE for mtype; returns (MAV_RESULT, the message or None)."""
        msg_id = getattr(mavlink, "MAVLINK_MSG_ID_" + mtype)
        box = self.collect(mtype)
        r = self.request_message(msg_id)
        if r != mavlink.MAV_RESULT_ACCEPTED:
            self.uncollect(box)
            return r, None
        return r, self.wait_message(mtype, timeout_s, box=box)

    def wait_landed_disarmed(self, timeout_s: float = 60.0) -> None:
        """Disarmed and floating on the surface."""
        self.wait_disarmed(timeout_s)
        self.wait_medium("surface", 10.0)

    # -- commands -----------------------------------------------------------------------------

    def command_long(self, command: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, p5=0.0, p6=0.0, p7=0.0,
                     timeout_wall_s: float = 3.0, retries: int = 3) -> int:
        """COMMAND_LONG; returns the COMMAND_ACK result (no exception on refusal)."""
        for confirmation in range(retries):
            with self._lock:
                paramlib.drain(self.conn)  # an older ACK (maybe for another client) is not ours
                self.acks.clear()
                self.conn.mav.command_long_send(self.conn.target_system, self.conn.target_component,
                                                command, confirmation, p1, p2, p3, p4, p5, p6, p7)
            ack = self._wait_ack(command, timeout_wall_s)
            if ack is not None:
                return ack.result
        raise CommandFailed("no COMMAND_ACK for %s after %d tries; %s"
                            % (command_name(command), retries, self.summary()))

    def command_int(self, command: int, frame: int = mavlink.MAV_FRAME_GLOBAL, p1=0.0, p2=0.0, p3=0.0,
                    p4=0.0, x: int = 0, y: int = 0, z: float = 0.0, timeout_wall_s: float = 3.0,
                    retries: int = 3) -> int:
        """COMMAND_INT; returns the COMMAND_ACK result."""
        for _ in range(retries):
            with self._lock:
                paramlib.drain(self.conn)
                self.acks.clear()
                self.conn.mav.command_int_send(self.conn.target_system, self.conn.target_component, frame,
                                               command, 0, 0, p1, p2, p3, p4, x, y, z)
            ack = self._wait_ack(command, timeout_wall_s)
            if ack is not None:
                return ack.result
        raise CommandFailed("no COMMAND_ACK for %s (COMMAND_INT) after %d tries" % (command_name(command), retries))

    def _wait_ack(self, command: int, timeout_wall_s: float):
        deadline = time.monotonic() + timeout_wall_s
        while time.monotonic() < deadline:
            for a in list(self.acks):
                if a.command == command and a.result != mavlink.MAV_RESULT_IN_PROGRESS:
                    return a
            if self._bg is None:
                self.pump(0.05)
            else:
                time.sleep(0.02)
        return None

    def command_ok(self, command: int, *params, **kw) -> None:
        """COMMAND_LONG that must be ACCEPTED; CommandFailed names the result and the last STATUSTEXT."""
        n0 = len(self.state.statustexts)
        r = self.command_long(command, *params, **kw)
        if r != mavlink.MAV_RESULT_ACCEPTED:
            self.wait_time(0.2)  # let a STATUSTEXT explaining why arrive
            texts = [t for (_ts, _s, t) in self.state.statustexts[n0:]]
            raise CommandFailed("%s%r -> %s; STATUSTEXT: %r; %s"
                                % (command_name(command), tuple(params), result_name(r), texts, self.summary()))

    def arm(self, force: bool = False, timeout_s: float = 5.0) -> None:
        self.command_ok(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)
        self.wait_armed(timeout_s)

    def disarm(self, force: bool = False, timeout_s: float = 5.0) -> None:
        self.command_ok(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)
        self.wait_disarmed(timeout_s)

    def set_mode(self, name: str, timeout_s: float = 5.0) -> None:
        """MAV_CMD_DO_SET_MODE with (main, sub) and wait for the HEARTBEAT to show it."""
        m = modes.mode(name)
        self.command_ok(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, m.main, m.sub)
        self.wait_mode(m.name, timeout_s)

    def takeoff(self, alt_m: float) -> None:
        self.command_ok(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"), alt_m)

    def land(self) -> None:
        self.command_ok(mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, float("nan"), float("nan"), float("nan"), float("nan"))

    def rtl(self) -> None:
        self.command_ok(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def mission_start(self, first: int = 0, last: int = 0) -> None:
        self.command_ok(mavlink.MAV_CMD_MISSION_START, first, last)

    def set_message_interval(self, msg_id: int, interval_us: float) -> int:
        return self.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)

    def request_message(self, msg_id: int, *params) -> int:
        return self.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id, *params)

    def inject_failure(self, unit: int, failure_type: int, instance: int = 0) -> int:
        """MAV_CMD_INJECT_FAILURE (p1 unit, p2 type, p3 instance); returns the result."""
        return self.command_long(mavlink.MAV_CMD_INJECT_FAILURE, unit, failure_type, instance)

    def wait_armable(self, timeout_s: float = 30.0, report: Optional[Callable[[str], None]] = None) -> None:
        """SYS_STATUS says PREARM_CHECK healthy (what MAVSDK's health.is_armable reads). Each
        "PreArm: ..." STATUSTEXT the vehicle sends while it waits (why it is not armable, every
        30 s simulated) goes to `report` (default: a line on stderr) and into the timeout's
        message."""
        bit = mavlink.MAV_SYS_STATUS_PREARM_CHECK
        report = report or (lambda line: print(line, file=sys.stderr, flush=True))
        n = [len(self.state.statustexts)]
        last = ["-"]

        def pred():
            for (_ts, _sev, txt) in self.state.statustexts[n[0]:]:
                if txt.startswith("PreArm:"):
                    last[0] = txt
                    report("waiting for pre-arm checks: %s" % txt)
            n[0] = len(self.state.statustexts)
            s = self.msg("SYS_STATUS")
            return s is not None and bool(s.onboard_control_sensors_health & bit) \
                and bool(s.onboard_control_sensors_present & bit)
        self.wait_until(pred, timeout_s, "pre-arm checks passing (SYS_STATUS PREARM_CHECK)",
                        seen=lambda: "last pre-arm reason %r; %s" % (last[0], self.summary()))

    # -- parameters and missions --------------------------------------------------------------

    def _locked(self, fn, *a, **kw):
        # The protocol helpers read from the connection themselves; the hook keeps state current.
        with self._lock:
            return fn(self.conn, *a, **kw)

    def get_param(self, name: str) -> float:
        return self._locked(paramlib.get, name).value

    def set_param(self, name: str, value: float) -> paramlib.Param:
        """PARAM_SET and the echo (check .value to see whether it was accepted)."""
        return self._locked(paramlib.set, name, value)

    def set_params(self, values: Dict[str, float]) -> None:
        """Set several parameters; HarnessError if any is refused."""
        for k, v in values.items():
            p = self.set_param(k, v)
            if not math.isclose(p.value, v, rel_tol=1e-6, abs_tol=1e-6):
                raise HarnessError("vehicle refused %s = %r (kept %r)" % (k, v, p.value))

    def fetch_params(self) -> Dict[str, paramlib.Param]:
        return self._locked(paramlib.fetch_all)

    def upload_mission(self, items: Sequence[missionlib.Item], **kw) -> int:
        """Upload; returns the MISSION_ACK type."""
        return self._locked(missionlib.upload, items, **kw)

    def upload_mission_ok(self, items: Sequence[missionlib.Item], verify: bool = True) -> None:
        """Upload that must be accepted; with `verify`, the mission is downloaded again and must
        be the one sent (HarnessError naming the first difference otherwise)."""
        r = self.upload_mission(items)
        if r != mavlink.MAV_MISSION_ACCEPTED:
            raise HarnessError("mission of %d items refused: %s; STATUSTEXT %r"
                               % (len(items), missionlib.ack_name(r), self.statustexts()[-3:]))
        if verify:
            got = self.download_mission()
            bad = [i for i, (a, b) in enumerate(zip(items, got)) if not a.same_as(b)]
            if len(got) != len(items) or bad:
                raise HarnessError("system %d holds another mission than the one uploaded: %d items, "
                                   "%d sent%s" % (self.conn.target_system, len(got), len(items),
                                                  "; item %d differs" % bad[0] if bad else ""))

    def download_mission(self) -> List[missionlib.Item]:
        return self._locked(missionlib.download)

    def clear_mission(self) -> int:
        return self._locked(missionlib.clear)

    def offsets(self, points: Iterable[Sequence[float]], accept_radius_m: float = 0.0) -> List[missionlib.Item]:
        """NAV_WAYPOINTs from (north_m, east_m, alt_m[, hold_s]) relative to home."""
        return missionlib.from_offsets(self.home(), points, accept_radius_m)

    def fly_mission(self, items: Sequence[missionlib.Item], timeout_s: float = 180.0) -> None:
        """Upload, wait for the pre-arm checks, arm, MISSION_START, wait for completion."""
        self.upload_mission_ok(items)
        if not self.armed:
            self.wait_armable(30.0)
            self.arm()
        self.mission_start()
        self.wait_mission_complete(timeout_s)

    # -- raw datagrams ------------------------------------------------------------------------

    def send_raw(self, data: bytes) -> None:
        """Send bytes as one UDP datagram to the vehicle's port (for malformed-input tests)."""
        if self.vehicle_addr is None:
            self.pump(0.2)
        if self.vehicle_addr is None:
            raise HarnessError("vehicle address unknown (no datagram received yet)")
        with self._lock:
            self.conn.port.sendto(data, self.vehicle_addr)

    # -- trajectory ---------------------------------------------------------------------------

    def position_at(self, t_s: float) -> Optional[Tuple[float, float, float]]:
        """Local NED position at simulated time t_s, linearly interpolated from the samples."""
        return interpolate(self.trajectory, t_s)


def interpolate(samples: Sequence[Sample], t_s: float) -> Optional[Tuple[float, float, float]]:
    """NED position at t_s from time-ordered samples (None outside their span)."""
    if not samples or t_s < samples[0].t_s or t_s > samples[-1].t_s:
        return None
    lo, hi = 0, len(samples) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if samples[mid].t_s <= t_s:
            lo = mid
        else:
            hi = mid
    a, b = samples[lo], samples[hi]
    if b.t_s == a.t_s:
        return (a.north_m, a.east_m, a.down_m)
    f = (t_s - a.t_s) / (b.t_s - a.t_s)
    return (a.north_m + f * (b.north_m - a.north_m), a.east_m + f * (b.east_m - a.east_m),
            a.down_m + f * (b.down_m - a.down_m))


def distance_to_path(p: Tuple[float, float, float], path: Sequence[Tuple[float, float, float]]) -> float:
    """Shortest distance [m] from point p to the polyline `path` (all NED)."""
    best = math.inf
    for a, b in zip(path, path[1:]):
        ab = [b[i] - a[i] for i in range(3)]
        ap = [p[i] - a[i] for i in range(3)]
        L2 = sum(c * c for c in ab)
        f = 0.0 if L2 == 0 else max(0.0, min(1.0, sum(ab[i] * ap[i] for i in range(3)) / L2))
        d = math.sqrt(sum((ap[i] - f * ab[i]) ** 2 for i in range(3)))
        best = min(best, d)
    return best


# -------------------------------------------------------------------------------------------------
# MAVSDK
# -------------------------------------------------------------------------------------------------

async def mavsdk_connect(url: str, timeout_s: float = 30.0):
    """(mavsdk, system) of the first autopilot at `url` (e.g. "udpin://0.0.0.0:14540"), with the
    native MAVSDK 4.x binding. Call mavsdk.destroy() when done."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    sdk = Mavsdk(config)
    await sdk.add_any_connection(url)
    system = await sdk.first_autopilot(timeout_s=timeout_s)
    if system is None:
        sdk.destroy()
        raise HarnessError("MAVSDK found no autopilot at %s within %.0f s" % (url, timeout_s))
    return sdk, system


def mavsdk3_python() -> Path:
    """The interpreter of the MAVSDK-Python 3.x venv (`.venv-mavsdk3`, gcs-scripts/
    requirements-mavsdk3.txt; scripts/test.sh makes it); UAUV_MAVSDK3_PYTHON overrides it."""
    return Path(os.environ.get("UAUV_MAVSDK3_PYTHON", str(REPO_ROOT / ".venv-mavsdk3" / "bin" / "python")))


def run_mavsdk3(script: Path, *args: str, timeout_wall_s: float = 120.0) -> subprocess.CompletedProcess:
    """Run a MAVSDK 3.x (gRPC binding) Python script with that venv's interpreter against a
    running SITL (pass it the URL, e.g. a `mavsdk_sitl` fixture's `.url`); its output captured.
    Raises HarnessError if the venv is missing or the script does not finish in time."""
    py = mavsdk3_python()
    if not py.exists():
        raise HarnessError("no MAVSDK 3.x venv at %s: python3 -m venv .venv-mavsdk3 && "
                           ".venv-mavsdk3/bin/python -m pip install -r gcs-scripts/requirements-mavsdk3.txt"
                           " (scripts/test.sh does this)" % py)
    try:
        return subprocess.run([str(py), str(script), *args], capture_output=True, text=True,
                              timeout=timeout_wall_s, cwd=str(REPO_ROOT))
    except subprocess.TimeoutExpired as e:
        raise HarnessError("%s did not finish within %.0f s wall; output:\n%s\n%s"
                           % (script, timeout_wall_s, e.stdout or "", e.stderr or ""))


# -------------------------------------------------------------------------------------------------
# MAVProxy
# -------------------------------------------------------------------------------------------------

def mavproxy_binary() -> Path:
    """`mavproxy.py`: $UAUV_MAVPROXY, else the one beside this Python (the .venv's), else on PATH."""
    if "UAUV_MAVPROXY" in os.environ:
        return Path(os.environ["UAUV_MAVPROXY"])
    beside = Path(sys.executable).parent / "mavproxy.py"
    if beside.exists():
        return beside
    found = shutil.which("mavproxy.py")
    if found is None:
        raise HarnessError("mavproxy.py not found: pip install --no-deps -r gcs-scripts/requirements-mavproxy.txt "
                           "(see gcs-scripts/README.md) or point UAUV_MAVPROXY at it")
    return Path(found)


class MavProxy:
    """Stock MAVProxy driven through its console (pexpect), as a new user runs it: a fresh HOME
    (no ~/.pymavlink/custom_mode_map.json, no ~/.mavinit.scr), its own working directory (where
    it writes mav.tlog and mav.parm), no MAVLINK20 in the environment, and
    `--master udpin:127.0.0.1:<port>` on the port the SITL sends its ground-station stream to.

    Waits here are wall-clock (MAVProxy lives in wall time) with generous limits that only guard
    against a hang; `transcript` is everything MAVProxy printed, also in <workdir>/console.txt.
    """

    def __init__(self, master_port: int, workdir: Path, args: Sequence[str] = (),
                 binary: Optional[Path] = None):
        self.master_port = master_port
        self.workdir = Path(workdir)
        self.args = list(args)
        self.binary = Path(binary) if binary else mavproxy_binary()
        self.proc = None
        self._console = None
        self._parts: List[str] = []

    def start(self) -> "MavProxy":
        import pexpect

        home = self.workdir / "home"
        home.mkdir(parents=True, exist_ok=True)
        env = {k: v for k, v in os.environ.items() if k != "MAVLINK20"}
        env["HOME"] = str(home)
        self._console = open(self.workdir / "console.txt", "w", encoding="utf-8")
        parts, console = self._parts, self._console

        class _Log:
            def write(self, s):
                parts.append(s)
                console.write(s)

            def flush(self):
                console.flush()

        self.proc = pexpect.spawn(str(self.binary), ["--master", "udpin:127.0.0.1:%d" % self.master_port]
                                  + self.args, env=env, cwd=str(self.workdir), encoding="utf-8",
                                  codec_errors="replace", timeout=30, dimensions=(60, 250))
        self.proc.logfile_read = _Log()
        return self

    @property
    def transcript(self) -> str:
        return "".join(self._parts)

    def send(self, line: str) -> None:
        """Type a console command."""
        self.proc.sendline(line)

    def expect(self, pattern: str, timeout_wall_s: float = 30.0) -> "re.Match":
        """Read MAVProxy's output until the regex `pattern` appears (after what earlier expects
        consumed); returns the match. HarnessError with the transcript's end otherwise."""
        import pexpect

        i = self.proc.expect([pattern, pexpect.EOF, pexpect.TIMEOUT], timeout=timeout_wall_s)
        if i != 0:
            why = "exited" if i == 1 else "did not print it within %.0f s" % timeout_wall_s
            raise HarnessError("MAVProxy %s waiting for /%s/; its last output:\n%s"
                               % (why, pattern, self.transcript[-3000:]))
        return self.proc.match

    def command(self, line: str, pattern: str, timeout_wall_s: float = 30.0) -> "re.Match":
        """`send(line)`, then `expect(pattern)`."""
        self.send(line)
        return self.expect(pattern, timeout_wall_s)

    def read_for(self, wall_s: float) -> str:
        """Whatever MAVProxy prints during the next wall_s seconds."""
        import pexpect

        n = len(self._parts)
        self.proc.expect([pexpect.TIMEOUT, pexpect.EOF], timeout=wall_s)
        return "".join(self._parts[n:])

    def close(self) -> None:
        """Stop MAVProxy (SIGHUP, SIGINT, then SIGKILL: its console has no exit command)."""
        if self.proc is not None:
            self.proc.terminate(force=True)
            self.proc = None
        if self._console is not None:
            self._console.close()
            self._console = None
