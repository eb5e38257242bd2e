"""The bundled maps load and validate, are small, and a 2-D action means planar hand motion."""

import numpy as np
import pytest
import torch

from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE, PandaKinematics

torch.set_num_threads(1)


@pytest.mark.parametrize("kind", ["scn", "scl", "ae"])
def test_bundled_map(kind):
    path = model_file(f"{kind}.pt")
    assert path.stat().st_size < 1.5e6
    amap = load_map(path, ARM_JOINTS)
    meta = amap.metadata
    assert (meta.kind, meta.sample_period, meta.stride, meta.max_action_norm) == (kind, 0.01, 3, 1.0)
    assert 60_000 < amap.parameter_count < 75_000

    kin = PandaKinematics()
    rng = np.random.default_rng(0)
    for q in [READY_POSE, READY_POSE + 0.05 * rng.standard_normal(7)]:
        jac = kin.jacobian(q)
        hand = []
        for theta in np.arange(8) * np.pi / 4:
            twist = jac @ amap.joint_velocity(q, np.array([np.cos(theta), np.sin(theta)]))
            speed = np.linalg.norm(twist[:2])
            assert 0.05 < speed < 0.5  # m/s at full deflection, like the demonstrations (~0.2)
            assert abs(twist[2]) < 0.1 * speed  # planar
            assert np.abs(twist[3:]).max() < 0.1  # rad/s: the hand barely turns
            hand.append(twist[:2] / speed)
        ex, ey = hand[0], hand[2]  # stick right and stick forward
        assert abs(ex[0] * ey[1] - ex[1] * ey[0]) > 0.5  # the two axes move the hand in different directions
    if kind == "scn":
        a = np.array([0.4, -0.7])
        np.testing.assert_allclose(amap(READY_POSE, a), -amap(READY_POSE, -a), atol=1e-9)
        np.testing.assert_array_equal(amap(READY_POSE, np.zeros(2)), np.zeros(7))
