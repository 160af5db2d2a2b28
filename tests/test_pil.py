"""Issue 21: ground stations fly the firmware running in QEMU's STM32F405 (`sitl run --pil`)
exactly as the host build: MAVSDK's cross-surface mission, at 5x real time. Every command and
frame of the image is checked against the host build step for step (a difference ends the run);
the SITL prints the image's budget report at the end. Needs qemu-system-arm and the firmware-pil
image (scripts/test.sh installs and builds both; docs/pil.md)."""

import asyncio
import os
import subprocess

import pytest

import mavsdk_mission
from uauv.harness import sitl_binary


@pytest.mark.sitl(speedup=5, args=["--pil"])
def test_mavsdk_cross_surface_mission_with_the_firmware_in_qemu(mavsdk_sitl):
    v = mavsdk_sitl.vehicle
    log = []
    report = asyncio.run(mavsdk_mission.fly(mavsdk_sitl.url, clock=lambda: v.sim_time_s,
                                            log=log.append, timeout_s=400.0))
    transcript = "\n".join(log)
    assert report.get("finished"), transcript
    assert report["progress"][-1][0] == report["progress"][-1][1] == 6, report["progress"]
    deepest = -min(alt for (_n, _e, alt) in mavsdk_mission.CROSS_SURFACE)
    assert report["max_depth_m"] >= deepest - 0.75, report["max_depth_m"]
    assert -0.3 <= report["final_relative_alt_m"] <= 0.3, report["final_relative_alt_m"]
    assert not v.armed
    # The run ends cleanly: the image agreed with the host build to the last step and reported.
    sitl = mavsdk_sitl.sitl
    assert sitl.stop() == 0, sitl.stderr_tail()
    out = sitl.stdout_text()
    assert "firmware: the PIL image in QEMU netduinoplus2" in out, out
    assert "PIL budget" in out and "WATER" in out and "AIR" in out, out


def test_pil_without_qemu_says_how_to_install_it(tmp_path):
    # GIVEN a PATH without qemu-system-arm
    env = dict(os.environ, PATH=str(tmp_path))
    # WHEN a scenario is flown with --pil
    p = subprocess.run([str(sitl_binary()), "scenario", "cross-medium", "--pil", "--no-plots",
                        "--out", str(tmp_path / "out")], env=env, capture_output=True, text=True,
                       timeout=60)
    # THEN it fails, saying what is missing and how to install it
    assert p.returncode != 0
    assert "qemu-system-arm" in p.stderr and "apt-get install qemu-system-arm" in p.stderr, p.stderr
