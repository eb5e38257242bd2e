"""A problem's status code comes from the check that finds it, as an enum, never from its text."""

from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Time
from rclpy.time import Time as RclTime
from sensor_msgs.msg import JointState

from actionmap_teleop.robot.panda import ARM_JOINTS
from actionmap_teleop.ros import status
from actionmap_teleop.ros.messages import joint_problem, pick_joints, stamp_problem
from actionmap_teleop.status_codes import HALTING, Problem, StatusCode

C = StatusCode


def state(names, positions) -> JointState:
    msg = JointState()
    msg.name = list(names)
    msg.position = [float(p) for p in positions]
    return msg


def test_ros_status_re_exports_the_ros_free_codes() -> None:
    assert status.StatusCode is StatusCode and status.HALTING is HALTING and status.Problem is Problem
    assert set(status.LEVELS) == set(StatusCode)


def test_a_good_joint_state_has_no_problem() -> None:
    q, problem = joint_problem(state(reversed(ARM_JOINTS), range(7)), ARM_JOINTS)
    assert problem is None and q.tolist() == list(range(7))[::-1]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_joint_position_is_nonfinite_input(bad) -> None:
    positions = [0.0] * 7
    positions[3] = bad
    q, problem = joint_problem(state(ARM_JOINTS, positions), ARM_JOINTS)
    assert q is None and pick_joints(state(ARM_JOINTS, positions), ARM_JOINTS) is None
    assert isinstance(problem, Problem) and problem.code is C.NONFINITE_INPUT
    assert problem.reason == "non-finite joint position for panda_joint4"


@pytest.mark.parametrize(
    ("names", "positions", "reason"),
    [
        (ARM_JOINTS[:6], [0.0] * 6, "joint state lacks panda_joint7"),
        (ARM_JOINTS, [0.0] * 6, "joint state has 7 names but 6 positions"),
        ((*ARM_JOINTS, ARM_JOINTS[0]), [0.0] * 8, "joint state names a joint twice"),
        # a missing joint is INVALID even when another position is NaN: the shape is checked first
        (ARM_JOINTS[1:], [math.nan] * 6, "joint state lacks panda_joint1"),
    ],
)
def test_a_missing_or_malformed_joint_is_invalid_input(names, positions, reason) -> None:
    q, problem = joint_problem(state(names, positions), ARM_JOINTS)
    assert q is None and problem == Problem(C.INVALID_INPUT, reason) and problem.code is C.INVALID_INPUT
    assert str(problem) == reason  # a Problem reads as its reason in a log line


def test_a_stale_stamp_carries_the_code_the_caller_names() -> None:
    now = RclTime(seconds=100)
    assert stamp_problem(now, Time(sec=100), 0.2, "action") is None
    old = stamp_problem(now, Time(sec=99), 0.2, "action")
    assert old == Problem(C.STALE_INPUT, "action is 1.000 s old (timeout 0.2 s)")
    future = stamp_problem(now, Time(sec=101), 0.2, "joint state", C.STALE_STATE)
    assert future.code is C.STALE_STATE and "in the future" in future.reason
    assert stamp_problem(now, Time(), 0.2, "Joy").code is C.STALE_INPUT  # not stamped
    far = stamp_problem(RclTime(seconds=10_000), Time(sec=1), 0.2, "joint state", C.STALE_STATE)
    assert far.code is C.STALE_STATE and "another clock" in far.reason
