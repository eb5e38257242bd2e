"""The bundled joystick recording bags/demo_joy has the content scripts/make_demo_joy_bag.py documents."""

import numpy as np

from actionmap_teleop.joy.bag import read_joy_bag
from actionmap_teleop.resources import package_dir


def test_demo_bag_is_a_plausible_session():
    samples = read_joy_bag(package_dir("bags", "demo_joy"))
    t = np.array([s.t_ns for s in samples]) * 1e-9
    axes = np.array([s.axes for s in samples])
    buttons = np.array([s.buttons for s in samples])
    assert 20.0 <= t[-1] - t[0] <= 30.0
    assert np.all(np.diff(t) > 0)
    assert abs(np.median(np.diff(t)) - 0.02) < 1e-3  # 50 Hz
    assert axes.shape[1] == 2 and buttons.shape[1] == 4
    assert np.all(np.abs(axes) <= 1.0)
    # Every direction is visited: up, back, left, right, and a diagonal.
    assert axes[:, 1].max() > 0.7 and axes[:, 1].min() < -0.6
    assert axes[:, 0].max() > 0.6 and axes[:, 0].min() < -0.6
    assert np.any((axes[:, 0] > 0.5) & (axes[:, 1] > 0.5))
    # Smooth: no jump a hand could not make in 20 ms.
    assert np.max(np.abs(np.diff(axes, axis=0))) < 0.15
    # Starts and ends centred (inside joy_input's 0.05 dead zone).
    assert np.all(np.abs(axes[:25]) < 0.05) and np.all(np.abs(axes[-10:]) < 0.05)
    # Presses (rising edges): button 0 once, 1 twice (next mode), 2 once (previous), 3 once.
    presses = np.sum(np.diff(buttons, axis=0) > 0, axis=0)
    assert presses.tolist() == [1, 2, 1, 1]
    assert buttons[-1].tolist() == [0, 0, 0, 0]
