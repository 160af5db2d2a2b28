"""pytest fixtures for flight tests against the real SITL.

Enable in a conftest.py:   pytest_plugins = ["uauv.pytest_plugin"]   (with gcs-scripts/ on sys.path)

Fixtures
  vehicle        a fresh SITL (fresh parameter store) and a connected `uauv.harness.Vehicle`,
                 one per test. Options by marker: @pytest.mark.sitl(speedup=20, args=[...]).
  module_vehicle one SITL shared by the tests of a module (for tests that do not interfere).
  sitl_factory   start more SITLs yourself: sitl_factory(speedup=5, args=[...]) -> Sitl.
  mavsdk_sitl    a fresh SITL plus `.url` ("udpin://0.0.0.0:<free port>") for MAVSDK and
                 `.vehicle` (a pymavlink Vehicle pumped in the background, for simulated time).
  mavproxy_sitl  a fresh SITL with stock MAVProxy on its ground-station port (`.mavproxy`, a
                 `uauv.harness.MavProxy`: fresh HOME, no mode map) and `.vehicle` (pymavlink on
                 the SDK port, pumped in the background: an independent view of the vehicle).

Logs: each SITL writes its .tlog/.csv (and stdout/stderr) under $UAUV_LOG_ROOT (default
<repo>/target/flight-tests)/<run start time>-<pid>/<test name>/. They are deleted when the test passes and kept when it
fails; the failure report ends with a "flight logs" section saying where. UAUV_KEEP_LOGS=1 keeps
them always.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import List

import pytest

from .harness import REPO_ROOT, MavProxy, Sitl, Vehicle, default_speedup, free_udp_port

_LOGS_KEY = pytest.StashKey[List[Path]]()
_KEPT_KEY = pytest.StashKey[List[str]]()


def pytest_configure(config):
    config.addinivalue_line("markers", "sitl(speedup=None, args=None): options of the SITL the "
                                       "vehicle/mavsdk_sitl fixtures start")
    config.stash[_KEPT_KEY] = []


def log_root() -> Path:
    return Path(os.environ.get("UAUV_LOG_ROOT", str(REPO_ROOT / "target" / "flight-tests")))


_SESSION_DIR: List[Path] = []


def session_log_dir() -> Path:
    """<log root>/<start time>-<pid>: one per pytest run, so runs at the same time (several
    checkouts' helpers, a developer and CI) never touch each other's logs."""
    if not _SESSION_DIR:
        _SESSION_DIR.append(log_root() / ("%s-%d" % (time.strftime("%Y%m%d-%H%M%S"), os.getpid())))
    return _SESSION_DIR[0]


def pytest_unconfigure(config):
    # Remove the run's directory if every test passed (nothing was kept in it).
    if _SESSION_DIR and _SESSION_DIR[0].exists() and not any(_SESSION_DIR[0].iterdir()):
        _SESSION_DIR[0].rmdir()


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)[:120]


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)
    dirs = list(item.stash.get(_LOGS_KEY, []))
    if "module_vehicle" in getattr(item, "fixturenames", ()):
        dirs += getattr(item.module, "_uauv_module_logs", [])
    if rep.failed and dirs:
        lines = []
        for d in dirs:
            files = sorted(p for p in d.glob("**/*") if p.suffix in (".tlog", ".csv", ".txt"))
            lines.append("%s" % d)
            lines.extend("  %s" % f.name for f in files)
        rep.sections.append(("flight logs (kept)", "\n".join(lines)))
        item.config.stash[_KEPT_KEY].append("%s: %s" % (item.nodeid, ", ".join(map(str, dirs))))


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    kept = config.stash.get(_KEPT_KEY, [])
    if kept:
        terminalreporter.section("flight logs kept for failed tests")
        for line in kept:
            terminalreporter.write_line(line)


def _failed(node) -> bool:
    return any(getattr(getattr(node, "rep_" + w, None), "failed", False) for w in ("setup", "call"))


def _new_log_dir(name: str) -> Path:
    d = session_log_dir() / _safe(name)
    if d.exists():
        shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True, exist_ok=True)
    return d


def _marker_opts(request):
    m = request.node.get_closest_marker("sitl")
    kw = dict(m.kwargs) if m is not None else {}
    return kw.get("speedup"), list(kw.get("args", []) or [])


class _SitlSet:
    """The SITLs one test (or module) started, and their log dirs."""

    def __init__(self, name: str, tmp_path_factory):
        self.name = name
        self.tmp = tmp_path_factory
        self.sitls: List[Sitl] = []
        self.dirs: List[Path] = []

    def new(self, speedup=None, args=(), data_dir=None, **kw) -> Sitl:
        log_dir = _new_log_dir(self.name if not self.sitls else "%s-%d" % (self.name, len(self.sitls)))
        if data_dir is None:
            data_dir = self.tmp.mktemp("sitl-data")
        s = Sitl(speedup=speedup if speedup is not None else default_speedup(), data_dir=data_dir,
                 log_dir=log_dir, args=args, **kw)
        self.sitls.append(s)
        self.dirs.append(log_dir)
        return s

    def close(self, keep: bool) -> None:
        for s in self.sitls:
            s.close()
        if not keep and not os.environ.get("UAUV_KEEP_LOGS"):
            for d in self.dirs:
                shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def sitl_factory(request, tmp_path_factory):
    """sitl_factory(speedup=None, args=(), data_dir=None) -> a not-yet-started Sitl; call
    .connect() on it. Everything is stopped after the test."""
    box = _SitlSet(request.node.name, tmp_path_factory)
    request.node.stash[_LOGS_KEY] = box.dirs
    yield box.new
    box.close(keep=_failed(request.node))


@pytest.fixture
def vehicle(request, tmp_path_factory) -> Vehicle:
    """A fresh SITL and its connected Vehicle (pymavlink)."""
    speedup, args = _marker_opts(request)
    box = _SitlSet(request.node.name, tmp_path_factory)
    request.node.stash[_LOGS_KEY] = box.dirs
    sitl = box.new(speedup=speedup, args=args)
    try:
        v = sitl.connect()
        yield v
    finally:
        box.close(keep=_failed(request.node))


@pytest.fixture(scope="module")
def module_vehicle(request, tmp_path_factory) -> Vehicle:
    """One SITL and Vehicle for every test of the module; logs kept if any of them failed."""
    box = _SitlSet(request.module.__name__, tmp_path_factory)
    request.module._uauv_module_logs = box.dirs
    sitl = box.new()
    try:
        v = sitl.connect()
        yield v
    finally:
        session = request.session
        any_failed = any(_failed(i) for i in session.items if i.module is request.module)
        box.close(keep=any_failed)


@dataclass
class MavsdkSitl:
    """A SITL for MAVSDK: connect MAVSDK to `url`; `vehicle` gives simulated time and state."""

    sitl: Sitl
    url: str
    port: int
    vehicle: Vehicle


@pytest.fixture
def mavsdk_sitl(request, tmp_path_factory) -> MavsdkSitl:
    speedup, args = _marker_opts(request)
    box = _SitlSet(request.node.name, tmp_path_factory)
    request.node.stash[_LOGS_KEY] = box.dirs
    sitl = box.new(speedup=speedup, args=args)
    port = free_udp_port("0.0.0.0")
    sitl.sdk_port = port
    try:
        v = sitl.connect()
        v.start_background_pump()
        yield MavsdkSitl(sitl, "udpin://0.0.0.0:%d" % port, port, v)
    finally:
        box.close(keep=_failed(request.node))


@dataclass
class MavProxySitl:
    """A SITL driven by stock MAVProxy (`mavproxy`), watched by `vehicle` (pymavlink)."""

    sitl: Sitl
    mavproxy: MavProxy
    vehicle: Vehicle


@pytest.fixture
def mavproxy_sitl(request, tmp_path_factory) -> MavProxySitl:
    """MAVProxy started once the vehicle streams; the test waits for what it needs (e.g.
    `mavproxy.expect("Received \\d+ parameters")`). MAVProxy's console transcript is kept with
    the flight logs of a failed test."""
    speedup, args = _marker_opts(request)
    box = _SitlSet(request.node.name, tmp_path_factory)
    request.node.stash[_LOGS_KEY] = box.dirs
    sitl = box.new(speedup=speedup, args=args)
    sitl.gcs_port = free_udp_port()
    mp = None
    try:
        v = sitl.connect(side="sdk")
        v.start_background_pump()
        workdir = sitl.log_dir / "mavproxy"
        workdir.mkdir(parents=True, exist_ok=True)
        mp = MavProxy(sitl.gcs_port, workdir).start()
        mp.expect(r"Detected vehicle")
        yield MavProxySitl(sitl, mp, v)
    finally:
        if mp is not None:
            mp.close()
        box.close(keep=_failed(request.node))
