"""Near a position limit a joint may move away from its bound, never towards it, and the
whole command is scaled (direction kept) so the hand does not drift."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from actionmap_teleop.control.map_command import MapCommand
from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE, joint_limits
from actionmap_teleop.safety.limits import joint_limit_scale, safe_velocity, scale_text

LIMITS = joint_limits()
MARGIN, DT = 0.1, 0.01
SPAN = LIMITS.upper - LIMITS.lower

unit = st.floats(-0.05, 1.05, allow_nan=False)  # fraction of the joint range; a little beyond on both sides
velocity = st.floats(-5.0, 5.0, allow_nan=False)


def configurations(draw) -> tuple[np.ndarray, np.ndarray]:
    q = LIMITS.lower + np.array([draw(unit) for _ in ARM_JOINTS]) * SPAN
    for i in draw(st.lists(st.integers(0, 6), max_size=3)):  # some joints exactly at a bound
        q[i] = LIMITS.upper[i] if draw(st.booleans()) else LIMITS.lower[i]
    return q, np.array([draw(velocity) for _ in ARM_JOINTS])


@settings(max_examples=100, deadline=None)
@given(st.data())
def test_never_towards_a_near_bound_and_direction_kept(data) -> None:
    q, qdot = data.draw(st.composite(lambda draw: configurations(draw))())
    safe = safe_velocity(q, qdot, LIMITS, MARGIN, DT)
    v = safe.velocity
    assert np.all(np.isfinite(v))
    assert np.all(np.abs(v) <= LIMITS.velocity + 1e-12), "velocity limit exceeded"
    assert 0.0 <= safe.limit_scale <= 1.0
    # One uniform factor: v is qdot scaled, so the direction of the motion is kept.
    total = safe.velocity_scale * safe.limit_scale
    np.testing.assert_allclose(v, qdot * total, atol=1e-12)
    # A joint at or beyond a bound does not move further out; one period never crosses a bound.
    after = q + DT * v
    inside = (q >= LIMITS.lower) & (q <= LIMITS.upper)
    assert np.all(after[inside] <= LIMITS.upper[inside] + 1e-12)
    assert np.all(after[inside] >= LIMITS.lower[inside] - 1e-12)
    assert not np.any((q >= LIMITS.upper) & (v > 0)) and not np.any((q <= LIMITS.lower) & (v < 0))


def test_moving_away_from_a_bound_is_free_towards_it_is_stopped() -> None:
    q = READY_POSE.copy()
    q[3] = LIMITS.upper[3]  # elbow at its upper bound
    away = np.zeros(7)
    away[3], away[1] = -0.5, 0.3
    safe = safe_velocity(q, away, LIMITS, MARGIN, DT)
    np.testing.assert_allclose(safe.velocity, away)
    assert safe.limit_scale == 1.0 and safe.limited_joints == ()

    towards = -away
    safe = safe_velocity(q, towards, LIMITS, MARGIN, DT)
    np.testing.assert_array_equal(safe.velocity, np.zeros(7))  # the whole command, not only joint 4
    assert safe.limited_joints == ("panda_joint4",)


def test_slows_down_inside_the_margin() -> None:
    q = READY_POSE.copy()
    qdot = np.zeros(7)
    qdot[0] = LIMITS.velocity[0]  # full speed towards the upper bound of joint 1
    scales = []
    for d in (0.2, 0.1, 0.05, 0.01, 0.0):
        q[0] = LIMITS.upper[0] - d
        scales.append(joint_limit_scale(q, qdot, LIMITS, MARGIN, DT)[0])
    np.testing.assert_allclose(scales, [1.0, 1.0, 0.5, 0.1, 0.0], atol=1e-9)


def test_map_command_stops_at_a_bound_without_drift() -> None:
    amap = load_map(model_file("scn.pt"))
    command = MapCommand(amap, limit_margin=MARGIN, dt=DT)
    i = int(np.argmax(np.abs(amap.joint_velocity(READY_POSE, np.array([0.0, 1.0])))))
    # Put that joint at the bound its map velocity heads to (whichever stick direction does).
    for a in (np.array([0.0, 1.0]), np.array([0.0, -1.0])):
        for bound in (LIMITS.upper[i], LIMITS.lower[i]):
            q = READY_POSE.copy()
            q[i] = bound
            raw = amap.joint_velocity(q, a)
            if (bound - q[i] + (raw[i] if bound == LIMITS.upper[i] else -raw[i])) > 0:
                break
        else:
            continue
        break
    c = command(q, a)
    assert c.limit_scale == 0.0 and ARM_JOINTS[i] in c.joint_limit
    np.testing.assert_array_equal(c.velocity, np.zeros(7))  # the whole command: the hand does not drift
    # The opposite stick moves that joint away from the bound: allowed (not limited by joint i).
    back = command(q, -a)
    assert ARM_JOINTS[i] not in back.joint_limit
    assert np.linalg.norm(back.velocity) > 0


def test_scale_text_never_prints_a_reduced_command_as_unscaled():
    assert scale_text(0.5) == "0.500" and scale_text(1.0) == "1.000" and scale_text(0.0) == "0.000"
    assert scale_text(0.99962) == "0.99962"  # three decimals would print 1.000
    assert scale_text(0.99999987) == "0.99999987"
    assert scale_text(1.0 - 1e-11) == "1 - 1.0e-11"  # seen as "1.000000000" in a study_sim log
