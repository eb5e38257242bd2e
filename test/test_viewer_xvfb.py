"""The live viewer for real: `sim_robot` with viewer:=true under Xvfb shows the arm on the screen.

Starts `Xvfb :N`, runs the sim_robot node (as its executable runs it) with `viewer:=true`
on that display, and takes screenshots of the root window with `xwd` until one shows the
scene: MuJoCo's passive viewer needs GLX, which Xvfb offers through Mesa (llvmpipe). The
arm is the one large white blob of the picture (the UI's white text is small glyphs), and
the table's colour is there. Skipped, with the reason, when Xvfb or xwd is missing.
"""

from __future__ import annotations

import os
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
LOAD_TIMEOUT_S = 90.0  # the viewer compiles its GL scene slowly on a busy software renderer
ARM_BLOB_PX = 3000


def read_xwd(data: bytes) -> np.ndarray:
    """An X window dump (ZPixmap, 24 or 32 bits per pixel, TrueColor) as (h, w, 3) RGB."""
    header = struct.unpack(">25I", data[:100])
    header_size, width, height = header[0], header[4], header[5]
    byte_order, bits_per_pixel, bytes_per_line, ncolors = header[7], header[11], header[12], header[19]
    assert header[2] == 2, "not a ZPixmap dump"
    step = bits_per_pixel // 8
    start = header_size + 12 * ncolors
    rows = np.frombuffer(data[start:start + bytes_per_line * height], np.uint8)
    rows = rows.reshape(height, bytes_per_line)
    pixels = rows[:, :width * step].reshape(height, width, step)
    rgb = pixels[..., [2, 1, 0]] if byte_order == 0 else pixels[..., [step - 3, step - 2, step - 1]]
    return np.ascontiguousarray(rgb)


def arm_blob(image: np.ndarray) -> int:
    """Pixels of the largest connected patch of bright, grey-white colour (the Panda's links)."""
    from scipy import ndimage

    a = image.astype(int)
    bright = (a.min(axis=2) > 170) & (a.max(axis=2) - a.min(axis=2) < 30)
    labels, n = ndimage.label(bright)
    return int(np.bincount(labels.ravel())[1:].max()) if n else 0


def table_pixels(image: np.ndarray) -> int:
    """Pixels of the table's wood colour (rgba 0.55 0.4 0.28, lit): red > green > blue, clearly."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return int(((r - g > 20) & (g - b > 20) & (r > 100)).sum())


def _free_display() -> int:
    for n in range(90, 140):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    pytest.skip("no free X display number in :90..:139")


def _stop(proc: subprocess.Popen, sig: int = signal.SIGINT) -> None:
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.mark.timeout(240)
def test_the_viewer_shows_the_arm_under_xvfb(tmp_path: Path) -> None:
    for tool in ("Xvfb", "xwd"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed (Debian: apt-get install xvfb x11-apps; .ci/run does it)")
    display = _free_display()
    xvfb = subprocess.Popen(["Xvfb", f":{display}", "-screen", "0", "1280x720x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sim = None
    try:
        deadline = time.monotonic() + 10
        while not Path(f"/tmp/.X11-unix/X{display}").exists():
            assert xvfb.poll() is None, "Xvfb exited at start"
            assert time.monotonic() < deadline, "Xvfb did not open its socket"
            time.sleep(0.1)
        env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
        env.update(DISPLAY=f":{display}", PYTHONPATH=str(REPO))
        log = (tmp_path / "sim_robot.log").open("w")
        sim = subprocess.Popen([sys.executable, "-m", "actionmap_teleop.nodes.sim_robot", "--ros-args",
                                "-p", "viewer:=true"], env=env, stdout=log, stderr=subprocess.STDOUT)
        best, image = 0, None
        deadline = time.monotonic() + LOAD_TIMEOUT_S
        while time.monotonic() < deadline:
            time.sleep(2.0)
            log_text = (tmp_path / "sim_robot.log").read_text()
            assert sim.poll() is None, "sim_robot exited:\n" + log_text[-2000:]
            shot = subprocess.run(["xwd", "-root", "-silent", "-display", f":{display}"], capture_output=True,
                                  timeout=30)
            assert shot.returncode == 0, shot.stderr.decode()
            image = read_xwd(shot.stdout)
            best = arm_blob(image)
            if best >= ARM_BLOB_PX and table_pixels(image) > 2000:
                break
        if image is not None:
            from PIL import Image

            Image.fromarray(image).save(tmp_path / "screen.png")
        text = (tmp_path / "sim_robot.log").read_text()
        assert "cannot open the MuJoCo viewer" not in text, text[-2000:]
        assert best >= ARM_BLOB_PX, f"no arm on the screen (largest white patch {best} px); see {tmp_path}"
        assert table_pixels(image) > 2000, f"the scene (the table) is not drawn; see {tmp_path}"
        assert image.std() > 30
    finally:
        if sim is not None:
            _stop(sim)
        _stop(xvfb, signal.SIGTERM)
    assert sim.returncode in (0, -signal.SIGINT), f"sim_robot did not stop cleanly ({sim.returncode})"
