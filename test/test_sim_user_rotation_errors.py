"""The greedy user's batched rotation error: for R* = Rot(u, θ) R it is θ u, row by row,
at every branch (θ ~ 0, ordinary, near π) in one batch."""

from __future__ import annotations

import math

import numpy as np

from actionmap_teleop.sim_user.plan import rotation_about, rotation_error, rotation_errors


def test_rotation_errors_give_the_axis_times_the_angle() -> None:
    rng = np.random.default_rng(3)
    angles = [0.0, 1e-9, 1e-3, 0.5, 2.0, 3.0, math.pi - 1e-8]
    axes = rng.standard_normal((len(angles), 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    start = rotation_about(np.array([0.3, -0.2, 0.9]), 0.7)
    rotations = np.array([start] * len(angles))
    target = [rotation_about(u, a) @ start for u, a in zip(axes, angles, strict=True)]
    for k, (u, a) in enumerate(zip(axes, angles, strict=True)):
        got = rotation_errors(rotations, target[k])[k]
        want = u * a
        if a > 3.0:  # near pi the axis is known up to its sign
            want = want if got @ want > 0 else -want
        assert np.allclose(got, want, atol=1e-6), (a, got, want)
        assert np.array_equal(rotation_error(start, target[k]), got)
