"""The bundled joystick recording bags/demo_joy is what scripts/record_demo_joy_bag.py documents:
a lockstep run of the simulated user, one Joy per sim tick, the gripper pressed to grasp and release."""

import numpy as np

from actionmap_teleop.resources import package_dir
from actionmap_teleop.ros.bag import read_joy_bag


def test_demo_bag_is_one_joy_per_tick_of_a_whole_task():
    samples = read_joy_bag(package_dir("bags", "demo_joy"))
    t = np.array([s.t_ns for s in samples]) * 1e-9
    axes = np.array([s.axes for s in samples])
    buttons = np.array([s.buttons for s in samples])
    assert 10.0 <= t[-1] - t[0] <= 60.0  # a demo, not a marathon (record_demo_joy_bag's TIME_LIMIT_S)
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-6)  # one per tick of the 100 Hz sim
    assert axes.shape[1] == 6 and buttons.shape[1] == 12  # the Logitech layout of config/joy_input.yaml
    assert np.all(np.isfinite(axes)) and np.all(np.abs(axes) <= 1.0)
    assert np.abs(axes[:, :2]).max() > 0.5  # the stick was used
    presses = np.sum(np.diff(buttons, axis=0) > 0, axis=0)
    assert presses[0] == 2 and presses[1:].sum() == 0  # the gripper button: grasp, then release
