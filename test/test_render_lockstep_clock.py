"""A lockstep run's bag (/run_info "tick_s") plays on the sim's clock: joint state i at i * tick_s,
the other streams where they fell between joint states, however unevenly the machine ran."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from test_render_video import _string

from actionmap_teleop.robot.panda import READY_POSE
from actionmap_teleop.ros.bag import joy_message, make_stamp, typestore, write_messages
from actionmap_teleop.sim.panda_sim import JOINT_NAMES
from actionmap_teleop.sim.run_log import load_run


def uneven_bag(path: Path, info: dict) -> Path:
    """10 joint states at uneven wall times (a loaded machine), a Joy halfway between states 4 and 5."""
    types = typestore().types
    wall_ms = [0, 3, 5, 20, 21, 40, 41, 42, 90, 91]
    t0 = 1_000_000_000_000
    messages = [("/run_info", "std_msgs/msg/String", t0, _string(json.dumps(info)))]
    for ms in wall_ms:
        t = t0 + ms * 1_000_000
        header = types["std_msgs/msg/Header"](stamp=make_stamp(t), frame_id="")
        q = np.concatenate([READY_POSE, [0.04, 0.04]])
        state = types["sensor_msgs/msg/JointState"](header=header, name=list(JOINT_NAMES), position=q,
                                                    velocity=np.zeros(9), effort=np.zeros(0))
        messages.append(("/joint_states", "sensor_msgs/msg/JointState", t, state))
    t_joy = t0 + 30_000_000  # between states 4 (21 ms) and 5 (40 ms)
    messages.append(("/joy", "sensor_msgs/msg/Joy", t_joy, joy_message(t_joy, [0.5, 0.0], [])))
    write_messages(path, sorted(messages, key=lambda m: m[2]))
    return path


def test_a_lockstep_run_is_on_the_sim_clock(tmp_path: Path) -> None:
    run = load_run(uneven_bag(tmp_path / "lockstep", {"interface": "scn", "tick_s": 0.01}))
    np.testing.assert_allclose(run.t, np.arange(10) * 0.01)
    (t_joy,) = run.stream("/joy").t
    assert 0.04 < t_joy < 0.05  # between ticks 4 and 5
    assert abs(run.duration - 0.09) < 1e-12


def test_any_other_run_keeps_the_bag_times(tmp_path: Path) -> None:
    run = load_run(uneven_bag(tmp_path / "realtime", {"interface": "scn"}))
    np.testing.assert_allclose(run.t, np.array([0, 3, 5, 20, 21, 40, 41, 42, 90, 91]) * 1e-3)
    np.testing.assert_allclose(run.stream("/joy").t, [0.03])
