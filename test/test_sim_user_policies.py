"""The simulated users' strategies move the grip point towards a target (real map, real kinematics)."""

from __future__ import annotations

import math

import numpy as np
import torch

from actionmap_teleop.cartesian import Mode, Scales, joint_velocity_from_twist, twist_from_axes
from actionmap_teleop.maps.model_file import load_map
from actionmap_teleop.resources import model_file
from actionmap_teleop.robot.panda import READY_POSE, PandaKinematics
from actionmap_teleop.sim_user.plan import GRIP_FRAME, Target, cup_task_plan, rotation_about, rotation_error
from actionmap_teleop.sim_user.policies import (
    GreedyConfig,
    GreedyMapPolicy,
    ModeSwitchingPolicy,
    mode_steps,
    pose_costs,
)

torch.set_num_threads(1)


def test_rotation_error_is_the_rotation_vector():
    r0 = rotation_about(np.array([0.3, -0.2, 0.9]), 0.4)
    for axis, angle in (([1.0, 0.0, 0.0], 0.7), ([0.0, 1.0, 1.0], 2.5), ([1.0, 2.0, 3.0], 1e-8)):
        axis = np.asarray(axis) / np.linalg.norm(axis)
        target = rotation_about(axis, angle) @ r0
        np.testing.assert_allclose(rotation_error(r0, target), axis * angle, atol=1e-6)


def test_greedy_user_goes_where_the_map_can_go():
    """Target: where the bundled SCN takes the grip point from the home pose in 0.5 s with one
    action; the greedy choice must do (nearly) as well as that action and far better than 0."""
    action_map = load_map(model_file("scn.pt"))
    policy = GreedyMapPolicy(action_map, GreedyConfig(samples=64, horizon=0.5))
    kin = PandaKinematics(GRIP_FRAME)
    a_star = np.array([0.6, -0.5])
    q_star = policy.predict(READY_POSE, a_star[None])[0]
    p, r = kin.forward(q_star)
    target = Target("t", p, r, 0.01, 0.1, 10.0)
    chosen = policy.choose(READY_POSE, target, np.random.default_rng(0))
    def cost(a: np.ndarray) -> float:
        p, r = kin.forward(policy.predict(READY_POSE, a[None])[0])
        return float(pose_costs(p[None], r[None], target, 0.3)[0])

    cost = {"chosen": cost(chosen), "zero": cost(np.zeros(2))}
    assert np.linalg.norm(chosen) <= 1.0 + 1e-9
    assert cost["chosen"] < 0.05 * cost["zero"], cost


def test_mode_user_picks_the_mode_of_the_error_and_its_stick_reduces_it():
    policy = ModeSwitchingPolicy()
    hand = PandaKinematics()
    p, r = PandaKinematics(GRIP_FRAME).forward(READY_POSE)
    tol = (0.005, 0.05)
    ph, _ = hand.forward(READY_POSE)
    rolled = rotation_about(np.array([1.0, 0.0, 0.0]), 0.8) @ r
    cases = [  # (grip-point target, its rotation, the modes that do it)
        (p + [0.0, 0.0, -0.15], r, {Mode.XZ, Mode.YZ}),  # straight down
        (p + [0.1, -0.12, 0.0], r, {Mode.XY}),
        (ph + rolled @ policy.offset, rolled, {Mode.PITCH_ROLL, Mode.YAW_ROLL}),  # roll about the hand
    ]
    for position, rotation, modes in cases:
        target = Target("t", position, rotation, 0.01, 0.1, 10.0)
        error = policy.error(READY_POSE, target)
        wanted = policy.wanted_mode(error, Mode.YAW_PITCH if Mode.XY in modes else Mode.XY, tol)
        assert wanted in modes, (position, wanted)
        h, v = policy.stick(error, wanted)
        twist = twist_from_axes(wanted, h, v, Scales(0.1, 0.5))
        qdot, _ = joint_velocity_from_twist(hand, READY_POSE, twist)
        after = policy.error(READY_POSE + 0.1 * qdot, target)
        assert np.linalg.norm(after) < np.linalg.norm(error) - 1e-3, position


def test_hysteresis_keeps_a_mode_that_still_does_most_of_the_work():
    policy = ModeSwitchingPolicy()
    error = np.array([0.10, 0.0, 0.06, 0.0, 0.0, 0.0])  # XZ holds all of it, XY 74 %
    assert policy.wanted_mode(error, Mode.XY, (0.005, 0.05)) == Mode.XY
    assert policy.wanted_mode(error, Mode.YAW_PITCH, (0.005, 0.05)) == Mode.XZ


def test_mode_user_lines_the_cup_up_before_it_tips_it_at_the_pour():
    """Tipping about the hand first swings the lip out over the container's wall."""
    policy = ModeSwitchingPolicy()
    pour = next(t for t in cup_task_plan() if t.empty_cup)
    error = np.array([0.0, 0.09, -0.04, 1.4, 0.0, 0.0])  # mostly a tip still to do
    tol = (0.5 * pour.position_tolerance, 0.5 * pour.rotation_tolerance)
    assert policy.wanted_mode(error, Mode.XY, tol).is_rotation  # anywhere else: the largest share
    assert policy.wanted_mode(error, Mode.XY, tol, tip_last=True) == Mode.XY
    assert policy.wanted_mode(error, Mode.PITCH_ROLL, tol, tip_last=True) in (Mode.XY, Mode.YZ)
    lined_up = np.array([0.01, -0.01, 0.0, 1.4, 0.0, 0.0])
    assert policy.wanted_mode(lined_up, Mode.XY, tol, tip_last=True).is_rotation


def test_mode_steps_take_the_short_way_round():
    assert mode_steps(Mode.XY, Mode.XZ) == 1
    assert mode_steps(Mode.XY, Mode.YAW_ROLL) == -1
    assert mode_steps(Mode.XY, Mode.YAW_PITCH) in (3, -3)
    assert mode_steps(Mode.PITCH_ROLL, Mode.PITCH_ROLL) == 0


def test_plan_is_the_cup_task():
    plan = cup_task_plan()
    names = [t.name for t in plan]
    assert names == ["pre_grasp", "grasp", "lift", "over_red", "pour", "untilt", "over_green", "release"]
    assert [t.gripper for t in plan if t.gripper] == ["close", "open"]
    pour = plan[names.index("pour")]
    tilt = math.degrees(math.acos(-pour.rotation[2, 2]))
    assert 80.0 < tilt < 90.0 and pour.empty_cup
