"""PandaSim without ROS: limits, invalid commands, collision refusal, the gripper."""

import numpy as np
import pytest

from actionmap_teleop.robot.panda import ARM_JOINTS, READY_POSE, PandaKinematics, joint_limits
from actionmap_teleop.sim.panda_sim import FINGER_CLOSED, FINGER_OPEN, PandaSim
from actionmap_teleop.sim.scene import load_scene
from actionmap_teleop.status_codes import Problem, StatusCode

DT = 0.01


@pytest.fixture(scope="module")
def kin():
    return PandaKinematics()


@pytest.fixture
def sim():
    return PandaSim()


def cartesian(kin, q, v):
    """Joint velocity moving the hand at the 6-D twist v (base frame) from q."""
    return np.linalg.pinv(kin.jacobian(q)) @ np.asarray(v, dtype=float)


def test_reset_is_the_home_pose_with_the_gripper_open(sim):
    sim.step(np.full(7, 0.3), DT)
    sim.set_gripper(True)
    sim.step(np.zeros(7), DT)
    r = sim.reset()
    np.testing.assert_array_equal(r.q, READY_POSE)
    np.testing.assert_array_equal(r.qdot, np.zeros(7))
    np.testing.assert_array_equal(r.fingers, [FINGER_OPEN, FINGER_OPEN])
    assert not sim.gripper_closed


def test_integrates_euler(sim):
    qdot = np.array([0.1, -0.2, 0.3, 0.1, -0.1, 0.2, -0.3])
    r = sim.step(qdot, DT)
    np.testing.assert_allclose(r.q, READY_POSE + DT * qdot, atol=1e-15)
    np.testing.assert_allclose(r.qdot, qdot, atol=1e-12)
    assert r.reasons == ()


def test_velocity_clamping_keeps_the_direction(sim):
    limits = joint_limits()
    qdot = np.array([10.0, -3.0, 1.0, 0.5, -8.0, 2.0, 0.1])
    r = sim.step(qdot, DT)
    assert r.velocity_scaled and r.velocity_scale < 1.0
    assert np.max(np.abs(r.qdot) / limits.velocity) == pytest.approx(1.0)
    cos = r.qdot @ qdot / (np.linalg.norm(r.qdot) * np.linalg.norm(qdot))
    assert cos == pytest.approx(1.0, abs=1e-12)


def test_joint_limit_clamps_the_position():
    limits = joint_limits()
    home = READY_POSE.copy()
    home[6] = limits.upper[6] - 0.01
    sim = PandaSim(home=home)
    r = sim.step(np.array([0, 0, 0, 0, 0, 0, 2.0]), DT)  # would pass the limit by 0.01
    assert r.q[6] == limits.upper[6]
    assert r.joint_limit == ("panda_joint7",)
    assert r.qdot[6] == pytest.approx(0.01 / DT)
    r = sim.step(np.array([0, 0, 0, 0, 0, 0, 2.0]), DT)
    assert r.q[6] == limits.upper[6] and r.qdot[6] == 0.0 and r.joint_limit == ("panda_joint7",)
    r = sim.step(np.array([0, 0, 0, 0, 0, 0, -1.0]), DT)  # leaving the limit is free
    assert r.joint_limit == () and r.q[6] < limits.upper[6]


@pytest.mark.parametrize(
    ("command", "code", "reason"),
    [
        ([np.nan, 0, 0, 0, 0, 0, 0], StatusCode.NONFINITE_INPUT, "non-finite velocity for panda_joint1"),
        ([0, 0, 0, 0, 0, 0, np.inf], StatusCode.NONFINITE_INPUT, "non-finite velocity for panda_joint7"),
        ([0.1] * 6, StatusCode.INVALID_INPUT, "expected 7 joint velocities, got 6"),
        ([0.1] * 9, StatusCode.INVALID_INPUT, "expected 7 joint velocities, got 9"),
        ([], StatusCode.INVALID_INPUT, "expected 7 joint velocities, got 0"),
        (["a"] * 7, StatusCode.INVALID_INPUT, "not a numeric array"),
    ],
)
def test_invalid_commands_move_nothing(sim, command, code, reason):
    # The validation hands on the code as an enum with the reason: nothing reads it from the text.
    _, problem = sim.validate(command)
    assert problem == Problem(code, reason) and problem.code is code
    r = sim.step(command, DT)
    assert r.invalid_command == reason
    np.testing.assert_array_equal(r.q, READY_POSE)
    np.testing.assert_array_equal(r.qdot, np.zeros(7))
    assert np.all(np.isfinite(r.positions))


def test_bad_dt_is_a_programming_error(sim):
    for dt in (0.0, -0.01, np.nan):
        with pytest.raises(ValueError):
            sim.step(np.zeros(7), dt)


def test_driving_the_hand_into_the_table_is_refused(sim, kin):
    refused = None
    for _ in range(400):  # 0.5 m/s down for up to 4 s: the hand starts 0.59 m up
        r = sim.step(cartesian(kin, sim.q, [0, 0, -0.5, 0, 0, 0]), DT)
        if r.collision_refused:
            refused = r
            break
    assert refused is not None, "the hand went through the table"
    assert "table" in (refused.contact.body1, refused.contact.body2)
    assert any("table" in reason for reason in refused.reasons)
    np.testing.assert_array_equal(refused.qdot, np.zeros(7))
    assert sim.contacts(refused.q) == []  # the held pose is the last safe one
    # ... and the arm can still move away from the table.
    up = sim.step(cartesian(kin, sim.q, [0, 0, 0.5, 0, 0, 0]), DT)
    assert not up.collision_refused and up.hand_position[2] > refused.hand_position[2]


def test_self_collision_is_refused(sim):
    qdot = np.zeros(7)
    qdot[5] = -2.0  # fold the wrist (joint 6 towards 0) until the hand meets link5
    for _ in range(200):
        r = sim.step(qdot, DT)
        if r.collision_refused:
            break
    assert r.collision_refused
    bodies = {r.contact.body1, r.contact.body2}
    assert "panda_link5" in bodies and bodies <= {f"panda_link{i}" for i in range(8)} | {
        "panda_hand", "panda_leftfinger", "panda_rightfinger"}
    assert r.q[5] > joint_limits().lower[5]  # stopped by the collision, not the limit


def test_gripper_closes_and_opens_at_the_finger_speed():
    sim = PandaSim(finger_speed=0.1)
    sim.set_gripper(True)
    r = sim.step(np.zeros(7), DT)
    np.testing.assert_allclose(r.fingers, FINGER_OPEN - 0.1 * DT)
    np.testing.assert_allclose(r.finger_velocity, [-0.1, -0.1])
    for _ in range(50):
        r = sim.step(np.zeros(7), DT)
    np.testing.assert_array_equal(r.fingers, [FINGER_CLOSED, FINGER_CLOSED])
    np.testing.assert_array_equal(r.finger_velocity, [0.0, 0.0])
    assert r.gripper_contact is None
    sim.set_gripper(False)
    for _ in range(50):
        r = sim.step(np.zeros(7), DT)
    np.testing.assert_array_equal(r.fingers, [FINGER_OPEN, FINGER_OPEN])


def test_fingers_on_the_cup_do_not_refuse_the_arm_but_the_palm_does(kin):
    cup = load_scene().object("cup")
    _, down = kin.forward(READY_POSE)  # the home hand points down
    # Finger pads (0.1034 m below the hand origin) 3 cm above the cup's middle.
    q_grasp, err = kin.ik(np.array(cup.position) + [0, 0, 0.1034 + 0.03], down, READY_POSE)
    assert err < 1e-5
    sim = PandaSim(home=q_grasp)  # checked collision-free with the fingers open
    sim.set_gripper(True)
    for _ in range(50):
        r = sim.step(np.zeros(7), DT)
    # Closing around the cup stops at its surface and holds it (sim/cup.py: a weld grasp).
    np.testing.assert_allclose(r.fingers, [cup.size[0] / 2] * 2)
    assert sim.held == "cup"
    touching = sim.contacts(r.q, include_ignored=True)
    assert {"cup"} <= {c.body1 for c in touching} | {c.body2 for c in touching}, "fingers never met the cup"
    assert sim.contacts(r.q) == []
    sim.set_gripper(False)
    for _ in range(10):
        r = sim.step(np.zeros(7), DT)
    assert sim.held is None and sim.cups["cup"].location == "blue_box"  # let go where it stood
    r = sim.step(cartesian(kin, sim.q, [0, 0.05, 0.0, 0, 0, 0]), DT)  # fingers drag through the cup
    assert not r.collision_refused
    for _ in range(100):  # down: the palm lands on the cup top
        r = sim.step(cartesian(kin, sim.q, [0, 0, -0.2, 0, 0, 0]), DT)
        if r.collision_refused:
            break
    assert r.collision_refused and {r.contact.body1, r.contact.body2} == {"cup", "panda_hand"}


def test_bad_home_poses_are_rejected():
    with pytest.raises(ValueError, match="7 finite"):
        PandaSim(home=np.zeros(6))
    with pytest.raises(ValueError, match="joint limits"):
        PandaSim(home=np.zeros(7))  # joint 4 must be below -0.0698
    folded = READY_POSE.copy()
    folded[5] = 0.0  # the hand inside link5
    with pytest.raises(ValueError, match="collision"):
        PandaSim(home=folded)


def test_joint_names_order():
    from actionmap_teleop.sim.panda_sim import JOINT_NAMES

    assert JOINT_NAMES[:7] == ARM_JOINTS and len(JOINT_NAMES) == 9
