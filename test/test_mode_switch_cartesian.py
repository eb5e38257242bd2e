"""Mode-switching core without ROS: each mode moves exactly its two Cartesian DOFs."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from actionmap_teleop.cartesian import (
    MODES,
    Mode,
    Scales,
    adaptive_damping,
    joint_velocity_from_twist,
    next_mode,
    twist_from_axes,
)
from actionmap_teleop.robot.panda import READY_POSE, PandaKinematics

SCALES = Scales(linear=0.1, angular=0.5)
DT, STEPS = 0.01, 50  # 0.5 s at 100 Hz, as the node runs
MOVED = {"linear": 0.02, "angular": 0.1}  # at least this much in a driven DOF (m, rad)
STILL = {"linear": 1e-3, "angular": 5e-3}  # at most this much in the other DOFs


@pytest.fixture(scope="module")
def kin() -> PandaKinematics:
    return PandaKinematics()


def integrate(kin: PandaKinematics, mode: Mode, ax0: float, ax1: float) -> np.ndarray:
    """Hand displacement (dx, dy, dz, rx, ry, rz) in the base frame after 0.5 s of stick input."""
    q = READY_POSE.copy()
    p0, r0 = kin.forward(q)
    for _ in range(STEPS):
        qdot, _ = joint_velocity_from_twist(kin, q, twist_from_axes(mode, ax0, ax1, SCALES))
        q = q + DT * qdot
    p, r = kin.forward(q)
    # Rotation as a base-frame rotation vector: r = exp([w]) r0.
    return np.concatenate([p - p0, pin.log3(r @ r0.T)])


EXPECTED = {  # mode -> (DOF, sign) for stick left (ax0 = +1) and for stick up (ax1 = +1)
    Mode.XY: ((1, +1), (0, +1)),
    Mode.XZ: ((0, -1), (2, +1)),
    Mode.YZ: ((1, +1), (2, +1)),
    Mode.YAW_PITCH: ((5, +1), (4, +1)),
    Mode.PITCH_ROLL: ((3, -1), (4, +1)),
    Mode.YAW_ROLL: ((5, +1), (3, +1)),
}


def test_six_modes_in_study_order() -> None:
    assert [m.label for m in MODES] == ["xy", "xz", "yz", "yaw_pitch", "pitch_roll", "yaw_roll"]
    assert [m.is_rotation for m in MODES] == [False] * 3 + [True] * 3


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.label)
@pytest.mark.parametrize("axis", [0, 1], ids=["left", "up"])
def test_each_axis_moves_only_its_dof(kin: PandaKinematics, mode: Mode, axis: int) -> None:
    dof, sign = EXPECTED[mode][axis]
    motion = integrate(kin, mode, *((1.0, 0.0) if axis == 0 else (0.0, 1.0)))
    kind = "angular" if dof >= 3 else "linear"
    assert sign * motion[dof] > MOVED[kind], f"{mode.label}: {motion}"
    others = np.delete(np.arange(6), dof)
    pos, rot = [i for i in others if i < 3], [i for i in others if i >= 3]
    assert np.all(np.abs(motion[pos]) < STILL["linear"]), f"{mode.label} position drift: {motion}"
    assert np.all(np.abs(motion[rot]) < STILL["angular"]), f"{mode.label} orientation drift: {motion}"


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.label)
def test_diagonal_moves_both_dofs_and_nothing_else(kin: PandaKinematics, mode: Mode) -> None:
    (d0, s0), (d1, s1) = EXPECTED[mode]
    motion = integrate(kin, mode, 0.7, -0.7)
    kind = "angular" if mode.is_rotation else "linear"
    assert s0 * motion[d0] > 0.5 * MOVED[kind] and -s1 * motion[d1] > 0.5 * MOVED[kind], motion
    others = [i for i in range(6) if i not in (d0, d1)]
    tol = np.array([STILL["linear"] if i < 3 else STILL["angular"] for i in others])
    assert np.all(np.abs(motion[others]) < tol), f"{mode.label}: {motion}"


def test_twist_uses_the_mode_scale_and_clips() -> None:
    np.testing.assert_allclose(twist_from_axes(Mode.XY, 0.0, 2.0, SCALES), [0.1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(twist_from_axes(Mode.YAW_PITCH, -1.0, 0.0, SCALES), [0, 0, 0, 0, 0, -0.5])
    assert not np.any(twist_from_axes(Mode.XZ, float("nan"), 1.0, SCALES))


def test_cycle_wraps_both_ways() -> None:
    assert next_mode(Mode.YAW_ROLL) is Mode.XY
    assert next_mode(Mode.XY, -1) is Mode.YAW_ROLL
    mode = Mode.XY
    for _ in range(len(MODES)):
        mode = next_mode(mode)
    assert mode is Mode.XY
    assert Mode.from_label("Pitch_Roll") is Mode.PITCH_ROLL
    with pytest.raises(ValueError):
        Mode.from_label("xyz")


def test_slows_down_near_a_singularity(kin: PandaKinematics) -> None:
    # Arm almost stretched upwards (elbow at its limit, shoulder and wrist nearly aligned).
    q = np.array([0.0, 0.3, 0.0, -0.07, 0.0, 0.3, 0.785])
    w = kin.manipulability(q)
    assert w < 0.02
    assert adaptive_damping(w, 1e-4, 0.02, 0.05) > adaptive_damping(0.05, 1e-4, 0.02, 0.05) == 1e-4
    twist = np.array([0.1, 0, 0, 0, 0, 0])
    damped, info = joint_velocity_from_twist(kin, q, twist)
    plain, _ = joint_velocity_from_twist(kin, q, twist, singularity_threshold=0.0)
    assert info.damping > 1e-4
    assert np.linalg.norm(damped) < np.linalg.norm(plain)
    # Away from singularities the adaptive term does nothing.
    a, info_ready = joint_velocity_from_twist(kin, READY_POSE, twist)
    b, _ = joint_velocity_from_twist(kin, READY_POSE, twist, singularity_threshold=0.0)
    assert info_ready.damping == 1e-4 and np.allclose(a, b)


def test_joint_velocity_limits_scale_uniformly(kin: PandaKinematics) -> None:
    twist = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 20.0])  # far beyond what the wrist can turn
    qdot, info = joint_velocity_from_twist(kin, READY_POSE, twist)
    unlimited = kin.jacobian(READY_POSE).T @ np.linalg.solve(
        kin.jacobian(READY_POSE) @ kin.jacobian(READY_POSE).T + 1e-4 * np.eye(6), twist)
    assert info.limit_scale < 1.0
    assert np.all(np.abs(qdot) <= kin.limits.velocity + 1e-12)
    np.testing.assert_allclose(qdot, unlimited * info.limit_scale)


def test_bad_input_gives_zero(kin: PandaKinematics) -> None:
    q = READY_POSE.copy()
    q[2] = np.nan
    assert not np.any(joint_velocity_from_twist(kin, q, np.ones(6))[0])
    assert not np.any(joint_velocity_from_twist(kin, READY_POSE, np.full(6, np.inf))[0])
    assert not np.any(joint_velocity_from_twist(kin, READY_POSE, np.ones(5))[0])
