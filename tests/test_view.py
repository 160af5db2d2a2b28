"""The live view (docs/view.md) in a real browser: Debian's headless chromium, driven by Playwright
for Python (pointed at the system chromium; no browser download), loads the page of
`sitl run --view` while the real SITL flies a dive over real UDP, then the page of
`sitl view FILE` on that run's state CSV and on its tlog.

Checked: no console errors; the page's state goes into WATER and out again; the 3D canvas is not
blank (rendered with and without the vehicle, the pictures differ where the vehicle is); the
recording's scrub bar moves the scene; the tlog's recording reaches WATER and shows the
STATUSTEXTs sent up to the scrubbed time. Screenshots are kept in the test's output directory
(printed; under pytest's tmp_path).
"""

import re
import subprocess
import threading
import time
from pathlib import Path

import pytest
from uauv import mission as ml
from uauv.harness import REPO_ROOT, sitl_binary

sync_api = pytest.importorskip("playwright.sync_api", reason="pip install -r gcs-scripts/requirements.txt")

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    # WebGL without a GPU: ANGLE on SwiftShader, the software renderer chromium ships.
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]

# Pixels that differ between the scene rendered with and without the vehicle (camera unchanged).
VEHICLE_PIXELS_JS = """() => {
  const d = view.debug;
  const snap = () => {
    d.renderer.render(d.scene, d.camera);
    const src = d.renderer.domElement;
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0);
    return g.getImageData(0, 0, c.width, c.height).data;
  };
  const a = snap();
  d.vehicle.visible = false;
  const b = snap();
  d.vehicle.visible = true;
  let n = 0;
  for (let i = 0; i < a.length; i += 4) {
    if (a[i] !== b[i] || a[i + 1] !== b[i + 1] || a[i + 2] !== b[i + 2]) n++;
  }
  return n;
}"""

# Pixels of the canvas, to compare two moments of the scene.
CANVAS_JS = """() => {
  const d = view.debug;
  d.renderer.render(d.scene, d.camera);
  return d.renderer.domElement.toDataURL('image/png');
}"""


def _wait_line(read, pattern: str, timeout_s: float = 30.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = re.search(pattern, read())
        if m:
            return m.group(1)
        time.sleep(0.05)
    raise AssertionError("no %r in the output:\n%s" % (pattern, read()))


class _Browser:
    """A fresh headless chromium (its own profile directory) with one page whose console errors
    and uncaught exceptions are collected."""

    def __init__(self, pw, profile: Path):
        if not CHROMIUM.exists():
            raise AssertionError("%s missing: scripts/test.sh installs Debian's chromium" % CHROMIUM)
        self.ctx = pw.chromium.launch_persistent_context(
            str(profile), executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS,
            viewport={"width": 900, "height": 520})
        self.page = self.ctx.new_page()
        self.errors = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))

    def close(self):
        self.ctx.close()


def test_live_view_follows_a_dive_and_the_recording_scrubs(sitl_factory, tmp_path):
    out = tmp_path
    print("view screenshots in %s" % out)
    sitl = sitl_factory(speedup=20, args=["--view", "127.0.0.1:0"])
    v = sitl.connect()
    url = _wait_line(sitl.stdout_text, r"sitl: view (http://\S+)")

    with sync_api.sync_playwright() as pw:
        b = _Browser(pw, out / "profile-live")
        page = b.page
        page.goto(url)
        page.wait_for_function("window.view && window.view.updates > 0", timeout=90000)
        assert page.evaluate("view.source") == "live"

        # Fly the dive of docs/flight-tests.md in a thread while this one watches the page.
        result = {}

        def fly():
            try:
                wps = [(0, 0, -1.0), (4, 0, -2.0)]
                v.fly_mission(v.offsets(wps) + [ml.land()], timeout_s=120)
                v.wait_disarmed(60)
            except Exception as e:  # reported below, in the test's thread
                result["error"] = e

        flight = threading.Thread(target=fly)
        flight.start()
        water_shot = None
        end_t = None
        deadline = time.monotonic() + 240
        # Until the page has shown the end of the flight (a software renderer on a busy machine
        # may lag behind the stream; it catches up, it is not a measure of speed).
        while end_t is None or page.evaluate("view.state.t_s") < end_t:
            assert time.monotonic() < deadline, "the page did not catch up with the flight"
            if end_t is None and not flight.is_alive():
                end_t = v.sim_time_s - 1.0
            medium = page.evaluate("view.state && view.state.medium")
            if medium == "WATER" and water_shot is None:
                water_shot = out / "live-underwater.png"
                page.screenshot(path=str(water_shot))
            time.sleep(0.3)
        flight.join()
        assert "error" not in result, result.get("error")

        seen = page.evaluate("view.mediaSeen")
        assert not b.errors, b.errors
        assert "WATER" in seen, seen
        after = seen[seen.index("WATER") + 1:]
        assert any(m in ("EXIT_FLIP", "EXIT_ACCEL", "SURFACE", "AIR") for m in after), seen
        # The state the page shows is the vehicle's: surfaced, disarmed.
        state = page.evaluate("view.state")
        assert state["armed"] is False
        assert abs(state["pos_m"][2]) < 0.5, state["pos_m"]
        # Not a blank canvas: the vehicle is drawn where the camera looks.
        assert page.evaluate(VEHICLE_PIXELS_JS) > 200
        page.screenshot(path=str(out / "live-surfaced.png"))
        page.evaluate("view.debug.vehicle.visible = false")
        page.wait_for_timeout(300)
        page.screenshot(path=str(out / "live-without-vehicle.png"))
        page.evaluate("view.debug.vehicle.visible = true")
        assert not b.errors, b.errors
        b.close()

        # The recording of that flight.
        sitl.stop()
        csv = sitl.csvs()[-1]
        rec_out = out / "sitl-view-stdout.txt"
        with open(rec_out, "wb") as f:
            proc = subprocess.Popen([str(sitl_binary()), "view", str(csv), "--view", "127.0.0.1:0"],
                                    stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    cwd=str(REPO_ROOT))
        try:
            url = _wait_line(rec_out.read_text, r"sitl: view (http://\S+)")
            b = _Browser(pw, out / "profile-recording")
            page = b.page
            page.goto(url)
            page.wait_for_function("window.view && window.view.frames && window.view.frames.length > 0",
                                   timeout=90000)
            assert page.evaluate("view.source") == "recording"
            assert page.is_visible("#scrub") and page.is_visible("#play")
            page.click("#play")  # pause
            assert page.evaluate("view.playing") is False
            # Scrub to the start, then to the first frame under water.
            water = page.evaluate("view.frames.findIndex(f => f.medium === 'WATER')")
            assert water > 0
            scrub = "(i) => { const s = document.getElementById('scrub'); s.value = String(i); " \
                    "s.dispatchEvent(new Event('input')); }"
            page.evaluate(scrub, 0)
            start = page.evaluate("view.state")
            start_pixels = page.evaluate(CANVAS_JS)
            page.screenshot(path=str(out / "recording-start.png"))
            page.evaluate(scrub, water + 20)
            page.wait_for_timeout(200)
            under = page.evaluate("view.state")
            assert under["medium"] == "WATER" and under["t_s"] > start["t_s"], (start, under)
            assert under["pos_m"][2] < -0.25, under["pos_m"]
            pos = page.evaluate("view.debug.vehicle.position.y")
            assert abs(pos - under["pos_m"][2]) < 1e-9
            assert page.evaluate(CANVAS_JS) != start_pixels, "scrubbing did not change the scene"
            page.screenshot(path=str(out / "recording-underwater.png"))
            assert not b.errors, b.errors
            b.close()
        finally:
            proc.terminate()
            proc.wait(10)

        # The tlog of the same flight: the vehicle's telemetry, and its STATUSTEXTs as played.
        tlog = sitl.tlogs()[-1]
        tlog_out = out / "sitl-view-tlog-stdout.txt"
        with open(tlog_out, "wb") as f:
            proc = subprocess.Popen([str(sitl_binary()), "view", str(tlog), "--view", "127.0.0.1:0"],
                                    stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    cwd=str(REPO_ROOT))
        try:
            url = _wait_line(tlog_out.read_text, r"sitl: view (http://\S+)")
            b = _Browser(pw, out / "profile-tlog")
            page = b.page
            page.goto(url)
            page.wait_for_function("window.view && window.view.frames && window.view.frames.length > 0",
                                   timeout=90000)
            page.click("#play")  # pause
            water = page.evaluate("view.frames.findIndex(f => f.medium === 'WATER')")
            assert water > 0
            page.evaluate(scrub, water + 5)
            page.wait_for_timeout(200)
            under = page.evaluate("view.state")
            assert under["medium"] == "WATER" and under["pos_m"][2] < -0.25, under
            texts = page.evaluate("document.getElementById('texts').textContent")
            assert "underwater" in texts, texts
            page.screenshot(path=str(out / "tlog-underwater.png"))
            assert not b.errors, b.errors
            b.close()
        finally:
            proc.terminate()
            proc.wait(10)
