"""`teleop --robot ur5`: the real executable runs the whole loop on the UR5 and its video shows it.

The mode-switching simulated user drives the UR5 for 10 s; the run's bag names the robot
(/run_info "robot": "ur5") and `render` draws the arm the bag names: the video's first frame
matches a render of the bag on the UR5 much better than one on the Panda. A frame is kept in
/tmp/teleop_ur5.png to look at. Each bundled map and recording is one arm's: the Panda's map
given to a UR5 run is refused in the mapper's one line, and an arm of the user's own profile
file, which has no bundled recording, is told how to drive it in teleop's, neither with a
traceback. (test_teleop_arm_demo.py replays the UR5's, UR10's and xArm7's own recordings.)
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_teleop_video import _teleop

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
FRAME_PNG = Path("/tmp/teleop_ur5.png")




def _run(cwd: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([_teleop(), *args], cwd=cwd, env=ENV, capture_output=True, text=True,
                          timeout=timeout)


def _first_frame(bag: Path, robot: str, out: Path) -> np.ndarray:
    """The bag's frame at t = 0 drawn by `render` on `robot` (a one-frame strip, the video's size)."""
    from PIL import Image

    done = subprocess.run([sys.executable, "-m", "actionmap_teleop.cli.render", str(bag), "--no-video",
                           "--strip", str(out), "--strip-frames", "1", "--strip-size", "160x120",
                           "--robot", robot], cwd=REPO, env=ENV, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]
    return np.asarray(Image.open(out).convert("RGB"), dtype=float)


@pytest.mark.timeout(600)  # 10 s of run, then the video: 240 s on a loaded 2-core machine
def test_teleop_drives_and_renders_the_ur5(tmp_path: Path) -> None:
    import imageio.v3 as iio
    from PIL import Image

    from actionmap_teleop.sim.run_log import load_run

    video = tmp_path / "out.mp4"
    done = _run(tmp_path, "--robot", "ur5", "--map", "mode_switching", "--user", "sim", "--duration", "10",
                "--video", str(video), "--video-size", "160x120", timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert f"video: {video}" in done.stdout, done.stdout
    bag = tmp_path / "out_bag"
    run = load_run(bag)
    assert run.info["robot"] == "ur5" and run.info["interface"] == "mode_switching", run.info
    assert "shoulder_pan_joint" in run.joint_names and "ur5_finger_joint1" in run.joint_names, run.joint_names
    assert not any(n.startswith("panda_") for n in run.joint_names), run.joint_names
    frames = iio.imread(video)
    assert frames.shape[1:] == (120, 160, 3)
    Image.fromarray(frames[len(frames) // 2]).save(FRAME_PNG)  # mid-run, to look at
    first = frames[0].astype(float)
    on_ur5 = np.abs(first - _first_frame(bag, "ur5", tmp_path / "ur5.png")).mean()
    on_panda = np.abs(first - _first_frame(bag, "panda", tmp_path / "panda.png")).mean()
    assert on_ur5 < 0.5 * on_panda, (on_ur5, on_panda)


def test_teleop_refuses_the_panda_map_on_the_ur5(tmp_path: Path) -> None:
    done = _run(tmp_path, "--robot", "ur5", "--map", "scn", "--model", str(REPO / "models" / "scn.pt"))
    assert done.returncode != 0
    assert "Traceback" not in done.stderr, done.stderr
    refusals = [line for line in done.stderr.splitlines() if "refusing it" in line]
    assert len(refusals) == 1, done.stderr
    line = refusals[0]
    assert line.startswith("teleop: cannot start: map scn.pt was trained for panda"), line
    assert "this mapper drives ur5" in line, line


def test_teleop_wants_a_recording_for_an_arm_of_the_users_own(tmp_path: Path) -> None:
    profile = tmp_path / "my_arm.yaml"  # the user's own profile: a UR5 under another name
    text = (REPO / "config" / "robots" / "ur5.yaml").read_text()
    profile.write_text(text.replace("\nname: ur5\n", "\nname: my_arm\n"))
    done = _run(tmp_path, "--robot", str(profile), "--map", "mode_switching")
    assert done.returncode != 0
    assert "Traceback" not in done.stderr, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("teleop:")]
    assert len(errors) == 1, done.stderr
    assert errors[0].startswith("teleop: cannot start: no bundled joystick recording for robot my_arm"), \
        errors
    assert errors[0].endswith("use --user sim, or --bag DIR with a recording made on that arm"), errors
