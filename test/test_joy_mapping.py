"""actionmap_teleop.joy.mapping: the pure functions joy_input and the mode switch share."""

import numpy as np
import pytest

from actionmap_teleop.joy.mapping import (
    JoyInputError,
    JoyMapping,
    apply_deadzone,
    button_held,
    clip_norm,
    pick_axes,
)
from actionmap_teleop.status_codes import Problem, StatusCode


def test_apply_deadzone_is_continuous_and_reaches_one():
    v = np.linspace(-1, 1, 2001)
    out = apply_deadzone(v, 0.1)
    assert out[0] == -1.0 and out[-1] == 1.0
    assert np.all(out[np.abs(v) <= 0.1] == 0.0)
    assert np.all(np.diff(out) >= 0) and np.max(np.abs(np.diff(out))) < 2e-3  # monotone, no jump
    assert apply_deadzone(0.55, 0.1) == pytest.approx(0.5)
    assert np.array_equal(apply_deadzone(v, 0.0), v)


def test_pick_axes_and_errors():
    assert pick_axes([0.1, 0.2, 0.3], [2, -1, 0]).tolist() == [0.3, 0.0, 0.1]
    with pytest.raises(JoyInputError, match="needs at least 3") as err:
        pick_axes([0.1, 0.2], [2])
    assert err.value.code is StatusCode.INVALID_INPUT
    assert err.value.problem == Problem(StatusCode.INVALID_INPUT, str(err.value))
    with pytest.raises(JoyInputError, match="nan") as err:
        pick_axes([float("nan")], [0])
    assert err.value.code is StatusCode.NONFINITE_INPUT
    assert pick_axes([float("nan"), 0.5], [1]).tolist() == [0.5]  # unused axes are not checked


def test_clip_norm():
    assert clip_norm(np.array([3.0, 4.0]), 1.0) == pytest.approx([0.6, 0.8])
    assert clip_norm(np.array([0.3, 0.4]), 1.0) == pytest.approx([0.3, 0.4])
    assert clip_norm(np.zeros(2), 1.0).tolist() == [0.0, 0.0]


def test_button_held():
    assert button_held([0, 1], 1) and not button_held([0, 1], 0)
    assert not button_held([1], 3) and not button_held([1], -1)


def test_mapping_validates_its_configuration():
    with pytest.raises(ValueError):
        JoyMapping(axes=(0, 1), scale=(1.0,), invert=(False, False))
    with pytest.raises(ValueError):
        JoyMapping(axes=(0,), scale=(1.0,), invert=(False,), max_norm=-1.0)
    m = JoyMapping(axes=(0, 1), scale=(1.0, 1.0), invert=(False, True), deadzone=0.0, enable_button=0)
    assert m.map([0.5, 0.5], [1]).tolist() == [0.5, -0.5]
    assert m.map([0.5, 0.5], [0]).tolist() == [0.0, 0.0]
    with pytest.raises(JoyInputError):
        m.map([0.5], [0])  # validated even with the deadman released
