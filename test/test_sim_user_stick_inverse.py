"""The simulated user's stick model inverts the Joy mapping: the interface receives what it chose."""

from __future__ import annotations

import numpy as np
import pytest

from actionmap_teleop.joy.mapping import JoyMapping, apply_deadzone
from actionmap_teleop.sim_user.stick import StickModel, joy_input_mapping, mode_switch_settings

MAPPINGS = [
    joy_input_mapping(),  # the package's config/joy_input.yaml
    JoyMapping(axes=(3, 1), scale=(0.5, 2.0), invert=(True, False), deadzone=0.2, max_norm=1.0),
]


@pytest.mark.parametrize("mapping", MAPPINGS)
def test_joy_input_receives_the_chosen_action(mapping):
    rng = np.random.default_rng(0)
    stick = StickModel(mapping, n_axes=6)
    for _ in range(200):
        a = rng.uniform(-1, 1, 2)
        a *= min(1.0, rng.uniform(0, 1) / max(np.linalg.norm(a), 1e-9))  # inside the unit disc
        a *= np.asarray(mapping.scale)  # a reachable action under this mapping's scales
        if np.linalg.norm(a) > mapping.max_norm:
            a = a * mapping.max_norm / np.linalg.norm(a)
        axes = stick.axes(a)
        assert len(axes) == 6 and all(-1.0 <= v <= 1.0 for v in axes)
        np.testing.assert_allclose(mapping.map(axes, []), a, atol=1e-9)


def test_zero_is_centred_and_small_values_clear_the_dead_zone():
    mapping = joy_input_mapping()
    stick = StickModel(mapping)
    assert stick.axes([0.0, 0.0]) == [0.0, 0.0]
    axes = stick.axes([0.01, -0.01])
    assert abs(axes[0]) > mapping.deadzone and abs(axes[1]) > mapping.deadzone
    np.testing.assert_allclose(mapping.map(axes, []), [0.01, -0.01], atol=1e-12)


def test_noise_goes_through_the_dead_zone_and_stays_in_range():
    mapping = joy_input_mapping()
    stick = StickModel(mapping)
    rng = np.random.default_rng(1)
    centred = [mapping.map(stick.axes([0.0, 0.0], noise=0.02, rng=rng), []) for _ in range(200)]
    # 2 % noise rarely leaves a 5 % dead zone
    assert np.mean(np.all(np.asarray(centred) == 0.0, axis=1)) > 0.9
    full = [stick.axes([1.0, 0.0], noise=0.5, rng=rng) for _ in range(200)]
    assert np.all(np.abs(full) <= 1.0)


def test_mode_switch_stick_values_arrive_after_its_dead_zone():
    ms = mode_switch_settings()
    stick = StickModel(ms.mapping)
    for hv in ([0.3, -0.7], [1.0, 1.0], [-0.05, 0.0]):
        axes = stick.axes(hv)
        picked = [axes[ms.mapping.axes[0]], axes[ms.mapping.axes[1]]]
        np.testing.assert_allclose(apply_deadzone(np.asarray(picked), ms.mapping.deadzone), hv, atol=1e-12)
