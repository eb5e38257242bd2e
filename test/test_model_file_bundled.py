"""The bundled maps (trained by `train` on the scripted cup-task demos) load and validate, are
small, and a full stick deflection at the home pose moves the hand at demonstrated speeds,
the two stick axes in different directions."""

import numpy as np
import pytest
import torch

from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE, PandaKinematics

torch.set_num_threads(1)


@pytest.mark.parametrize("name", ["scn", "scn_loss", "scl", "ae", "ae_loss"])
def test_bundled_map(name):
    kind = name.split("_")[0]
    path = model_file(f"{name}.pt")
    assert path.stat().st_size < 1.5e6
    amap = load_map(path, ARM_JOINTS)
    meta = amap.metadata
    assert (meta.kind, meta.sample_period, meta.stride, meta.max_action_norm) == (kind, 0.01, 3, 1.0)
    assert meta.training["odd_loss"] is name.endswith("_loss")
    assert 60_000 < amap.parameter_count < 75_000

    kin = PandaKinematics()
    rng = np.random.default_rng(0)
    for q in [READY_POSE, READY_POSE + 0.05 * rng.standard_normal(7)]:
        jac = kin.jacobian(q)
        rest = amap.joint_velocity(q, np.zeros(2))  # AE is not exactly zero there (mapper's zero_offset)
        hand = []
        for theta in np.arange(8) * np.pi / 4:
            twist = jac @ (amap.joint_velocity(q, np.array([np.cos(theta), np.sin(theta)])) - rest)
            speed = np.linalg.norm(twist[:3])
            assert 0.05 < speed < 1.5, (theta, speed)  # m/s at full deflection (demos peak ~0.5-1)
            hand.append(twist[:3] / speed)
        # Stick right and stick forward move the hand in clearly different directions.
        assert np.linalg.norm(np.cross(hand[0], hand[2])) > 0.3
    if kind in ("scn", "scl"):  # odd by construction
        a = np.array([0.4, -0.7])
        np.testing.assert_allclose(amap(READY_POSE, a), -amap(READY_POSE, -a), atol=1e-7)
        np.testing.assert_array_equal(amap(READY_POSE, np.zeros(2)), np.zeros(7))
