"""cartesian.hold without ROS: a Cartesian mode holds the DOFs it does not move.

Each mode is pushed at full deflection for 5 s from the ready pose, integrated with Euler
steps at 100 Hz through `CartesianHold.step` (the function mode_switch calls each period),
in both directions of both axes: pushes that run into the edge of the workspace (XY
forward, XZ/YZ up: the arm stretches out) and into joint limits included. Open loop (issue
15: "XY forward: x 0.31 -> 0.78 m, z 0.59 -> 0.45 m") the hand gave up z for reach.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from actionmap_teleop.cartesian import (
    MODES,
    CartesianHold,
    HoldSettings,
    Mode,
    Scales,
    condition_number,
    singularity_scale,
    twist_from_axes,
)
from actionmap_teleop.robot.panda import READY_POSE, PandaKinematics

SCALES = Scales(linear=0.1, angular=0.5)  # config/mode_switch.yaml
SETTINGS = HoldSettings(max_correction=(SCALES.linear, SCALES.angular))  # the YAML's defaults
DT, STEPS = 0.01, 500  # 5 s at 100 Hz, as the node runs
HELD_POSITION, HELD_ANGLE = 5e-3, np.radians(1.0)  # drift bounds of the held DOFs (m, rad)
PUSHES = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]  # (left/right, up/down) at full deflection


@pytest.fixture(scope="module")
def kin() -> PandaKinematics:
    return PandaKinematics()


def motion(kin: PandaKinematics, q: np.ndarray, start: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(dx, dy, dz, rx, ry, rz) since `start`: displacement and base-frame rotation vector."""
    p, r = kin.forward(q)
    return np.concatenate([p - start[0], pin.log3(r @ start[1].T)])


def push(kin: PandaKinematics, mode: Mode, h: float, v: float, settings: HoldSettings = SETTINGS,
         steps: int = STEPS) -> dict:
    """Integrate q += qdot dt; the largest |motion| of each DOF on the way, the final state."""
    q = READY_POSE.copy()
    start = kin.forward(q)
    hold = CartesianHold(kin)
    twist = twist_from_axes(mode, h, v, SCALES)
    worst, qdots, steps_done = np.zeros(6), [], []
    for _ in range(steps):
        step = hold.step(q, mode, twist, settings, DT)
        qdots.append(step.velocity)
        steps_done.append(step)
        q = q + DT * step.velocity
        worst = np.maximum(worst, np.abs(motion(kin, q, start)))
    return {"q": q, "worst": worst, "motion": motion(kin, q, start), "qdot": np.array(qdots),
            "steps": steps_done, "twist": twist}


@pytest.mark.parametrize("h,v", PUSHES, ids=["left", "right", "up", "down"])
@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.label)
def test_a_five_second_push_holds_the_other_dofs(kin: PandaKinematics, mode: Mode, h: float,
                                                 v: float) -> None:
    run = push(kin, mode, h, v)
    q, qdot, worst, twist = run["q"], run["qdot"], run["worst"], run["twist"]
    assert np.all(np.isfinite(qdot)) and np.all(np.isfinite(q))
    assert np.all(np.abs(qdot) <= kin.limits.velocity + 1e-12), "joint velocity limits exceeded"
    assert np.all(q >= kin.limits.lower - 1e-9) and np.all(q <= kin.limits.upper + 1e-9), q
    driven = int(np.flatnonzero(twist)[0])
    end = run["motion"]
    assert end[driven] * np.sign(twist[driven]) > (0.15 if driven < 3 else 1.0), f"{mode.label}: {end}"
    # The mode's four held DOFs, and its other axis too: the stick does not drive it.
    held = [i for i in range(6) if i != driven]
    assert set(held) >= set(range(6)) - set(mode.dofs)
    position = max((worst[i] for i in held if i < 3), default=0.0)
    angle = max((worst[i] for i in held if i >= 3), default=0.0)
    push_name = f"{mode.label} {h:+g},{v:+g}"
    assert position < HELD_POSITION, f"{push_name}: held position drifted {position * 1e3:.2f} mm"
    assert angle < HELD_ANGLE, f"{push_name}: held orientation drifted {np.degrees(angle):.3f} deg"


def test_pushing_out_to_the_workspace_edge_halts_and_backing_out_is_not_slowed(
        kin: PandaKinematics) -> None:
    run = push(kin, Mode.XY, 0.0, 1.0, steps=700)
    last = run["steps"][-1]
    assert last.singularity_scale < 0.05 and np.linalg.norm(last.velocity) < 0.02, last  # halted at the edge
    assert condition_number(kin, run["q"]) <= SETTINGS.hard_stop_singularity_threshold + 0.5
    assert abs(run["motion"][2]) < HELD_POSITION  # z was not traded for reach
    scales = [s.singularity_scale for s in run["steps"]]
    assert all(b <= a + 1e-9 for a, b in zip(scales, scales[1:], strict=False)), "the slowdown is monotonic"
    # Stick back: away from the singularity, full speed at once.
    backwards = twist_from_axes(Mode.XY, 0.0, -1.0, SCALES)
    back = CartesianHold(kin).step(run["q"], Mode.XY, backwards, SETTINGS, DT)
    assert back.singularity_scale == 1.0 and np.linalg.norm(back.velocity) > 0.1


def test_no_stick_no_motion_and_the_reference_is_forgotten(kin: PandaKinematics) -> None:
    hold = CartesianHold(kin)
    twist = twist_from_axes(Mode.XY, 0.0, 1.0, SCALES)
    hold.step(READY_POSE, Mode.XY, twist, SETTINGS, DT)
    assert hold.reference is not None
    displaced = READY_POSE + np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0])  # the hand is off its reference
    idle = hold.step(displaced, Mode.XY, np.zeros(6), SETTINGS, DT)
    assert not np.any(idle.velocity) and hold.reference is None  # no correction without input
    assert not np.any(hold.step(READY_POSE, Mode.XY, np.full(6, np.nan), SETTINGS, DT).velocity)
    q = READY_POSE.copy()
    q[3] = np.inf
    assert not np.any(hold.step(q, Mode.XY, twist, SETTINGS, DT).velocity)


def test_held_dofs_are_pulled_back_to_the_latched_pose(kin: PandaKinematics) -> None:
    hold = CartesianHold(kin)
    twist = twist_from_axes(Mode.XY, 0.0, 1.0, SCALES)  # forward: x driven, the rest held
    hold.step(READY_POSE, Mode.XY, twist, SETTINGS, DT)
    p0, _ = kin.forward(READY_POSE)
    q = READY_POSE + np.array([0.0, 0.03, 0.0, 0.0, 0.0, 0.0, 0.0])  # shoulder: x and z change
    p, _ = kin.forward(q)
    step = hold.step(q, Mode.XY, twist, SETTINGS, DT)
    assert step.error[0] == 0.0  # the driven DOF follows the hand
    np.testing.assert_allclose(step.error[1:3], (p0 - p)[1:3], atol=1e-12)
    np.testing.assert_allclose(step.twist, twist + SETTINGS.hold_gain * step.error)
    # A new mode latches the pose it starts from.
    step = hold.step(q, Mode.XZ, twist_from_axes(Mode.XZ, 0.0, 1.0, SCALES), SETTINGS, DT)
    np.testing.assert_allclose(step.error, 0.0, atol=1e-12)


def test_the_correction_is_capped_at_full_stick_speed(kin: PandaKinematics) -> None:
    hold = CartesianHold(kin)
    twist = twist_from_axes(Mode.YAW_PITCH, 1.0, 0.0, SCALES)
    hold.step(READY_POSE, Mode.YAW_PITCH, twist, SETTINGS, DT)
    far = READY_POSE + np.array([0.0, 0.3, 0.0, -0.3, 0.0, 0.0, 0.0])  # 10+ cm off: a large error
    step = hold.step(far, Mode.YAW_PITCH, twist, SETTINGS, DT)
    correction = step.twist - twist
    assert np.linalg.norm(correction[:3]) == pytest.approx(SCALES.linear)
    assert np.linalg.norm(correction[3:]) <= SCALES.angular + 1e-12


def test_singularity_scale_ramps_between_the_thresholds() -> None:
    assert singularity_scale(8.0, 17.0, 30.0) == 1.0
    assert singularity_scale(17.0, 17.0, 30.0) == 1.0
    assert singularity_scale(23.5, 17.0, 30.0) == pytest.approx(0.5)
    assert singularity_scale(30.0, 17.0, 30.0) == 0.0
    assert singularity_scale(float("inf"), 17.0, 30.0) == 0.0
    assert singularity_scale(float("nan"), 17.0, 30.0) == 0.0
    assert singularity_scale(20.0, 20.0, 20.0) == 0.0 and singularity_scale(19.0, 20.0, 20.0) == 1.0


def test_open_loop_settings_are_the_old_resolved_rate_step(kin: PandaKinematics) -> None:
    # hold_gain 0 and thresholds out of reach: the open-loop DLS + joint-limit step of before.
    from actionmap_teleop.cartesian import joint_velocity_from_twist
    from actionmap_teleop.safety.limits import safe_velocity

    open_loop = HoldSettings(hold_gain=0.0, lower_singularity_threshold=1e9,
                             hard_stop_singularity_threshold=1e9)
    q = READY_POSE + 0.1
    twist = twist_from_axes(Mode.XZ, 0.4, -0.8, SCALES)
    old, _ = joint_velocity_from_twist(kin, q, twist)
    old = safe_velocity(q, old, kin.limits, open_loop.joint_limit_margin, DT).velocity
    np.testing.assert_allclose(CartesianHold(kin).step(q, Mode.XZ, twist, open_loop, DT).velocity, old)
