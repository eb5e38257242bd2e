"""`render`: a recorded run's bag becomes an MP4 (frame count, size, not black, the arm moves) and a strip.

The bag is written with the package's bag helpers the way the recorders write theirs:
JointState on /joint_states (the arm swinging its first joint), the cup's state, the
stick, the sim's status and a task event. Renders are tiny (160x120, 5 fps, 2 s).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from actionmap_teleop.robot.panda import READY_POSE
from actionmap_teleop.ros.bag import joy_message, make_stamp, typestore, write_messages
from actionmap_teleop.sim.panda_sim import JOINT_NAMES

REPO = Path(__file__).resolve().parents[1]
DURATION_S, FPS, W, H = 2.0, 5.0, 160, 120


def _string(text: str):
    return typestore().types["std_msgs/msg/String"](data=text)


def write_run_bag(path: Path, duration: float = DURATION_S, rate_hz: float = 50.0) -> Path:
    types = typestore().types
    t0 = 1_000_000_000_000
    messages = [("/run_info", "std_msgs/msg/String", t0, _string(json.dumps({"interface": "scn"})))]
    for k in range(int(duration * rate_hz) + 1):
        t = t0 + int(k * 1e9 / rate_hz)
        q = np.concatenate([READY_POSE, [0.04, 0.04]])
        q[0] = 1.2 * k / (duration * rate_hz)  # swing the base joint by 1.2 rad
        header = types["std_msgs/msg/Header"](stamp=make_stamp(t), frame_id="")
        state = types["sensor_msgs/msg/JointState"](header=header, name=list(JOINT_NAMES), position=q,
                                                    velocity=np.zeros(9), effort=np.zeros(0))
        messages.append(("/joint_states", "sensor_msgs/msg/JointState", t, state))
        if k % 5 == 0:
            messages.append(("/action", "sensor_msgs/msg/Joy", t, joy_message(t, [0.0, 0.8], [])))
            cup = {"t": t * 1e-9, "cup": "cup", "position": [0.5, -0.25, 0.2], "quaternion": [1, 0, 0, 0],
                   "tilt": 0.0, "held": False, "location": "blue_box", "clearance": 0.0,
                   "contents": {"cup": 1.0 - k / (duration * rate_hz)}, "resets": 0}
            messages.append(("/cup_state", "std_msgs/msg/String", t, _string(json.dumps(cup))))
    event = {"event": "cup_picked", "t": 1.0, "trial": 1}
    messages.append(("/task/events", "std_msgs/msg/String", t0 + 1_000_000_000, _string(json.dumps(event))))
    write_messages(path, sorted(messages, key=lambda m: m[2]))
    return path


def render(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "actionmap_teleop.cli.render", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=240)


def test_a_bag_renders_to_an_mp4_and_a_strip(tmp_path: Path) -> None:
    import imageio.v3 as iio

    bag = write_run_bag(tmp_path / "run_bag")
    video, strip = tmp_path / "run.mp4", tmp_path / "strip.png"
    done = render(str(bag), "-o", str(video), "--fps", f"{FPS:g}", "--size", f"{W}x{H}",
                  "--strip", str(strip), "--strip-frames", "3", "--strip-size", "80x60", "--quiet")
    assert done.returncode == 0, done.stderr
    assert "frames/s with" in done.stdout  # the speed is reported at the end
    frames = iio.imread(video)
    assert frames.shape == (int(DURATION_S * FPS) + 1, H, W, 3)
    for frame in frames[[0, -1]]:
        assert frame.mean() > 40 and frame.std() > 20, "a black or flat frame"
    first, last = frames[0].astype(int), frames[-1].astype(int)
    assert np.abs(first - last).mean() > 2, "the arm did not move between the first and the last frame"
    image = iio.imread(strip)
    assert image.shape == (60, 3 * 80 + 2 * 2, 3) and image.std() > 20


def test_a_bag_without_joint_states_is_a_clear_error(tmp_path: Path) -> None:
    bag = tmp_path / "joy_only"
    write_messages(bag, [("/joy", "sensor_msgs/msg/Joy", 1, joy_message(1, [0.0, 0.0], []))])
    done = render(str(bag), "-o", str(tmp_path / "x.mp4"))
    assert done.returncode == 1
    assert "no sensor_msgs/msg/JointState on /joint_states" in done.stderr


@pytest.mark.parametrize("size", ["161x120", "640", "0x0"])
def test_bad_sizes_are_refused(size: str) -> None:
    from actionmap_teleop.sim.render import parse_size

    with pytest.raises(ValueError, match="WIDTHxHEIGHT"):
        parse_size(size)
